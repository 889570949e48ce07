#include "pathformer/calibration/view_set.h"

#include <string>

#include <gtest/gtest.h>

namespace pathformer {
namespace {

const char* kGood = R"(setup: eye_in_hand
camera_serial: "844212070123"
intrinsics: {width: 1280, height: 720, fx: 834.1, fy: 834.1, cx: 639.5, cy: 359.5}
board: {squares_x: 7, squares_y: 5, square_m: 0.04, marker_m: 0.03, dictionary: DICT_5X5_100}
views:
  - image: a.png
    joints_rad: [0, 0.1, 0.2, 0.3, 0.4, 0.5]
    utime: 1700000000000000
  - image: /abs/b.png
    T_base_flange: {translation_m: [0.1, 0.2, 0.3], rotation_xyzw: [0, 0, 0, 1]}
)";

TEST(ViewSetTest, ParsesAndResolvesPaths) {
  ViewSet set;
  const Status s = ParseViewSet(kGood, "/data/run1", &set);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(set.setup, HandEyeSetup::kEyeInHand);
  EXPECT_EQ(set.camera_serial, "844212070123");
  EXPECT_EQ(set.intrinsics.width, 1280);
  EXPECT_DOUBLE_EQ(set.intrinsics.cy, 359.5);
  ASSERT_EQ(set.views.size(), 2u);
  EXPECT_EQ(set.views[0].image_path, "/data/run1/a.png");
  EXPECT_EQ(set.views[1].image_path, "/abs/b.png");
  EXPECT_TRUE(set.views[0].has_joints);
  EXPECT_FALSE(set.views[0].has_pose);
  EXPECT_EQ(set.views[0].utime, 1700000000000000);
  EXPECT_TRUE(set.views[1].has_pose);
  EXPECT_DOUBLE_EQ(set.views[1].T_base_flange.translation().z(), 0.3);
}

TEST(ViewSetTest, RoundTrip) {
  ViewSet set, back;
  ASSERT_TRUE(ParseViewSet(kGood, "", &set).ok());
  set.views[1].T_base_flange.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Status s = ParseViewSet(ViewSetToYaml(set), "", &back);
  ASSERT_TRUE(s.ok()) << s.ToString() << "\n" << ViewSetToYaml(set);
  ASSERT_EQ(back.views.size(), 2u);
  EXPECT_EQ(back.views[0].joints_rad, set.views[0].joints_rad);
  EXPECT_LT((back.views[1].T_base_flange.matrix() - set.views[1].T_base_flange.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(back.board.dictionary, "DICT_5X5_100");
  EXPECT_EQ(back.camera_serial, set.camera_serial);
}

TEST(ViewSetTest, ErrorsNameTheKey) {
  const std::string good = kGood;
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  struct Case {
    std::string yaml, expect;
  } cases[] = {
      {replaced("setup: eye_in_hand", "setup: eye_on_hand"), "eye_to_hand or eye_in_hand"},
      {replaced("camera_serial: \"844212070123\"", "camera_serial: \"\""), "camera_serial"},
      {replaced("fx: 834.1, ", ""), "intrinsics.fx"},
      {replaced("fx: 834.1", "fx: .nan"), "intrinsics.fx is not finite"},
      {replaced("fx: 834.1", "fx: -3"), "fx and fy must be finite and > 0"},
      {replaced("cx: 639.5", "cx: 5000"), "principal point"},
      {replaced("dictionary: DICT_5X5_100", "dictionary: [1]"), "board.dictionary"},
      {replaced("joints_rad: [0, 0.1, 0.2, 0.3, 0.4, 0.5]", "joints_rad: [0, .nan, 0.2, 0.3, 0.4, 0.5]"),
       "views[0].joints_rad[1] is not finite"},
      {replaced("joints_rad: [0, 0.1, 0.2, 0.3, 0.4, 0.5]", "joints_rad: [0, 0.1]"), "list of 6 numbers"},
      {replaced("translation_m: [0.1, 0.2, 0.3]", "translation_m: [0.1, .inf, 0.3]"),
       "views[1].T_base_flange.translation_m[1] is not finite"},
      {replaced("rotation_xyzw: [0, 0, 0, 1]", "rotation_xyzw: [0, 0, 0, 3]"), "unit quaternion"},
      {replaced("    joints_rad: [0, 0.1, 0.2, 0.3, 0.4, 0.5]\n", ""), "views[0] needs joints_rad or T_base_flange"},
      {replaced("  - image: a.png", "  - image: \"\""), "views[0].image"},
      {"views: [unclosed", "YAML"},
      {"- 1\n- 2\n", "mapping"},
  };
  for (const Case& c : cases) {
    ViewSet set;
    const Status s = ParseViewSet(c.yaml, "", &set);
    EXPECT_FALSE(s.ok()) << c.expect;
    EXPECT_NE(s.message().find(c.expect), std::string::npos) << "want '" << c.expect << "' in: " << s.message();
  }
}

TEST(ViewSetTest, MissingFileIsNotFound) {
  ViewSet set;
  EXPECT_EQ(LoadViewSet("/nonexistent/views.yaml", &set).code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace pathformer
