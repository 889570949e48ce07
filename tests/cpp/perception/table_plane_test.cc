#include "pathformer/perception/table_plane.h"

#include <random>

#include <gtest/gtest.h>

#include "pathformer/perception/rendered_frames.h"

namespace pathformer {
namespace {

std::vector<Eigen::Vector3f> NoisyPlane(int n, double z0, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.4f, 0.4f);
  std::normal_distribution<float> g(0.0f, static_cast<float>(sigma));
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), static_cast<float>(z0) + g(rng));
  return p;
}

TEST(TablePlane, FitsANoisyTableUnderObjectsAndReportsTheResidual) {
  std::vector<Eigen::Vector3f> p = NoisyPlane(6000, 0.004, 0.001, 1);
  // 30 % of the points on box tops and sides above the table.
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(0.0f, 0.1f);
  for (int i = 0; i < 2600; ++i) p.emplace_back(0.1f + u(rng), -0.2f + u(rng), 0.02f + 2.0f * u(rng));
  TablePlaneFitter fitter;
  TablePlane plane;
  ASSERT_TRUE(fitter.Fit(p, &plane).ok());
  EXPECT_NEAR(plane.offset_m, -0.004, 5e-4);
  EXPECT_GT(plane.normal_base.z(), 0.9999);
  EXPECT_NEAR(plane.rms_residual_m, 0.001, 4e-4);
  EXPECT_LT(plane.tilt_deg, 0.5);
  EXPECT_NEAR(plane.HeightOf(Eigen::Vector3f(0.f, 0.f, 0.054f)), 0.05, 1e-3);
}

TEST(TablePlane, RejectsASteepPlaneAndTooFewPoints) {
  // All points on a wall (x = 0.3): no horizontal plane.
  std::vector<Eigen::Vector3f> wall;
  for (int i = 0; i < 3000; ++i) wall.emplace_back(0.3f, -0.4f + 0.8f * (i % 60) / 60.f, 0.01f * (i / 60));
  TablePlaneFitter fitter;
  TablePlane plane;
  Status s = fitter.Fit(wall, &plane);
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
  std::vector<Eigen::Vector3f> few = NoisyPlane(10, 0.0, 0.001, 3);
  EXPECT_EQ(fitter.Fit(few, &plane).code(), StatusCode::kNotFound);
  std::vector<Eigen::Vector3f> nan(500, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_EQ(fitter.Fit(nan, &plane).code(), StatusCode::kNotFound);
  TablePlaneFitter::Config bad;
  bad.max_tilt_deg = 95.0;
  EXPECT_FALSE(TablePlaneFitter::ValidateConfig(bad).ok());
}

TEST(TablePlane, IsDeterministicPerSeed) {
  const std::vector<Eigen::Vector3f> p = NoisyPlane(3000, 0.0, 0.002, 5);
  TablePlane a, b;
  TablePlaneFitter f1, f2;
  ASSERT_TRUE(f1.Fit(p, &a).ok());
  ASSERT_TRUE(f2.Fit(p, &b).ok());
  EXPECT_EQ(a.offset_m, b.offset_m);
  EXPECT_EQ(a.num_inliers, b.num_inliers);
}

TEST(TablePlane, FindsTheTwinTableInRenderedFrames) {
  std::vector<RenderedFrame> frames;
  ASSERT_TRUE(LoadRenderedFrames(PATHFORMER_TEST_DATA "/perception", &frames).ok());
  ASSERT_FALSE(frames.empty());
  for (const RenderedFrame& f : frames) {
    std::vector<Eigen::Vector3f> pts;
    for (int v = 0; v < f.height; ++v) {
      for (int u = 0; u < f.width; ++u) {
        const float z = f.depth_m[v * f.width + u];
        if (z <= 0) continue;
        const Eigen::Vector3d pc((u - f.cx) / f.fx * z, (v - f.cy) / f.fy * z, z);
        pts.push_back((f.T_base_camera * pc).cast<float>());
      }
    }
    TablePlaneFitter fitter;
    TablePlane plane;
    ASSERT_TRUE(fitter.Fit(pts, &plane).ok()) << f.level;
    EXPECT_NEAR(plane.offset_m, 0.0, 0.002) << "the twin's table top is z = 0";
    EXPECT_LT(plane.tilt_deg, 0.3);
    EXPECT_LT(plane.rms_residual_m, 0.003) << "depth noise at about 1 m plus mm quantisation";
  }
}

}  // namespace
}  // namespace pathformer
