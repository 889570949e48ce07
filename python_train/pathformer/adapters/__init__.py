"""Adapters between the PathFormer LCM bus and real hardware (through the vendors' SDKs).

  real_config         config/real_lite6.yaml loader (adapter, camera, limits sections)
  xarm_guards         validation of joint commands before they reach the arm (one place, one verify hook)
  xarm_freshness      the adapter's own freshness timer of the arm's report stream and of servo calls
  xarm_gripper        gripper command -> Lite 6 tool outputs TO0 / TO1
  xarm_errors         controller error / warning codes -> status text (the SDK's own tables)
  lcm_edge            the adapter's LCM side: subscriptions, joint_state_t and status_t out
  xarm_adapter        pathformer-xarm: the process (xarm-python-sdk, servo mode)
  extrinsics          the calibration YAML (T_base_camera) in Python, same format as the daemon's loader
  realsense_camera    pathformer-camera: RealSense depth -> depth_frame_t (pyrealsense2)
"""
