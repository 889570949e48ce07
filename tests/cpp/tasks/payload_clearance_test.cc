#include "pathformer/tasks/payload_clearance.h"

#include <gtest/gtest.h>

#include "pathformer/tasks/instruction.h"
#include "pathformer/tasks/task_builder.h"

namespace pathformer {
namespace {

LatticeSpec Spec() {
  LatticeSpec s;
  s.resolution_m = 0.02;
  s.x_min = -22; s.x_max = 22; s.y_min = -22; s.y_max = 22; s.z_min = 0; s.z_max = 34;
  return s;
}

// Cells whose cube overlaps [lo, hi] (m).
void Occupy(const LatticeSpec& spec, const std::array<double, 3>& lo, const std::array<double, 3>& hi,
            std::vector<uint8_t>* occ) {
  for (int i = spec.x_min; i <= spec.x_max; ++i)
    for (int j = spec.y_min; j <= spec.y_max; ++j)
      for (int k = spec.z_min; k <= spec.z_max; ++k) {
        const double c[3] = {i * 0.02, j * 0.02, k * 0.02};
        bool in = true;
        for (int a = 0; a < 3; ++a) in = in && c[a] + 0.01 > lo[a] && c[a] - 0.01 < hi[a];
        if (in) (*occ)[spec.flat({i, j, k})] = 1;
      }
}

// The trial that pushed a cereal box 188 mm: a 100 mm box picked at (0.14, 0.30) and carried to
// (-0.26, 0.32) with the TCP at 0.28 m straight over a 260 mm cereal box at (-0.13, 0.36). The
// tool's free mask allowed it (the TCP is 20 mm above the cereal's top); the box hanging below
// the TCP does not fit.
TEST(PayloadClearance, ACarryOverATallObjectIsBlockedAndHigherIsClear) {
  const LatticeSpec spec = Spec();
  std::vector<uint8_t> occ(spec.num_cells(), 0);
  Occupy(spec, {-0.17, 0.26, 0.0}, {-0.09, 0.46, 0.26}, &occ);   // the cereal box
  Occupy(spec, {0.09, 0.25, 0.0}, {0.19, 0.35, 0.10}, &occ);     // the box where it stood
  // The task builder's payload for the picked box: 6 cells below the TCP, +-2 x +-3 cells across.
  TaskBuilder builder(spec, TaskBuilderConfig());
  Instruction ins;
  ASSERT_TRUE(ParseInstruction("put the orange box beside the cereal box", &ins).ok());
  const std::vector<Detection> dets = {{"box", {0.14, 0.30, 0.0515}, {0.099, 0.10, 0.103}, 0.9, "orange"},
                                       {"cereal", {-0.13, 0.36, 0.13}, {0.08, 0.197, 0.26}, 0.9, "orange"}};
  std::vector<uint8_t> free(spec.num_cells(), 1);
  TaskRequest req;
  ASSERT_TRUE(builder.Build(ins, dets, free, {10, 0, 10}, "", &req, &occ).ok());
  EXPECT_EQ(req.payload.below_cells, 6);
  EXPECT_EQ(req.payload.rx_cells, 2);
  EXPECT_EQ(req.payload.ry_cells, 3);  // 50 mm rounds up

  PayloadClearance pc(spec, PayloadClearanceConfig{});
  const Cell grasp = req.waypoints[1].cell, place = req.waypoints[4].cell;
  ASSERT_TRUE(pc.Set(occ, req.payload, {{grasp[0], grasp[1]}, {place[0], place[1]}}).ok());
  // The executed carry: x from 0.14 to -0.26 at y 0.30, TCP z 0.28 (cell 14).
  std::vector<Cell> carry;
  for (int x = 7; x >= -13; --x) carry.push_back({x, 15, 14});
  const int k = pc.FirstBlocked(carry);
  ASSERT_GE(k, 0);
  EXPECT_GE(carry[k][0], -11);  // blocked over or next to the cereal box (x -0.17 .. -0.09)
  EXPECT_LE(carry[k][0], -1);
  // Above the cereal's top by the payload's height it is clear; so is the pick column itself
  // (where the box stands) and the place column.
  EXPECT_TRUE(pc.Clear({-6, 18, 21}));
  EXPECT_TRUE(pc.Clear({grasp[0], grasp[1], grasp[2]}));
  EXPECT_TRUE(pc.Clear({place[0], place[1], place[2]}));
  // Low over open table: the payload would reach into the table.
  EXPECT_FALSE(pc.Clear({0, -15, 5}));
  EXPECT_TRUE(pc.Clear({0, -15, 8}));
  // Restrict takes exactly the cells that are not clear out of a free mask.
  std::vector<uint8_t> f(spec.num_cells(), 1);
  const int removed = pc.Restrict(&f);
  EXPECT_GT(removed, 0);
  EXPECT_EQ(f[spec.flat({-6, 18, 14})], 0);
  EXPECT_EQ(f[spec.flat({-6, 18, 21})], 1);
  EXPECT_EQ(f[spec.flat({grasp[0], grasp[1], grasp[2]})], 1);
}

TEST(PayloadClearance, NothingCarriedIsAlwaysClearAndBadInputIsAnError) {
  const LatticeSpec spec = Spec();
  std::vector<uint8_t> occ(spec.num_cells(), 1);
  PayloadClearance pc(spec, PayloadClearanceConfig{});
  ASSERT_TRUE(pc.Set(occ, Payload{}, {}).ok());
  EXPECT_TRUE(pc.Clear({0, 0, 1}));
  std::vector<uint8_t> f(spec.num_cells(), 1);
  EXPECT_EQ(pc.Restrict(&f), 0);
  EXPECT_EQ(pc.Set(std::vector<uint8_t>(10, 0), Payload{3, 1, 1}, {}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(pc.Set(occ, Payload{-1, 0, 0}, {}).code(), StatusCode::kInvalidArgument);
  std::vector<uint8_t> small(5, 1);
  EXPECT_EQ(pc.Restrict(&small), 0);  // a wrong-sized mask is left as it is
  EXPECT_EQ(pc.Restrict(nullptr), 0);
}

}  // namespace
}  // namespace pathformer
