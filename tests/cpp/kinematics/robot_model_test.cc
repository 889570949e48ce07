#include "pathformer/kinematics/robot_model.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string TempPath(const std::string& name) {
  return testing::TempDir() + "/pathformer_kinematics_" + name;
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream(path) << text;
  return path;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

RobotModel LoadLite6() {
  RobotModel m;
  const Status s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, &m);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return m;
}

// Slow reference 1: the URDF's own joint transforms (parsed by urdfdom, independently of the KDL
// chain) multiplied with Eigen: T = prod origin_i * Rot(axis_i, q_i).
Eigen::Isometry3d ReferenceFkFromUrdf(const RobotModel::JointVector& q) {
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(ReadFile(PATHFORMER_DEFAULT_URDF));
  std::vector<urdf::JointConstSharedPtr> joints;
  for (urdf::LinkConstSharedPtr l = model->getLink("tcp"); l->getParent(); l = l->getParent()) {
    joints.insert(joints.begin(), l->parent_joint);
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  int k = 0;
  for (const auto& j : joints) {
    const urdf::Pose& o = j->parent_to_joint_origin_transform;
    double roll, pitch, yaw;
    o.rotation.getRPY(roll, pitch, yaw);
    Eigen::Isometry3d T_o = Eigen::Isometry3d::Identity();
    T_o.translation() = Eigen::Vector3d(o.position.x, o.position.y, o.position.z);
    T_o.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    T = T * T_o;
    if (j->type == urdf::Joint::REVOLUTE) {
      const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
      T = T * Eigen::AngleAxisd(q[k++], axis.normalized());
    }
  }
  return T;
}

// Slow reference 2: UFactory's modified-DH table quoted in the URDF header, plus the 70 mm tool:
// T_i = RotX(alpha) TransX(a) RotZ(theta_off + q) TransZ(d).
Eigen::Isometry3d ReferenceFkFromDh(const RobotModel::JointVector& q) {
  const double d[6] = {0.2433, 0.0, 0.0, 0.2276, 0.0, 0.0615};
  const double alpha[6] = {0.0, -90.0, 180.0, 90.0, 90.0, -90.0};
  const double a[6] = {0.0, 0.0, 0.2, 0.087, 0.0, 0.0};
  const double theta_off[6] = {0.0, -90.0, -90.0, 0.0, 0.0, 0.0};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) {
    T = T * Eigen::AngleAxisd(alpha[i] * kPi / 180.0, Eigen::Vector3d::UnitX()) *
        Eigen::Translation3d(a[i], 0.0, 0.0) *
        Eigen::AngleAxisd(theta_off[i] * kPi / 180.0 + q[i], Eigen::Vector3d::UnitZ()) *
        Eigen::Translation3d(0.0, 0.0, d[i]);
  }
  return T * Eigen::Translation3d(0.0, 0.0, 0.07);
}

TEST(RobotModel, LoadsTheLite6Chain) {
  const RobotModel m = LoadLite6();
  ASSERT_TRUE(m.loaded());
  EXPECT_EQ(m.root_link(), "link_base");
  EXPECT_EQ(m.tip_link(), "tcp");
  EXPECT_EQ(m.chain().getNrOfJoints(), 6u);
  EXPECT_EQ(m.chain().getNrOfSegments(), 8u);  // 6 revolute + gripper_mount + tcp_joint
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m.joint_names()[i], "joint" + std::to_string(i + 1));
  const double deg = kPi / 180.0;
  EXPECT_NEAR(m.lower_rad()[0], -360 * deg, 1e-6);
  EXPECT_NEAR(m.upper_rad()[1], 150 * deg, 1e-6);
  EXPECT_NEAR(m.lower_rad()[2], -3.5 * deg, 1e-6);
  EXPECT_NEAR(m.upper_rad()[2], 300 * deg, 1e-6);
  EXPECT_NEAR(m.upper_rad()[4], 124 * deg, 1e-6);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(m.velocity_limit_rad_s()[i], kPi, 1e-6);
  // Shoulder at 243.3 mm; links 200 + |(87, 227.6)| + 61.5 + 70 mm.
  EXPECT_NEAR(m.reach_centre_base().z(), 0.2433, 1e-9);
  EXPECT_NEAR(m.max_reach_m(), 0.2 + std::hypot(0.087, 0.2276) + 0.0615 + 0.07, 1e-6);
}

TEST(RobotModel, ZeroPoseHasTheTcpAboveTheTablePointingDown) {
  const RobotModel m = LoadLite6();
  Eigen::Isometry3d T;
  ASSERT_TRUE(m.Forward(RobotModel::JointVector::Zero(), &T).ok());
  EXPECT_NEAR(T.translation().x(), 0.087, 1e-6);
  EXPECT_NEAR(T.translation().y(), 0.0, 1e-6);
  EXPECT_NEAR(T.translation().z(), 0.0842, 1e-6);
  EXPECT_NEAR(T.linear()(2, 2), -1.0, 1e-9);  // tool z = -z_base
  EXPECT_LT(ToolDownAngleError(T), 1e-6);
  std::printf("q=0: TCP (%.4f, %.4f, %.4f) m, tool yaw %.3f rad\n", T.translation().x(),
              T.translation().y(), T.translation().z(), ToolYaw(T));
}

TEST(RobotModel, ForwardMatchesSlowReferencesAtRandomConfigurations) {
  const RobotModel m = LoadLite6();
  std::mt19937 rng(42);
  double max_urdf_err = 0.0, max_dh_err = 0.0, max_rot_err = 0.0;
  for (int n = 0; n < 200; ++n) {
    RobotModel::JointVector q;
    for (int i = 0; i < 6; ++i) {
      q[i] = std::uniform_real_distribution<double>(m.lower_rad()[i], m.upper_rad()[i])(rng);
    }
    Eigen::Isometry3d T;
    ASSERT_TRUE(m.Forward(q, &T).ok());
    const Eigen::Isometry3d T_urdf = ReferenceFkFromUrdf(q);
    const Eigen::Isometry3d T_dh = ReferenceFkFromDh(q);
    max_urdf_err = std::max(max_urdf_err, (T.translation() - T_urdf.translation()).norm());
    max_dh_err = std::max(max_dh_err, (T.translation() - T_dh.translation()).norm());
    max_rot_err = std::max(max_rot_err, (T.linear() - T_urdf.linear()).cwiseAbs().maxCoeff());
    max_rot_err = std::max(max_rot_err, (T.linear() - T_dh.linear()).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_urdf_err, 1e-9);
  EXPECT_LT(max_dh_err, 1e-8);  // the URDF rounds pi/2 to 1.570796327
  EXPECT_LT(max_rot_err, 1e-8);
}

TEST(RobotModel, JacobianMatchesFiniteDifferences) {
  const RobotModel m = LoadLite6();
  std::mt19937 rng(7);
  for (int n = 0; n < 20; ++n) {
    RobotModel::JointVector q;
    for (int i = 0; i < 6; ++i) q[i] = std::uniform_real_distribution<double>(-2.0, 2.0)(rng);
    Eigen::Isometry3d T;
    RobotModel::Jacobian J;
    m.ForwardWithJacobian(q, &T, &J);
    const double h = 1e-6;
    for (int i = 0; i < 6; ++i) {
      RobotModel::JointVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      Eigen::Isometry3d Tp, Tm;
      m.ForwardWithJacobian(qp, &Tp, nullptr);
      m.ForwardWithJacobian(qm, &Tm, nullptr);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      const Eigen::AngleAxisd dR(Tp.linear() * Tm.linear().transpose());
      const Eigen::Vector3d w = dR.axis() * dR.angle() / (2 * h);
      EXPECT_LT((v - J.block<3, 1>(0, i)).norm(), 1e-6) << "joint " << i;
      EXPECT_LT((w - J.block<3, 1>(3, i)).norm(), 1e-6) << "joint " << i;
    }
  }
}

TEST(RobotModel, LimitsAndInputValidation) {
  const RobotModel m = LoadLite6();
  RobotModel::JointVector q = RobotModel::JointVector::Zero();
  EXPECT_TRUE(m.WithinLimits(q, 0.0175));
  q[2] = m.lower_rad()[2] + 0.01;  // inside the limit, not inside a 1 deg margin
  EXPECT_TRUE(m.WithinLimits(q));
  EXPECT_FALSE(m.WithinLimits(q, 0.0175));
  q[2] = std::nan("");
  EXPECT_FALSE(m.WithinLimits(q));
  Eigen::Isometry3d T;
  EXPECT_EQ(m.Forward(q, &T).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.Forward(RobotModel::JointVector::Zero(), nullptr).code(),
            StatusCode::kInvalidArgument);
  RobotModel empty;
  EXPECT_FALSE(empty.loaded());
  EXPECT_EQ(empty.Forward(RobotModel::JointVector::Zero(), &T).code(),
            StatusCode::kFailedPrecondition);
}

TEST(RobotModel, MissingFileIsNotFound) {
  RobotModel m;
  const Status s = RobotModel::Load(TempPath("does_not_exist.urdf"), &m);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("does_not_exist.urdf"), std::string::npos) << s.message();
  EXPECT_FALSE(m.loaded());
}

TEST(RobotModel, MalformedXmlIsInvalidArgument) {
  RobotModel m;
  const std::string path = WriteFile("broken.urdf", "<robot name=\"x\"><link name=\"a\"></robot");
  const Status s = RobotModel::Load(path, &m);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_FALSE(m.loaded());
  EXPECT_EQ(RobotModel::Load(WriteFile("empty.urdf", ""), &m).code(), StatusCode::kInvalidArgument);
}

TEST(RobotModel, UrdfWithoutTcpLinkIsRejected) {
  std::string xml = ReadFile(PATHFORMER_DEFAULT_URDF);
  // Rename the tcp link (and the joint's reference to it): still a valid URDF, no 'tcp'.
  for (const std::string from : {"<link name=\"tcp\"/>", "<child link=\"tcp\"/>"}) {
    const size_t at = xml.find(from);
    ASSERT_NE(at, std::string::npos);
    xml.replace(at, from.size(), from.find("child") != std::string::npos
                                     ? "<child link=\"fingertips\"/>"
                                     : "<link name=\"fingertips\"/>");
  }
  RobotModel m;
  const Status s = RobotModel::Load(WriteFile("no_tcp.urdf", xml), &m);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("tcp"), std::string::npos) << s.message();
  // The same file is fine with the renamed tip.
  EXPECT_TRUE(RobotModel::Load(TempPath("no_tcp.urdf"), "fingertips", &m).ok());
}

TEST(RobotModel, WrongNumberOfJointsIsRejected) {
  // A chain that ends at link3: 3 movable joints only.
  RobotModel m;
  const Status s = RobotModel::Load(PATHFORMER_DEFAULT_URDF, "link3", &m);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("3 movable joints"), std::string::npos) << s.message();
}

TEST(RobotModel, UnsupportedJointTypeIsRejected) {
  std::string xml = ReadFile(PATHFORMER_DEFAULT_URDF);
  const std::string from = "<joint name=\"joint3\" type=\"revolute\">";
  const size_t at = xml.find(from);
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, from.size(), "<joint name=\"joint3\" type=\"prismatic\">");
  RobotModel m;
  const Status s = RobotModel::Load(WriteFile("prismatic.urdf", xml), &m);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("joint3"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace pathformer
