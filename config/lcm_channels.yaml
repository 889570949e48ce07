# The ONE definition of the PathFormer LCM bus: URL, channels and their message types, rates,
# watchdog and queues. Read by the Python twin and view (pathformer.sim.config) and the C++ daemon
# and tools (yaml-cpp, cpp/apps/rt/rt_config.cc). Message types are proto_lcm/*.lcm (package
# pathformer_lcm); see proto_lcm/README.md for the table.
# Every key is optional: a missing key takes the default shown here; an unknown key is an error.

# ttl=0: multicast never leaves the host (tests also run inside a private network namespace).
# recv_buf_size: a 4 MB socket receive buffer (within net.core.rmem_max); an RGB-D frame is
# ~0.4 MB at 320x240 and the default buffer (~200 kB) drops such messages.
lcm_url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"

# Per channel: the LCM channel name and the LCM type it carries (a struct of proto_lcm/). The
# daemon refuses a file whose type differs from the one its codecs are compiled against; the view
# and the recorder decode each channel with this type. An override file may give just the name
# (`plan: MY_PLAN`), keeping the type.
channels:
  depth_frame:   {name: PATHFORMER_DEPTH,         type: depth_frame_t}    # camera / twin -> daemon
  joint_state:   {name: PATHFORMER_JOINT_STATE,   type: joint_state_t}    # robot / twin  -> daemon
  joint_command: {name: PATHFORMER_JOINT_COMMAND, type: joint_command_t}  # daemon -> robot / twin
  task_request:  {name: PATHFORMER_TASK_REQUEST,  type: task_request_t}   # pathformer_cmd / UI -> daemon
  detections:    {name: PATHFORMER_DETECTIONS,    type: detections_t}     # detector / twin -> daemon
  perceived:     {name: PATHFORMER_PERCEIVED,     type: detections_t}     # daemon's own perception -> anyone (operator tools)
  plan:          {name: PATHFORMER_PLAN,          type: plan_t}           # daemon -> anyone (twin, logger, UI)
  status:        {name: PATHFORMER_STATUS,        type: status_t}         # daemon -> anyone
  estop:         {name: PATHFORMER_ESTOP,         type: estop_t}          # anyone -> daemon (and the twin)

rates:
  servo_hz: 100.0          # joint_command_t rate of the daemon while executing
  joint_state_hz: 200.0    # joint_state_t rate of the twin (the real arm reports >= 100 Hz)
  depth_hz: 10.0           # depth_frame_t rate of the twin's camera
  detections_hz: 10.0      # detections_t rate of the twin's stand-in detector
  status_hz: 2.0           # status_t heartbeat of the daemon

watchdog:
  joint_state_timeout_ms: 100.0   # daemon: no joint state for this long -> stopped_stale_state
  command_timeout_ms: 100.0       # twin / robot: no command for this long while moving -> hold

queue:
  # LCM's udpm provider discards the NEW message when a subscription's LCM queue is full, so a short
  # LCM queue loses the end of a burst (the last set-point after a pause). Every subscriber (daemon
  # and twin) therefore sets LCM's queue to unlimited, drains everything pending in one go and keeps
  # its own slots: channels of streams (joint states, commands, depth, detections, plans) keep only
  # the newest message (older ones pending are superseded and counted); channels whose every message
  # is handled (task requests, e-stops) keep up to `length` pending, dropping the OLDEST beyond it.
  length: 512

# Authenticated commands (docs/security.md): task_request_t, joint_command_t and e-stop clears carry
# auth_t (HMAC-SHA256, per-sender key, counter, utime); receivers reject anything else and count it.
auth:
  window_ms: 2000.0              # |auth.utime - receiver clock| beyond this -> rejected as stale
  key_dir: ""                    # "" = $PATHFORMER_KEYS, else $PATHFORMER_CACHE/keys, else ~/.cache/pathformer/keys
  command_senders: [cmd, test]   # key ids trusted for task requests and e-stop clears (daemon, twin)
  servo_senders: [daemon]        # key ids trusted for joint commands (twin, robot adapter)
  daemon_key: daemon             # the key id the daemon signs its joint commands with
