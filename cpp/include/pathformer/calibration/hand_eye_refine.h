// Joint refinement of a hand-eye solution: minimises the reprojection error of every detected board
// corner over X and Y (the model C_i = X^-1 * B_i * Y of hand_eye.h), with the robot poses B_i taken
// as exact. Levenberg-Marquardt on 12 parameters (a rotation vector and a translation for each of X
// and Y, applied as right-multiplied increments), numerical central-difference Jacobian.
//
// Why: the closed-form solvers use one board pose per view and weigh rotation and translation
// arbitrarily; the refined solution is the maximum-likelihood estimate under pixel noise.
#pragma once

#include <vector>

#include <Eigen/Geometry>

#include "pathformer/calibration/board_detector.h"
#include "pathformer/calibration/charuco_board.h"
#include "pathformer/common/status.h"

namespace pathformer {

struct RefineConfig {
  int max_iterations = 50;
  double step_tolerance = 1e-10;   // stop when the increment's norm falls below this
  double jacobian_step = 1e-6;     // central-difference step (radians / metres)
};

struct RefineProblemView {
  Eigen::Isometry3d B = Eigen::Isometry3d::Identity();  // the robot term of the view
  const BoardObservation* board = nullptr;             // not owned; corners and pixels
};

// Refines *X and *Y in place. kInvalidArgument for an empty problem or null pointers; the result
// is never worse (in summed squared reprojection error) than the start.
Status RefineHandEye(const std::vector<RefineProblemView>& views, const CharucoTarget& target,
                     const PinholeCamera& intrinsics, const RefineConfig& cfg, Eigen::Isometry3d* X,
                     Eigen::Isometry3d* Y, int* iterations_used = nullptr);

}  // namespace pathformer
