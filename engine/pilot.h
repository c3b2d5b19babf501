#pragma once

#include <Eigen/Core>

#include "engine/scenario.h"

namespace saa::engine {

/// The pilot's horizontal velocity command at time t_s. Pure function of the config and time.
Eigen::Vector2d PilotCommand(const PilotConfig& p, double t_s);

}  // namespace saa::engine
