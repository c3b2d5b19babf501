// libFuzzer target: resuming from a journal. The bytes are a journal file for a fixed small
// campaign; scanning may reject it, but only with engine::InputError, and every block it
// indexes must read back as that block's records.

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>

#include "engine/json_input.h"
#include "reports/journal.h"
#include "reports/output_file.h"

namespace {

const saa::sampler::CampaignConfig& Campaign() {
  // The campaign of the seed journals in corpus/journal, made by
  //   saa campaign tests/fuzz/journal_campaign.json --encounters 6 --journal FILE
  static const saa::sampler::CampaignConfig c = saa::sampler::CampaignFromJson(
      nlohmann::json::parse(R"({"campaign": {"encounters": 8, "block_size": 2, "avoiders": ["none", "guidance"]}})"), "fuzz");
  return c;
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
    const saa::reports::JournalIndex index = saa::reports::ScanJournal(fd, "fuzz.journal", c, n_blocks);
    if (index.good_bytes < 0 || static_cast<std::size_t>(index.good_bytes) > size) std::abort();
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    for (std::uint64_t b = 0; b < n_blocks; ++b) {
      const auto& line = index.blocks[b];
      if (line.offset < 0) continue;
      const auto records = saa::reports::ParseJournalBlock(
          text.substr(static_cast<std::size_t>(line.offset), static_cast<std::size_t>(line.length)), b, "block", c);
      if (records.size() != 2 * c.avoiders.size()) std::abort();
    }
  } catch (const saa::engine::InputError&) {
  }
  ::close(fd);
  return 0;
}
