#pragma once

// Why an avoider's runs failed, summed (docs/failures.md): its causes, the collision rate broken
// down by what drives it, and the distributions of warning time and depth into Ω. Every part
// takes a weight per run and merges exactly, as the rest of an aggregate does.

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "reports/histogram.h"
#include "reports/statistics.h"
#include "runner/record.h"

namespace saa::reports {

/// The runs of one group (a cause, an object class, a pilot, an approach sector): how many, how
/// many of them count as collisions, how many are near misses, and their weights.
struct Tally {
  std::uint64_t runs = 0, collisions = 0, near_misses = 0;
  std::uint64_t induced = 0;  ///< of the collisions: the pilot alone, on the same encounter, did not collide
  ExactSum weight, collision_weight, near_miss_weight;
  void Add(bool collision, bool near_miss, double weight);
  void Merge(const Tally& o);
};
using Tallies = std::map<std::string, Tally>;

/// The approach sector of a bearing from the nose (degrees, positive to the right): "ahead",
/// "ahead_right", "right", "behind_right", "behind", "behind_left", "left", "ahead_left", 45°
/// each, centred on their direction; "never_in_range" for NaN.
std::string ApproachSector(double bearing_deg);

struct FailureAggregate {
  /// By cause: every counted collision and near miss ("unattributed": a record of saa before
  /// 0.4.0, which gave none).
  Tallies causes;
  Tallies cause_details;  ///< by "cause/detail", for the causes that have details
  Tallies by_class;       ///< every run, by its critical object's label ("": unlabelled; "no_object")
  Tallies by_pilot;       ///< every run, by its pilot's label
  Tallies by_sector;      ///< every run, by its critical object's approach sector
  /// Counted collisions: warning time (contact minus alert, those with an alert) and how far
  /// into Ω the critical object came.
  Histogram warning_time_s{-5.0, 0.1, 650};  // −5 … 60 s in 0.1 s bins
  Histogram omega_depth_m{0.0, 0.01, 1000};  // 0 … 10 m in 1 cm bins
  std::uint64_t collisions_without_alert = 0;

  void Add(const runner::EncounterRecord& r, bool counted, bool near_miss, double weight);
  /// The pilot alone did not collide on r's encounter, and r counts as a collision.
  void NoteInduced(const runner::EncounterRecord& r);
  void Merge(const FailureAggregate& o);
};

/// Writes the failure parts of an avoider's entry into `entry`: "causes", "breakdowns",
/// "warning_time_s" and "omega_depth_m". `counted` is the avoider's counted collisions, `runs`
/// its runs; weighted entries carry each group's rates under p too.
void AddFailuresJson(const FailureAggregate& f, std::uint64_t runs, std::uint64_t counted, bool weighted,
                     nlohmann::ordered_json& entry);
/// Reads them back from an unweighted entry; throws std::runtime_error "POINTER: reason".
FailureAggregate FailuresFromJson(const nlohmann::json& entry, const std::string& at);

}  // namespace saa::reports
