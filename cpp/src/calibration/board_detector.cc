#include "pathformer/calibration/board_detector.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace pathformer {
namespace {

Eigen::Isometry3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = tvec.at<double>(r);
  }
  return T;
}

void ToRvecTvec(const Eigen::Isometry3d& T, cv::Mat* rvec, cv::Mat* tvec) {
  cv::Mat R(3, 3, CV_64F);
  *tvec = cv::Mat(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T.linear()(r, c);
    tvec->at<double>(r) = T.translation()(r);
  }
  cv::Rodrigues(R, *rvec);
}

}  // namespace

double ReprojectionRmsPx(const BoardObservation& obs, const CharucoTarget& target,
                         const PinholeCamera& intrinsics, const Eigen::Isometry3d& T_camera_board) {
  if (obs.corner_ids.empty()) return 0.0;
  std::vector<cv::Point3d> object;
  object.reserve(obs.corner_ids.size());
  for (int id : obs.corner_ids) {
    const Eigen::Vector3d p = target.Corner(id);
    object.emplace_back(p.x(), p.y(), p.z());
  }
  cv::Mat rvec, tvec;
  ToRvecTvec(T_camera_board, &rvec, &tvec);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(object, rvec, tvec, intrinsics.CameraMatrix(), intrinsics.DistortionCoeffs(), projected);
  double sum = 0.0;
  for (std::size_t i = 0; i < projected.size(); ++i) {
    const cv::Point2d d = projected[i] - obs.pixels[i];
    sum += d.dot(d);
  }
  return std::sqrt(sum / static_cast<double>(projected.size()));
}

Status DetectBoard(const cv::Mat& image, const CharucoTarget& target, const PinholeCamera& intrinsics,
                   const DetectorConfig& cfg, BoardObservation* out) {
  if (out == nullptr) return InvalidArgument("DetectBoard: null output");
  if (target.board().empty()) return FailedPrecondition("DetectBoard: board not created");
  if (Status s = ValidateIntrinsics(intrinsics); !s.ok()) return s;
  if (image.empty()) return InvalidArgument("the image is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return InvalidArgument("the image must be 8-bit grey or 8-bit colour");
  }
  if (image.cols != intrinsics.width || image.rows != intrinsics.height) {
    return InvalidArgument("the image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                           " but the intrinsics are for " + std::to_string(intrinsics.width) + "x" +
                           std::to_string(intrinsics.height));
  }
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }

  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  std::vector<std::vector<cv::Point2f>> marker_corners, rejected;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(grey, target.dictionary(), marker_corners, marker_ids, params, rejected);
  // Markers the first pass missed but whose place the board's layout predicts.
  cv::aruco::refineDetectedMarkers(grey, target.board(), marker_corners, marker_ids, rejected,
                                   intrinsics.CameraMatrix(), intrinsics.DistortionCoeffs());
  BoardObservation obs;
  obs.markers_found = static_cast<int>(marker_ids.size());
  if (marker_ids.empty()) return NotFound("the board is not visible (no ArUco marker found)");

  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, target.board(), corners, ids,
                                       intrinsics.CameraMatrix(), intrinsics.DistortionCoeffs(),
                                       cfg.min_markers_per_corner);
  if (static_cast<int>(ids.size()) < cfg.min_corners) {
    return NotFound("the board is not visible enough: " + std::to_string(ids.size()) + " of " +
                    std::to_string(target.num_corners()) + " corners found (" + std::to_string(marker_ids.size()) +
                    " markers), need " + std::to_string(cfg.min_corners));
  }
  if (cv::aruco::testCharucoCornersCollinear(target.board(), ids)) {
    return NotFound("the corners found (" + std::to_string(ids.size()) + ") lie on one line: the pose is undetermined");
  }
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> pixels;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const Eigen::Vector3d p = target.Corner(ids[i]);
    object.emplace_back(p.x(), p.y(), p.z());
    pixels.emplace_back(corners[i].x, corners[i].y);
  }
  cv::Mat rvec, tvec;
  const cv::Mat K = intrinsics.CameraMatrix(), D = intrinsics.DistortionCoeffs();
  // IPPE is made for planar targets (no initial guess needed, picks the right of the two mirror
  // solutions by reprojection); LM then polishes it.
  if (!cv::solvePnP(object, pixels, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
    return NoSolution("solvePnP found no board pose");
  }
  cv::solvePnPRefineLM(object, pixels, K, D, rvec, tvec);
  obs.T_camera_board = FromRvecTvec(rvec, tvec);
  obs.corner_ids = ids;
  obs.pixels = pixels;
  if (!obs.T_camera_board.matrix().allFinite() || obs.T_camera_board.translation().z() <= 0.0) {
    return NoSolution("the board pose is not in front of the camera");
  }
  obs.reprojection_rms_px = ReprojectionRmsPx(obs, target, intrinsics, obs.T_camera_board);
  if (!(obs.reprojection_rms_px <= cfg.max_reprojection_rms_px)) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "the board pose reprojects its corners with %.2f px RMS (limit %.2f px): "
                  "wrong intrinsics, a bent board or a blurred image", obs.reprojection_rms_px,
                  cfg.max_reprojection_rms_px);
    return NoSolution(buf);
  }
  *out = std::move(obs);
  return Status::Ok();
}

}  // namespace pathformer
