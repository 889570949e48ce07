#include "pathformer/io/lcm_codecs.h"

#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <string>

namespace pathformer {
namespace {

bool Finite(double v) { return std::isfinite(v); }

template <size_t N>
std::array<double, N> ToArray(const double (&v)[N]) {
  std::array<double, N> a{};
  for (size_t i = 0; i < N; ++i) a[i] = v[i];
  return a;
}

#define PF_RETURN_IF_ERROR(expr)   \
  do {                             \
    Status _s = (expr);            \
    if (!_s.ok()) return _s;       \
  } while (0)

int BytesPerPixel(DepthEncoding e) { return e == DepthEncoding::kUint16Mm ? 2 : 4; }

// ---- wire helpers: LCM integers are big-endian; depth pixels are little-endian (see the .lcm).

uint64_t ReadBe(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}
int32_t ReadBeInt32(const uint8_t* p) { return static_cast<int32_t>(static_cast<uint32_t>(ReadBe(p, 4))); }

// First check of every ParseLcm, before any count field is read: bounds and fingerprint.
template <typename Msg>
Status CheckEnvelope(const void* data, size_t size, const Msg* msg, const char* type) {
  if (msg == nullptr) return InvalidArgument(std::string(type) + ": null output");
  if (data == nullptr) return InvalidArgument(std::string(type) + ": null buffer");
  if (size > static_cast<size_t>(std::numeric_limits<int>::max())) {
    return InvalidArgument(std::string(type) + ": message of " + std::to_string(size) + " bytes is too large");
  }
  if (size < 8) return InvalidArgument(std::string(type) + ": truncated message (" + std::to_string(size) + " bytes)");
  const int64_t hash = static_cast<int64_t>(ReadBe(static_cast<const uint8_t*>(data), 8));
  if (hash != Msg::getHash()) {
    return InvalidArgument(std::string(type) + ": fingerprint mismatch (another message type or another version of the .lcm)");
  }
  return Status::Ok();
}

// Last step of every ParseLcm: the generated decoder with its exceptions caught, and "the message
// is exactly the buffer".
template <typename Msg>
Status DecodeGenerated(const void* data, size_t size, Msg* msg, const char* type) {
  int consumed = -1;
  try {
    consumed = msg->decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& e) {
    return InvalidArgument(std::string(type) + ": malformed message (" + e.what() + ")");
  } catch (...) {
    return InvalidArgument(std::string(type) + ": malformed message");
  }
  if (consumed < 0) return InvalidArgument(std::string(type) + ": truncated or malformed message");
  if (static_cast<size_t>(consumed) != size) {
    return InvalidArgument(std::string(type) + ": " + std::to_string(size - consumed) + " trailing bytes after the message");
  }
  return Status::Ok();
}

// For types without count fields ahead of variable data (strings are bounds-checked by the
// generated decoder itself, with the length >= 1 check that proto_lcm/harden_generated.cmake adds).
template <typename Msg>
Status ParseGenerated(const void* data, size_t size, Msg* msg, const char* type) {
  PF_RETURN_IF_ERROR(CheckEnvelope(data, size, msg, type));
  return DecodeGenerated(data, size, msg, type);
}

}  // namespace

// ============================================================================ generated -> plain

Status FromLcm(const pathformer_lcm::joint_state_t& msg, JointState* out, const CodecLimits& limits) {
  out->utime = msg.utime;
  out->position_rad = ToArray(msg.position_rad);
  out->velocity_rad_s = ToArray(msg.velocity_rad_s);
  out->gripper_closed = msg.gripper_closed != 0;
  out->gripper_width_m = msg.gripper_width_m;
  out->holding_label = msg.holding_label;
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::joint_command_t& msg, JointCommand* out, const CodecLimits& limits) {
  if (msg.gripper < 0 || msg.gripper > 2) {
    return InvalidArgument("joint_command_t.gripper = " + std::to_string(msg.gripper) + " is not a GRIPPER_* value");
  }
  out->utime = msg.utime;
  out->seq = msg.seq;
  out->position_rad = ToArray(msg.position_rad);
  out->velocity_rad_s = ToArray(msg.velocity_rad_s);
  out->gripper = static_cast<GripperCommand>(msg.gripper);
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::task_request_t& msg, TaskRequest* out, const CodecLimits& limits) {
  if (msg.primitive < 0 || msg.primitive > 4) {
    return InvalidArgument("task_request_t.primitive = " + std::to_string(msg.primitive) + " is not a PRIMITIVE_* value");
  }
  if (msg.decoder == "greedy") {
    out->decoder = DecoderKind::kGreedy;
  } else if (msg.decoder == "beam") {
    out->decoder = DecoderKind::kBeam;
  } else if (msg.decoder == "wide_beam") {
    out->decoder = DecoderKind::kWideBeam;
  } else {
    return InvalidArgument("task_request_t.decoder = \"" + msg.decoder.substr(0, 64) +
                           "\" is not \"greedy\", \"beam\" or \"wide_beam\"");
  }
  out->utime = msg.utime;
  out->request_id = msg.request_id;
  out->instruction = msg.instruction;
  out->primitive = static_cast<TaskPrimitive>(msg.primitive);
  out->target_mm = Eigen::Vector3d(msg.target_mm[0], msg.target_mm[1], msg.target_mm[2]);
  out->beam_width = msg.beam_width;
  out->preempt = msg.preempt != 0;
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::depth_frame_t& msg, DepthFrame* out, const CodecLimits& limits) {
  if (msg.encoding != pathformer_lcm::depth_frame_t::ENCODING_UINT16_MM &&
      msg.encoding != pathformer_lcm::depth_frame_t::ENCODING_FLOAT32_M) {
    return InvalidArgument("depth_frame_t.encoding = " + std::to_string(msg.encoding) + " is not an ENCODING_* value");
  }
  const DepthEncoding encoding = static_cast<DepthEncoding>(msg.encoding);
  if (msg.width < 1 || msg.height < 1 || msg.width > limits.max_depth_side_px || msg.height > limits.max_depth_side_px ||
      static_cast<int64_t>(msg.width) * msg.height > limits.max_depth_pixels) {
    return InvalidArgument("depth_frame_t: image size " + std::to_string(msg.width) + "x" + std::to_string(msg.height) +
                           " is outside the frame cap");
  }
  const int64_t pixels = static_cast<int64_t>(msg.width) * msg.height;
  const int64_t expected = pixels * BytesPerPixel(encoding);
  if (msg.data_size != expected || static_cast<int64_t>(msg.data.size()) != expected) {
    return InvalidArgument("depth_frame_t: data_size " + std::to_string(msg.data_size) + " (" +
                           std::to_string(msg.data.size()) + " bytes held) but " + std::to_string(msg.width) + "x" +
                           std::to_string(msg.height) + " pixels need " + std::to_string(expected));
  }
  if (msg.color_encoding != pathformer_lcm::depth_frame_t::COLOR_NONE &&
      msg.color_encoding != pathformer_lcm::depth_frame_t::COLOR_RGB8) {
    return InvalidArgument("depth_frame_t.color_encoding = " + std::to_string(msg.color_encoding) +
                           " is not a COLOR_* value");
  }
  const int64_t color_expected = msg.color_encoding == pathformer_lcm::depth_frame_t::COLOR_RGB8 ? 3 * pixels : 0;
  if (msg.color_data_size != color_expected || static_cast<int64_t>(msg.color_data.size()) != color_expected) {
    return InvalidArgument("depth_frame_t: color_data_size " + std::to_string(msg.color_data_size) + " (" +
                           std::to_string(msg.color_data.size()) + " bytes held) but the aligned colour image of " +
                           std::to_string(msg.width) + "x" + std::to_string(msg.height) + " needs " +
                           std::to_string(color_expected));
  }
  const double* q = msg.T_base_camera_quaternion_xyzw;
  const double* t = msg.T_base_camera_position_m;
  for (int i = 0; i < 4; ++i) {
    if (!Finite(q[i])) return InvalidArgument("depth_frame_t.T_base_camera_quaternion_xyzw is not finite");
  }
  for (int i = 0; i < 3; ++i) {
    if (!Finite(t[i])) return InvalidArgument("depth_frame_t.T_base_camera_position_m is not finite");
  }
  Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);  // Eigen's constructor order is (w, x, y, z)
  if (std::abs(quat.norm() - 1.0) > limits.quaternion_norm_tol) {
    return InvalidArgument("depth_frame_t.T_base_camera_quaternion_xyzw has norm " + std::to_string(quat.norm()) +
                           ", not 1");
  }
  quat.normalize();
  out->utime = msg.utime;
  out->width = msg.width;
  out->height = msg.height;
  out->wire_encoding = encoding;
  out->intrinsics = CameraIntrinsics{msg.fx, msg.fy, msg.cx, msg.cy};
  out->T_base_camera = Eigen::Isometry3d::Identity();
  out->T_base_camera.linear() = quat.toRotationMatrix();
  out->T_base_camera.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  out->depth_m.resize(static_cast<size_t>(pixels));  // keeps its capacity across frames
  const uint8_t* src = msg.data.data();
  float* dst = out->depth_m.data();
  if (encoding == DepthEncoding::kUint16Mm) {
    for (int64_t i = 0; i < pixels; ++i) {
      const uint32_t mm = static_cast<uint32_t>(src[2 * i]) | (static_cast<uint32_t>(src[2 * i + 1]) << 8);
      dst[i] = 0.001f * static_cast<float>(mm);
    }
  } else {
    for (int64_t i = 0; i < pixels; ++i) {
      const uint32_t bits = static_cast<uint32_t>(src[4 * i]) | (static_cast<uint32_t>(src[4 * i + 1]) << 8) |
                            (static_cast<uint32_t>(src[4 * i + 2]) << 16) | (static_cast<uint32_t>(src[4 * i + 3]) << 24);
      float v;
      std::memcpy(&v, &bits, sizeof(v));
      dst[i] = (std::isfinite(v) && v > 0.0f) ? v : 0.0f;
    }
  }
  out->color_rgb8.assign(msg.color_data.begin(), msg.color_data.end());  // empty for COLOR_NONE
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::detections_t& msg, Detections* out, const CodecLimits& limits) {
  if (msg.n_detections < 0 || msg.n_detections > limits.max_detections ||
      static_cast<size_t>(msg.n_detections) != msg.detections.size()) {
    return InvalidArgument("detections_t.n_detections = " + std::to_string(msg.n_detections) +
                           " is negative, over the cap or inconsistent with the array");
  }
  out->utime = msg.utime;
  out->detections.resize(msg.detections.size());
  for (size_t i = 0; i < msg.detections.size(); ++i) {
    const pathformer_lcm::detection_t& d = msg.detections[i];
    Detection& o = out->detections[i];
    o.label = d.label;
    o.position_m = Eigen::Vector3d(d.position_m[0], d.position_m[1], d.position_m[2]);
    o.size_m = Eigen::Vector3d(d.size_m[0], d.size_m[1], d.size_m[2]);
    o.confidence = d.confidence;
    o.colour = d.colour;
  }
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::plan_t& msg, Plan* out, const CodecLimits& limits) {
  if (msg.n_cells < 0 || static_cast<size_t>(msg.n_cells) != msg.cells.size() ||
      msg.phases.size() != msg.cells.size()) {
    return InvalidArgument("plan_t.n_cells is negative or inconsistent with cells / phases");
  }
  if (msg.n_waypoints < 0 || static_cast<size_t>(msg.n_waypoints) != msg.waypoints_m.size()) {
    return InvalidArgument("plan_t.n_waypoints is negative or inconsistent with waypoints_m");
  }
  if (msg.n_cells > limits.max_plan_cells || msg.n_waypoints > limits.max_plan_waypoints) {
    return InvalidArgument("plan_t: more cells or waypoints than the cap");
  }
  out->utime = msg.utime;
  out->request_id = msg.request_id;
  out->cells.resize(msg.cells.size());
  for (size_t i = 0; i < msg.cells.size(); ++i) {
    if (msg.cells[i].size() != 3) return InvalidArgument("plan_t.cells row is not 3 long");
    out->cells[i] = Cell{msg.cells[i][0], msg.cells[i][1], msg.cells[i][2]};
  }
  out->waypoints_m.resize(msg.waypoints_m.size());
  for (size_t i = 0; i < msg.waypoints_m.size(); ++i) {
    if (msg.waypoints_m[i].size() != 3) return InvalidArgument("plan_t.waypoints_m row is not 3 long");
    out->waypoints_m[i] = Eigen::Vector3d(msg.waypoints_m[i][0], msg.waypoints_m[i][1], msg.waypoints_m[i][2]);
  }
  out->phases = msg.phases;
  out->used_fallback = msg.used_fallback != 0;
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::status_t& msg, DaemonStatus* out, const CodecLimits& limits) {
  if (msg.state < 0 || msg.state > 5) return InvalidArgument("status_t.state is not a STATE_* value");
  if (msg.result < 0 || msg.result > 3) return InvalidArgument("status_t.result is not a RESULT_* value");
  out->utime = msg.utime;
  out->state = static_cast<DaemonState>(msg.state);
  out->request_id = msg.request_id;
  out->result = static_cast<RequestResult>(msg.result);
  out->error_message = msg.error_message;
  out->log = msg.log;
  return Validate(*out, limits);
}

Status FromLcm(const pathformer_lcm::estop_t& msg, EStop* out, const CodecLimits& limits) {
  out->utime = msg.utime;
  out->engage = msg.engage != 0;
  out->source = msg.source;
  return Validate(*out, limits);
}

// ============================================================================ plain -> generated

namespace {
// The generated structs leave numbers and arrays uninitialised: a message leaves ToLcm unsigned
// (key_id "", zero counter, utime and tag), deterministic bytes that receivers reject as
// unauthenticated until the sender signs it (rt wire: SignLcm).
void ClearAuth(pathformer_lcm::auth_t* a) {
  a->key_id.clear();
  a->counter = 0;
  a->utime = 0;
  std::memset(a->tag, 0, sizeof(a->tag));
}
}  // namespace

Status ToLcm(const JointState& in, pathformer_lcm::joint_state_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  for (int i = 0; i < kNumArmJoints; ++i) {
    msg->position_rad[i] = in.position_rad[i];
    msg->velocity_rad_s[i] = in.velocity_rad_s[i];
  }
  msg->gripper_closed = in.gripper_closed ? 1 : 0;
  msg->gripper_width_m = in.gripper_width_m;
  msg->holding_label = in.holding_label;
  return Status::Ok();
}

Status ToLcm(const JointCommand& in, pathformer_lcm::joint_command_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->seq = in.seq;
  for (int i = 0; i < kNumArmJoints; ++i) {
    msg->position_rad[i] = in.position_rad[i];
    msg->velocity_rad_s[i] = in.velocity_rad_s[i];
  }
  msg->gripper = static_cast<int8_t>(in.gripper);
  ClearAuth(&msg->auth);
  return Status::Ok();
}

Status ToLcm(const TaskRequest& in, pathformer_lcm::task_request_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->request_id = in.request_id;
  msg->instruction = in.instruction;
  msg->primitive = static_cast<int8_t>(in.primitive);
  for (int i = 0; i < 3; ++i) msg->target_mm[i] = in.target_mm[i];
  msg->decoder = in.decoder == DecoderKind::kBeam ? "beam" : in.decoder == DecoderKind::kWideBeam ? "wide_beam" : "greedy";
  msg->beam_width = in.beam_width;
  msg->preempt = in.preempt ? 1 : 0;
  ClearAuth(&msg->auth);
  return Status::Ok();
}

Status ToLcm(const DepthFrame& in, pathformer_lcm::depth_frame_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->width = in.width;
  msg->height = in.height;
  msg->encoding = static_cast<int8_t>(in.wire_encoding);
  msg->fx = in.intrinsics.fx;
  msg->fy = in.intrinsics.fy;
  msg->cx = in.intrinsics.cx;
  msg->cy = in.intrinsics.cy;
  const Eigen::Quaterniond q(in.T_base_camera.linear());
  const Eigen::Vector3d t = in.T_base_camera.translation();
  const double qv[4] = {q.x(), q.y(), q.z(), q.w()};
  for (int i = 0; i < 3; ++i) msg->T_base_camera_position_m[i] = t[i];
  for (int i = 0; i < 4; ++i) msg->T_base_camera_quaternion_xyzw[i] = qv[i];
  const size_t pixels = in.depth_m.size();
  const int bpp = BytesPerPixel(in.wire_encoding);
  msg->data_size = static_cast<int32_t>(pixels * bpp);
  msg->data.resize(pixels * bpp);
  uint8_t* dst = msg->data.data();
  for (size_t i = 0; i < pixels; ++i) {
    const float d = in.depth_m[i];
    const bool valid = std::isfinite(d) && d > 0.0f;
    if (in.wire_encoding == DepthEncoding::kUint16Mm) {
      const double mm = valid ? std::round(1000.0 * d) : 0.0;
      const uint32_t v = mm > 65535.0 ? 0u : static_cast<uint32_t>(mm);
      dst[2 * i] = static_cast<uint8_t>(v & 0xff);
      dst[2 * i + 1] = static_cast<uint8_t>(v >> 8);
    } else {
      const float v = valid ? d : 0.0f;
      uint32_t bits;
      std::memcpy(&bits, &v, sizeof(bits));
      for (int b = 0; b < 4; ++b) dst[4 * i + b] = static_cast<uint8_t>((bits >> (8 * b)) & 0xff);
    }
  }
  msg->color_encoding = in.has_color() ? pathformer_lcm::depth_frame_t::COLOR_RGB8 : pathformer_lcm::depth_frame_t::COLOR_NONE;
  msg->color_data_size = static_cast<int32_t>(in.color_rgb8.size());
  msg->color_data.assign(in.color_rgb8.begin(), in.color_rgb8.end());
  return Status::Ok();
}

Status ToLcm(const Detections& in, pathformer_lcm::detections_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->n_detections = static_cast<int32_t>(in.detections.size());
  msg->detections.resize(in.detections.size());
  for (size_t i = 0; i < in.detections.size(); ++i) {
    const Detection& d = in.detections[i];
    pathformer_lcm::detection_t& o = msg->detections[i];
    o.label = d.label;
    for (int k = 0; k < 3; ++k) {
      o.position_m[k] = d.position_m[k];
      o.size_m[k] = d.size_m[k];
    }
    o.confidence = d.confidence;
    o.colour = d.colour;
  }
  return Status::Ok();
}

Status ToLcm(const Plan& in, pathformer_lcm::plan_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->request_id = in.request_id;
  msg->n_cells = static_cast<int32_t>(in.cells.size());
  msg->cells.resize(in.cells.size());
  for (size_t i = 0; i < in.cells.size(); ++i) msg->cells[i].assign(in.cells[i].begin(), in.cells[i].end());
  msg->n_waypoints = static_cast<int32_t>(in.waypoints_m.size());
  msg->waypoints_m.resize(in.waypoints_m.size());
  for (size_t i = 0; i < in.waypoints_m.size(); ++i) {
    msg->waypoints_m[i] = {in.waypoints_m[i].x(), in.waypoints_m[i].y(), in.waypoints_m[i].z()};
  }
  msg->phases = in.phases;
  msg->used_fallback = in.used_fallback ? 1 : 0;
  return Status::Ok();
}

Status ToLcm(const DaemonStatus& in, pathformer_lcm::status_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->state = static_cast<int8_t>(in.state);
  msg->request_id = in.request_id;
  msg->result = static_cast<int8_t>(in.result);
  msg->error_message = in.error_message;
  msg->log = in.log;
  return Status::Ok();
}

Status ToLcm(const EStop& in, pathformer_lcm::estop_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(Validate(in, limits));
  msg->utime = in.utime;
  msg->engage = in.engage ? 1 : 0;
  msg->source = in.source;
  ClearAuth(&msg->auth);
  return Status::Ok();
}

// ============================================================================ bytes -> generated

Status ParseLcm(const void* data, size_t size, pathformer_lcm::joint_state_t* msg, const CodecLimits&) {
  return ParseGenerated(data, size, msg, "joint_state_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::joint_command_t* msg, const CodecLimits&) {
  return ParseGenerated(data, size, msg, "joint_command_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::task_request_t* msg, const CodecLimits&) {
  return ParseGenerated(data, size, msg, "task_request_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::depth_frame_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(CheckEnvelope(data, size, msg, "depth_frame_t"));
  if (size >= kDepthFrameDataSizeOffset + 4) {
    const int64_t declared = ReadBeInt32(static_cast<const uint8_t*>(data) + kDepthFrameDataSizeOffset);
    const int64_t available = static_cast<int64_t>(size) - static_cast<int64_t>(kDepthFrameDataSizeOffset + 4);
    const int64_t cap = static_cast<int64_t>(limits.max_depth_pixels) * 4;
    if (declared < 0 || declared > available || declared > cap) {
      return InvalidArgument("depth_frame_t: data_size " + std::to_string(declared) + " is negative, beyond the " +
                             std::to_string(available) + " bytes received or over the frame cap of " +
                             std::to_string(cap) + " bytes");
    }
    // The colour block follows the depth bytes: int8 color_encoding, int32 color_data_size, bytes.
    const size_t color_size_offset = kDepthFrameDataSizeOffset + 4 + static_cast<size_t>(declared) + 1;
    if (size >= color_size_offset + 4) {
      const int64_t color_declared = ReadBeInt32(static_cast<const uint8_t*>(data) + color_size_offset);
      const int64_t color_available = static_cast<int64_t>(size) - static_cast<int64_t>(color_size_offset + 4);
      const int64_t color_cap = static_cast<int64_t>(limits.max_depth_pixels) * 3;
      if (color_declared < 0 || color_declared > color_available || color_declared > color_cap) {
        return InvalidArgument("depth_frame_t: color_data_size " + std::to_string(color_declared) +
                               " is negative, beyond the " + std::to_string(color_available) +
                               " bytes received or over the frame cap of " + std::to_string(color_cap) + " bytes");
      }
    }
  }
  return DecodeGenerated(data, size, msg, "depth_frame_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::detections_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(CheckEnvelope(data, size, msg, "detections_t"));
  if (size >= kDetectionsCountOffset + 4) {
    // Smallest encoded detection_t: two empty strings (4 + 1 bytes each), 6 doubles and a float.
    constexpr int64_t kMinDetectionBytes = 5 + 6 * 8 + 4 + 5;
    const int64_t n = ReadBeInt32(static_cast<const uint8_t*>(data) + kDetectionsCountOffset);
    const int64_t available = static_cast<int64_t>(size) - static_cast<int64_t>(kDetectionsCountOffset + 4);
    if (n < 0 || n > limits.max_detections || n * kMinDetectionBytes > available) {
      return InvalidArgument("detections_t: n_detections " + std::to_string(n) +
                             " is negative, over the cap or longer than the message");
    }
  }
  return DecodeGenerated(data, size, msg, "detections_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::plan_t* msg, const CodecLimits& limits) {
  PF_RETURN_IF_ERROR(CheckEnvelope(data, size, msg, "plan_t"));
  if (size >= kPlanCellsCountOffset + 4) {
    const uint8_t* p = static_cast<const uint8_t*>(data);
    const int64_t n_cells = ReadBeInt32(p + kPlanCellsCountOffset);
    // Each cell costs 12 bytes in cells and at least 5 in phases.
    const int64_t after_cells = static_cast<int64_t>(kPlanCellsCountOffset + 4) + 12 * n_cells;
    if (n_cells < 0 || n_cells > limits.max_plan_cells || after_cells + 4 + 5 * n_cells + 1 > static_cast<int64_t>(size)) {
      return InvalidArgument("plan_t: n_cells " + std::to_string(n_cells) + " is negative, over the cap or longer than the message");
    }
    const int64_t n_waypoints = ReadBeInt32(p + after_cells);
    if (n_waypoints < 0 || n_waypoints > limits.max_plan_waypoints ||
        after_cells + 4 + 24 * n_waypoints + 5 * n_cells + 1 > static_cast<int64_t>(size)) {
      return InvalidArgument("plan_t: n_waypoints " + std::to_string(n_waypoints) +
                             " is negative, over the cap or longer than the message");
    }
  }
  return DecodeGenerated(data, size, msg, "plan_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::status_t* msg, const CodecLimits&) {
  return ParseGenerated(data, size, msg, "status_t");
}

Status ParseLcm(const void* data, size_t size, pathformer_lcm::estop_t* msg, const CodecLimits&) {
  return ParseGenerated(data, size, msg, "estop_t");
}

#undef PF_RETURN_IF_ERROR

}  // namespace pathformer
