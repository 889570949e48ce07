// Bad input to a calibration run: each is a readable error naming the view, never a crash.
// (The accuracy of a whole run is the twin test's: tests/calibration/twin_calibration.sh.)
#include "pathformer/calibration/calibration_run.h"

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>

#include "synthetic_view.h"

namespace pathformer {
namespace {

std::string TempDir() {
  const std::string d = "/tmp/pathformer_calibration_run_test_" + std::to_string(::getpid());
  (void)std::system(("mkdir -p " + d).c_str());
  return d;
}

class CalibrationRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir();
    CharucoTarget target;
    ASSERT_TRUE(CharucoTarget::Create(BoardConfig(), &target).ok());
    cv::Mat board;
    ASSERT_TRUE(target.Draw(60, 30, &board).ok());
    PinholeCamera k;
    k.width = 1280;
    k.height = 720;
    k.fx = k.fy = 800.0;
    k.cx = 639.5;
    k.cy = 359.5;
    const cv::Mat warped = testing_views::Render(target, board, k, testing_views::FacingPose(target, 0.6, 0.3, 0.1));
    ASSERT_TRUE(cv::imwrite(dir_ + "/good.png", warped));
    ASSERT_TRUE(cv::imwrite(dir_ + "/blank.png", cv::Mat(720, 1280, CV_8UC1, cv::Scalar(200))));
    ASSERT_TRUE(cv::imwrite(dir_ + "/small.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(200))));
    std::ofstream(dir_ + "/garbage.png") << "this is not a PNG";
    ASSERT_TRUE(RobotModel::Load(PATHFORMER_DEFAULT_URDF, "link6", &robot_).ok());
  }
  void TearDown() override { (void)std::system(("rm -rf " + dir_).c_str()); }

  // A views set of n copies of `image` with joint states (the poses do not matter for input errors).
  ViewSet Views(const std::string& image, int n = 12) const {
    ViewSet set;
    set.camera_serial = "cam-1";
    set.intrinsics.width = 1280;
    set.intrinsics.height = 720;
    set.intrinsics.fx = set.intrinsics.fy = 800.0;
    set.intrinsics.cx = 639.5;
    set.intrinsics.cy = 359.5;
    for (int i = 0; i < n; ++i) {
      CalibrationView v;
      v.image = image;
      v.image_path = dir_ + "/" + image;
      v.has_joints = true;
      v.joints_rad = {0.1 * i, 0.2, 0.3, 0.0, 0.4, 0.0};
      set.views.push_back(v);
    }
    return set;
  }
  Status Run(const ViewSet& set, CalibrationReport* rep, bool skip = false) const {
    CalibrationRunConfig cfg;
    cfg.skip_unusable = skip;
    return RunCalibration(set, &robot_, cfg, rep);
  }

  std::string dir_;
  RobotModel robot_;
};

TEST_F(CalibrationRunTest, MissingImageIsNamed) {
  ViewSet set = Views("good.png");
  set.views[3].image = "nope.png";
  set.views[3].image_path = dir_ + "/nope.png";
  CalibrationReport rep;
  const Status s = Run(set, &rep);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("view 3 (nope.png): cannot open the image"), std::string::npos) << s.message();
}

TEST_F(CalibrationRunTest, BoardNotVisibleIsNamedOrSkipped) {
  ViewSet set = Views("good.png");
  set.views[5].image = "blank.png";
  set.views[5].image_path = dir_ + "/blank.png";
  CalibrationReport rep;
  Status s = Run(set, &rep);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("view 5 (blank.png): the board is not visible"), std::string::npos) << s.message();
  // Skipped: the other 11 views are identical, so the solve refuses them as too similar.
  s = Run(set, &rep, true);
  ASSERT_EQ(rep.skipped.size(), 1u);
  EXPECT_EQ(rep.used_views.size(), 11u);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
  EXPECT_NE(s.message().find("too similar"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("skipped: view 5"), std::string::npos) << s.message();
}

TEST_F(CalibrationRunTest, WrongSizeAndUnreadableImagesAreErrorsEvenWhenSkipping) {
  for (const char* name : {"small.png", "garbage.png"}) {
    ViewSet set = Views("good.png");
    set.views[0].image = name;
    set.views[0].image_path = dir_ + "/" + name;
    CalibrationReport rep;
    const Status s = Run(set, &rep, true);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << name << ": " << s.ToString();
    EXPECT_NE(s.message().find(std::string("view 0 (") + name + ")"), std::string::npos) << s.message();
  }
}

TEST_F(CalibrationRunTest, NonFiniteOrOutOfLimitJointsAreRefused) {
  ViewSet set = Views("good.png");
  set.views[2].joints_rad[1] = std::nan("");
  CalibrationReport rep;
  Status s = Run(set, &rep);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("view 2 (good.png): joints_rad[1] is not finite"), std::string::npos) << s.message();
  set = Views("good.png");
  set.views[1].joints_rad[2] = 100.0;
  s = Run(set, &rep);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("outside the URDF limits of joint3"), std::string::npos) << s.message();
  // Joint states without a robot model.
  CalibrationRunConfig cfg;
  s = RunCalibration(Views("good.png"), nullptr, cfg, &rep);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition) << s.ToString();
}

TEST_F(CalibrationRunTest, FlangePoseFollowsTheUrdf) {
  CalibrationView v;
  v.has_joints = true;
  v.joints_rad = {0.3, 0.2, 0.5, -0.1, 0.4, 1.0};
  Eigen::Isometry3d T, T_fk;
  ASSERT_TRUE(ViewFlangePose(v, &robot_, 0.0, &T).ok());
  RobotModel::JointVector q;
  for (int j = 0; j < 6; ++j) q(j) = v.joints_rad[j];
  ASSERT_TRUE(robot_.Forward(q, &T_fk).ok());
  EXPECT_LT((T.matrix() - T_fk.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(robot_.tip_link(), "link6");
}

}  // namespace
}  // namespace pathformer
