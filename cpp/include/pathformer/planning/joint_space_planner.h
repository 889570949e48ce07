// Last-resort motion planner: OMPL RRTConnect in joint space with the runtime's own collision
// model, for a segment whose lattice path the arm body cannot follow (the lattice knows the TCP's
// clearance only; repairs around the colliding cells may not find a way). MotionPlanner calls it
// only after its lattice repairs are exhausted and reports each segment it replaced.
//
// Validity of a state: inside the URDF joint limits (the state-space bounds), collision free
// (CollisionChecker::InCollision: table, octree, boxes, self), and the TCP's nearest lattice cell
// free in `tcp_free` (the same Omega-minus-obstacles mask the lattice path obeys, so the geofence
// holds), except within endpoint_free_radius_m of the start or goal TCP, which need not sit on a
// lattice cell (the measured start, an exact millimetre target). Edges are validated every
// max_joint_step_rad (Euclidean in joint space, at least as dense as CheckPath's inf-norm step).
// The raw path is shortcut (OMPL's simplifier, bounded time) and resampled at waypoint_step_rad
// so that the timed spline through it stays close to the validated polyline; the caller re-checks
// the timed trajectory itself.
//
// Deterministic for a given call sequence: OMPL's RNG is seeded once per process (seed), before
// the first planner exists. Not thread-safe.
#pragma once

#include <memory>
#include <vector>

#include "pathformer/collision/collision_checker.h"
#include "pathformer/common/status.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

class JointSpacePlanner {
 public:
  struct Config {
    double time_limit_s = 1.0;           // RRTConnect per query (the benchmark peer's)
    double simplify_time_s = 0.02;       // shortcutting budget
    double max_joint_step_rad = 0.02;    // edge validation step
    double waypoint_step_rad = 0.02;     // output resampling (inf-norm)
    double endpoint_free_radius_m = 0.03;
    // false: no TCP region (joint limits and collisions only; the benchmark's OMPL peer).
    bool constrain_tcp = true;
    unsigned seed = 1;
  };

  struct Stats {
    double plan_ms = 0.0;      // the whole call
    double solve_ms = 0.0;     // RRTConnect alone
    double simplify_ms = 0.0;  // OMPL's path simplifier (shortcutting), when simplify_time_s > 0
    double collision_ms = 0.0; // inside CollisionChecker::InCollision, solve and simplify together
    int states_checked = 0;
    int raw_waypoints = 0;
    std::vector<Vector6d> raw_path;  // RRTConnect's path before simplification and resampling
  };

  // `model` and `checker` are borrowed and must outlive the planner. The checker's environment is
  // whatever is set when Plan() runs.
  static Status Create(const RobotModel& model, CollisionChecker* checker, const LatticeSpec& lattice,
                       const Config& config, std::unique_ptr<JointSpacePlanner>* out);
  ~JointSpacePlanner();
  JointSpacePlanner(const JointSpacePlanner&) = delete;
  JointSpacePlanner& operator=(const JointSpacePlanner&) = delete;

  // A valid joint path from q_start to q_goal (both included). tcp_free: lattice.num_cells()
  // bytes, 1 = free (ignored, and may be empty, without constrain_tcp). simplify_time_s = 0 and
  // a waypoint_step_rad past the joint ranges return RRTConnect's raw path. NoSolution on timeout, InvalidArgument for an invalid start/goal (in
  // collision, outside the limits) or bad input.
  Status Plan(const std::vector<std::uint8_t>& tcp_free, const Vector6d& q_start, const Vector6d& q_goal,
              std::vector<Vector6d>* path, Stats* stats = nullptr);

  const Config& config() const { return config_; }

 private:
  struct Impl;
  JointSpacePlanner() = default;
  Config config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pathformer
