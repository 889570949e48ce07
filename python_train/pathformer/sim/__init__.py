"""The MuJoCo digital twin of the Lite 6 and the Python side of the LCM contract.

  config        config/lcm_channels.yaml loader (URL, channels, rates, watchdog, queue)
  lcm_types     the generated `pathformer_lcm` Python types (PATHFORMER_LCM_PY or a cache)
  messages      validation of incoming messages, builders of outgoing ones
  mjcf          URDF + scene -> MJCF
  depth_camera  GL-free ray-cast depth camera
  color_camera  the aligned colour image (MuJoCo offscreen renderer) and the per-scene palette
  monitor       collisions, limit / velocity violations, rejected messages -> JSON summary
  physics       TwinSim: the world without I/O (arm tracking, gripper, sensors, injections)
  twin          pathformer-sim: TwinSim on the LCM bus (entry point)
"""

import os as _os

# The colour camera renders offscreen; without a display only EGL works, and MuJoCo reads this
# before its first import. An explicit setting (glfw, osmesa) wins.
_os.environ.setdefault("MUJOCO_GL", "egl")
