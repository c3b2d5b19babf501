// libFuzzer target: resuming from a journal. The bytes are a journal file, read both as the
// journal of a fixed small campaign and as that of a fixed small estimate. Each reader may
// reject it, but only with engine::InputError; every block a campaign scan indexes must read
// back as that block's records, and every batch an estimate journal accepts must read back as
// runs the estimate accepts.

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "engine/json_input.h"
#include "reports/estimate.h"
#include "runner/journal.h"
#include "runner/output_file.h"

namespace {

const saa::sampler::CampaignConfig& Campaign() {
  // The campaign of the seed journals in corpus/journal, made by
  //   saa campaign tests/fuzz/journal_campaign.json --encounters 6 --journal FILE
  static const saa::sampler::CampaignConfig c = saa::sampler::CampaignFromJson(
      nlohmann::json::parse(R"({"campaign": {"encounters": 8, "block_size": 2, "avoiders": ["none", "guidance"]}})"), "fuzz");
  return c;
}

// The estimate of the seed journals corpus/journal/estimate_*, made by
//   saa estimate tests/fuzz/journal_estimate.json --avoider none --method ce --ce-samples 10
//       --max-runs 20 --threads 1 --journal FILE
const saa::sampler::CampaignConfig& EstimateModel() {
  static const saa::sampler::CampaignConfig c = saa::sampler::CampaignFromJson(
      nlohmann::json::parse(R"({"campaign": {"encounters": 8, "avoiders": ["none"], "distribution": {"duration_s": 5}}})"),
      "fuzz");
  return c;
}

const saa::sampler::EstimateOptions& EstimateOptions() {
  static const saa::sampler::EstimateOptions o = [] {
    saa::sampler::EstimateOptions x;
    x.method = saa::sampler::EstimateMethod::kCe, x.ce_samples = 10, x.max_runs = 20, x.seed = EstimateModel().seed;
    return x;
  }();
  return o;
}

void ReadAsEstimateJournal(const std::uint8_t* data, std::size_t size) {
  const int fd = ::memfd_create("estimate_journal", MFD_CLOEXEC);
  if (fd < 0) std::abort();
  if (size > 0 && ::write(fd, data, size) != static_cast<ssize_t>(size)) std::abort();
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  const auto check = [](const std::string& text, std::uint64_t run) { saa::reports::CheckEstimateRunText(text, "none", run); };
  try {
    static const nlohmann::ordered_json header = saa::reports::EstimateJournalHeader(EstimateModel(), "none", EstimateOptions());
    const saa::runner::EstimateJournal journal(path, header, true, check, /*allow_other_build=*/true);
    std::vector<std::string> texts;
    for (std::uint64_t first = 0, n = 0; first < journal.journaled_runs(); first += n) {
      n = journal.BatchSize(first);  // batches lie end to end from run 0
      if (n == 0 || !journal.Read(first, n, texts) || texts.size() != n) std::abort();
      for (std::uint64_t i = 0; i < n; ++i) check(texts[i], first + i);  // accepted when scanned, so accepted now
    }
  } catch (const saa::engine::InputError&) {
  }
  ::close(fd);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const int fd = ::memfd_create("journal", MFD_CLOEXEC);
  if (fd < 0) std::abort();
  if (size > 0 && ::write(fd, data, size) != static_cast<ssize_t>(size)) std::abort();
  ::lseek(fd, 0, SEEK_SET);
  const saa::sampler::CampaignConfig& c = Campaign();
  const std::uint64_t n_blocks = 4;
  try {
    const saa::runner::JournalIndex index = saa::runner::ScanJournal(fd, "fuzz.journal", c, n_blocks);
    if (index.good_bytes < 0 || static_cast<std::size_t>(index.good_bytes) > size) std::abort();
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    for (std::uint64_t b = 0; b < n_blocks; ++b) {
      const auto& line = index.blocks[b];
      if (line.offset < 0) continue;
      const auto records = saa::runner::ParseJournalBlock(
          text.substr(static_cast<std::size_t>(line.offset), static_cast<std::size_t>(line.length)), b, "block", c);
      if (records.size() != 2 * c.avoiders.size()) std::abort();
    }
  } catch (const saa::engine::InputError&) {
  }
  ::close(fd);
  ReadAsEstimateJournal(data, size);
  return 0;
}
