// Plain, validated C++ forms of the messages on the LCM bus (proto_lcm/*.lcm). The core and the
// daemon's logic work on these; only pathformer_lcm_io (lcm_codecs.h) knows the generated LCM types,
// so pathformer_core never depends on LCM. Units and frames are those of the .lcm comments.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/lattice/lattice_spec.h"

namespace pathformer {

inline constexpr int kNumArmJoints = 6;
using JointVector = std::array<double, kNumArmJoints>;

struct JointState {
  int64_t utime = 0;
  JointVector position_rad{};
  JointVector velocity_rad_s{};
  bool gripper_closed = false;
  double gripper_width_m = 0.0;
  std::string holding_label;  // "" = nothing held
};

// Values equal the joint_command_t GRIPPER_* constants.
enum class GripperCommand : int8_t { kHold = 0, kOpen = 1, kClose = 2 };

struct JointCommand {
  int64_t utime = 0;
  int64_t seq = 0;
  JointVector position_rad{};
  JointVector velocity_rad_s{};
  GripperCommand gripper = GripperCommand::kHold;
};

// Values equal the task_request_t PRIMITIVE_* constants.
enum class TaskPrimitive : int8_t { kParse = 0, kReach = 1, kPick = 2, kPlace = 3, kPickPlace = 4 };
// kWideBeam: the runtime's wide beam (pathformer::WideBeamConfig), width its own.
enum class DecoderKind : int8_t { kGreedy = 0, kBeam = 1, kWideBeam = 2 };

struct TaskRequest {
  int64_t utime = 0;
  int64_t request_id = 0;
  std::string instruction;
  TaskPrimitive primitive = TaskPrimitive::kParse;
  Eigen::Vector3d target_mm = Eigen::Vector3d::Zero();  // base frame, millimetres
  DecoderKind decoder = DecoderKind::kGreedy;
  int beam_width = 1;
  bool preempt = false;
};

// Values equal the depth_frame_t ENCODING_* constants.
enum class DepthEncoding : int8_t { kUint16Mm = 0, kFloat32M = 1 };

struct CameraIntrinsics {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // pixels
};

// A decoded depth image. depth_m is row-major [height * width], metres along the optical axis;
// 0 marks "no return" whatever the wire encoding was (uint16 0, float NaN/inf/<= 0).
// color_rgb8 is the aligned colour image (depth_frame_t COLOR_RGB8): empty when the frame has none,
// else row-major [height * width * 3] R, G, B, pixel (u, v) on the same ray as depth pixel (u, v).
struct DepthFrame {
  int64_t utime = 0;
  int width = 0;
  int height = 0;
  DepthEncoding wire_encoding = DepthEncoding::kUint16Mm;  // how it travelled (and re-encodes)
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();  // optical frame in base frame
  std::vector<float> depth_m;
  std::vector<uint8_t> color_rgb8;

  float at(int u, int v) const { return depth_m[static_cast<size_t>(v) * width + u]; }
  bool has_color() const { return !color_rgb8.empty(); }
};

struct Detection {
  std::string label;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // bounding-box centre, base frame
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();      // full extents along base x, y, z
  float confidence = 0.0f;
  std::string colour;  // a colour name of objects.json ("red"); "" = not known
};

struct Detections {
  int64_t utime = 0;
  std::vector<Detection> detections;
};

struct Plan {
  int64_t utime = 0;
  int64_t request_id = 0;
  std::vector<Cell> cells;                   // lattice cells
  std::vector<Eigen::Vector3d> waypoints_m;  // TCP positions, base frame
  std::vector<std::string> phases;           // one per cell
  bool used_fallback = false;
};

// Values equal the status_t STATE_* / RESULT_* constants.
enum class DaemonState : int8_t {
  kIdle = 0, kPlanning = 1, kExecuting = 2, kStoppedEstop = 3, kStoppedStaleState = 4, kError = 5};
enum class RequestResult : int8_t { kPending = 0, kOk = 1, kFailed = 2, kRejected = 3 };

struct DaemonStatus {
  int64_t utime = 0;
  DaemonState state = DaemonState::kIdle;
  int64_t request_id = 0;
  RequestResult result = RequestResult::kPending;
  std::string error_message;
  std::string log;
};

struct EStop {
  int64_t utime = 0;
  bool engage = true;
  std::string source;
};

// What a decoder accepts from outside. A value beyond a limit rejects the whole message.
struct MessageLimits {
  int max_depth_pixels = 1280 * 720;   // frame cap: 1280x720, i.e. <= 3.7 MB as float32
  int max_depth_side_px = 4096;        // per image side
  int max_detections = 256;
  int max_plan_cells = 8192;
  int max_plan_waypoints = 8192;
  size_t max_string_bytes = 4096;      // instruction, labels, messages, log lines
  // Sanity bounds only; the URDF limits are checked by whoever knows the robot (Kinematics).
  double max_abs_position_rad = 6.3831853;  // 2 pi + 0.1: joints 1, 4, 6 turn +-360 deg
  double max_abs_velocity_rad_s = 10.0;
  double max_gripper_width_m = 0.1;
  double max_abs_target_mm = 2000.0;
  double max_abs_position_m = 10.0;    // camera / detection / waypoint coordinates
  int max_beam_width = 64;
  double quaternion_norm_tol = 1e-3;   // |q| must be 1 within this; it is normalised afterwards
};

// Invariants of each message (the .lcm comments) plus MessageLimits; the first violation is
// returned as kInvalidArgument naming the type and field. The LCM codecs enforce these both ways.
Status Validate(const JointState& in, const MessageLimits& limits = {});
Status Validate(const JointCommand& in, const MessageLimits& limits = {});
Status Validate(const TaskRequest& in, const MessageLimits& limits = {});
Status Validate(const DepthFrame& in, const MessageLimits& limits = {});
Status Validate(const Detections& in, const MessageLimits& limits = {});
Status Validate(const Plan& in, const MessageLimits& limits = {});
Status Validate(const DaemonStatus& in, const MessageLimits& limits = {});
Status Validate(const EStop& in, const MessageLimits& limits = {});

}  // namespace pathformer
