// The daemon's view of the bus messages, decoded and validated by pathformer_lcm_io.
//
// Why a separate set of structs: pathformer/io/messages.h and the core headers both define
// pathformer::TaskRequest / Detection / DepthFrame (different types with the same names), so no
// translation unit may include both. wire.cc is the only daemon unit that includes the LCM
// codecs; everything else sees these rt:: structs. The conflicting message types are never
// instantiated there either (their generated forms are decoded and checked field by field), so
// the two definitions cannot meet in the linked binary.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/security/message_auth.h"

namespace pathformer::rt {

using Vec6 = Eigen::Matrix<double, 6, 1>;

struct JointStateMsg {
  int64_t utime = 0;
  Vec6 q = Vec6::Zero(), qd = Vec6::Zero();
  bool gripper_closed = false;
  double gripper_width_m = 0.0;
  std::string holding_label;
};

struct TaskMsg {
  int64_t request_id = 0;
  std::string instruction;
  int primitive = 0;  // task_request_t PRIMITIVE_*
  Eigen::Vector3d target_mm = Eigen::Vector3d::Zero();
  bool beam = false;
  int beam_width = 1;
  bool wide_beam = false;  // decoder "wide_beam" (then beam is false)
  bool preempt = false;
  AuthFields auth;  // as received (decoders fill it; VerifyAuth judges it)
};
enum : int { kPrimParse = 0, kPrimReach = 1, kPrimPick = 2, kPrimPlace = 3, kPrimPickPlace = 4 };

struct DetectionMsg {
  std::string label;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  double confidence = 0.0;
  std::string colour;  // detection_t.colour: a colour name of objects.json; "" unknown
};

// A depth frame as it travelled: raw pixel bytes (uint16 mm or float32 m, little-endian).
struct DepthMsg {
  int64_t utime = 0;
  int width = 0, height = 0;
  bool float32_m = false;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  std::vector<uint8_t> data;
  std::vector<uint8_t> rgb;  // aligned RGB8 (width * height * 3), empty when the frame has no colour
};

struct EStopMsg {
  bool engage = true;
  std::string source;
  AuthFields auth;  // as received; required to clear
};

// status_t STATE_* / RESULT_*.
enum class State : int8_t { kIdle = 0, kPlanning = 1, kExecuting = 2, kStoppedEstop = 3, kStoppedStale = 4, kError = 5 };
enum class Result : int8_t { kPending = 0, kOk = 1, kFailed = 2, kRejected = 3 };
const char* StateName(State s);
const char* ResultName(Result r);

struct StatusOut {
  State state = State::kIdle;
  int64_t request_id = 0;
  Result result = Result::kPending;
  std::string error_message;
  std::string log;
};

struct PlanOut {
  int64_t request_id = 0;
  std::vector<std::array<int, 3>> cells;
  std::vector<std::string> phases;  // one per cell
  std::vector<Eigen::Vector3d> waypoints_m;
  bool used_fallback = false;
};

struct CommandOut {
  int64_t utime = 0;
  int64_t seq = 0;
  Vec6 q = Vec6::Zero(), qd = Vec6::Zero();
  int gripper = 0;  // joint_command_t GRIPPER_*: 0 hold, 1 open, 2 close
};

int64_t NowUtime();

// Authentication (proto_lcm/auth_t.lcm). `auth` is the last field of every message that carries it
// and `tag` the last field of auth_t, so the tag is the encoding's last 32 bytes: the signed bytes
// are the received bytes with those zeroed (checked by the wire tests against a re-encoding).
// VerifyAuth judges a message whose fields a decoder filled; data/size are its received bytes.
AuthReason VerifyAuth(const AuthFields& auth, const uint8_t* data, size_t size, const std::string& channel,
                      AuthVerifier* verifier, int64_t now_utime);
// Largest encoding accepted on a command channel before any decoding ("oversized" beyond it).
constexpr size_t kMaxCommandBytes = 8192;

// Decoders: bytes -> validated struct; errors name the type and field.
Status DecodeJointState(const uint8_t* data, size_t size, JointStateMsg* out);
Status DecodeTask(const uint8_t* data, size_t size, TaskMsg* out);
Status DecodeDetections(const uint8_t* data, size_t size, std::vector<DetectionMsg>* out);
Status DecodeDepth(const uint8_t* data, size_t size, DepthMsg* out);
Status DecodeEStop(const uint8_t* data, size_t size, EStopMsg* out);

// Encoders: validated like everything put on the bus; an invalid struct is an error, not bytes.
Status EncodeStatus(const StatusOut& in, std::vector<uint8_t>* bytes);
Status EncodeDetections(const std::vector<DetectionMsg>& in, int64_t utime, std::vector<uint8_t>* bytes);
Status EncodePlan(const PlanOut& in, std::vector<uint8_t>* bytes);
// signer null: unsigned (receivers reject it as unauthenticated). channel: the channel the bytes
// will be published on (part of the tag).
Status EncodeCommand(const CommandOut& in, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes);

// For pathformer_cmd and tests.
Status EncodeTask(const TaskMsg& in, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes);
Status EncodeEStop(const EStopMsg& in, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes);
Status DecodeCommand(const uint8_t* data, size_t size, CommandOut* out, AuthFields* auth);
Status DecodeStatus(const uint8_t* data, size_t size, StatusOut* out, int64_t* utime = nullptr);
Status DecodePlan(const uint8_t* data, size_t size, PlanOut* out);

}  // namespace pathformer::rt
