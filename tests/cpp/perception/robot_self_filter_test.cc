#include "pathformer/perception/robot_self_filter.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

TEST(RobotSelfFilter, DropsTheArmAtItsJointStateAndNothingElse) {
  LinkKinematics kin;
  ASSERT_TRUE(LinkKinematics::FromUrdfFile(PATHFORMER_DEFAULT_URDF, &kin).ok());
  RobotSelfFilter filter(kin);
  EXPECT_FALSE(filter.Contains(Eigen::Vector3f(0.0f, 0.0f, 0.1f))) << "no joint state yet: nothing is the robot";
  Vector6d q = Vector6d::Zero();
  ASSERT_TRUE(filter.SetJoints(q).ok());
  // The base cylinder (radius 65 mm, 0.2 m tall about z) and the padding around it.
  EXPECT_TRUE(filter.Contains(Eigen::Vector3f(0.0f, 0.0f, 0.1f)));
  EXPECT_TRUE(filter.Contains(Eigen::Vector3f(0.0f, -0.08f, 0.02f)));
  EXPECT_FALSE(filter.Contains(Eigen::Vector3f(0.0f, -0.10f, 0.02f)));
  // A cube on the table in the trials' pick range is never the robot.
  EXPECT_FALSE(filter.Contains(Eigen::Vector3f(0.2f, -0.23f, 0.02f)));
  // Every link origin of the pose is inside (each link's own primitive or a neighbour's).
  std::vector<Eigen::Isometry3d> T;
  q << 0.3, 0.4, 0.8, 0.0, 0.5, 0.0;
  ASSERT_TRUE(filter.SetJoints(q).ok());
  kin.ComputeLinkPoses(q, &T);
  int inside = 0;
  for (const Eigen::Isometry3d& Tl : T) inside += filter.Contains(Tl.translation().cast<float>());
  EXPECT_GE(inside, static_cast<int>(T.size()) - 2) << "all but the tool's and the TCP's";
  // A held cube's top face, 2.5 cm above the TCP against the gripper, stays in view (slips).
  const Eigen::Isometry3d& T_tcp = T[kin.FindLink("tcp")];
  EXPECT_FALSE(filter.Contains((T_tcp * Eigen::Vector3d(0, 0, -0.025)).cast<float>()));
  // It follows the joints: the tool's origin at q is not inside the arm posed elsewhere.
  const Eigen::Vector3f tool = T.back().translation().cast<float>();
  ASSERT_TRUE(filter.SetJoints(Vector6d::Zero()).ok());
  EXPECT_FALSE(filter.Contains(tool));
  q(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(filter.SetJoints(q).ok());
}

}  // namespace
}  // namespace pathformer
