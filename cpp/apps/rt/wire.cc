#include "wire.h"

#include <chrono>
#include <cmath>
#include <cstring>

#include "pathformer/io/lcm_auth.h"
#include "pathformer/io/lcm_codecs.h"

namespace pathformer::rt {
namespace {

const MessageLimits kLimits{};

bool Finite3(const double* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

Status Bad(const char* type, const std::string& what) {
  return InvalidArgument(std::string(type) + ": " + what);
}

template <typename M>
Status SignLcm(M* m, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes) {
  return pathformer::SignLcm(m, signer, channel, NowUtime(), bytes);
}

}  // namespace

const char* StateName(State s) {
  switch (s) {
    case State::kIdle: return "idle";
    case State::kPlanning: return "planning";
    case State::kExecuting: return "executing";
    case State::kStoppedEstop: return "stopped_estop";
    case State::kStoppedStale: return "stopped_stale_state";
    case State::kError: return "error";
  }
  return "unknown";
}

const char* ResultName(Result r) {
  switch (r) {
    case Result::kPending: return "pending";
    case Result::kOk: return "ok";
    case Result::kFailed: return "failed";
    case Result::kRejected: return "rejected";
  }
  return "unknown";
}

AuthReason VerifyAuth(const AuthFields& auth, const uint8_t* data, size_t size, const std::string& channel,
                      AuthVerifier* verifier, int64_t now_utime) {
  // One scratch buffer per thread: the receive thread verifies without allocating once warm.
  thread_local std::vector<uint8_t> scratch;
  return VerifyLcmAuth(auth, data, size, channel, verifier, now_utime, &scratch);
}

int64_t NowUtime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

Status DecodeJointState(const uint8_t* data, size_t size, JointStateMsg* out) {
  pathformer_lcm::joint_state_t scratch;
  JointState js;
  Status s = DecodeMessage(data, size, &scratch, &js, kLimits);
  if (!s.ok()) return s;
  out->utime = js.utime;
  for (int i = 0; i < 6; ++i) {
    out->q[i] = js.position_rad[i];
    out->qd[i] = js.velocity_rad_s[i];
  }
  out->gripper_closed = js.gripper_closed;
  out->gripper_width_m = js.gripper_width_m;
  out->holding_label = js.holding_label;
  return Status::Ok();
}

Status DecodeTask(const uint8_t* data, size_t size, TaskMsg* out) {
  pathformer_lcm::task_request_t m;
  Status s = ParseLcm(data, size, &m, kLimits);
  if (!s.ok()) return s;
  const char* T = "task_request_t";
  if (m.request_id <= 0) return Bad(T, "request_id must be > 0");
  if (m.primitive < kPrimParse || m.primitive > kPrimPickPlace) return Bad(T, "unknown primitive " + std::to_string(m.primitive));
  if (m.instruction.size() > kLimits.max_string_bytes) return Bad(T, "instruction too long");
  if (m.primitive == kPrimParse && m.instruction.empty()) return Bad(T, "empty instruction");
  if (!Finite3(m.target_mm)) return Bad(T, "target_mm is not finite");
  for (double v : m.target_mm) {
    if (std::abs(v) > kLimits.max_abs_target_mm) return Bad(T, "target_mm beyond +-2000 mm");
  }
  if (m.decoder != "greedy" && m.decoder != "beam" && m.decoder != "wide_beam") {
    return Bad(T, "decoder must be greedy, beam or wide_beam, not '" + m.decoder + "'");
  }
  if (m.beam_width < 1 || m.beam_width > kLimits.max_beam_width) return Bad(T, "beam_width out of range");
  out->request_id = m.request_id;
  out->instruction = m.instruction;
  out->primitive = m.primitive;
  out->target_mm = Eigen::Vector3d(m.target_mm[0], m.target_mm[1], m.target_mm[2]);
  out->beam = m.decoder == "beam";
  out->wide_beam = m.decoder == "wide_beam";
  out->beam_width = m.beam_width;
  out->preempt = m.preempt;
  out->auth = AuthFieldsOf(m.auth);
  return Status::Ok();
}

Status DecodeDetections(const uint8_t* data, size_t size, std::vector<DetectionMsg>* out) {
  pathformer_lcm::detections_t m;
  Status s = ParseLcm(data, size, &m, kLimits);
  if (!s.ok()) return s;
  const char* T = "detections_t";
  if (m.n_detections < 0 || m.n_detections > kLimits.max_detections) return Bad(T, "n_detections out of range");
  out->clear();
  for (const auto& d : m.detections) {
    if (d.label.empty() || d.label.size() > kLimits.max_string_bytes) return Bad(T, "bad label");
    if (!Finite3(d.position_m) || !Finite3(d.size_m)) return Bad(T, "non-finite box of '" + d.label + "'");
    for (int a = 0; a < 3; ++a) {
      if (d.size_m[a] < 0 || std::abs(d.position_m[a]) > kLimits.max_abs_position_m) return Bad(T, "box of '" + d.label + "' out of range");
    }
    if (!(d.confidence >= 0.0f && d.confidence <= 1.0f)) return Bad(T, "confidence outside [0, 1]");
    if (d.colour.size() > kLimits.max_string_bytes) return Bad(T, "colour of '" + d.label + "' too long");
    DetectionMsg o;
    o.label = d.label;
    o.position_m = Eigen::Vector3d(d.position_m[0], d.position_m[1], d.position_m[2]);
    o.size_m = Eigen::Vector3d(d.size_m[0], d.size_m[1], d.size_m[2]);
    o.confidence = d.confidence;
    o.colour = d.colour;
    out->push_back(std::move(o));
  }
  return Status::Ok();
}

Status DecodeDepth(const uint8_t* data, size_t size, DepthMsg* out) {
  pathformer_lcm::depth_frame_t m;
  Status s = ParseLcm(data, size, &m, kLimits);
  if (!s.ok()) return s;
  const char* T = "depth_frame_t";
  if (m.width < 1 || m.height < 1 || m.width > kLimits.max_depth_side_px || m.height > kLimits.max_depth_side_px ||
      static_cast<int64_t>(m.width) * m.height > kLimits.max_depth_pixels) {
    return Bad(T, "image size " + std::to_string(m.width) + "x" + std::to_string(m.height) + " beyond the frame cap");
  }
  if (m.encoding != 0 && m.encoding != 1) return Bad(T, "unknown encoding");
  const int64_t bpp = m.encoding == 0 ? 2 : 4;
  if (static_cast<int64_t>(m.data_size) != static_cast<int64_t>(m.width) * m.height * bpp ||
      m.data.size() != static_cast<size_t>(m.data_size)) {
    return Bad(T, "data_size does not match width * height * bytes per pixel");
  }
  if (!(std::isfinite(m.fx) && m.fx > 0 && std::isfinite(m.fy) && m.fy > 0 && std::isfinite(m.cx) && std::isfinite(m.cy))) {
    return Bad(T, "bad intrinsics");
  }
  const double* q = m.T_base_camera_quaternion_xyzw;
  if (!Finite3(m.T_base_camera_position_m) || !std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2]) ||
      !std::isfinite(q[3])) {
    return Bad(T, "non-finite camera pose");
  }
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(n - 1.0) > kLimits.quaternion_norm_tol) return Bad(T, "camera quaternion is not unit");
  out->utime = m.utime;
  out->width = m.width;
  out->height = m.height;
  out->float32_m = m.encoding == 1;
  out->fx = m.fx; out->fy = m.fy; out->cx = m.cx; out->cy = m.cy;
  const Eigen::Quaterniond quat(q[3] / n, q[0] / n, q[1] / n, q[2] / n);
  out->T_base_camera = Eigen::Isometry3d::Identity();
  out->T_base_camera.linear() = quat.toRotationMatrix();
  out->T_base_camera.translation() =
      Eigen::Vector3d(m.T_base_camera_position_m[0], m.T_base_camera_position_m[1], m.T_base_camera_position_m[2]);
  if (m.color_encoding != pathformer_lcm::depth_frame_t::COLOR_NONE &&
      m.color_encoding != pathformer_lcm::depth_frame_t::COLOR_RGB8) {
    return Bad(T, "unknown color_encoding");
  }
  const int64_t color_bytes =
      m.color_encoding == pathformer_lcm::depth_frame_t::COLOR_RGB8 ? static_cast<int64_t>(m.width) * m.height * 3 : 0;
  if (static_cast<int64_t>(m.color_data_size) != color_bytes || m.color_data.size() != static_cast<size_t>(color_bytes)) {
    return Bad(T, "color_data_size does not match the aligned RGB8 image (width * height * 3, or 0 without colour)");
  }
  out->data.assign(reinterpret_cast<const uint8_t*>(m.data.data()),
                   reinterpret_cast<const uint8_t*>(m.data.data()) + m.data.size());
  out->rgb.assign(reinterpret_cast<const uint8_t*>(m.color_data.data()),
                  reinterpret_cast<const uint8_t*>(m.color_data.data()) + m.color_data.size());
  return Status::Ok();
}

Status DecodeEStop(const uint8_t* data, size_t size, EStopMsg* out) {
  pathformer_lcm::estop_t scratch;
  EStop e;
  Status s = DecodeMessage(data, size, &scratch, &e, kLimits);
  if (!s.ok()) return s;
  out->engage = e.engage;
  out->source = e.source;
  out->auth = AuthFieldsOf(scratch.auth);
  return Status::Ok();
}

Status EncodeStatus(const StatusOut& in, std::vector<uint8_t>* bytes) {
  DaemonStatus d;
  d.utime = NowUtime();
  d.state = static_cast<DaemonState>(in.state);
  d.request_id = in.request_id;
  d.result = static_cast<RequestResult>(in.result);
  d.error_message = in.error_message.substr(0, kLimits.max_string_bytes);
  d.log = in.log.substr(0, kLimits.max_string_bytes);
  pathformer_lcm::status_t m;
  Status s = ToLcm(d, &m, kLimits);
  if (!s.ok()) return s;
  *bytes = SerializeLcm(m);
  return bytes->empty() ? Internal("status_t encoding failed") : Status::Ok();
}

Status EncodeDetections(const std::vector<DetectionMsg>& in, int64_t utime, std::vector<uint8_t>* bytes) {
  Detections d;
  d.utime = utime;
  d.detections.reserve(in.size());
  for (const DetectionMsg& x : in) {
    d.detections.push_back({x.label, x.position_m, x.size_m, static_cast<float>(x.confidence), x.colour});
  }
  pathformer_lcm::detections_t m;
  Status s = ToLcm(d, &m, kLimits);
  if (!s.ok()) return s;
  *bytes = SerializeLcm(m);
  return bytes->empty() ? Internal("detections_t encoding failed") : Status::Ok();
}

Status EncodePlan(const PlanOut& in, std::vector<uint8_t>* bytes) {
  Plan p;
  p.utime = NowUtime();
  p.request_id = in.request_id;
  p.cells = in.cells;
  p.phases = in.phases;
  p.waypoints_m = in.waypoints_m;
  p.used_fallback = in.used_fallback;
  pathformer_lcm::plan_t m;
  Status s = ToLcm(p, &m, kLimits);
  if (!s.ok()) return s;
  *bytes = SerializeLcm(m);
  return bytes->empty() ? Internal("plan_t encoding failed") : Status::Ok();
}

Status EncodeCommand(const CommandOut& in, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes) {
  JointCommand c;
  c.utime = in.utime > 0 ? in.utime : NowUtime();
  c.seq = in.seq;
  for (int i = 0; i < 6; ++i) {
    c.position_rad[i] = in.q[i];
    c.velocity_rad_s[i] = in.qd[i];
  }
  c.gripper = static_cast<GripperCommand>(in.gripper);
  pathformer_lcm::joint_command_t m;
  Status s = ToLcm(c, &m, kLimits);
  if (!s.ok()) return s;
  return SignLcm(&m, signer, channel, bytes);
}

Status DecodeCommand(const uint8_t* data, size_t size, CommandOut* out, AuthFields* auth) {
  pathformer_lcm::joint_command_t scratch;
  JointCommand c;
  Status s = DecodeMessage(data, size, &scratch, &c, kLimits);
  if (!s.ok()) return s;
  out->utime = c.utime;
  out->seq = c.seq;
  for (int i = 0; i < 6; ++i) {
    out->q[i] = c.position_rad[i];
    out->qd[i] = c.velocity_rad_s[i];
  }
  out->gripper = static_cast<int>(c.gripper);
  if (auth != nullptr) *auth = AuthFieldsOf(scratch.auth);
  return Status::Ok();
}

Status EncodeTask(const TaskMsg& in, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes) {
  pathformer_lcm::task_request_t m;
  m.utime = NowUtime();
  m.request_id = in.request_id;
  m.instruction = in.instruction;
  m.primitive = static_cast<int8_t>(in.primitive);
  for (int a = 0; a < 3; ++a) m.target_mm[a] = in.target_mm[a];
  m.decoder = in.beam ? "beam" : in.wide_beam ? "wide_beam" : "greedy";
  m.beam_width = in.beam_width;
  m.preempt = in.preempt;
  Status s = SignLcm(&m, signer, channel, bytes);
  if (!s.ok()) return s;
  TaskMsg check;
  return DecodeTask(bytes->data(), bytes->size(), &check);
}

Status EncodeEStop(const EStopMsg& in, AuthSigner* signer, const std::string& channel, std::vector<uint8_t>* bytes) {
  EStop e;
  e.utime = NowUtime();
  e.engage = in.engage;
  e.source = in.source;
  pathformer_lcm::estop_t m;
  Status s = ToLcm(e, &m, kLimits);
  if (!s.ok()) return s;
  return SignLcm(&m, signer, channel, bytes);
}

Status DecodeStatus(const uint8_t* data, size_t size, StatusOut* out, int64_t* utime) {
  pathformer_lcm::status_t scratch;
  DaemonStatus d;
  Status s = DecodeMessage(data, size, &scratch, &d, kLimits);
  if (!s.ok()) return s;
  out->state = static_cast<State>(d.state);
  out->request_id = d.request_id;
  out->result = static_cast<Result>(d.result);
  out->error_message = d.error_message;
  out->log = d.log;
  if (utime != nullptr) *utime = d.utime;
  return Status::Ok();
}

Status DecodePlan(const uint8_t* data, size_t size, PlanOut* out) {
  pathformer_lcm::plan_t scratch;
  Plan p;
  Status s = DecodeMessage(data, size, &scratch, &p, kLimits);
  if (!s.ok()) return s;
  out->request_id = p.request_id;
  out->cells = p.cells;
  out->phases = p.phases;
  out->waypoints_m = p.waypoints_m;
  out->used_fallback = p.used_fallback;
  return Status::Ok();
}

}  // namespace pathformer::rt
