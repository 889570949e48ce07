#include "pathformer/calibration/hand_eye.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>

#include "pathformer/calibration/hand_eye_refine.h"

namespace pathformer {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

void ToCv(const Eigen::Isometry3d& T, cv::Mat* R, cv::Mat* t) {
  *R = cv::Mat(3, 3, CV_64F);
  *t = cv::Mat(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R->at<double>(r, c) = T.linear()(r, c);
    t->at<double>(r) = T.translation()(r);
  }
}

Eigen::Isometry3d FromCv(const cv::Mat& R, const cv::Mat& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = t.at<double>(r);
  }
  // The closed forms return nearly orthonormal matrices; make them exact.
  T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  return T;
}

// Chordal L2 mean of rotations: the dominant eigenvector of sum q q^T (sign-invariant).
Eigen::Quaterniond MeanRotation(const std::vector<Eigen::Matrix3d>& Rs) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (const Eigen::Matrix3d& R : Rs) {
    const Eigen::Quaterniond q(R);
    const Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
    M += v * v.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  const Eigen::Vector4d v = es.eigenvectors().col(3);
  return Eigen::Quaterniond(v(0), v(1), v(2), v(3)).normalized();
}

double AngleDeg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(Eigen::Quaterniond(R).normalized()).angle() * kRadToDeg;
}

std::string Fmt(const char* format, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), format, a, b, c);
  return buf;
}

}  // namespace

const char* HandEyeSetupName(HandEyeSetup s) {
  return s == HandEyeSetup::kEyeToHand ? "eye_to_hand" : "eye_in_hand";
}

Status ParseHandEyeSetup(const std::string& name, HandEyeSetup* out) {
  if (name == "eye_to_hand") *out = HandEyeSetup::kEyeToHand;
  else if (name == "eye_in_hand") *out = HandEyeSetup::kEyeInHand;
  else return InvalidArgument("setup must be eye_to_hand or eye_in_hand, not '" + name + "'");
  return Status::Ok();
}

Eigen::Isometry3d RobotTerm(HandEyeSetup setup, const Eigen::Isometry3d& T_base_flange) {
  return setup == HandEyeSetup::kEyeToHand ? T_base_flange : T_base_flange.inverse();
}

void RotationSpreadDeg(const std::vector<Eigen::Isometry3d>& poses, double* first_deg, double* second_deg) {
  *first_deg = *second_deg = 0.0;
  if (poses.size() < 2) return;
  std::vector<Eigen::Matrix3d> Rs;
  for (const Eigen::Isometry3d& T : poses) Rs.push_back(T.linear());
  const Eigen::Matrix3d mean_T = MeanRotation(Rs).toRotationMatrix().transpose();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& R : Rs) {
    const Eigen::AngleAxisd aa(Eigen::Quaterniond(mean_T * R).normalized());
    const Eigen::Vector3d r = aa.axis() * aa.angle();
    cov += r * r.transpose();
  }
  cov /= static_cast<double>(Rs.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);  // ascending eigenvalues
  *first_deg = std::sqrt(std::max(0.0, es.eigenvalues()(2))) * kRadToDeg;
  *second_deg = std::sqrt(std::max(0.0, es.eigenvalues()(1))) * kRadToDeg;
}

void ComputeResiduals(const std::vector<HandEyeView>& views, const CharucoTarget& target,
                      const PinholeCamera& intrinsics, HandEyeSetup setup, HandEyeResult* r) {
  r->per_view.clear();
  double px2 = 0.0, mm2 = 0.0, deg2 = 0.0;
  const Eigen::Isometry3d Xinv = r->X.inverse();
  const Eigen::Vector3d centre(target.width_m() / 2, target.height_m() / 2, 0.0);
  for (const HandEyeView& v : views) {
    const Eigen::Isometry3d C_pred = Xinv * RobotTerm(setup, v.T_base_flange) * r->Y;
    const Eigen::Isometry3d D = v.board.T_camera_board.inverse() * C_pred;
    ViewResidual vr;
    vr.reprojection_rms_px = ReprojectionRmsPx(v.board, target, intrinsics, C_pred);
    vr.translation_mm = (C_pred * centre - v.board.T_camera_board * centre).norm() * 1000.0;
    vr.rotation_deg = AngleDeg(D.linear());
    px2 += vr.reprojection_rms_px * vr.reprojection_rms_px;
    mm2 += vr.translation_mm * vr.translation_mm;
    deg2 += vr.rotation_deg * vr.rotation_deg;
    r->per_view.push_back(vr);
  }
  const double n = std::max<double>(1.0, static_cast<double>(views.size()));
  r->rms_reprojection_px = std::sqrt(px2 / n);
  r->rms_translation_mm = std::sqrt(mm2 / n);
  r->rms_rotation_deg = std::sqrt(deg2 / n);
}

Status SolveHandEye(const std::vector<HandEyeView>& views, const CharucoTarget& target,
                    const PinholeCamera& intrinsics, const HandEyeConfig& cfg, HandEyeResult* out) {
  if (out == nullptr) return InvalidArgument("SolveHandEye: null output");
  *out = HandEyeResult();
  out->setup = cfg.setup;
  if (Status s = ValidateIntrinsics(intrinsics); !s.ok()) return s;
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (!views[i].T_base_flange.matrix().allFinite() || !views[i].board.T_camera_board.matrix().allFinite()) {
      return InvalidArgument("view " + std::to_string(i) + ": a pose is not finite");
    }
  }
  const int min_views = std::max(3, cfg.min_views);
  if (static_cast<int>(views.size()) < min_views) {
    out->refusal = "too few views: " + std::to_string(views.size()) + " with the board detected, need " +
                   std::to_string(min_views);
    return FailedPrecondition(out->refusal);
  }
  std::vector<Eigen::Isometry3d> flange;
  for (const HandEyeView& v : views) flange.push_back(v.T_base_flange);
  RotationSpreadDeg(flange, &out->rotation_spread_deg[0], &out->rotation_spread_deg[1]);
  if (out->rotation_spread_deg[0] < cfg.min_rotation_spread_deg ||
      out->rotation_spread_deg[1] < cfg.min_second_axis_spread_deg) {
    out->refusal = Fmt("the views are too similar: the flange rotations spread %.1f deg about their first axis "
                       "and %.1f deg about the second (need %.1f and ", out->rotation_spread_deg[0],
                       out->rotation_spread_deg[1], cfg.min_rotation_spread_deg) +
                   Fmt("%.1f deg); tilt the flange about two different axes between views",
                       cfg.min_second_axis_spread_deg);
    return FailedPrecondition(out->refusal);
  }

  std::vector<cv::Mat> R_robot, t_robot, R_cam, t_cam;
  for (const HandEyeView& v : views) {
    cv::Mat R, t;
    const Eigen::Isometry3d B = RobotTerm(cfg.setup, v.T_base_flange);
    // calibrateHandEye's "gripper2base" input is B^-1 in the notation of the header (it solves
    // B_i^-1 X C_i = const); calibrateRobotWorldHandEye's "base2gripper" is B itself.
    const bool robot_world = cfg.method == "shah" || cfg.method == "li";
    ToCv(robot_world ? B : B.inverse(), &R, &t);
    R_robot.push_back(R);
    t_robot.push_back(t);
    ToCv(v.board.T_camera_board, &R, &t);
    R_cam.push_back(R);
    t_cam.push_back(t);
  }
  Eigen::Isometry3d X, Y;
  try {
    cv::Mat Rx, tx;
    if (cfg.method == "shah" || cfg.method == "li") {
      cv::Mat R_b2w, t_b2w, R_g2c, t_g2c;
      cv::calibrateRobotWorldHandEye(R_cam, t_cam, R_robot, t_robot, R_b2w, t_b2w, R_g2c, t_g2c,
                                     cfg.method == "shah" ? cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH
                                                          : cv::CALIB_ROBOT_WORLD_HAND_EYE_LI);
      X = FromCv(R_g2c, t_g2c).inverse();
      Y = FromCv(R_b2w, t_b2w).inverse();
    } else {
      cv::HandEyeCalibrationMethod m;
      if (cfg.method == "tsai") m = cv::CALIB_HAND_EYE_TSAI;
      else if (cfg.method == "park") m = cv::CALIB_HAND_EYE_PARK;
      else if (cfg.method == "horaud") m = cv::CALIB_HAND_EYE_HORAUD;
      else if (cfg.method == "andreff") m = cv::CALIB_HAND_EYE_ANDREFF;
      else if (cfg.method == "daniilidis") m = cv::CALIB_HAND_EYE_DANIILIDIS;
      else {
        return InvalidArgument("unknown hand-eye method '" + cfg.method +
                               "' (tsai, park, horaud, andreff, daniilidis, shah, li)");
      }
      cv::calibrateHandEye(R_robot, t_robot, R_cam, t_cam, Rx, tx, m);
      X = FromCv(Rx, tx);
      // Y from every view (Y_i = B_i^-1 X C_i), averaged.
      std::vector<Eigen::Matrix3d> Rs;
      Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
      for (const HandEyeView& v : views) {
        const Eigen::Isometry3d Yi = RobotTerm(cfg.setup, v.T_base_flange).inverse() * X * v.board.T_camera_board;
        Rs.push_back(Yi.linear());
        t_sum += Yi.translation();
      }
      Y = Eigen::Isometry3d::Identity();
      Y.linear() = MeanRotation(Rs).toRotationMatrix();
      Y.translation() = t_sum / static_cast<double>(views.size());
    }
  } catch (const cv::Exception& e) {
    return NoSolution(std::string("the closed-form hand-eye solve failed: ") + e.what());
  }
  if (!X.matrix().allFinite() || !Y.matrix().allFinite()) {
    return NoSolution("the closed-form hand-eye solve returned a non-finite pose (degenerate views)");
  }
  out->method = cfg.method;
  if (cfg.refine) {
    std::vector<RefineProblemView> problem;
    for (const HandEyeView& v : views) problem.push_back({RobotTerm(cfg.setup, v.T_base_flange), &v.board});
    RefineConfig rc;
    rc.max_iterations = cfg.max_refine_iterations;
    if (Status s = RefineHandEye(problem, target, intrinsics, rc, &X, &Y); !s.ok()) return s;
    out->method += "+refine";
  }
  out->X = X;
  out->Y = Y;
  ComputeResiduals(views, target, intrinsics, cfg.setup, out);

  std::string bad;
  for (std::size_t i = 0; i < out->per_view.size(); ++i) {
    const ViewResidual& v = out->per_view[i];
    if (!(v.reprojection_rms_px <= cfg.max_view_reprojection_px) || !(v.translation_mm <= cfg.max_view_translation_mm) ||
        !(v.rotation_deg <= cfg.max_view_rotation_deg)) {
      bad += (bad.empty() ? "" : "; ") + std::string("view ") + std::to_string(i) +
             Fmt(": %.2f px, %.2f mm, %.3f deg", v.reprojection_rms_px, v.translation_mm, v.rotation_deg);
    }
  }
  if (!bad.empty()) {
    out->refusal = "residuals too large (limits " +
                   Fmt("%.2f px, %.2f mm, %.3f deg per view): ", cfg.max_view_reprojection_px,
                       cfg.max_view_translation_mm, cfg.max_view_rotation_deg) +
                   bad + " (a loose board, a moving camera, wrong intrinsics or robot poses that do not match the images)";
    return NoSolution(out->refusal);
  }
  if (!(out->rms_reprojection_px <= cfg.max_rms_reprojection_px)) {
    out->refusal = Fmt("residuals too large: %.2f px RMS over the views (limit %.2f px)", out->rms_reprojection_px,
                       cfg.max_rms_reprojection_px);
    return NoSolution(out->refusal);
  }
  return Status::Ok();
}

}  // namespace pathformer
