#include "pathformer/planning/path_metrics.h"

#include <gtest/gtest.h>

#include "pathformer/policy/onnx_policy.h"

namespace pathformer {
namespace {

// Expected values printed by python_train/pathformer/metrics.py for the same inputs.
struct Case {
  std::vector<Cell> pred;
  double stepwise, precision, recall, f1;
  bool valid, success;
  const char* error;
};

TEST(PathMetrics, MatchesPythonReference) {
  const LatticeSpec L = DefaultLatticeSpec();
  const Cell start{0, 0, 0};
  const std::vector<Cell> gt = {{1, 0, 0}, {1, 1, 0}, {2, 1, 0}, {3, 1, 0}};
  const std::vector<Cell> wps = {{1, 1, 0}, {3, 1, 0}};
  const std::vector<Case> cases = {
      {gt, 1.0, 1.0, 1.0, 1.0, true, true, "none"},
      {{{1, 0, 0}, {1, 1, 0}}, 0.5, 1.0, 0.5, 2.0 / 3.0, true, false, "E1"},
      {{{0, 1, 0}, {1, 1, 0}, {2, 1, 0}, {3, 1, 0}}, 0.75, 0.75, 0.75, 0.75, true, true, "E2"},
      {{{1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {3, 1, 0}}, 0.75, 0.75, 0.75, 0.75, true, false, "E2"},
      {{{1, 0, 0}, {1, 1, 0}, {1, 1, 1}}, 0.5, 2.0 / 3.0, 0.5, 0.5714285714285715, true, false, "other"},
      {{}, 0.0, 0.0, 0.0, 0.0, true, false, "E1"},
      {{{2, 0, 0}}, 0.0, 0.0, 0.0, 0.0, false, false, "other"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const TrajectoryScore s = ScoreTrajectory(start, wps, c.pred, gt, nullptr, L);
    EXPECT_DOUBLE_EQ(s.stepwise, c.stepwise) << i;
    EXPECT_DOUBLE_EQ(s.precision, c.precision) << i;
    EXPECT_DOUBLE_EQ(s.recall, c.recall) << i;
    EXPECT_NEAR(s.f1, c.f1, 1e-15) << i;
    EXPECT_EQ(s.valid, c.valid) << i;
    EXPECT_EQ(s.success, c.success) << i;
    EXPECT_EQ(s.error, c.error) << i;
    EXPECT_EQ(s.length_ratio.has_value(), c.success) << i;
  }
  std::vector<TrajectoryScore> scores;
  for (int i : {0, 1, 3}) scores.push_back(ScoreTrajectory(start, wps, cases[i].pred, gt, nullptr, L));
  const nlohmann::json a = AggregateScores(scores);
  EXPECT_EQ(a["n"], 3);
  EXPECT_DOUBLE_EQ(a["stepwise_accuracy"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(a["precision"].get<double>(), 0.9166666666666666);
  EXPECT_DOUBLE_EQ(a["f1"].get<double>(), 0.8055555555555555);
  EXPECT_DOUBLE_EQ(a["success_rate"].get<double>(), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(a["length_ratio"].get<double>(), 1.0);
  EXPECT_EQ(a["errors"]["E1"], 1);
  EXPECT_EQ(a["errors"]["E2"], 1);
  EXPECT_EQ(AggregateScores({}).dump(), "{\"n\":0}");
}

TEST(PathMetrics, CollisionFreeUsesTheMask) {
  const LatticeSpec L = DefaultLatticeSpec();
  std::vector<std::uint8_t> free(L.num_cells(), 1);
  const std::vector<Cell> path = {{1, 0, 0}, {2, 0, 0}};
  EXPECT_TRUE(IsCollisionFree(path, &free, L));
  free[L.flat({2, 0, 0})] = 0;
  EXPECT_FALSE(IsCollisionFree(path, &free, L));
  EXPECT_FALSE(IsSuccessfulPath({0, 0, 0}, path, {{2, 0, 0}}, &free, L));
  EXPECT_TRUE(IsSuccessfulPath({0, 0, 0}, path, {{2, 0, 0}}, nullptr, L));
  EXPECT_FALSE(IsValidPath({0, 0, 0}, {{0, 0, -1}}, L));  // leaves the box
}

// A trajectory's `valid` is legality under the decoder's masks: an adjacent path through a blocked
// cell is not valid (nor collision free) with the mask, valid without one (pathformer.metrics).
TEST(PathMetrics, ValidIncludesFreeSpace) {
  const LatticeSpec L = DefaultLatticeSpec();
  std::vector<std::uint8_t> free(L.num_cells(), 1);
  const Cell start{0, 0, 0};
  const std::vector<Cell> path = {{1, 0, 0}, {2, 0, 0}};
  free[L.flat({1, 0, 0})] = 0;
  const TrajectoryScore masked = ScoreTrajectory(start, {{2, 0, 0}}, path, path, &free, L);
  EXPECT_TRUE(IsValidPath(start, path, L));
  EXPECT_FALSE(masked.collision_free);
  EXPECT_FALSE(masked.valid);
  EXPECT_FALSE(masked.success);
  const TrajectoryScore unmasked = ScoreTrajectory(start, {{2, 0, 0}}, path, path, nullptr, L);
  EXPECT_TRUE(unmasked.valid);
  EXPECT_TRUE(unmasked.success);
  const nlohmann::json a = AggregateScores({masked, unmasked});
  EXPECT_DOUBLE_EQ(a["valid_rate"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(a["collision_free_rate"].get<double>(), 0.5);
}

}  // namespace
}  // namespace pathformer
