#pragma once

#include <span>

#include <Eigen/Core>

#include "engine/scenario.h"

namespace saa::engine {

/// Ground-truth centre of an object at time t_s (constant-velocity motion).
inline Eigen::Vector2d ObjectPosition(const ObjectConfig& o, double t_s) {
  return o.position_m + t_s * o.velocity_mps;
}

/// R_d = ‖P_Q − P_i‖ − γ4 − λ_i (SPEC §5): the gap between the UAV's anti-object zone and the
/// object's periphery. Negative means collision.
inline double SeparationRd(const Eigen::Vector2d& uav_m, const Eigen::Vector2d& object_m, double radius_m,
                           double gamma4_m) {
  return (uav_m - object_m).norm() - gamma4_m - radius_m;
}

}  // namespace saa::engine
