#include "pathformer/calibration/board_detector.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "synthetic_view.h"

namespace pathformer {
namespace {

constexpr int kPx = 60, kMargin = 30;

PinholeCamera Intrinsics(int w, int h) {
  PinholeCamera k;
  k.width = w;
  k.height = h;
  k.fx = k.fy = 800.0;
  k.cx = (w - 1) / 2.0;
  k.cy = (h - 1) / 2.0;
  return k;
}

class BoardDetectorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(CharucoTarget::Create(BoardConfig(), &target_).ok());
    ASSERT_TRUE(target_.Draw(kPx, kMargin, &board_).ok());
  }
  // The drawn board seen through the pinhole camera at a known pose.
  cv::Mat Warped(double tilt) const { return testing_views::Render(target_, board_, Intrinsics(1280, 720), Truth(tilt)); }
  Eigen::Isometry3d Truth(double tilt) const { return testing_views::FacingPose(target_, 0.6, tilt, -0.5 * tilt); }
  CharucoTarget target_;
  cv::Mat board_;
};

TEST_F(BoardDetectorTest, DrawsTheRequestedSize) {
  EXPECT_EQ(board_.cols, 7 * kPx + 2 * kMargin);
  EXPECT_EQ(board_.rows, 5 * kPx + 2 * kMargin);
  EXPECT_EQ(board_.type(), CV_8UC1);
  EXPECT_EQ(target_.num_corners(), 24);
  EXPECT_NEAR((target_.Corner(1) - target_.Corner(0)).norm(), 0.04, 1e-6);
}

TEST_F(BoardDetectorTest, FindsEveryCornerAndThePose) {
  for (double tilt : {0.0, 0.5}) {
    BoardObservation obs;
    const Status s = DetectBoard(Warped(tilt), target_, Intrinsics(1280, 720), DetectorConfig(), &obs);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(obs.corner_ids.size(), 24u);
    EXPECT_EQ(obs.markers_found, 17);
    EXPECT_LT(obs.reprojection_rms_px, 0.5);
    const Eigen::Isometry3d T = Truth(tilt);
    EXPECT_LT((obs.T_camera_board.translation() - T.translation()).norm(), 0.003) << tilt;
    EXPECT_LT(Eigen::AngleAxisd(obs.T_camera_board.linear().transpose() * T.linear()).angle() * 180 / M_PI, 0.5);
  }
}

TEST_F(BoardDetectorTest, ColourImagesWorkToo) {
  cv::Mat bgr;
  cv::cvtColor(Warped(0.0), bgr, cv::COLOR_GRAY2BGR);
  BoardObservation obs;
  EXPECT_TRUE(DetectBoard(bgr, target_, Intrinsics(1280, 720), DetectorConfig(), &obs).ok());
}

TEST_F(BoardDetectorTest, RefusesAnImageOfTheWrongSize) {
  BoardObservation obs;
  const Status s = DetectBoard(Warped(0.0), target_, Intrinsics(640, 480), DetectorConfig(), &obs);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("1280x720 but the intrinsics are for 640x480"), std::string::npos) << s.message();
}

TEST_F(BoardDetectorTest, ReportsABoardThatIsNotVisible) {
  BoardObservation obs;
  const cv::Mat blank(720, 1280, CV_8UC1, cv::Scalar(200));
  Status s = DetectBoard(blank, target_, Intrinsics(1280, 720), DetectorConfig(), &obs);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("not visible"), std::string::npos) << s.message();
  // Only a corner of the board in view: too few corners.
  cv::Mat part = Warped(0.0);
  part(cv::Rect(560, 0, 720, 720)).setTo(cv::Scalar(128));
  part(cv::Rect(0, 330, 1280, 390)).setTo(cv::Scalar(128));
  s = DetectBoard(part, target_, Intrinsics(1280, 720), DetectorConfig(), &obs);
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.ToString();
}

TEST_F(BoardDetectorTest, RefusesBadImagesAndIntrinsics) {
  BoardObservation obs;
  EXPECT_EQ(DetectBoard(cv::Mat(), target_, Intrinsics(1280, 720), DetectorConfig(), &obs).code(),
            StatusCode::kInvalidArgument);
  const cv::Mat f32(720, 1280, CV_32FC1, cv::Scalar(0.5));
  EXPECT_EQ(DetectBoard(f32, target_, Intrinsics(1280, 720), DetectorConfig(), &obs).code(),
            StatusCode::kInvalidArgument);
  PinholeCamera k = Intrinsics(1280, 720);
  k.fx = std::nan("");
  EXPECT_EQ(DetectBoard(Warped(0.0), target_, k, DetectorConfig(), &obs).code(), StatusCode::kInvalidArgument);
}

TEST(CharucoTargetTest, RefusesBadBoards) {
  CharucoTarget t;
  BoardConfig b;
  b.marker_m = 0.05;
  EXPECT_EQ(CharucoTarget::Create(b, &t).code(), StatusCode::kInvalidArgument);
  b = BoardConfig();
  b.dictionary = "DICT_9X9_1";
  const Status s = CharucoTarget::Create(b, &t);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("DICT_9X9_1"), std::string::npos);
  b = BoardConfig();
  b.squares_x = 15;
  b.squares_y = 15;
  b.dictionary = "DICT_4X4_50";  // 112 markers do not fit
  EXPECT_EQ(CharucoTarget::Create(b, &t).code(), StatusCode::kInvalidArgument);
  b = BoardConfig();
  b.squares_y = 2;
  EXPECT_EQ(CharucoTarget::Create(b, &t).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace pathformer
