#include "pathformer/trajectory/arrival_check.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

using V6 = ArrivalCheck::Vector6d;

class ArrivalCheckTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(RobotModel::Load(PATHFORMER_DEFAULT_URDF, &model_).ok());
    ASSERT_TRUE(ArrivalCheck::Create(model_, ArrivalCheck::Config(), &check_).ok());
    q_ << 0.0, 0.6, 1.2, 0.0, 0.6, 0.0;  // a tool-down pose in front of the base
  }
  // The TCP distance between two joint vectors (what the check must report).
  double TcpDistance(const V6& a, const V6& b) const {
    Eigen::Isometry3d Ta, Tb;
    EXPECT_TRUE(model_.Forward(a, &Ta).ok());
    EXPECT_TRUE(model_.Forward(b, &Tb).ok());
    return (Ta.translation() - Tb.translation()).norm();
  }
  RobotModel model_;
  ArrivalCheck check_;
  V6 q_;
};

TEST_F(ArrivalCheckTest, AtTheSetPointIsSettledAndArrived) {
  V6 m = q_;
  m[2] += 0.001;
  const auto r = check_.Check(q_, m);
  EXPECT_TRUE(r.settled);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.joint, 2);
  EXPECT_NEAR(r.joint_error_rad, 0.001, 1e-12);
}

TEST_F(ArrivalCheckTest, AFewMillimetresOffByContactIsAnArrivalNotSettled) {
  // Held 0.01 rad back on joint 2 (a gripper on an object, a place pressed onto a surface).
  V6 m = q_;
  m[1] -= 0.01;
  const auto r = check_.Check(q_, m);
  EXPECT_FALSE(r.settled);
  ASSERT_LT(r.tcp_error_m, 0.01);
  EXPECT_GT(r.tcp_error_m, 0.001);
  EXPECT_TRUE(r.ok);
  EXPECT_NEAR(r.tcp_error_m, TcpDistance(q_, m), 1e-12);
}

TEST_F(ArrivalCheckTest, AReachThatDidNotHappenFailsAndNamesTheJoint) {
  // The arm stayed where a short reach started: joint1 0.2 rad away (tens of millimetres at the TCP),
  // well inside the tracking check's 0.3 rad.
  V6 m = q_;
  m[0] += 0.2;
  const auto r = check_.Check(q_, m);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.joint, 0);
  EXPECT_GT(r.tcp_error_m, 0.03);
  const std::string msg = check_.Describe(r, 1.0);
  EXPECT_NE(msg.find("joint1 0.200 rad"), std::string::npos) << msg;
  EXPECT_NE(msg.find("after 1.00 s"), std::string::npos) << msg;
  EXPECT_NE(msg.find("limit 10.0 mm"), std::string::npos) << msg;
}

TEST_F(ArrivalCheckTest, AWristTurnFailsOnTheJointBoundThoughTheTcpStays) {
  // Joint 6 turns the tool about its own axis: the TCP barely moves, the pose is still wrong.
  V6 m = q_;
  m[5] += 0.3;
  const auto r = check_.Check(q_, m);
  EXPECT_LT(r.tcp_error_m, 0.01);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.joint, 5);
}

TEST_F(ArrivalCheckTest, NonFiniteStatesAreNotArrived) {
  V6 m = q_;
  m[3] = std::numeric_limits<double>::quiet_NaN();
  const auto r = check_.Check(q_, m);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.settled);
  EXPECT_FALSE(check_.Check(m, q_).ok);
}

TEST_F(ArrivalCheckTest, ConfigIsValidated) {
  ArrivalCheck c;
  ArrivalCheck::Config bad;
  bad.max_tcp_error_m = 0.0;
  EXPECT_FALSE(ArrivalCheck::Create(model_, bad, &c).ok());
  bad = ArrivalCheck::Config();
  bad.max_joint_error_rad = 0.001;  // below settled_rad
  EXPECT_FALSE(ArrivalCheck::Create(model_, bad, &c).ok());
  bad = ArrivalCheck::Config();
  bad.settled_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ArrivalCheck::Create(model_, bad, &c).ok());
  EXPECT_FALSE(c.Check(q_, q_).ok);  // never created: no verdict but "not arrived"
}

}  // namespace
}  // namespace pathformer
