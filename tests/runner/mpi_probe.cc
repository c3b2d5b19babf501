// Run under mpirun by tests/runner/executor_test.cc: every rank flies the same batch through
// runner::MpiExecutor::Fly, as every rank of saa estimate does, then the campaign's blocks as
// saa campaign does (rank 0 coordinates, the others serve). Rank 0 writes every record it got,
// one per line (RecordToWire): the batch's, then the blocks' in block order; every other rank
// checks that it received the batch's records too. Usage: mpi_probe OUT.

#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "runner/mpi.h"
#include "runner/ranges.h"
#include "testing/probe_campaign.h"

int main(int argc, char** argv) {
  using namespace saa;
  if (argc != 2) return 2;
  runner::MpiSession session;
  const sampler::CampaignConfig c = testing::ProbeCampaign();
  runner::MpiExecutor executor(session, 1, nullptr);
  std::vector<runner::EncounterRecord> batch;
  executor.Fly(testing::ProbeBatch(c), batch);
  std::string wire;
  for (const runner::EncounterRecord& r : batch) wire += runner::RecordToWire(r) + "\n";
  if (session.rank() > 0) {
    // A worker took part in the batch and has every record, then serves the campaign.
    if (batch.size() != testing::ProbeBatch(c).size) return 3;
    return executor.Serve(c);
  }
  executor.Greet(c);
  std::map<std::uint64_t, std::vector<runner::EncounterRecord>> journaled;
  std::vector<std::uint64_t> blocks;
  for (std::uint64_t b = 0; b < runner::CampaignBlocks(c); ++b) blocks.push_back(b);
  executor.Start(c, blocks, [&](std::uint64_t b, const std::vector<runner::EncounterRecord>& r) { journaled[b] = r; });
  for (const std::uint64_t b : blocks) {
    std::vector<runner::EncounterRecord> records;
    if (!executor.Next(b, records)) return 4;
    for (const runner::EncounterRecord& r : records) wire += runner::RecordToWire(r) + "\n";
  }
  const std::vector<std::uint64_t> flown = executor.Finish(false);
  if (journaled.size() != blocks.size()) return 5;  // every block reached the journal's sink
  std::ofstream(argv[1]) << wire;
  std::printf("blocks flown by rank: ");
  for (std::uint64_t n : flown) std::printf("%llu ", static_cast<unsigned long long>(n));
  std::printf("\n");
  return 0;
}
