#include "pathformer/perception/height_grid_segmenter.h"

#include <gtest/gtest.h>

namespace pathformer {
namespace {

void AddBlock(HeightGridSegmenter* g, float x0, float y0, float x1, float y1, float h, const std::uint8_t* rgb) {
  for (float x = x0; x <= x1; x += 0.002f)
    for (float y = y0; y <= y1; y += 0.002f) g->Add(x, y, h, rgb);
}

TEST(HeightGridSegmenter, SeparatesObjectsWithAGapAndIgnoresTheTable) {
  HeightGridSegmenter g;
  g.Reset();
  const std::uint8_t red[3] = {200, 20, 20};
  AddBlock(&g, 0.10f, 0.10f, 0.15f, 0.15f, 0.05f, red);    // a cube
  AddBlock(&g, 0.17f, 0.10f, 0.25f, 0.20f, 0.10f, nullptr);  // 2 cm away
  AddBlock(&g, -0.3f, -0.3f, 0.3f, 0.3f, 0.002f, nullptr);   // the table (below min_height_m)
  g.Add(0.4f, 0.4f, 0.05f, nullptr);                          // a lone speck: below min_cells
  std::vector<GridSegment> segs;
  g.Segment(&segs);
  ASSERT_EQ(segs.size(), 2u);
  EXPECT_GT(segs[0].num_cells, segs[1].num_cells) << "largest first";
  EXPECT_NEAR(segs[0].max_height_m, 0.10f, 1e-6);
  // The cube's cells carry its colour.
  const GridCell& c = g.cells()[segs[1].first_cell];
  ASSERT_GT(c.num_colored, 0);
  EXPECT_NEAR(c.rgb_sum[0] / c.num_colored, 200.0f, 1e-3);
}

TEST(HeightGridSegmenter, JoinsTouchingBlocksAndResetsBetweenFrames) {
  HeightGridSegmenter g;
  g.Reset();
  AddBlock(&g, 0.10f, 0.10f, 0.15f, 0.15f, 0.05f, nullptr);
  AddBlock(&g, 0.152f, 0.10f, 0.20f, 0.15f, 0.08f, nullptr);
  std::vector<GridSegment> segs;
  g.Segment(&segs);
  EXPECT_EQ(segs.size(), 1u);
  g.Reset();
  g.Segment(&segs);
  EXPECT_TRUE(segs.empty());
  // Outside the grid or above max_height_m: ignored, no crash.
  g.Add(5.0f, 5.0f, 0.05f, nullptr);
  g.Add(0.0f, 0.0f, 3.0f, nullptr);
  g.Add(std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.05f, nullptr);
  g.Add(0.0f, 0.0f, std::numeric_limits<float>::quiet_NaN(), nullptr);
  g.Segment(&segs);
  EXPECT_TRUE(segs.empty());
}

TEST(HeightGridSegmenter, LinksAcrossTheEmptyCellsOfSparseSampling) {
  // A far, flat book sampled every 9 mm along x (a 320x240 camera at 1.4 m, looking down at
  // 43 degrees): every other 5 mm column is empty, so 8-neighbour components fall apart.
  auto sparse_book = [](HeightGridSegmenter* g) {
    g->Reset();
    for (float x = -0.40f; x <= -0.24f; x += 0.009f)
      for (float y = 0.0f; y <= 0.22f; y += 0.006f) g->Add(x, y, 0.035f, nullptr);
  };
  HeightGridSegmenter g;
  std::vector<GridSegment> segs;
  sparse_book(&g);
  g.Segment(&segs);
  EXPECT_GT(segs.size(), 5u) << "no sampling model: one segment per column of cells";
  // The camera of the twin (0.62, 0, 0.95), fx = 208.5 px: the spacing there is about 2 cells.
  g.SetSampling(0.62f, 0.0f, 0.95f, 1.0f / 208.5f);
  sparse_book(&g);
  g.Segment(&segs);
  ASSERT_EQ(segs.size(), 1u);
  // A near object sampled densely keeps the 8-neighbour rule: two blocks one empty cell apart
  // (a 5 mm gap) stay two.
  g.Reset();
  AddBlock(&g, 0.30f, 0.00f, 0.35f, 0.05f, 0.05f, nullptr);
  AddBlock(&g, 0.30f, 0.0605f, 0.35f, 0.10f, 0.05f, nullptr);
  g.SetSampling(0.62f, 0.0f, 0.95f, 1.0f / 600.0f);
  g.Segment(&segs);
  EXPECT_EQ(segs.size(), 2u);
}

TEST(HeightGridSegmenter, FlagsSegmentsAtTheGridBorderAndValidatesItsConfig) {
  HeightGridSegmenter::Config c;
  c.x_min_m = 0.0;
  c.x_max_m = 0.2;
  c.y_min_m = 0.0;
  c.y_max_m = 0.2;
  HeightGridSegmenter g(c);
  g.Reset();
  AddBlock(&g, 0.0f, 0.05f, 0.05f, 0.1f, 0.05f, nullptr);
  std::vector<GridSegment> segs;
  g.Segment(&segs);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_TRUE(segs[0].touches_border);
  c.cell_m = 0.0;
  EXPECT_FALSE(HeightGridSegmenter::ValidateConfig(c).ok());
  c = HeightGridSegmenter::Config();
  c.max_link_cells = 0;
  EXPECT_FALSE(HeightGridSegmenter::ValidateConfig(c).ok());
}

}  // namespace
}  // namespace pathformer
