#include "pathformer/collision/collision_checker.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

namespace pathformer {
namespace {

constexpr double kVoxelM = 0.02;

std::unique_ptr<CollisionChecker> MakeChecker(CollisionChecker::Config config = {}) {
  std::unique_ptr<CollisionChecker> checker;
  const Status s = CollisionChecker::Create(config, &checker);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return checker;
}

// The reference for the octree broad phase: FCL alone.
std::unique_ptr<CollisionChecker> MakeFclOnlyChecker() {
  CollisionChecker::Config config;
  config.octree_broad_phase = false;
  return MakeChecker(config);
}

// The broad phase's first stage alone (one AABB per shape, no slices).
std::unique_ptr<CollisionChecker> MakeUnslicedChecker() {
  CollisionChecker::Config config;
  config.octree_slices = false;
  return MakeChecker(config);
}

// Marks every voxel whose centre lies in the axis-aligned cube |p - centre|_inf <= half_m.
std::shared_ptr<octomap::OcTree> Block(const Eigen::Vector3d& centre, double half_m,
                                       std::shared_ptr<octomap::OcTree> tree = nullptr) {
  if (!tree) tree = std::make_shared<octomap::OcTree>(kVoxelM);
  const int n = static_cast<int>(std::ceil(half_m / kVoxelM));
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k) {
        const Eigen::Vector3d p = centre + kVoxelM * Eigen::Vector3d(i, j, k);
        if ((p - centre).cwiseAbs().maxCoeff() <= half_m + 1e-9) tree->updateNode(p.x(), p.y(), p.z(), true);
      }
  return tree;
}

// Centre (base frame) of the index-th collision primitive of a link at q.
Eigen::Vector3d ShapeCentre(const LinkKinematics& kin, const std::string& link, int index, const Vector6d& q) {
  std::vector<Eigen::Isometry3d> T;
  kin.ComputeLinkPoses(q, &T);
  const int i = kin.FindLink(link);
  return (T[i] * kin.links()[i].shapes.at(index).T_link_shape).translation();
}

TEST(LinkKinematics, ParsesLite6AndMatchesKnownTcpAtZero) {
  LinkKinematics kin;
  ASSERT_TRUE(LinkKinematics::FromUrdfFile(PATHFORMER_DEFAULT_URDF, &kin).ok());
  ASSERT_EQ(kin.joint_names().size(), 6u);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(kin.joint_names()[j], "joint" + std::to_string(j + 1));
  EXPECT_NEAR(kin.upper_rad()[1], 2.617993878, 1e-9);
  EXPECT_NEAR(kin.lower_rad()[2], -0.061086524, 1e-9);
  std::vector<Eigen::Isometry3d> T;
  kin.ComputeLinkPoses(Vector6d::Zero(), &T);
  const int tcp = kin.FindLink("tcp");
  ASSERT_GE(tcp, 0);
  EXPECT_NEAR((T[tcp].translation() - Eigen::Vector3d(0.087, 0.0, 0.0842)).norm(), 0.0, 1e-6);
  EXPECT_NEAR(T[tcp].linear().col(2).dot(Eigen::Vector3d(0, 0, -1)), 1.0, 1e-9);  // tool points down
  // joint1 is a rotation about base z: the TCP turns with it at constant height.
  Vector6d q = Vector6d::Zero();
  q[0] = M_PI / 2;
  kin.ComputeLinkPoses(q, &T);
  EXPECT_NEAR((T[tcp].translation() - Eigen::Vector3d(0.0, 0.087, 0.0842)).norm(), 0.0, 1e-6);
  EXPECT_TRUE(kin.Adjacent(kin.FindLink("link2"), kin.FindLink("link3")));
  EXPECT_EQ(kin.JointDistance(kin.FindLink("link_base"), kin.FindLink("gripper")), 7);
}

TEST(LinkKinematics, RejectsBadUrdf) {
  LinkKinematics kin;
  EXPECT_FALSE(LinkKinematics::FromUrdfFile("/nonexistent.urdf", &kin).ok());
  EXPECT_FALSE(LinkKinematics::FromUrdfString("<robot name='x'><link name=", &kin).ok());
  EXPECT_FALSE(LinkKinematics::FromUrdfString("<robot name='x'><link name='a'/></robot>", &kin).ok());  // 0 joints
}

TEST(CollisionChecker, HomeOverEmptyOctreeIsFree) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  CollisionReport report;
  EXPECT_FALSE(checker->InCollision(Vector6d::Zero(), &report)) << report.ToString();
  ASSERT_TRUE(checker->SetEnvironment(std::make_shared<octomap::OcTree>(kVoxelM)).ok());
  EXPECT_FALSE(checker->InCollision(Vector6d::Zero(), &report)) << report.ToString();
  ASSERT_TRUE(checker->SetEnvironment(nullptr).ok());
  EXPECT_FALSE(checker->InCollision(Vector6d::Zero(), &report)) << report.ToString();
  // Self-collision pairs exist and never join adjacent links.
  const auto pairs = checker->SelfCollisionPairs();
  EXPECT_FALSE(pairs.empty());
  const LinkKinematics& kin = checker->kinematics();
  for (const auto& [a, b] : pairs) EXPECT_FALSE(kin.Adjacent(kin.FindLink(a), kin.FindLink(b))) << a << "-" << b;
  for (const auto& [a, b] : pairs) std::printf("self pair %s-%s\n", a.c_str(), b.c_str());
}

TEST(CollisionChecker, VoxelBlockOnForearmIsReportedWithThatLink) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  // link3's second primitive is the forearm cylinder (joint3 -> wrist).
  const Eigen::Vector3d centre = ShapeCentre(checker->kinematics(), "link3", 1, Vector6d::Zero());
  ASSERT_TRUE(checker->SetEnvironment(Block(centre, 0.5 * kVoxelM)).ok());
  CollisionReport report;
  ASSERT_TRUE(checker->InCollision(Vector6d::Zero(), &report));
  EXPECT_EQ(report.kind, CollisionReport::Kind::kOctree);
  EXPECT_EQ(report.link, "link3");
  EXPECT_EQ(report.other, "octree");
  EXPECT_TRUE(report.has_point);
  std::printf("forearm block: %s\n", report.ToString().c_str());
  // Rotating the arm away about joint1 clears it.
  Vector6d q = Vector6d::Zero();
  q[0] = 1.0;
  EXPECT_FALSE(checker->InCollision(q, &report)) << report.ToString();
  // Ignoring link3 clears it as well (the block touches no other link).
  CollisionChecker::Config config;
  config.ignore_links = {"link3"};
  auto ignoring = MakeChecker(config);
  ASSERT_TRUE(ignoring->SetEnvironment(Block(centre, 0.5 * kVoxelM)).ok());
  EXPECT_FALSE(ignoring->InCollision(Vector6d::Zero(), &report)) << report.ToString();
}

TEST(CollisionChecker, DenseSegmentCheckCatchesObstacleBetweenWaypoints) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  const Eigen::Vector3d centre = ShapeCentre(checker->kinematics(), "link3", 1, Vector6d::Zero());
  ASSERT_TRUE(checker->SetEnvironment(Block(centre, 0.5 * kVoxelM)).ok());
  Vector6d qa = Vector6d::Zero(), qb = Vector6d::Zero(), qc = Vector6d::Zero();
  qa[0] = -0.8;
  qb[0] = 0.8;
  qc[0] = 1.6;
  const std::vector<Vector6d> path{qc, qb, qa};  // segment 1 sweeps through joint1 = 0
  // Checking only the waypoints misses it ...
  for (const Vector6d& q : path) EXPECT_FALSE(checker->InCollision(q));
  // ... the dense segment check does not.
  PathReport report;
  const Status s = checker->CheckPath(path, &report);
  EXPECT_EQ(s.code(), StatusCode::kCollision) << s.ToString();
  EXPECT_FALSE(report.collision_free);
  EXPECT_EQ(report.segment_index, 1);
  EXPECT_GT(report.segment_fraction, 0.0);
  EXPECT_LT(report.segment_fraction, 1.0);
  EXPECT_EQ(report.collision.link, "link3");
  EXPECT_TRUE(checker->InCollision(report.q_collision));
  std::printf("%s\n", s.ToString().c_str());
  // Without the obstacle the same path is free, and each segment was subdivided.
  ASSERT_TRUE(checker->SetEnvironment(nullptr).ok());
  EXPECT_TRUE(checker->CheckPath(path, &report).ok());
  EXPECT_TRUE(report.collision_free);
  EXPECT_GE(report.num_configurations_checked, 1 + 2 * static_cast<int>(std::ceil(0.8 / 0.02)));
}

// CheckSampledPath against the slow reference (every sample checked): on servo-rate samples
// (here 0.005 rad apart) it finds the same first collision region and checks far fewer
// configurations, never leaving more than max_joint_step_rad between checked ones; sparse
// samples are bridged like CheckPath.
TEST(CollisionChecker, SampledPathCheckMatchesCheckingEverySample) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  const Eigen::Vector3d centre = ShapeCentre(checker->kinematics(), "link3", 1, Vector6d::Zero());
  ASSERT_TRUE(checker->SetEnvironment(Block(centre, 0.5 * kVoxelM)).ok());
  // A sweep of joint 1 from 1.6 to -0.8 rad sampled every 0.005 rad (a 250 Hz servo at 1.25 rad/s).
  std::vector<Vector6d> samples;
  for (double a = 1.6; a >= -0.8; a -= 0.005) {
    Vector6d q = Vector6d::Zero();
    q[0] = a;
    q[1] = 0.01 * std::sin(3.0 * a);  // not a straight line in joint space
    samples.push_back(q);
  }
  int first_hit = -1;  // reference: every sample
  for (size_t i = 0; i < samples.size() && first_hit < 0; ++i) {
    if (checker->InCollision(samples[i])) first_hit = static_cast<int>(i);
  }
  ASSERT_GT(first_hit, 0);
  PathReport report;
  const Status s = checker->CheckSampledPath(samples, &report);
  EXPECT_EQ(s.code(), StatusCode::kCollision) << s.ToString();
  EXPECT_TRUE(checker->InCollision(report.q_collision));
  // Found within one check spacing (0.02 rad = 4 samples) after the first colliding sample.
  EXPECT_GE(report.segment_index, first_hit - 1);
  EXPECT_LE(report.segment_index, first_hit + 4);
  // Free when the obstacle is gone: every sample is within one step of a checked configuration.
  ASSERT_TRUE(checker->SetEnvironment(nullptr).ok());
  ASSERT_TRUE(checker->CheckSampledPath(samples, &report).ok());
  const double sweep = 2.4;
  EXPECT_LT(report.num_configurations_checked, static_cast<int>(samples.size()) / 3);
  EXPECT_GE(report.num_configurations_checked, static_cast<int>(sweep / 0.02));
  // Sparse samples (2.4 rad apart) are bridged: the obstacle between two samples is found.
  ASSERT_TRUE(checker->SetEnvironment(Block(centre, 0.5 * kVoxelM)).ok());
  const std::vector<Vector6d> sparse{samples.front(), samples.back()};
  for (const Vector6d& q : sparse) ASSERT_FALSE(checker->InCollision(q)) << "a sample on the obstacle";
  EXPECT_EQ(checker->CheckSampledPath(sparse, &report).code(), StatusCode::kCollision);
  EXPECT_EQ(checker->CheckSampledPath({}).code(), StatusCode::kInvalidArgument);
  Vector6d q_nan = Vector6d::Zero();
  q_nan[3] = std::nan("");
  EXPECT_EQ(checker->CheckSampledPath({Vector6d::Zero(), q_nan}).code(), StatusCode::kInvalidArgument);
}

// The octree broad phase (summed-volume table of occupied leaves) is exact: on random
// configurations in a cluttered map, with a rotated and shifted map frame, and with pruned
// (coarse) occupied leaves, every verdict (and its kind) equals plain FCL's.
TEST(CollisionChecker, OctreeBroadPhaseGivesTheSameVerdictsAsFclAlone) {
  auto fast = MakeChecker();
  auto plain = MakeFclOnlyChecker();
  auto unsliced = MakeUnslicedChecker();
  ASSERT_TRUE(fast && plain && unsliced);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto tree = std::make_shared<octomap::OcTree>(kVoxelM);
  for (int b = 0; b < 12; ++b) {  // boxes 4-16 cm around the arm
    const Eigen::Vector3d c(0.35 * u(rng), 0.35 * u(rng), 0.15 + 0.15 * u(rng));
    Block(c, 0.02 + 0.03 * (0.5 + 0.5 * u(rng)), tree);
  }
  Block(Eigen::Vector3d(0.16, 0.16, 0.16), 0.08, tree);  // an 8 x 8 x 8 voxel cube: prunes
  tree->updateInnerOccupancy();
  tree->prune();
  int coarse = 0;
  for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) coarse += it.getDepth() < tree->getTreeDepth();
  ASSERT_GT(coarse, 0) << "the test needs pruned occupied leaves";
  Eigen::Isometry3d T_base_map = Eigen::Isometry3d::Identity();
  for (int frame = 0; frame < 2; ++frame) {
    if (frame == 1) {
      T_base_map.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 0.1, 1.0).normalized()).toRotationMatrix();
      T_base_map.translation() = Eigen::Vector3d(-0.013, 0.007, -0.01);
    }
    ASSERT_TRUE(fast->SetEnvironment(tree, T_base_map).ok());
    ASSERT_TRUE(plain->SetEnvironment(tree, T_base_map).ok());
    ASSERT_TRUE(unsliced->SetEnvironment(tree, T_base_map).ok());
    int hits = 0;
    for (int n = 0; n < 3000; ++n) {
      Vector6d q;
      for (int j = 0; j < 6; ++j) {
        q[j] = fast->kinematics().lower_rad()[j] +
               (0.5 + 0.5 * u(rng)) * (fast->kinematics().upper_rad()[j] - fast->kinematics().lower_rad()[j]);
      }
      CollisionReport a, b, c;
      const bool ca = fast->InCollision(q, &a), cb = plain->InCollision(q, &b), cc = unsliced->InCollision(q, &c);
      ASSERT_EQ(ca, cb) << "frame " << frame << " config " << n << ": " << a.ToString() << " vs " << b.ToString();
      ASSERT_EQ(cc, cb) << "frame " << frame << " config " << n << ": " << c.ToString() << " vs " << b.ToString();
      EXPECT_EQ(a.kind, b.kind);
      EXPECT_EQ(a.link, c.link);
      hits += ca && a.kind == CollisionReport::Kind::kOctree;
    }
    EXPECT_GT(hits, 30) << "the scene must make the octree matter";
  }
}

// A voxel inside the AABB of the tilted forearm but well clear of the cylinder: the AABB broad
// phase alone sends the forearm to FCL's octree traversal, the slices settle it (no FCL call);
// a voxel on the forearm's axis collides either way.
TEST(CollisionChecker, SlicesSettleAVoxelInTheEmptyCornerOfATiltedLinksBox) {
  auto fast = MakeChecker();
  auto unsliced = MakeUnslicedChecker();
  auto plain = MakeFclOnlyChecker();
  ASSERT_TRUE(fast && unsliced && plain);
  const LinkKinematics& kin = fast->kinematics();
  const int forearm = kin.FindLink("link3");
  ASSERT_GE(forearm, 0);
  const LinkShape& cyl = kin.links()[forearm].shapes.at(1);
  ASSERT_EQ(cyl.type, LinkShape::Type::kCylinder);
  // A free pose whose forearm axis is tilted ~45 deg from vertical.
  Vector6d q = Vector6d::Zero();
  Eigen::Isometry3d T_base_cyl;
  bool found = false;
  std::vector<Eigen::Isometry3d> T;
  for (double q2 = -1.0; q2 <= 1.0 && !found; q2 += 0.05) {
    for (double q3 = 0.0; q3 <= 2.5 && !found; q3 += 0.05) {
      q[1] = q2;
      q[2] = q3;
      kin.ComputeLinkPoses(q, &T);
      T_base_cyl = T[forearm] * cyl.T_link_shape;
      const double tilt = std::acos(std::abs(T_base_cyl.linear()(2, 2)));
      found = std::abs(tilt - M_PI / 4) < 0.03 && T_base_cyl.translation().z() > 0.2 && !fast->InCollision(q);
    }
  }
  ASSERT_TRUE(found) << "no free pose with a 45 deg forearm";
  const Eigen::Vector3d axis = T_base_cyl.linear().col(2);
  const Eigen::Vector3d across = axis.cross(Eigen::Vector3d::UnitZ()).cross(axis).normalized();  // in the axis/z plane
  // 0.09 m off the axis (radius 0.035 + padding 0.01, plus a voxel), inside the AABB's corner.
  const Eigen::Vector3d corner = T_base_cyl.translation() + 0.09 * across;
  auto tree = std::make_shared<octomap::OcTree>(kVoxelM);
  tree->updateNode(corner.x(), corner.y(), corner.z(), true);
  for (auto* c : {fast.get(), unsliced.get(), plain.get()}) ASSERT_TRUE(c->SetEnvironment(tree).ok());
  const long fast0 = fast->octree_narrow_phase_calls(), unsliced0 = unsliced->octree_narrow_phase_calls();
  EXPECT_FALSE(plain->InCollision(q));
  EXPECT_FALSE(unsliced->InCollision(q));
  EXPECT_FALSE(fast->InCollision(q));
  EXPECT_GE(unsliced->octree_narrow_phase_calls() - unsliced0, 1) << "the voxel must be inside the forearm's AABB";
  EXPECT_EQ(fast->octree_narrow_phase_calls() - fast0, 0);
  // On the axis: a collision for all three, with the forearm named.
  const Eigen::Vector3d on_axis = T_base_cyl.translation() + 0.05 * axis;
  tree->updateNode(on_axis.x(), on_axis.y(), on_axis.z(), true);
  tree->updateInnerOccupancy();
  for (auto* c : {fast.get(), unsliced.get(), plain.get()}) {
    ASSERT_TRUE(c->SetEnvironment(tree).ok());
    CollisionReport report;
    EXPECT_TRUE(c->InCollision(q, &report));
    EXPECT_EQ(report.kind, CollisionReport::Kind::kOctree);
    EXPECT_EQ(report.link, "link3");
  }
}

TEST(CollisionChecker, GripperBelowTableCollidesWithTable) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  const LinkKinematics& kin = checker->kinematics();
  // Shoulder pitched forward and elbow opened: the flange (gripper origin) dips under z = 0.
  Vector6d q = Vector6d::Zero();
  q[1] = 1.4;
  q[2] = 1.0;
  std::vector<Eigen::Isometry3d> T;
  kin.ComputeLinkPoses(q, &T);
  ASSERT_LT(T[kin.FindLink("gripper")].translation().z(), 0.0);
  CollisionReport report;
  ASSERT_TRUE(checker->InCollision(q, &report));
  EXPECT_EQ(report.kind, CollisionReport::Kind::kTable);
  std::printf("below table: %s\n", report.ToString().c_str());
  // Only the gripper checked: still the table, and it is the gripper.
  CollisionChecker::Config config;
  config.check_links = {"gripper"};
  auto gripper_only = MakeChecker(config);
  ASSERT_TRUE(gripper_only->InCollision(q, &report));
  EXPECT_EQ(report.kind, CollisionReport::Kind::kTable);
  EXPECT_EQ(report.link, "gripper");
  // The gripper box bottom is at 0.154 - 0.045 = 0.109 m at home: a 0.12 m table hits it,
  // a 0.09 m one does not (margin 5 mm).
  config.table_height_m = 0.12;
  EXPECT_TRUE(MakeChecker(config)->InCollision(Vector6d::Zero()));
  config.table_height_m = 0.09;
  EXPECT_FALSE(MakeChecker(config)->InCollision(Vector6d::Zero()));
}

TEST(CollisionChecker, ExtraBoxes) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  const Eigen::Vector3d centre = ShapeCentre(checker->kinematics(), "link2", 0, Vector6d::Zero());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = centre;
  ASSERT_TRUE(checker->AddBox("post", T, Eigen::Vector3d(0.02, 0.02, 0.02)).ok());
  CollisionReport report;
  ASSERT_TRUE(checker->InCollision(Vector6d::Zero(), &report));
  EXPECT_EQ(report.kind, CollisionReport::Kind::kBox);
  EXPECT_EQ(report.other, "post");
  EXPECT_EQ(report.link, "link2");
  checker->ClearBoxes();
  EXPECT_FALSE(checker->InCollision(Vector6d::Zero()));
  EXPECT_FALSE(checker->AddBox("bad", T, Eigen::Vector3d(0.0, 0.1, 0.1)).ok());
}

TEST(CollisionChecker, SelfCollisionWhenForearmFoldsOntoBase) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  // Shoulder pitched back and elbow folded: the forearm swings into the base column. Search a
  // sweep so the test states the property rather than one magic pose.
  CollisionReport report;
  bool found = false;
  Vector6d q_hit = Vector6d::Zero();
  for (double q3 = 0.0; q3 <= 5.2 && !found; q3 += 0.05) {
    for (double q2 = -2.6; q2 <= 2.6 && !found; q2 += 0.1) {
      Vector6d q = Vector6d::Zero();
      q[1] = q2;
      q[2] = q3;
      if (checker->InCollision(q, &report) && report.kind == CollisionReport::Kind::kSelf) found = true, q_hit = q;
    }
  }
  ASSERT_TRUE(found);
  std::printf("self at q2 %.2f q3 %.2f: %s\n", q_hit[1], q_hit[2], report.ToString().c_str());
  CollisionChecker::Config config;
  config.check_self_collision = false;
  auto no_self = MakeChecker(config);
  EXPECT_TRUE(no_self->SelfCollisionPairs().empty());
  EXPECT_FALSE(no_self->InCollision(q_hit, &report) && report.kind == CollisionReport::Kind::kSelf);
  // Pair selection: nothing closer than min_joint_distance_self, nothing disabled.
  const LinkKinematics& kin = checker->kinematics();
  for (const auto& [a, b] : checker->SelfCollisionPairs()) {
    EXPECT_GE(kin.JointDistance(kin.FindLink(a), kin.FindLink(b)), checker->config().min_joint_distance_self);
    for (const auto& [c, d] : checker->config().self_disabled_pairs) EXPECT_FALSE((a == c && b == d) || (a == d && b == c));
  }
}

// Cross-check with the Python side: every (sampled) Omega cell's tool-down IK pose from
// pathformer.robot reaches the cell centre under this FK and is collision free in an empty scene
// (table and self collision included), or planning over Omega would be refused for no reason.
TEST(CollisionChecker, OmegaPosesFromPythonAreFreeAndAgreeWithFk) {
  const std::string python = PATHFORMER_PYTHON;
  if (python.empty()) GTEST_SKIP() << "PATHFORMER_PYTHON not set";
  const std::string dir = ::testing::TempDir();
  const std::string script = dir + "/pf_omega_ik.py", out = dir + "/pf_omega_ik.txt";
  {
    std::ofstream py(script);
    py << "import sys, numpy as np\n"
          "from pathformer.robot import load_chain, ik_tool_down, TOOL_DOWN_SEEDS\n"
          "from pathformer.workspace import omega_mask\n"
          "from pathformer.lattice import DEFAULT_SPEC\n"
          "m = omega_mask(DEFAULT_SPEC, urdf_path=sys.argv[1]).reshape(-1)\n"
          "c = DEFAULT_SPEC.cell_centres_m().reshape(-1, 3)[m][::7]\n"
          "q, ok = ik_tool_down(load_chain(sys.argv[1]), c, TOOL_DOWN_SEEDS)\n"
          "np.savetxt(sys.argv[2], np.hstack([c[ok], q[ok]]))\n";
  }
  const std::string cmd = python + " " + script + " " + PATHFORMER_DEFAULT_URDF + " " + out + " > /dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0) GTEST_SKIP() << "python side unavailable: " << cmd;
  std::ifstream in(out);
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  const LinkKinematics& kin = checker->kinematics();
  const int tcp = kin.FindLink("tcp");
  std::vector<Eigen::Isometry3d> T;
  double p[3];
  Vector6d q;
  int n = 0, colliding = 0;
  CollisionReport report;
  while (in >> p[0] >> p[1] >> p[2] >> q[0] >> q[1] >> q[2] >> q[3] >> q[4] >> q[5]) {
    ++n;
    kin.ComputeLinkPoses(q, &T);
    ASSERT_LT((T[tcp].translation() - Eigen::Vector3d(p[0], p[1], p[2])).norm(), 5e-4) << "cell " << n;
    ASSERT_GT(-T[tcp].linear()(2, 2), std::cos(0.5 * M_PI / 180.0)) << "cell " << n;
    if (checker->InCollision(q, &report)) {
      if (colliding++ < 5) std::printf("cell (%.2f %.2f %.2f): %s\n", p[0], p[1], p[2], report.ToString().c_str());
    }
  }
  ASSERT_GT(n, 1000);
  EXPECT_EQ(colliding, 0) << "of " << n;
  std::printf("%d Omega poses checked, %d colliding\n", n, colliding);
}

// The octree wrapper against a slow reference: the same voxels as individual FCL boxes.
TEST(CollisionChecker, OctreeAgreesWithVoxelBoxReference) {
  CollisionChecker::Config config;
  config.table_height_m = -10.0;  // only the obstacles differ between the two checkers
  config.check_self_collision = false;
  auto fast = MakeChecker(config);
  auto slow = MakeChecker(config);
  ASSERT_TRUE(fast && slow);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto tree = std::make_shared<octomap::OcTree>(kVoxelM);
  for (int b = 0; b < 6; ++b) {
    const Eigen::Vector3d c(0.3 * u(rng), 0.3 * u(rng), 0.25 + 0.2 * u(rng));
    Block(c, kVoxelM, tree);
  }
  int voxels = 0;
  for (auto it = tree->begin_leafs(); it != tree->end_leafs(); ++it) {
    if (!tree->isNodeOccupied(*it)) continue;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(it.getX(), it.getY(), it.getZ());
    const double size = it.getSize();
    ASSERT_TRUE(slow->AddBox("voxel", T, Eigen::Vector3d::Constant(size)).ok());
    ++voxels;
  }
  ASSERT_GT(voxels, 0);
  ASSERT_TRUE(fast->SetEnvironment(tree).ok());
  int hits = 0, disagreements = 0;
  const LinkKinematics& kin = fast->kinematics();
  for (int trial = 0; trial < 300; ++trial) {
    Vector6d q;
    for (int j = 0; j < 6; ++j) {
      const double lo = std::max(kin.lower_rad()[j], -M_PI), hi = std::min(kin.upper_rad()[j], M_PI);
      q[j] = lo + 0.5 * (u(rng) + 1.0) * (hi - lo);
    }
    const bool a = fast->InCollision(q), b = slow->InCollision(q);
    hits += a;
    disagreements += a != b;
  }
  EXPECT_EQ(disagreements, 0);
  EXPECT_GT(hits, 10);
  EXPECT_LT(hits, 290);
  std::printf("octree vs %d voxel boxes: %d / 300 colliding, %d disagreements\n", voxels, hits, disagreements);
}

TEST(CollisionChecker, BadInputs) {
  auto checker = MakeChecker();
  ASSERT_TRUE(checker);
  Vector6d q = Vector6d::Zero();
  q[3] = std::numeric_limits<double>::quiet_NaN();
  CollisionReport report;
  EXPECT_TRUE(checker->InCollision(q, &report));
  EXPECT_EQ(report.kind, CollisionReport::Kind::kInvalidInput);
  EXPECT_EQ(checker->CheckPath({}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(checker->CheckPath({Vector6d::Zero(), q}).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(checker->CheckPath({Vector6d::Zero()}).ok());
  std::unique_ptr<CollisionChecker> out;
  CollisionChecker::Config config;
  config.ignore_links = {"no_such_link"};
  EXPECT_EQ(CollisionChecker::Create(config, &out).code(), StatusCode::kInvalidArgument);
  config = CollisionChecker::Config();
  config.max_joint_step_rad = 0.0;
  EXPECT_EQ(CollisionChecker::Create(config, &out).code(), StatusCode::kInvalidArgument);
  config = CollisionChecker::Config();
  config.urdf_path = "/nonexistent.urdf";
  EXPECT_FALSE(CollisionChecker::Create(config, &out).ok());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T(0, 3) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(checker->SetEnvironment(nullptr, T).ok());
}

TEST(CollisionChecker, TimingOf60WaypointPath) {
  auto checker = MakeChecker();
  auto plain = MakeFclOnlyChecker();
  ASSERT_TRUE(checker && plain);
  // A scene as the depth camera reports it: the table top as a layer of voxels just under z = 0
  // (so the low gripper passes right above many voxels) plus a wall behind the robot.
  auto tree = std::make_shared<octomap::OcTree>(kVoxelM);
  for (double x = -0.5; x <= 0.5; x += kVoxelM)
    for (double y = -0.5; y <= 0.5; y += kVoxelM) tree->updateNode(x, y, -0.01, true);
  for (double y = -0.4; y <= 0.4; y += kVoxelM)
    for (double z = 0.0; z <= 0.5; z += kVoxelM) tree->updateNode(-0.35, y, z, true);
  ASSERT_TRUE(checker->SetEnvironment(tree).ok());
  ASSERT_TRUE(plain->SetEnvironment(tree).ok());
  // A sweep low over the table, ~0.05 rad between waypoints like 20 mm lattice steps.
  std::vector<Vector6d> path;
  for (int k = 0; k < 60; ++k) {
    Vector6d q = Vector6d::Zero();
    q[0] = -1.2 + 2.4 * k / 59.0;
    q[1] = 0.9 + 0.1 * std::sin(0.2 * k);
    q[2] = 1.1 + 0.1 * std::cos(0.2 * k);
    q[4] = q[2] - q[1];  // keeps the tool roughly vertical
    path.push_back(q);
  }
  PathReport report;
  const auto t0 = std::chrono::steady_clock::now();
  const Status s = checker->CheckPath(path, &report);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(s.ok()) << s.ToString();
  // The same path without the octree broad phase, side by side (a printed figure, no assertion
  // on time): same verdict and configuration count.
  PathReport plain_report;
  const auto t1 = std::chrono::steady_clock::now();
  const Status ps = plain->CheckPath(path, &plain_report);
  const double plain_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  EXPECT_TRUE(ps.ok()) << ps.ToString();
  EXPECT_EQ(plain_report.num_configurations_checked, report.num_configurations_checked);
  std::printf("CheckPath: 60 waypoints, %zu occupied leaves, %d configurations, %.2f ms (%.1f us/config); "
              "without the broad phase %.2f ms (%.1f us/config)\n",
              tree->getNumLeafNodes(), report.num_configurations_checked, ms,
              1e3 * ms / report.num_configurations_checked, plain_ms,
              1e3 * plain_ms / plain_report.num_configurations_checked);
}

}  // namespace
}  // namespace pathformer
