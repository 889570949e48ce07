// VoxelKeySet: the dense box mode (bitmap) against the table mode on the same key streams.
#include "pathformer/perception/voxel_key_set.h"

#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

octomap::OcTreeKey Key(int x, int y, int z) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(x), static_cast<octomap::key_type>(y),
                            static_cast<octomap::key_type>(z));
}

// Keys around 32768 (the octree's centre), with many repeats; some fall outside any small box.
std::vector<std::uint64_t> RandomKeys(std::mt19937* rng, int n, int spread) {
  std::uniform_int_distribution<int> d(-spread, spread);
  std::vector<std::uint64_t> keys;
  for (int i = 0; i < n; ++i) {
    keys.push_back(VoxelKeySet::Pack(Key(32768 + d(*rng), 32768 + d(*rng), 32768 + d(*rng))));
  }
  return keys;
}

TEST(VoxelKeySetTest, BoxModeMatchesTableModeOverManyFrames) {
  std::mt19937 rng(3);
  VoxelKeySet table, box;
  for (int frame = 0; frame < 30; ++frame) {
    table.Clear();
    box.Clear();
    // A box that covers only part of the keys: the rest go to the table fallback.
    const int half = 4 + frame % 5;
    ASSERT_TRUE(box.SetBox(Key(32768 - half, 32768 - half, 32768 - half),
                           Key(32768 + half, 32768 + half, 32768 + half)));
    ASSERT_TRUE(box.box_on());
    for (std::uint64_t k : RandomKeys(&rng, 3000, 10)) {
      ASSERT_EQ(box.Insert(k), table.Insert(k));
    }
    ASSERT_EQ(box.keys(), table.keys());  // same keys, same (insertion) order
    for (std::uint64_t k : RandomKeys(&rng, 3000, 12)) {
      ASSERT_EQ(box.Contains(k), table.Contains(k));
    }
  }
  // After Clear() nothing of the last frame is left, in box mode or without it.
  const std::uint64_t k = table.keys().front();
  box.Clear();
  EXPECT_FALSE(box.box_on());
  EXPECT_FALSE(box.Contains(k));
  ASSERT_TRUE(box.SetBox(Key(32700, 32700, 32700), Key(32800, 32800, 32800)));
  EXPECT_FALSE(box.Contains(k));
  EXPECT_TRUE(box.Insert(k));
  EXPECT_TRUE(box.Contains(k));
  EXPECT_EQ(box.size(), 1u);
}

TEST(VoxelKeySetTest, SetBoxRefusesWhatItCannotHold) {
  VoxelKeySet s;
  EXPECT_FALSE(s.SetBox(Key(10, 10, 10), Key(9, 20, 20)));               // empty box
  EXPECT_FALSE(s.SetBox(Key(0, 0, 0), Key(65535, 65535, 65535)));          // 2^48 voxels
  EXPECT_FALSE(s.SetBox(Key(0, 0, 0), Key(99, 99, 99), /*max_voxels=*/999'999));
  EXPECT_FALSE(s.box_on());
  EXPECT_TRUE(s.Insert(Key(5, 5, 5)));
  EXPECT_FALSE(s.SetBox(Key(0, 0, 0), Key(9, 9, 9)));  // not empty: keys already in the table
  EXPECT_TRUE(s.Contains(Key(5, 5, 5)));
  s.Clear();
  EXPECT_TRUE(s.SetBox(Key(0, 0, 0), Key(99, 99, 99), /*max_voxels=*/1'000'000));
  EXPECT_FALSE(s.SetBox(Key(0, 0, 0), Key(9, 9, 9)));  // already on
  // The box's corners are inside it, the voxels just beyond are not (the table holds them).
  for (const auto& k : {Key(0, 0, 0), Key(99, 99, 99), Key(100, 0, 0), Key(0, 100, 99)}) {
    EXPECT_TRUE(s.Insert(k));
    EXPECT_FALSE(s.Insert(k));
    EXPECT_TRUE(s.Contains(k));
  }
  EXPECT_EQ(s.size(), 4u);
}

}  // namespace
}  // namespace pathformer
