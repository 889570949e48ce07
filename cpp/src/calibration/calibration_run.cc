#include "pathformer/calibration/calibration_run.h"

#include <cmath>
#include <ctime>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace pathformer {
namespace {

std::string ViewName(int i, const CalibrationView& v) { return "view " + std::to_string(i) + " (" + v.image + ")"; }

}  // namespace

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Status ViewFlangePose(const CalibrationView& v, const RobotModel* robot, double limit_tolerance_rad,
                      Eigen::Isometry3d* T_base_flange) {
  if (v.has_pose) {
    if (!v.T_base_flange.matrix().allFinite()) return InvalidArgument("T_base_flange is not finite");
    *T_base_flange = v.T_base_flange;
    return Status::Ok();
  }
  if (!v.has_joints) return InvalidArgument("neither joints_rad nor T_base_flange is given");
  if (robot == nullptr || !robot->loaded()) {
    return FailedPrecondition("joints_rad needs the robot model (URDF) to compute the flange pose");
  }
  RobotModel::JointVector q;
  for (int j = 0; j < RobotModel::kDof; ++j) {
    if (!std::isfinite(v.joints_rad[j])) return InvalidArgument("joints_rad[" + std::to_string(j) + "] is not finite");
    q(j) = v.joints_rad[j];
  }
  for (int j = 0; j < RobotModel::kDof; ++j) {
    if (q(j) < robot->lower_rad()(j) - limit_tolerance_rad || q(j) > robot->upper_rad()(j) + limit_tolerance_rad) {
      return OutOfRange("joints_rad[" + std::to_string(j) + "] = " + std::to_string(q(j)) +
                        " rad is outside the URDF limits of " + robot->joint_names()[j]);
    }
  }
  return robot->Forward(q, T_base_flange);
}

Status RunCalibration(const ViewSet& set, const RobotModel* robot, const CalibrationRunConfig& cfg,
                      CalibrationReport* out) {
  if (out == nullptr) return InvalidArgument("RunCalibration: null output");
  *out = CalibrationReport();
  CharucoTarget target;
  if (Status s = CharucoTarget::Create(set.board, &target); !s.ok()) return s;
  if (Status s = ValidateIntrinsics(set.intrinsics); !s.ok()) return s;

  std::vector<HandEyeView> views;
  for (int i = 0; i < static_cast<int>(set.views.size()); ++i) {
    const CalibrationView& v = set.views[i];
    const std::string name = ViewName(i, v);
    HandEyeView hv;
    if (Status s = ViewFlangePose(v, robot, cfg.joint_limit_tolerance_rad, &hv.T_base_flange); !s.ok()) {
      return Status(s.code(), name + ": " + s.message());
    }
    if (!std::ifstream(v.image_path).good()) return NotFound(name + ": cannot open the image '" + v.image_path + "'");
    cv::Mat image;
    try {
      image = cv::imread(v.image_path, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
      return InvalidArgument(name + ": cannot decode the image: " + e.what());
    }
    if (image.empty()) return InvalidArgument(name + ": '" + v.image_path + "' is not a readable image");
    if (image.channels() == 4 && image.depth() == CV_8U) {  // PNG with alpha: drop it
      cv::Mat bgr;
      cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
      image = bgr;
    }
    const Status d = DetectBoard(image, target, set.intrinsics, cfg.detector, &hv.board);
    if (!d.ok()) {
      // An image that cannot fit the camera is an input error whatever skip_unusable says.
      if (cfg.skip_unusable && d.code() != StatusCode::kInvalidArgument) {
        out->skipped.push_back(name + ": " + d.message());
        continue;
      }
      return Status(d.code(), name + ": " + d.message());
    }
    out->used_views.push_back(i);
    views.push_back(std::move(hv));
  }

  HandEyeConfig hc = cfg.hand_eye;
  hc.setup = set.setup;
  const Status s = SolveHandEye(views, target, set.intrinsics, hc, &out->result);

  ExtrinsicsRecord& r = out->record;
  r.pose_key = set.setup == HandEyeSetup::kEyeToHand ? "T_base_camera" : "T_flange_camera";
  r.pose = out->result.X;
  r.camera_serial = set.camera_serial;
  r.has_calibration = true;
  r.setup = HandEyeSetupName(set.setup);
  r.method = out->result.method;
  r.date_utc = UtcTimestamp();
  r.views = static_cast<int>(views.size());
  r.reprojection_rms_px = out->result.rms_reprojection_px;
  r.translation_rms_mm = out->result.rms_translation_mm;
  r.rotation_rms_deg = out->result.rms_rotation_deg;
  for (const ViewResidual& v : out->result.per_view) {
    r.per_view.push_back({v.reprojection_rms_px, v.translation_mm, v.rotation_deg});
  }
  if (!s.ok() && !out->skipped.empty()) {
    std::string why = s.message() + " (skipped:";
    for (const std::string& k : out->skipped) why += " " + k + ";";
    return Status(s.code(), why + ")");
  }
  return s;
}

}  // namespace pathformer
