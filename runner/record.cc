#include "runner/record.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <stdexcept>

#include "engine/names.h"

namespace saa::runner {

using json = nlohmann::ordered_json;

namespace {

double NumberOrNan(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN(); }
bool SameDouble(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

constexpr engine::Names<Outcome, 3> kOutcomes(
    {{{Outcome::kOk, "ok"}, {Outcome::kDiverged, "diverged"}, {Outcome::kError, "error"}}});

// Doubles on the wire: hexadecimal, exact, and "inf" or "nan" when so.
std::string Hex(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}
double FromHex(const nlohmann::json& j) {
  const std::string text = j.get<std::string>();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) throw std::invalid_argument("\"" + text + "\" is not a number");
  return v;
}

constexpr std::size_t kWireFields = 29 + std::size(kCauseStrings) + std::size(kCauseDoubles) + std::size(kCauseBools);

// An empty string is written as null.
json StringOrNull(const std::string& s) { return s.empty() ? json(nullptr) : json(s); }
std::string StringOrEmpty(const nlohmann::json& j) { return j.is_null() ? std::string() : j.get<std::string>(); }

}  // namespace

std::string_view ToString(Outcome o) { return kOutcomes.Of(o); }

std::optional<Outcome> ParseOutcome(std::string_view name) { return kOutcomes.Find(name); }

bool EncounterRecord::operator==(const EncounterRecord& o) const {
  return encounter == o.encounter && avoider == o.avoider && outcome == o.outcome && reason == o.reason &&
         collision == o.collision && SameDouble(min_rd_m, o.min_rd_m) && SameDouble(first_collision_s, o.first_collision_s) &&
         SameDouble(max_speed_in_avoid_mps, o.max_speed_in_avoid_mps) && time_in_avoid_s == o.time_in_avoid_s &&
         time_in_coast_s == o.time_in_coast_s && SameDouble(path_deviation_m, o.path_deviation_m) &&
         interventions == o.interventions && mode_changes == o.mode_changes && SameDouble(first_trigger_s, o.first_trigger_s) &&
         solves == o.solves && solver_failures == o.solver_failures && solver_stopped == o.solver_stopped &&
         solver_statuses == o.solver_statuses && simulated_s == o.simulated_s && object == o.object &&
         SameDouble(object_closest_s, o.object_closest_s) && SameDouble(first_in_range_s, o.first_in_range_s) &&
         SameDouble(first_confirmed_s, o.first_confirmed_s) && SameDouble(first_threat_s, o.first_threat_s) &&
         SameDouble(tracked_share, o.tracked_share) && SameDouble(warning_time_s, o.warning_time_s) &&
         mode_at_contact == o.mode_at_contact &&
         std::all_of(std::begin(kCauseStrings), std::end(kCauseStrings),
                     [&](const StringField& f) { return this->*f.member == o.*f.member; }) &&
         std::all_of(std::begin(kCauseDoubles), std::end(kCauseDoubles),
                     [&](const DoubleField& f) { return SameDouble(this->*f.member, o.*f.member); }) &&
         std::all_of(std::begin(kCauseBools), std::end(kCauseBools),
                     [&](const BoolField& f) { return this->*f.member == o.*f.member; });
  // Solve times are wall-clock measurements: deliberately not part of equality.
}

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json SolverStatusesJson(const std::vector<std::pair<std::string, std::int64_t>>& statuses) {
  json j = json::object();
  for (const auto& [status, count] : statuses) j[status] = count;
  return j;
}

json RecordToJson(const EncounterRecord& r, const std::vector<std::string>& avoiders) {
  json j = {{"encounter", r.encounter},
            {"avoider", avoiders.at(static_cast<std::size_t>(r.avoider))},
            {"outcome", std::string(ToString(r.outcome))},
            {"reason", r.reason},
            {"collision", r.collision},
            {"min_rd_m", NumberOrNull(r.min_rd_m)},
            {"first_collision_s", NumberOrNull(r.first_collision_s)},
            {"max_speed_in_avoid_mps", NumberOrNull(r.max_speed_in_avoid_mps)},
            {"time_in_avoid_s", r.time_in_avoid_s},
            {"time_in_coast_s", r.time_in_coast_s},
            {"path_deviation_m", NumberOrNull(r.path_deviation_m)},
            {"interventions", r.interventions},
            {"mode_changes", r.mode_changes},
            {"first_trigger_s", NumberOrNull(r.first_trigger_s)},
            {"solves", r.solves},
            {"solver_failures", r.solver_failures},
            {"solver_stopped", r.solver_stopped},
            {"solver_statuses", SolverStatusesJson(r.solver_statuses)},
            {"solve_time_mean_us", r.solve_time_mean_us},
            {"solve_time_max_us", r.solve_time_max_us},
            {"simulated_s", r.simulated_s},
            {"object", r.object},
            {"object_closest_s", NumberOrNull(r.object_closest_s)},
            {"first_in_range_s", NumberOrNull(r.first_in_range_s)},
            {"first_confirmed_s", NumberOrNull(r.first_confirmed_s)},
            {"first_threat_s", NumberOrNull(r.first_threat_s)},
            {"tracked_share", NumberOrNull(r.tracked_share)},
            {"warning_time_s", NumberOrNull(r.warning_time_s)},
            {"mode_at_contact", StringOrNull(r.mode_at_contact)}};
  for (const StringField& f : kCauseStrings) j[f.name] = StringOrNull(r.*f.member);
  for (const DoubleField& f : kCauseDoubles) j[f.name] = NumberOrNull(r.*f.member);
  for (const BoolField& f : kCauseBools) j[f.name] = r.*f.member;
  return j;
}

namespace {

Outcome OutcomeFromJson(const nlohmann::json& j) {
  const std::string name = j.get<std::string>();
  const std::optional<Outcome> o = ParseOutcome(name);
  if (!o) throw std::runtime_error("\"outcome\" \"" + name + "\" is not one of " + kOutcomes.Choices());
  return *o;
}

}  // namespace

EncounterRecord RecordFromJson(const nlohmann::json& j, const std::vector<std::string>& avoiders) {
  EncounterRecord r;
  if (!j.at("encounter").is_number_unsigned()) throw std::runtime_error("\"encounter\" must be an integer >= 0");
  r.encounter = j.at("encounter").get<std::uint64_t>();
  const auto it = std::find(avoiders.begin(), avoiders.end(), j.at("avoider").get<std::string>());
  if (it == avoiders.end()) throw std::runtime_error("record names an avoider not in the campaign");
  r.avoider = static_cast<int>(it - avoiders.begin());
  r.outcome = OutcomeFromJson(j.at("outcome"));
  r.reason = j.at("reason").get<std::string>();
  r.collision = j.at("collision").get<bool>();
  r.min_rd_m = NumberOrNan(j.at("min_rd_m"));
  r.first_collision_s = NumberOrNan(j.at("first_collision_s"));
  r.max_speed_in_avoid_mps = NumberOrNan(j.at("max_speed_in_avoid_mps"));
  r.time_in_avoid_s = j.at("time_in_avoid_s").get<double>();
  r.time_in_coast_s = j.at("time_in_coast_s").get<double>();
  // Absent from the records and journals of saa before 0.7.0.
  if (j.contains("path_deviation_m")) r.path_deviation_m = NumberOrNan(j.at("path_deviation_m"));
  r.interventions = j.at("interventions").get<std::int64_t>();
  r.mode_changes = j.at("mode_changes").get<std::int64_t>();
  r.first_trigger_s = NumberOrNan(j.at("first_trigger_s"));
  r.solves = j.at("solves").get<std::int64_t>();
  r.solver_failures = j.at("solver_failures").get<std::int64_t>();
  r.solver_stopped = j.at("solver_stopped").get<std::int64_t>();
  for (const auto& [name, count] : j.at("solver_statuses").items())
    r.solver_statuses.emplace_back(name, count.get<std::int64_t>());
  r.solve_time_mean_us = j.at("solve_time_mean_us").get<double>();
  r.solve_time_max_us = j.at("solve_time_max_us").get<double>();
  r.simulated_s = j.at("simulated_s").get<double>();
  // The critical object's milestones: absent from the records and journals of saa before 0.3.0.
  if (j.contains("object")) {
    r.object = j.at("object").get<int>();
    r.object_closest_s = NumberOrNan(j.at("object_closest_s"));
    r.first_in_range_s = NumberOrNan(j.at("first_in_range_s"));
    r.first_confirmed_s = NumberOrNan(j.at("first_confirmed_s"));
    r.first_threat_s = NumberOrNan(j.at("first_threat_s"));
    r.tracked_share = NumberOrNan(j.at("tracked_share"));
    r.warning_time_s = NumberOrNan(j.at("warning_time_s"));
    // saa 0.3.0 wrote the mode at a collision only, under another name.
    r.mode_at_contact = StringOrEmpty(j.contains("mode_at_contact") ? j.at("mode_at_contact") : j.at("mode_at_collision"));
  }
  if (j.contains("cause")) {
    for (const StringField& f : kCauseStrings) r.*f.member = StringOrEmpty(j.at(f.name));
    for (const DoubleField& f : kCauseDoubles) r.*f.member = NumberOrNan(j.at(f.name));
    for (const BoolField& f : kCauseBools) r.*f.member = j.at(f.name).get<bool>();
  }
  return r;
}

std::string RecordToWire(const EncounterRecord& r) {
  json statuses = json::array();
  for (const auto& [status, count] : r.solver_statuses) statuses.push_back({status, count});
  json wire = json::array({r.encounter,
                           r.avoider,
                           std::string(ToString(r.outcome)),
                           r.reason,
                           r.collision,
                           Hex(r.min_rd_m),
                           Hex(r.first_collision_s),
                           Hex(r.max_speed_in_avoid_mps),
                           Hex(r.time_in_avoid_s),
                           Hex(r.time_in_coast_s),
                           r.interventions,
                           r.mode_changes,
                           Hex(r.first_trigger_s),
                           r.solves,
                           r.solver_failures,
                           r.solver_stopped,
                           statuses,
                           Hex(r.solve_time_mean_us),
                           Hex(r.solve_time_max_us),
                           Hex(r.simulated_s),
                           r.object,
                           Hex(r.object_closest_s),
                           Hex(r.first_in_range_s),
                           Hex(r.first_confirmed_s),
                           Hex(r.first_threat_s),
                           Hex(r.tracked_share),
                           Hex(r.warning_time_s),
                           r.mode_at_contact});
  for (const StringField& f : kCauseStrings) wire.push_back(r.*f.member);
  for (const DoubleField& f : kCauseDoubles) wire.push_back(Hex(r.*f.member));
  for (const BoolField& f : kCauseBools) wire.push_back(r.*f.member);
  wire.push_back(Hex(r.path_deviation_m));
  return wire.dump();
}

EncounterRecord RecordFromWire(std::string_view text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  if (!j.is_array() || j.size() != kWireFields) throw std::invalid_argument("not a record on the wire");
  EncounterRecord r;
  r.encounter = j[0].get<std::uint64_t>();
  r.avoider = j[1].get<int>();
  r.outcome = OutcomeFromJson(j[2]);
  r.reason = j[3].get<std::string>();
  r.collision = j[4].get<bool>();
  r.min_rd_m = FromHex(j[5]), r.first_collision_s = FromHex(j[6]), r.max_speed_in_avoid_mps = FromHex(j[7]);
  r.time_in_avoid_s = FromHex(j[8]), r.time_in_coast_s = FromHex(j[9]);
  r.interventions = j[10].get<std::int64_t>(), r.mode_changes = j[11].get<std::int64_t>();
  r.first_trigger_s = FromHex(j[12]);
  r.solves = j[13].get<std::int64_t>(), r.solver_failures = j[14].get<std::int64_t>(),
  r.solver_stopped = j[15].get<std::int64_t>();
  for (const nlohmann::json& s : j[16]) r.solver_statuses.emplace_back(s.at(0).get<std::string>(), s.at(1).get<std::int64_t>());
  r.solve_time_mean_us = FromHex(j[17]), r.solve_time_max_us = FromHex(j[18]), r.simulated_s = FromHex(j[19]);
  r.object = j[20].get<int>();
  r.object_closest_s = FromHex(j[21]), r.first_in_range_s = FromHex(j[22]), r.first_confirmed_s = FromHex(j[23]);
  r.first_threat_s = FromHex(j[24]), r.tracked_share = FromHex(j[25]), r.warning_time_s = FromHex(j[26]);
  r.mode_at_contact = j[27].get<std::string>();
  std::size_t at = 28;
  for (const StringField& f : kCauseStrings) r.*f.member = j[at++].get<std::string>();
  for (const DoubleField& f : kCauseDoubles) r.*f.member = FromHex(j[at++]);
  for (const BoolField& f : kCauseBools) r.*f.member = j[at++].get<bool>();
  r.path_deviation_m = FromHex(j[at++]);
  return r;
}

}  // namespace saa::runner
