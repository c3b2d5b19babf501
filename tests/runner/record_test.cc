#include "runner/record.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace saa::runner {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

EncounterRecord Awkward() {
  EncounterRecord r;
  r.encounter = 18'446'744'073'709'551'615ULL;  // the largest index
  r.avoider = 2;
  r.outcome = Outcome::kDiverged;
  r.reason = "state not finite at t = 3.5 s \"quoted\"\n";
  r.collision = true;
  r.min_rd_m = kInf;  // an encounter with nothing in it
  r.first_collision_s = std::nan("");
  r.max_speed_in_avoid_mps = std::nextafter(1.5, 2.0);  // one ulp above 1.5
  r.time_in_avoid_s = -0.0;
  r.time_in_coast_s = std::numeric_limits<double>::denorm_min();
  r.interventions = 7, r.mode_changes = -1;
  r.first_trigger_s = 0.1;  // no short binary expansion
  r.solves = 3, r.solver_failures = 1, r.solver_stopped = 2;
  r.solver_statuses = {{"Solve_Succeeded", 2}, {"held_plan", 1}};
  r.solve_time_mean_us = 1.0 / 3.0, r.solve_time_max_us = 1e300;
  r.simulated_s = 29.999999999999996;
  r.object = 3, r.mode_at_contact = "COAST", r.object_class = "car \"big\"", r.pilot = "careless";
  r.first_in_view_s = 0.1, r.first_return_s = -0.0, r.last_confirmed_s = kInf, r.escape_speed_mps = kInf;
  r.bearing_at_contact_deg = std::nextafter(180.0, 0.0), r.time_in_omega_s = 1.0 / 3.0, r.omega_depth_m = 1e-300;
  r.tracked_at_contact = true, r.cause = "track_lost", r.cause_detail = "in_view";
  return r;
}

TEST(Record, TheWireCarriesEveryBitIncludingInfinitiesNansAndTheSignOfZero) {
  const EncounterRecord r = Awkward();
  const EncounterRecord back = RecordFromWire(RecordToWire(r));
  EXPECT_EQ(back, r);
  EXPECT_TRUE(std::isinf(back.min_rd_m));
  EXPECT_TRUE(std::signbit(back.time_in_avoid_s));
  EXPECT_EQ(back.solve_time_mean_us, r.solve_time_mean_us) << "solve times too, which equality leaves out";
  EXPECT_EQ(back.solve_time_max_us, r.solve_time_max_us);
  EXPECT_THROW(RecordFromWire("[1, 2]"), std::exception);
  EXPECT_THROW(RecordFromWire("not json"), std::exception);
}

TEST(Record, JsonKeepsFiniteValuesExactlyAndWritesNonFiniteOnesAsNull) {
  EncounterRecord r = Awkward();
  const std::vector<std::string> avoiders = {"none", "guidance", "field"};
  const nlohmann::ordered_json j = RecordToJson(r, avoiders);
  EXPECT_EQ(j["avoider"], "field");
  EXPECT_EQ(j["outcome"], "diverged");
  EXPECT_TRUE(j["min_rd_m"].is_null());
  const EncounterRecord back = RecordFromJson(nlohmann::json::parse(j.dump()), avoiders);
  EXPECT_TRUE(std::isnan(back.min_rd_m)) << "JSON has no infinity: a report reads it as no value";
  r.min_rd_m = back.min_rd_m;
  r.last_confirmed_s = r.escape_speed_mps = std::nan("");
  EXPECT_EQ(back, r);
}

// A record of saa 0.3.0 has no cause and names the mode at a collision mode_at_collision; one
// of saa before 0.3.0 has no critical object either. Both are read, the rest at its defaults.
TEST(Record, RecordsOfEarlierVersionsAreRead) {
  nlohmann::json j = nlohmann::json::parse(RecordToJson(Awkward(), {"none", "guidance", "field"}).dump());
  for (const char* key : {"object_class",
                          "pilot",
                          "cause",
                          "cause_detail",
                          "first_in_view_s",
                          "first_return_s",
                          "last_confirmed_s",
                          "approach_bearing_deg",
                          "object_speed_at_threat_mps",
                          "relative_speed_at_threat_mps",
                          "bearing_at_threat_deg",
                          "object_speed_at_contact_mps",
                          "relative_speed_at_contact_mps",
                          "bearing_at_contact_deg",
                          "time_in_omega_s",
                          "time_in_a_s",
                          "time_in_c_s",
                          "omega_depth_m",
                          "escape_speed_mps",
                          "first_fallback_s",
                          "tracked_at_contact",
                          "in_view_at_contact"}) {
    ASSERT_EQ(j.erase(key), 1u) << key;
  }
  j.erase("mode_at_contact");
  j["mode_at_collision"] = "AVOID";
  const EncounterRecord v030 = RecordFromJson(j, {"none", "guidance", "field"});
  EXPECT_EQ(v030.object, 3);
  EXPECT_EQ(v030.mode_at_contact, "AVOID");
  EXPECT_TRUE(v030.cause.empty());
  EXPECT_FALSE(v030.tracked_at_contact);
  EXPECT_TRUE(std::isnan(v030.escape_speed_mps));
  for (const char* key : {"object", "object_closest_s", "first_in_range_s", "first_confirmed_s", "first_threat_s",
                          "tracked_share", "warning_time_s", "mode_at_collision"}) {
    ASSERT_EQ(j.erase(key), 1u) << key;
  }
  const EncounterRecord v020 = RecordFromJson(j, {"none", "guidance", "field"});
  EXPECT_EQ(v020.object, 0);
  EXPECT_TRUE(v020.mode_at_contact.empty());
}

TEST(Record, AnOutcomeIsOneOfThreeNamesAndAnyOtherIsRefused) {
  for (const Outcome o : {Outcome::kOk, Outcome::kDiverged, Outcome::kError}) EXPECT_EQ(ParseOutcome(ToString(o)), o);
  EXPECT_FALSE(ParseOutcome("OK").has_value());
  EXPECT_FALSE(ParseOutcome("").has_value());
  nlohmann::json j = nlohmann::json::parse(RecordToJson(EncounterRecord{}, {"none"}).dump());
  j["outcome"] = "crashed";
  try {
    RecordFromJson(j, {"none"});
    FAIL() << "an unknown outcome was read";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("\"crashed\" is not one of ok, diverged, error"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace saa::runner
