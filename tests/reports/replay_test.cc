#include "reports/replay.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "runner/executor.h"
#include "sampler/sampler.h"
#include "testing/flight.h"

namespace saa::reports {
namespace {

TEST(Replay, TraceRowsMatchTheSimulationAtTheirTimes) {
  engine::Config c;
  c.scenario.duration_s = 8.0;
  TraceRecorder trace(c);
  const engine::RunMetrics m = RunReplay(c, &trace);
  EXPECT_EQ(trace.rows(), 801u);
  // Row at t = 7.5 s: object 1's R_d column is ~0 (the collision instant).
  std::istringstream lines(trace.csv());
  std::string line;
  std::getline(lines, line);
  const auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::stringstream ss(l);
    for (std::string cell; std::getline(ss, cell, ',');) out.push_back(cell);
    if (!l.empty() && l.back() == ',') out.emplace_back();
    return out;
  };
  const std::vector<std::string> header = split(line);
  // time, state, rotors, command/setpoint, flags, R_d ×2, mode + commanded speed and heading,
  // confirmed count, 5 evaluation cells ×2, 6 track cells ×2
  EXPECT_EQ(header.size(), 1u + 12 + 4 + 7 + 5 + 2 + 3 + 1 + 10 + 12);
  const auto column = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const std::size_t rd1 = column("rd1_m"), trk1_x = column("trk1_x_m");
  ASSERT_LT(rd1, header.size());
  ASSERT_LT(trk1_x, header.size());
  int checked = 0;
  while (std::getline(lines, line)) {
    const std::vector<std::string> cells = split(line);
    ASSERT_EQ(cells.size(), header.size()) << line;
    if (cells[0] == "7.500000") {
      EXPECT_NEAR(std::stod(cells[rd1]), 0.0, 2e-3);  // object 1 touches the anti-object zone
      ASSERT_FALSE(cells[trk1_x].empty());            // and is tracked, 0.1 m from the truth
      EXPECT_NEAR(std::stod(cells[trk1_x]), 30.0 - 3.0 * 7.5, 0.1);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 1);
  EXPECT_TRUE(m.collision());
}

TEST(Replay, SummaryJsonCarriesTheRequiredFields) {
  const engine::Config c;
  const engine::RunMetrics m = RunReplay(c);
  const nlohmann::ordered_json j = ReplaySummaryJson(c, m);
  EXPECT_EQ(j["schema"], "saa.replay");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["collision"], true);
  EXPECT_DOUBLE_EQ(j["min_rd_m"].get<double>(), m.min_rd_m);
  EXPECT_DOUBLE_EQ(j["max_speed_mps"].get<double>(), m.max_speed_mps);
  ASSERT_EQ(j["objects"].size(), 2u);
  EXPECT_DOUBLE_EQ(j["objects"][0]["min_rd_m"].get<double>(), m.objects[0].min_rd_m);
  EXPECT_DOUBLE_EQ(j["objects"][0]["t_min_rd_s"].get<double>(), m.objects[0].t_min_rd_s);
  EXPECT_EQ(j["diverged"], false);
  // The embedded config reproduces the run.
  EXPECT_EQ(engine::ConfigFromJson(nlohmann::json::parse(j["config"].dump()), "embedded"), c);
}

// A replay says why as a campaign would: its record is the campaign's record of the same
// encounter, cause and evidence included, and its text prints the cause.
TEST(Replay, ItsRecordIsTheCampaignsRecordOfTheEncounter) {
  sampler::CampaignConfig c = sampler::DefaultCampaign();
  engine::Config e = sampler::SampleEncounter(c, 25);
  e.avoider.name = "guidance";
  const engine::RunMetrics m = RunReplay(e);
  const runner::EncounterRecord replayed = ReplayRecord(e, m);
  const std::optional<runner::EncounterRecord> flown = runner::RunEncounter(e, 25, 0);
  ASSERT_TRUE(flown);
  EXPECT_EQ(replayed, *flown);
  ASSERT_FALSE(replayed.cause.empty()) << "encounter 25 collides (the README's example)";
  EXPECT_NE(ReplaySummaryText(e, m).find("why: " + replayed.cause), std::string::npos);
  EXPECT_EQ(ReplaySummaryJson(e, m)["record"]["cause"], replayed.cause);
}

TEST(Replay, NoObjectsGivesNullSeparation) {
  const engine::Config c = saa::testing::OpenSky({0, 0}, {1, 0}, 1.0);
  const nlohmann::ordered_json j = ReplaySummaryJson(c, RunReplay(c));
  EXPECT_TRUE(j["min_rd_m"].is_null());
  EXPECT_EQ(j["collision"], false);
}

}  // namespace
}  // namespace saa::reports
