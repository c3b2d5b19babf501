#pragma once

// Why a run failed: one cause for every collision, failed run and near miss, from one ordered
// decision list over the evidence in its record (docs/failures.md). The first rule that applies
// names the cause; each asks what would have had to change for the run to pass.

#include <optional>
#include <string_view>

#include "engine/simulation.h"
#include "runner/record.h"

namespace saa::runner {

/// The decision list, in its order (docs/failures.md, "The decision list").
enum class Cause {
  kSolver,        ///< the run diverged or raised an error, or the avoider fell back before the contact
  kNeverTracked,  ///< no confirmed track of the object before the contact
  kTrackLost,     ///< tracked, then no longer at the contact
  kNoAlert,       ///< tracked, but never a threat before the contact
  kUnescapable,   ///< at the alert, no velocity within r_max keeps clear of the object's straight path
  kCoast,         ///< contact while the supervisor COASTed on a held command
  kReleased,      ///< contact while the pilot flew again: the evaluation had released the threat
  kAvoider,       ///< tracked, alerted in time, escapable, in AVOID: the avoider's own failure
};
inline constexpr int kCauses = 8;

/// "solver", "never_tracked", …: the names records and reports write.
std::string_view ToString(Cause c);
std::optional<Cause> ParseCause(std::string_view name);

/// The least horizontal speed that, held constant by the UAV from the snapshot's instant on,
/// keeps its centre more than γ4 + λ + margin from the object's centre while the object flies
/// straight on at its velocity then, over `horizon_s` (∞ allowed). 0 when hovering already
/// does; +∞ when the object is that close already. Exact: the distance in velocity space from
/// "hover" to the border of the truncated velocity obstacle (a cone, cut by a disc).
double EscapeSpeed(const engine::Snapshot& at, double gamma4_m, double margin_m, double horizon_s);

/// Whether the record is one a cause is given to: it counts as a collision, or it is a near
/// miss (0 <= min R_d < near_miss_m).
bool NeedsCause(const EncounterRecord& r, double near_miss_m);

/// The cause of a record that needs one, and its detail ("" when the cause has none): for
/// solver "diverged", "error" or "fallback"; for never_tracked "out_of_range", "blind_sector",
/// "no_returns" or "unconfirmed"; for track_lost "blind_sector" or "in_view". `r_max_mps` is the
/// speed bound the avoider flew with.
struct CauseFinding {
  Cause cause = Cause::kAvoider;
  std::string_view detail;
};
CauseFinding Attribute(const EncounterRecord& r, double r_max_mps);

}  // namespace saa::runner
