// The daemon's set-up (core units, model, Omega, map, subscriptions) and its run loop, which
// owns the threads. The threads' work lives in rt_daemon_*.cc, one concept per file.
#include "rt_daemon.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sys/stat.h>

#include "log.h"
#include "pathformer/collision/collision_checker.h"
#include "pathformer/kinematics/ik_solver.h"
#include "pathformer/kinematics/robot_model.h"
#include "pathformer/kinematics/workspace_mask.h"
#include "pathformer/perception/extrinsics.h"
#include "pathformer/perception/lattice_occupancy.h"
#include "pathformer/perception/occupancy_map.h"
#include "pathformer/perception/robot_self_filter.h"
#include "pathformer/perception/tabletop_perception.h"
#include "pathformer/planning/motion_planner.h"
#include "pathformer/planning/planner.h"
#include "pathformer/policy/embedded_model.h"
#include "pathformer/policy/onnx_policy.h"
#include "pathformer/tasks/task_builder.h"
#include "pathformer/trajectory/arrival_check.h"
#include "pathformer/trajectory/tracking_monitor.h"
#include "pathformer/trajectory/trajectory_timer.h"

namespace pathformer::rt {
namespace {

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
  Status s;
  // First, so that a file for another camera is refused before anything is built: it must exist,
  // parse, hold T_base_camera and name the configured camera_serial (depth frames carry none).
  if (!d.extrinsics.empty()) {
    if (!(s = LoadExtrinsicsForCamera(d.extrinsics, d.camera_serial, &T_base_camera_override_)).ok()) return s;
    have_extrinsics_ = true;
  }
  const std::string urdf = d.urdf.empty() ? std::string(PATHFORMER_DEFAULT_URDF) : d.urdf;
  model_ = std::make_unique<RobotModel>();
  s = RobotModel::Load(urdf, model_.get());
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
  TrackingMonitor::Config kc;
  kc.max_error_rad = d.max_tracking_error_rad;
  kc.grace_s = d.tracking_grace_s;
  kc.max_command_hz = std::max(cfg_.channels.servo_hz, 1.0) * 2.0;  // Settle / Gripper send at the servo rate too
  kc.pace_lead_rad = d.pace_lead_rad;
  kc.min_pace = d.pace_min;
  // Slowing from full speed to min_pace adds at most v x dpace/dt of deceleration: the planner's
  // acceleration limit at its velocity limit.
  kc.max_pace_rate_per_s = d.max_acceleration_rad_s2 / std::max(d.max_velocity_rad_s, 1e-3);
  if (!(s = TrackingMonitor::Create(kc, &tracker_)).ok()) return Status(s.code(), "safety: " + s.message());
  ArrivalCheck::Config ac;
  ac.max_tcp_error_m = d.settle_max_tcp_error_m;
  ac.max_joint_error_rad = d.settle_max_joint_error_rad;
  arrival_ = std::make_unique<ArrivalCheck>();
  if (!(s = ArrivalCheck::Create(*model_, ac, arrival_.get())).ok()) return Status(s.code(), "safety: " + s.message());
  ac.max_tcp_error_m = d.settle_final_tcp_error_m;
  arrival_final_ = std::make_unique<ArrivalCheck>();
  if (!(s = ArrivalCheck::Create(*model_, ac, arrival_final_.get())).ok()) return Status(s.code(), "safety: " + s.message());

  OnnxPolicy::Config pc;
  pc.max_batch = std::max(d.max_beam_width, kWideBeamWidth);  // the wide beam's rows too
  if (d.model.empty()) {
    const EmbeddedBytes b = EmbeddedModelBytes();
    s = OnnxPolicy::LoadFromBytes(b.data, b.size, pc, &policy_);
  } else {
    s = OnnxPolicy::LoadFromFile(d.model, pc, &policy_);
  }
  if (!s.ok()) return Status(s.code(), "model " + (d.model.empty() ? std::string(EmbeddedModelSource()) : d.model) + ": " + s.message());
  decoders_[0] = std::make_unique<LatticeDecoder>(policy_.get(), RuntimeDecoderConfig(LatticeDecoder::Mode::kGreedy));
  wide_decoder_ = std::make_unique<LatticeDecoder>(policy_.get(), WideBeamConfig());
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
  if (d.arm_mask) {
    // The tool-down posture of every Omega cell, once (map-independent; the verdicts per map are
    // made lazily while planning).
    const auto t_arm = std::chrono::steady_clock::now();
    ArmLatticeMask::Config amc;
    amc.tcp_tolerance_m = d.tcp_tolerance_m;
    if (!(s = ArmLatticeMask::Create(spec, ik_.get(), checker_.get(), amc, &arm_mask_)).ok()) return s;
    if (!(s = arm_mask_->Prepare(omega_)).ok()) return s;
    LogLine("info", "arm_mask").kv("cells", arm_mask_->solved_cells()).kv("ms", std::chrono::duration<double, std::milli>(
                                                                       std::chrono::steady_clock::now() - t_arm).count());
  }

  OccupancyMap::Config mc;
  mc.resolution_m = d.map_resolution_m;
  mc.max_range_m = d.max_range_m;
  mc.stride = d.depth_stride;
  mc.table_margin_m = d.table_margin_m;
  if (!(s = OccupancyMap::Create(mc, &map_)).ok()) return s;
  if (!(s = LatticeOccupancy::Create(spec, LatticeOccupancy::Config(), &lattice_occ_)).ok()) return s;
  if (!(s = lattice_occ_->SetOmega(omega_)).ok()) return s;
  if (!d.oracle_detections) {
    // Objects on the table from the daemon's own perception (tabletop_perception.h defaults: the
    // twin's camera and the catalogue of python_train/pathformer/objects.json).
    TabletopPerception::Config pc;
    pc.max_range_m = d.max_range_m;
    // Report what grounding may use: the tracker's gate is the task builder's confidence floor.
    pc.tracker.min_confidence = TaskBuilderConfig().min_confidence;
    if (!(s = TabletopPerception::ValidateConfig(pc)).ok()) return s;
    tabletop_ = std::make_unique<TabletopPerception>(pc);
    // The grasp's outcome from the same tracks (grasp_monitor.h defaults).
    GraspMonitor::Config gc;
    if (!(s = GraspMonitor::ValidateConfig(gc)).ok()) return s;
    grasp_ = std::make_unique<GraspMonitor>(gc);
  }
  // The URDF's links: the self filter's (a real camera sees the arm: its points at the measured
  // joint state are not objects) and the base's shapes, which no place spot may overlap.
  self_kinematics_ = std::make_unique<LinkKinematics>();
  if (!(s = LinkKinematics::FromUrdfFile(urdf, self_kinematics_.get())).ok()) return s;
  if (tabletop_) self_filter_ = std::make_unique<RobotSelfFilter>(*self_kinematics_);
  LogLine("info", "detections").str("source", d.oracle_detections ? "oracle" : "perception")
      .str("grasp_outcome", d.oracle_detections ? "oracle (holding_label)" : "perception");
  snapshot_.free = std::make_shared<const std::vector<uint8_t>>(omega_);
  snapshot_.version = 0;

  const ChannelsConfig& c = cfg_.channels;
  // Keys (refused when missing, malformed or readable by others) and the journal.
  if (!(s = CommandGate::Create(c, d, &gate_)).ok()) return s;
  // joint_command_t.seq grows across daemon restarts too (a receiver rejects seq <= its last).
  seq_ = NowUtime();
  if (!(s = bus_.Open(c.lcm_url)).ok()) return s;
  // Streams: the newest message of each drain; requests and e-stops: every one, in order (lcm_bus.h).
  using D = LcmBus::Delivery;
  struct Sub {
    std::string ch;
    D delivery;
    void (Daemon::*fn)(const uint8_t*, size_t);
  };
  const Sub subs[] = {{c.joint_state, D::kLatest, &Daemon::OnJointState},
                      {c.depth_frame, D::kLatest, &Daemon::OnDepth},
                      {c.detections, D::kLatest, &Daemon::OnDetections},
                      {c.task_request, D::kEvery, &Daemon::OnTask},
                      {c.estop, D::kEvery, &Daemon::OnEStop}};
  for (const Sub& sub : subs) {
    auto fn = sub.fn;
    s = bus_.Subscribe(sub.ch, sub.delivery, c.queue_length, [this, fn](const uint8_t* data, size_t size, int64_t recv_utime) {
      last_recv_utime_ = recv_utime;
      (this->*fn)(data, size);
    });
    if (!s.ok()) return s;
  }
  LogLine("info", "init").str("url", c.lcm_url).kv("servo_hz", c.servo_hz)
      .str("model", d.model.empty() ? EmbeddedModelSource() : d.model).str("urdf", urdf);
  return Status::Ok();
}

int Daemon::Run(const std::atomic<bool>* stop) {
  perception_thread_ = std::thread(&Daemon::PerceptionLoop, this);
  worker_thread_ = std::thread(&Daemon::WorkerLoop, this);
  safety_thread_ = std::thread(&Daemon::SafetyLoop, this);
  bus_.Start();
  LogLine("info", "running").str("journal", gate_->journal_path());
  // Requests a previous daemon left running: reported, never resumed (the journal has them).
  for (const int64_t rid : gate_->interrupted()) {
    LogLine("warn", "interrupted").kv("request", rid);
    StatusOut st;
    st.state = EffectiveState();
    st.request_id = rid;
    st.result = Result::kFailed;
    st.error_message = "interrupted: the daemon stopped while this request was running; not resumed (journal " +
                       gate_->journal_path() + ")";
    std::vector<uint8_t> bytes;
    if (EncodeStatus(st, &bytes).ok()) bus_.Publish(cfg_.channels.status, bytes);
  }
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
