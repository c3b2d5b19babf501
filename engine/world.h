#pragma once

#include <cmath>
#include <span>

#include <Eigen/Core>

#include "engine/scenario.h"

namespace saa::engine {

/// An object at one instant: its footprint (a circle in the x–y plane: a cylinder of infinite
/// height) and its velocity.
struct ObjectState {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  double radius_m = 1.0;
};

/// Ground-truth state of an object at time t_s, in closed form (no integration error):
/// ObjectPath(o).At(t_s).
ObjectState ObjectAt(const ObjectConfig& o, double t_s);

/// An object's ground-truth path, with what the closed form needs from the config computed
/// once: the per-step form the simulation evaluates (e^{iωt} of a turn comes from FastSinCos).
class ObjectPath {
 public:
  explicit ObjectPath(const ObjectConfig& o);
  /// Inline for the straight path, the common case, which the simulation asks for every step.
  ObjectState At(double t_s) const {
    if (straight_) return {CenterOnLine(t_s), o_.velocity_mps, o_.radius_m};
    return AtOnCurve(t_s);
  }
  /// Whether the path is a straight line at constant velocity: then only the centre changes.
  bool straight() const { return straight_; }
  /// At(t_s).center_m of a straight path.
  Eigen::Vector2d CenterOnLine(double t_s) const { return o_.position_m + t_s * o_.velocity_mps; }

 private:
  ObjectState AtOnCurve(double t_s) const;  // turning or accelerating

  ObjectConfig o_;
  bool straight_;
  double v0_ = 0.0, a_ = 0.0, w_ = 0.0;
  double t_stop_ = 0.0;          // when a braking object comes to rest (∞ otherwise)
  double hx_ = 1.0, hy_ = 0.0;   // initial heading, unit
  double inv_w_ = 0.0, a_over_w2_ = 0.0;
};

/// Ground-truth centre of an object at time t_s.
inline Eigen::Vector2d ObjectPosition(const ObjectConfig& o, double t_s) { return ObjectAt(o, t_s).center_m; }

/// SeparationRd (below) as a function of the squared centre distance, to the same bits. It does
/// not decrease as distance2_m2 grows (a square root and two subtractions, each rounded
/// monotonically), so a larger squared distance can never give a smaller R_d.
inline double SeparationRdOfSquared(double distance2_m2, double radius_m, double gamma4_m) {
  return std::sqrt(distance2_m2) - gamma4_m - radius_m;
}

/// R_d = ‖P_Q − P_i‖ − γ4 − λ_i (Eq. 18; docs/model.md, "Emergency evaluation"): the gap between the UAV's anti-object zone and the
/// object's periphery. Negative means collision.
inline double SeparationRd(const Eigen::Vector2d& uav_m, const Eigen::Vector2d& object_m, double radius_m,
                           double gamma4_m) {
  return SeparationRdOfSquared((uav_m - object_m).squaredNorm(), radius_m, gamma4_m);
}

}  // namespace saa::engine
