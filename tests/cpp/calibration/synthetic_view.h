// A drawn ChArUco board seen by a pinhole camera at a known pose: the board image warped by the
// homography K [r1 r2 t] A^-1, where A maps board metres to drawn-image pixels. A is measured, not
// assumed: the corners OpenCV finds in the flat drawn image are fitted to CharucoTarget::Corner.
#pragma once

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "pathformer/calibration/charuco_board.h"

namespace pathformer::testing_views {

// 2x3 affine: drawn-image pixel = A * (x_m, y_m, 1).
inline cv::Mat BoardToDrawnPixels(const CharucoTarget& target, const cv::Mat& drawn) {
  std::vector<std::vector<cv::Point2f>> mc;
  std::vector<int> mid;
  cv::aruco::detectMarkers(drawn, target.dictionary(), mc, mid);
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(mc, mid, drawn, target.board(), corners, ids);
  std::vector<cv::Point2f> metres;
  for (int id : ids) {
    const Eigen::Vector3d p = target.Corner(id);
    metres.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return cv::estimateAffine2D(metres, corners);
}

// The camera image (size w x h, grey 128 around the board) of the drawn board at T_camera_board.
inline cv::Mat Render(const CharucoTarget& target, const cv::Mat& drawn, const PinholeCamera& k,
                      const Eigen::Isometry3d& T_camera_board) {
  cv::Mat A = cv::Mat::eye(3, 3, CV_64F);
  BoardToDrawnPixels(target, drawn).copyTo(A(cv::Rect(0, 0, 3, 2)));
  cv::Mat P(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    P.at<double>(r, 0) = T_camera_board.linear()(r, 0);
    P.at<double>(r, 1) = T_camera_board.linear()(r, 1);
    P.at<double>(r, 2) = T_camera_board.translation()(r);
  }
  const cv::Mat H = k.CameraMatrix() * P * A.inv();
  cv::Mat out;
  cv::warpPerspective(drawn, out, H, cv::Size(k.width, k.height), cv::INTER_AREA, cv::BORDER_CONSTANT,
                      cv::Scalar(128));
  return out;
}

// Looking at the board centre from `distance_m`, tilted by (tilt_x, tilt_y) rad.
inline Eigen::Isometry3d FacingPose(const CharucoTarget& target, double distance_m, double tilt_x, double tilt_y) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  const Eigen::Vector3d centre(target.width_m() / 2, target.height_m() / 2, 0.0);
  T.translation() = Eigen::Vector3d(0.0, 0.0, distance_m) - T.linear() * centre;
  return T;
}

}  // namespace pathformer::testing_views
