# pathformer_rt daemon configuration. Every key is optional (the defaults are shown); an unknown
# key is an error. The bus (URL, channels, servo rate, watchdog) is config/lcm_channels.yaml.
# `pathformer_rt --dump-config` prints the effective configuration of both files.
model: ""          # ONNX policy; "" = the model embedded at build time
urdf: ""           # "" = models/robots/lite6.urdf (PATHFORMER_DEFAULT_URDF)
extrinsics: ""     # T_base_camera YAML (pathformer_calibrate solve); "" = the pose each depth frame carries
camera_serial: ""  # the camera the extrinsics file must be for (required with extrinsics; docs/calibration.md)
omega_path: ""     # raw Omega dump (python -m pathformer.workspace --dump-omega); "" = compute once, cache
cache_dir: ""      # "" = $PATHFORMER_CACHE or ~/.cache/pathformer
journal: ""        # request journal, append-only JSON lines; "" = <cache dir>/journal.jsonl

planning:                    # the decoder is each request's (task_request_t.decoder)
  max_beam_width: 8          # widest beam a request may ask for
  retry_beam_width: 5        # a failed greedy decode is decoded again by this beam before A* (0 = off)
  detour_retry_ratio: 0      # e.g. 1.2: a greedy path > 1.2 x the waypoints' L1 length + 2 cells is decoded by the retry beam too, the shorter kept (0 = off)
  tcp_tolerance_m: 0.001     # IK accepts a Cartesian waypoint within 1 mm
  exact_step_m: 0.005        # spacing of the straight segment to a millimetre target
  max_velocity_rad_s: 2.14   # trajectory timing limits (below the URDF's 3.14 rad/s)
  max_acceleration_rad_s2: 8.0
  collision_padding_m: 0.01
  arm_mask: true             # refuse lattice cells where the arm's tool-down posture collides with the map
  smooth_path: true          # straight TCP segments over usable cells instead of the lattice's axis staircase

requests:
  queue_length: 8            # queued while one executes; beyond -> status rejected
  preempt_by_default: false  # true: every request aborts the running one
  max_instruction_bytes: 1024

perception:
  map_resolution_m: 0.02
  max_range_m: 2.0
  depth_stride: 3            # every 3rd pixel: 20 mm voxels need no more at 320x240, and CPU is shared with the twin
  map_wait_s: 1.0            # a task waits this long for the first depth frame
  table_margin_m: 0.012      # returns below this height are the table (twin depth noise ~2 mm at 1 m)
  oracle_detections: false   # false: objects from the daemon's own perception of the depth (+ colour) frames; true: from detections_t (the twin's ground-truth oracle, --oracle-detections)

execution:
  gripper_wait_s: 0.6        # after a gripper command, wait up to this for the joint state to agree
  gripper_settle_s: 0.1
  reground: true             # re-plan locally when the target moves or the path gets blocked
  reground_check_hz: 10.0
  max_replans: 6             # per task; an obstacle sliding onto the path can block each re-plan while it moves
  detection_move_cells: 1.0  # target_moved: the target is seen this many lattice cells from where it was grounded
  blocked_wait_s: 3.0        # a blocked path with no way around: hold and re-plan on newer maps this long
  max_regrasps: 1            # a grasp seen to miss (the object left at its spot) is tried again this often

safety:
  resume_after_states: 3         # fresh joint states that end stopped_stale_state
  joint_limit_tolerance_rad: 1.0e-6
  velocity_limit_scale: 1.0      # of the URDF velocity limits, checked on every command
  # Tracking: a joint this far from every set-point of the last tracking_grace_s stops the request
  # (status names the joint); the grace covers the command path's latency (Lite 6: 20-40 ms).
  max_tracking_error_rad: 0.3
  tracking_grace_s: 0.2
  # Pacing: the stream's clock slows while the set-point leads the arm by more than this (to
  # pace_min of real time at twice it), so a slow command path does not leave the arm behind; 0 = off.
  pace_lead_rad: 0.12
  pace_min: 0.25
  # Arrival: where a move ends (grasp, release, end of a request) the arm must settle at the final
  # set-point within 1 s, or be within these (contact holds it millimetres off); else the request
  # fails naming the TCP and joint errors (a stream that was never executed ends here).
  settle_max_tcp_error_m: 0.01
  settle_max_joint_error_rad: 0.1
  settle_final_tcp_error_m: 0.003  # at the end of a request (nothing touches the arm there)
  dry_run: false                 # true: plan and publish plan_t, never a joint command (bring-up)
