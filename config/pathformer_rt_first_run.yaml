# pathformer_rt for the first motions of a real Lite 6: slow trajectories. Everything else is the
# default of config/pathformer_rt.yaml. Use with pathformer-xarm and config/real_lite6.yaml, whose
# speed_scale (0.25 x 3.14 rad/s = 0.79 rad/s) is above this max_velocity_rad_s.
planning:
  max_velocity_rad_s: 0.6
  max_acceleration_rad_s2: 2.0
