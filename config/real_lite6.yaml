# The real cell: a UFactory Lite 6 (pathformer-xarm) and an Intel RealSense (pathformer-camera).
# Read by pathformer.adapters.real_config; every key is optional (defaults shown), an unknown key is
# an error. The bus (URL, channels, rates, watchdog) is config/lcm_channels.yaml, named here.
# The values are those for a FIRST RUN: slow, and fenced tighter than the lattice workspace.
lcm_channels: config/lcm_channels.yaml

adapter:
  report: real                 # 30003 at 100 Hz (normal / rich report at a few Hz: too slow for the watchdog)
  min_firmware: [2, 0, 0]      # controller firmware at least (major, minor, revision)
  speed_scale: 0.25            # commands faster than 0.25 x the URDF velocity limits are refused;
                               # run the daemon with config/pathformer_rt_first_run.yaml (0.6 rad/s)
  limit_margin_rad: 0.0087     # 0.5 deg inside the URDF joint limits
  max_lead_rad: 0.25           # a command further than this from the measured angles is refused
  start_lead_rad: 0.05         # the first command of a stream (or after a pause) must start at the arm
  max_command_age_ms: 250.0
  max_command_lead_ms: 500.0
  servo_block_ms: 100.0        # a servo_j in flight this long stops the controller
  rearm_silence_ms: 200.0      # after a stop, a new command stream must start after this much silence
  reconnect_initial_s: 0.2     # back-off 0.2, 0.4, ... 5 s
  reconnect_max_s: 5.0
  error_poll_hz: 5.0
  nice: -10                    # higher CPU priority (needs CAP_SYS_NICE; best on an isolated core)
  estop_rt_priority: 20        # SCHED_FIFO for the e-stop thread (0 = normal scheduling; needs CAP_SYS_NICE)
  # Workspace fence, base frame, metres: the TCP of every command stays in this box. Tighter than
  # the lattice (x, y in [-0.45, 0.45]); raise z_min only if the table is higher than the base.
  fence_lower_m: [0.05, -0.35, 0.0]
  fence_upper_m: [0.40, 0.35, 0.35]

camera:
  serial: ""                   # "" = the only RealSense connected
  width: 640
  height: 480
  fps: 15
  color: true
  extrinsics: config/T_base_camera.yaml   # written by pathformer_calibrate
  frame_timeout_ms: 1000.0
