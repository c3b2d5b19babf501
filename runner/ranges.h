#pragma once

// Which encounters a run holds: ranges of encounter indices, a campaign's blocks, and the
// shards that split a campaign over machines.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sampler/sampler.h"

namespace saa::runner {

/// Encounter ranges [lo, hi), sorted and coalesced.
using Ranges = std::vector<std::pair<std::uint64_t, std::uint64_t>>;
void AddRange(Ranges& ranges, std::uint64_t lo, std::uint64_t hi);
std::uint64_t RangesCount(const Ranges& ranges);
/// "[a, b), [c, d) …" with at most `limit` ranges shown; "none" when empty.
std::string DescribeRanges(const Ranges& ranges, std::size_t limit = 8);

/// Which blocks of a campaign one process runs: shard `index` of `count`, either every
/// count-th block from `index` (interleaved: shards of equal cost) or one contiguous run of
/// blocks. {0, 1} is the whole campaign.
struct Shard {
  std::uint64_t index = 0, count = 1;
  bool contiguous = false;
  bool whole() const { return count == 1; }
  bool operator==(const Shard&) const = default;
};
inline constexpr std::uint64_t kMaxShards = 1'000'000;
/// The blocks of a campaign of n_blocks blocks that shard s runs, in increasing order.
std::vector<std::uint64_t> ShardBlocks(const Shard& s, std::uint64_t n_blocks);
/// "I/N" with an optional ":contiguous" or ":interleaved"; throws engine::ConfigError.
Shard ParseShard(const std::string& text);
std::string ShardName(const Shard& s);

/// The number of blocks of a campaign.
std::uint64_t CampaignBlocks(const sampler::CampaignConfig& c);
/// The first encounter of block `block`, and how many it holds (the last may be short).
std::uint64_t BlockFirst(const sampler::CampaignConfig& c, std::uint64_t block);
std::uint64_t BlockEncounters(const sampler::CampaignConfig& c, std::uint64_t block);
/// The encounters of shard s.
std::uint64_t ShardEncounters(const sampler::CampaignConfig& c, const Shard& s);

}  // namespace saa::runner
