// The arm-aware lattice mask: a free mask (the TCP's clearance, LatticeOccupancy / the corpus)
// with every cell cleared where the arm itself (every checked link, at the tool-down IK solution
// of that TCP cell) collides with the current map. The decoder and A* then plan on cells the
// whole arm can occupy, so first paths do not drive the wrist or forearm into a tall object.
//
// Per cell, once (map-independent): the configuration (tool-down IK, seeded by the solution of
// the neighbour the breadth-first sweep of Prepare() reached it from: a lattice path's IK chain
// is seeded by its previous cell too), its table / self verdict, and the padded AABBs of the
// shapes checked against the map, plus their union (stored as floats rounded outwards).
// Per map (CollisionChecker::environment_version), per free cell, cheapest first:
//   1. the union box holds no obstacle (the checker's summed-volume table, O(1)): legal;
//   2. no shape's box holds one: legal (the broad phase is exact: an AABB contains its shape);
//   3. no slice of a shape holds one (CollisionChecker::EnvironmentMayTouchAt): legal;
//   4. otherwise the full check (CollisionChecker::InCollision at the cell's configuration), or,
//      with Config::exact = false, masked on the broad phase alone.
// Invariant: a cell the full check at CellConfiguration() says collides is never left legal (the
// steps 1-2 only skip cells that provably hold nothing); with exact = true the mask equals that
// check cell for cell. Verdicts are cached until the environment changes.
//
// Not thread-safe (borrows the planner's IK solver and collision checker; one per worker).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "pathformer/collision/collision_checker.h"
#include "pathformer/common/status.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

class ArmLatticeMask {
 public:
  struct Config {
    // Where the breadth-first IK sweep starts: the region cell nearest this configuration's TCP,
    // solved from it as the seed (the bench passes the twin's tool-down home; zero joints start
    // the sweep at q = 0's TCP).
    Vector6d q_root = Vector6d::Zero();
    double tcp_tolerance_m = 1e-3;  // an IK solution counts within this (MotionPlanner's)
    // true: cells whose shape boxes hold an obstacle get the full check (FCL); false: they are
    // masked on the broad phase alone (cheaper, masks more than the full check).
    bool exact = true;
  };

  struct Stats {
    int cells_free = 0;        // free cells of the input mask
    int cells_union_hit = 0;   // ... whose union box held an obstacle
    int cells_shape_hit = 0;   // ... of them, a shape's box too
  int cells_slice_hit = 0;   // ... of them, a slice of a shape too (full check or masked)
    int cells_exact = 0;       // full checks made now (not cached)
    int cells_masked = 0;      // cleared in the output
    int cells_no_ik = 0;       // free cells without a tool-down solution (left as they are)
    double ms = 0.0;
  };

  static Status Create(const LatticeSpec& lattice, IkSolver* ik, CollisionChecker* collision, const Config& config,
                       std::unique_ptr<ArmLatticeMask>* out);

  // Solves the configuration of every cell of region (lattice.num_cells() bytes, nonzero = in;
  // e.g. the workspace mask) by the breadth-first sweep. Cells Apply() meets unsolved are solved
  // then, seeded by a solved 6-neighbour (in move order) or q_root.
  Status Prepare(const std::vector<uint8_t>& region);

  // *out = free with the cells whose arm collides cleared (allocation-free once *out has the
  // lattice's size and every free cell is solved).
  Status Apply(const std::vector<uint8_t>& free, std::vector<uint8_t>* out, Stats* stats = nullptr);

  // One cell's verdict, lazily (what the planner asks as its decoder and A* meet cells; cached
  // until the environment changes; allocation-free): false when the arm at the cell's
  // configuration collides. Cells without a tool-down solution are allowed (the free mask's
  // business). Equal to Apply()'s output at free cells.
  bool CellAllowed(int flat);
  // The cached verdict, without deciding: true when unknown (or allowed).
  bool CellAllowedIfKnown(int flat) {
    SyncVersion();
    return flat < 0 || flat >= lattice_.num_cells() || verdict_[flat] != kHit;
  }
  // Cells CellAllowed() decided since the last ResetCounters(), and the time that took, ms.
  int lazy_checks() const { return lazy_checks_; }
  double lazy_ms() const { return lazy_ms_; }
  void ResetCounters() {
    lazy_checks_ = 0;
    lazy_ms_ = 0.0;
  }

  // The configuration the mask checks at cell c (solved if needed); false when c is outside the
  // lattice or has no tool-down solution within tcp_tolerance_m.
  bool CellConfiguration(const Cell& c, Vector6d* q);

  // Forgets the per-map verdicts (the next Apply checks every cell again).
  void Invalidate() { verdict_version_ = ~std::uint64_t{0}; }

  int solved_cells() const { return solved_; }
  const Config& config() const { return config_; }

 private:
  ArmLatticeMask() = default;
  // Solves flat cell f from seed; fills its slot.
  void Solve(int f, const Vector6d& seed);
  // The per-map verdict of a solved, statically free cell: true when its arm collides.
  bool Collides(int f, Stats* stats);

  enum : uint8_t { kUnsolved = 0, kNoIk = 1, kStaticHit = 2, kSolved = 3 };
  enum : uint8_t { kUnknown = 0, kFree = 1, kHit = 2 };
  LatticeSpec lattice_;
  IkSolver* ik_ = nullptr;
  CollisionChecker* collision_ = nullptr;
  Config config_;
  int n_shapes_ = 0;                // shapes checked against the map
  std::vector<uint8_t> state_;      // per cell: k* above
  std::vector<Vector6d> q_;         // per cell
  std::vector<float> boxes_;        // per cell: (n_shapes_ + 1) x (lo xyz, hi xyz); [0] = union
  std::vector<uint8_t> verdict_;    // per cell, valid for verdict_version_
  std::uint64_t verdict_version_ = ~std::uint64_t{0};
  std::vector<Eigen::AlignedBox3d> aabbs_;  // workspace
  std::vector<int> queue_;                  // workspace of the sweep
  int solved_ = 0;
  int lazy_checks_ = 0;
  double lazy_ms_ = 0.0;
  // Clears the verdicts when the checker's environment changed since they were made.
  void SyncVersion();
};

}  // namespace pathformer
