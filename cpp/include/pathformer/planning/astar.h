// Exact A* over the free cells of the lattice (6-connected, unit cost, Manhattan heuristic, which
// is consistent here, so the first expansion of the goal is optimal). It is the decoder's
// fallback and a benchmark peer. The per-cell arrays are allocated once per lattice and reset
// lazily with a generation stamp, so a plan does not touch all 70k cells.
#pragma once

#include <cstdint>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"
#include "pathformer/planning/cell_filter.h"

namespace pathformer {

class AStarPlanner {
 public:
  struct Config {
    int max_expansions = 0;  // 0 = unlimited; otherwise give up (NoSolution) after this many
  };

  explicit AStarPlanner(const LatticeSpec& lattice);
  AStarPlanner(const LatticeSpec& lattice, const Config& config);

  // Shortest path from start to goal through free cells. free: lattice.num_cells() bytes,
  // 1 = free, flat lattice order. path: start excluded, goal included (empty if start == goal).
  // Errors: OutOfRange for a start/goal outside the lattice or not free, NoSolution if the goal
  // is unreachable. allowed (optional): cells it refuses are not entered either (the goal is
  // always allowed).
  Status Plan(const std::vector<std::uint8_t>& free, const Cell& start, const Cell& goal,
              std::vector<Cell>* path, CellFilter* allowed = nullptr);

  // Shortest legs start -> waypoints[0] -> ... -> waypoints.back(), concatenated.
  Status PlanThrough(const std::vector<std::uint8_t>& free, const Cell& start,
                     const std::vector<Cell>& waypoints, std::vector<Cell>* path,
                     CellFilter* allowed = nullptr);

  int last_expansions() const { return expansions_; }
  const LatticeSpec& lattice() const { return lattice_; }

 private:
  struct Entry {
    int f;
    int h;
    int cell;
  };
  int Heuristic(int i, int j, int k, const Cell& goal_ijk) const;

  LatticeSpec lattice_;
  Config config_;
  std::vector<std::uint32_t> stamp_;  // == generation_: g_/parent_ valid for this plan
  std::vector<std::int32_t> g_;
  std::vector<std::int32_t> parent_;
  std::vector<std::uint8_t> closed_;
  std::vector<Entry> heap_;
  std::vector<Cell> leg_;
  std::uint32_t generation_ = 0;
  int expansions_ = 0;
};

}  // namespace pathformer
