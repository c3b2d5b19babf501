#pragma once

// A small campaign and a batch of runs over it, flown by the executor tests in-process and by
// tests/runner/mpi_probe.cc under mpirun, so the two can be held against each other.

#include <stdexcept>
#include <utility>

#include "runner/executor.h"
#include "sampler/sampler.h"

namespace saa::testing {

inline sampler::CampaignConfig ProbeCampaign() {
  sampler::CampaignConfig c;
  c.encounters = 10;
  c.avoiders = {"none", "field"};
  c.block_size = 4;  // the last block is short
  c.distribution.duration_s = 6.0;
  c.base.perception.mode = engine::PerceptionMode::kGroundTruth;
  return c;
}

/// Nine runs: encounters 20, 21 and 22 of c, each flown by none, field and an avoider that does
/// not exist; building run 4 throws.
inline runner::Batch ProbeBatch(const sampler::CampaignConfig& c) {
  runner::Batch b;
  b.size = 9;
  b.id = [](std::uint64_t i) { return std::pair<std::uint64_t, int>(20 + i / 3, static_cast<int>(i % 3)); };
  b.make = [&c](std::uint64_t i) {
    if (i == 4) throw std::runtime_error("probe: run 4 cannot be built");
    engine::Config e = sampler::SampleEncounter(c, 20 + i / 3);
    e.avoider.name = i % 3 == 0 ? "none" : i % 3 == 1 ? "field" : "no_such_avoider";
    return e;
  };
  return b;
}

}  // namespace saa::testing
