// Effective configuration of pathformer_rt: config/pathformer_rt.yaml (daemon) merged with
// config/lcm_channels.yaml (bus: URL, channels, rates, watchdog, queues; shared with the twin),
// then command-line overrides. Every key is optional; an unknown key is an error (typos must not
// silently fall back to defaults). Dump() writes the effective YAML of both.
#pragma once

#include <string>
#include <vector>

#include "pathformer/common/status.h"

namespace pathformer::rt {

struct ChannelsConfig {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
  std::string depth_frame = "PATHFORMER_DEPTH";
  std::string joint_state = "PATHFORMER_JOINT_STATE";
  std::string joint_command = "PATHFORMER_JOINT_COMMAND";
  std::string task_request = "PATHFORMER_TASK_REQUEST";
  std::string detections = "PATHFORMER_DETECTIONS";
  std::string perceived = "PATHFORMER_PERCEIVED";  // the daemon's own perception, out (detections_t)
  std::string plan = "PATHFORMER_PLAN";
  std::string status = "PATHFORMER_STATUS";
  std::string estop = "PATHFORMER_ESTOP";
  // The LCM type each channel carries (channels.<key>.type of the file). This build's codecs are
  // compiled against exactly these (pathformer_lcm::<type>::getTypeName()); the loader refuses a
  // file that names another, so the file states the wire contract and cannot drift from it.
  std::string depth_frame_type = "depth_frame_t";
  std::string joint_state_type = "joint_state_t";
  std::string joint_command_type = "joint_command_t";
  std::string task_request_type = "task_request_t";
  std::string detections_type = "detections_t";
  std::string perceived_type = "detections_t";
  std::string plan_type = "plan_t";
  std::string status_type = "status_t";
  std::string estop_type = "estop_t";
  double servo_hz = 100.0;
  double joint_state_hz = 200.0;
  double depth_hz = 10.0;
  double detections_hz = 10.0;
  double status_hz = 2.0;
  double joint_state_timeout_ms = 100.0;
  double command_timeout_ms = 100.0;
  // Pending messages kept per handled-one-by-one channel (task requests, e-stops); beyond it the
  // oldest is dropped and counted. Stream channels keep only the newest (LcmBus latest slots).
  int queue_length = 512;
  // Authentication (docs/security.md).
  double auth_window_ms = 2000.0;
  std::string key_dir;  // "" = $PATHFORMER_KEYS, else $PATHFORMER_CACHE/keys, else ~/.cache/pathformer/keys
  std::vector<std::string> command_senders{"cmd", "test"};  // task requests, e-stop clears
  std::vector<std::string> servo_senders{"daemon"};         // joint commands
  std::string daemon_key = "daemon";                        // the daemon signs with this key id
};

struct DaemonConfig {
  std::string model;       // "" = the embedded model
  std::string urdf;        // "" = PATHFORMER_DEFAULT_URDF
  std::string extrinsics;  // "" = the T_base_camera each depth frame carries
  std::string camera_serial;  // the camera the extrinsics file must name (required with extrinsics)
  std::string omega_path;  // raw Omega dump (python -m pathformer.workspace --dump-omega); "" = compute + cache
  std::string cache_dir;   // "" = $PATHFORMER_CACHE or ~/.cache/pathformer
  std::string journal;     // request journal (JSON lines); "" = <cache dir>/journal.jsonl
  // Planning. Each task request names its decoder (task_request_t.decoder: greedy, beam of
  // beam_width clamped to max_beam_width, or wide_beam: WideBeamConfig, its own width); there is
  // no daemon-wide default.
  int max_beam_width = 8;
  // A greedy decode that fails (dead end, t_max, stops early) is decoded again by a beam of this
  // width (pruned, speculative: ~7 ms) before A* takes over; 0 = straight to A*.
  int retry_beam_width = 5;
  // A successful greedy path longer than this x the L1 length through the waypoints (+ 2 cells)
  // is decoded again by the retry beam, which replaces it when shorter; 0 = off (the default).
  double detour_retry_ratio = 0.0;
  double tcp_tolerance_m = 0.001;
  double exact_step_m = 0.005;
  double max_velocity_rad_s = 2.14;
  double max_acceleration_rad_s2 = 8.0;
  double collision_padding_m = 0.01;
  // Plan on the arm-aware lattice mask (ArmLatticeMask): cells where the arm's tool-down posture
  // collides with the map are refused to the decoder and A* (the plan on the TCP mask alone when
  // that fails). Its IK sweep over Omega runs once at start-up.
  bool arm_mask = true;
  // Any-angle smoothing of each leg of the lattice path (MotionPlanner::Config::smooth_path): the
  // TCP follows straight segments over usable cells instead of the 20 mm axis staircase.
  bool smooth_path = true;
  // Requests.
  int request_queue_length = 8;  // queued while one executes; more -> rejected
  bool preempt_by_default = false;
  int max_instruction_bytes = 1024;
  // Perception.
  double map_resolution_m = 0.02;
  double max_range_m = 2.0;
  int depth_stride = 3;
  double table_margin_m = 0.012;  // returns below this height are table (sensor noise)
  double map_wait_s = 1.0;  // a task waits this long for the first depth frame
  // What is on the table: false = the daemon's own tabletop perception on the depth (+ colour)
  // frames; true = the detections_t messages of an outside source (the twin's ground-truth oracle).
  bool oracle_detections = false;
  // Execution.
  double gripper_wait_s = 0.6;   // command the gripper, then wait up to this for its state
  double gripper_settle_s = 0.1; // hold still this long after the gripper state arrived
  bool reground = true;
  double reground_check_hz = 10.0;
  int max_replans = 6;  // per task: a sliding obstacle can block each re-plan while it moves (2-4 in the events suite)
  double detection_move_cells = 1.0;  // a target that moved more than this re-grounds
  // A re-plan around a blocked path that finds no way (the arm's own cell blocked, e.g. by
  // something next to the tool) holds still and tries again on newer maps for up to this long:
  // an obstacle that passes (a hand, an occluder) does not end the task.
  double blocked_wait_s = 3.0;
  // The grasp's outcome (pathformer/perception/grasp_monitor.h) with the daemon's own perception:
  // a grasp the camera saw miss (the object still at its spot as the carry lifts) stops the carry;
  // the gripper opens and the pick is grounded again, at most max_regrasps times, then the request
  // fails. With oracle_detections the twin's holding_label decides, at the close.
  int max_regrasps = 1;
  // Safety.
  int resume_after_states = 3;        // fresh joint states needed to leave stopped_stale_state
  double joint_limit_tolerance_rad = 1e-6;
  double velocity_limit_scale = 1.0;  // of the URDF velocity limits, checked on every command
  // Tracking (pathformer/trajectory/tracking_monitor.h): a joint further than this from every
  // set-point it was sent in the last tracking_grace_s: the stream stops, the arm holds its last
  // set-point, the request fails naming the joint. The grace covers the command path's latency
  // (a Lite 6: 20-40 ms from servo_j to the report; a loaded PC: up to ~170 ms).
  double max_tracking_error_rad = 0.3;
  double tracking_grace_s = 0.2;
  // Pacing: while the newest set-point leads the measured angle by more than pace_lead_rad, the
  // trajectory's clock slows (to pace_min of real time at twice that lead), so that a command
  // path that falls behind does not leave the arm behind its stream; 0 = off.
  double pace_lead_rad = 0.12;
  double pace_min = 0.25;
  // Arrival (pathformer/trajectory/arrival_check.h): where a move must end (before a grasp, a
  // release, the end of a request), the arm is held at the final set-point until it settles (1 s
  // at most); then the TCP must be within settle_max_tcp_error_m of the set-point's TCP and every
  // joint within settle_max_joint_error_rad, else the request fails naming both. Loose enough for
  // contact (fingers on an object, a place pressed onto a surface: millimetres).
  double settle_max_tcp_error_m = 0.01;
  double settle_final_tcp_error_m = 0.003;  // the end of a request: no contact there
  double settle_max_joint_error_rad = 0.1;
  // Dry run (bring-up): plan and publish plan_t, never a joint command. A task ends with result
  // ok and the log "dry run: ..." after its plan; SendCommand refuses every command as well.
  bool dry_run = false;
};

struct RtConfig {
  DaemonConfig daemon;
  ChannelsConfig channels;
  std::string daemon_path, channels_path;  // where they came from ("" = defaults)
};

Status LoadDaemonConfig(const std::string& path, DaemonConfig* out);
Status LoadChannelsConfig(const std::string& path, ChannelsConfig* out);
std::string DumpConfig(const RtConfig& config);
// cache_dir if set, else $PATHFORMER_CACHE, else ~/.cache/pathformer.
std::string ResolveCacheDir(const DaemonConfig& d);
// The default config file of the source tree, if it exists: PATHFORMER_SOURCE_DIR/config/<name>.
std::string DefaultConfigPath(const std::string& name);

}  // namespace pathformer::rt
