#include "pathformer/perception/depth_frame.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

struct FrameFixture {
  std::vector<std::uint8_t> buffer;
  DepthFrame frame;
  explicit FrameFixture(int w = 64, int h = 48,
                        DepthEncoding enc = DepthEncoding::kUint16Millimetres) {
    frame.intrinsics = {w, h, 50.0, 50.0, w / 2.0, h / 2.0};
    frame.encoding = enc;
    buffer.assign(static_cast<std::size_t>(w) * h * DepthBytesPerPixel(enc), 0);
    frame.data = buffer.data();
    frame.size_bytes = buffer.size();
  }
};

TEST(DepthFrameTest, ValidFramePasses) {
  FrameFixture f;
  EXPECT_TRUE(ValidateDepthFrame(f.frame).ok());
  FrameFixture g(16, 8, DepthEncoding::kFloat32Metres);
  EXPECT_TRUE(ValidateDepthFrame(g.frame).ok());
  EXPECT_EQ(DepthBytesPerPixel(DepthEncoding::kFloat32Metres), 4u);
}

TEST(DepthFrameTest, WrongBufferSizeIsAnError) {
  FrameFixture f;
  f.frame.size_bytes -= 1;
  Status s = ValidateDepthFrame(f.frame);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("bytes"), std::string::npos) << s.message();
  // A float buffer declared as uint16 is twice too large.
  FrameFixture g(64, 48, DepthEncoding::kFloat32Metres);
  g.frame.encoding = DepthEncoding::kUint16Millimetres;
  EXPECT_FALSE(ValidateDepthFrame(g.frame).ok());
  f.frame.data = nullptr;
  f.frame.size_bytes = f.buffer.size();
  EXPECT_FALSE(ValidateDepthFrame(f.frame).ok());
}

TEST(DepthFrameTest, BadIntrinsicsAreErrors) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, 0.0, -10.0}) {
    FrameFixture f;
    f.frame.intrinsics.fx = bad;
    EXPECT_FALSE(ValidateDepthFrame(f.frame).ok()) << bad;
    FrameFixture g;
    g.frame.intrinsics.fy = bad;
    EXPECT_FALSE(ValidateDepthFrame(g.frame).ok()) << bad;
  }
  FrameFixture f;
  f.frame.intrinsics.cx = nan;
  EXPECT_FALSE(ValidateDepthFrame(f.frame).ok());
}

TEST(DepthFrameTest, BadDimensionsAreErrors) {
  FrameFixture f;
  f.frame.intrinsics.width = 0;
  f.frame.size_bytes = 0;
  EXPECT_FALSE(ValidateDepthFrame(f.frame).ok());
  FrameFixture g;
  g.frame.intrinsics.height = -3;
  EXPECT_FALSE(ValidateDepthFrame(g.frame).ok());
  // Oversized: checked before the (would-be huge) buffer size.
  FrameFixture h;
  h.frame.intrinsics.width = DepthFrame::kMaxDimension + 1;
  EXPECT_EQ(ValidateDepthFrame(h.frame).code(), StatusCode::kInvalidArgument);
}

TEST(DepthFrameTest, BadPoseIsAnError) {
  FrameFixture f;
  f.frame.T_base_camera.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ValidateDepthFrame(f.frame).ok());
  FrameFixture g;
  g.frame.T_base_camera.linear() *= 2.0;  // not a rotation
  EXPECT_FALSE(ValidateDepthFrame(g.frame).ok());
  FrameFixture h;
  h.frame.T_base_camera.linear() = Eigen::Vector3d(1, 1, -1).asDiagonal();  // a reflection
  EXPECT_FALSE(ValidateDepthFrame(h.frame).ok());
}

}  // namespace
}  // namespace pathformer
