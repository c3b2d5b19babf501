#include "runner/ranges.h"

#include <algorithm>

#include "engine/config.h"

namespace saa::runner {

void AddRange(Ranges& ranges, std::uint64_t lo, std::uint64_t hi) {
  if (lo >= hi) return;
  ranges.emplace_back(lo, hi);
  std::sort(ranges.begin(), ranges.end());
  Ranges out;
  for (const auto& r : ranges) {
    if (!out.empty() && r.first <= out.back().second) {
      out.back().second = std::max(out.back().second, r.second);
    } else {
      out.push_back(r);
    }
  }
  ranges = std::move(out);
}

std::uint64_t RangesCount(const Ranges& ranges) {
  std::uint64_t n = 0;
  for (const auto& [lo, hi] : ranges) n += hi - lo;
  return n;
}

std::string DescribeRanges(const Ranges& ranges, std::size_t limit) {
  std::string out;
  for (std::size_t i = 0; i < ranges.size() && i < limit; ++i) {
    out += (i ? ", [" : "[") + std::to_string(ranges[i].first) + ", " + std::to_string(ranges[i].second) + ")";
  }
  if (ranges.size() > limit) out += " and " + std::to_string(ranges.size() - limit) + " more";
  return out.empty() ? "none" : out;
}

std::vector<std::uint64_t> ShardBlocks(const Shard& s, std::uint64_t n_blocks) {
  std::vector<std::uint64_t> blocks;
  if (s.contiguous) {
    // Shard i takes blocks [floor(i B / N), floor((i + 1) B / N)): sizes differ by at most one.
    const std::uint64_t q = n_blocks / s.count, r = n_blocks % s.count;  // i r < count² <= 10^12: no overflow
    const auto edge = [&](std::uint64_t i) { return i * q + i * r / s.count; };
    for (std::uint64_t b = edge(s.index); b < edge(s.index + 1); ++b) blocks.push_back(b);
  } else {
    for (std::uint64_t b = s.index; b < n_blocks; b += s.count) blocks.push_back(b);
  }
  return blocks;
}

Shard ParseShard(const std::string& text) {
  const std::string rule = "--shard " + text + ": must be I/N with 0 <= I < N (optionally :interleaved or :contiguous)";
  Shard s;
  std::string body = text;
  if (const std::size_t colon = body.find(':'); colon != std::string::npos) {
    const std::string layout = body.substr(colon + 1);
    if (layout == "contiguous") {
      s.contiguous = true;
    } else if (layout != "interleaved") {
      throw engine::ConfigError(rule);
    }
    body.resize(colon);
  }
  const std::size_t slash = body.find('/');
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.size() <= 12 && t.find_first_not_of("0123456789") == std::string::npos;
  };
  if (slash == std::string::npos || !digits(body.substr(0, slash)) || !digits(body.substr(slash + 1))) {
    throw engine::ConfigError(rule);
  }
  s.index = std::stoull(body.substr(0, slash));
  s.count = std::stoull(body.substr(slash + 1));
  if (s.count == 0 || s.index >= s.count) throw engine::ConfigError(rule);
  if (s.count > kMaxShards) throw engine::ConfigError("--shard " + text + ": at most " + std::to_string(kMaxShards) + " shards");
  return s;
}

std::string ShardName(const Shard& s) {
  return std::to_string(s.index) + "/" + std::to_string(s.count) + (s.contiguous ? ":contiguous" : ":interleaved");
}

std::uint64_t CampaignBlocks(const sampler::CampaignConfig& c) {
  const auto size = static_cast<std::uint64_t>(c.block_size);
  return (c.encounters + size - 1) / size;
}

std::uint64_t BlockFirst(const sampler::CampaignConfig& c, std::uint64_t block) {
  return c.first + block * static_cast<std::uint64_t>(c.block_size);
}

std::uint64_t BlockEncounters(const sampler::CampaignConfig& c, std::uint64_t block) {
  return std::min(static_cast<std::uint64_t>(c.block_size), c.first + c.encounters - BlockFirst(c, block));
}

std::uint64_t ShardEncounters(const sampler::CampaignConfig& c, const Shard& s) {
  std::uint64_t n = 0;
  for (std::uint64_t b : ShardBlocks(s, CampaignBlocks(c))) n += BlockEncounters(c, b);
  return n;
}

}  // namespace saa::runner
