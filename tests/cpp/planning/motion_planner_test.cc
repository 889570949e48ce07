#include "pathformer/planning/motion_planner.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "pathformer/collision/link_kinematics.h"
#include "pathformer/kinematics/workspace_mask.h"
#include "pathformer/perception/lattice_occupancy.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/tasks/instruction.h"

namespace pathformer {
namespace {

struct Box {
  std::string label;
  Eigen::Vector3d centre_m, size_m;  // standing on the table: centre z = size z / 2
};

// A container is open at the top: a floor and four walls (pathformer.scenes), solid elsewhere.
std::vector<Box> Solids(const Box& b) {
  if (b.label != "container") return {b};
  const double t = 0.006;
  const Eigen::Vector3d c = b.centre_m, s = b.size_m;
  return {{"floor", {c.x(), c.y(), t / 2}, {s.x(), s.y(), t}},
          {"wall", {c.x() - s.x() / 2 + t / 2, c.y(), c.z()}, {t, s.y(), s.z()}},
          {"wall", {c.x() + s.x() / 2 - t / 2, c.y(), c.z()}, {t, s.y(), s.z()}},
          {"wall", {c.x(), c.y() - s.y() / 2 + t / 2, c.z()}, {s.x(), t, s.z()}},
          {"wall", {c.x(), c.y() + s.y() / 2 - t / 2, c.z()}, {s.x(), t, s.z()}}};
}

// Everything a planner needs, built once: loading the model and Omega is the slow part.
class World {
 public:
  static World& Get() {
    static World* w = new World();
    return *w;
  }
  bool ok = false;
  std::string error;
  LatticeSpec spec = DefaultLatticeSpec();
  RobotModel model;
  std::unique_ptr<IkSolver> ik;
  std::unique_ptr<CollisionChecker> checker;
  std::unique_ptr<TrajectoryTimer> timer;
  std::unique_ptr<OnnxPolicy> policy;
  std::unique_ptr<LatticeDecoder> decoder;
  std::unique_ptr<AStarPlanner> astar;
  std::unique_ptr<JointSpacePlanner> joint;
  std::vector<uint8_t> omega;

 private:
  World() { Init(); }
  void Init() {
    Status s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &model);
    if (!s.ok()) return Fail(s.ToString());
    ik = std::make_unique<IkSolver>(model);
    if (!(s = CollisionChecker::Create(CollisionChecker::Config(), &checker)).ok()) return Fail(s.ToString());
    if (!(s = TrajectoryTimer::Create(TrajectoryTimer::Config(), &timer)).ok()) return Fail(s.ToString());
    OnnxPolicy::Config pc;
    pc.max_batch = 1;
    s = OnnxPolicy::LoadFromFile(std::string(PATHFORMER_TEST_DATA) + "/tiny_model.onnx", pc, &policy);
    if (!s.ok()) return Fail(s.ToString());
    LatticeDecoder::Config dc;
    dc.mode = LatticeDecoder::Mode::kGreedy;
    decoder = std::make_unique<LatticeDecoder>(policy.get(), dc);
    astar = std::make_unique<AStarPlanner>(spec);
    if (!(s = JointSpacePlanner::Create(model, checker.get(), spec, JointSpacePlanner::Config(), &joint)).ok()) {
      return Fail(s.ToString());
    }
    // Omega from the Python side (cached there), or the C++ computation without Python.
    const std::string python = PATHFORMER_PYTHON;
    const std::string path = testing::TempDir() + "/pathformer_motion_planner_omega.bin";
    WorkspaceMask mask;
    const std::string cmd = "cd '" PATHFORMER_SOURCE_DIR "/python_train' && '" + python +
                            "' -m pathformer.workspace --dump-omega '" + path + "' > /dev/null";
    if (!python.empty() && std::system(cmd.c_str()) == 0 && WorkspaceMask::LoadRaw(path, spec, &mask).ok()) {
      omega = mask.flat();
    } else if ((s = WorkspaceMask::Compute(model, spec, WorkspaceMask::Config(), &mask)).ok()) {
      omega = mask.flat();
    } else {
      return Fail(s.ToString());
    }
    ok = true;
  }
  void Fail(const std::string& e) { error = e; }
};

class MotionPlannerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    World& w = World::Get();
    ASSERT_TRUE(w.ok) << w.error;
    planner_ = std::make_unique<MotionPlanner>(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(),
                                               w.checker.get(), w.timer.get(), MotionPlanner::Config());
    SetScene({});
    // Home: TCP at (0.2, 0, 0.2) m, tool down (the twin's default).
    ASSERT_TRUE(w.ik->SolveToolDown({0.2, 0.0, 0.2}, Vector6d::Zero(), &q_home_).ok());
  }

  // Octree + lattice masks + checker environment of a scene of boxes.
  void SetScene(const std::vector<Box>& boxes) {
    World& w = World::Get();
    boxes_ = boxes;
    const Eigen::Vector3d origin(-0.01, -0.01, -0.01);
    auto tree = std::make_shared<octomap::OcTree>(0.01);
    std::vector<Box> solids;
    for (const Box& b : boxes) {
      for (const Box& p : Solids(b)) solids.push_back(p);
    }
    for (const Box& b : solids) {
      const Eigen::Vector3d lo = b.centre_m - b.size_m / 2, hi = b.centre_m + b.size_m / 2;
      for (double x = lo.x() + 0.005; x < hi.x(); x += 0.01)
        for (double y = lo.y() + 0.005; y < hi.y(); y += 0.01)
          for (double z = lo.z() + 0.005; z < hi.z(); z += 0.01)
            tree->updateNode(octomap::point3d(x - origin.x(), y - origin.y(), z - origin.z()), true);
    }
    tree->updateInnerOccupancy();
    std::unique_ptr<LatticeOccupancy> occ;
    ASSERT_TRUE(LatticeOccupancy::Create(w.spec, LatticeOccupancy::Config(), &occ).ok());
    ASSERT_TRUE(occ->SetOmega(w.omega).ok());
    Eigen::Isometry3d T_base_map = Eigen::Isometry3d::Identity();
    T_base_map.translation() = origin;
    ASSERT_TRUE(occ->Update(*tree, T_base_map).ok());
    free_ = occ->free();
    ASSERT_TRUE(w.checker->SetEnvironment(boxes.empty() ? nullptr : tree, T_base_map).ok());
  }

  TaskRequest Build(const std::string& text, const Vector6d& q, const std::string& held = "") {
    World& w = World::Get();
    Instruction ins;
    EXPECT_TRUE(ParseInstruction(text, &ins).ok()) << text;
    std::vector<Detection> dets;
    for (const Box& b : boxes_) {
      dets.push_back({b.label, {b.centre_m.x(), b.centre_m.y(), b.centre_m.z()},
                      {b.size_m.x(), b.size_m.y(), b.size_m.z()}, 0.95});
    }
    Cell start;
    EXPECT_TRUE(planner_->CellOfJoints(q, &start).ok());
    TaskRequest req;
    TaskBuilder builder(w.spec, TaskBuilderConfig());
    const Status s = builder.Build(ins, dets, free_, start, held, &req);
    EXPECT_TRUE(s.ok()) << s.ToString();
    return req;
  }

  Eigen::Vector3d Tcp(const Vector6d& q) {
    Eigen::Isometry3d T;
    EXPECT_TRUE(World::Get().model.Forward(q, &T).ok());
    return T.translation();
  }

  // The invariants of any returned plan.
  void ExpectExecutable(const MotionPlan& plan, const Vector6d& q_start) {
    World& w = World::Get();
    ASSERT_FALSE(plan.segments.empty());
    EXPECT_EQ(plan.segments.front().q.front(), q_start);
    EXPECT_LE(plan.max_tcp_error_m, 1e-3);
    if (!plan.model_success) {
      EXPECT_TRUE(plan.used_fallback) << "a failed model must be reported";
    }
    for (size_t i = 0; i < plan.lattice_path.size(); ++i) {
      EXPECT_TRUE(free_[w.spec.flat(plan.lattice_path[i])]) << "cell " << i << " not free";
      if (i > 0) {
        const Cell& a = plan.lattice_path[i - 1];
        const Cell& b = plan.lattice_path[i];
        EXPECT_EQ(std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]), 1);
      }
    }
    for (size_t s = 0; s < plan.segments.size(); ++s) {
      const MotionSegment& seg = plan.segments[s];
      if (s > 0) {
        EXPECT_EQ(seg.q.front(), plan.segments[s - 1].q.back()) << "segments must join";
      }
      for (size_t i = 0; i < seg.q.size(); ++i) {
        EXPECT_TRUE(w.model.WithinLimits(seg.q[i]));
        EXPECT_LE((Tcp(seg.q[i]) - seg.tcp_m[i]).norm(), 1e-3) << "segment " << s << " waypoint " << i;
        if (i > 0) {
          EXPECT_LT((seg.q[i] - seg.q[i - 1]).cwiseAbs().maxCoeff(), 0.6) << "IK branch jump";
        }
      }
      if (seg.q.size() < 2) continue;
      const TimedTrajectory& tr = seg.trajectory;
      ASSERT_GE(tr.size(), 2u);
      EXPECT_NEAR(tr.t_s[1] - tr.t_s[0], 1.0 / 250.0, 1e-9);
      EXPECT_LE((tr.q.front() - seg.q.front()).norm(), 1e-9);
      EXPECT_LE((tr.q.back() - seg.q.back()).norm(), 1e-9);
      for (const Vector6d& qd : tr.qd) {
        EXPECT_LE((qd.cwiseAbs() - w.model.velocity_limit_rad_s()).maxCoeff(), 1e-9);
      }
      EXPECT_TRUE(w.checker->CheckPath(seg.q).ok());
      // The planner's bounded check certified the executed samples: the dense check agrees.
      EXPECT_TRUE(w.checker->CheckSampledPath(tr.q).ok()) << "segment " << s;
    }
  }

  std::unique_ptr<MotionPlanner> planner_;
  std::vector<Box> boxes_;
  std::vector<uint8_t> free_;
  Vector6d q_home_;
};

TEST_F(MotionPlannerTest, ReachEndsOnTheExactMillimetreTarget) {
  const TaskRequest req = Build("reach 200 -230 5", q_home_);
  ASSERT_TRUE(req.exact_target_m.has_value());
  MotionPlan plan;
  MotionFailure f;
  const Status s = planner_->Plan(free_, q_home_, req, &plan, &f);
  ASSERT_TRUE(s.ok()) << s.ToString() << " " << MotionFailureName(f.kind);
  ExpectExecutable(plan, q_home_);
  ASSERT_EQ(plan.segments.size(), 1u);
  EXPECT_EQ(plan.segments[0].action, "");
  const Eigen::Vector3d end = Tcp(plan.segments.back().trajectory.q.back());
  EXPECT_LE((end - Eigen::Vector3d(0.200, -0.230, 0.005)).norm(), 1e-3);
  EXPECT_EQ(plan.lattice_path.back(), req.waypoints.back().cell);
  // The tiny test model is a poor policy: whatever it did, the plan says whether A* finished it.
  std::printf("reach: %zu cells, model_success=%d fallback=%d prefix=%d decode=%.1f ms ik=%.1f ms "
              "collision=%.1f ms timing=%.1f ms duration=%.2f s\n",
              plan.lattice_path.size(), plan.model_success, plan.used_fallback, plan.model_prefix_len,
              plan.decode_ms, plan.ik_ms, plan.collision_ms, plan.timing_ms, plan.duration_s());
}

TEST_F(MotionPlannerTest, PickAndPlaceInClutterSplitsAtTheGripperActions) {
  SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
            {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}},
            {"can", {0.28, -0.04, 0.06}, {0.07, 0.07, 0.12}},
            {"box", {0.16, -0.02, 0.08}, {0.06, 0.10, 0.16}}});
  const TaskRequest req = Build("pick cube > place in bin", q_home_);
  MotionPlan plan;
  MotionFailure f;
  const Status s = planner_->Plan(free_, q_home_, req, &plan, &f);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectExecutable(plan, q_home_);
  ASSERT_EQ(plan.segments.size(), 3u);
  EXPECT_EQ(plan.segments[0].action, "grasp");
  EXPECT_EQ(plan.segments[1].action, "release");
  EXPECT_EQ(plan.segments[2].action, "");
  for (const MotionSegment& seg : plan.segments) {
    EXPECT_EQ(seg.cells.back(), req.waypoints[seg.task_waypoint].cell);
  }
  std::printf("pick_place: %zu cells, model_success=%d fallback=%d duration=%.2f s\n",
              plan.lattice_path.size(), plan.model_success, plan.used_fallback, plan.duration_s());
}

// The bounded collision check in the planner: the same clutter plan, every segment certified by
// the swept-motion bound, and the dense check agrees on what is executed (ExpectExecutable).
TEST_F(MotionPlannerTest, BoundedCollisionCheckPlansInClutter) {
  World& w = World::Get();
  SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
            {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}},
            {"can", {0.28, -0.04, 0.06}, {0.07, 0.07, 0.12}},
            {"box", {0.16, -0.02, 0.08}, {0.06, 0.10, 0.16}}});
  MotionPlanner::Config c;
  c.bounded_collision_check = true;
  MotionPlanner bounded(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(), c);
  ASSERT_NE(bounded.bounded_checker(), nullptr);
  EXPECT_EQ(planner_->bounded_checker(), nullptr);  // the default is the dense check
  const TaskRequest req = Build("pick cube > place in bin", q_home_);
  MotionPlan plan;
  const Status s = bounded.Plan(free_, q_home_, req, &plan);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectExecutable(plan, q_home_);
  EXPECT_GT(plan.configurations_checked, 0);
  // A bad bounded-check configuration is an error of every plan, not a crash.
  c.bounded_check.min_clearance_m = -1.0;
  MotionPlanner bad(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(), c);
  EXPECT_EQ(bad.Plan(free_, q_home_, req, &plan).code(), StatusCode::kInvalidArgument);
}

TEST_F(MotionPlannerTest, ClutterBetweenStartAndGoalIsAvoided) {
  // A wall across the direct route from home to the Range 1 target.
  SetScene({{"box", {0.22, -0.11, 0.08}, {0.14, 0.03, 0.16}}});
  const TaskRequest req = Build("reach 200 -230 5", q_home_);
  MotionPlan plan;
  const Status s = planner_->Plan(free_, q_home_, req, &plan);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectExecutable(plan, q_home_);
  EXPECT_LE((Tcp(plan.segments.back().q.back()) - Eigen::Vector3d(0.2, -0.23, 0.005)).norm(), 1e-3);
}

TEST_F(MotionPlannerTest, FailuresAreReportedNeverReturnedAsPlans) {
  World& w = World::Get();
  TaskRequest req = Build("reach 200 -230 5", q_home_);
  MotionPlan plan;
  MotionFailure f;
  // A goal cell outside the workspace (inside the base keep-out).
  TaskRequest bad = req;
  bad.exact_target_m.reset();
  bad.waypoints.back().cell = {1, 0, 5};
  EXPECT_EQ(planner_->Plan(free_, q_home_, bad, &plan, &f).code(), StatusCode::kNoSolution);
  EXPECT_EQ(f.kind, MotionFailure::Kind::kUnreachableGoal);
  EXPECT_TRUE(plan.segments.empty());
  // A free goal sealed off from the start.
  std::vector<uint8_t> sealed = free_;
  const Cell g = req.waypoints.back().cell;
  for (const auto& m : kMoves) {
    const Cell n{g[0] + m[0], g[1] + m[1], g[2] + m[2]};
    if (w.spec.in_bounds(n)) sealed[w.spec.flat(n)] = 0;
  }
  EXPECT_EQ(planner_->Plan(sealed, q_home_, req, &plan, &f).code(), StatusCode::kNoSolution);
  EXPECT_EQ(f.kind, MotionFailure::Kind::kUnreachableGoal);
  EXPECT_TRUE(plan.segments.empty());
  // Non-finite joint state, empty task, unknown action.
  Vector6d q_nan = q_home_;
  q_nan[2] = std::nan("");
  EXPECT_EQ(planner_->Plan(free_, q_nan, req, &plan, &f).code(), StatusCode::kInvalidArgument);
  TaskRequest empty = req;
  empty.waypoints.clear();
  EXPECT_EQ(planner_->Plan(free_, q_home_, empty, &plan, &f).code(), StatusCode::kInvalidArgument);
  TaskRequest act = req;
  act.waypoints[0].action = "wave";
  EXPECT_EQ(planner_->Plan(free_, q_home_, act, &plan, &f).code(), StatusCode::kInvalidArgument);
  // An obstacle the (stale) free mask does not know about, right on the target: the lattice
  // path is fine, the dense joint-space check refuses the plan.
  const std::vector<uint8_t> stale_free = free_;
  SetScene({{"cube", {0.2, -0.23, 0.02}, {0.04, 0.04, 0.04}}});
  EXPECT_EQ(planner_->Plan(stale_free, q_home_, req, &plan, &f).code(), StatusCode::kCollision);
  EXPECT_EQ(f.kind, MotionFailure::Kind::kCollision);
  EXPECT_EQ(f.index, 0);
  EXPECT_TRUE(plan.segments.empty()) << "a failed plan is cleared";
}

// An obstacle the (stale) free mask does not show, across the route at travel height: the
// lattice path runs the gripper into it. Without repairs and without the joint-space fallback the
// plan is refused; with the fallback the colliding segment is planned in joint space, and the
// result is collision free on its joint path and on its timed samples, with the TCP in Omega.
TEST_F(MotionPlannerTest, JointSpaceFallbackRoutesAroundWhatTheLatticeMissed) {
  World& w = World::Get();
  const TaskRequest req = Build("reach 200 -230 5", q_home_);
  const std::vector<uint8_t> stale_free = free_;
  SetScene({{"box", {0.2, -0.12, 0.2}, {0.06, 0.06, 0.06}}});
  MotionPlanner::Config c;
  c.max_collision_repairs = 0;
  c.smooth_path = false;  // the lattice path itself into the box (smoothing would cut past it)
  MotionPlanner no_fallback(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(), c);
  MotionPlan plan;
  MotionFailure f;
  ASSERT_EQ(no_fallback.Plan(stale_free, q_home_, req, &plan, &f).code(), StatusCode::kCollision);
  EXPECT_EQ(f.kind, MotionFailure::Kind::kCollision);
  MotionPlanner planner(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(), c);
  planner.SetJointFallback(w.joint.get(), &w.omega);
  const Status s = planner.Plan(stale_free, q_home_, req, &plan, &f);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_GE(plan.joint_fallback_segments, 1);
  EXPECT_TRUE(plan.used_fallback);
  EXPECT_GT(plan.joint_ms, 0.0);
  EXPECT_EQ(plan.segments.front().q.front(), q_home_);
  EXPECT_LE((Tcp(plan.segments.back().q.back()) - Eigen::Vector3d(0.2, -0.23, 0.005)).norm(), 1e-3);
  for (std::size_t i = 0; i < plan.segments.size(); ++i) {
    const MotionSegment& seg = plan.segments[i];
    EXPECT_TRUE(w.checker->CheckPath(seg.q).ok()) << "segment " << i;
    EXPECT_TRUE(w.checker->CheckSampledPath(seg.trajectory.q).ok()) << "segment " << i;
    ASSERT_EQ(seg.cells.size(), seg.q.size());
    for (std::size_t k = 0; k < seg.q.size(); ++k) {
      EXPECT_LE((Tcp(seg.q[k]) - seg.tcp_m[k]).norm(), 1e-9);
      EXPECT_TRUE(w.model.WithinLimits(seg.q[k]));
    }
  }
  // The lattice path of record is still a chain of neighbours.
  for (std::size_t i = 1; i < plan.lattice_path.size(); ++i) {
    const Cell& a = plan.lattice_path[i - 1];
    const Cell& b = plan.lattice_path[i];
    EXPECT_EQ(std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]), 1) << "cell " << i;
  }
  EXPECT_EQ(plan.lattice_path.size(), plan.lattice_phases.size());
}

// An obstacle the (stale) mask does not show, half-way along the place leg of a pick and place
// (a 4 cm cube at the TCP): the colliding stretch alone is re-routed by A* around the blocked
// cells (a local repair), the grasp segment before it keeps its timing and check, no joint-space
// pass is needed, and the plan says what each failed attempt hit. (An obstacle in the forearm's
// sweep can need the joint-space pass: JointSpaceFallbackRoutesAroundWhatTheLatticeMissed.)
TEST_F(MotionPlannerTest, LocalRepairReroutesOnlyTheCollidingStretch) {
  World& w = World::Get();
  SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
            {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}}});
  const TaskRequest req = Build("pick cube > place in bin", q_home_);
  // The lattice repairs alone (a smoothed leg into the box goes back to its cells first:
  // ASmoothedLegThatCollidesGoesBackToItsCells).
  MotionPlanner::Config lattice_only;
  lattice_only.smooth_path = false;
  planner_ = std::make_unique<MotionPlanner>(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(),
                                             w.timer.get(), lattice_only);
  MotionPlan before;
  ASSERT_TRUE(planner_->Plan(free_, q_home_, req, &before).ok());
  ASSERT_EQ(before.segments.size(), 3u);
  const MotionSegment& place = before.segments[1];
  const Eigen::Vector3d mid = place.tcp_m[place.tcp_m.size() / 2];
  const std::vector<uint8_t> stale_free = free_;
  SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
            {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}},
            {"box", mid, {0.04, 0.04, 0.04}}});
  MotionPlanner planner(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(),
                        lattice_only);
  MotionPlan plan;
  MotionFailure f;
  const Status s = planner.Plan(stale_free, q_home_, req, &plan, &f);
  for (const std::string& line : plan.attempt_log) std::printf("attempt: %s\n", line.c_str());
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_GE(plan.local_repairs, 1);
  EXPECT_EQ(plan.collision_repairs, static_cast<int>(plan.attempt_log.size()));
  EXPECT_EQ(plan.joint_fallback_segments, 0);
  EXPECT_TRUE(plan.used_fallback);
  EXPECT_FALSE(plan.model_success);
  ASSERT_FALSE(plan.attempt_log.empty());
  EXPECT_NE(plan.attempt_log.front().find("local repair"), std::string::npos) << plan.attempt_log.front();
  // The grasp segment is timed and checked once, whatever the number of repairs after it.
  EXPECT_GE(plan.segments_reused, plan.collision_repairs);
  EXPECT_EQ(plan.segments[0].q, before.segments[0].q);
  EXPECT_EQ(plan.lattice_path.front(), before.lattice_path.front());
  EXPECT_EQ(plan.lattice_path.back(), before.lattice_path.back());
  EXPECT_NE(plan.lattice_path, before.lattice_path);
  for (std::size_t i = 0; i < plan.lattice_path.size(); ++i) {
    EXPECT_TRUE(stale_free[w.spec.flat(plan.lattice_path[i])]) << "cell " << i;
    if (i == 0) continue;
    const Cell& a = plan.lattice_path[i - 1];
    const Cell& b = plan.lattice_path[i];
    EXPECT_EQ(std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]), 1) << "cell " << i;
  }
  for (const MotionSegment& seg : plan.segments) {
    EXPECT_TRUE(w.checker->CheckSampledPath(seg.trajectory.q).ok());
  }
  // A plan in a scene the mask describes needs no repair and logs nothing.
  SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
            {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}}});
  MotionPlan clean;
  ASSERT_TRUE(planner.Plan(free_, q_home_, req, &clean).ok());
  EXPECT_EQ(clean.collision_repairs, 0);
  EXPECT_TRUE(clean.attempt_log.empty());
}

double PolylineLength(const std::vector<Eigen::Vector3d>& p) {
  double len = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) len += (p[i] - p[i - 1]).norm();
  return len;
}

// Any-angle smoothing: the same lattice path (the plan of record), a shorter TCP path through
// free cells only, followed in Cartesian space (waypoints at most a lattice pitch apart, each
// IK-solved), the task waypoints kept; with smooth_path off the TCP visits the cell centres.
TEST_F(MotionPlannerTest, SmoothingShortensTheTcpPathAndKeepsTheLatticePath) {
  World& w = World::Get();
  MotionPlanner::Config off_cfg;
  off_cfg.smooth_path = false;
  MotionPlanner off(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(), off_cfg);
  ASSERT_TRUE(MotionPlanner::Config().smooth_path);  // the default
  for (const char* text : {"reach 200 -230 5", "pick cube > place in bin"}) {
    if (std::string(text) != "reach 200 -230 5") {
      SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
                {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}},
                {"can", {0.28, -0.04, 0.06}, {0.07, 0.07, 0.12}}});
    }
    const TaskRequest req = Build(text, q_home_);
    MotionPlan on_plan, off_plan;
    ASSERT_TRUE(planner_->Plan(free_, q_home_, req, &on_plan).ok()) << text;
    ASSERT_TRUE(off.Plan(free_, q_home_, req, &off_plan).ok()) << text;
    ExpectExecutable(on_plan, q_home_);
    ExpectExecutable(off_plan, q_home_);
    EXPECT_EQ(on_plan.lattice_path, off_plan.lattice_path) << text;
    EXPECT_GE(on_plan.smoothed_legs, 1) << text;
    EXPECT_EQ(off_plan.smoothed_legs, 0);
    EXPECT_EQ(on_plan.segments.size(), off_plan.segments.size());
    const std::vector<Eigen::Vector3d> on_tcp = on_plan.TcpWaypoints(), off_tcp = off_plan.TcpWaypoints();
    EXPECT_LT(PolylineLength(on_tcp), PolylineLength(off_tcp) - 0.01) << text;
    EXPECT_LT(on_tcp.size(), off_tcp.size()) << text;
    const double res = w.spec.resolution_m;
    // (The first waypoint is the measured TCP, within start_snap_m of its cell's centre.)
    for (std::size_t i = 1; i < on_tcp.size(); ++i) {
      EXPECT_LE((on_tcp[i] - on_tcp[i - 1]).norm(),
                std::max(res, planner_->config().exact_step_m) + planner_->config().start_snap_m) << i;
    }
    // Every TCP waypoint stands in a free cell, and so does every executed sample's TCP.
    for (const MotionSegment& seg : on_plan.segments) {
      ASSERT_EQ(seg.cells.size(), seg.tcp_m.size());
      for (std::size_t i = 0; i < seg.tcp_m.size(); ++i) {
        // (The straight segment to an exact target ends off the cell centres, as without smoothing.)
        if (req.exact_target_m && (seg.tcp_m[i] - Eigen::Vector3d::Map(req.exact_target_m->data())).norm() < 1.5 * res) continue;
        Cell c;
        for (int ax = 0; ax < 3; ++ax) c[ax] = static_cast<int>(std::lround(seg.tcp_m[i][ax] / res));
        EXPECT_EQ(c, seg.cells[i]);
        EXPECT_TRUE(free_[w.spec.flat(c)]) << text << ": waypoint " << i << " in " << CellText(c);
      }
      EXPECT_EQ(seg.cells.back(), req.waypoints[seg.task_waypoint].cell);
    }
    // The task waypoints (but the exact target's, which replaces its cell) are TCP waypoints.
    for (std::size_t k = 0; k < req.waypoints.size(); ++k) {
      if (req.exact_target_m && k + 1 == req.waypoints.size()) continue;
      const Cell& c = req.waypoints[k].cell;
      const Eigen::Vector3d centre = res * Eigen::Vector3d(c[0], c[1], c[2]);
      double nearest = 1.0;
      for (const Eigen::Vector3d& p : on_tcp) nearest = std::min(nearest, (p - centre).norm());
      EXPECT_LE(nearest, 1e-9) << text << ": waypoint " << k;
    }
    std::printf("%s: TCP waypoint polyline %.3f m smoothed, %.3f m on the cells; %d legs smoothed, %.3f ms\n", text,
                PolylineLength(on_tcp), PolylineLength(off_tcp), on_plan.smoothed_legs, on_plan.smooth_ms);
  }
}

// An obstacle the (stale) mask does not show, on a straight segment of the smoothed path where it
// is farthest from the lattice cells: the smoothed leg collides and goes back to its cells (that
// leg only), and the plan is collision free.
TEST_F(MotionPlannerTest, ASmoothedLegThatCollidesGoesBackToItsCells) {
  World& w = World::Get();
  const TaskRequest req = Build("reach 200 -230 5", q_home_);
  MotionPlan before;
  ASSERT_TRUE(planner_->Plan(free_, q_home_, req, &before).ok());
  ASSERT_GE(before.smoothed_legs, 1);
  const double res = w.spec.resolution_m;
  Eigen::Vector3d far = Eigen::Vector3d::Zero();
  double far_d = -1.0;
  for (const Eigen::Vector3d& p : before.TcpWaypoints()) {
    double d = 1.0;
    for (const Cell& c : before.lattice_path) d = std::min(d, (p - res * Eigen::Vector3d(c[0], c[1], c[2])).norm());
    if (d > far_d) {
      far_d = d;
      far = p;
    }
  }
  ASSERT_GE(far_d, 0.025) << "the smoothed path stays next to the cells";
  const std::vector<uint8_t> stale_free = free_;
  SetScene({{"box", far, {0.016, 0.016, 0.016}}});
  MotionPlan plan;
  MotionFailure f;
  const Status s = planner_->Plan(stale_free, q_home_, req, &plan, &f);
  for (const std::string& line : plan.attempt_log) std::printf("attempt: %s\n", line.c_str());
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_GE(plan.smoothing_fallbacks, 1);
  for (const MotionSegment& seg : plan.segments) {
    EXPECT_TRUE(w.checker->CheckSampledPath(seg.trajectory.q).ok());
  }
  std::printf("box %.1f mm off the cells: %d smoothing fallbacks, %d repairs, %d legs still smoothed\n", far_d * 1e3,
              plan.smoothing_fallbacks, plan.collision_repairs, plan.smoothed_legs);
}

// The joint-space pass must end a segment in a posture that does not collide: a box around the
// elbow (link 3) of one tool-down posture at a TCP position makes that posture collide, and the
// search finds another posture with the same TCP that does not. (The bench's seed-97 request 96
// failed without it: the IK chain along the lattice path reached its waypoint with link 3 in an
// obstacle, while other postures there were free.)
TEST_F(MotionPlannerTest, FreeGoalConfigurationReplacesACollidingPosture) {
  World& w = World::Get();
  LinkKinematics links;
  ASSERT_TRUE(LinkKinematics::FromUrdfFile(PATHFORMER_DEFAULT_URDF, &links).ok());
  const int link3 = links.FindLink("link3");
  ASSERT_GE(link3, 0);
  // The first TCP position of a small grid with two elbow positions among its free postures (most
  // tool-down targets have one: the postures differ only in the wrist).
  Eigen::Vector3d p_tcp;
  std::vector<Vector6d> postures;
  std::vector<Eigen::Vector3d> elbows;
  std::vector<Eigen::Isometry3d> T;
  int other = -1;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (double x : {0.10, 0.15, 0.20, 0.25, 0.30}) {
    for (double y : {-0.20, 0.0, 0.20}) {
      for (double z : {0.06, 0.15, 0.25}) {
        if (other >= 0) break;
        p_tcp = Eigen::Vector3d(x, y, z);
        postures.clear();
        elbows.clear();
        for (int k = 0; k < 60; ++k) {
          Vector6d seed;
          for (int i = 0; i < 6; ++i) {
            const double a = std::max(w.model.lower_rad()[i], -M_PI), b = std::min(w.model.upper_rad()[i], M_PI);
            seed[i] = a + (b - a) * u(rng);
          }
          IkSolver::Report rep;
          Vector6d q;
          if (!w.ik->SolveToolDown(p_tcp, seed, &q, &rep).ok() || rep.pos_err_m > 1e-3) continue;
          if (w.checker->InCollision(q)) continue;  // free in the empty scene (table only)
          links.ComputeLinkPoses(q, &T);
          postures.push_back(q);
          elbows.push_back(T[link3].translation());
          if ((elbows.back() - elbows[0]).norm() > 0.08) {
            other = static_cast<int>(postures.size()) - 1;
            break;
          }
        }
      }
    }
  }
  ASSERT_GE(other, 0) << "no grid target with two elbow positions";
  std::printf("TCP (%.2f, %.2f, %.2f) m: elbows %.3f m apart\n", p_tcp.x(), p_tcp.y(), p_tcp.z(),
              (elbows[other] - elbows[0]).norm());
  SetScene({{"box", elbows[0], {0.03, 0.03, 0.03}}});
  ASSERT_TRUE(w.checker->InCollision(postures[0]));
  ASSERT_FALSE(w.checker->InCollision(postures[other]));
  Vector6d q_free;
  ASSERT_TRUE(planner_->FreeGoalConfiguration(q_home_, postures[0], &q_free).ok());
  EXPECT_FALSE(w.checker->InCollision(q_free));
  EXPECT_TRUE(w.model.WithinLimits(q_free));
  EXPECT_LE((Tcp(q_free) - p_tcp).norm(), 1e-3);
  // With no seed but the colliding posture itself, there is nothing else to find.
  MotionPlanner::Config c;
  c.joint_fallback_goal_seeds = 0;
  MotionPlanner one_seed(w.spec, w.decoder.get(), w.astar.get(), w.ik.get(), w.checker.get(), w.timer.get(), c);
  Vector6d q_same;
  const Status s = one_seed.FreeGoalConfiguration(postures[0], postures[0], &q_same);
  EXPECT_EQ(s.code(), StatusCode::kNoSolution) << s.ToString();
}

TEST_F(MotionPlannerTest, ReplanContinuesFromTheCurrentState) {
  SetScene({{"cube", {0.22, -0.20, 0.025}, {0.045, 0.045, 0.05}},
            {"container", {0.24, 0.16, 0.045}, {0.2, 0.16, 0.09}}});
  const TaskRequest req = Build("pick cube > place in bin", q_home_);
  MotionPlan plan;
  ASSERT_TRUE(planner_->Plan(free_, q_home_, req, &plan).ok());
  // Interrupt the first segment half-way, then re-ground from there with the same waypoints.
  const TimedTrajectory& tr = plan.segments[0].trajectory;
  const Vector6d q_mid = tr.q[tr.size() / 2];
  MotionPlan rest;
  const Status s = planner_->Replan(free_, q_mid, req, 0, &rest);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ExpectExecutable(rest, q_mid);
  EXPECT_EQ(rest.segments.size(), plan.segments.size());
  EXPECT_EQ(rest.lattice_path.back(), plan.lattice_path.back());
  // After the grasp: only the place part remains, task waypoint indices stay those of `req`.
  const Vector6d q_grasp = plan.segments[0].q.back();
  ASSERT_TRUE(planner_->Replan(free_, q_grasp, req, plan.segments[0].task_waypoint + 1, &rest).ok());
  ASSERT_EQ(rest.segments.size(), 2u);
  EXPECT_EQ(rest.segments[0].action, "release");
  EXPECT_EQ(rest.segments[0].task_waypoint, plan.segments[1].task_waypoint);
  MotionFailure f;
  EXPECT_EQ(planner_->Replan(free_, q_grasp, req, 99, &rest, &f).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace pathformer
