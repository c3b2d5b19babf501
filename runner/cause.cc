#include "runner/cause.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace saa::runner {

namespace {

constexpr std::array<std::string_view, kCauses> kNames = {
    "solver", "never_tracked", "track_lost", "no_alert", "unescapable_at_alert", "coast", "released", "avoider"};

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Distance from p to the ray from s along unit direction d.
double RayDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& s, const Eigen::Vector2d& d) {
  const Eigen::Vector2d q = p - s;
  return q.dot(d) <= 0.0 ? q.norm() : std::abs(Cross(q, d));
}

}  // namespace

std::string_view ToString(Cause c) { return kNames[static_cast<std::size_t>(c)]; }

std::optional<Cause> ParseCause(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<Cause>(i);
  }
  return std::nullopt;
}

double EscapeSpeed(const engine::Snapshot& at, double gamma4_m, double margin_m, double horizon_s) {
  // In relative velocity w = v − u (u the object's velocity), the UAV at d0 from the object
  // comes within R at some τ in (0, H] iff w lies in VO = ∪_τ disc(−d0/τ, R/τ): the cone from 0
  // tangent to disc(a, R), a = −d0, beyond the near arc of its copy scaled by 1/H. VO is convex,
  // so the least |v| = |w − (−u)| outside it is the distance from −u to VO's border.
  const Eigen::Vector2d d0 = at.uav_position_m - at.object_position_m;
  const double radius = gamma4_m + at.object_radius_m + margin_m;
  const double length = d0.norm();
  if (!(length >= radius)) return std::numeric_limits<double>::infinity();  // inside already (or NaN)
  const Eigen::Vector2d p = -at.object_velocity_mps;                        // hover, as a relative velocity
  const double h = horizon_s > 0.0 ? horizon_s : 0.0;
  // Is hovering inside VO? The least distance over τ in [0, H] of d0 + p τ.
  const double pp = p.squaredNorm();
  double tau = pp > 0.0 ? std::clamp(-d0.dot(p) / pp, 0.0, std::isinf(h) ? std::numeric_limits<double>::max() : h) : 0.0;
  if (!(pp > 0.0) || !((d0 + p * tau).norm() < radius)) return 0.0;
  const Eigen::Vector2d axis = -d0 / length;
  const double sin_a = radius / length, cos_a = std::sqrt(std::max(0.0, 1.0 - sin_a * sin_a));
  const double s0 = std::isinf(h) ? 0.0 : 1.0 / h;  // the cut: scale of the nearest disc
  const double tangent = length * cos_a;            // apex to tangent point, at scale 1
  double best = std::numeric_limits<double>::infinity();
  for (const double side : {1.0, -1.0}) {
    const Eigen::Vector2d dir(axis.x() * cos_a - side * axis.y() * sin_a, side * axis.x() * sin_a + axis.y() * cos_a);
    best = std::min(best, RayDistance(p, s0 * tangent * dir, dir));
  }
  if (s0 > 0.0) {  // the near arc of disc(s0 a, s0 R), between the tangent points
    const Eigen::Vector2d centre = -s0 * d0;
    const Eigen::Vector2d q = p - centre;
    const double qn = q.norm();
    if (qn == 0.0) {
      best = std::min(best, s0 * radius);
    } else if ((q / qn).dot(-axis) >= sin_a) {
      best = std::min(best, std::abs(qn - s0 * radius));
    }
  }
  return best;
}

bool NeedsCause(const EncounterRecord& r, double near_miss_m) {
  return r.CountsAsCollision() || (r.min_rd_m >= 0.0 && r.min_rd_m < near_miss_m);
}

CauseFinding Attribute(const EncounterRecord& r, double r_max_mps) {
  if (r.outcome == Outcome::kError) return {Cause::kSolver, "error"};
  if (r.outcome == Outcome::kDiverged) return {Cause::kSolver, "diverged"};
  const double contact = r.collision ? r.first_collision_s : r.object_closest_s;
  const auto before = [contact](double t) { return t <= contact; };  // false for NaN
  if (before(r.first_fallback_s)) return {Cause::kSolver, "fallback"};
  if (!before(r.first_confirmed_s)) {
    if (!before(r.first_in_range_s)) return {Cause::kNeverTracked, "out_of_range"};
    if (!before(r.first_in_view_s)) return {Cause::kNeverTracked, "blind_sector"};
    if (!before(r.first_return_s)) return {Cause::kNeverTracked, "no_returns"};
    return {Cause::kNeverTracked, "unconfirmed"};
  }
  if (!r.tracked_at_contact) return {Cause::kTrackLost, r.in_view_at_contact ? "in_view" : "blind_sector"};
  if (!before(r.first_threat_s)) return {Cause::kNoAlert, ""};
  if (!(r.escape_speed_mps <= r_max_mps)) return {Cause::kUnescapable, ""};
  if (r.mode_at_contact == "COAST") return {Cause::kCoast, ""};
  if (r.mode_at_contact == "PILOT") return {Cause::kReleased, ""};
  return {Cause::kAvoider, ""};
}

}  // namespace saa::runner
