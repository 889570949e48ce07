# pathformer-xarm in the integration suites: the daemon plans at its default 2.14 rad/s (0.68 x the
# URDF limit), so the adapter's speed scale is opened to 0.8; the fence is the default (the
# lattice workspace). Keys not given take the loader's defaults.
lcm_channels: config/lcm_channels.yaml
adapter:
  speed_scale: 0.8
  nice: -10                   # the adapter reads the report stream ahead of everything else
  # The arm lags its commands by speed x latency; here the latency from a command to the report
  # that shows it is 50-200 ms (a loaded 2-core machine), 0.1-0.4 rad at 2.14 rad/s. A real
  # controller answers in milliseconds: keep config/real_lite6.yaml's 0.25 there.
  max_lead_rad: 0.5
  # Same reason: a stream that resumes after the daemon fell behind finds the arm that far back.
  start_lead_rad: 0.3
