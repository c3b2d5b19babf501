#pragma once

#include <string_view>

namespace saa::engine {

/// Who flies (docs/model.md, "Supervisor").
enum class Mode {
  kPilot,  ///< the pilot's command passes through
  kAvoid,  ///< the avoider's command replaces it
  kCoast,  ///< no threat left but objects remain in D: hold the last avoidance command
};
std::string_view ToString(Mode m);

/// How control returns to the pilot once no object is within D.
enum class Handback {
  kPilot,  ///< at once (the paper)
  kHover,  ///< brake to hover for handback_hover_s first (still COAST), then the pilot
};

struct SupervisorConfig {
  Handback handback = Handback::kPilot;
  double handback_hover_s = 2.0;

  bool operator==(const SupervisorConfig&) const = default;
};

/// The PILOT → AVOID → COAST → PILOT state machine.
class Supervisor {
 public:
  explicit Supervisor(const SupervisorConfig& c) : c_(c) {}
  /// Advances the mode at t_s given whether any track is a threat and any is within D.
  Mode Update(double t_s, bool any_threat, bool any_in_d);
  Mode mode() const { return mode_; }
  /// True while COAST is braking to hover before the hand-back (Handback::kHover).
  bool hovering() const { return hover_since_s_ >= 0.0; }

 private:
  SupervisorConfig c_;
  Mode mode_ = Mode::kPilot;
  double hover_since_s_ = -1.0;
};

}  // namespace saa::engine
