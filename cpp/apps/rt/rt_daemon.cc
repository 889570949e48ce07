#include "rt_daemon.h"

#include <algorithm>
#include <limits>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sys/stat.h>

#include <octomap/OcTree.h>

#include "log.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/kinematics/workspace_mask.h"
#include "pathformer/perception/depth_frame.h"
#include "pathformer/perception/extrinsics.h"
#include "pathformer/perception/lattice_occupancy.h"
#include "pathformer/perception/occupancy_map.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/planning/planner.h"
#include "pathformer/policy/embedded_model.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/tasks/instruction.h"
#include "pathformer/tasks/task_builder.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer::rt {
namespace {

int64_t SteadyUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string Mm(const Eigen::Vector3d& p) {
  char b[96];
  std::snprintf(b, sizeof(b), "%.0f %.0f %.0f", p.x(), p.y(), p.z());
  return b;
}

std::string CacheDir(const DaemonConfig& d) {
  if (!d.cache_dir.empty()) return d.cache_dir;
  if (const char* e = std::getenv("PATHFORMER_CACHE")) return e;
  if (const char* h = std::getenv("HOME")) return std::string(h) + "/.cache/pathformer";
  return "/tmp/pathformer-cache";
}

}  // namespace

Daemon::Daemon() = default;

Daemon::~Daemon() {
  shutdown_ = true;
  cv_.notify_all();
  depth_cv_.notify_all();
  bus_.Stop();
  for (std::thread* t : {&perception_thread_, &worker_thread_, &safety_thread_}) {
    if (t->joinable()) t->join();
  }
}

Status Daemon::Init(const RtConfig& config) {
  cfg_ = config;
  const DaemonConfig& d = cfg_.daemon;
  const std::string urdf = d.urdf.empty() ? std::string(PATHFORMER_DEFAULT_URDF) : d.urdf;
  model_ = std::make_unique<RobotModel>();
  Status s = RobotModel::Load(urdf, model_.get());
  if (!s.ok()) return s;
  ik_ = std::make_unique<IkSolver>(*model_);
  CollisionChecker::Config cc;
  cc.urdf_path = urdf;
  cc.padding_m = d.collision_padding_m;
  if (!(s = CollisionChecker::Create(cc, &checker_)).ok()) return s;
  TrajectoryTimer::Config tc;
  tc.urdf_path = urdf;
  tc.servo_rate_hz = cfg_.channels.servo_hz;
  tc.max_velocity_rad_s = Vector6d::Constant(d.max_velocity_rad_s);
  tc.max_acceleration_rad_s2 = Vector6d::Constant(d.max_acceleration_rad_s2);
  if (!(s = TrajectoryTimer::Create(tc, &timer_)).ok()) return s;

  OnnxPolicy::Config pc;
  pc.max_batch = d.max_beam_width;
  if (d.model.empty()) {
    const EmbeddedBytes b = EmbeddedModelBytes();
    s = OnnxPolicy::LoadFromBytes(b.data, b.size, pc, &policy_);
  } else {
    s = OnnxPolicy::LoadFromFile(d.model, pc, &policy_);
  }
  if (!s.ok()) return Status(s.code(), "model " + (d.model.empty() ? std::string(EmbeddedModelSource()) : d.model) + ": " + s.message());
  decoders_[0] = std::make_unique<LatticeDecoder>(policy_.get(), RuntimeDecoderConfig(LatticeDecoder::Mode::kGreedy));
  if (d.retry_beam_width > 0) {
    retry_decoder_ = std::make_unique<LatticeDecoder>(policy_.get(), RetryBeamConfig(d.retry_beam_width));
  }
  const LatticeSpec spec = policy_->info().lattice;
  astar_ = std::make_unique<AStarPlanner>(spec);
  if (!(s = JointSpacePlanner::Create(*model_, checker_.get(), spec, JointSpacePlanner::Config(), &joint_)).ok()) return s;

  // Omega: the given dump, else the cache, else computed once (and cached).
  WorkspaceMask mask;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string cache = CacheDir(d) + "/omega_cpp_" + std::to_string(spec.num_cells()) + ".bin";
  if (!d.omega_path.empty()) {
    if (!(s = WorkspaceMask::LoadRaw(d.omega_path, spec, &mask)).ok()) return s;
  } else if (!WorkspaceMask::LoadRaw(cache, spec, &mask).ok()) {
    if (!(s = WorkspaceMask::Compute(*model_, spec, WorkspaceMask::Config(), &mask)).ok()) return s;
    ::mkdir(CacheDir(d).c_str(), 0755);
    std::ofstream out(cache, std::ios::binary);
    out.write(reinterpret_cast<const char*>(mask.flat().data()), static_cast<std::streamsize>(mask.flat().size()));
  }
  omega_ = mask.flat();
  LogLine("info", "omega").kv("cells", mask.count()).kv("ms", std::chrono::duration<double, std::milli>(
                                                               std::chrono::steady_clock::now() - t0).count());

  OccupancyMap::Config mc;
  mc.resolution_m = d.map_resolution_m;
  mc.max_range_m = d.max_range_m;
  mc.stride = d.depth_stride;
  mc.table_margin_m = d.table_margin_m;
  if (!(s = OccupancyMap::Create(mc, &map_)).ok()) return s;
  if (!(s = LatticeOccupancy::Create(spec, LatticeOccupancy::Config(), &lattice_occ_)).ok()) return s;
  if (!(s = lattice_occ_->SetOmega(omega_)).ok()) return s;
  if (!d.extrinsics.empty()) {
    if (!(s = LoadExtrinsics(d.extrinsics, &T_base_camera_override_)).ok()) return s;
    have_extrinsics_ = true;
  }
  snapshot_.free = std::make_shared<const std::vector<uint8_t>>(omega_);
  snapshot_.version = 0;

  const ChannelsConfig& c = cfg_.channels;
  if (!(s = bus_.Open(c.lcm_url)).ok()) return s;
  const int q = c.queue_length;
  struct Sub {
    std::string ch;
    int cap;
    void (Daemon::*fn)(const uint8_t*, size_t);
  };
  const Sub subs[] = {{c.joint_state, q, &Daemon::OnJointState},
                      {c.depth_frame, 2, &Daemon::OnDepth},
                      {c.detections, q, &Daemon::OnDetections},
                      {c.task_request, 512, &Daemon::OnTask},
                      {c.estop, 64, &Daemon::OnEStop}};
  for (const Sub& sub : subs) {
    auto fn = sub.fn;
    s = bus_.Subscribe(sub.ch, sub.cap, [this, fn](const uint8_t* data, size_t size, int64_t recv_utime) {
      last_recv_utime_ = recv_utime;
      (this->*fn)(data, size);
    });
    if (!s.ok()) return s;
  }
  LogLine("info", "init").str("url", c.lcm_url).kv("servo_hz", c.servo_hz)
      .str("model", d.model.empty() ? EmbeddedModelSource() : d.model).str("urdf", urdf);
  return Status::Ok();
}

// ------------------------------------------------------------------------------ receive thread

void Daemon::Malformed(const char* channel, const Status& s) {
  counters_.malformed++;
  LogLine("warn", "malformed").kv("channel", channel).str("error", s.message());
  PublishStatus(0, Result::kRejected, std::string("malformed ") + channel + ": " + s.message(), "dropped");
}

void Daemon::OnJointState(const uint8_t* data, size_t size) {
  JointStateMsg js;
  Status s = DecodeJointState(data, size, &js);
  if (s.ok() && !model_->WithinLimits(js.q, -0.02)) s = OutOfRange("joint_state_t: position outside the URDF limits");
  if (!s.ok()) return Malformed("joint_state", s);
  std::lock_guard<std::mutex> lock(m_);
  js_ = js;
  have_js_ = true;
  // Age from LCM's socket timestamp, not from when this thread got to the message: a backlog in
  // the receive thread must not hide a dead publisher.
  const int64_t backlog_us = std::clamp<int64_t>(NowUtime() - last_recv_utime_, 0, 1000000);
  js_steady_us_ = SteadyUs() - backlog_us;
  js_steady_atomic_us_ = js_steady_us_;
  if (stale_) ++fresh_states_;
}

void Daemon::OnDepth(const uint8_t* data, size_t size) {
  auto msg = std::make_unique<DepthMsg>();
  Status s = DecodeDepth(data, size, msg.get());
  if (!s.ok()) return Malformed("depth_frame", s);
  std::lock_guard<std::mutex> lock(m_);
  if (depth_pending_) counters_.depth_dropped++;
  depth_pending_ = std::move(msg);  // only the newest frame waits: bounded memory
  depth_cv_.notify_one();
}

void Daemon::OnDetections(const uint8_t* data, size_t size) {
  std::vector<DetectionMsg> d;
  Status s = DecodeDetections(data, size, &d);
  if (!s.ok()) return Malformed("detections", s);
  std::lock_guard<std::mutex> lock(m_);
  dets_ = std::move(d);
}

void Daemon::OnTask(const uint8_t* data, size_t size) {
  TaskMsg t;
  Status s = DecodeTask(data, size, &t);
  if (s.ok() && static_cast<int>(t.instruction.size()) > cfg_.daemon.max_instruction_bytes) {
    s = InvalidArgument("instruction longer than " + std::to_string(cfg_.daemon.max_instruction_bytes) + " bytes");
  }
  if (!s.ok()) {
    counters_.rejected++;
    counters_.malformed++;
    LogLine("warn", "task_rejected").str("error", s.message());
    PublishStatus(0, Result::kRejected, "malformed task_request: " + s.message(), "");
    return;
  }
  t.preempt = t.preempt || cfg_.daemon.preempt_by_default;
  std::string reject;
  std::vector<int64_t> dropped;  // queued requests pushed out by a preempting one
  {
    std::lock_guard<std::mutex> lock(m_);
    if (estop_) {
      reject = "e-stop engaged (send clear first)";
    } else if (t.preempt) {
      // A preempting request goes first, but the queue stays bounded (a flood of --preempt
      // requests must not grow it): the newest queued ones make room.
      while (!queue_.empty() && static_cast<int>(queue_.size()) >= cfg_.daemon.request_queue_length) {
        dropped.push_back(queue_.back().request_id);
        queue_.pop_back();
      }
      queue_.push_front(t);
      if (current_request_ != 0) preempt_ = true;
    } else if (static_cast<int>(queue_.size()) >= cfg_.daemon.request_queue_length &&
               (current_request_ != 0 || !queue_.empty())) {
      reject = "busy: request queue full (" + std::to_string(queue_.size()) + ")";
    } else {
      queue_.push_back(t);
    }
  }
  for (const int64_t rid : dropped) {
    counters_.rejected++;
    PublishStatus(rid, Result::kRejected, "dropped from the full request queue by a preempting request", "");
  }
  if (!reject.empty()) {
    counters_.rejected++;
    PublishStatus(t.request_id, Result::kRejected, reject, "");
    return;
  }
  counters_.queued++;
  cv_.notify_all();
  PublishStatus(t.request_id, Result::kPending, "", "queued");
}

void Daemon::OnEStop(const uint8_t* data, size_t size) {
  EStopMsg e;
  Status s = DecodeEStop(data, size, &e);
  if (!s.ok()) return Malformed("estop", s);
  std::deque<TaskMsg> dropped;
  {
    std::lock_guard<std::mutex> lock(m_);
    if (e.engage) dropped.swap(queue_);
    estop_ = e.engage;
  }
  LogLine("warn", e.engage ? "estop_engaged" : "estop_cleared").str("source", e.source);
  for (const TaskMsg& t : dropped) PublishStatus(t.request_id, Result::kFailed, "e-stop engaged", "");
  PublishStatus(last_request_, Result::kPending, "", e.engage ? "estop engaged" : "estop cleared");
  cv_.notify_all();
}

// ------------------------------------------------------------------------------ status

State Daemon::EffectiveState() const {
  if (estop_) return State::kStoppedEstop;
  if (stale_) return State::kStoppedStale;
  std::lock_guard<std::mutex> lock(m_);
  return worker_state_;
}

void Daemon::PublishStatus(int64_t request_id, Result result, const std::string& error, const std::string& log) {
  StatusOut st;
  st.state = EffectiveState();
  st.request_id = request_id;
  st.result = result;
  st.error_message = error;
  st.log = log;
  std::vector<uint8_t> bytes;
  if (EncodeStatus(st, &bytes).ok()) bus_.Publish(cfg_.channels.status, bytes);
}

Daemon::MapSnapshot Daemon::Snapshot() const {
  std::lock_guard<std::mutex> lock(m_);
  return snapshot_;
}

bool Daemon::JointState(JointStateMsg* js, double* age_s) const {
  std::lock_guard<std::mutex> lock(m_);
  if (!have_js_) return false;
  *js = js_;
  if (age_s != nullptr) *age_s = (SteadyUs() - js_steady_us_) * 1e-6;
  return true;
}

// ------------------------------------------------------------------------------ perception

void Daemon::PerceptionLoop() {
  while (!shutdown_) {
    std::unique_ptr<DepthMsg> msg;
    {
      std::unique_lock<std::mutex> lock(m_);
      depth_cv_.wait_for(lock, std::chrono::milliseconds(100), [&] { return depth_pending_ || shutdown_; });
      if (!depth_pending_) continue;
      msg = std::move(depth_pending_);
    }
    FilterHeldObject(msg.get());
    DepthFrame f;
    f.intrinsics = {msg->width, msg->height, msg->fx, msg->fy, msg->cx, msg->cy};
    f.encoding = msg->float32_m ? DepthEncoding::kFloat32Metres : DepthEncoding::kUint16Millimetres;
    f.data = msg->data.data();
    f.size_bytes = msg->data.size();
    f.T_base_camera = have_extrinsics_ ? T_base_camera_override_ : msg->T_base_camera;
    f.utime = msg->utime;
    const auto t0 = std::chrono::steady_clock::now();
    Status s = map_->Integrate(f);
    if (s.ok()) s = lattice_occ_->Update(*map_);
    if (!s.ok()) {
      LogLine("warn", "depth_rejected").str("error", s.message());
      PublishStatus(0, Result::kRejected, "depth frame: " + s.message(), "dropped");
      continue;
    }
    if (const char* dump = std::getenv("PATHFORMER_RT_DUMP_OCCUPIED")) {
      // Debugging aid: the latest occupied mask (num_cells bytes, flat lattice order).
      std::ofstream out(dump, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(lattice_occ_->occupied().data()),
                static_cast<std::streamsize>(lattice_occ_->occupied().size()));
    }
    auto tree = std::make_shared<const octomap::OcTree>(map_->tree());
    auto free = std::make_shared<const std::vector<uint8_t>>(lattice_occ_->free());
    auto occupied = std::make_shared<const std::vector<uint8_t>>(lattice_occ_->occupied());
    const uint64_t n = ++counters_.depth_integrated;
    {
      std::lock_guard<std::mutex> lock(m_);
      snapshot_.free = free;
      snapshot_.occupied = occupied;
      snapshot_.tree = tree;
      snapshot_.version = n;
    }
    if (n == 1 || n % 100 == 0) {
      LogLine("info", "map").kv("frames", n).kv("dropped", counters_.depth_dropped.load())
          .kv("ms", std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
}

void Daemon::FilterHeldObject(DepthMsg* msg) {
  // A carried object would leave a trail of obstacles in the map (and block the very path it
  // travels): returns inside a box around the gripper are dropped while it holds something.
  JointStateMsg js;
  if (!JointState(&js, nullptr) || js.holding_label.empty()) return;
  Eigen::Isometry3d T;
  if (!model_->Forward(js.q, &T).ok()) return;
  const Eigen::Vector3d lo = T.translation() - Eigen::Vector3d(0.10, 0.10, 0.22);
  const Eigen::Vector3d hi = T.translation() + Eigen::Vector3d(0.10, 0.10, 0.06);
  const Eigen::Isometry3d& Tc = have_extrinsics_ ? T_base_camera_override_ : msg->T_base_camera;
  const int n = msg->width * msg->height;
  int dropped = 0;
  for (int i = 0; i < n; ++i) {
    double d = 0.0;
    if (msg->float32_m) {
      float v;
      std::memcpy(&v, msg->data.data() + 4 * i, 4);
      d = v;
    } else {
      uint16_t v;
      std::memcpy(&v, msg->data.data() + 2 * i, 2);
      d = v * 1e-3;
    }
    if (!(d > 0.0) || !std::isfinite(d)) continue;
    const int u = i % msg->width, v = i / msg->width;
    const Eigen::Vector3d p = Tc * Eigen::Vector3d((u - msg->cx) / msg->fx * d, (v - msg->cy) / msg->fy * d, d);
    if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) {
      std::memset(msg->data.data() + (msg->float32_m ? 4 : 2) * i, 0, msg->float32_m ? 4 : 2);
      ++dropped;
    }
  }
  (void)dropped;
}

// ------------------------------------------------------------------------------ safety

void Daemon::SafetyLoop() {
  const double timeout_s = cfg_.channels.joint_state_timeout_ms * 1e-3;
  const double heartbeat_s = 1.0 / cfg_.channels.status_hz;
  auto next_beat = std::chrono::steady_clock::now();
  bool announced_wait = false;
  while (!shutdown_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const int64_t last = js_steady_atomic_us_.load();
    const double age = last == 0 ? 1e9 : (SteadyUs() - last) * 1e-6;
    if (!stale_ && age > timeout_s) {
      stale_ = true;
      counters_.stale_events++;
      {
        std::lock_guard<std::mutex> lock(m_);
        fresh_states_ = 0;
      }
      LogLine("warn", "stale_state").kv("age_ms", age * 1e3);
      PublishStatus(current_request_, current_request_ ? Result::kFailed : Result::kPending,
                    "no joint state for " + std::to_string(static_cast<int>(age * 1e3)) + " ms", "stopped_stale_state");
      cv_.notify_all();
    } else if (stale_ && age <= timeout_s) {
      bool resume = false;
      {
        std::lock_guard<std::mutex> lock(m_);
        resume = fresh_states_ >= cfg_.daemon.resume_after_states;
      }
      if (resume) {
        stale_ = false;
        LogLine("info", "ready").kv("joint_state_age_ms", age * 1e3);
        PublishStatus(last_request_, Result::kPending, "", "joint states resumed: ready");
        cv_.notify_all();
      }
    } else if (stale_ && last == 0 && !announced_wait) {
      announced_wait = true;
      LogLine("info", "waiting_for_joint_state");
    }
    const auto now = std::chrono::steady_clock::now();
    if (now >= next_beat) {
      next_beat = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(heartbeat_s));
      PublishStatus(last_request_, Result::kPending, "", "heartbeat");
    }
  }
}

// ------------------------------------------------------------------------------ worker

Daemon::Abort Daemon::CurrentAbort() const {
  if (shutdown_) return Abort::kShutdown;
  if (estop_) return Abort::kEstop;
  const int64_t last = js_steady_atomic_us_.load();
  if (stale_ || last == 0 || (SteadyUs() - last) * 1e-3 > cfg_.channels.joint_state_timeout_ms) return Abort::kStale;
  if (preempt_) return Abort::kPreempt;
  return Abort::kNone;
}

std::string Daemon::AbortReason(Abort a) const {
  switch (a) {
    case Abort::kEstop: return "stopped: e-stop engaged";
    case Abort::kStale: return "stopped_stale_state: no joint state within " +
                               std::to_string(static_cast<int>(cfg_.channels.joint_state_timeout_ms)) + " ms";
    case Abort::kPreempt: return "preempted by a newer request";
    case Abort::kShutdown: return "daemon shutting down";
    case Abort::kSafety: return "safety limit";
    case Abort::kNone: break;
  }
  return "";
}

void Daemon::WorkerLoop() {
  while (!shutdown_) {
    TaskMsg task;
    {
      std::unique_lock<std::mutex> lock(m_);
      cv_.wait_for(lock, std::chrono::milliseconds(100), [&] {
        return shutdown_ || (!queue_.empty() && !estop_ && !stale_);
      });
      if (shutdown_ || queue_.empty() || estop_ || stale_) continue;
      task = queue_.front();
      queue_.pop_front();
      current_request_ = task.request_id;
      last_request_ = task.request_id;
      worker_state_ = State::kPlanning;
      preempt_ = false;
    }
    HandleRequest(task);
    {
      std::lock_guard<std::mutex> lock(m_);
      current_request_ = 0;
      worker_state_ = State::kIdle;
    }
  }
}

Status Daemon::SendCommand(const Vec6& q_in, const Vec6& qd_in, int gripper, int64_t utime_in) {
  // Safety: clamp round-off, refuse anything else; a refused command stops the task.
  const double tol = cfg_.daemon.joint_limit_tolerance_rad;
  Vec6 q = q_in, qd = qd_in;
  const Vec6 vmax = model_->velocity_limit_rad_s() * cfg_.daemon.velocity_limit_scale;
  for (int i = 0; i < 6; ++i) {
    if (!std::isfinite(q[i]) || !std::isfinite(qd[i])) return OutOfRange("non-finite joint command");
    if (q[i] < model_->lower_rad()[i] - tol || q[i] > model_->upper_rad()[i] + tol) {
      return OutOfRange("joint" + std::to_string(i + 1) + " command " + std::to_string(q[i]) + " rad outside its limits");
    }
    q[i] = std::clamp(q[i], model_->lower_rad()[i], model_->upper_rad()[i]);
    if (std::abs(qd[i]) > vmax[i] * 1.0001) {
      return OutOfRange("joint" + std::to_string(i + 1) + " velocity " + std::to_string(qd[i]) + " rad/s above its limit");
    }
    qd[i] = std::clamp(qd[i], -vmax[i], vmax[i]);
  }
  const int64_t now = std::max(utime_in, last_cmd_utime_ + 1);
  if (have_last_cmd_) {
    const double dt = std::max((now - last_cmd_utime_) * 1e-6, 1e-6);
    for (int i = 0; i < 6; ++i) {
      if (std::abs(q[i] - last_cmd_q_[i]) / dt > vmax[i] * 1.05 && std::abs(q[i] - last_cmd_q_[i]) > 1e-3) {
        return OutOfRange("joint" + std::to_string(i + 1) + " command jumps " +
                          std::to_string(q[i] - last_cmd_q_[i]) + " rad in " + std::to_string(dt * 1e3) + " ms");
      }
    }
  }
  CommandOut c;
  c.seq = ++seq_;
  c.utime = now;
  c.q = q;
  c.qd = qd;
  c.gripper = gripper;
  std::vector<uint8_t> bytes;
  Status s = EncodeCommand(c, &bytes);
  if (!s.ok()) return s;
  s = bus_.Publish(cfg_.channels.joint_command, bytes);
  if (!s.ok()) return s;
  counters_.commands++;
  last_cmd_q_ = q;
  last_cmd_utime_ = now;
  have_last_cmd_ = true;
  return Status::Ok();
}

Status Daemon::Settle(double max_s) {
  const double dt = 1.0 / cfg_.channels.servo_hz;
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t base_utime = std::max(NowUtime(), last_cmd_utime_ + static_cast<int64_t>(dt * 1e6));
  for (int i = 0;; ++i) {
    const Abort a = CurrentAbort();
    if (a != Abort::kNone) return FailedPrecondition(AbortReason(a));
    JointStateMsg js;
    if (JointState(&js, nullptr) && (js.q - last_cmd_q_).cwiseAbs().maxCoeff() < 0.003) return Status::Ok();
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > max_s) return Status::Ok();
    Status s = SendCommand(last_cmd_q_, Vec6::Zero(), 0, base_utime + static_cast<int64_t>(i * dt * 1e6));
    if (!s.ok()) return s;
    std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                           std::chrono::duration<double>((i + 1) * dt)));
  }
}

Status Daemon::MoveVertical(double dz_m, int64_t request_id) {
  if (std::abs(dz_m) < 1e-4) return Status::Ok();
  Eigen::Isometry3d T;
  Status s = model_->Forward(last_cmd_q_, &T);
  if (!s.ok()) return s;
  std::vector<Vector6d> q{last_cmd_q_};
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(dz_m) / 0.005)));
  for (int i = 1; i <= n; ++i) {
    Vector6d sol;
    IkSolver::Report rep;
    const Eigen::Vector3d p = T.translation() + Eigen::Vector3d(0, 0, dz_m * i / n);
    s = ik_->SolveToolDown(p, q.back(), &sol, &rep);
    if (!s.ok() || rep.pos_err_m > cfg_.daemon.tcp_tolerance_m) return NoSolution("no IK for the final approach");
    q.push_back(sol);
  }
  MotionSegment seg;
  if (!(s = timer_->Time(q, &seg.trajectory)).ok()) return s;
  bool interrupted = false;
  std::string why;
  TaskRequest none;
  return StreamSegment(seg, request_id, none, /*target_xy_m=*/nullptr, 0, &interrupted, &why);
}

Status Daemon::Gripper(int command, bool want_closed, int64_t request_id) {
  const double dt = 1.0 / cfg_.channels.servo_hz;
  const auto t0 = std::chrono::steady_clock::now();
  auto next = t0;
  bool seen = false;
  std::chrono::steady_clock::time_point seen_at;
  PublishStatus(request_id, Result::kPending, "", want_closed ? "gripper close" : "gripper open");
  const int64_t base_utime = std::max(NowUtime(), last_cmd_utime_ + static_cast<int64_t>(dt * 1e6));
  for (int i = 0;; ++i) {
    const Abort a = CurrentAbort();
    if (a != Abort::kNone) return FailedPrecondition(AbortReason(a));
    Status s = SendCommand(last_cmd_q_, Vec6::Zero(), command, base_utime + static_cast<int64_t>(i * dt * 1e6));
    if (!s.ok()) return s;
    JointStateMsg js;
    if (!seen && JointState(&js, nullptr) && js.gripper_closed == want_closed) {
      seen = true;
      seen_at = std::chrono::steady_clock::now();
    }
    const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (seen && std::chrono::duration<double>(std::chrono::steady_clock::now() - seen_at).count() >= cfg_.daemon.gripper_settle_s) break;
    if (since > cfg_.daemon.gripper_wait_s + cfg_.daemon.gripper_settle_s) {
      if (!seen) LogLine("warn", "gripper_timeout").kv("want_closed", want_closed);
      break;
    }
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(dt));
    std::this_thread::sleep_until(next);
  }
  return Status::Ok();
}

Status Daemon::BuildTask(const TaskMsg& task, const MapSnapshot& map, const JointStateMsg& js, TaskRequest* out,
                         std::vector<DetectionMsg>* dets_out, std::vector<uint8_t>* carved_free) {
  std::string text = task.instruction;
  char buf[128];
  const Eigen::Vector3d& t = task.target_mm;
  switch (task.primitive) {
    case kPrimReach:
      std::snprintf(buf, sizeof(buf), "reach %.3f %.3f %.3f", t.x(), t.y(), t.z());
      text = buf;
      break;
    case kPrimPick: text = "pick " + task.instruction; break;
    case kPrimPlace:
      std::snprintf(buf, sizeof(buf), "place at %.3f %.3f %.3f", t.x(), t.y(), t.z());
      text = buf;
      break;
    case kPrimPickPlace:
      std::snprintf(buf, sizeof(buf), " > place at %.3f %.3f %.3f", t.x(), t.y(), t.z());
      text = "pick " + task.instruction + buf;
      break;
    default: break;
  }
  Instruction ins;
  Status s = ParseInstruction(text, &ins);
  if (!s.ok()) return s;
  {
    std::lock_guard<std::mutex> lock(m_);
    *dets_out = dets_;
  }
  std::vector<Detection> dets;
  for (const DetectionMsg& d : *dets_out) {
    dets.push_back({d.label, {d.position_m.x(), d.position_m.y(), d.position_m.z()},
                    {d.size_m.x(), d.size_m.y(), d.size_m.z()}, d.confidence});
  }
  Cell start;
  MotionPlanner probe(policy_->info().lattice, nullptr, astar_.get(), ik_.get(), checker_.get(), timer_.get(), {});
  Eigen::Vector3d p_tcp;
  if (!(s = probe.CellOfJoints(js.q, &start, &p_tcp)).ok()) return s;
  {
    // The arm may rest next to an obstacle (after a grasp, or an aborted task): ground from the
    // nearest free cell, as the motion planner starts from it.
    const LatticeSpec& spec = policy_->info().lattice;
    double best = 1e9;
    const Cell c0 = start;
    for (int dx = -2; dx <= 2; ++dx)
      for (int dy = -2; dy <= 2; ++dy)
        for (int dz = -2; dz <= 2; ++dz) {
          const Cell c{c0[0] + dx, c0[1] + dy, c0[2] + dz};
          if (!spec.in_bounds(c) || (*map.free)[spec.flat(c)] == 0) continue;
          const double d = (spec.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]) - p_tcp).norm();
          if (d < best) {
            best = d;
            start = c;
          }
        }
  }
  // Depth noise on an object's top face and a container's floor reaches into the next cell up,
  // where the lattice rule puts the grasp / place cell. The detections say where the surfaces
  // are: the columns above the objects the task touches are carved free again (Omega only).
  std::vector<uint8_t> free = *map.free;
  const LatticeSpec& spec = policy_->info().lattice;
  const double res = spec.resolution_m;
  for (const Primitive& p : ins.steps) {
    const std::string label = p.kind == PrimitiveKind::kPick ? p.object : p.destination;
    if (label.empty()) continue;
    for (const Detection& d : dets) {
      if (CanonicalLabel(d.label) != label && d.label != label) continue;
      const bool container = d.label == "container";
      const double top = d.position_m[2] + d.size_m[2] / 2;
      const int z0 = container ? 1 : static_cast<int>(std::ceil((top - res / 2) / res - 1e-9)) + 1;
      const int shrink = container ? 1 : 0;
      const int x0 = static_cast<int>(std::lround((d.position_m[0] - d.size_m[0] / 2) / res)) + shrink;
      const int x1 = static_cast<int>(std::lround((d.position_m[0] + d.size_m[0] / 2) / res)) - shrink;
      const int y0 = static_cast<int>(std::lround((d.position_m[1] - d.size_m[1] / 2) / res)) + shrink;
      const int y1 = static_cast<int>(std::lround((d.position_m[1] + d.size_m[1] / 2) / res)) - shrink;
      for (int x = x0; x <= x1; ++x)
        for (int y = y0; y <= y1; ++y)
          for (int z = z0; z <= z0 + 10; ++z) {
            const Cell c{x, y, z};
            if (spec.in_bounds(c) && omega_[spec.flat(c)]) free[spec.flat(c)] = 1;
          }
    }
  }
  // The task-waypoint rule travels with the model (metadata "task_config"); defaults otherwise.
  TaskBuilderConfig builder_config;
  if (policy_ && !policy_->info().task_config_json.empty()) {
    Status tc = TaskBuilder::ConfigFromMetadata(policy_->info().task_config_json, &builder_config);
    if (!tc.ok()) return tc;
  }
  TaskBuilder builder(spec, builder_config);
  s = builder.Build(ins, dets, free, start, js.holding_label, out, map.occupied.get());
  if (s.ok()) *carved_free = std::move(free);
  return s;
}

Status Daemon::PlanFrom(const std::vector<uint8_t>& free, const std::shared_ptr<const octomap::OcTree>& tree,
                        const Vec6& q, const TaskRequest& req, int first_waypoint, const TaskMsg& task,
                        MotionPlan* plan) {
  LatticeDecoder* dec = decoders_[0].get();
  if (task.beam) {
    const int w = std::clamp(task.beam_width, 1, cfg_.daemon.max_beam_width);
    auto& slot = decoders_[w];
    if (!slot) {
      slot = std::make_unique<LatticeDecoder>(policy_.get(), RuntimeDecoderConfig(LatticeDecoder::Mode::kBeam, w));
    }
    dec = slot.get();
  }
  Status s = checker_->SetEnvironment(tree, map_->T_base_map());
  if (!s.ok()) return s;
  MotionPlanner::Config mc;
  mc.tcp_tolerance_m = cfg_.daemon.tcp_tolerance_m;
  mc.exact_step_m = cfg_.daemon.exact_step_m;
  mc.lattice.detour_ratio = cfg_.daemon.detour_retry_ratio;
  MotionPlanner planner(policy_->info().lattice, dec, astar_.get(), ik_.get(), checker_.get(), timer_.get(), mc);
  planner.SetJointFallback(joint_.get(), &omega_);
  if (!task.beam) planner.SetRetryDecoder(retry_decoder_.get());
  MotionFailure f;
  s = first_waypoint == 0 ? planner.Plan(free, q, req, plan, &f) : planner.Replan(free, q, req, first_waypoint, plan, &f);
  if (!s.ok()) return Status(s.code(), std::string(MotionFailureName(f.kind)) + ": " + s.message());
  // Geofence: every lattice cell of the plan is inside Omega.
  const LatticeSpec& spec = policy_->info().lattice;
  for (const Cell& c : plan->lattice_path) {
    if (!spec.in_bounds(c) || omega_[spec.flat(c)] == 0) {
      plan->segments.clear();
      return OutOfRange("geofence: plan leaves Omega at cell (" + std::to_string(c[0]) + ", " +
                        std::to_string(c[1]) + ", " + std::to_string(c[2]) + ")");
    }
  }
  LogLine("info", "plan").kv("request", task.request_id).kv("cells", plan->lattice_path.size())
      .kv("segments", plan->segments.size()).kv("model_success", plan->model_success)
      .kv("beam_retry", plan->used_retry).kv("detour_retry", plan->detour_retry)
      .kv("detour_retry_kept", plan->detour_retry_kept)
      .kv("used_fallback", plan->used_fallback).kv("repairs", plan->collision_repairs)
      .kv("joint_fallback_segments", plan->joint_fallback_segments)
      .kv("decode_ms", plan->decode_ms).kv("ik_ms", plan->ik_ms).kv("collision_ms", plan->collision_ms)
      .kv("duration_s", plan->duration_s());
  return Status::Ok();
}

void Daemon::PublishPlan(int64_t request_id, const MotionPlan& plan) {
  PlanOut p;
  p.request_id = request_id;
  p.used_fallback = plan.used_fallback;
  for (size_t i = 0; i < plan.lattice_path.size() && i < 8000; ++i) {
    p.cells.push_back(plan.lattice_path[i]);
    const int ph = plan.lattice_phases[i];
    p.phases.push_back(ph >= 0 && ph < static_cast<int>(kPhaseNames.size()) ? kPhaseNames[ph] : "reach");
  }
  for (const Eigen::Vector3d& w : plan.TcpWaypoints()) {
    if (p.waypoints_m.size() >= 8000) break;
    p.waypoints_m.push_back(w);
  }
  std::vector<uint8_t> bytes;
  const Status s = EncodePlan(p, &bytes);
  if (s.ok()) {
    bus_.Publish(cfg_.channels.plan, bytes);
  } else {
    LogLine("warn", "plan_not_published").str("error", s.message());
  }
}

Status Daemon::StreamSegment(const MotionSegment& seg, int64_t request_id, const TaskRequest& req,
                             const Eigen::Vector2d* target_xy_m, uint64_t map_version,
                             bool* interrupted, std::string* why) {
  *interrupted = false;
  const TimedTrajectory& tr = seg.trajectory;
  if (tr.size() == 0) return Status::Ok();
  const double dt = 1.0 / cfg_.channels.servo_hz;
  const int check_every = std::max(1, static_cast<int>(cfg_.channels.servo_hz / cfg_.daemon.reground_check_hz));
  const LatticeSpec& spec = policy_->info().lattice;
  // Re-grounding needs the segment's cells (a plain move such as the final approach has none).
  const bool has_cells = !seg.cells.empty() && seg.cells.size() == tr.waypoint_t_s.size();
  // The target is compared with where it was seen at grounding, not with the grasp cell: that
  // cell is the object's centre rounded to the 20 mm lattice (up to 14 mm off), which made a
  // 40 mm push in some directions look like 26 mm. A move of detection_move_cells lattice cells
  // changes the grasp cell, so the task is grounded again. Detection noise (sigma 3 mm per axis
  // in the twin) is far below one cell.
  const bool before_grasp = has_cells && seg.action == "grasp" && !req.target_label.empty() && target_xy_m != nullptr &&
                            target_xy_m->allFinite();
  const double moved_m = cfg_.daemon.detection_move_cells * spec.resolution_m;
  uint64_t arm_checked_version = map_version;  // the plan was checked against this map
  std::vector<Vec6> remaining_q;
  remaining_q.reserve(tr.size());
  auto t0 = std::chrono::steady_clock::now();
  const int64_t base_utime = std::max(NowUtime(), last_cmd_utime_ + static_cast<int64_t>(dt * 1e6));
  for (size_t i = 0; i < tr.size(); ++i) {
    const Abort a = CurrentAbort();
    if (a != Abort::kNone) return FailedPrecondition(AbortReason(a));
    Status s = SendCommand(tr.q[i], tr.qd[i], 0, base_utime + static_cast<int64_t>(std::llround(tr.t_s[i] * 1e6)));
    if (!s.ok()) {
      LogLine("error", "command_refused").str("error", s.message());
      return Status(s.code(), "safety: " + s.message());
    }
    // Checked from the segment's first sample on: a segment that starts after the map changed (an
    // obstacle that arrived while the gripper worked) must not run into it before the first check.
    if (has_cells && cfg_.daemon.reground && i % check_every == 0 && i + check_every < tr.size()) {
      const MapSnapshot snap = Snapshot();
      if (snap.version != map_version) {
        // Remaining waypoints of this segment ahead of the arm (not the column it is in: a held
        // object shows there).
        size_t k = 0;
        while (k + 1 < tr.waypoint_t_s.size() && tr.waypoint_t_s[k] <= tr.t_s[i]) ++k;
        const Cell here = seg.cells[k > 0 ? std::min(k - 1, seg.cells.size() - 1) : 0];
        for (size_t j = k; j < seg.cells.size(); ++j) {
          const Cell& c = seg.cells[j];
          if (std::abs(c[0] - here[0]) <= 2 && std::abs(c[1] - here[1]) <= 2) continue;
          bool action_column = false;  // the object's own surface is next to the grasp / place cells
          for (const Waypoint& w : req.waypoints) {
            if (!w.action.empty() && std::abs(c[0] - w.cell[0]) <= 1 && std::abs(c[1] - w.cell[1]) <= 1) action_column = true;
          }
          if (action_column) continue;
          if (spec.in_bounds(c) && (*snap.free)[spec.flat(c)] == 0) {
            *interrupted = true;
            *why = "path_blocked";
            LogLine("info", "path_blocked").kv("x", c[0]).kv("y", c[1]).kv("z", c[2])
                .kv("here_x", here[0]).kv("here_y", here[1]).kv("here_z", here[2]);
            return Status::Ok();
          }
        }
        // The TCP cells can stay free while an obstacle that moved in after the plan (one still
        // moving when the plan was made) touches a link or the gripper: the samples still to be
        // executed are checked against the newer map with the plan's own checker and padding,
        // except where the TCP is over the arm's own column (a held object shows there) or an
        // action column (the surfaces the task touches), as for the cells above. Each run of
        // consecutive kept samples is checked densely.
        if (snap.tree && snap.version != arm_checked_version) {
          arm_checked_version = snap.version;
          if (checker_->SetEnvironment(snap.tree, map_->T_base_map()).ok()) {
            auto excluded = [&](const Vec6& q) {
              Eigen::Isometry3d T;
              if (!model_->Forward(q, &T).ok()) return true;
              const long cx = std::lround(T.translation().x() / spec.resolution_m);
              const long cy = std::lround(T.translation().y() / spec.resolution_m);
              if (std::abs(cx - here[0]) <= 2 && std::abs(cy - here[1]) <= 2) return true;
              for (const Waypoint& w : req.waypoints) {
                if (!w.action.empty() && std::abs(cx - w.cell[0]) <= 1 && std::abs(cy - w.cell[1]) <= 1) return true;
              }
              return false;
            };
            PathReport rep;
            bool hit = false;
            remaining_q.clear();
            for (size_t j = i + 1; j <= tr.size() && !hit; ++j) {
              const bool keep = j < tr.size() && !excluded(tr.q[j]);
              if (keep) remaining_q.push_back(tr.q[j]);
              if ((!keep || j + 1 == tr.size()) && !remaining_q.empty()) {
                hit = checker_->CheckSampledPath(remaining_q, &rep).code() == StatusCode::kCollision;
                remaining_q.clear();
              }
            }
            if (hit) {
              *interrupted = true;
              *why = "path_blocked";
              LogLine("info", "path_blocked").str("by", "arm").str("link", rep.collision.link);
              return Status::Ok();
            }
          }
        }
      }
      if (before_grasp) {
        DetectionMsg now;
        const double best = NearestDetection(req.target_label, *target_xy_m, &now);
        if (std::isfinite(best) && best >= moved_m) {
          *interrupted = true;
          *why = "target_moved";
          LogLine("info", "target_moved").kv("moved_mm", best * 1e3)
              .kv("x_mm", now.position_m.x() * 1e3).kv("y_mm", now.position_m.y() * 1e3);
          return Status::Ok();
        }
      }
    }
    std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                           std::chrono::duration<double>((i + 1) * dt)));
  }
  (void)request_id;
  return Status::Ok();
}

double Daemon::NearestDetection(const std::string& label, const Eigen::Vector2d& xy_m, DetectionMsg* out) const {
  std::lock_guard<std::mutex> lock(m_);
  return NearestIn(dets_, label, xy_m, out);
}

double Daemon::NearestIn(const std::vector<DetectionMsg>& dets, const std::string& label, const Eigen::Vector2d& xy_m,
                         DetectionMsg* out) {
  double best = std::numeric_limits<double>::infinity();
  for (const DetectionMsg& d : dets) {
    if (d.label != label && CanonicalLabel(d.label) != label) continue;
    const double dist = (d.position_m.head<2>() - xy_m).norm();
    if (dist < best) {
      best = dist;
      if (out) *out = d;
    }
  }
  return best;
}

void Daemon::HandleRequest(const TaskMsg& task) {
  const int64_t id = task.request_id;
  const auto t_start = std::chrono::steady_clock::now();
  auto fail = [&](const std::string& why) {
    counters_.done_failed++;
    LogLine("warn", "task_failed").kv("request", id).str("error", why);
    {
      std::lock_guard<std::mutex> lock(m_);
      worker_state_ = State::kIdle;
    }
    PublishStatus(id, Result::kFailed, why, "");
  };
  PublishStatus(id, Result::kPending, "", "planning");
  LogLine("info", "task").kv("request", id).kv("primitive", task.primitive).str("instruction", task.instruction)
      .str("target_mm", Mm(task.target_mm));
  // The first map, if the camera is there at all.
  const auto wait_until = t_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(cfg_.daemon.map_wait_s));
  while (Snapshot().version == 0 && std::chrono::steady_clock::now() < wait_until && CurrentAbort() == Abort::kNone) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (CurrentAbort() != Abort::kNone) return fail(AbortReason(CurrentAbort()));
  MapSnapshot map = Snapshot();
  if (map.version == 0) LogLine("warn", "no_map").kv("request", id);
  JointStateMsg js;
  if (!JointState(&js, nullptr)) return fail("no joint state");
  TaskRequest req;
  std::vector<DetectionMsg> dets;
  std::vector<uint8_t> carved;
  Status s = BuildTask(task, map, js, &req, &dets, &carved);
  if (!s.ok()) return fail("task: " + s.message());
  if (req.payload_supported)  // no spot lets the object reach the table / container floor
    LogLine("info", "place_on_support").kv("request", id).str("destination", req.destination);
  MotionPlan plan;
  s = PlanFrom(carved, map.tree, js.q, req, 0, task, &plan);
  if (!s.ok()) return fail("plan: " + s.message());
  PublishPlan(id, plan);
  have_last_cmd_ = false;  // the plan starts at the measured state
  {
    std::lock_guard<std::mutex> lock(m_);
    worker_state_ = State::kExecuting;
  }
  PublishStatus(id, Result::kPending, "", std::string("executing") + (plan.used_fallback ? " (fallback: A* or joint space)" : ""));
  std::deque<MotionSegment> segs(plan.segments.begin(), plan.segments.end());
  int replans = 0;
  bool fallback = plan.used_fallback;
  // Where the pick target was seen when the task was grounded (NaN: no pick, or not seen).
  auto target_ref = [&](const TaskRequest& r, const std::vector<DetectionMsg>& seen) -> Eigen::Vector2d {
    for (const Waypoint& w : r.waypoints) {
      if (w.action != "grasp" || r.target_label.empty()) continue;
      const LatticeSpec& spec = policy_->info().lattice;
      DetectionMsg d;
      const Eigen::Vector2d cell_xy = spec.resolution_m * Eigen::Vector2d(w.cell[0], w.cell[1]);
      if (std::isfinite(NearestIn(seen, r.target_label, cell_xy, &d))) return d.position_m.head<2>();
    }
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  };
  Eigen::Vector2d target_xy = target_ref(req, dets);
  // base_free / at: a freshly grounded task brings its own carved mask and the map it was
  // grounded on; otherwise the newest map is taken.
  auto replan = [&](const std::string& why, int first_waypoint, const TaskRequest& r,
                    const std::vector<uint8_t>* base_free = nullptr, const MapSnapshot* at = nullptr) -> Status {
    if (++replans > cfg_.daemon.max_replans) return NoSolution("too many re-plans (" + why + ")");
    counters_.replans++;
    map = at != nullptr ? *at : Snapshot();
    MotionPlan p;
    LogLine("info", "reground").kv("request", id).kv("reason", why).kv("from_waypoint", first_waypoint);
    PublishStatus(id, Result::kPending, "", "re-grounding: " + why);
    // The waypoints were grounded on the carved mask; the arm's own column may show a held object.
    std::vector<uint8_t> free = base_free != nullptr ? *base_free : *map.free;
    const LatticeSpec& spec = policy_->info().lattice;
    for (size_t k = std::max(first_waypoint, 0); k < r.waypoints.size(); ++k) {
      const Cell& c = r.waypoints[k].cell;
      if (spec.in_bounds(c) && omega_[spec.flat(c)]) free[spec.flat(c)] = 1;
    }
    JointStateMsg now;
    Eigen::Isometry3d T;
    if (JointState(&now, nullptr) && !now.holding_label.empty() && model_->Forward(last_cmd_q_, &T).ok()) {
      const Eigen::Vector3d c0 = T.translation() / spec.resolution_m;
      for (int dx = -2; dx <= 2; ++dx)
        for (int dy = -2; dy <= 2; ++dy)
          for (int dz = -4; dz <= 1; ++dz) {
            const Cell c{static_cast<int>(std::lround(c0.x())) + dx, static_cast<int>(std::lround(c0.y())) + dy,
                         static_cast<int>(std::lround(c0.z())) + dz};
            if (spec.in_bounds(c) && omega_[spec.flat(c)]) free[spec.flat(c)] = 1;
          }
    }
    Status st = PlanFrom(free, map.tree, last_cmd_q_, r, first_waypoint, task, &p);
    if (!st.ok()) return st;
    PublishPlan(id, p);
    fallback = fallback || p.used_fallback;
    segs.assign(p.segments.begin(), p.segments.end());
    return Status::Ok();
  };
  int done_waypoint = -1;  // last task waypoint completed
  while (!segs.empty()) {
    const MotionSegment seg = segs.front();
    bool interrupted = false;
    std::string why;
    s = StreamSegment(seg, id, req, &target_xy, map.version, &interrupted, &why);
    if (!s.ok()) return fail(s.message());
    if (interrupted) {
      if (why == "target_moved") {
        JointStateMsg now;
        if (!JointState(&now, nullptr)) return fail("re-grounding: no joint state");
        now.q = last_cmd_q_;  // the plan continues from the last command
        std::vector<DetectionMsg> d2;
        TaskRequest fresh;
        std::vector<uint8_t> carved2;
        const MapSnapshot at = Snapshot();
        s = BuildTask(task, at, now, &fresh, &d2, &carved2);
        if (!s.ok()) return fail("re-grounding: " + s.message());
        // The fresh task starts over from its first waypoint; done ones are not repeated for a
        // pick (nothing is done before the grasp: target_moved is only checked before it).
        s = replan(why, 0, fresh, &carved2, &at);
        if (!s.ok()) return fail("re-plan (" + why + "): " + s.message());
        req = fresh;
        target_xy = target_ref(req, d2);
        done_waypoint = -1;
        continue;
      }
      s = replan(why, done_waypoint + 1, req);
      if (!s.ok()) return fail("re-plan (" + why + "): " + s.message());
      continue;
    }
    segs.pop_front();
    done_waypoint = seg.task_waypoint;
    if (seg.action == "grasp") {
      // Final approach: the grasp cell is 10-30 mm above the object's top face (the lattice
      // rule); descend straight onto it (within grasp_clearance_m), close, and come back up so
      // that the next segment starts where it was planned.
      if (!(s = Settle(1.0)).ok()) return fail(s.message());
      double dz = 0.0;
      {
        Eigen::Isometry3d T;
        model_->Forward(last_cmd_q_, &T);
        DetectionMsg d;
        if (NearestDetection(req.target_label, T.translation().head<2>(), &d) < 0.05) {
          const double top = d.position_m.z() + d.size_m.z() / 2;
          dz = std::clamp(top + 0.006 - T.translation().z(), -0.025, 0.0);
        }
      }
      if (!(s = MoveVertical(dz, id)).ok()) return fail("final approach: " + s.message());
      if (!(s = Settle(0.5)).ok()) return fail(s.message());
      s = Gripper(2, true, id);
      if (!s.ok()) return fail(s.message());
      if (!(s = MoveVertical(-dz, id)).ok()) return fail("final approach: " + s.message());
      JointStateMsg now;
      JointState(&now, nullptr);
      if (now.holding_label.empty()) return fail("grasp missed: the gripper holds nothing");
      // Slip: the object sits off the TCP. Shift the remaining (place) waypoints so that the
      // object, not the TCP, ends where it was asked to go.
      std::this_thread::sleep_for(std::chrono::milliseconds(250));  // a fresh detection
      Eigen::Isometry3d T;
      model_->Forward(last_cmd_q_, &T);
      const LatticeSpec& spec = policy_->info().lattice;
      DetectionMsg held;
      const double best = NearestDetection(now.holding_label, T.translation().head<2>(), &held);
      const Eigen::Vector2d offset = std::isfinite(best)
          ? Eigen::Vector2d(held.position_m.head<2>() - T.translation().head<2>()) : Eigen::Vector2d::Zero();
      const int dx = static_cast<int>(std::lround(offset.x() / spec.resolution_m));
      const int dy = static_cast<int>(std::lround(offset.y() / spec.resolution_m));
      if (best < 0.1 && (dx != 0 || dy != 0) && done_waypoint + 1 < static_cast<int>(req.waypoints.size())) {
        TaskRequest shifted = req;
        for (size_t k = done_waypoint + 1; k < shifted.waypoints.size(); ++k) {
          shifted.waypoints[k].cell[0] -= dx;
          shifted.waypoints[k].cell[1] -= dy;
        }
        LogLine("info", "slip").kv("request", id).kv("offset_mm_x", offset.x() * 1e3).kv("offset_mm_y", offset.y() * 1e3);
        if (replan("slip", done_waypoint + 1, shifted).ok()) {
          req = shifted;
        } else {
          LogLine("warn", "slip_not_compensated").kv("request", id);
        }
      }
    } else if (seg.action == "release") {
      if (!(s = Settle(1.0)).ok()) return fail(s.message());
      s = Gripper(1, false, id);
      if (!s.ok()) return fail(s.message());
    }
  }
  counters_.done_ok++;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  {
    std::lock_guard<std::mutex> lock(m_);
    worker_state_ = State::kIdle;
  }
  char log[200];
  std::snprintf(log, sizeof(log), "done in %.2f s, %d re-plans%s", secs, replans, fallback ? ", fallback (A* or joint space)" : "");
  LogLine("info", "task_done").kv("request", id).kv("s", secs).kv("replans", replans).kv("used_fallback", fallback);
  PublishStatus(id, Result::kOk, "", log);
}

// ------------------------------------------------------------------------------ run

int Daemon::Run(const std::atomic<bool>* stop) {
  perception_thread_ = std::thread(&Daemon::PerceptionLoop, this);
  worker_thread_ = std::thread(&Daemon::WorkerLoop, this);
  safety_thread_ = std::thread(&Daemon::SafetyLoop, this);
  bus_.Start();
  LogLine("info", "running");
  while (!stop->load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  LogLine("info", "shutdown").kv("malformed", counters_.malformed.load()).kv("rejected", counters_.rejected.load())
      .kv("ok", counters_.done_ok.load()).kv("failed", counters_.done_failed.load())
      .kv("commands", counters_.commands.load()).kv("replans", counters_.replans.load())
      .kv("depth_integrated", counters_.depth_integrated.load()).kv("depth_dropped", counters_.depth_dropped.load());
  shutdown_ = true;
  cv_.notify_all();
  depth_cv_.notify_all();
  bus_.Stop();
  for (std::thread* t : {&perception_thread_, &worker_thread_, &safety_thread_}) {
    if (t->joinable()) t->join();
  }
  return 0;
}

}  // namespace pathformer::rt
