#include "rt_config.h"

#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "pathformer_lcm/depth_frame_t.hpp"
#include "pathformer_lcm/detections_t.hpp"
#include "pathformer_lcm/estop_t.hpp"
#include "pathformer_lcm/joint_command_t.hpp"
#include "pathformer_lcm/joint_state_t.hpp"
#include "pathformer_lcm/plan_t.hpp"
#include "pathformer_lcm/status_t.hpp"
#include "pathformer_lcm/task_request_t.hpp"

namespace pathformer::rt {
namespace {

// Reads `key` of map `node` into *v if present, remembering it as known.
template <typename T>
Status Read(const YAML::Node& node, const char* key, std::set<std::string>* known, T* v,
            const std::string& where) {
  known->insert(key);
  const YAML::Node n = node[key];
  if (!n) return Status::Ok();
  try {
    *v = n.as<T>();
  } catch (const YAML::Exception& e) {
    return InvalidArgument(where + ": key '" + key + "': " + e.what());
  }
  return Status::Ok();
}

Status CheckUnknown(const YAML::Node& node, const std::set<std::string>& known, const std::string& where) {
  for (const auto& kv : node) {
    const std::string k = kv.first.as<std::string>();
    if (!known.count(k)) return InvalidArgument(where + ": unknown key '" + k + "'");
  }
  return Status::Ok();
}

Status LoadYaml(const std::string& path, YAML::Node* root) {
  std::ifstream in(path);
  if (!in) return NotFound("cannot read config " + path);
  try {
    *root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    return InvalidArgument(path + ": " + e.what());
  }
  if (root->IsNull()) *root = YAML::Node(YAML::NodeType::Map);
  if (!root->IsMap()) return InvalidArgument(path + ": not a YAML mapping");
  return Status::Ok();
}

#define PF_TRY(expr)            \
  do {                          \
    Status _s = (expr);         \
    if (!_s.ok()) return _s;    \
  } while (0)

// Every channel of the file: its key, where its name and type go, and the type this build's
// codecs encode / decode on it (the generated struct's own name, not a copy of it).
struct ChannelField {
  const char* key;
  std::string ChannelsConfig::*name;
  std::string ChannelsConfig::*type;
  const char* compiled_type;
};
const ChannelField kChannelFields[] = {
    {"depth_frame", &ChannelsConfig::depth_frame, &ChannelsConfig::depth_frame_type,
     pathformer_lcm::depth_frame_t::getTypeName()},
    {"joint_state", &ChannelsConfig::joint_state, &ChannelsConfig::joint_state_type,
     pathformer_lcm::joint_state_t::getTypeName()},
    {"joint_command", &ChannelsConfig::joint_command, &ChannelsConfig::joint_command_type,
     pathformer_lcm::joint_command_t::getTypeName()},
    {"task_request", &ChannelsConfig::task_request, &ChannelsConfig::task_request_type,
     pathformer_lcm::task_request_t::getTypeName()},
    {"detections", &ChannelsConfig::detections, &ChannelsConfig::detections_type,
     pathformer_lcm::detections_t::getTypeName()},
    {"perceived", &ChannelsConfig::perceived, &ChannelsConfig::perceived_type,
     pathformer_lcm::detections_t::getTypeName()},
    {"plan", &ChannelsConfig::plan, &ChannelsConfig::plan_type, pathformer_lcm::plan_t::getTypeName()},
    {"status", &ChannelsConfig::status, &ChannelsConfig::status_type, pathformer_lcm::status_t::getTypeName()},
    {"estop", &ChannelsConfig::estop, &ChannelsConfig::estop_type, pathformer_lcm::estop_t::getTypeName()},
};

// channels.<key>: a channel name (an override file's short form) or {name, type}.
Status ReadChannel(const YAML::Node& ch, const ChannelField& f, std::set<std::string>* known, ChannelsConfig* c,
                   const std::string& path) {
  known->insert(f.key);
  const YAML::Node n = ch[f.key];
  if (!n) return Status::Ok();
  const std::string where = path + " channels." + f.key;
  if (n.IsMap()) {
    std::set<std::string> kn;
    PF_TRY(Read(n, "name", &kn, &(c->*f.name), where));
    PF_TRY(Read(n, "type", &kn, &(c->*f.type), where));
    PF_TRY(CheckUnknown(n, kn, where));
  } else {
    PF_TRY(Read(ch, f.key, known, &(c->*f.name), path + " channels"));
  }
  if ((c->*f.name).empty()) return InvalidArgument(where + ": empty channel name");
  if (c->*f.type != f.compiled_type) {
    return InvalidArgument(where + ".type: '" + c->*f.type + "', but this build's codecs carry '" +
                           f.compiled_type + "' on it");
  }
  return Status::Ok();
}

}  // namespace

std::string ResolveCacheDir(const DaemonConfig& d) {
  if (!d.cache_dir.empty()) return d.cache_dir;
  if (const char* e = std::getenv("PATHFORMER_CACHE"); e != nullptr && *e != '\0') return e;
  if (const char* h = std::getenv("HOME"); h != nullptr && *h != '\0') return std::string(h) + "/.cache/pathformer";
  return "/tmp/pathformer-cache";
}

std::string DefaultConfigPath(const std::string& name) {
#ifdef PATHFORMER_SOURCE_DIR
  const std::string p = std::string(PATHFORMER_SOURCE_DIR) + "/config/" + name;
  if (std::ifstream(p)) return p;
#endif
  return "";
}

namespace {

// The loaders proper. yaml-cpp throws from more than as<T>() (operator[] on a scalar group,
// iterating a sequence, a non-scalar key), so the public functions below catch what is left.
Status LoadChannelsConfigYaml(const std::string& path, ChannelsConfig* c) {
  if (path.empty()) return Status::Ok();
  YAML::Node root;
  PF_TRY(LoadYaml(path, &root));
  std::set<std::string> k;
  PF_TRY(Read(root, "lcm_url", &k, &c->lcm_url, path));
  const char* groups[] = {"channels", "rates", "watchdog", "queue", "auth"};
  for (const char* g : groups) k.insert(g);
  PF_TRY(CheckUnknown(root, k, path));
  std::set<std::string> kc, kr, kw, kq, ka;
  const YAML::Node ch = root["channels"], r = root["rates"], w = root["watchdog"], q = root["queue"], a = root["auth"];
  if (ch) {
    if (!ch.IsMap() && !ch.IsNull()) return InvalidArgument(path + ": channels: not a mapping");
    for (const ChannelField& f : kChannelFields) PF_TRY(ReadChannel(ch, f, &kc, c, path));
    PF_TRY(CheckUnknown(ch, kc, path + " channels"));
  }
  if (r) {
    PF_TRY(Read(r, "servo_hz", &kr, &c->servo_hz, path));
    PF_TRY(Read(r, "joint_state_hz", &kr, &c->joint_state_hz, path));
    PF_TRY(Read(r, "depth_hz", &kr, &c->depth_hz, path));
    PF_TRY(Read(r, "detections_hz", &kr, &c->detections_hz, path));
    PF_TRY(Read(r, "status_hz", &kr, &c->status_hz, path));
    PF_TRY(CheckUnknown(r, kr, path + " rates"));
  }
  if (w) {
    PF_TRY(Read(w, "joint_state_timeout_ms", &kw, &c->joint_state_timeout_ms, path));
    PF_TRY(Read(w, "command_timeout_ms", &kw, &c->command_timeout_ms, path));
    PF_TRY(CheckUnknown(w, kw, path + " watchdog"));
  }
  if (q) {
    PF_TRY(Read(q, "length", &kq, &c->queue_length, path));
    PF_TRY(CheckUnknown(q, kq, path + " queue"));
  }
  if (a) {
    PF_TRY(Read(a, "window_ms", &ka, &c->auth_window_ms, path));
    PF_TRY(Read(a, "key_dir", &ka, &c->key_dir, path));
    PF_TRY(Read(a, "command_senders", &ka, &c->command_senders, path));
    PF_TRY(Read(a, "servo_senders", &ka, &c->servo_senders, path));
    PF_TRY(Read(a, "daemon_key", &ka, &c->daemon_key, path));
    PF_TRY(CheckUnknown(a, ka, path + " auth"));
  }
  if (!(c->auth_window_ms >= 1 && c->auth_window_ms <= 600000)) return InvalidArgument(path + ": auth.window_ms outside [1, 600000]");
  if (c->command_senders.empty() || c->servo_senders.empty() || c->daemon_key.empty()) {
    return InvalidArgument(path + ": auth.command_senders, auth.servo_senders and auth.daemon_key must not be empty");
  }
  if (!(c->servo_hz >= 10 && c->servo_hz <= 1000)) return InvalidArgument(path + ": servo_hz outside [10, 1000]");
  if (!(c->status_hz > 0 && c->status_hz <= 100)) return InvalidArgument(path + ": status_hz outside (0, 100]");
  if (!(c->joint_state_timeout_ms >= 5 && c->joint_state_timeout_ms <= 10000)) {
    return InvalidArgument(path + ": joint_state_timeout_ms outside [5, 10000]");
  }
  if (c->queue_length < 1 || c->queue_length > 1000) return InvalidArgument(path + ": queue length outside [1, 1000]");
  return Status::Ok();
}

Status LoadDaemonConfigYaml(const std::string& path, DaemonConfig* c) {
  if (path.empty()) return Status::Ok();
  YAML::Node root;
  PF_TRY(LoadYaml(path, &root));
  std::set<std::string> k;
  PF_TRY(Read(root, "model", &k, &c->model, path));
  PF_TRY(Read(root, "urdf", &k, &c->urdf, path));
  PF_TRY(Read(root, "extrinsics", &k, &c->extrinsics, path));
  PF_TRY(Read(root, "camera_serial", &k, &c->camera_serial, path));
  PF_TRY(Read(root, "omega_path", &k, &c->omega_path, path));
  PF_TRY(Read(root, "cache_dir", &k, &c->cache_dir, path));
  PF_TRY(Read(root, "journal", &k, &c->journal, path));
  const char* groups[] = {"planning", "requests", "perception", "execution", "safety"};
  for (const char* g : groups) k.insert(g);
  PF_TRY(CheckUnknown(root, k, path));
  std::set<std::string> kp, kr, ke, kx, ks;
  if (const YAML::Node n = root["planning"]) {
    PF_TRY(Read(n, "max_beam_width", &kp, &c->max_beam_width, path));
    PF_TRY(Read(n, "retry_beam_width", &kp, &c->retry_beam_width, path));
    PF_TRY(Read(n, "detour_retry_ratio", &kp, &c->detour_retry_ratio, path));
    PF_TRY(Read(n, "tcp_tolerance_m", &kp, &c->tcp_tolerance_m, path));
    PF_TRY(Read(n, "exact_step_m", &kp, &c->exact_step_m, path));
    PF_TRY(Read(n, "max_velocity_rad_s", &kp, &c->max_velocity_rad_s, path));
    PF_TRY(Read(n, "max_acceleration_rad_s2", &kp, &c->max_acceleration_rad_s2, path));
    PF_TRY(Read(n, "collision_padding_m", &kp, &c->collision_padding_m, path));
    PF_TRY(Read(n, "arm_mask", &kp, &c->arm_mask, path));
    PF_TRY(Read(n, "smooth_path", &kp, &c->smooth_path, path));
    PF_TRY(CheckUnknown(n, kp, path + " planning"));
  }
  if (const YAML::Node n = root["requests"]) {
    PF_TRY(Read(n, "queue_length", &kr, &c->request_queue_length, path));
    PF_TRY(Read(n, "preempt_by_default", &kr, &c->preempt_by_default, path));
    PF_TRY(Read(n, "max_instruction_bytes", &kr, &c->max_instruction_bytes, path));
    PF_TRY(CheckUnknown(n, kr, path + " requests"));
  }
  if (const YAML::Node n = root["perception"]) {
    PF_TRY(Read(n, "map_resolution_m", &ke, &c->map_resolution_m, path));
    PF_TRY(Read(n, "max_range_m", &ke, &c->max_range_m, path));
    PF_TRY(Read(n, "depth_stride", &ke, &c->depth_stride, path));
    PF_TRY(Read(n, "map_wait_s", &ke, &c->map_wait_s, path));
    PF_TRY(Read(n, "table_margin_m", &ke, &c->table_margin_m, path));
    PF_TRY(Read(n, "oracle_detections", &ke, &c->oracle_detections, path));
    PF_TRY(CheckUnknown(n, ke, path + " perception"));
  }
  if (const YAML::Node n = root["execution"]) {
    PF_TRY(Read(n, "gripper_wait_s", &kx, &c->gripper_wait_s, path));
    PF_TRY(Read(n, "gripper_settle_s", &kx, &c->gripper_settle_s, path));
    PF_TRY(Read(n, "reground", &kx, &c->reground, path));
    PF_TRY(Read(n, "reground_check_hz", &kx, &c->reground_check_hz, path));
    PF_TRY(Read(n, "max_replans", &kx, &c->max_replans, path));
    PF_TRY(Read(n, "detection_move_cells", &kx, &c->detection_move_cells, path));
    PF_TRY(Read(n, "blocked_wait_s", &kx, &c->blocked_wait_s, path));
    if (!(c->blocked_wait_s >= 0.0 && c->blocked_wait_s <= 60.0))
      return InvalidArgument(path + " execution: blocked_wait_s must be in [0, 60]");
    PF_TRY(Read(n, "max_regrasps", &kx, &c->max_regrasps, path));
    if (!(c->max_regrasps >= 0 && c->max_regrasps <= 5))
      return InvalidArgument(path + " execution: max_regrasps must be in [0, 5]");
    PF_TRY(CheckUnknown(n, kx, path + " execution"));
  }
  if (const YAML::Node n = root["safety"]) {
    PF_TRY(Read(n, "resume_after_states", &ks, &c->resume_after_states, path));
    PF_TRY(Read(n, "joint_limit_tolerance_rad", &ks, &c->joint_limit_tolerance_rad, path));
    PF_TRY(Read(n, "velocity_limit_scale", &ks, &c->velocity_limit_scale, path));
    PF_TRY(Read(n, "max_tracking_error_rad", &ks, &c->max_tracking_error_rad, path));
    PF_TRY(Read(n, "tracking_grace_s", &ks, &c->tracking_grace_s, path));
    PF_TRY(Read(n, "pace_lead_rad", &ks, &c->pace_lead_rad, path));
    PF_TRY(Read(n, "pace_min", &ks, &c->pace_min, path));
    PF_TRY(Read(n, "settle_max_tcp_error_m", &ks, &c->settle_max_tcp_error_m, path));
    PF_TRY(Read(n, "settle_max_joint_error_rad", &ks, &c->settle_max_joint_error_rad, path));
    PF_TRY(Read(n, "settle_final_tcp_error_m", &ks, &c->settle_final_tcp_error_m, path));
    PF_TRY(Read(n, "dry_run", &ks, &c->dry_run, path));
    PF_TRY(CheckUnknown(n, ks, path + " safety"));
  }
  if (c->max_beam_width < 1 || c->max_beam_width > 64) return InvalidArgument(path + ": max_beam_width outside [1, 64]");
  if (c->retry_beam_width < 0 || c->retry_beam_width > c->max_beam_width) return InvalidArgument(path + ": retry_beam_width outside [0, max_beam_width]");
  if (!(c->detour_retry_ratio == 0 || (c->detour_retry_ratio >= 1 && c->detour_retry_ratio <= 10))) {
    return InvalidArgument(path + ": detour_retry_ratio must be 0 (off) or in [1, 10]");
  }
  if (c->request_queue_length < 0 || c->request_queue_length > 10000) return InvalidArgument(path + ": queue_length outside [0, 10000]");
  if (!(c->tcp_tolerance_m > 0 && c->tcp_tolerance_m <= 0.01)) return InvalidArgument(path + ": tcp_tolerance_m outside (0, 0.01]");
  if (c->depth_stride < 1 || c->depth_stride > 16) return InvalidArgument(path + ": depth_stride outside [1, 16]");
  if (!(c->velocity_limit_scale > 0 && c->velocity_limit_scale <= 1)) return InvalidArgument(path + ": velocity_limit_scale outside (0, 1]");
  if (c->resume_after_states < 1) return InvalidArgument(path + ": resume_after_states must be >= 1");
  if (!(c->settle_max_tcp_error_m > 0 && c->settle_max_tcp_error_m <= 0.1)) {
    return InvalidArgument(path + ": settle_max_tcp_error_m outside (0, 0.1]");
  }
  if (!(c->settle_final_tcp_error_m > 0 && c->settle_final_tcp_error_m <= c->settle_max_tcp_error_m)) {
    return InvalidArgument(path + ": settle_final_tcp_error_m outside (0, settle_max_tcp_error_m]");
  }
  if (!(c->settle_max_joint_error_rad >= 0.003 && c->settle_max_joint_error_rad <= 1)) {
    return InvalidArgument(path + ": settle_max_joint_error_rad outside [0.003, 1]");
  }
  return Status::Ok();
}

}  // namespace

// A malformed file is a clear error, never an exception out of the loader (found by fuzzing:
// "planning: 5" made operator[] throw BadSubscript through the daemon's start).
Status LoadChannelsConfig(const std::string& path, ChannelsConfig* c) {
  *c = ChannelsConfig();
  try {
    return LoadChannelsConfigYaml(path, c);
  } catch (const YAML::Exception& e) {
    *c = ChannelsConfig();
    return InvalidArgument(path + ": " + e.what());
  }
}

Status LoadDaemonConfig(const std::string& path, DaemonConfig* c) {
  *c = DaemonConfig();
  try {
    return LoadDaemonConfigYaml(path, c);
  } catch (const YAML::Exception& e) {
    *c = DaemonConfig();
    return InvalidArgument(path + ": " + e.what());
  }
}

std::string DumpConfig(const RtConfig& cfg) {
  const DaemonConfig& d = cfg.daemon;
  const ChannelsConfig& c = cfg.channels;
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "daemon_config" << YAML::Value << (cfg.daemon_path.empty() ? "(defaults)" : cfg.daemon_path);
  e << YAML::Key << "channels_config" << YAML::Value << (cfg.channels_path.empty() ? "(defaults)" : cfg.channels_path);
  e << YAML::Key << "daemon" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "model" << YAML::Value << d.model << YAML::Key << "urdf" << YAML::Value << d.urdf;
  e << YAML::Key << "extrinsics" << YAML::Value << d.extrinsics;
  e << YAML::Key << "camera_serial" << YAML::Value << d.camera_serial;
  e << YAML::Key << "omega_path" << YAML::Value << d.omega_path << YAML::Key << "cache_dir" << YAML::Value << d.cache_dir
    << YAML::Key << "journal" << YAML::Value << d.journal;
  e << YAML::Key << "planning" << YAML::Value << YAML::BeginMap
    << YAML::Key << "max_beam_width" << YAML::Value << d.max_beam_width
    << YAML::Key << "retry_beam_width" << YAML::Value << d.retry_beam_width
    << YAML::Key << "detour_retry_ratio" << YAML::Value << d.detour_retry_ratio
    << YAML::Key << "tcp_tolerance_m" << YAML::Value << d.tcp_tolerance_m
    << YAML::Key << "exact_step_m" << YAML::Value << d.exact_step_m
    << YAML::Key << "max_velocity_rad_s" << YAML::Value << d.max_velocity_rad_s
    << YAML::Key << "max_acceleration_rad_s2" << YAML::Value << d.max_acceleration_rad_s2
    << YAML::Key << "collision_padding_m" << YAML::Value << d.collision_padding_m
    << YAML::Key << "arm_mask" << YAML::Value << d.arm_mask
    << YAML::Key << "smooth_path" << YAML::Value << d.smooth_path << YAML::EndMap;
  e << YAML::Key << "requests" << YAML::Value << YAML::BeginMap
    << YAML::Key << "queue_length" << YAML::Value << d.request_queue_length
    << YAML::Key << "preempt_by_default" << YAML::Value << d.preempt_by_default
    << YAML::Key << "max_instruction_bytes" << YAML::Value << d.max_instruction_bytes << YAML::EndMap;
  e << YAML::Key << "perception" << YAML::Value << YAML::BeginMap
    << YAML::Key << "map_resolution_m" << YAML::Value << d.map_resolution_m
    << YAML::Key << "max_range_m" << YAML::Value << d.max_range_m
    << YAML::Key << "depth_stride" << YAML::Value << d.depth_stride
    << YAML::Key << "map_wait_s" << YAML::Value << d.map_wait_s
    << YAML::Key << "table_margin_m" << YAML::Value << d.table_margin_m
    << YAML::Key << "oracle_detections" << YAML::Value << d.oracle_detections << YAML::EndMap;
  e << YAML::Key << "execution" << YAML::Value << YAML::BeginMap
    << YAML::Key << "gripper_wait_s" << YAML::Value << d.gripper_wait_s
    << YAML::Key << "gripper_settle_s" << YAML::Value << d.gripper_settle_s
    << YAML::Key << "reground" << YAML::Value << d.reground
    << YAML::Key << "reground_check_hz" << YAML::Value << d.reground_check_hz
    << YAML::Key << "max_replans" << YAML::Value << d.max_replans
    << YAML::Key << "detection_move_cells" << YAML::Value << d.detection_move_cells
    << YAML::Key << "blocked_wait_s" << YAML::Value << d.blocked_wait_s
    << YAML::Key << "max_regrasps" << YAML::Value << d.max_regrasps << YAML::EndMap;
  e << YAML::Key << "safety" << YAML::Value << YAML::BeginMap
    << YAML::Key << "resume_after_states" << YAML::Value << d.resume_after_states
    << YAML::Key << "joint_limit_tolerance_rad" << YAML::Value << d.joint_limit_tolerance_rad
    << YAML::Key << "velocity_limit_scale" << YAML::Value << d.velocity_limit_scale
    << YAML::Key << "max_tracking_error_rad" << YAML::Value << d.max_tracking_error_rad
    << YAML::Key << "tracking_grace_s" << YAML::Value << d.tracking_grace_s
    << YAML::Key << "pace_lead_rad" << YAML::Value << d.pace_lead_rad
    << YAML::Key << "pace_min" << YAML::Value << d.pace_min
    << YAML::Key << "settle_max_tcp_error_m" << YAML::Value << d.settle_max_tcp_error_m
    << YAML::Key << "settle_max_joint_error_rad" << YAML::Value << d.settle_max_joint_error_rad
    << YAML::Key << "settle_final_tcp_error_m" << YAML::Value << d.settle_final_tcp_error_m
    << YAML::Key << "dry_run" << YAML::Value << d.dry_run << YAML::EndMap;
  e << YAML::EndMap;
  e << YAML::Key << "bus" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "lcm_url" << YAML::Value << c.lcm_url;
  e << YAML::Key << "channels" << YAML::Value << YAML::BeginMap;
  for (const ChannelField& f : kChannelFields) {
    e << YAML::Key << f.key << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value
      << c.*f.name << YAML::Key << "type" << YAML::Value << c.*f.type << YAML::EndMap;
  }
  e << YAML::EndMap;
  e << YAML::Key << "rates" << YAML::Value << YAML::BeginMap
    << YAML::Key << "servo_hz" << YAML::Value << c.servo_hz
    << YAML::Key << "joint_state_hz" << YAML::Value << c.joint_state_hz
    << YAML::Key << "depth_hz" << YAML::Value << c.depth_hz
    << YAML::Key << "detections_hz" << YAML::Value << c.detections_hz
    << YAML::Key << "status_hz" << YAML::Value << c.status_hz << YAML::EndMap;
  e << YAML::Key << "watchdog" << YAML::Value << YAML::BeginMap
    << YAML::Key << "joint_state_timeout_ms" << YAML::Value << c.joint_state_timeout_ms
    << YAML::Key << "command_timeout_ms" << YAML::Value << c.command_timeout_ms << YAML::EndMap;
  e << YAML::Key << "queue" << YAML::Value << YAML::BeginMap << YAML::Key << "length" << YAML::Value
    << c.queue_length << YAML::EndMap;
  e << YAML::Key << "auth" << YAML::Value << YAML::BeginMap
    << YAML::Key << "window_ms" << YAML::Value << c.auth_window_ms
    << YAML::Key << "key_dir" << YAML::Value << c.key_dir
    << YAML::Key << "command_senders" << YAML::Value << YAML::Flow << c.command_senders
    << YAML::Key << "servo_senders" << YAML::Value << YAML::Flow << c.servo_senders
    << YAML::Key << "daemon_key" << YAML::Value << c.daemon_key << YAML::EndMap;
  e << YAML::EndMap << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

}  // namespace pathformer::rt
