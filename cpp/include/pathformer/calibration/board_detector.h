// One view of the ChArUco board: marker detection, ChArUco corner interpolation (sub-pixel) and the
// board's pose in the camera frame from those corners (solvePnP, then Levenberg-Marquardt refine).
//
// A view is refused (errors as values, the message says why) when the image does not match the
// intrinsics' size or type, when too few corners are found, when they are collinear (the pose
// would be undetermined), or when the pose does not reproject the corners within
// max_reprojection_rms_px (wrong intrinsics, a bent board, motion blur).
#pragma once

#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pathformer/calibration/charuco_board.h"
#include "pathformer/common/status.h"

namespace pathformer {

struct DetectorConfig {
  int min_corners = 8;                    // of the board's (squares_x - 1) * (squares_y - 1)
  double max_reprojection_rms_px = 2.0;   // of the board pose alone (before hand-eye)
  int min_markers_per_corner = 2;         // OpenCV's interpolation needs >= 2 adjacent markers
};

struct BoardObservation {
  std::vector<int> corner_ids;            // board corner numbers (CharucoTarget::Corner)
  std::vector<cv::Point2d> pixels;        // detected sub-pixel positions, same order
  Eigen::Isometry3d T_camera_board = Eigen::Isometry3d::Identity();
  double reprojection_rms_px = 0.0;       // of T_camera_board over the corners
  int markers_found = 0;
};

// image: CV_8UC1 or CV_8UC3 (BGR) of exactly intrinsics.width x intrinsics.height.
// kNotFound when the board is not (or not enough of it is) in the image; kInvalidArgument for an
// image that does not fit the intrinsics; kNoSolution when the pose fails its checks.
Status DetectBoard(const cv::Mat& image, const CharucoTarget& target, const PinholeCamera& intrinsics,
                   const DetectorConfig& cfg, BoardObservation* out);

// Projects board corners through T_camera_board; returns the RMS pixel distance to the observed
// pixels (the quantity the pose and the hand-eye refinement minimise).
double ReprojectionRmsPx(const BoardObservation& obs, const CharucoTarget& target,
                         const PinholeCamera& intrinsics, const Eigen::Isometry3d& T_camera_board);

}  // namespace pathformer
