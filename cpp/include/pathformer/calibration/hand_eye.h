// Hand-eye calibration of a camera against the arm's flange (link6 of the URDF), both set-ups:
//
//   eye-to-hand: the camera is fixed, the board rides on the flange.
//     unknowns X = T_base_camera, Y = T_flange_board;  T_camera_board_i = X^-1 * T_base_flange_i * Y
//   eye-in-hand: the camera rides on the flange, the board is fixed in the cell.
//     unknowns X = T_flange_camera, Y = T_base_board;  T_camera_board_i = X^-1 * T_base_flange_i^-1 * Y
//
// Both are C_i = X^-1 * B_i * Y with B_i = T_base_flange_i or its inverse. The solver runs one of
// OpenCV's closed-form methods (calibrateHandEye: Tsai, Park, Horaud, Andreff, Daniilidis;
// calibrateRobotWorldHandEye: Shah, Li), then (refine = true) minimises the corners' reprojection
// error over X and Y jointly (Levenberg-Marquardt, hand_eye_refine.h), which uses every corner
// instead of one noisy pose per view.
//
// Refusals, each with a readable message: fewer than min_views views; views whose flange
// rotations do not spread about two axes (rotations about one axis leave the translation along
// it undetermined: the tool-down poses of a pure reach set are such a case); per-view or overall
// residuals above the limits (a wrong URDF, a loose board, a moving camera, bad intrinsics).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/calibration/board_detector.h"
#include "pathformer/calibration/charuco_board.h"
#include "pathformer/common/status.h"

namespace pathformer {

enum class HandEyeSetup { kEyeToHand, kEyeInHand };

const char* HandEyeSetupName(HandEyeSetup s);  // "eye_to_hand" | "eye_in_hand"
Status ParseHandEyeSetup(const std::string& name, HandEyeSetup* out);

struct HandEyeConfig {
  HandEyeSetup setup = HandEyeSetup::kEyeToHand;
  std::string method = "park";            // tsai | park | horaud | andreff | daniilidis | shah | li
  bool refine = true;                     // joint reprojection refinement after the closed form
  int min_views = 10;
  // Spread of the flange rotations around their mean (standard deviation of the rotation vectors
  // along their first and second principal axes): both must reach these.
  double min_rotation_spread_deg = 10.0;
  double min_second_axis_spread_deg = 4.0;
  // Residual limits. The reprojection error of the board corners through X^-1 B_i Y is the
  // criterion (it is what the images measure). The pose residuals compare with the single-view
  // board pose, whose tilt and depth are weakly determined for a small, far board (a 0.3 px corner
  // noise can move it by a degree), so their limits only catch gross errors.
  double max_view_reprojection_px = 3.0;
  double max_rms_reprojection_px = 1.5;
  double max_view_translation_mm = 20.0;
  double max_view_rotation_deg = 3.0;
  int max_refine_iterations = 50;
};

struct HandEyeView {
  Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();
  BoardObservation board;                 // detection in this view (T_camera_board and corners)
};

struct ViewResidual {
  double reprojection_rms_px = 0.0;       // corners through X^-1 B_i Y vs the detected corners
  double translation_mm = 0.0;            // board centre through X^-1 B_i Y vs through C_i
  double rotation_deg = 0.0;              // angle of the same
};

struct HandEyeResult {
  HandEyeSetup setup = HandEyeSetup::kEyeToHand;
  std::string method;                     // e.g. "park+refine"
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();  // T_base_camera or T_flange_camera
  Eigen::Isometry3d Y = Eigen::Isometry3d::Identity();  // T_flange_board or T_base_board
  std::vector<ViewResidual> per_view;
  double rms_reprojection_px = 0.0;
  double rms_translation_mm = 0.0;
  double rms_rotation_deg = 0.0;
  double rotation_spread_deg[2] = {0.0, 0.0};  // first and second principal axis
  // Set when the solve finished but a check refused it: the numbers above are filled so that the
  // caller can show which views are bad.
  std::string refusal;
};

// Rotation spread of a set of rotations (first and second principal axis, degrees).
void RotationSpreadDeg(const std::vector<Eigen::Isometry3d>& poses, double* first_deg, double* second_deg);

// Solves and checks. On a refusal the status is kFailedPrecondition (too few / too similar views)
// or kNoSolution (residuals), and *out is still filled as far as the solve got.
Status SolveHandEye(const std::vector<HandEyeView>& views, const CharucoTarget& target,
                    const PinholeCamera& intrinsics, const HandEyeConfig& cfg, HandEyeResult* out);

// Residuals of given X, Y over the views (used by the solver and by tests).
void ComputeResiduals(const std::vector<HandEyeView>& views, const CharucoTarget& target,
                      const PinholeCamera& intrinsics, HandEyeSetup setup, HandEyeResult* r);

// B_i of the header comment.
Eigen::Isometry3d RobotTerm(HandEyeSetup setup, const Eigen::Isometry3d& T_base_flange);

}  // namespace pathformer
