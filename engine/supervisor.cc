#include "engine/supervisor.h"

namespace saa::engine {

std::string_view ToString(Mode m) {
  switch (m) {
    case Mode::kPilot: return "PILOT";
    case Mode::kAvoid: return "AVOID";
    case Mode::kCoast: return "COAST";
  }
  return "?";
}

Mode Supervisor::Update(double t_s, bool any_threat, bool any_in_d) {
  if (any_threat) {
    mode_ = Mode::kAvoid;
    hover_since_s_ = -1.0;
    return mode_;
  }
  if (mode_ == Mode::kPilot) return mode_;
  if (any_in_d) {
    mode_ = Mode::kCoast;  // the paper: keep flying the last avoidance command
    hover_since_s_ = -1.0;
    return mode_;
  }
  // Nothing within D any more: hand back.
  if (c_.handback == Handback::kPilot) {
    mode_ = Mode::kPilot;
  } else {
    if (hover_since_s_ < 0.0) hover_since_s_ = t_s;
    mode_ = t_s - hover_since_s_ >= c_.handback_hover_s ? Mode::kPilot : Mode::kCoast;
    if (mode_ == Mode::kPilot) hover_since_s_ = -1.0;
  }
  return mode_;
}

}  // namespace saa::engine
