#pragma once

// What one flight leaves behind: the record of one avoider through one encounter, the unit
// every executor returns, every journal keeps and every aggregate sums.

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace saa::runner {

/// How a run ended. A diverged run still has metrics up to the divergence; an errored run
/// (an exception while building or flying it) has none. Neither is ever dropped.
enum class Outcome { kOk, kDiverged, kError };

/// "ok", "diverged" or "error": the names records and reports write.
std::string_view ToString(Outcome o);
/// The outcome of that name; nullopt for any other text.
std::optional<Outcome> ParseOutcome(std::string_view name);

/// One avoider's flight through one encounter: the metrics of docs/model.md, "Metrics".
struct EncounterRecord {
  std::uint64_t encounter = 0;
  int avoider = 0;  ///< index into the campaign's avoiders
  Outcome outcome = Outcome::kOk;
  std::string reason;  ///< why, for diverged and error
  bool collision = false;
  double min_rd_m = std::numeric_limits<double>::quiet_NaN();
  double first_collision_s = std::numeric_limits<double>::quiet_NaN();
  double max_speed_in_avoid_mps = std::numeric_limits<double>::quiet_NaN();  ///< NaN: never in AVOID
  double time_in_avoid_s = 0.0, time_in_coast_s = 0.0;
  /// How far the stack took the UAV from the pilot's intended path (engine::AvoidanceMetrics);
  /// NaN for an error record and for the records of saa before 0.7.0.
  double path_deviation_m = std::numeric_limits<double>::quiet_NaN();
  std::int64_t interventions = 0, mode_changes = 0;
  double first_trigger_s = std::numeric_limits<double>::quiet_NaN();
  std::int64_t solves = 0, solver_failures = 0;  ///< failures: solves that used the avoider's fallback
  std::int64_t solver_stopped = 0;               ///< solves stopped at an effort limit (best point used)
  /// The avoider's raw solver statuses (e.g. Ipopt's) with their counts, those seen only.
  std::vector<std::pair<std::string, std::int64_t>> solver_statuses;
  double solve_time_mean_us = 0.0, solve_time_max_us = 0.0;
  double simulated_s = 0.0;
  // The run's critical object and what the stack knew of it (docs/outputs.md, "Records"): the
  // first object to collide, else the one that came closest (set min R_d).
  int object = 0;                                                       ///< 1-based, config order; 0: no object
  double object_closest_s = std::numeric_limits<double>::quiet_NaN();   ///< when it came closest
  double first_in_range_s = std::numeric_limits<double>::quiet_NaN();   ///< its periphery within LIDAR range
  double first_confirmed_s = std::numeric_limits<double>::quiet_NaN();  ///< first held by a confirmed track
  double first_threat_s = std::numeric_limits<double>::quiet_NaN();     ///< first a threat: the alert
  double tracked_share = std::numeric_limits<double>::quiet_NaN();      ///< of its perception cycles in range, tracked
  /// Warning: the first collision's time (or, without one, the closest approach's) minus the
  /// alert's; NaN when it never became a threat.
  double warning_time_s = std::numeric_limits<double>::quiet_NaN();
  /// Its contact is its first collision, or without one its closest approach. The mode flying
  /// into it: PILOT, AVOID or COAST; empty without an object.
  std::string mode_at_contact;
  std::string object_class;  ///< its label in the encounter ("car", "static", …); empty: unlabelled
  std::string pilot;         ///< the pilot's label ("constant", "careless", …); empty: unlabelled
  double first_in_view_s = std::numeric_limits<double>::quiet_NaN();   ///< in range and in the field of view
  double first_return_s = std::numeric_limits<double>::quiet_NaN();    ///< its first LIDAR return
  double last_confirmed_s = std::numeric_limits<double>::quiet_NaN();  ///< last held by a confirmed track before the contact
  bool tracked_at_contact = false;  ///< held by a confirmed track at the last perception cycle before the contact
  bool in_view_at_contact = false;  ///< in range and in the field of view then
  double approach_bearing_deg = std::numeric_limits<double>::quiet_NaN();  ///< its bearing when first in range
  // Ground truth at the alert and at the contact: the object's speed, its speed relative to the
  // UAV, and its bearing from the UAV's nose (degrees, positive to the right).
  double object_speed_at_threat_mps = std::numeric_limits<double>::quiet_NaN();
  double relative_speed_at_threat_mps = std::numeric_limits<double>::quiet_NaN();
  double bearing_at_threat_deg = std::numeric_limits<double>::quiet_NaN();
  double object_speed_at_contact_mps = std::numeric_limits<double>::quiet_NaN();
  double relative_speed_at_contact_mps = std::numeric_limits<double>::quiet_NaN();
  double bearing_at_contact_deg = std::numeric_limits<double>::quiet_NaN();
  double time_in_omega_s = 0.0, time_in_a_s = 0.0, time_in_c_s = 0.0;  ///< ground truth, in the UAV's zones
  double omega_depth_m = 0.0;                                          ///< how far inside Ω it came: max(0, −its min R_d)
  /// The least speed that, held from the alert, keeps clear of its straight path until the run
  /// ends (docs/failures.md, "Escapable"); NaN without an alert.
  double escape_speed_mps = std::numeric_limits<double>::quiet_NaN();
  double first_fallback_s = std::numeric_limits<double>::quiet_NaN();  ///< the avoider's first fallback
  /// Why it failed (runner/cause.h), for a run that counts as a collision or is a near miss;
  /// empty for the others.
  std::string cause, cause_detail;

  /// Every field but the solve times, which are wall-clock measurements; NaN equals NaN.
  bool operator==(const EncounterRecord&) const;
  /// Counts against its avoider: it collided, or it diverged or failed, so nobody can say it
  /// did not (docs/concepts.md, "How runs count").
  bool CountsAsCollision() const { return collision || outcome != Outcome::kOk; }
};

/// The fields that tell why a run failed (docs/outputs.md, "Records"), after mode_at_contact, in
/// the order records, journals, the wire and the Python package's record arrays write them.
/// Absent from the records of saa before 0.4.0, and then read as their defaults.
struct StringField {
  const char* name;
  std::string EncounterRecord::*member;
};
inline constexpr StringField kCauseStrings[] = {{"object_class", &EncounterRecord::object_class},
                                                {"pilot", &EncounterRecord::pilot},
                                                {"cause", &EncounterRecord::cause},
                                                {"cause_detail", &EncounterRecord::cause_detail}};
struct DoubleField {
  const char* name;
  double EncounterRecord::*member;
};
inline constexpr DoubleField kCauseDoubles[] = {
    {"first_in_view_s", &EncounterRecord::first_in_view_s},
    {"first_return_s", &EncounterRecord::first_return_s},
    {"last_confirmed_s", &EncounterRecord::last_confirmed_s},
    {"approach_bearing_deg", &EncounterRecord::approach_bearing_deg},
    {"object_speed_at_threat_mps", &EncounterRecord::object_speed_at_threat_mps},
    {"relative_speed_at_threat_mps", &EncounterRecord::relative_speed_at_threat_mps},
    {"bearing_at_threat_deg", &EncounterRecord::bearing_at_threat_deg},
    {"object_speed_at_contact_mps", &EncounterRecord::object_speed_at_contact_mps},
    {"relative_speed_at_contact_mps", &EncounterRecord::relative_speed_at_contact_mps},
    {"bearing_at_contact_deg", &EncounterRecord::bearing_at_contact_deg},
    {"time_in_omega_s", &EncounterRecord::time_in_omega_s},
    {"time_in_a_s", &EncounterRecord::time_in_a_s},
    {"time_in_c_s", &EncounterRecord::time_in_c_s},
    {"omega_depth_m", &EncounterRecord::omega_depth_m},
    {"escape_speed_mps", &EncounterRecord::escape_speed_mps},
    {"first_fallback_s", &EncounterRecord::first_fallback_s}};
struct BoolField {
  const char* name;
  bool EncounterRecord::*member;
};
inline constexpr BoolField kCauseBools[] = {{"tracked_at_contact", &EncounterRecord::tracked_at_contact},
                                            {"in_view_at_contact", &EncounterRecord::in_view_at_contact}};

/// A report number: null when not finite (JSON has no NaN or infinity).
nlohmann::ordered_json NumberOrNull(double v);

/// {status: count, ...} of an avoider's raw solver statuses, as replays, records and reports write them.
nlohmann::ordered_json SolverStatusesJson(const std::vector<std::pair<std::string, std::int64_t>>& statuses);

/// The record as records files and journals write it, the avoider by its name in `avoiders`.
nlohmann::ordered_json RecordToJson(const EncounterRecord& r, const std::vector<std::string>& avoiders);
/// Reads RecordToJson's object back; throws std::exception naming the field that is wrong.
EncounterRecord RecordFromJson(const nlohmann::json& j, const std::vector<std::string>& avoiders);

/// The record as one exact line of text, for messages between processes: every double is
/// written in hexadecimal, so an infinite min R_d (an encounter with nothing in it) and every
/// last bit survive, and the avoider is its index.
std::string RecordToWire(const EncounterRecord& r);
/// Reads RecordToWire's text back; throws std::exception when it is not one.
EncounterRecord RecordFromWire(std::string_view text);

}  // namespace saa::runner
