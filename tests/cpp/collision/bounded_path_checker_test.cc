#include "pathformer/collision/bounded_path_checker.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

namespace pathformer {
namespace {

constexpr double kVoxelM = 0.02;

std::unique_ptr<CollisionChecker> MakeChecker() {
  std::unique_ptr<CollisionChecker> checker;
  const Status s = CollisionChecker::Create(CollisionChecker::Config(), &checker);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return checker;
}

std::unique_ptr<BoundedPathChecker> MakeBounded(CollisionChecker* checker) {
  std::unique_ptr<BoundedPathChecker> b;
  const Status s = BoundedPathChecker::Create(checker, BoundedPathChecker::Config(), &b);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return b;
}

// A cluttered table: `blocks` axis-aligned voxel blocks in front of the arm.
std::shared_ptr<octomap::OcTree> Clutter(std::mt19937* rng, int blocks) {
  auto tree = std::make_shared<octomap::OcTree>(kVoxelM);
  std::uniform_real_distribution<double> x(0.08, 0.45), y(-0.4, 0.4), z(0.01, 0.3), half(0.015, 0.06);
  for (int b = 0; b < blocks; ++b) {
    const Eigen::Vector3d c(x(*rng), y(*rng), z(*rng));
    const double h = half(*rng);
    for (double i = -h; i <= h + 1e-9; i += kVoxelM)
      for (double j = -h; j <= h + 1e-9; j += kVoxelM)
        for (double k = -h; k <= h + 1e-9; k += kVoxelM) tree->updateNode(c.x() + i, c.y() + j, c.z() + k, true);
  }
  tree->updateInnerOccupancy();
  return tree;
}

// The reference: every configuration of the polyline at most step_rad (inf-norm) apart.
bool DenseHit(CollisionChecker* checker, const std::vector<Vector6d>& q, double step_rad) {
  if (checker->InCollision(q[0])) return true;
  for (std::size_t k = 0; k + 1 < q.size(); ++k) {
    const Vector6d d = q[k + 1] - q[k];
    const int n = std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / step_rad)));
    for (int i = 1; i <= n; ++i) {
      if (checker->InCollision(q[k] + (static_cast<double>(i) / n) * d)) return true;
    }
  }
  return false;
}

// The conservativeness proof by test: thousands of seeded random polylines (a few pieces, servo
// sample spacing) in cluttered scenes, each checked by the bounded check and densely at a fifth
// of the runtime's joint step. Every polyline the dense check finds colliding, the bounded one
// must report colliding (0 missed); it may flag a few more (near contact, not certified).
TEST(BoundedPathChecker, MissesNoCollisionThatDenseCheckingFinds) {
  auto checker = MakeChecker();
  auto bounded = MakeBounded(checker.get());
  const LinkKinematics& kin = checker->kinematics();
  std::mt19937 rng(38);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr int kScenes = 4, kPerScene = 500;
  constexpr double kRefStepRad = 0.004, kSampleRad = 0.008;
  int n = 0, dense_hits = 0, missed = 0, false_alarms = 0, runtime_dense_missed = 0;
  long bounded_configs = 0, runtime_dense_configs = 0;
  double bounded_ms = 0.0, runtime_dense_ms = 0.0;
  auto ms_since = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  for (int scene = 0; scene < kScenes; ++scene) {
    ASSERT_TRUE(checker->SetEnvironment(Clutter(&rng, 14)).ok());
    for (int t = 0; t < kPerScene; ++t) {
      Vector6d qa;
      for (int tries = 0; tries < 200; ++tries) {  // a collision-free start, as plans have
        for (int j = 0; j < 6; ++j) qa[j] = kin.lower_rad()[j] + (kin.upper_rad()[j] - kin.lower_rad()[j]) * u(rng);
        if (!checker->InCollision(qa)) break;
      }
      // 1-3 pieces of up to 0.3 rad per joint, sampled every kSampleRad (a timed trajectory).
      std::vector<Vector6d> q{qa};
      const int pieces = 1 + t % 3;
      for (int p = 0; p < pieces; ++p) {
        Vector6d qb;
        for (int j = 0; j < 6; ++j) {
          qb[j] = std::clamp(q.back()[j] + 0.6 * (u(rng) - 0.5), kin.lower_rad()[j], kin.upper_rad()[j]);
        }
        const Vector6d from = q.back(), d = qb - from;
        const int steps = std::max(1, static_cast<int>(std::ceil(d.cwiseAbs().maxCoeff() / kSampleRad)));
        for (int i = 1; i <= steps; ++i) q.push_back(from + (static_cast<double>(i) / steps) * d);
      }
      ++n;
      const bool dense = DenseHit(checker.get(), q, kRefStepRad);
      PathReport rep;
      auto t0 = std::chrono::steady_clock::now();
      const Status s = bounded->CheckSampledPath(q, &rep);
      bounded_ms += ms_since(t0);
      ASSERT_TRUE(s.ok() || s.code() == StatusCode::kCollision) << s.ToString();
      bounded_configs += rep.num_configurations_checked;
      PathReport dense_rep;
      t0 = std::chrono::steady_clock::now();
      const bool runtime_dense_free = checker->CheckSampledPath(q, &dense_rep).ok();
      runtime_dense_ms += ms_since(t0);
      runtime_dense_configs += dense_rep.num_configurations_checked;
      dense_hits += dense ? 1 : 0;
      missed += dense && s.ok() ? 1 : 0;
      false_alarms += !dense && !s.ok() ? 1 : 0;
      if (!dense && !s.ok() && false_alarms <= 5) std::printf("flagged, dense-free: %s\n", s.ToString().c_str());
      runtime_dense_missed += dense && runtime_dense_free ? 1 : 0;
      if (!s.ok()) {
        ASSERT_GE(rep.segment_index, 0);
        ASSERT_LT(rep.segment_index, static_cast<int>(q.size()));
      }
    }
  }
  std::printf("bounded check: %d polylines, %d colliding (dense, %.3f rad), missed %d, flagged but dense-free %d; "
              "configurations %.1f per polyline, %.3f ms (the runtime's dense check: %.1f, %.3f ms, which missed %d)\n",
              n, dense_hits, kRefStepRad, missed, false_alarms, static_cast<double>(bounded_configs) / n,
              bounded_ms / n, static_cast<double>(runtime_dense_configs) / n, runtime_dense_ms / n,
              runtime_dense_missed);
  EXPECT_EQ(missed, 0);
  EXPECT_GT(dense_hits, n / 10);            // the scenes are cluttered enough to test anything
  EXPECT_LT(dense_hits, n - n / 5);         // ... and not so cluttered that everything collides
  EXPECT_LE(false_alarms, n / 50);          // conservative, but not uselessly so
}

TEST(BoundedPathChecker, CertifiesOpenSpaceWithFewChecks) {
  auto checker = MakeChecker();
  auto bounded = MakeBounded(checker.get());
  Vector6d a = Vector6d::Zero(), b = Vector6d::Zero();
  a[0] = -0.5;
  b[0] = 0.5;  // joint1 sweeps 1 rad at home posture, nothing around
  std::vector<Vector6d> q;
  for (int i = 0; i <= 250; ++i) q.push_back(a + (i / 250.0) * (b - a));
  PathReport bounded_rep, dense_rep;
  ASSERT_TRUE(bounded->CheckSampledPath(q, &bounded_rep).ok());
  ASSERT_TRUE(checker->CheckSampledPath(q, &dense_rep).ok());
  EXPECT_LT(bounded_rep.num_configurations_checked * 3, dense_rep.num_configurations_checked);
}

TEST(BoundedPathChecker, ReportsTheCollidingSample) {
  auto checker = MakeChecker();
  auto bounded = MakeBounded(checker.get());
  Vector6d a = Vector6d::Zero(), b = Vector6d::Zero();
  b[1] = 2.0;  // the upper arm swings down into the table
  std::vector<Vector6d> q;
  for (int i = 0; i <= 200; ++i) q.push_back(a + (i / 200.0) * (b - a));
  PathReport rep, dense;
  EXPECT_EQ(bounded->CheckSampledPath(q, &rep).code(), StatusCode::kCollision);
  EXPECT_EQ(checker->CheckSampledPath(q, &dense).code(), StatusCode::kCollision);
  EXPECT_FALSE(rep.collision_free);
  // Found no later than the dense check's sample (the bound stops at or before contact).
  EXPECT_LE(rep.segment_index, dense.segment_index);
  EXPECT_GE(rep.segment_index, dense.segment_index - 5);
}

TEST(BoundedPathChecker, BadInputIsAnErrorNotACrash) {
  auto checker = MakeChecker();
  auto bounded = MakeBounded(checker.get());
  EXPECT_EQ(bounded->CheckSampledPath({}).code(), StatusCode::kInvalidArgument);
  Vector6d bad = Vector6d::Zero();
  bad[3] = std::nan("");
  EXPECT_EQ(bounded->CheckSampledPath({Vector6d::Zero(), bad}).code(), StatusCode::kInvalidArgument);
  std::unique_ptr<BoundedPathChecker> out;
  BoundedPathChecker::Config c;
  c.min_clearance_m = 0.0;
  EXPECT_EQ(BoundedPathChecker::Create(checker.get(), c, &out).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(BoundedPathChecker::Create(nullptr, BoundedPathChecker::Config(), &out).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(bounded->CheckSampledPath({Vector6d::Zero()}).ok());  // one free configuration
}

}  // namespace
}  // namespace pathformer
