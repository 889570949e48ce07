# pathformer-xarm in the integration suites: the daemon plans at its default 2.14 rad/s (0.68 x the
# URDF limit), so the adapter's speed scale is opened to 0.8; the fence is the default (the
# lattice workspace). Everything else as config/real_lite6.yaml.
lcm_channels: config/lcm_channels.yaml
adapter:
  speed_scale: 0.8
  nice: -10                   # the adapter reads the report stream ahead of everything else
