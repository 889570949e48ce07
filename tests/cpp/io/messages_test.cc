#include "pathformer/io/messages.h"

#include <gtest/gtest.h>

#include <limits>

namespace pathformer {
namespace {

TEST(Messages, DefaultsOfOutgoingMessagesAreValid) {
  EXPECT_TRUE(Validate(JointState{}).ok());
  EXPECT_TRUE(Validate(JointCommand{}).ok());
  EXPECT_TRUE(Validate(DaemonStatus{}).ok());
  EXPECT_TRUE(Validate(EStop{}).ok());
  EXPECT_TRUE(Validate(Detections{}).ok());
  EXPECT_TRUE(Validate(Plan{}).ok());
  EXPECT_FALSE(Validate(TaskRequest{}).ok()) << "request_id 0 and an empty instruction are not a request";
  EXPECT_FALSE(Validate(DepthFrame{}).ok()) << "an empty frame is not a frame";
}

TEST(Messages, JointStateBoundsAndFiniteness) {
  JointState s;
  s.position_rad[3] = std::numeric_limits<double>::quiet_NaN();
  Status st = Validate(s);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("position_rad[3]"), std::string::npos);
  s.position_rad[3] = 6.28;  // a full turn is allowed on joints 1, 4, 6
  EXPECT_TRUE(Validate(s).ok());
  MessageLimits tight;
  tight.max_abs_position_rad = 3.0;
  EXPECT_FALSE(Validate(s, tight).ok());
  s.gripper_width_m = 0.5;
  EXPECT_FALSE(Validate(s).ok());
  s.gripper_width_m = 0.0;
  s.utime = -1;
  EXPECT_FALSE(Validate(s).ok());
}

// Found by fuzzing the codecs: LCM writes a string up to its first NUL but reads the declared
// length, so a string with a NUL inside decoded, then failed to re-encode to the same message.
TEST(Messages, StringsWithANulByteAreRefused) {
  EStop e;
  e.source = std::string("op\0erator", 9);
  Status st = Validate(e);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("NUL"), std::string::npos);
  JointState js;
  js.holding_label = std::string("cup\0", 4);
  EXPECT_FALSE(Validate(js).ok());
  js.holding_label = "cup";
  EXPECT_TRUE(Validate(js).ok());
}

TEST(Messages, DepthFrameSizesIntrinsicsAndPose) {
  DepthFrame f;
  f.width = 4;
  f.height = 2;
  f.intrinsics = {100, 100, 2, 1};
  f.depth_m.assign(8, 1.0f);
  EXPECT_TRUE(Validate(f).ok());
  f.depth_m.pop_back();
  EXPECT_FALSE(Validate(f).ok());
  f.depth_m.push_back(1.0f);
  f.T_base_camera.linear() *= 2.0;  // not a rotation
  EXPECT_FALSE(Validate(f).ok());
  f.T_base_camera.setIdentity();
  f.intrinsics.fx = -1;
  EXPECT_FALSE(Validate(f).ok());
  f.intrinsics.fx = 100;
  f.width = 1281;
  f.height = 720;
  f.depth_m.assign(1281 * 720, 1.0f);
  EXPECT_FALSE(Validate(f).ok()) << "over the 1280x720 frame cap";
}

TEST(Messages, PlanNeedsNeighbouringCellsAndOnePhasePerCell) {
  Plan p;
  p.cells = {{0, 10, 3}, {0, 10, 4}, {0, 10, 4}, {1, 10, 4}};
  p.phases = {"a", "a", "b", "b"};
  EXPECT_TRUE(Validate(p).ok());
  p.cells.push_back({2, 11, 4});
  p.phases.push_back("b");
  EXPECT_FALSE(Validate(p).ok());
  p.cells.back() = {2, 10, 4};
  EXPECT_TRUE(Validate(p).ok());
  p.phases.pop_back();
  EXPECT_FALSE(Validate(p).ok());
}

}  // namespace
}  // namespace pathformer
