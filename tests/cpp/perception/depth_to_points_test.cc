#include "pathformer/perception/depth_to_points.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A float frame whose bytes start at `offset` inside `storage` (offset 1 = misaligned floats).
DepthFrame FloatFrame(int w, int h, const std::vector<float>& depth_m,
                      std::vector<std::uint8_t>* storage, std::size_t offset = 0) {
  storage->assign(offset + depth_m.size() * sizeof(float), 0);
  std::memcpy(storage->data() + offset, depth_m.data(), depth_m.size() * sizeof(float));
  DepthFrame f;
  f.intrinsics = {w, h, 100.0, 120.0, 1.5, 0.75};
  f.encoding = DepthEncoding::kFloat32Metres;
  f.data = storage->data() + offset;
  f.size_bytes = depth_m.size() * sizeof(float);
  f.T_base_camera.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  f.T_base_camera.translation() = Eigen::Vector3d(0.4, -0.2, 0.7);
  return f;
}

Eigen::Vector3f Expected(const DepthFrame& f, int u, int v, double d) {
  const auto& k = f.intrinsics;
  return Eigen::Vector3d((u - k.cx) * d / k.fx, (v - k.cy) * d / k.fy, d).cast<float>();
}

TEST(DepthToPointsTest, BackProjectsValidPixelsOnly) {
  // 4 x 3 image: row-major, pixel (u, v) at index v * 4 + u.
  const std::vector<float> depth = {0.5f, 1.0f, 0.0f, kNaN,    //
                                    1.5f, -1.0f, 0.05f, 3.0f,  //
                                    kInf, 2.0f, 0.1f, 1.25f};
  std::vector<std::uint8_t> storage;
  const DepthFrame frame = FloatFrame(4, 3, depth, &storage);
  DepthToPoints::Config config;
  config.min_range_m = 0.1;
  config.max_range_m = 2.0;
  config.free_rays_beyond_range = false;
  DepthToPoints d2p(config);
  ASSERT_TRUE(d2p.Process(frame).ok());
  const DepthPoints& out = d2p.points();
  // Valid: 0.5, 1.0, 1.5, 2.0 (max inclusive), 0.1 (min inclusive), 1.25.
  const std::vector<std::array<int, 2>> valid_uv = {{0, 0}, {1, 0}, {0, 1}, {1, 2}, {2, 2}, {3, 2}};
  ASSERT_EQ(out.points_camera.size(), valid_uv.size());
  ASSERT_EQ(out.points_base.size(), valid_uv.size());
  EXPECT_TRUE(out.free_ends_base.empty());
  EXPECT_EQ(out.num_sampled, 12);
  EXPECT_EQ(out.num_dropped, 6);
  for (std::size_t i = 0; i < valid_uv.size(); ++i) {
    const int u = valid_uv[i][0], v = valid_uv[i][1];
    const Eigen::Vector3f e = Expected(frame, u, v, depth[v * 4 + u]);
    EXPECT_TRUE(out.points_camera[i].isApprox(e, 1e-6f)) << u << "," << v;
    const Eigen::Vector3f e_base = (frame.T_base_camera * e.cast<double>()).cast<float>();
    EXPECT_LT((out.points_base[i] - e_base).norm(), 1e-6f);
  }
  EXPECT_TRUE(out.origin_base.isApprox(frame.T_base_camera.translation()));
}

TEST(DepthToPointsTest, FreeRaysEndAtMaxRange) {
  const std::vector<float> depth = {3.0f, kInf, 0.0f, kNaN, 1.0f, 0.05f};
  std::vector<std::uint8_t> storage;
  DepthFrame frame = FloatFrame(3, 2, depth, &storage);
  DepthToPoints::Config config;
  config.max_range_m = 2.0;
  config.free_rays_beyond_range = true;
  config.no_return_is_free = false;
  DepthToPoints d2p(config);
  ASSERT_TRUE(d2p.Process(frame).ok());
  ASSERT_EQ(d2p.points().free_ends_base.size(), 2u);  // 3.0 and +inf
  EXPECT_EQ(d2p.points().points_base.size(), 1u);
  EXPECT_EQ(d2p.points().num_dropped, 3);  // 0, NaN, 0.05 (< min range)
  const Eigen::Isometry3d T_camera_base = frame.T_base_camera.inverse();
  const Eigen::Vector3d end0 = T_camera_base * d2p.points().free_ends_base[0].cast<double>();
  EXPECT_TRUE(end0.isApprox(Expected(frame, 0, 0, 2.0).cast<double>(), 1e-5));

  config.no_return_is_free = true;
  DepthToPoints with_none(config);
  ASSERT_TRUE(with_none.Process(frame).ok());
  EXPECT_EQ(with_none.points().free_ends_base.size(), 4u);
  EXPECT_EQ(with_none.points().num_dropped, 1);
}

TEST(DepthToPointsTest, StrideSamplesEveryNthPixel) {
  const int w = 7, h = 5;
  std::vector<float> depth(w * h);
  for (int i = 0; i < w * h; ++i) depth[i] = 0.5f + 0.01f * i;
  std::vector<std::uint8_t> storage;
  const DepthFrame frame = FloatFrame(w, h, depth, &storage);
  DepthToPoints::Config config;
  config.stride = 3;
  DepthToPoints d2p(config);
  ASSERT_TRUE(d2p.Process(frame).ok());
  // Columns 0, 3, 6 and rows 0, 3.
  ASSERT_EQ(d2p.points().points_camera.size(), 6u);
  EXPECT_EQ(d2p.points().num_sampled, 6);
  EXPECT_TRUE(d2p.points().points_camera[4].isApprox(Expected(frame, 3, 3, depth[3 * w + 3]), 1e-6f));
}

TEST(DepthToPointsTest, Uint16AndMisalignedFloatAgree) {
  const int w = 5, h = 4;
  std::vector<float> depth_m(w * h);
  std::vector<std::uint16_t> depth_mm(w * h);
  for (int i = 0; i < w * h; ++i) {
    depth_mm[i] = static_cast<std::uint16_t>(i % 7 == 0 ? 0 : 300 + 37 * i);
    depth_m[i] = depth_mm[i] * 0.001f;
  }
  std::vector<std::uint8_t> fstorage;
  const DepthFrame ff = FloatFrame(w, h, depth_m, &fstorage, /*offset=*/1);
  DepthFrame fu = ff;
  std::vector<std::uint8_t> ustorage(1 + depth_mm.size() * 2);
  std::memcpy(ustorage.data() + 1, depth_mm.data(), depth_mm.size() * 2);
  fu.encoding = DepthEncoding::kUint16Millimetres;
  fu.data = ustorage.data() + 1;
  fu.size_bytes = depth_mm.size() * 2;
  DepthToPoints a, b;
  ASSERT_TRUE(a.Process(ff).ok());
  ASSERT_TRUE(b.Process(fu).ok());
  ASSERT_EQ(a.points().points_camera.size(), b.points().points_camera.size());
  ASSERT_GT(a.points().points_camera.size(), 10u);
  for (std::size_t i = 0; i < a.points().points_camera.size(); ++i) {
    EXPECT_LT((a.points().points_camera[i] - b.points().points_camera[i]).norm(), 1e-6f);
  }
}

TEST(DepthToPointsTest, VisitSeesWhatProcessStores) {
  const int w = 7, h = 5;
  std::vector<float> depth(w * h);
  for (int i = 0; i < w * h; ++i) {
    depth[i] = i % 5 == 0 ? 0.0f : (i % 7 == 0 ? 3.0f : 0.4f + 0.05f * i);  // 0, beyond range, returns
  }
  std::vector<std::uint8_t> storage;
  const DepthFrame frame = FloatFrame(w, h, depth, &storage);
  DepthToPoints stored, visited;
  ASSERT_TRUE(stored.Process(frame).ok());
  std::vector<Eigen::Vector3f> camera, base, free_ends;
  ASSERT_TRUE(visited
                  .Visit(
                      frame,
                      [&](const Eigen::Vector3f& p_camera, const Eigen::Vector3f& p_base) {
                        camera.push_back(p_camera);
                        base.push_back(p_base);
                      },
                      [&](const Eigen::Vector3f& p_base) { free_ends.push_back(p_base); })
                  .ok());
  EXPECT_GT(base.size(), 10u);
  EXPECT_FALSE(free_ends.empty());
  EXPECT_EQ(camera, stored.points().points_camera);
  EXPECT_EQ(base, stored.points().points_base);
  EXPECT_EQ(free_ends, stored.points().free_ends_base);
  EXPECT_TRUE(visited.points().points_base.empty());  // nothing stored
  EXPECT_EQ(visited.points().num_dropped, stored.points().num_dropped);
  EXPECT_EQ(visited.points().num_sampled, w * h);
  // A bad frame visits nothing.
  DepthFrame bad = frame;
  bad.intrinsics.fx = -1.0;
  int calls = 0;
  EXPECT_FALSE(visited.Visit(bad, [&](const auto&, const auto&) { ++calls; }, [&](const auto&) { ++calls; }).ok());
  EXPECT_EQ(calls, 0);
}

TEST(DepthToPointsTest, ErrorsLeaveNoStalePointsAndBuffersAreReused) {
  std::vector<float> depth(6 * 4, 1.0f);
  std::vector<std::uint8_t> storage;
  DepthFrame frame = FloatFrame(6, 4, depth, &storage);
  DepthToPoints d2p;
  ASSERT_TRUE(d2p.Process(frame).ok());
  const Eigen::Vector3f* first_data = d2p.points().points_base.data();
  ASSERT_TRUE(d2p.Process(frame).ok());
  EXPECT_EQ(d2p.points().points_base.data(), first_data);  // no reallocation between frames
  EXPECT_EQ(d2p.points().points_base.size(), 24u);

  DepthFrame bad = frame;
  bad.size_bytes -= 4;
  EXPECT_EQ(d2p.Process(bad).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(d2p.points().points_base.empty());
  bad = frame;
  bad.intrinsics.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(d2p.Process(bad).ok());

  DepthToPoints::Config config;
  config.stride = 0;
  EXPECT_FALSE(DepthToPoints(config).Process(frame).ok());
  config = {};
  config.max_range_m = config.min_range_m;
  EXPECT_FALSE(DepthToPoints::ValidateConfig(config).ok());
}

}  // namespace
}  // namespace pathformer
