#include "pathformer/planning/joint_space_planner.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/lattice/lattice_default.h"

namespace pathformer {
namespace {

struct Fixture {
  RobotModel model;
  std::unique_ptr<CollisionChecker> checker;
  std::unique_ptr<JointSpacePlanner> planner;
  LatticeSpec spec = DefaultLatticeSpec();
  std::vector<std::uint8_t> all_free;
  Fixture() {
    EXPECT_TRUE(RobotModel::Load(PATHFORMER_DEFAULT_URDF, &model).ok());
    EXPECT_TRUE(CollisionChecker::Create(CollisionChecker::Config(), &checker).ok());
    EXPECT_TRUE(JointSpacePlanner::Create(model, checker.get(), spec, JointSpacePlanner::Config(), &planner).ok());
    all_free.assign(spec.num_cells(), 1);
  }
};

// A 6 cm block where link3 sweeps through when only joint 1 turns: the straight joint-space line
// between the two configurations collides, the planned path does not, and it is resampled finely.
TEST(JointSpacePlanner, PlansAroundAnObstacleOnTheStraightJointLine) {
  Fixture f;
  ASSERT_TRUE(f.planner);
  IkSolver ik(f.model);
  Vector6d qa, qb;
  ASSERT_TRUE(ik.SolveToolDown({0.25, 0.15, 0.2}, Vector6d::Zero(), &qa).ok());
  ASSERT_TRUE(ik.SolveToolDown({0.25, -0.15, 0.2}, Vector6d::Zero(), &qb).ok());
  ASSERT_FALSE(f.checker->InCollision(qa));
  ASSERT_FALSE(f.checker->InCollision(qb));
  // The block sits on the gripper's position at the middle of the straight joint line.
  const Vector6d q_mid = 0.5 * (qa + qb);
  std::vector<Eigen::Isometry3d> T;
  f.checker->kinematics().ComputeLinkPoses(q_mid, &T);
  const int l = f.checker->kinematics().FindLink("link4");
  ASSERT_GE(l, 0);
  const Eigen::Vector3d centre = T[l].translation();
  auto tree = std::make_shared<octomap::OcTree>(0.02);
  for (double x = -0.03; x <= 0.031; x += 0.02)
    for (double y = -0.03; y <= 0.031; y += 0.02)
      for (double z = -0.03; z <= 0.031; z += 0.02) tree->updateNode(centre.x() + x, centre.y() + y, centre.z() + z, true);
  tree->updateInnerOccupancy();
  ASSERT_TRUE(f.checker->SetEnvironment(tree).ok());
  ASSERT_TRUE(f.checker->InCollision(q_mid));
  ASSERT_FALSE(f.checker->InCollision(qa));
  ASSERT_FALSE(f.checker->InCollision(qb));
  ASSERT_EQ(f.checker->CheckPath({qa, qb}).code(), StatusCode::kCollision);
  std::vector<Vector6d> path;
  JointSpacePlanner::Stats stats;
  const Status s = f.planner->Plan(f.all_free, qa, qb, &path, &stats);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_GE(path.size(), 3u);
  EXPECT_EQ(path.front(), qa);
  EXPECT_EQ(path.back(), qb);
  for (std::size_t i = 1; i < path.size(); ++i) {
    EXPECT_LE((path[i] - path[i - 1]).cwiseAbs().maxCoeff(), f.planner->config().waypoint_step_rad + 1e-12);
    EXPECT_TRUE(f.model.WithinLimits(path[i]));
  }
  const Status c = f.checker->CheckPath(path);
  EXPECT_TRUE(c.ok()) << c.ToString();
  std::printf("joint-space fallback: %zu waypoints (%d raw), %d states checked, %.1f ms\n", path.size(),
              stats.raw_waypoints, stats.states_checked, stats.plan_ms);
}

TEST(JointSpacePlanner, RejectsInvalidEndpointsAndInput) {
  Fixture f;
  ASSERT_TRUE(f.planner);
  ASSERT_TRUE(f.checker->SetEnvironment(nullptr).ok());
  std::vector<Vector6d> path;
  IkSolver ik(f.model);
  Vector6d q_home, q_table;
  ASSERT_TRUE(ik.SolveToolDown({0.2, 0.0, 0.2}, Vector6d::Zero(), &q_home).ok());
  ASSERT_FALSE(f.checker->InCollision(q_home));
  q_table = q_home;  // the arm folded into the table
  q_table[1] = 2.0;
  ASSERT_TRUE(f.checker->InCollision(q_table));
  EXPECT_EQ(f.planner->Plan(f.all_free, q_home, q_table, &path).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(f.planner->Plan(f.all_free, q_table, q_home, &path).code(), StatusCode::kInvalidArgument);
  Vector6d q_nan = q_home;
  q_nan[0] = std::nan("");
  EXPECT_EQ(f.planner->Plan(f.all_free, q_home, q_nan, &path).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(f.planner->Plan({1, 1, 1}, q_home, q_home, &path).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(f.planner->Plan(f.all_free, q_home, q_home, nullptr).code(), StatusCode::kInvalidArgument);
  // A TCP region that excludes everything away from the endpoints: no path between distant ones.
  Vector6d q_far = q_home;
  q_far[0] = 1.5;
  std::vector<std::uint8_t> none(f.spec.num_cells(), 0);
  EXPECT_EQ(f.planner->Plan(none, q_home, q_far, &path).code(), StatusCode::kNoSolution);
  EXPECT_TRUE(path.empty());
}

}  // namespace
}  // namespace pathformer
