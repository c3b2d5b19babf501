#include "reports/replay.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reports/atomic_file.h"
#include "testing/flight.h"

namespace saa::reports {
namespace {

TEST(AtomicFile, ReplacesContentAndLeavesNoTemporary) {
  const std::string dir = ::testing::TempDir() + "/atomic";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/report.json";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_EQ(s.str(), "second");
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  EXPECT_THROW(WriteFileAtomically(dir + "/missing/report.json", "x"), std::runtime_error);
}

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
  const auto fields = [](const std::string& l) { return std::count(l.begin(), l.end(), ',') + 1; };
  const auto header_fields = fields(line);
  EXPECT_EQ(header_fields, 1 + 12 + 4 + 7 + 5 + 2);  // time, state, rotors, command/setpoint, flags, R_d
  while (std::getline(lines, line)) {
    ASSERT_EQ(fields(line), header_fields) << line;
    if (line.rfind("7.500000,", 0) != 0) continue;
    const double rd1 = std::stod(line.substr(line.find_last_of(',', line.find_last_of(',') - 1) + 1));
    EXPECT_NEAR(rd1, 0.0, 2e-3);
  }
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

TEST(Replay, NoObjectsGivesNullSeparation) {
  const engine::Config c = saa::testing::OpenSky({0, 0}, {1, 0}, 1.0);
  const nlohmann::ordered_json j = ReplaySummaryJson(c, RunReplay(c));
  EXPECT_TRUE(j["min_rd_m"].is_null());
  EXPECT_EQ(j["collision"], false);
}

}  // namespace
}  // namespace saa::reports
