#include "pathformer/planning/path_smoother.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "pathformer/planning/astar.h"

namespace pathformer {
namespace {

LatticeSpec SmallLattice() {
  LatticeSpec s;
  s.resolution_m = 0.02;
  s.x_min = 0;
  s.x_max = 15;
  s.y_min = -8;
  s.y_max = 7;
  s.z_min = 0;
  s.z_max = 9;
  return s;
}

// A seeded refusal of some cells (a stand-in for the arm mask's verdicts), counting its calls.
class RefuseSome : public CellFilter {
 public:
  RefuseSome(int n_cells, double p, uint32_t seed) : refused_(n_cells, 0) {
    std::mt19937 rng(seed);
    std::bernoulli_distribution bit(p);
    for (auto& r : refused_) r = bit(rng) ? 1 : 0;
  }
  bool Allowed(int flat) override {
    ++calls;
    return refused_[flat] == 0;
  }
  bool refused(int flat) const { return refused_[flat] != 0; }
  int calls = 0;

 private:
  std::vector<uint8_t> refused_;
};

double CentreLength(const std::vector<Cell>& path, const std::vector<int>& corners) {
  double len = 0.0;
  for (std::size_t k = 1; k < corners.size(); ++k) {
    const Cell& a = path[corners[k - 1]];
    const Cell& b = path[corners[k]];
    len += std::sqrt(double((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) + (b[2] - a[2]) * (b[2] - a[2])));
  }
  return len;
}

// The slow reference: every segment sampled every 1 mm (and at its ends), each sample's cell
// (nearest centre) looked up in the lattice, the free mask and the filter's refusals.
void ExpectSegmentsUsable(const LatticeSpec& L, const std::vector<uint8_t>& free, const RefuseSome* refuse,
                          const std::vector<Cell>& path, const std::vector<int>& corners) {
  for (std::size_t k = 1; k < corners.size(); ++k) {
    const Eigen::Vector3d a = L.resolution_m * Eigen::Vector3d(path[corners[k - 1]][0], path[corners[k - 1]][1], path[corners[k - 1]][2]);
    const Eigen::Vector3d b = L.resolution_m * Eigen::Vector3d(path[corners[k]][0], path[corners[k]][1], path[corners[k]][2]);
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.001)));
    for (int s = 0; s <= n; ++s) {
      const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(s) / n);
      Cell c;
      for (int ax = 0; ax < 3; ++ax) c[ax] = static_cast<int>(std::lround(p[ax] / L.resolution_m));
      ASSERT_TRUE(L.in_bounds(c)) << CellText(c);
      EXPECT_TRUE(free[L.flat(c)]) << "segment " << k << " passes blocked cell " << CellText(c);
      if (refuse != nullptr) EXPECT_FALSE(refuse->refused(L.flat(c))) << "segment " << k << " passes refused cell " << CellText(c);
    }
  }
}

// Supercover: every cell a dense sampling of the segment meets is in it (nothing missed), and
// every cell in it has its closed cube within reach of the segment (nothing invented).
TEST(PathSmoother, SupercoverContainsEveryTouchedCellAndNothingElse) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(-6, 6);
  std::vector<Cell> cover;
  for (int trial = 0; trial < 400; ++trial) {
    Cell a{coord(rng), coord(rng), coord(rng)}, b{coord(rng), coord(rng), coord(rng)};
    if (trial % 4 == 0) b = {a[0] + 3, a[1] + 3, a[2] + (trial % 8 == 0 ? 3 : 0)};  // exact diagonals: corners, edges
    PathSmoother::SupercoverCells(a, b, &cover);
    ASSERT_FALSE(cover.empty());
    EXPECT_EQ(cover.front(), a);
    EXPECT_EQ(cover.back(), b);
    const std::set<Cell> set(cover.begin(), cover.end());
    EXPECT_EQ(set.size(), cover.size()) << "duplicates";
    const Eigen::Vector3d pa(a[0], a[1], a[2]), pb(b[0], b[1], b[2]);
    const int n = 1500;
    for (int s = 0; s <= n; ++s) {
      const Eigen::Vector3d p = pa + (pb - pa) * (static_cast<double>(s) / n);
      // Both neighbours of a sample within 1e-9 of a boundary: the segment touches both cubes.
      for (int corner = 0; corner < 8; ++corner) {
        Cell c;
        for (int ax = 0; ax < 3; ++ax) c[ax] = static_cast<int>(std::lround(p[ax] + ((corner >> ax) & 1 ? 1e-9 : -1e-9)));
        EXPECT_TRUE(set.count(c)) << "missed " << CellText(c) << " on " << CellText(a) << " -> " << CellText(b);
      }
    }
    for (const Cell& c : cover) {
      // Slab test of the segment against the closed cube [c - 0.5, c + 0.5].
      double t0 = 0.0, t1 = 1.0;
      for (int ax = 0; ax < 3; ++ax) {
        const double d = pb[ax] - pa[ax], lo = c[ax] - 0.5 - 1e-9 - pa[ax], hi = c[ax] + 0.5 + 1e-9 - pa[ax];
        if (d == 0.0) {
          if (lo > 0.0 || hi < 0.0) t0 = 2.0;
          continue;
        }
        const double u = lo / d, v = hi / d;
        t0 = std::max(t0, std::min(u, v));
        t1 = std::min(t1, std::max(u, v));
      }
      EXPECT_LE(t0, t1) << CellText(c) << " does not touch " << CellText(a) << " -> " << CellText(b);
    }
  }
}

TEST(PathSmoother, OpenSpaceStaircaseBecomesOneSegment) {
  const LatticeSpec L = SmallLattice();
  const std::vector<uint8_t> free(L.num_cells(), 1);
  std::vector<Cell> path{{2, -3, 1}};
  for (int i = 0; i < 5; ++i) {
    for (int ax = 0; ax < 3; ++ax) {
      Cell c = path.back();
      ++c[ax];
      path.push_back(c);
    }
  }
  for (auto method : {PathSmoother::Config::Method::kGreedy, PathSmoother::Config::Method::kShortest}) {
    PathSmoother::Config c;
    c.method = method;
    PathSmoother smoother(L, c);
    std::vector<int> corners;
    ASSERT_TRUE(smoother.Smooth(free, nullptr, path, {}, &corners).ok());
    EXPECT_EQ(corners, (std::vector<int>{0, static_cast<int>(path.size()) - 1}));
    EXPECT_NEAR(CentreLength(path, corners), 5.0 * std::sqrt(3.0), 1e-9);
    // A fixed index stays a corner: two segments, through it.
    ASSERT_TRUE(smoother.Smooth(free, nullptr, path, {7}, &corners).ok());
    EXPECT_EQ(corners, (std::vector<int>{0, 7, static_cast<int>(path.size()) - 1}));
  }
}

// The free mask is tested along a segment before the (costly) filter is asked about it.
TEST(PathSmoother, FilterIsAskedOnlyAboutSegmentsFreeInTheMask) {
  const LatticeSpec L = SmallLattice();
  std::vector<uint8_t> free(L.num_cells(), 1);
  free[L.flat({3, 1, 2})] = 0;  // the corner the diagonal would graze
  const std::vector<Cell> path{{3, 0, 2}, {4, 0, 2}, {4, 1, 2}};
  RefuseSome none(L.num_cells(), 0.0, 1);
  PathSmoother smoother(L, PathSmoother::Config());
  std::vector<int> corners;
  ASSERT_TRUE(smoother.Smooth(free, &none, path, {}, &corners).ok());
  EXPECT_EQ(corners, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(none.calls, 0);
  free[L.flat({3, 1, 2})] = 1;
  ASSERT_TRUE(smoother.Smooth(free, &none, path, {}, &corners).ok());
  EXPECT_EQ(corners, (std::vector<int>{0, 2}));
  EXPECT_GT(none.calls, 0);
}

// Seeded random maps and refusals, A* paths through two waypoints: the smoothed path never
// passes a blocked or refused cell (dense 1 mm reference), keeps its ends and waypoints, and is
// no longer than the lattice path; the shortest chain is no longer than the greedy one.
TEST(PathSmoother, RandomMapsSmoothedPathsStayInUsableCells) {
  const LatticeSpec L = SmallLattice();
  AStarPlanner astar(L);
  std::mt19937 rng(2024);
  int planned = 0, shortened = 0;
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<uint8_t> free(L.num_cells());
    std::bernoulli_distribution blocked(0.05 + 0.25 * (trial % 4) / 3.0);
    for (auto& f : free) f = blocked(rng) ? 0 : 1;
    RefuseSome refuse(L.num_cells(), trial % 2 == 0 ? 0.0 : 0.08, 100 + trial);
    auto random_free = [&](Cell* c) {
      for (int k = 0; k < 1000; ++k) {
        *c = L.unflat(std::uniform_int_distribution<int>(0, L.num_cells() - 1)(rng));
        if (free[L.flat(*c)] && !refuse.refused(L.flat(*c))) return true;
      }
      return false;
    };
    Cell start, w1, w2;
    if (!random_free(&start) || !random_free(&w1) || !random_free(&w2)) continue;
    std::vector<Cell> rest;
    if (!astar.PlanThrough(free, start, {w1, w2}, &rest, &refuse).ok() || rest.empty()) continue;
    std::vector<Cell> path{start};
    path.insert(path.end(), rest.begin(), rest.end());
    const int i_w1 = static_cast<int>(std::find(path.begin() + 1, path.end(), w1) - path.begin());
    ASSERT_LT(i_w1, static_cast<int>(path.size()));
    ++planned;
    std::vector<int> all(path.size());
    for (std::size_t i = 0; i < path.size(); ++i) all[i] = static_cast<int>(i);
    const double lattice_len = CentreLength(path, all);
    double greedy_len = 0.0;
    for (auto method : {PathSmoother::Config::Method::kGreedy, PathSmoother::Config::Method::kShortest}) {
      PathSmoother::Config c;
      c.method = method;
      c.max_span_steps = trial % 3 == 0 ? 6 : 0;
      PathSmoother smoother(L, c);
      std::vector<int> corners;
      ASSERT_TRUE(smoother.Smooth(free, &refuse, path, {i_w1}, &corners).ok());
      ASSERT_GE(corners.size(), 2u);
      EXPECT_EQ(corners.front(), 0);
      EXPECT_EQ(corners.back(), static_cast<int>(path.size()) - 1);
      EXPECT_TRUE(std::is_sorted(corners.begin(), corners.end()));
      EXPECT_EQ(std::adjacent_find(corners.begin(), corners.end()), corners.end());
      EXPECT_NE(std::find(corners.begin(), corners.end(), i_w1), corners.end()) << "waypoint dropped";
      for (std::size_t k = 1; k < corners.size(); ++k) {
        if (c.max_span_steps > 0) EXPECT_LE(corners[k] - corners[k - 1], c.max_span_steps);
      }
      ExpectSegmentsUsable(L, free, &refuse, path, corners);
      const double len = CentreLength(path, corners);
      EXPECT_LE(len, lattice_len + 1e-9);
      if (method == PathSmoother::Config::Method::kGreedy) {
        greedy_len = len;
        shortened += len < lattice_len - 1e-9 ? 1 : 0;
      } else {
        EXPECT_LE(len, greedy_len + 1e-9);
      }
    }
  }
  EXPECT_GE(planned, 30);
  EXPECT_GE(shortened, planned / 2);  // diagonal displacements are the rule, not the exception
}

TEST(PathSmoother, BadInputIsAnErrorNotACrash) {
  const LatticeSpec L = SmallLattice();
  const std::vector<uint8_t> free(L.num_cells(), 1);
  PathSmoother smoother(L, PathSmoother::Config());
  std::vector<int> corners;
  const std::vector<Cell> path{{1, 0, 1}, {2, 0, 1}, {2, 1, 1}};
  EXPECT_EQ(smoother.Smooth(std::vector<uint8_t>(5, 1), nullptr, path, {}, &corners).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(smoother.Smooth(free, nullptr, {{1, 0, 1}, {99, 0, 1}}, {}, &corners).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(smoother.Smooth(free, nullptr, path, {3}, &corners).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(smoother.SmoothLeg(free, nullptr, path, 2, 1, &corners).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(smoother.Smooth(free, nullptr, {{1, 0, 1}}, {}, &corners).ok());
  EXPECT_EQ(corners, std::vector<int>{0});
  // A segment to a cell outside the lattice is never clear.
  EXPECT_FALSE(smoother.SegmentClear(free, nullptr, {14, 6, 8}, {17, 6, 8}));
}

}  // namespace
}  // namespace pathformer
