#include "avoiders/vo.h"

#include <algorithm>
#include <cmath>

namespace saa::avoiders {

using engine::SolveStatus;
using engine::settings::Ge;
using engine::settings::Gt;

namespace {

constexpr double kEps = 1e-9;

double Det(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

using Line = VoAvoider::Line;

// The best point on line `n` within the disk that satisfies lines [0, n): nearest `opt`, or (when
// `direction` is set) furthest along the unit vector `opt`. False if that segment is empty.
bool OnLine(std::span<const Line> lines, std::size_t n, double radius, const Eigen::Vector2d& opt, bool direction,
            Eigen::Vector2d& result) {
  const Line& l = lines[n];
  const double dot = l.point.dot(l.direction);
  const double discriminant = dot * dot + radius * radius - l.point.squaredNorm();
  if (discriminant < 0.0) return false;  // the disk misses the line
  const double root = std::sqrt(discriminant);
  double t_left = -dot - root, t_right = -dot + root;
  for (std::size_t i = 0; i < n; ++i) {
    // Line i admits point + t·direction iff det(d_i, point − p_i) − t·det(direction, d_i) ≥ 0.
    const double denominator = Det(l.direction, lines[i].direction);
    const double numerator = Det(lines[i].direction, l.point - lines[i].point);
    if (std::abs(denominator) <= kEps) {
      if (numerator < 0.0) return false;  // parallel and on the wrong side
      continue;
    }
    const double t = numerator / denominator;
    if (denominator > 0.0)
      t_right = std::min(t_right, t);
    else
      t_left = std::max(t_left, t);
    if (t_left > t_right) return false;
  }
  double t;
  if (direction)
    t = opt.dot(l.direction) > 0.0 ? t_right : t_left;
  else
    t = std::clamp(l.direction.dot(opt - l.point), t_left, t_right);
  result = l.point + t * l.direction;
  return true;
}

// Seidel's incremental LP: returns lines.size() on success, else the first line it could not
// satisfy (result then holds the optimum of the lines before it).
std::size_t Incremental(std::span<const Line> lines, double radius, const Eigen::Vector2d& opt, bool direction,
                        Eigen::Vector2d& result) {
  if (direction)
    result = opt * radius;
  else if (opt.squaredNorm() > radius * radius)
    result = opt.normalized() * radius;
  else
    result = opt;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (Det(lines[i].direction, result - lines[i].point) < 0.0) {  // violated: the optimum moves onto line i
      const Eigen::Vector2d kept = result;
      if (!OnLine(lines, i, radius, opt, direction, result)) {
        result = kept;
        return i;
      }
    }
  }
  return lines.size();
}

// No admissible velocity: minimise the largest violation, the 3-D LP solved as a sequence of 2-D
// ones over the bisectors of the lines already processed (RVO2's linearProgram3).
void LeastViolation(std::span<const Line> lines, std::size_t begin, double radius, Eigen::Vector2d& result) {
  std::array<Line, VoAvoider::kMaxObjects> projected;
  double violation = 0.0;
  for (std::size_t i = begin; i < lines.size(); ++i) {
    if (Det(lines[i].direction, lines[i].point - result) <= violation) continue;
    std::size_t m = 0;
    for (std::size_t j = 0; j < i; ++j) {
      Line p;
      const double determinant = Det(lines[i].direction, lines[j].direction);
      if (std::abs(determinant) <= kEps) {
        if (lines[i].direction.dot(lines[j].direction) > 0.0) continue;  // same direction: j is implied
        p.point = 0.5 * (lines[i].point + lines[j].point);
      } else {
        p.point = lines[i].point + (Det(lines[j].direction, lines[i].point - lines[j].point) / determinant) * lines[i].direction;
      }
      p.direction = (lines[j].direction - lines[i].direction).normalized();
      projected[m++] = p;
    }
    const Eigen::Vector2d kept = result;
    const Eigen::Vector2d inward(-lines[i].direction.y(), lines[i].direction.x());
    if (Incremental(std::span<const Line>(projected.data(), m), radius, inward, true, result) < m) {
      result = kept;  // only numerical trouble can get here; keep the previous answer
    }
    violation = Det(lines[i].direction, lines[i].point - result);
  }
}

}  // namespace

VoConfig VoFromJson(engine::settings::SettingsReader r) {
  VoConfig c;
  r.Number("time_horizon_s", c.time_horizon_s, Gt(0.0), "τ: velocities that collide within τ are excluded");
  r.Number("margin_m", c.margin_m, Ge(0.0), "added to γ4 + λ_i");
  r.Number("recovery_time_s", c.recovery_time_s, Gt(0.0),
           "already inside γ4 + λ_i + margin: the half-plane asks to leave within this time");
  r.Finish();
  return c;
}

nlohmann::ordered_json VoToJson(const VoConfig& c) {
  return {{"time_horizon_s", c.time_horizon_s}, {"margin_m", c.margin_m}, {"recovery_time_s", c.recovery_time_s}};
}

void VoAvoider::Reset() {
  for (auto& s : statuses_) s.count = 0;
}

VoAvoider::Line VoAvoider::OrcaLine(const Eigen::Vector2d& p, const Eigen::Vector2d& uav_velocity,
                                    const Eigen::Vector2d& object_velocity, double r) const {
  const Eigen::Vector2d v = uav_velocity - object_velocity;  // relative velocity
  const double dist_sq = p.squaredNorm(), r_sq = r * r;
  Line line;
  Eigen::Vector2d u;
  if (dist_sq > r_sq) {
    const double inv_tau = 1.0 / c_.time_horizon_s;
    const Eigen::Vector2d w = v - inv_tau * p;  // from the cut-off circle's centre
    const double w_sq = w.squaredNorm(), dot = w.dot(p);
    if (dot < 0.0 && dot * dot > r_sq * w_sq) {  // nearest boundary point is on the cut-off circle
      const double w_len = std::sqrt(w_sq);
      const Eigen::Vector2d unit = w / w_len;
      line.direction = {unit.y(), -unit.x()};
      u = (r * inv_tau - w_len) * unit;
    } else {  // on a leg of the cone
      const double leg = std::sqrt(dist_sq - r_sq);
      if (Det(p, w) > 0.0) {
        line.direction = Eigen::Vector2d(p.x() * leg - p.y() * r, p.x() * r + p.y() * leg) / dist_sq;
      } else {
        line.direction = -Eigen::Vector2d(p.x() * leg + p.y() * r, -p.x() * r + p.y() * leg) / dist_sq;
      }
      u = v.dot(line.direction) * line.direction - v;
    }
  } else {  // already inside: leave the disk within the recovery time
    const double inv_t = 1.0 / c_.recovery_time_s;
    const Eigen::Vector2d w = v - inv_t * p;
    const double w_len = w.norm();
    const Eigen::Vector2d unit = w_len > kEps ? Eigen::Vector2d(w / w_len) : Eigen::Vector2d(-p.normalized());
    line.direction = {unit.y(), -unit.x()};
    u = (r * inv_t - w_len) * unit;
  }
  line.point = uav_velocity + u;  // full responsibility: the whole of u, not RVO's half
  return line;
}

bool VoAvoider::Solve(std::span<const Line> lines, double radius, const Eigen::Vector2d& preferred, Eigen::Vector2d& result) {
  const std::size_t failed = Incremental(lines, radius, preferred, false, result);
  if (failed == lines.size()) return true;
  LeastViolation(lines, failed, radius, result);
  return false;
}

AvoiderOutput VoAvoider::Command(const AvoiderInput& in) {
  // The objects that could touch the UAV within τ, nearest first.
  int n = 0;
  for (std::size_t j = 0; j < in.tracks.size(); ++j) {
    const engine::Track& t = in.tracks[j];
    if (!t.confirmed) continue;
    const double gap = (t.position_m - in.uav_position_m).norm() - (in.uav_radius_m + t.radius_m + c_.margin_m);
    if (gap > (in.r_max_mps + t.velocity_mps.norm()) * c_.time_horizon_s) continue;
    if (n < kMaxObjects) {
      order_[static_cast<std::size_t>(n++)] = {gap, static_cast<int>(j)};
    } else if (auto worst = std::max_element(order_.begin(), order_.end()); gap < worst->first) {
      *worst = {gap, static_cast<int>(j)};
    }
  }
  std::sort(order_.begin(), order_.begin() + n);
  for (int i = 0; i < n; ++i) {
    const engine::Track& t = in.tracks[static_cast<std::size_t>(order_[static_cast<std::size_t>(i)].second)];
    lines_[static_cast<std::size_t>(i)] = OrcaLine(t.position_m - in.uav_position_m, in.uav_velocity_mps, t.velocity_mps,
                                                   in.uav_radius_m + t.radius_m + c_.margin_m);
  }
  AvoiderOutput out;
  const bool feasible = Solve(std::span<const Line>(lines_.data(), static_cast<std::size_t>(n)), in.r_max_mps,
                              in.pilot_velocity_mps, out.velocity_mps);
  // The programs keep ‖v‖ ≤ r_max only to rounding (a projection onto the circle, a point on a
  // line's intersection with it): the command keeps it exactly, as the contract asks.
  out.velocity_mps = engine::ClipSpeed(out.velocity_mps, in.r_max_mps);
  out.status = feasible ? SolveStatus::kOk : SolveStatus::kFallback;
  ++statuses_[feasible ? 0 : 1].count;
  out.evaluations = n;
  return out;
}

}  // namespace saa::avoiders
