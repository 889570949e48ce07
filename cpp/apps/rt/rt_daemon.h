// pathformer_rt: the runtime daemon. LCM in -> wire (decode + validate) -> core (map, task
// grounding, motion planning) -> wire -> LCM out. All threads and timers of the runtime live here.
//
// Threads:
//   receive   (LcmBus)  decodes every message (streams: the newest of each drain), updates the
//                       latest-value slots, admits task requests and e-stop clears only with a
//                       valid signature (CommandGate), queues requests; never blocks on planning.
//   perception          integrates the newest depth frame (older ones are dropped and counted)
//                       into the OctoMap, recomputes the lattice free mask, publishes a snapshot.
//   worker              plans one request at a time (MotionPlanner) and streams its trajectory at
//                       the servo rate, actuating the gripper between segments and re-grounding
//                       locally when the target moves or the remaining path becomes blocked.
//   safety              watchdog on the joint-state age (stops streaming, reports
//                       stopped_stale_state, resumes automatically) and the status heartbeat.
// Memory is bounded: one slot per sensor stream, a bounded request queue (overflow -> rejected).
// Joint commands are signed with the daemon's key; every request's transitions go to the journal
// (command_gate.h), and requests a killed daemon left running are reported at start, never resumed.
//
// Sources, one concept each: rt_daemon.cc (set-up, run loop), rt_daemon_receive.cc (receive thread,
// request queue, status), rt_daemon_perception.cc, rt_daemon_safety.cc (watchdog, abort conditions,
// command checks), rt_daemon_planning.cc (worker loop, grounding, planning), rt_daemon_execution.cc
// (streaming with the re-grounding checks, gripper, final approach), rt_daemon_grasp.cc (did the
// grasp hold: perception, or the oracle), rt_daemon_request.cc (one request's lifecycle: plan,
// execute, re-plan, re-grasp).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "command_gate.h"
#include "pathformer/perception/grasp_monitor.h"
#include "lcm_bus.h"
#include "rt_config.h"
#include "wire.h"

namespace octomap {
class OcTree;
}

namespace pathformer {
class RobotModel;
class IkSolver;
class CollisionChecker;
class ArmLatticeMask;
class TrajectoryTimer;
class TrackingMonitor;
class ArrivalCheck;
class JointSpacePlanner;
class OnnxPolicy;
class LatticeDecoder;
class AStarPlanner;
class OccupancyMap;
class TabletopPerception;
class LinkKinematics;
class RobotSelfFilter;
class LatticeOccupancy;
struct MotionPlan;
struct MotionSegment;
struct TaskRequest;
class PayloadClearance;
}  // namespace pathformer

namespace pathformer::rt {

// Steady-clock microseconds: the joint-state age is measured on it (it never jumps).
inline int64_t SteadyUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Counters {
  std::atomic<uint64_t> malformed{0}, rejected{0}, queued{0}, done_ok{0}, done_failed{0};
  std::atomic<uint64_t> depth_dropped{0}, depth_integrated{0}, commands{0}, replans{0}, stale_events{0};
};

class Daemon {
 public:
  Daemon();
  ~Daemon();
  Status Init(const RtConfig& config);
  // Runs until *stop becomes true (signal handler). Returns the process exit code.
  int Run(const std::atomic<bool>* stop);

 private:
  struct MapSnapshot {
    std::shared_ptr<const std::vector<uint8_t>> free;
    std::shared_ptr<const std::vector<uint8_t>> occupied;  // LatticeOccupancy::occupied(); null before the first frame
    std::shared_ptr<const octomap::OcTree> tree;
    uint64_t version = 0;
  };
  enum class Abort { kNone, kEstop, kStale, kPreempt, kShutdown, kSafety };

  // receive thread
  void OnJointState(const uint8_t* data, size_t size);
  void OnDepth(const uint8_t* data, size_t size);
  void OnDetections(const uint8_t* data, size_t size);
  void OnTask(const uint8_t* data, size_t size);
  void OnEStop(const uint8_t* data, size_t size);
  void Malformed(const char* channel, const Status& s);

  void PerceptionLoop();
  void FilterHeldObject(DepthMsg* msg);
  // The held object's box around the TCP (metres below / above it), from its last sighting near
  // the gripper: a held object the camera loses (a book in the arm's shadow) keeps its size, so its
  // ends do not trail into the map. Perception thread only; cleared when nothing is held.
  std::string held_box_label_;
  Eigen::Vector3d held_box_lo_ = Eigen::Vector3d::Zero(), held_box_hi_ = Eigen::Vector3d::Zero();
  void WorkerLoop();
  void SafetyLoop();

  // worker
  void HandleRequest(const TaskMsg& task);
  // Grounds the task; *carved_free is the map's free mask with the task objects' grasp / place
  // columns carved free (what the plan must use).
  Status BuildTask(const TaskMsg& task, const MapSnapshot& map, const JointStateMsg& js, TaskRequest* out,
                   std::vector<DetectionMsg>* dets, std::vector<uint8_t>* carved_free);
  // The payload clearance of a carry (payload_clearance.h) on `map`: its obstacles are the map's
  // occupied cells and the detected boxes (not containers, whose inside the map shows, and not the
  // object in the gripper); exempt are the task's grasp and release columns and the TCP's own.
  Status SetPayload(const TaskRequest& req, const MapSnapshot& map, PayloadClearance* out);
  Status PlanFrom(const std::vector<uint8_t>& free, const std::shared_ptr<const octomap::OcTree>& tree,
                  const Vec6& q, const TaskRequest& req, int first_waypoint, const TaskMsg& task, MotionPlan* plan);
  // Streams one segment; returns Ok when it completed, or an error naming the abort reason.
  // *interrupted is set when re-grounding asked to stop early (the caller re-plans): *why is
  // "path_blocked" (a cell of the segment still ahead is no longer free in a newer map) or
  // "target_moved" (before a grasp, the target's detection is a lattice cell or more away from
  // target_xy_m, where it was seen when the task was grounded; null: not checked).
  Status StreamSegment(const MotionSegment& seg, int64_t request_id, const TaskRequest& req,
                       const Eigen::Vector2d* target_xy_m, uint64_t map_version, bool* interrupted,
                       std::string* why);
  Status Gripper(int command, bool want_closed, int64_t request_id);
  // Did the grasp take the object? With oracle_detections the twin's holding_label (at once);
  // with the daemon's perception the GraspMonitor's verdict so far, after holding the arm still
  // up to wait_s while it is pending (0: no wait; the carry itself lifts the object, and a
  // verdict that comes during it interrupts the stream: GraspMissed). *held_label: what it holds
  // ("" when *missed); *why: the evidence. Error: a dropped object (grasp lost), or an abort.
  Status JudgeGrasp(int64_t request_id, double wait_s, std::string* held_label, bool* missed, std::string* why);
  // With the daemon's perception: the camera saw the grasp miss (*why: the evidence).
  bool GraspMissed(std::string* why) const;
  // The gripper just closed (the TCP where it closed): the monitor takes the object under the TCP
  // from the newest perceived frame (target_label names it when the vote has no label yet).
  void GraspClosed(int64_t request_id, const std::string& target_label);
  // The object in the gripper as the daemon believes it ("" = none): the twin's holding_label
  // with oracle_detections, else the perceived grasp (closed on it and not seen missed or lost).
  std::string HeldLabel() const;
  // With the daemon's perception: the held object was seen away from the gripper (*why says
  // where). Checked while streaming: a carry stops there.
  bool GraspLost(std::string* why) const;
  void GripperOpened();
  // Holds the last command until the measured joints agree with it (settled), at most max_s; then
  // an error unless the arm has arrived there (ArrivalCheck: the TCP within
  // safety.settle_max_tcp_error_m, every joint within settle_max_joint_error_rad), which names the
  // TCP and joint errors. Contact holds the arm millimetres off and passes; a move that did not
  // happen (a stream the adapter dropped) does not.
  // final: the end of a request, where nothing touches the arm: the tighter
  // safety.settle_final_tcp_error_m applies (an adapter that stopped the arm a few millimetres
  // short must not pass as done).
  Status Settle(double max_s, bool final = false);
  // Straight vertical TCP move by dz_m from the last command (IK chain, timed, streamed).
  Status MoveVertical(double dz_m, int64_t request_id);
  // The end of a tilted reach: the tool turned about the TCP by tilt_rad (about the base x, then
  // y axis) from the last command, a joint-space move checked against the newest map.
  Status TiltTool(const std::array<double, 2>& tilt_rad, int64_t request_id);
  // utime: the time the set-point is meant for (the schedule, not the send time, so that the
  // receiver's implied speeds are exact under scheduling jitter). Strictly increasing.
  Status SendCommand(const Vec6& q, const Vec6& qd, int gripper, int64_t utime);
  // After each command: the newest joint state (if it is new) against the set-points of the
  // tracking window. Error: the request must stop (the arm holds its last set-point).
  Status CheckTracking();
  // The stream's pace for the next servo period (TrackingMonitor::Pace on the newest state).
  double StreamPace();
  Abort CurrentAbort() const;
  std::string AbortReason(Abort a) const;
  void PublishPlan(int64_t request_id, const MotionPlan& plan);

  // status
  void PublishStatus(int64_t request_id, Result result, const std::string& error, const std::string& log);
  State EffectiveState() const;
  MapSnapshot Snapshot() const;
  bool JointState(JointStateMsg* js, double* age_s) const;

  RtConfig cfg_;
  LcmBus bus_;
  std::unique_ptr<CommandGate> gate_;  // auth of commands, the daemon's signature, the journal
  Counters counters_;

  // core (worker-owned after Init)
  std::unique_ptr<RobotModel> model_;
  std::unique_ptr<IkSolver> ik_;
  std::unique_ptr<CollisionChecker> checker_;
  std::unique_ptr<ArmLatticeMask> arm_mask_;  // planning.arm_mask (null = off)
  std::unique_ptr<TrajectoryTimer> timer_;
  std::unique_ptr<TrackingMonitor> tracker_;  // worker: the set-points streamed for this request
  std::unique_ptr<ArrivalCheck> arrival_;     // worker: Settle's verdict where contact may hold the arm
  std::unique_ptr<ArrivalCheck> arrival_final_;  // worker: at the end of a request
  int64_t tracked_js_us_ = 0;                 // worker: receipt time of the last state checked
  std::unique_ptr<OnnxPolicy> policy_;
  std::map<int, std::unique_ptr<LatticeDecoder>> decoders_;  // 0 = greedy, w = beam width w
  std::unique_ptr<LatticeDecoder> retry_decoder_;  // after a failed greedy decode (null = off)
  std::unique_ptr<LatticeDecoder> wide_decoder_;   // decoder "wide_beam" (WideBeamConfig)
  std::unique_ptr<AStarPlanner> astar_;
  std::unique_ptr<JointSpacePlanner> joint_;  // last-resort joint-space fallback
  std::vector<uint8_t> omega_;
  // perception (perception-thread-owned)
  std::unique_ptr<OccupancyMap> map_;
  std::unique_ptr<LatticeOccupancy> lattice_occ_;
  std::unique_ptr<TabletopPerception> tabletop_;  // null with oracle_detections
  std::unique_ptr<LinkKinematics> self_kinematics_;  // the URDF's links, for self_filter_
  std::unique_ptr<RobotSelfFilter> self_filter_;     // the arm's own points out of tabletop_
  std::vector<float> depth_m_;                    // the frame in metres for tabletop_ (kept)
  uint64_t tabletop_errors_ = 0;
  std::string tabletop_labels_;  // the last reported set, for the log
  std::atomic<int> tabletop_frames_{0};  // frames perceived since start (saturates)
  static constexpr int kPerceptionWarmupFrames = 5;  // > the tracker's min_hits
  void PerceiveObjects(const DepthMsg& msg);
  // The grasp's outcome from perception (null with oracle_detections): fed every perceived frame
  // by the perception thread, armed and read by the worker; all under grasp_m_ (never held with m_).
  mutable std::mutex grasp_m_;
  std::unique_ptr<GraspMonitor> grasp_;
  std::vector<GraspSighting> sightings_;  // the newest perceived frame's (grasp_m_)
  int64_t sightings_utime_ = 0;
  std::string grasp_label_;  // what the gripper closed on (grasp_m_)
  uint64_t grasp_errors_ = 0;  // perception thread
  bool have_extrinsics_ = false;
  Eigen::Isometry3d T_base_camera_override_ = Eigen::Isometry3d::Identity();

  // xy distance (m) from xy_m to the nearest detection of `label` (exact or canonical label),
  // +inf when none is seen; the detection itself into *out when given. Locks m_.
  double NearestDetection(const std::string& label, const Eigen::Vector2d& xy_m, DetectionMsg* out) const;
  // The same over a given list (no lock).
  static double NearestIn(const std::vector<DetectionMsg>& dets, const std::string& label, const Eigen::Vector2d& xy_m,
                          DetectionMsg* out);

  mutable std::mutex m_;
  std::condition_variable cv_;  // worker: queue / state changes
  std::condition_variable depth_cv_;
  // latest values (m_)
  JointStateMsg js_;
  int64_t js_steady_us_ = 0;  // receipt time, steady clock
  bool have_js_ = false;
  std::vector<DetectionMsg> dets_;
  std::unique_ptr<DepthMsg> depth_pending_;
  MapSnapshot snapshot_;
  std::deque<TaskMsg> queue_;
  int64_t current_request_ = 0;
  int64_t last_request_ = 0;
  State worker_state_ = State::kIdle;
  // flags
  std::atomic<bool> estop_{false};
  std::atomic<bool> stale_{true};
  std::atomic<bool> preempt_{false};
  std::atomic<bool> shutdown_{false};
  std::atomic<int64_t> js_steady_atomic_us_{0};
  int fresh_states_ = 0;  // m_
  int64_t last_recv_utime_ = 0;  // receive thread only
  int64_t seq_ = 0;       // worker
  Vec6 last_cmd_q_ = Vec6::Zero();
  int64_t last_cmd_utime_ = 0;
  bool have_last_cmd_ = false;

  std::thread perception_thread_, worker_thread_, safety_thread_;
};

}  // namespace pathformer::rt
