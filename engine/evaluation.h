#pragma once

#include <limits>
#include <span>
#include <string_view>

#include <Eigen/Core>

#include "engine/scenario.h"
#include "engine/tracker.h"

namespace saa::engine {

/// Safety zones (Eq. 18–21) by d = R − λ: Ω if d ≤ γ4, A if ≤ γ3, C if ≤ γ2, D if ≤ γ1.
enum class Zone { kOmega, kA, kC, kD, kOutside };
std::string_view ToString(Zone z);

/// How time to collision is estimated (docs/model.md, "Emergency evaluation").
enum class TtcModel {
  kPaper,         ///< TTC = R_d / (−Ṙ) when Ṙ < 0: ignores the miss distance
  kFirstContact,  ///< exact first time the circles of radius γ4 + λ touch, constant velocities
};
std::string_view ToString(TtcModel m);

/// Emergency-evaluation settings beyond the zone radii (ZonesConfig).
struct EvaluationConfig {
  double rate_hz = 0.0;  ///< evaluations per second; 0: every LIDAR scan (lidar perception) or every
                         ///< velocity-loop step (ground truth). Must divide the dynamics rate.
  TtcModel ttc = TtcModel::kPaper;
  double alert_persistence_s = 0.0;  ///< hold a threat at least this long (DAIDALUS-style); 0: off

  bool operator==(const EvaluationConfig&) const = default;
};

/// The engagement geometry of one object relative to the UAV (Fig. 5), from a track.
struct Engagement {
  double range_m = 0.0;        ///< R = ‖P_p − P_Q‖
  double rd_m = 0.0;           ///< R_d = R − γ4 − λ
  double los_rad = 0.0;        ///< σ: bearing of the object from the UAV
  double range_rate_mps = 0.0; ///< Ṙ (Eq. 22)
  double los_rate_radps = 0.0; ///< σ̇ (Eq. 23)
  double ttc_s = std::numeric_limits<double>::infinity();
  Zone zone = Zone::kOutside;
};

/// Eq. 22–23 and the zones for an object at p_object with velocity v_object and radius λ,
/// seen from a UAV at p_uav with velocity v_uav.
Engagement Engage(const Eigen::Vector2d& p_uav, const Eigen::Vector2d& v_uav, const Eigen::Vector2d& p_object,
                  const Eigen::Vector2d& v_object, double radius_m, const ZonesConfig& zones, TtcModel ttc);

/// Zone of an object whose periphery is d_m from the UAV's centre.
Zone ZoneOf(double d_m, const ZonesConfig& zones);

/// The threat rule (docs/model.md, "Emergency evaluation"): in Ω or A, or in C with TTC below the threshold.
bool IsThreat(const Engagement& e, const ZonesConfig& zones);

/// Time until two circles (relative position p, velocity v, sum of radii rho) first touch:
/// 0 if they overlap now, +inf if they never do.
double FirstContactTime(const Eigen::Vector2d& p, const Eigen::Vector2d& v, double rho);

}  // namespace saa::engine
