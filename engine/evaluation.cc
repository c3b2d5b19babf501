#include "engine/evaluation.h"

#include <cmath>

namespace saa::engine {

std::string_view ToString(Zone z) {
  switch (z) {
    case Zone::kOmega: return "Omega";
    case Zone::kA: return "A";
    case Zone::kC: return "C";
    case Zone::kD: return "D";
    case Zone::kOutside: return "outside";
  }
  return "?";
}

std::string_view ToString(TtcModel m) { return m == TtcModel::kPaper ? "paper" : "first_contact"; }

Zone ZoneOf(double d_m, const ZonesConfig& z) {
  if (d_m <= z.gamma4_m) return Zone::kOmega;  // Eq. 18
  if (d_m <= z.gamma3_m) return Zone::kA;      // Eq. 19
  if (d_m <= z.gamma2_m) return Zone::kC;      // Eq. 20
  if (d_m <= z.gamma1_m) return Zone::kD;      // Eq. 21
  return Zone::kOutside;
}

double FirstContactTime(const Eigen::Vector2d& p, const Eigen::Vector2d& v, double rho) {
  // |p + v t| = ρ: v² t² + 2 (p·v) t + p² − ρ² = 0, earliest t ≥ 0.
  const double c = p.squaredNorm() - rho * rho;
  if (c <= 0.0) return 0.0;
  const double a = v.squaredNorm(), b = p.dot(v);
  if (b >= 0.0 || a == 0.0) return std::numeric_limits<double>::infinity();  // not closing
  const double disc = b * b - a * c;
  if (disc < 0.0) return std::numeric_limits<double>::infinity();  // passes clear
  return (-b - std::sqrt(disc)) / a;
}

Engagement Engage(const Eigen::Vector2d& p_uav, const Eigen::Vector2d& v_uav, const Eigen::Vector2d& p_object,
                  const Eigen::Vector2d& v_object, double radius_m, const ZonesConfig& zones, TtcModel ttc) {
  Engagement e;
  const Eigen::Vector2d rel = p_object - p_uav, vrel = v_object - v_uav;
  e.range_m = rel.norm();
  e.rd_m = e.range_m - zones.gamma4_m - radius_m;
  e.los_rad = std::atan2(rel.y(), rel.x());
  const double cs = std::cos(e.los_rad), sn = std::sin(e.los_rad);
  e.range_rate_mps = vrel.x() * cs + vrel.y() * sn;                                    // Eq. 22
  e.los_rate_radps = e.range_m > 0.0 ? (vrel.y() * cs - vrel.x() * sn) / e.range_m : 0.0;  // Eq. 23
  if (ttc == TtcModel::kPaper) {
    e.ttc_s = e.range_rate_mps < 0.0 ? e.rd_m / -e.range_rate_mps : std::numeric_limits<double>::infinity();
  } else {
    e.ttc_s = FirstContactTime(rel, vrel, zones.gamma4_m + radius_m);
  }
  e.zone = ZoneOf(e.range_m - radius_m, zones);
  return e;
}

bool IsThreat(const Engagement& e, const ZonesConfig& zones) {
  return e.zone == Zone::kOmega || e.zone == Zone::kA || (e.zone == Zone::kC && e.ttc_s < zones.ttc_threshold_s);
}

}  // namespace saa::engine
