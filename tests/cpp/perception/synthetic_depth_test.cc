#include "pathformer/perception/synthetic_depth.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

TEST(SyntheticDepthTest, LookAtIsAnOpticalFrame) {
  const Eigen::Isometry3d T = LookAt({1.0, 0.0, 0.0}, {0.0, 0.0, 0.0});
  EXPECT_TRUE(T.linear().col(2).isApprox(Eigen::Vector3d(-1, 0, 0)));  // looking along -x
  EXPECT_TRUE(T.linear().col(1).isApprox(Eigen::Vector3d(0, 0, -1)));  // image down = -z
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
}

TEST(SyntheticDepthTest, TableAndBoxDepths) {
  // Camera 1 m above the table looking straight down (the target is offset so that the view
  // direction is not exactly vertical).
  const Eigen::Isometry3d T = LookAt({0.0, 0.0, 1.0}, {1e-9, 0.0, 0.0});
  const PinholeIntrinsics k = MakeIntrinsics(101, 81, 1.0);
  SyntheticScene scene;
  EXPECT_NEAR(RenderPixelDepth(scene, k, T, k.cx, k.cy), 1.0, 1e-9);
  scene.boxes.push_back({{-0.05, -0.05, 0.0}, {0.05, 0.05, 0.3}});
  EXPECT_NEAR(RenderPixelDepth(scene, k, T, k.cx, k.cy), 0.7, 1e-9);
  // Off the table: nothing.
  scene.table_max_xy_m = {0.01, 0.01};
  scene.table_min_xy_m = {-0.01, -0.01};
  EXPECT_TRUE(std::isinf(RenderPixelDepth(scene, k, T, 0.0, 0.0)));

  std::vector<std::uint8_t> buffer;
  DepthFrame frame;
  ASSERT_TRUE(RenderDepth(scene, k, T, DepthEncoding::kUint16Millimetres, &buffer, &frame).ok());
  ASSERT_EQ(frame.size_bytes, 101u * 81u * 2u);
  std::uint16_t centre_mm = 0, corner_mm = 1;
  std::memcpy(&centre_mm, frame.data + (40 * 101 + 50) * 2, 2);
  std::memcpy(&corner_mm, frame.data, 2);
  EXPECT_EQ(centre_mm, 700);
  EXPECT_EQ(corner_mm, 0);  // no return
}

}  // namespace
}  // namespace pathformer
