#include "pathformer/calibration/board_detector.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace pathformer {
namespace {

constexpr int kPx = 60, kMargin = 30;

CameraIntrinsics Intrinsics(int w, int h) {
  CameraIntrinsics k;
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
  // The drawn board seen in perspective: its corners moved by a homography into a 1280x720 frame.
  cv::Mat Warped(double skew) const {
    const std::vector<cv::Point2f> src = {{0, 0}, {float(board_.cols), 0}, {float(board_.cols), float(board_.rows)},
                                          {0, float(board_.rows)}};
    const std::vector<cv::Point2f> dst = {{300.0f + float(skew), 150}, {950, 180}, {900, 560}, {340, 600.0f - float(skew)}};
    cv::Mat out;
    cv::warpPerspective(board_, out, cv::getPerspectiveTransform(src, dst), cv::Size(1280, 720), cv::INTER_LINEAR,
                        cv::BORDER_CONSTANT, cv::Scalar(128));
    return out;
  }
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

TEST_F(BoardDetectorTest, FindsEveryCornerOfAWarpedBoard) {
  for (double skew : {0.0, 40.0}) {
    BoardObservation obs;
    const Status s = DetectBoard(Warped(skew), target_, Intrinsics(1280, 720), DetectorConfig(), &obs);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(obs.corner_ids.size(), 24u);
    EXPECT_EQ(obs.markers_found, 17);
    EXPECT_LT(obs.reprojection_rms_px, 0.5);
    EXPECT_GT(obs.T_camera_board.translation().z(), 0.0);
    // The board normal (z) points away from the camera: it faces it.
    EXPECT_GT(obs.T_camera_board.linear().col(2).z(), 0.5);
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
  part(cv::Rect(420, 0, 860, 720)).setTo(cv::Scalar(128));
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
  CameraIntrinsics k = Intrinsics(1280, 720);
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
