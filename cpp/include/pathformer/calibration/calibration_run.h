// One calibration from a views file: read every image, detect the board, take the flange pose
// (given, or forward kinematics of the joint state through the URDF's link6), solve hand-eye, and
// fill the extrinsics record the daemon loads (perception/extrinsics.h).
//
// Every bad input is a readable error naming the view: a missing or unreadable image, an image of
// another size than the intrinsics, a board not visible, a non-finite or out-of-limits joint state.
// With skip_unusable = true, views whose image shows no usable board are dropped (and listed in
// the report) instead; missing files and bad poses are errors either way.
#pragma once

#include <string>
#include <vector>

#include "pathformer/calibration/board_detector.h"
#include "pathformer/calibration/hand_eye.h"
#include "pathformer/calibration/view_set.h"
#include "pathformer/common/status.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/perception/extrinsics.h"

namespace pathformer {

struct CalibrationRunConfig {
  DetectorConfig detector;
  HandEyeConfig hand_eye;                  // its setup is taken from the views file
  bool skip_unusable = false;
  double joint_limit_tolerance_rad = 0.02; // a joint state this far outside the URDF limits is refused
};

struct CalibrationReport {
  HandEyeResult result;
  std::vector<int> used_views;             // indices into the views file, in solve order
  std::vector<std::string> skipped;        // "view 3 (img.png): <why>" for each dropped view
  ExtrinsicsRecord record;                 // the file to write (T_base_camera or T_flange_camera)
};

// robot may be null when every view carries T_base_flange.
Status RunCalibration(const ViewSet& views, const RobotModel* robot, const CalibrationRunConfig& cfg,
                      CalibrationReport* out);

// Flange pose of one view (T_base_flange if given, else FK of joints_rad).
Status ViewFlangePose(const CalibrationView& v, const RobotModel* robot, double limit_tolerance_rad,
                      Eigen::Isometry3d* T_base_flange);

// "2026-12-25T01:02:03Z" for the current time.
std::string UtcTimestamp();

}  // namespace pathformer
