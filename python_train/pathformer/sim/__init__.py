"""The MuJoCo digital twin of the Lite 6 and the Python side of the LCM contract.

  config        config/lcm_channels.yaml loader (URL, channels, rates, watchdog, queue)
  lcm_types     the generated `pathformer_lcm` Python types (PATHFORMER_LCM_PY or a cache)
  messages      validation of incoming messages, builders of outgoing ones
  mjcf          URDF + scene -> MJCF
  depth_camera  GL-free ray-cast depth camera
  monitor       collisions, limit / velocity violations, rejected messages -> JSON summary
  physics       TwinSim: the world without I/O (arm tracking, gripper, sensors, injections)
  twin          pathformer-sim: TwinSim on the LCM bus (entry point)
"""
