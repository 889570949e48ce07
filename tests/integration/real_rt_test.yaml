# pathformer_rt in the real-cell suites (driver_real.py): config/pathformer_rt.yaml's values except
# the tracking grace. A Lite 6 shows a servo_j in its report 20-40 ms later (the default 0.2 s
# covers that with margin); here, five Python processes and the daemon on a loaded 2-core machine,
# the command-to-report latency reaches 190 ms at p99 and ~290 ms at worst, plus the daemon's own
# scheduling delay. Keys not given take the daemon's defaults.
safety:
  tracking_grace_s: 0.4
