// Benchmark peer 2: OMPL's RRTConnect in joint space, with the runtime's own collision model
// (CollisionChecker::InCollision as the state validity checker: table, octree, self collision,
// same padding) and the URDF joint limits as the state-space bounds. A request is planned segment
// by segment between the IK solutions of its start and of each waypoint in order; it succeeds
// when every segment finds an exact solution within the per-query time limit. The raw RRTConnect
// time is the peer's headline (no shortcutting, no time parameterisation: that favours OMPL);
// with simplify_time_s > 0 each solution is then shortened by OMPL's own path simplifier
// (SimpleSetup::simplifySolution, as a MoveIt user gets it), timed apart, and returned resampled
// for time parameterisation and path quality. It is the runtime's JointSpacePlanner with the TCP
// region switched off.
#pragma once

#include <memory>
#include <vector>

#include "pathformer/collision/collision_checker.h"
#include "pathformer/common/status.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/planning/joint_space_planner.h"

namespace pathformer::bench {

class OmplPeer {
 public:
  struct Config {
    double time_limit_s = 1.0;        // per segment query
    // Motion validation step: OMPL discretises edges by Euclidean joint-space distance; this
    // step (rad) makes it at least as dense as CheckPath's max_joint_step_rad (an inf-norm).
    double max_joint_step_rad = 0.02;
    unsigned seed = 1;                // ompl::RNG::setSeed, before any planner exists
    // OMPL's simplifier budget per segment (0 = the raw path only); it stops earlier when it
    // converges. The simplified path is resampled at waypoint_step_rad (inf-norm).
    double simplify_time_s = 0.0;
    double waypoint_step_rad = 0.02;
  };

  struct Result {
    bool success = false;
    int segments_planned = 0;          // segment queries run (stops at the first failure)
    int segments_solved = 0;
    double wall_ms = 0.0, cpu_ms = 0.0;  // all segment queries together, without the simplifier
    const char* failure = "";          // "", "invalid_start", "invalid_goal", "timeout"
    // Breakdown over the segments: RRTConnect, the simplifier, and the collision checks inside
    // both (CollisionChecker::InCollision); states the validity checker was asked about.
    double solve_ms = 0.0, simplify_ms = 0.0, collision_ms = 0.0;
    int states_checked = 0;
    // Per solved segment: the raw RRTConnect path, and the simplified, resampled one (empty
    // without simplify_time_s).
    std::vector<std::vector<Vector6d>> raw_paths, simplified_paths;
  };

  // Seeds OMPL's RNG, silences its console output (stdout carries the benchmark JSON) and builds
  // the planner. `checker` is borrowed; its environment is whatever is set when Solve() runs.
  static Status Create(const RobotModel& model, CollisionChecker* checker, const Config& config,
                       std::unique_ptr<OmplPeer>* out);
  ~OmplPeer();

  // q[0] is the start, q[1..] the goal configuration of each segment, in order.
  Status Solve(const std::vector<Vector6d>& q, Result* result);

 private:
  struct Impl;
  OmplPeer() = default;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pathformer::bench
