#include "avoiders/velocity_limit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "engine/angles.h"

namespace saa::avoiders {

using engine::settings::Between;
using engine::settings::Ge;
using engine::settings::Gt;

namespace {
constexpr double kNoData = std::numeric_limits<double>::quiet_NaN();
}  // namespace

VelocityLimitConfig VelocityLimitFromJson(engine::settings::SettingsReader r) {
  VelocityLimitConfig c;
  r.Enum("behavior", c.behavior,
         {{"stop", VelocityLimitConfig::Behavior::kStop}, {"slide", VelocityLimitConfig::Behavior::kSlide}},
         "\"stop\": PX4 Collision Prevention; \"slide\": ArduPilot simple avoidance");
  r.Number("margin_m", c.margin_m, Ge(0.0), "distance kept from the sensor to a return (CP_DIST, AVOID_MARGIN)");
  r.Number("delay_s", c.delay_s, Ge(0.0), "reaction delay (CP_DELAY)");
  r.Number("brake_decel_mps2", c.brake_decel_mps2, Gt(0.0), "assumed braking deceleration (MPC_ACC_HOR)");
  r.Number("position_gain", c.position_gain, Gt(0.0), "1/s: near the margin the limit is this × the distance left (MPC_XY_P)");
  r.Number("bin_deg", c.bin_deg, Between(0.25, 90.0), "direction bins, centred on multiples of this; must divide 360");
  if (const double n = 360.0 / c.bin_deg; std::abs(n - std::round(n)) > 1e-9) {
    r.Fail("bin_deg", c.bin_deg, "must divide 360");
  }
  r.Number("guide_angle_deg", c.guide_angle_deg, Between(0.0, 90.0),
           "stop: how far the command may turn towards freer bins (CP_GUIDE_ANG)");
  r.Bool("move_without_data", c.move_without_data, "stop: allow commands into bins the LIDAR does not cover (CP_GO_NO_DATA)");
  r.Finish();
  return c;
}

nlohmann::ordered_json VelocityLimitToJson(const VelocityLimitConfig& c) {
  return {{"behavior", c.behavior == VelocityLimitConfig::Behavior::kStop ? "stop" : "slide"},
          {"margin_m", c.margin_m},
          {"delay_s", c.delay_s},
          {"brake_decel_mps2", c.brake_decel_mps2},
          {"position_gain", c.position_gain},
          {"bin_deg", c.bin_deg},
          {"guide_angle_deg", c.guide_angle_deg},
          {"move_without_data", c.move_without_data}};
}

VelocityLimitAvoider::VelocityLimitAvoider(const VelocityLimitConfig& c)
    : c_(c), bins_(static_cast<int>(std::lround(360.0 / c.bin_deg))), bin_rad_(engine::DegToRad(c.bin_deg)) {
  distance_.assign(static_cast<std::size_t>(bins_), kNoData);
  unit_.resize(static_cast<std::size_t>(bins_));
  for (int b = 0; b < bins_; ++b) unit_[static_cast<std::size_t>(b)] = {std::cos(b * bin_rad_), std::sin(b * bin_rad_)};
}

double VelocityLimitAvoider::AllowedSpeed(double d_m) const {
  const double x = std::max(0.0, d_m - c_.margin_m);
  const double at = c_.brake_decel_mps2 * c_.delay_s;
  // Solves v τ + v² / (2 a) = x for v ≥ 0.
  const double braking = -at + std::sqrt(at * at + 2.0 * c_.brake_decel_mps2 * x);
  return std::min(c_.position_gain * x, braking);
}

int VelocityLimitAvoider::BinOf(double bearing_rad) const {
  // Bin b covers [b − ½, b + ½) bin widths.
  const double u = bearing_rad / bin_rad_ + 0.5;
  int b = static_cast<int>(std::floor(u)) % bins_;
  return b < 0 ? b + bins_ : b;
}

void VelocityLimitAvoider::Bin(const AvoiderInput& in) {
  const engine::LidarScan& s = *in.scan;
  const int beams = static_cast<int>(s.range_m.size());
  // Beam k points at bearing heading + first + k · step; in bin units (bin b covers [b − ½, b + ½))
  // that is start + k · step_bins, with start in [0, bins). A field of view of at most 360°
  // spans at most `bins` bins, so one subtraction wraps any beam.
  const double inv = 1.0 / bin_rad_, bins = static_cast<double>(bins_);
  double start = (std::atan2(s.axis_x.y(), s.axis_x.x()) + s.first_angle_rad) * inv + 0.5;
  start -= bins * std::floor(start / bins);
  const double step_bins = s.step_rad * inv;
  auto bin = [&](int k) {
    const int b = static_cast<int>(start + k * step_bins);  // ≥ 0: truncation is floor
    return b >= bins_ ? b - bins_ : b;
  };
  // Coverage: a bin has data if some beam points into it; where no beam returned, it is free to
  // the sensor's range. Distances are kept squared until the end.
  std::fill(distance_.begin(), distance_.end(), kNoData);
  const int first = static_cast<int>(start);
  const int span = std::min(bins_ - 1, static_cast<int>(start + (beams - 1) * step_bins) - first);
  const double free_sq = s.range_max_m * s.range_max_m;
  for (int j = 0, b = first; j <= span; ++j, b = b + 1 == bins_ ? 0 : b + 1) distance_[static_cast<std::size_t>(b)] = free_sq;
  // The nearest return per bin, measured from where the UAV is now. Consecutive returns mostly
  // share a bin (20 beams per 5°), so the running minimum stays in a register until the bin
  // changes, instead of a store-to-load chain through the bin array on every beam.
  int current = -1;
  double nearest = 0.0;
  for (const int k : s.hit_beams) {
    if (!s.has_return(k)) continue;  // a dropout
    const int b = bin(k);
    const double d = (s.Point(k) - in.uav_position_m).squaredNorm();
    if (b == current) {
      nearest = std::min(nearest, d);
      continue;
    }
    if (current >= 0)
      distance_[static_cast<std::size_t>(current)] = std::min(distance_[static_cast<std::size_t>(current)], nearest);
    current = b, nearest = d;
  }
  if (current >= 0)
    distance_[static_cast<std::size_t>(current)] = std::min(distance_[static_cast<std::size_t>(current)], nearest);
  for (double& d : distance_) {
    if (d < free_sq)
      d = std::sqrt(d);
    else if (d == free_sq)
      d = s.range_max_m;
  }
}

Eigen::Vector2d VelocityLimitAvoider::Stop(const AvoiderInput& in) const {
  const double speed = in.pilot_velocity_mps.norm();
  if (speed < 1e-9) return in.pilot_velocity_mps;
  Eigen::Vector2d dir = in.pilot_velocity_mps / speed;
  int sp = BinOf(std::atan2(dir.y(), dir.x()));
  // Guidance (PX4's _adaptSetpointDirection): among the bins within the guide angle, prefer the
  // one with the most room (its distance plus its neighbourhood's mean), at a cost per bin of
  // turning away from the pilot's direction. Bins without data count as the margin.
  if (const int g = static_cast<int>(std::floor(c_.guide_angle_deg / c_.bin_deg + 1e-9)); g > 0) {
    auto wrap = [&](int i) { return ((i % bins_) + bins_) % bins_; };
    auto at = [&](int i) {
      const double d = distance_[static_cast<std::size_t>(wrap(i))];
      return std::isnan(d) ? c_.margin_m : d;
    };
    double best = std::numeric_limits<double>::infinity();
    int best_bin = sp;
    for (int i = sp - g; i <= sp + g; ++i) {
      const int b = wrap(i);
      if (std::isnan(distance_[static_cast<std::size_t>(b)])) continue;
      const double mean = (at(i - 1) + at(i) + at(i + 1)) / 3.0;
      const double cost = 0.5 * c_.margin_m * std::abs(i - sp) - mean - at(i);
      if (cost < best) best = cost, best_bin = b;
    }
    if (best_bin != sp) sp = best_bin, dir = unit_[static_cast<std::size_t>(sp)];
  }
  double limit = speed;
  if (std::isnan(distance_[static_cast<std::size_t>(sp)]) && !c_.move_without_data) limit = 0.0;
  // Every bin the command has a component towards caps the speed so that the component fits.
  // A free bin (nothing up to the sensor's range) cannot cap a command slower than s(range).
  const double free = in.scan->range_max_m;
  const bool free_bins_cap = AllowedSpeed(free) < limit;
  for (int b = 0; b < bins_; ++b) {
    const double d = distance_[static_cast<std::size_t>(b)];
    if (std::isnan(d) || (d >= free && !free_bins_cap)) continue;
    const double projection = unit_[static_cast<std::size_t>(b)].dot(dir);
    if (projection > 0.0) limit = std::min(limit, AllowedSpeed(d) / projection);
  }
  return limit * dir;
}

Eigen::Vector2d VelocityLimitAvoider::Slide(const AvoiderInput& in) const {
  Eigen::Vector2d v = in.pilot_velocity_mps;
  const double free = in.scan->range_max_m;
  for (int b = 0; b < bins_; ++b) {
    const double d = distance_[static_cast<std::size_t>(b)];
    if (!(d < free)) continue;  // nothing seen there (or no data)
    const Eigen::Vector2d& u = unit_[static_cast<std::size_t>(b)];
    // ArduPilot's limit_velocity_2D: cut only the component towards the return.
    if (const double towards = u.dot(v), allowed = AllowedSpeed(d); towards > allowed) v += (allowed - towards) * u;
  }
  return v;
}

AvoiderOutput VelocityLimitAvoider::Command(const AvoiderInput& in) {
  AvoiderOutput out;
  if (in.scan == nullptr || in.scan->range_m.empty()) {  // no sensor: nothing to limit against
    out.velocity_mps = in.pilot_velocity_mps;
  } else {
    Bin(in);
    out.velocity_mps = c_.behavior == VelocityLimitConfig::Behavior::kStop ? Stop(in) : Slide(in);
    out.evaluations = bins_;
  }
  out.velocity_mps = engine::ClipSpeed(out.velocity_mps, in.r_max_mps);
  return out;
}

}  // namespace saa::avoiders
