// From a grounded task to an executable motion: lattice path (model, A* fallback) -> Cartesian
// TCP waypoints (cell * resolution, tool down) -> joint waypoints (IK seeded by the previous
// solution) -> 250 Hz timed trajectory -> dense collision check of it, split at the gripper actions.
//
// The result is all-or-nothing: Plan() either returns a plan whose every segment is IK-solved
// within tcp_tolerance_m (or planned in joint space by the last resort), timed within the joint
// limits and collision free on its timed servo samples, or a failed Status plus a MotionFailure
// saying where (waypoint / segment index) and why.
// A plan never starts somewhere else than the measured joint state q_current: the first joint
// waypoint IS q_current, and the TCP moves from there to the lattice start cell (the nearest
// free cell) in a straight Cartesian line.
//
// Segments: execution actuates the gripper between them. Segment s ends on the task waypoint
// that carries segment.action ("grasp" / "release"), or on the last waypoint ("" action).
//
// Not thread-safe (the decoder, IK solver and collision checker keep workspaces): one planner per
// worker thread. The components are borrowed and must outlive the planner.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pathformer/collision/bounded_path_checker.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/common/status.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/planning/arm_lattice_mask.h"
#include "pathformer/planning/joint_space_planner.h"
#include "pathformer/planning/path_smoother.h"
#include "pathformer/planning/planner.h"
#include "pathformer/tasks/task_builder.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer {

// Where and why planning failed (kNone on success).
struct MotionFailure {
  enum class Kind { kNone, kInvalidRequest, kStartNotFree, kUnreachableGoal, kNoIk, kCollision, kTiming };
  Kind kind = Kind::kNone;
  int index = -1;  // kNoIk: Cartesian waypoint index of the whole plan; kCollision/kTiming: segment
  std::string detail;
  std::vector<Cell> cells;  // kCollision: the lattice cells of the colliding step
  int lattice_step = -1;    // kCollision: index into MotionPlan::lattice_path of cells[0]
  // kCollision with an obstacle (octree, box) that reported a contact point: the lattice cells
  // of a vertical cylinder under it (see Config::repair_contact_radius_m): the obstacle the
  // mask did not show is there, and a tool-down TCP below it puts the same link into it.
  std::vector<Cell> contact_cells;
};
const char* MotionFailureName(MotionFailure::Kind kind);

struct MotionSegment {
  // Cartesian TCP waypoints (base frame, m) and their joint solutions; tcp_m[0] / q[0] is where
  // the previous segment ended (or q_current). cells[i] is the lattice cell tcp_m[i] belongs to.
  std::vector<Eigen::Vector3d> tcp_m;
  std::vector<Vector6d> q;
  std::vector<Cell> cells;
  std::vector<int> phases;    // phase id per waypoint (of the task waypoint being approached)
  TimedTrajectory trajectory; // empty (size 0) when the segment does not move (q.size() == 1)
  std::string action;         // gripper action on arrival: "", "grasp", "release"
  int task_waypoint = -1;     // index of the task waypoint the segment ends on
};

struct MotionPlan {
  std::vector<MotionSegment> segments;
  std::vector<Cell> lattice_path;   // start cell first, then the planned cells
  std::vector<int> lattice_phases;  // one per lattice_path cell
  Cell start_cell{};
  bool used_fallback = false;       // a classical planner made part of it: A* on the lattice or
                                    // the joint-space last resort (joint_fallback_segments > 0)
  bool model_success = false;       // the lattice path is the model's alone (first decode or retry)
  bool used_retry = false;          // a greedy decode failed and the retry decoder ran (any attempt)
  bool detour_retry = false;        // a successful greedy path was a detour and the retry ran (any attempt)
  bool detour_retry_kept = false;   // ... and the retry's shorter path was kept (any attempt)
  int model_prefix_len = 0;
  double decode_ms = 0.0, astar_ms = 0.0, ik_ms = 0.0, collision_ms = 0.0, timing_ms = 0.0;
  double max_tcp_error_m = 0.0;     // largest IK position error over all waypoints
  int collision_repairs = 0;        // lattice repairs around arm collisions (local + whole-path)
  int local_repairs = 0;            // ... of them local: the colliding stretch alone re-routed by A*
  int segments_reused = 0;          // segments whose timing and check a repair kept (unchanged q)
  // One line per failed attempt and what was done about it ("collision ...: local repair"), in
  // order: why a plan needed repairs or the joint-space pass.
  std::vector<std::string> attempt_log;
  int joint_fallback_segments = 0;  // segments planned by the joint-space fallback (RRTConnect)
  double joint_ms = 0.0;            // time in the joint-space fallback
  double max_deviation_rad = 0.0;   // largest spline deviation from the joint polyline
  int configurations_checked = 0;   // by the collision checker, all attempts
  // The arm-aware mask (SetArmMask): its cost in this plan (ms), the cells it decided (lazily),
  // and whether the plan on it failed and the plan was made on the free mask alone instead.
  double arm_mask_ms = 0.0;
  int arm_mask_checks = 0;
  bool arm_mask_relaxed = false;
  bool first_path_collided = false; // the first attempt's path collided (repairs or joint pass followed)
  // Any-angle smoothing (Config::smooth_path): legs of the returned plan followed as straight
  // segments, legs that went back to their lattice cells after a smoothed one failed (collision,
  // IK, timing; all attempts), and the smoother's time (ms, all attempts). lattice_path stays
  // the lattice path (what the model or A* planned); the segments' tcp_m follow the smoothed one.
  int smoothed_legs = 0;
  int smoothing_fallbacks = 0;
  double smooth_ms = 0.0;
  double duration_s() const;
  int num_samples() const;
  // All TCP waypoints in execution order (segment joints de-duplicated).
  std::vector<Eigen::Vector3d> TcpWaypoints() const;
};

class MotionPlanner {
 public:
  struct Config {
    double tcp_tolerance_m = 1e-3;      // IK accepts a waypoint only within this
    double exact_step_m = 0.005;        // Cartesian spacing of the straight segments (exact
                                        // target, start connection)
    double start_snap_m = 1e-3;         // q_current counts as "at the start cell" within this
    int start_search_cells = 2;         // free start cell searched within this Chebyshev radius
    // true: check the timed trajectory itself (CollisionChecker::CheckSampledPath over its servo
    // samples, as dense as max_joint_step_rad): the executed spline, not an approximation of it.
    // false: check the joint polyline through the waypoints (CheckPath) before timing; the spline
    // deviates from it by TimedTrajectory::max_deviation_rad (~0.016 rad p50 on lattice paths).
    bool check_timed_samples = true;
    // true: the check certifies the whole polyline through the samples (or waypoints) with the
    // swept-motion bound (BoundedPathChecker), evaluating clearance only where the bound needs
    // it. false (the default): CollisionChecker's dense check every max_joint_step_rad. The
    // bounded check is the stronger one (nothing between checks is left unchecked) but on the
    // Lite 6 in cell-aligned clutter it evaluates more configurations than the dense check and
    // each costs more (docs/performance.md), so it is opt-in.
    bool bounded_collision_check = false;
    BoundedPathChecker::Config bounded_check;
    // Repairs around cells where the arm body collides. Each blocks the colliding step's cells
    // (and their neighbours within repair_radius_cells) and re-routes only the stretch of the
    // path around them: A* between the path's cells repair_window_cells steps before and after
    // the step (through any task waypoint between), the window doubling each time the same
    // stretch collides again. The segments before it keep their timing and check. When a local
    // repair finds no way, A* re-plans the whole lattice path on the blocked mask once.
    int max_collision_repairs = 12;
    int repair_window_cells = 3;
    // When the repairs do not give a collision-free plan (or the spline of a segment leaves the
    // joint limits): re-plan the model's path once more and replace each segment the arm cannot
    // follow by a joint-space path (SetJointFallback).
    bool joint_fallback = true;
    int joint_fallback_tries = 3;       // RRTConnect runs per segment (a randomised planner)
    // When the configuration a fallback segment must end in collides (the IK chain along the
    // lattice path reached the waypoint in a colliding arm posture), this many more tool-down IK
    // seeds (q_from, then a fixed pseudo-random sequence) look for a collision-free posture at the
    // same TCP position; the one nearest q_from is used, and the next segment starts from it.
    int joint_fallback_goal_seeds = 24;
    int repair_radius_cells = 1;        // lateral neighbourhood blocked with a colliding step
    // An obstacle collision (whichever link hit it) also blocks the cells under its contact
    // point, from the contact's height down to the TCP's, within the horizontal distance the TCP
    // had from the contact plus one cell, at most this radius: a TCP routed next to the blocked
    // step would bring the gripper or the wrist into the same obstacle again.
    double repair_contact_radius_m = 0.08;
    // After this many local repairs in a row that did not give a collision-free plan, the whole
    // lattice path is planned once more on the blocked mask (by the model when its first path
    // succeeded, else by A*), and local repairs go on from that path.
    int local_repairs_before_replan = 3;
    // When a successful greedy path is a detour, the retry decoder decodes it once more and a
    // shorter success replaces it (planning/planner.h; detour_ratio <= 0: off).
    PlanLatticeOptions lattice;
    // With the arm mask (SetArmMask): at most this many cells decided per plan (each an IK
    // posture's broad phase, sometimes a full check); beyond it, undecided cells are allowed and
    // the collision check and repairs see to them. It bounds the mask's cost where A* floods a
    // region sealed off by refused cells.
    int arm_mask_max_checks = 4000;
    // With the arm mask, a failed greedy decode goes to the retry beam (true) or straight to A*
    // for the rest (false, the default): refused moves make the beam's hypotheses wander, and its
    // decode was the masked plan's tail (docs/planning-speed.md).
    bool arm_mask_retry_beam = false;
    int arm_mask_greedy_extra_steps = 16;
    // Any-angle smoothing: each leg of the lattice path between task waypoints string-pulled into
    // straight segments whose every touched cell is free (and allowed by the arm mask when one is
    // in use; PathSmoother), the TCP following them in Cartesian space every smooth_step_m (0: the
    // lattice resolution). The timed samples are checked as always; a smoothed leg that collides,
    // has no IK or leaves the timing limits goes back to its lattice cells (that leg only) before
    // any repair. On by default: side by side on the bench's 100 requests it took our TCP path
    // from 1.13 x OMPL's simplified one to 0.91 x (p50; no longer than OMPL's on 92 % of the
    // requests instead of 42 %) and the joint path from 1.39 x to 1.07 x, with fewer configurations checked (p50 206
    // against 247) and the same success, for 0.03 ms a plan (p50; docs/planning-speed.md).
    bool smooth_path = true;
    // The greedy method by default: the shortest chain was 3 % shorter (TCP 0.87 x OMPL) but its
    // all-pairs segment tests cost 3 x as much (p50 0.09 ms, p99 5.7 ms against 2.0 ms), and the
    // tail is what the plan is short of.
    PathSmoother::Config smoother;
    double smooth_step_m = 0.0;
  };

  // All pointers borrowed. `decoder` may be null: A* only (reported as used_fallback).
  MotionPlanner(const LatticeSpec& lattice, LatticeDecoder* decoder, AStarPlanner* astar,
                IkSolver* ik, CollisionChecker* collision, const TrajectoryTimer* timer,
                const Config& config);

  // Plans `request` from the measured joint state. free: lattice.num_cells() bytes, 1 = free.
  // The collision checker's environment (octree) must already describe the scene.
  Status Plan(const std::vector<uint8_t>& free, const Vector6d& q_current, const TaskRequest& request,
              MotionPlan* plan, MotionFailure* failure = nullptr);

  // Local re-grounding during execution: plans request.waypoints[first_waypoint..] from q_current
  // (its nearest free cell), keeping the task type, phases, actions and exact target.
  Status Replan(const std::vector<uint8_t>& free, const Vector6d& q_current, const TaskRequest& request,
                int first_waypoint, MotionPlan* plan, MotionFailure* failure = nullptr);

  // The last-resort joint-space planner (borrowed; null = none, the default). Its TCP stays in
  // free cells of tcp_region (borrowed, lattice.num_cells() bytes: Omega, the geofence; null =
  // the plan's free mask, which also keeps the TCP's obstacle clearance).
  void SetJointFallback(JointSpacePlanner* joint, const std::vector<uint8_t>* tcp_region = nullptr) {
    joint_ = joint;
    tcp_region_ = tcp_region;
  }

  // A second decoder for requests the first one fails (borrowed; null = none, the default): the
  // runtime pairs its greedy decoder with a beam, which is tried before A* (PlanLattice).
  void SetRetryDecoder(LatticeDecoder* retry) { retry_ = retry; }

  // The arm-aware lattice mask (borrowed; null = none, the default): each Plan() decodes and runs
  // A* with the cells where the arm collides refused (ArmLatticeMask::CellAllowed, asked lazily;
  // the task waypoints and the start cell exempt), and plans once more on free alone when that
  // plan fails. The model's input stays `free`.
  void SetArmMask(ArmLatticeMask* mask) { arm_mask_ = mask; }
  ArmLatticeMask* arm_mask() const { return arm_mask_; }

  // A collision-free tool-down configuration with the TCP of q_goal, nearest to q_from
  // (Config::joint_fallback_goal_seeds); kNoSolution when none is found. Used by the joint-space
  // pass when the configuration a segment must end in collides.
  Status FreeGoalConfiguration(const Vector6d& q_from, const Vector6d& q_goal, Vector6d* q_out);

  // The lattice cell nearest the TCP of q (may be outside the lattice or not free).
  Status CellOfJoints(const Vector6d& q, Cell* cell, Eigen::Vector3d* p_tcp_m = nullptr) const;
  Eigen::Vector3d CellCentre(const Cell& c) const;

  const Config& config() const { return config_; }
  const LatticeSpec& lattice() const { return lattice_; }
  // The bounded path check in use (null: the dense check; see Config::bounded_collision_check).
  const BoundedPathChecker* bounded_checker() const { return bounded_.get(); }

 private:
  // The configured path check over q (polyline): bounded or dense.
  Status CheckPolyline(const std::vector<Vector6d>& q, bool samples, PathReport* rep);
  Status PlanImpl(const std::vector<uint8_t>& free, const Vector6d& q_current, const TaskRequest& request,
                  MotionPlan* plan, MotionFailure* failure);
  // The attempts and repairs over one mask (PlanImpl runs it on the arm mask, then on free).
  Status PlanOnMask(const std::vector<uint8_t>& free, const Vector6d& q_current, const TaskRequest& request,
                    MotionPlan* plan, MotionFailure* failure);
  // One plan over `free`. joint_pass: hand segments that collide (or leave the joint limits when
  // timed) to joint_ instead of failing on them.
  // given_path: the lattice path to follow (start cell first) instead of decoding one.
  Status Attempt(const std::vector<uint8_t>& free, const Vector6d& q_current, const TaskRequest& request,
                 bool joint_pass, const std::vector<Cell>* given_path, MotionPlan* plan, MotionFailure* failure);
  // The lattice part of Attempt: the decoder (or A*) through the request's waypoints.
  Status LatticePath(const std::vector<uint8_t>& free, const TaskRequest& request, MotionPlan* plan,
                     MotionFailure* failure);
  // Blocks the cells of the colliding step and around its contact point in *work (from `free`
  // on first use), sparing the start and the task waypoints; returns how many were blocked.
  int BlockAround(const MotionFailure& failure, const std::vector<Cell>& keep, const Cell& start,
                  const std::vector<uint8_t>& free, std::vector<uint8_t>* work) const;
  // Local repair: path with the stretch [step - width, step + 1 + width] (widened to free cells
  // of mask) replaced by A* on mask through the task waypoints in it. *first_changed: the
  // first index of *out that differs from path's prefix.
  Status SpliceAround(const std::vector<uint8_t>& mask, const TaskRequest& request, const std::vector<Cell>& path,
                      int step, int width, std::vector<Cell>* out, int* first_changed);
  // Timing and check of one segment, reused when its joint waypoints equal the last checked
  // ones at the same index (a repair further down the path leaves them unchanged).
  Status TimeAndCheckCached(int segment, MotionSegment* seg, MotionPlan* plan, PathReport* rep, int* step);
  // Times seg->q and checks it (the timed samples, or the polyline first; see Config). A
  // collision returns kCollision with *rep and the waypoint step *step; timing errors their own.
  Status TimeAndCheck(MotionSegment* seg, MotionPlan* plan, PathReport* rep, int* step);
  Status FindStartCell(const std::vector<uint8_t>& free, const Eigen::Vector3d& p_tcp, Cell* start) const;
  // IK along tcp (seeded chain), appended to *q. tcp[0] is solved from `seed` too.
  Status SolveChain(const std::vector<Eigen::Vector3d>& tcp, const Vector6d& seed, int index_offset,
                    std::vector<Vector6d>* q, double* max_err, MotionFailure* failure);
  static void AppendLine(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double step,
                         std::vector<Eigen::Vector3d>* out);  // (a, b], evenly spaced
  // The legs of an attempt's lattice path (between task waypoints; with an exact target its last
  // step apart): leg k is the path indices (bounds[k], bounds[k + 1]].
  struct Legs {
    std::vector<int> bounds;
    std::vector<std::vector<int>> corners;  // per leg: PathSmoother's corners in (lo, hi]
    std::vector<uint8_t> smoothed;          // the corners skip a cell (a straight segment)
    std::vector<uint8_t> raw;               // failed smoothed in this attempt: on its cells again
  };
  // The Cartesian waypoints of an attempt: per waypoint the lattice path index it counts as
  // (cell_of, nondecreasing), the cell it is in (cell_at) and its leg (leg_of; -1: the start
  // connection).
  struct CartesianPath {
    std::vector<Eigen::Vector3d> tcp;
    std::vector<int> cell_of, leg_of;
    std::vector<Cell> cell_at;
  };
  // Smooths every leg of plan->lattice_path (Config::smooth_path; else none), on free and the
  // arm filter in use (motion_planner_smooth.cc).
  void SmoothLegs(const std::vector<uint8_t>& free, const TaskRequest& request, const std::vector<int>& reached_at,
                  MotionPlan* plan, Legs* legs);
  // The waypoints from p_tcp along the legs (smoothed ones as straight Cartesian segments every
  // smooth_step_m) to the last cell or the exact target; *smoothed_legs: legs followed smoothed.
  void CartesianWaypoints(const MotionPlan& plan, const Eigen::Vector3d& p_tcp, const TaskRequest& request,
                          const Legs& legs, CartesianPath* out, int* smoothed_legs) const;

  LatticeSpec lattice_;
  LatticeDecoder* decoder_;
  AStarPlanner* astar_;
  IkSolver* ik_;
  CollisionChecker* collision_;
  const TrajectoryTimer* timer_;
  Config config_;
  JointSpacePlanner* joint_ = nullptr;
  const std::vector<uint8_t>* tcp_region_ = nullptr;
  LatticeDecoder* retry_ = nullptr;
  ArmLatticeMask* arm_mask_ = nullptr;
  // The arm mask as the decoder's and A*'s filter, with the plan's task waypoints and start cell
  // exempt; filter_ points at it while a plan runs on it (null otherwise).
  struct ArmFilter : CellFilter {
    ArmLatticeMask* mask = nullptr;
    std::vector<int> keep;
    int max_checks = 0;
    bool Allowed(int flat) override;
  };
  ArmFilter arm_filter_;
  CellFilter* filter_ = nullptr;
  std::unique_ptr<BoundedPathChecker> bounded_;
  PathSmoother smoother_;
  // Per segment index, within one Plan(): the last lattice segment timed and checked.
  struct CheckedSegment {
    std::vector<Vector6d> q;
    TimedTrajectory trajectory;
    Status status;
    PathReport report;
    int step = -1;
    double max_deviation_rad = 0.0;
  };
  std::vector<CheckedSegment> checked_;
  Status init_status_;  // a bad Config::bounded_check, returned by every Plan()
};

}  // namespace pathformer
