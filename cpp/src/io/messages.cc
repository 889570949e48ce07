#include "pathformer/io/messages.h"

#include <cmath>
#include <cstdlib>
#include <string>

namespace pathformer {
namespace {

#define PF_RETURN_IF_ERROR(expr)   \
  do {                             \
    Status _s = (expr);            \
    if (!_s.ok()) return _s;       \
  } while (0)

// ---- small checks; each returns a readable "<type>.<field> ..." error.

bool Finite(double v) { return std::isfinite(v); }

template <size_t N>
Status CheckFiniteBounded(const char* where, const std::array<double, N>& v, double bound) {
  for (size_t i = 0; i < N; ++i) {
    if (!Finite(v[i])) return InvalidArgument(std::string(where) + "[" + std::to_string(i) + "] is not finite");
    if (std::abs(v[i]) > bound) {
      return InvalidArgument(std::string(where) + "[" + std::to_string(i) + "] = " + std::to_string(v[i]) +
                             " exceeds the bound " + std::to_string(bound));
    }
  }
  return Status::Ok();
}

Status CheckVec3(const char* where, const Eigen::Vector3d& v, double bound) {
  return CheckFiniteBounded<3>(where, {v.x(), v.y(), v.z()}, bound);
}

Status CheckString(const char* where, const std::string& s, const MessageLimits& limits, bool non_empty) {
  if (non_empty && s.empty()) return InvalidArgument(std::string(where) + " is empty");
  if (s.size() > limits.max_string_bytes) {
    return InvalidArgument(std::string(where) + " has " + std::to_string(s.size()) + " bytes, more than " +
                           std::to_string(limits.max_string_bytes));
  }
  // LCM encodes a string up to its first NUL (strlen) but decodes the declared length: a string
  // with a NUL inside would not survive a re-encode, and C and Python readers would see less.
  if (s.find('\0') != std::string::npos) return InvalidArgument(std::string(where) + " contains a NUL byte");
  return Status::Ok();
}

Status CheckUtime(const char* type, int64_t utime) {
  if (utime < 0) return InvalidArgument(std::string(type) + ".utime is negative");
  return Status::Ok();
}

}  // namespace

Status Validate(const JointState& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("joint_state_t", in.utime));
  PF_RETURN_IF_ERROR(CheckFiniteBounded("joint_state_t.position_rad", in.position_rad, limits.max_abs_position_rad));
  PF_RETURN_IF_ERROR(CheckFiniteBounded("joint_state_t.velocity_rad_s", in.velocity_rad_s, limits.max_abs_velocity_rad_s));
  if (!Finite(in.gripper_width_m) || in.gripper_width_m < 0.0 || in.gripper_width_m > limits.max_gripper_width_m) {
    return InvalidArgument("joint_state_t.gripper_width_m = " + std::to_string(in.gripper_width_m) + " is outside [0, " +
                           std::to_string(limits.max_gripper_width_m) + "]");
  }
  return CheckString("joint_state_t.holding_label", in.holding_label, limits, false);
}

Status Validate(const JointCommand& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("joint_command_t", in.utime));
  if (in.seq < 0) return InvalidArgument("joint_command_t.seq is negative");
  PF_RETURN_IF_ERROR(CheckFiniteBounded("joint_command_t.position_rad", in.position_rad, limits.max_abs_position_rad));
  PF_RETURN_IF_ERROR(CheckFiniteBounded("joint_command_t.velocity_rad_s", in.velocity_rad_s, limits.max_abs_velocity_rad_s));
  const int g = static_cast<int>(in.gripper);
  if (g < 0 || g > 2) return InvalidArgument("joint_command_t.gripper = " + std::to_string(g) + " is not a GRIPPER_* value");
  return Status::Ok();
}

Status Validate(const TaskRequest& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("task_request_t", in.utime));
  if (in.request_id <= 0) return InvalidArgument("task_request_t.request_id must be > 0");
  const int p = static_cast<int>(in.primitive);
  if (p < 0 || p > 4) return InvalidArgument("task_request_t.primitive = " + std::to_string(p) + " is not a PRIMITIVE_* value");
  PF_RETURN_IF_ERROR(CheckString("task_request_t.instruction", in.instruction, limits,
                                 in.primitive == TaskPrimitive::kParse));
  PF_RETURN_IF_ERROR(CheckVec3("task_request_t.target_mm", in.target_mm, limits.max_abs_target_mm));
  const int d = static_cast<int>(in.decoder);
  if (d < 0 || d > 2) return InvalidArgument("task_request_t.decoder is not greedy, beam or wide_beam");
  if (in.beam_width < 1 || in.beam_width > limits.max_beam_width) {
    return InvalidArgument("task_request_t.beam_width = " + std::to_string(in.beam_width) + " is outside [1, " +
                           std::to_string(limits.max_beam_width) + "]");
  }
  return Status::Ok();
}

Status Validate(const DepthFrame& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("depth_frame_t", in.utime));
  if (in.width < 1 || in.height < 1 || in.width > limits.max_depth_side_px || in.height > limits.max_depth_side_px) {
    return InvalidArgument("depth_frame_t: image size " + std::to_string(in.width) + "x" + std::to_string(in.height) +
                           " is outside [1, " + std::to_string(limits.max_depth_side_px) + "] per side");
  }
  const int64_t pixels = static_cast<int64_t>(in.width) * in.height;
  if (pixels > limits.max_depth_pixels) {
    return InvalidArgument("depth_frame_t: " + std::to_string(pixels) + " pixels exceed the frame cap of " +
                           std::to_string(limits.max_depth_pixels));
  }
  const int e = static_cast<int>(in.wire_encoding);
  if (e < 0 || e > 1) return InvalidArgument("depth_frame_t.encoding = " + std::to_string(e) + " is not an ENCODING_* value");
  if (static_cast<int64_t>(in.depth_m.size()) != pixels) {
    return InvalidArgument("depth_frame_t: " + std::to_string(in.depth_m.size()) + " depth values for " +
                           std::to_string(pixels) + " pixels");
  }
  if (!in.color_rgb8.empty() && static_cast<int64_t>(in.color_rgb8.size()) != 3 * pixels) {
    return InvalidArgument("depth_frame_t: colour image of " + std::to_string(in.color_rgb8.size()) +
                           " bytes, but an aligned RGB8 image of " + std::to_string(in.width) + "x" +
                           std::to_string(in.height) + " needs " + std::to_string(3 * pixels));
  }
  const CameraIntrinsics& k = in.intrinsics;
  if (!Finite(k.fx) || !Finite(k.fy) || k.fx <= 0.0 || k.fy <= 0.0) {
    return InvalidArgument("depth_frame_t: focal lengths must be finite and > 0");
  }
  if (!Finite(k.cx) || !Finite(k.cy)) return InvalidArgument("depth_frame_t: principal point is not finite");
  if (!in.T_base_camera.matrix().allFinite()) return InvalidArgument("depth_frame_t: T_base_camera is not finite");
  PF_RETURN_IF_ERROR(CheckVec3("depth_frame_t.T_base_camera_position_m", in.T_base_camera.translation(),
                               limits.max_abs_position_m));
  const Eigen::Matrix3d R = in.T_base_camera.linear();
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0.0) {
    return InvalidArgument("depth_frame_t: T_base_camera rotation is not orthonormal");
  }
  return Status::Ok();
}

Status Validate(const Detections& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("detections_t", in.utime));
  if (static_cast<int64_t>(in.detections.size()) > limits.max_detections) {
    return InvalidArgument("detections_t: " + std::to_string(in.detections.size()) + " detections exceed the cap of " +
                           std::to_string(limits.max_detections));
  }
  for (const Detection& d : in.detections) {
    PF_RETURN_IF_ERROR(CheckString("detection_t.label", d.label, limits, true));
    PF_RETURN_IF_ERROR(CheckString("detection_t.colour", d.colour, limits, false));
    PF_RETURN_IF_ERROR(CheckVec3("detection_t.position_m", d.position_m, limits.max_abs_position_m));
    PF_RETURN_IF_ERROR(CheckVec3("detection_t.size_m", d.size_m, limits.max_abs_position_m));
    if ((d.size_m.array() < 0.0).any()) return InvalidArgument("detection_t.size_m is negative");
    if (!(d.confidence >= 0.0f && d.confidence <= 1.0f)) return InvalidArgument("detection_t.confidence is outside [0, 1]");
  }
  return Status::Ok();
}

Status Validate(const Plan& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("plan_t", in.utime));
  if (static_cast<int64_t>(in.cells.size()) > limits.max_plan_cells) return InvalidArgument("plan_t: too many cells");
  if (static_cast<int64_t>(in.waypoints_m.size()) > limits.max_plan_waypoints) {
    return InvalidArgument("plan_t: too many waypoints");
  }
  if (in.phases.size() != in.cells.size()) {
    return InvalidArgument("plan_t: " + std::to_string(in.phases.size()) + " phases for " +
                           std::to_string(in.cells.size()) + " cells");
  }
  for (size_t i = 1; i < in.cells.size(); ++i) {
    int64_t l1 = 0;  // 64-bit: cells come from outside and may be anywhere in int32
    for (int k = 0; k < 3; ++k) l1 += std::abs(static_cast<int64_t>(in.cells[i][k]) - in.cells[i - 1][k]);
    if (l1 > 1) return InvalidArgument("plan_t: cells " + std::to_string(i - 1) + " and " + std::to_string(i) +
                                       " are not 6-connected neighbours");
  }
  for (const Eigen::Vector3d& w : in.waypoints_m) {
    PF_RETURN_IF_ERROR(CheckVec3("plan_t.waypoints_m", w, limits.max_abs_position_m));
  }
  for (const std::string& p : in.phases) PF_RETURN_IF_ERROR(CheckString("plan_t.phases", p, limits, false));
  return Status::Ok();
}

Status Validate(const DaemonStatus& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("status_t", in.utime));
  const int s = static_cast<int>(in.state);
  if (s < 0 || s > 5) return InvalidArgument("status_t.state = " + std::to_string(s) + " is not a STATE_* value");
  const int r = static_cast<int>(in.result);
  if (r < 0 || r > 3) return InvalidArgument("status_t.result = " + std::to_string(r) + " is not a RESULT_* value");
  if (in.request_id < 0) return InvalidArgument("status_t.request_id is negative");
  PF_RETURN_IF_ERROR(CheckString("status_t.error_message", in.error_message, limits, false));
  return CheckString("status_t.log", in.log, limits, false);
}

Status Validate(const EStop& in, const MessageLimits& limits) {
  PF_RETURN_IF_ERROR(CheckUtime("estop_t", in.utime));
  return CheckString("estop_t.source", in.source, limits, false);
}

#undef PF_RETURN_IF_ERROR

}  // namespace pathformer
