// Campaign throughput per avoider: the first encounters of the built-in default campaign
// (LIDAR perception), flown on one thread exactly as a campaign flies them (sample, build the
// avoider, simulate, reduce to a record), through the executor: engine::LockstepWidth() runs at
// a time in lockstep, or as many as the second argument says (BM_CampaignLanes). One iteration
// is the whole set, so every avoider is timed on the same encounters; `real_time_factor` is
// simulated seconds per wall second and `runs_per_s` encounter-runs per second, both per core.

#include <benchmark/benchmark.h>

#include <atomic>
#include <string>
#include <utility>
#include <vector>

#include "avoiders/avoider.h"
#include "runner/executor.h"
#include "sampler/sampler.h"

namespace saa {
namespace {

void FlyEncounters(benchmark::State& state, const std::string& avoider, int lanes) {
  const sampler::CampaignConfig c = sampler::DefaultCampaign();
  const auto encounters = static_cast<std::uint64_t>(state.range(0));
  // With a stop flag, as campaigns fly: each simulation reads it every step.
  static const std::atomic<bool> never_stop{false};
  runner::ThreadExecutor executor(1, &never_stop, lanes);
  runner::Batch batch;
  batch.size = encounters;
  batch.id = [](std::uint64_t k) { return std::pair<std::uint64_t, int>(k, 0); };
  batch.make = [&c, &avoider](std::uint64_t k) {
    engine::Config e = sampler::SampleEncounter(c, k);
    e.avoider.name = avoider;
    return e;
  };
  double simulated_s = 0.0;
  std::vector<runner::EncounterRecord> records;
  for (auto _ : state) {
    if (!executor.Fly(batch, records)) state.SkipWithError("the batch was not flown");
    for (const runner::EncounterRecord& r : records) {
      if (r.outcome != runner::Outcome::kOk) {
        state.SkipWithError(
            ("encounter " + std::to_string(r.encounter) + ": " + std::string(runner::ToString(r.outcome))).c_str());
      }
      simulated_s += r.simulated_s;
    }
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
  state.counters["runs_per_s"] =
      benchmark::Counter(static_cast<double>(encounters * state.iterations()), benchmark::Counter::kIsRate);
}

void BM_Campaign(benchmark::State& state, const std::string& avoider) { FlyEncounters(state, avoider, 0); }
void BM_CampaignLanes(benchmark::State& state, const std::string& avoider) {
  FlyEncounters(state, avoider, static_cast<int>(state.range(1)));
}

// Drawing one encounter: every component of x, the used ones and the unused slots, and log p.
// Against a flight of about 9 ms this is the sampler's whole share of a campaign.
void BM_SampleEncounter(benchmark::State& state, const std::string& config) {
  const sampler::CampaignConfig c =
      config.empty() ? sampler::DefaultCampaign() : sampler::LoadCampaign(std::string(SAA_SOURCE_DIR) + "/" + config);
  std::uint64_t k = 0;
  for (auto _ : state) benchmark::DoNotOptimize(sampler::DrawEncounter(c, k++));
}
BENCHMARK_CAPTURE(BM_SampleEncounter, default_campaign, std::string())->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SampleEncounter, nominal, std::string("configs/campaign_nominal.json"))->Unit(benchmark::kMicrosecond);

const bool kRegistered = [] {
  for (const std::string& name : avoiders::AvoiderNames()) {
    // mpc costs a quarter of a second per encounter: fewer of them, once.
    auto* b = benchmark::RegisterBenchmark(("BM_Campaign/" + name).c_str(), BM_Campaign, name)->Unit(benchmark::kMillisecond);
    if (name == "mpc") b->Arg(10)->Iterations(1);
    else b->Arg(40);
  }
  // The same encounters one, two and four at a time in lockstep (four is emulated without AVX).
  benchmark::RegisterBenchmark("BM_CampaignLanes/guidance", BM_CampaignLanes, std::string("guidance"))
      ->Unit(benchmark::kMillisecond)
      ->ArgNames({"encounters", "lanes"})
      ->Args({40, 1})
      ->Args({40, 2})
      ->Args({40, 4});
  return true;
}();

}  // namespace
}  // namespace saa

BENCHMARK_MAIN();
