# The twin camera's pose for realsense_box.db3 (make_realsense_recording.py).
camera_serial: "000000000042"
T_base_camera:
  translation_m: [0.620000000, 0.000000000, 0.950000000]
  rotation_xyzw: [0.679243863, 0.679243863, -0.196539498, -0.196539498]
