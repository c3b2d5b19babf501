#include "engine/pilot.h"

namespace saa::engine {

Eigen::Vector2d PilotCommand(const PilotConfig& p, double t_s) {
  switch (p.model) {
    case PilotModel::kConstant:
      return p.velocity_mps;
    case PilotModel::kSchedule: {
      Eigen::Vector2d v = Eigen::Vector2d::Zero();
      for (const PilotStep& s : p.steps) {  // few steps; sorted at validation
        if (s.t_s > t_s) break;
        v = s.velocity_mps;
      }
      return v;
    }
  }
  return Eigen::Vector2d::Zero();
}

}  // namespace saa::engine
