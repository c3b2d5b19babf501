#pragma once

// Scenario builders shared by the engine tests: open-sky flights with a chosen pilot.

#include <cmath>

#include "engine/angles.h"
#include "engine/config.h"
#include "engine/simulation.h"

namespace saa::testing {

/// No objects; UAV at 2 m altitude starting with `v0` and heading `yaw_deg`, pilot constant `cmd`.
inline engine::Config OpenSky(Eigen::Vector2d v0, Eigen::Vector2d cmd, double duration_s, double yaw_deg = 0.0) {
  engine::Config c;
  c.scenario.objects.clear();
  c.scenario.duration_s = duration_s;
  c.scenario.uav.velocity_mps = v0;
  c.scenario.uav.yaw_deg = yaw_deg;
  c.scenario.pilot.model = engine::PilotModel::kConstant;
  c.scenario.pilot.velocity_mps = cmd;
  return c;
}

/// Flying north at 1.5 m/s, reversed to south at t = 2 s (the sharp turn of docs/model.md, "Controller").
inline engine::Config Reversal(engine::AttitudeFrame frame, double duration_s = 10.0) {
  engine::Config c = OpenSky({1.5, 0.0}, {1.5, 0.0}, duration_s);
  c.control.attitude_frame = frame;
  c.scenario.pilot.model = engine::PilotModel::kSchedule;
  c.scenario.pilot.steps = {{0.0, {1.5, 0.0}}, {2.0, {-1.5, 0.0}}};
  return c;
}

inline double HorizontalSpeed(const engine::StateVector& x) { return std::hypot(x[3], x[4]); }

}  // namespace saa::testing
