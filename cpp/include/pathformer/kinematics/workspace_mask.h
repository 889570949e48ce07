// The workspace Omega over a lattice, by the rule of python_train/pathformer/workspace.py and
// robot.py: cell c is in Omega iff its centre p = resolution_m * c (base frame) has
// r_xy >= keepout_radius_m and the reference tool-down IK reaches p with |pos err| < pos_tol_m
// and tool-axis error < angle_tol_rad, every joint inside [lower + margin, upper - margin].
//
// "The reference IK" is deliberately the Python one, step for step (robot.ik_tool_down: fixed
// seeds facing the target, a fixed number of damped-least-squares steps clipped to the limits,
// first success wins), not IkSolver. About 140 cells on the Lite 6's reach boundary cannot be
// reached exactly inside the margin, only to within 0.05-0.5 mm; whether such a cell passes the
// 0.5 mm test depends on where that particular iteration ends (the reference accepts 80 of
// them, a converging IK accepts 56 more). Reproducing the iteration reproduces the Python mask
// cell for cell, with every verdict at least 4% of a tolerance away from its threshold, so
// rounding differences cannot flip one. IkSolver solves every Omega cell (its accept tolerances
// are Omega's).
//
// Mask layout: one byte per cell (1 = in Omega) in the lattice's flat order (z fastest), the same
// bytes `python -m pathformer.workspace --dump-omega` writes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pathformer/common/status.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

class WorkspaceMask {
 public:
  // Defaults: pathformer.workspace.WorkspaceConfig, pathformer.robot.IkConfig and TOOL_DOWN_SEEDS.
  struct Config {
    double keepout_radius_m = 0.12;                  // no TCP cell closer to the base axis
    int iterations = 80;                             // DLS steps per seed (always all of them)
    double damping = 0.02;                           // DLS damping (J J^T + damping^2 I)
    double max_step_rad = 0.3;                       // per-joint clip of one step
    double pos_tol_m = 5e-4;
    double angle_tol_rad = 0.008726646259971648;     // 0.5 deg
    double limit_margin_rad = 0.017453292519943295;  // 1 deg
    // Seeds, tried in order; a NaN in joint 0 means "atan2 of the target" (face it).
    std::vector<RobotModel::JointVector> seeds = DefaultSeeds();

    static std::vector<RobotModel::JointVector> DefaultSeeds();
  };

  // Computes Omega for every cell of `spec` (deterministic for a given config).
  // Cells beyond the model's reach bound are skipped (they cannot pass).
  static Status Compute(const RobotModel& model, const LatticeSpec& spec, const Config& config,
                        WorkspaceMask* out);
  // The rule for one TCP position; q_out (optional) receives the joint solution when true.
  // Precondition: model.loaded().
  static bool Reachable(const RobotModel& model, const Eigen::Vector3d& p_base_tcp,
                        const Config& config, RobotModel::JointVector* q_out = nullptr);
  // Wraps an existing flat mask (e.g. the Python dump); bytes must be 0/1, one per cell.
  static Status FromBytes(const LatticeSpec& spec, std::vector<uint8_t> flat, WorkspaceMask* out);
  // Reads a raw dump file (num_cells bytes) as written by the Python side.
  static Status LoadRaw(const std::string& path, const LatticeSpec& spec, WorkspaceMask* out);

  // False outside the lattice.
  bool Contains(const Cell& c) const { return spec_.in_bounds(c) && flat_[spec_.flat(c)] != 0; }
  int count() const { return count_; }
  const LatticeSpec& spec() const { return spec_; }
  const std::vector<uint8_t>& flat() const { return flat_; }

 private:
  LatticeSpec spec_;
  std::vector<uint8_t> flat_;
  int count_ = 0;
};

}  // namespace pathformer
