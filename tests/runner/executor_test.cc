#include "runner/executor.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "avoiders/avoider.h"
#include "engine/simulation.h"
#include "runner/campaign.h"
#include "runner/ranges.h"
#include "testing/files.h"
#include "testing/probe_campaign.h"

namespace saa::runner {
namespace {

using saa::testing::ProbeBatch;
using saa::testing::ProbeCampaign;

// Solve times are wall-clock: equality leaves them out (EncounterRecord::operator==).

// The paper's scenario (the built-in config) with ground truth: the pilot alone flies into
// object 1, which becomes a threat at the first 5 ms evaluation after the analytic t1 = 3.112 s
// (docs/paper.md); object 2 passes 15 m clear.
TEST(Executor, ARecordNamesItsCriticalObjectAndWhatTheStackKnewOfIt) {
  engine::Config paper;
  paper.perception.mode = engine::PerceptionMode::kGroundTruth;
  paper.avoider.name = "none";
  const std::optional<EncounterRecord> alone = RunEncounter(paper, 0, 0);
  ASSERT_TRUE(alone && alone->collision);
  EXPECT_EQ(alone->object, 1);
  EXPECT_GE(alone->first_threat_s, 3.112);
  EXPECT_LT(alone->first_threat_s, 3.112 + 0.005 + 1e-9);
  EXPECT_DOUBLE_EQ(alone->warning_time_s, alone->first_collision_s - alone->first_threat_s);
  // Ground truth holds every object from the start, in LIDAR range or not; object 1 starts just
  // beyond the LIDAR's 30 m and is within it well before it becomes a threat.
  EXPECT_EQ(alone->first_confirmed_s, 0.0);
  EXPECT_GT(alone->first_in_range_s, 0.0);
  EXPECT_LT(alone->first_in_range_s, alone->first_threat_s);
  EXPECT_EQ(alone->mode_at_contact, "AVOID") << "alerted, but the pilot alone keeps flying";
  EXPECT_GT(alone->object_closest_s, alone->first_collision_s) << "it goes deepest after it first touches";
  EXPECT_GT(alone->tracked_share, 0.9) << "ground truth holds every object in range";
  // The guidance law misses both: the record then names the closer one, and its warning runs
  // to the closest approach.
  paper.avoider.name = "guidance";
  const std::optional<EncounterRecord> avoided = RunEncounter(paper, 0, 1);
  ASSERT_TRUE(avoided && !avoided->collision);
  const std::unique_ptr<engine::Avoider> guidance = avoiders::MakeAvoider("guidance", paper);
  engine::Simulation sim(paper, guidance.get());
  sim.Run();
  const auto& objects = sim.metrics().objects;
  const int closest = objects[0].min_rd_m <= objects[1].min_rd_m ? 1 : 2;
  EXPECT_EQ(avoided->object, closest);
  EXPECT_DOUBLE_EQ(avoided->object_closest_s, objects[static_cast<std::size_t>(closest - 1)].t_min_rd_s);
  EXPECT_DOUBLE_EQ(avoided->warning_time_s, avoided->object_closest_s - avoided->first_threat_s);
  EXPECT_EQ(avoided->mode_at_contact, "AVOID") << "it comes closest while it avoids";
  // On the wire and in records and journals, every field survives.
  EXPECT_EQ(RecordFromWire(RecordToWire(*alone)), *alone);
  EXPECT_EQ(RecordFromJson(nlohmann::json::parse(RecordToJson(*alone, {"none"}).dump()), {"none"}), *alone);
}

TEST(Executor, AThrowingRunIsAnErrorRecordAndTheOthersFlyOnWhateverTheThreads) {
  const sampler::CampaignConfig c = ProbeCampaign();
  const Batch batch = ProbeBatch(c);
  std::vector<EncounterRecord> one, two;
  ThreadExecutor serial(1), threads(2);
  ASSERT_TRUE(serial.Fly(batch, one));
  ASSERT_TRUE(threads.Fly(batch, two));
  ASSERT_EQ(one.size(), 9u);
  EXPECT_EQ(one, two);
  for (std::uint64_t i = 0; i < batch.size; ++i) {
    const EncounterRecord& r = one[i];
    EXPECT_EQ(r.encounter, 20 + i / 3) << i;
    EXPECT_EQ(r.avoider, static_cast<int>(i % 3)) << i;
    if (i == 4) {  // building it threw
      EXPECT_EQ(r.outcome, Outcome::kError);
      EXPECT_EQ(r.reason, "probe: run 4 cannot be built");
    } else if (i % 3 == 2) {  // flying it threw: the avoider does not exist
      EXPECT_EQ(r.outcome, Outcome::kError) << i;
      EXPECT_NE(r.reason.find("no_such_avoider"), std::string::npos) << r.reason;
      EXPECT_EQ(r.simulated_s, 0.0);
    } else {
      EXPECT_EQ(r.outcome, Outcome::kOk) << i << ": " << r.reason;
      EXPECT_GT(r.simulated_s, 0.0) << i;
      // Each run is the one flown alone.
      EXPECT_EQ(r, RunEncounter(batch.make(i), r.encounter, r.avoider)) << i;
    }
  }
}

TEST(Executor, ABlockIsItsEncountersFlownOneByOneInEncounterMajorOrder) {
  const sampler::CampaignConfig c = ProbeCampaign();
  const std::uint64_t last = CampaignBlocks(c) - 1;
  ASSERT_EQ(BlockEncounters(c, last), 2u) << "the probe's last block is short";
  std::vector<EncounterRecord> records;
  ThreadExecutor threads(2);
  ASSERT_TRUE(threads.Fly(BlockBatch(c, last), records));
  ASSERT_EQ(records.size(), 2 * c.avoiders.size());
  for (std::size_t t = 0; t < records.size(); ++t) {
    const std::uint64_t k = BlockFirst(c, last) + t / 2;
    engine::Config e = sampler::SampleEncounter(c, k);
    e.avoider.name = c.avoiders[t % 2];
    EXPECT_EQ(records[t], RunEncounter(e, k, static_cast<int>(t % 2))) << t;
  }
}

TEST(Executor, KnownRecordsAreHandedBackAndACancelledBatchIsDropped) {
  const sampler::CampaignConfig c = ProbeCampaign();
  Batch batch = ProbeBatch(c);
  std::vector<EncounterRecord> known(batch.size);
  for (std::size_t i = 0; i < known.size(); ++i) known[i].encounter = 1000 + i;
  batch.known = &known;
  std::atomic<bool> stop{true};
  ThreadExecutor cancelled(2, &stop);
  std::vector<EncounterRecord> records;
  ASSERT_TRUE(cancelled.Fly(batch, records)) << "a known batch needs no flight";
  EXPECT_EQ(records, known);
  batch.known = nullptr;
  EXPECT_FALSE(cancelled.Fly(batch, records));
  ThreadExecutor serial(1, &stop);
  EXPECT_FALSE(serial.Fly(batch, records));
}

// Asks the run to stop the first time it is asked for a command, as a signal arriving
// mid-flight would, but at a known step.
std::atomic<bool> g_stop{false};
class StopsTheRun final : public engine::Avoider {
 public:
  std::string_view name() const override { return "stops_the_run"; }
  engine::AvoiderOutput Command(const engine::AvoiderInput& in) override {
    if (!g_stop.exchange(true)) first_t_s = in.t_s;
    ++calls;
    return {};  // hover
  }
  double first_t_s = std::numeric_limits<double>::quiet_NaN();
  int calls = 0;
};

struct NoSettings {};

TEST(Executor, AStopMidFlightEndsTheFlightAtTheNextStepAndLeavesNoRecord) {
  const engine::Config paper;  // the paper's scenario: the avoider is asked from t1 on
  g_stop = false;
  StopsTheRun avoider;
  engine::Simulation sim(paper, &avoider);
  EXPECT_FALSE(sim.Run(&g_stop));
  EXPECT_FALSE(sim.done());
  EXPECT_EQ(avoider.calls, 1);
  EXPECT_NEAR(sim.time_s(), avoider.first_t_s + paper.sim.dt_s, 1e-9) << "the step that asked, and no other";
  EXPECT_LT(sim.time_s(), 0.5 * paper.scenario.duration_s);
  EXPECT_TRUE(sim.Run()) << "without the flag the flight goes on to its end";
  EXPECT_TRUE(sim.done());

  // Through the runner: a stopped run has no record, and a batch with one is dropped.
  avoiders::RegisterAvoider(avoiders::AvoiderType<NoSettings>{
      "stops_the_run", "asks the run to stop",
      [](avoiders::SettingsReader r) {
        r.Finish();
        return NoSettings{};
      },
      [](const NoSettings&) { return nlohmann::ordered_json::object(); },
      [](const NoSettings&) -> std::unique_ptr<engine::Avoider> { return std::make_unique<StopsTheRun>(); }});
  engine::Config e = paper;
  e.avoider.name = "stops_the_run";
  g_stop = false;
  EXPECT_EQ(RunEncounter(e, 7, 0, &g_stop), std::nullopt);
  g_stop = false;
  const std::optional<EncounterRecord> whole = RunEncounter(e, 7, 0);  // no flag: flown to the end
  ASSERT_TRUE(whole.has_value());
  EXPECT_EQ(whole->outcome, Outcome::kOk) << whole->reason;
  Batch batch;
  batch.size = 3;
  batch.id = [](std::uint64_t i) { return std::pair<std::uint64_t, int>(i, 0); };
  batch.make = [&e](std::uint64_t) { return e; };
  for (int threads : {1, 2}) {
    g_stop = false;
    ThreadExecutor executor(threads, &g_stop);
    std::vector<EncounterRecord> records;
    EXPECT_FALSE(executor.Fly(batch, records)) << threads << " thread(s)";
  }
}

// Runs flown in lockstep (FlyRuns) against each flown alone (RunEncounter): every avoider, on
// the default campaign's encounters with LIDAR perception, whatever the lockstep's width and the
// thread count. The durations differ within each group, so runs end at different steps.
TEST(Executor, RunsInLockstepAreEachTheRunFlownAloneWhateverTheWidthAndTheThreads) {
  const sampler::CampaignConfig c = sampler::DefaultCampaign();
  for (const std::string& avoider : avoiders::AvoiderNames()) {
    const bool slow = avoider == "mpc";  // Ipopt: shorter flights
    Batch batch;
    batch.size = slow ? 5 : 8;
    batch.id = [](std::uint64_t i) { return std::pair<std::uint64_t, int>(i, 0); };
    batch.make = [&c, &avoider, slow](std::uint64_t i) {
      engine::Config e = sampler::SampleEncounter(c, i);
      e.avoider.name = avoider;
      e.scenario.duration_s = (slow ? 6.0 : 20.0) - 2.0 * static_cast<double>(i % 4);
      return e;
    };
    std::vector<EncounterRecord> alone(batch.size);
    for (std::uint64_t i = 0; i < batch.size; ++i) alone[i] = *RunEncounter(batch.make(i), i, 0);
    for (int lanes = 1; lanes <= 4; ++lanes) {
      for (int threads : {1, 2}) {
        if (slow && threads == 2 && lanes != 4) continue;
        ThreadExecutor executor(threads, nullptr, lanes);
        std::vector<EncounterRecord> records;
        ASSERT_TRUE(executor.Fly(batch, records));
        for (std::uint64_t i = 0; i < batch.size; ++i) {
          EXPECT_EQ(records[i], alone[i]) << avoider << ", run " << i << ", " << lanes << " in lockstep, " << threads
                                          << " thread(s)";
        }
      }
    }
  }
}

// Throws at its first call: in flight, after the run has flown for a while.
class ThrowsInFlight final : public engine::Avoider {
 public:
  std::string_view name() const override { return "throws_in_flight"; }
  engine::AvoiderOutput Command(const engine::AvoiderInput& in) override {
    throw std::runtime_error("throws_in_flight: asked at t = " + std::to_string(in.t_s) + " s");
  }
};

// One lockstep group of four whose runs end four ways: at its full duration, at a shorter one,
// diverged (a tumble limit of 1° that the first acceleration passes), and by an exception from
// its avoider mid-flight. Each gets its own record, the one it gets alone, and the others fly
// on past the ones that ended.
TEST(Executor, ALockstepGroupWhoseRunsEndDifferentlyGivesEachItsOwnRecord) {
  avoiders::RegisterAvoider(avoiders::AvoiderType<NoSettings>{
      "throws_in_flight", "throws when first asked for a command",
      [](avoiders::SettingsReader r) {
        r.Finish();
        return NoSettings{};
      },
      [](const NoSettings&) { return nlohmann::ordered_json::object(); },
      [](const NoSettings&) -> std::unique_ptr<engine::Avoider> { return std::make_unique<ThrowsInFlight>(); }});
  engine::Config paper;  // the paper's scenario: the avoider is first asked at t1 ≈ 3.1 s
  paper.perception.mode = engine::PerceptionMode::kGroundTruth;
  Batch batch;
  batch.size = 4;
  batch.id = [](std::uint64_t i) { return std::pair<std::uint64_t, int>(i, static_cast<int>(i)); };
  batch.make = [&paper](std::uint64_t i) {
    engine::Config e = paper;
    e.avoider.name = "guidance";
    if (i == 1) e.scenario.duration_s = 2.5;
    if (i == 2) e.sim.max_attitude_deg = 1.0;
    if (i == 3) e.avoider.name = "throws_in_flight";
    return e;
  };
  std::vector<EncounterRecord> alone(4);
  for (std::uint64_t i = 0; i < 4; ++i) alone[i] = *RunEncounter(batch.make(i), i, static_cast<int>(i));
  EXPECT_EQ(alone[0].outcome, Outcome::kOk);
  EXPECT_EQ(alone[0].simulated_s, paper.scenario.duration_s);
  EXPECT_EQ(alone[1].simulated_s, 2.5);
  EXPECT_EQ(alone[2].outcome, Outcome::kDiverged);
  EXPECT_LT(alone[2].simulated_s, paper.scenario.duration_s);
  EXPECT_NE(alone[2].simulated_s, alone[1].simulated_s);
  EXPECT_EQ(alone[3].outcome, Outcome::kError);
  EXPECT_EQ(alone[3].reason.rfind("throws_in_flight: asked at t = 3.", 0), 0u) << alone[3].reason;
  std::vector<EncounterRecord> together(4);
  ASSERT_TRUE(FlyRuns(batch, 0, 4, together));
  EXPECT_EQ(together, alone);
  for (int lanes = 1; lanes <= 4; ++lanes) {
    ThreadExecutor executor(1, nullptr, lanes);
    std::vector<EncounterRecord> records;
    ASSERT_TRUE(executor.Fly(batch, records));
    EXPECT_EQ(records, alone) << lanes << " in lockstep";
  }
  EXPECT_THROW(FlyRuns(batch, 0, 5, together), std::invalid_argument) << "at most four together";
}

TEST(Executor, ACampaignThroughTheExecutorHandsOnEveryBlockInOrder) {
  const sampler::CampaignConfig c = ProbeCampaign();
  FlyOptions o;
  o.threads = 2;
  std::vector<std::uint64_t> order;
  std::vector<EncounterRecord> all;
  const CampaignRun run = FlyCampaign(c, o, [&](std::uint64_t b, const std::vector<EncounterRecord>& records) {
    order.push_back(b);
    all.insert(all.end(), records.begin(), records.end());
  });
  EXPECT_EQ(order, (std::vector<std::uint64_t>{0, 1, 2}));
  EXPECT_EQ(run.encounters_done, c.encounters);
  EXPECT_EQ(run.covered, (Ranges{{0, 10}}));
  ASSERT_EQ(all.size(), c.encounters * c.avoiders.size());
  for (std::size_t t = 0; t < all.size(); ++t) EXPECT_EQ(all[t].encounter, t / 2) << t;
}

#ifdef SAA_MPIEXEC
// The batch and the campaign of tests/runner/mpi_probe.cc, flown by 3 MPI ranks, give the
// records this process's threads give.
TEST(Executor, MpiRanksFlyTheSameBatchAndBlocksToTheSameRecords) {
  const std::string out = ::testing::TempDir() + "/mpi_probe.records";
  const std::string cmd = std::string(
                              "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
                              "ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 ") +
                          SAA_MPIEXEC + " -n 3 --oversubscribe --bind-to none " + SAA_MPI_PROBE + " " + out + " > " + out +
                          ".log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << saa::testing::Slurp(out + ".log");
  const sampler::CampaignConfig c = ProbeCampaign();
  std::vector<EncounterRecord> expected;
  ThreadExecutor threads(2);
  ASSERT_TRUE(threads.Fly(ProbeBatch(c), expected));
  for (std::uint64_t b = 0; b < CampaignBlocks(c); ++b) {
    std::vector<EncounterRecord> block;
    ASSERT_TRUE(threads.Fly(BlockBatch(c, b), block));
    expected.insert(expected.end(), block.begin(), block.end());
  }
  std::istringstream lines(saa::testing::Slurp(out));
  std::vector<EncounterRecord> got;
  for (std::string line; std::getline(lines, line);) got.push_back(RecordFromWire(line));
  // An unknown avoider's error lists the registered ones, and other tests of this binary
  // register theirs: the probe's processes hold only the built-ins.
  for (std::vector<EncounterRecord>* records : {&got, &expected}) {
    for (EncounterRecord& r : *records) r.reason = r.reason.substr(0, r.reason.find("; valid:"));
  }
  EXPECT_EQ(got, expected);
}
#endif

}  // namespace
}  // namespace saa::runner
