// Inverse kinematics for "TCP at p_base with the tool pointing down" (tool z = -z_base), yaw free
// or given, and for a full TCP pose. Levenberg-Marquardt on the model's geometric Jacobian with
// joint limits (shrunk by a margin) enforced as box constraints: joints pushed past a bound are
// held on it and the step is re-solved for the others. The first attempt starts from the caller's
// joint state (continuity of consecutive targets); on failure it restarts from pseudo-random
// configurations drawn from a deterministic generator re-seeded on every call, so a Solve is a
// pure function of (target, seed state, config).
//
// Not thread-safe (one solver per thread); Solve* does not allocate except to format the message
// of a failed Status.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/kinematics/robot_model.h"

namespace pathformer {

class IkSolver {
 public:
  using JointVector = RobotModel::JointVector;

  struct Config {
    int max_iterations = 100;           // LM iterations per attempt
    double pos_tol_m = 1e-4;            // target: |p_tcp - p_target| below this ends the search
    double angle_tol_rad = 1e-3;        // target: orientation error below this (0.057 deg)
    // When no attempt meets the targets, the best configuration found is still a success if it
    // is within these: the tolerances Omega is defined with (pathformer.robot.IkConfig), so
    // every Omega cell gets a solution, including the few on the reach boundary that no joint
    // configuration inside the margin reaches to 0.1 mm. Set equal to the targets to disable.
    double accept_pos_tol_m = 5e-4;
    double accept_angle_tol_rad = 0.008726646259971648;  // 0.5 deg
    int restarts = 32;                  // attempts after the one from the seed
    unsigned seed = 1;                  // restart generator seed
    double limit_margin_rad = 0.017453292519943295;  // solutions keep 1 deg from every limit
    double rotation_weight_m = 0.2;     // metres of position error worth one radian in the cost
    double initial_damping = 1e-3;      // LM lambda at the start of an attempt (relative)
    double max_step_rad = 0.5;          // largest joint change of one iteration
    // An attempt ends early after this many iterations in a row that lowered the cost by less
    // than 0.1%: a local minimum with a non-zero residual (unreachable target, or joints pinned on
    // their limits), where a restart is cheaper than waiting. 0 = never.
    int stall_iterations = 6;
  };

  // Diagnostics of the last solve.
  struct Report {
    bool met_targets = false; // within pos_tol_m / angle_tol_rad (else only the accept tolerances)
    int attempts = 0;         // 1 = converged from the seed
    int iterations = 0;       // over all attempts
    double pos_err_m = 0.0;   // of the returned (or best failed) configuration
    double angle_err_rad = 0.0;
  };

  explicit IkSolver(const RobotModel& model) : IkSolver(model, Config()) {}
  // Out-of-range config values are clamped to usable ones (>= 1 iteration, >= 0 restarts,
  // non-negative margins and tolerances).
  IkSolver(const RobotModel& model, const Config& config);

  // Tool down, yaw free. Non-finite target or seed: kInvalidArgument; unreachable within limits
  // and the accept tolerances: kNoSolution (q_out untouched). A seed outside the limits is
  // clamped into them.
  Status SolveToolDown(const Eigen::Vector3d& p_base_tcp, const JointVector& q_seed,
                       JointVector* q_out, Report* report = nullptr);
  // Tool down with the tool x axis at heading yaw_rad (see ToolYaw / ToolDownRotation).
  Status SolveToolDownYaw(const Eigen::Vector3d& p_base_tcp, double yaw_rad,
                          const JointVector& q_seed, JointVector* q_out, Report* report = nullptr);
  // Full TCP pose.
  Status SolvePose(const Eigen::Isometry3d& T_base_tcp, const JointVector& q_seed,
                   JointVector* q_out, Report* report = nullptr);

  const Config& config() const { return config_; }
  const RobotModel& model() const { return model_; }

 private:
  enum class Task { kToolDownFreeYaw, kFullPose };

  Status Solve(Task task, const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target,
               const JointVector& q_seed, JointVector* q_out, Report* report);
  // LM from *q (inside the limits), in place. Returns true on convergence; *iterations and the
  // final errors are written either way.
  bool Attempt(Task task, const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target,
               JointVector* q, int* iterations, double* pos_err_m, double* angle_err_rad) const;
  // Weighted residual (6) and its Jacobian w.r.t. q at pose (T, J); also the raw errors.
  void Residual(Task task, const Eigen::Vector3d& p_target, const Eigen::Matrix3d& R_target,
                const Eigen::Isometry3d& T, const RobotModel::Jacobian& J,
                Eigen::Matrix<double, 6, 1>* e, RobotModel::Jacobian* Je, double* pos_err_m,
                double* angle_err_rad) const;
  double NextUniform();  // [0, 1)

  RobotModel model_;
  Config config_;
  JointVector lo_rad_, hi_rad_;          // limits shrunk by the margin
  JointVector sample_lo_rad_, sample_hi_rad_;  // finite restart box inside [lo, hi] and [-pi, pi]
  uint64_t rng_state_ = 0;
};

}  // namespace pathformer
