#include "pathformer/planning/astar.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <deque>
#include <random>
#include <vector>

#include "pathformer/policy/onnx_policy.h"

namespace pathformer {
namespace {

LatticeSpec SmallLattice() {
  LatticeSpec s;
  s.resolution_m = 0.02;
  s.x_min = -6;
  s.x_max = 5;
  s.y_min = -4;
  s.y_max = 5;
  s.z_min = 0;
  s.z_max = 7;
  return s;
}

// Reference: breadth-first search distance (cells) or -1 when unreachable.
int BfsDistance(const LatticeSpec& L, const std::vector<std::uint8_t>& free, const Cell& a, const Cell& b) {
  std::vector<int> dist(L.num_cells(), -1);
  std::deque<int> q{L.flat(a)};
  dist[L.flat(a)] = 0;
  while (!q.empty()) {
    const int f = q.front();
    q.pop_front();
    const Cell c = L.unflat(f);
    if (c == b) return dist[f];
    for (const auto& m : kMoves) {
      const Cell n{c[0] + m[0], c[1] + m[1], c[2] + m[2]};
      if (!L.in_bounds(n) || !free[L.flat(n)] || dist[L.flat(n)] >= 0) continue;
      dist[L.flat(n)] = dist[f] + 1;
      q.push_back(L.flat(n));
    }
  }
  return -1;
}

void ExpectValidPath(const LatticeSpec& L, const std::vector<std::uint8_t>& free, const Cell& start,
                     const Cell& goal, const std::vector<Cell>& path) {
  Cell prev = start;
  for (const Cell& c : path) {
    ASSERT_TRUE(L.in_bounds(c));
    ASSERT_TRUE(free[L.flat(c)]);
    ASSERT_EQ(std::abs(c[0] - prev[0]) + std::abs(c[1] - prev[1]) + std::abs(c[2] - prev[2]), 1);
    prev = c;
  }
  ASSERT_EQ(prev, goal);
}

void RandomGridTrials(const LatticeSpec& L, int trials, double p_free, unsigned seed,
                      int* reachable, int* unreachable) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution is_free(p_free);
  std::uniform_int_distribution<int> cell(0, L.num_cells() - 1);
  AStarPlanner astar(L);
  std::vector<std::uint8_t> free(L.num_cells());
  std::vector<Cell> path;
  for (int t = 0; t < trials; ++t) {
    for (auto& v : free) v = is_free(rng);
    Cell a = L.unflat(cell(rng)), b = L.unflat(cell(rng));
    free[L.flat(a)] = free[L.flat(b)] = 1;
    const int ref = BfsDistance(L, free, a, b);
    Status s = astar.Plan(free, a, b, &path);
    if (ref < 0) {
      ++*unreachable;
      EXPECT_EQ(s.code(), StatusCode::kNoSolution) << s.ToString();
      EXPECT_TRUE(path.empty());
    } else {
      ++*reachable;
      ASSERT_TRUE(s.ok()) << s.ToString();
      EXPECT_EQ(static_cast<int>(path.size()), ref) << "trial " << t;
      ExpectValidPath(L, free, a, b, path);
    }
  }
}

TEST(AStarPlanner, ShortestOnRandomSmallGrids) {
  int reachable = 0, unreachable = 0;
  RandomGridTrials(SmallLattice(), 400, 0.40, 7, &reachable, &unreachable);
  std::printf("small grids: %d reachable (lengths equal BFS), %d unreachable (NoSolution)\n", reachable,
              unreachable);
  // the density is chosen so both outcomes occur
  EXPECT_GT(reachable, 50);
  EXPECT_GT(unreachable, 20);
}

TEST(AStarPlanner, ShortestOnRandomFullLattices) {
  int reachable = 0, unreachable = 0;
  RandomGridTrials(DefaultLatticeSpec(), 20, 0.75, 11, &reachable, &unreachable);
  EXPECT_GT(reachable, 5);
}

TEST(AStarPlanner, UnreachableGoalFailsCleanly) {
  const LatticeSpec L = SmallLattice();
  std::vector<std::uint8_t> free(L.num_cells(), 1);
  // a wall at x = 0 splits the box
  for (int y = L.y_min; y <= L.y_max; ++y)
    for (int z = L.z_min; z <= L.z_max; ++z) free[L.flat({0, y, z})] = 0;
  AStarPlanner astar(L);
  std::vector<Cell> path{{1, 1, 1}};
  Status s = astar.Plan(free, {-3, 0, 2}, {3, 0, 2}, &path);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution) << s.ToString();
  EXPECT_TRUE(path.empty());
  // the planner stays usable afterwards
  ASSERT_TRUE(astar.Plan(free, {-3, 0, 2}, {-5, 4, 7}, &path).ok());
  EXPECT_EQ(path.size(), 2u + 4u + 5u);
}

TEST(AStarPlanner, EndpointErrorsAndTrivialPlan) {
  const LatticeSpec L = SmallLattice();
  std::vector<std::uint8_t> free(L.num_cells(), 1);
  free[L.flat({1, 1, 1})] = 0;
  AStarPlanner astar(L);
  std::vector<Cell> path;
  EXPECT_EQ(astar.Plan(free, {1, 1, 1}, {2, 2, 2}, &path).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(astar.Plan(free, {2, 2, 2}, {1, 1, 1}, &path).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(astar.Plan(free, {2, 2, 2}, {2, 2, 99}, &path).code(), StatusCode::kOutOfRange);
  std::vector<std::uint8_t> wrong(5, 1);
  EXPECT_EQ(astar.Plan(wrong, {2, 2, 2}, {3, 2, 2}, &path).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(astar.Plan(free, {2, 2, 2}, {2, 2, 2}, &path).ok());
  EXPECT_TRUE(path.empty());
}

TEST(AStarPlanner, PlanThroughConcatenatesShortestLegs) {
  const LatticeSpec L = SmallLattice();
  std::vector<std::uint8_t> free(L.num_cells(), 1);
  AStarPlanner astar(L);
  std::vector<Cell> path;
  const std::vector<Cell> wps = {{3, 0, 0}, {3, 0, 0}, {3, 2, 5}};
  ASSERT_TRUE(astar.PlanThrough(free, {0, 0, 0}, wps, &path).ok());
  EXPECT_EQ(path.size(), 3u + 0u + 7u);
  EXPECT_EQ(path[2], (Cell{3, 0, 0}));
  EXPECT_EQ(path.back(), (Cell{3, 2, 5}));
  ExpectValidPath(L, free, {0, 0, 0}, {3, 2, 5}, path);
}

TEST(AStarPlanner, ExpansionBudget) {
  const LatticeSpec L = SmallLattice();
  std::vector<std::uint8_t> free(L.num_cells(), 1);
  AStarPlanner::Config c;
  c.max_expansions = 3;
  AStarPlanner astar(L, c);
  std::vector<Cell> path;
  EXPECT_EQ(astar.Plan(free, {-6, -4, 0}, {5, 5, 7}, &path).code(), StatusCode::kNoSolution);
}

}  // namespace
}  // namespace pathformer
