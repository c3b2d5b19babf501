#include "runner/ranges.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "engine/config.h"

namespace saa::runner {
namespace {

TEST(Shard, EveryBlockBelongsToExactlyOneShardInBothLayouts) {
  for (const bool contiguous : {false, true}) {
    for (std::uint64_t n_blocks : {0, 1, 7, 64, 1000}) {
      for (std::uint64_t count : {1, 2, 3, 16, 1001}) {
        std::vector<int> owners(n_blocks, 0);
        std::uint64_t smallest = n_blocks, largest = 0;
        for (std::uint64_t i = 0; i < count; ++i) {
          const std::vector<std::uint64_t> blocks = ShardBlocks({i, count, contiguous}, n_blocks);
          EXPECT_TRUE(std::is_sorted(blocks.begin(), blocks.end()));
          if (contiguous && !blocks.empty()) {
            EXPECT_EQ(blocks.back() - blocks.front() + 1, blocks.size());
          }
          for (std::uint64_t b : blocks) ++owners.at(b);
          smallest = std::min<std::uint64_t>(smallest, blocks.size());
          largest = std::max<std::uint64_t>(largest, blocks.size());
        }
        for (std::uint64_t b = 0; b < n_blocks; ++b) EXPECT_EQ(owners[b], 1) << "block " << b << " of " << n_blocks;
        EXPECT_LE(largest - smallest, 1u) << n_blocks << " blocks in " << count << " shards";
      }
    }
  }
  EXPECT_EQ(ParseShard("2/5"), (Shard{2, 5, false}));
  EXPECT_EQ(ParseShard("0/1:contiguous"), (Shard{0, 1, true}));
  for (const char* bad : {"3/3", "1", "/3", "1/0", "-1/3", "1/3:sideways", "a/b", "1/3/4", "0/1000001"}) {
    EXPECT_THROW(ParseShard(bad), engine::ConfigError) << bad;
  }
}

TEST(Ranges, AddedRangesAreSortedAndCoalescedAndCounted) {
  Ranges r;
  AddRange(r, 8, 12);
  AddRange(r, 0, 4);
  AddRange(r, 4, 6);   // touches [0, 4): one range
  AddRange(r, 10, 16);  // overlaps [8, 12)
  AddRange(r, 20, 20);  // empty: ignored
  EXPECT_EQ(r, (Ranges{{0, 6}, {8, 16}}));
  EXPECT_EQ(RangesCount(r), 14u);
  EXPECT_EQ(DescribeRanges(r), "[0, 6), [8, 16)");
  EXPECT_EQ(DescribeRanges(r, 1), "[0, 6) and 1 more");
  EXPECT_EQ(DescribeRanges({}), "none");
}

}  // namespace
}  // namespace saa::runner
