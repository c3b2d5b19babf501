// Campaign throughput per avoider: the first encounters of the built-in default campaign
// (LIDAR perception), flown one after another on one thread exactly as a campaign flies them
// (sample, build the avoider, simulate, reduce to a record). One iteration is the whole set,
// so every avoider is timed on the same encounters; `real_time_factor` is simulated seconds per
// wall second and `runs_per_s` encounter-runs per second, both per core.

#include <atomic>
#include <string>

#include <benchmark/benchmark.h>

#include "avoiders/avoider.h"
#include "runner/executor.h"
#include "sampler/sampler.h"

namespace saa {
namespace {

void BM_Campaign(benchmark::State& state, const std::string& avoider) {
  const sampler::CampaignConfig c = sampler::DefaultCampaign();
  const auto encounters = static_cast<std::uint64_t>(state.range(0));
  double simulated_s = 0.0;
  static const std::atomic<bool> never_stop{false};
  for (auto _ : state) {
    for (std::uint64_t k = 0; k < encounters; ++k) {
      engine::Config e = sampler::SampleEncounter(c, k);
      e.avoider.name = avoider;
      // With a stop flag, as campaigns fly: the simulation reads it every step.
      const runner::EncounterRecord r = *runner::RunEncounter(e, k, 0, &never_stop);
      if (r.outcome != runner::Outcome::kOk) {
        state.SkipWithError(("encounter " + std::to_string(k) + ": " + std::string(runner::ToString(r.outcome))).c_str());
      }
      simulated_s += r.simulated_s;
    }
  }
  state.counters["real_time_factor"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
  state.counters["runs_per_s"] =
      benchmark::Counter(static_cast<double>(encounters * state.iterations()), benchmark::Counter::kIsRate);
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
  return true;
}();

}  // namespace
}  // namespace saa

BENCHMARK_MAIN();
