// The views file: what a calibration run saw (written by `pathformer_calibrate collect` or by the
// twin's renderer, read by `pathformer_calibrate solve`). YAML:
//
//   setup: eye_to_hand                 # or eye_in_hand (hand_eye.h)
//   camera_serial: "123456789012"      # the camera the images come from (non-empty)
//   intrinsics: {width: 1280, height: 720, fx: .., fy: .., cx: .., cy: .., distortion: [k1, k2, p1, p2, k3]}
//   board: {squares_x: 7, squares_y: 5, square_m: 0.04, marker_m: 0.03, dictionary: DICT_5X5_100}
//   views:
//     - image: view_000.png            # relative to the views file's folder (or absolute)
//       joints_rad: [q1, .., q6]       # the arm's joint state at capture (FK through the URDF), and/or
//       T_base_flange: {translation_m: [x, y, z], rotation_xyzw: [qx, qy, qz, qw]}
//       utime: 0                       # optional, capture time (microseconds since the Unix epoch)
//
// A view needs joints_rad or T_base_flange; with both, T_base_flange is used. distortion is
// optional (zeros). Every number must be finite; errors name the view and the key.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/calibration/charuco_board.h"
#include "pathformer/calibration/hand_eye.h"
#include "pathformer/common/status.h"

namespace pathformer {

struct CalibrationView {
  std::string image;                 // as written in the file
  std::string image_path;            // resolved against the file's folder
  bool has_pose = false;
  Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();
  bool has_joints = false;
  std::array<double, 6> joints_rad{};
  int64_t utime = 0;
};

struct ViewSet {
  HandEyeSetup setup = HandEyeSetup::kEyeToHand;
  std::string camera_serial;
  PinholeCamera intrinsics;
  BoardConfig board;
  std::vector<CalibrationView> views;
};

// base_dir resolves relative image paths ("" = as written).
Status ParseViewSet(const std::string& yaml_text, const std::string& base_dir, ViewSet* out);
// kNotFound when the file does not exist.
Status LoadViewSet(const std::string& path, ViewSet* out);
std::string ViewSetToYaml(const ViewSet& set);
Status SaveViewSet(const std::string& path, const ViewSet& set);

}  // namespace pathformer
