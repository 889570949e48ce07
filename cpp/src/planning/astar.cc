#include "pathformer/planning/astar.h"

#include <algorithm>
#include <cstdlib>
#include <string>

namespace pathformer {
namespace {

std::string CellStr(const Cell& c) {
  return "[" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) +
         "]";
}

// Min-heap order on (f, h, cell): deterministic, and among equal f prefers nodes nearer the goal.
struct HeapGreater {
  template <typename E>
  bool operator()(const E& a, const E& b) const {
    if (a.f != b.f) return a.f > b.f;
    if (a.h != b.h) return a.h > b.h;
    return a.cell > b.cell;
  }
};

}  // namespace

AStarPlanner::AStarPlanner(const LatticeSpec& lattice) : AStarPlanner(lattice, Config()) {}

AStarPlanner::AStarPlanner(const LatticeSpec& lattice, const Config& config)
    : lattice_(lattice), config_(config) {
  const std::size_t n = lattice_.num_cells() > 0 ? lattice_.num_cells() : 0;
  stamp_.assign(n, 0);
  g_.assign(n, 0);
  parent_.assign(n, -1);
  closed_.assign(n, 0);
  heap_.reserve(1024);
}

int AStarPlanner::Heuristic(int i, int j, int k, const Cell& goal_ijk) const {
  return std::abs(i - goal_ijk[0]) + std::abs(j - goal_ijk[1]) + std::abs(k - goal_ijk[2]);
}

Status AStarPlanner::Plan(const std::vector<std::uint8_t>& free, const Cell& start,
                          const Cell& goal, std::vector<Cell>* path, CellFilter* allowed) {
  if (path == nullptr) return InvalidArgument("null path");
  path->clear();
  expansions_ = 0;
  if (static_cast<int>(free.size()) != lattice_.num_cells()) {
    return InvalidArgument("free mask has " + std::to_string(free.size()) +
                           " cells, the lattice has " + std::to_string(lattice_.num_cells()));
  }
  for (const Cell* c : {&start, &goal}) {
    const char* name = c == &start ? "start" : "goal";
    if (!lattice_.in_bounds(*c)) return OutOfRange(std::string(name) + " " + CellStr(*c) + " is outside the lattice");
    if (!free[lattice_.flat(*c)]) return OutOfRange(std::string(name) + " " + CellStr(*c) + " is not a free cell");
  }
  if (start == goal) return Status::Ok();
  if (++generation_ == 0) {  // wrapped: invalidate every stamp once
    std::fill(stamp_.begin(), stamp_.end(), 0);
    generation_ = 1;
  }
  const int sx = lattice_.sx(), sy = lattice_.sy(), sz = lattice_.sz();
  const Cell goal_ijk{goal[0] - lattice_.x_min, goal[1] - lattice_.y_min, goal[2] - lattice_.z_min};
  const int s = lattice_.flat(start);
  const int target = lattice_.flat(goal);
  const int strides[3] = {sy * sz, sz, 1};
  auto ijk = [&](int f, int* i, int* j, int* k) {
    *k = f % sz;
    *j = (f / sz) % sy;
    *i = f / (sz * sy);
  };
  heap_.clear();
  stamp_[s] = generation_;
  g_[s] = 0;
  parent_[s] = -1;
  closed_[s] = 0;
  {
    int i, j, k;
    ijk(s, &i, &j, &k);
    const int h = Heuristic(i, j, k, goal_ijk);
    heap_.push_back({h, h, s});
  }
  bool found = false;
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), HeapGreater());
    const Entry e = heap_.back();
    heap_.pop_back();
    if (closed_[e.cell] || e.f - e.h != g_[e.cell]) continue;  // stale entry
    closed_[e.cell] = 1;
    if (e.cell == target) {
      found = true;
      break;
    }
    if (config_.max_expansions > 0 && expansions_ >= config_.max_expansions) break;
    ++expansions_;
    int i, j, k;
    ijk(e.cell, &i, &j, &k);
    const int c[3] = {i, j, k};
    const int dims[3] = {sx, sy, sz};
    const int g_next = g_[e.cell] + 1;
    for (int m = 0; m < kNumMoves; ++m) {
      int n = e.cell;
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const int v = c[a] + kMoves[m][a];
        if (v < 0 || v >= dims[a]) inside = false;
        n += kMoves[m][a] * strides[a];
      }
      if (!inside || !free[n]) continue;
      if (allowed != nullptr && n != target && stamp_[n] != generation_ && !allowed->Allowed(n)) continue;
      if (stamp_[n] != generation_) {
        stamp_[n] = generation_;
        closed_[n] = 0;
      } else if (closed_[n] || g_[n] <= g_next) {
        continue;
      }
      g_[n] = g_next;
      parent_[n] = e.cell;
      const int h = Heuristic(c[0] + kMoves[m][0], c[1] + kMoves[m][1], c[2] + kMoves[m][2],
                              goal_ijk);
      heap_.push_back({g_next + h, h, n});
      std::push_heap(heap_.begin(), heap_.end(), HeapGreater());
    }
  }
  if (!found) {
    return NoSolution("no free path from " + CellStr(start) + " to " + CellStr(goal) +
                      (config_.max_expansions > 0 && expansions_ >= config_.max_expansions
                           ? " within the expansion budget"
                           : ""));
  }
  path->resize(g_[target]);
  for (int f = target, idx = g_[target] - 1; f != s; f = parent_[f], --idx) {
    (*path)[idx] = lattice_.unflat(f);
  }
  return Status::Ok();
}

Status AStarPlanner::PlanThrough(const std::vector<std::uint8_t>& free, const Cell& start,
                                 const std::vector<Cell>& waypoints, std::vector<Cell>* path,
                                 CellFilter* allowed) {
  if (path == nullptr) return InvalidArgument("null path");
  path->clear();
  Cell from = start;
  for (std::size_t w = 0; w < waypoints.size(); ++w) {
    Status s = Plan(free, from, waypoints[w], &leg_, allowed);
    if (!s.ok()) {
      path->clear();
      return Status(s.code(), "waypoint " + std::to_string(w) + ": " + s.message());
    }
    path->insert(path->end(), leg_.begin(), leg_.end());
    from = waypoints[w];
  }
  return Status::Ok();
}

}  // namespace pathformer
