"""Benchmark (prints JSON): the size of a recording of a session at the twin's nominal rates.

  python view_recording_size.py SOURCE.mcap [--seconds 90] [--no-standard]

A loaded host makes the twin publish below its rates, so a recorded session understates the
size. This rebuilds one at the rates of config/lcm_channels.yaml from the real messages of
SOURCE (a recording of the twin, e.g. out/demo-session.mcap: its depth frames, detections and a
status cycled; joint states and, for 60 % of the time, joint commands at their rates along a
smooth motion) through the same Recorder, and reports the file's size, with Foxglove's standard
topics (the default) or without them (--no-standard). Deterministic (seed 0).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python_train"))
from pathformer.sim import lcm_types, messages  # noqa: E402
from pathformer.sim.config import load_config  # noqa: E402
from pathformer.view import record  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("source", type=Path)
    ap.add_argument("--seconds", type=float, default=90.0)
    ap.add_argument("--no-standard", action="store_true", help="only the JSON channels of the LCM types")
    a = ap.parse_args()
    cfg = load_config(None)
    src = record.read_recording(a.source, cfg)
    by = {}
    for _, k, d in src.messages:
        by.setdefault(k, []).append(d)
    if not by.get("depth_frame"):
        raise SystemExit(f"{a.source}: no depth frames to build from")
    t = lcm_types.load()
    rng = np.random.default_rng(0)
    out = Path(tempfile.mkdtemp()) / "nominal.mcap"
    rec = record.Recorder(out, cfg, standard=not a.no_standard)
    rates = {"joint_state": cfg.rates.joint_state_hz, "joint_command": cfg.rates.servo_hz,
             "depth_frame": cfg.rates.depth_hz, "detections": cfg.rates.detections_hz, "status": cfg.rates.status_hz}
    events = []
    for k, hz in rates.items():
        for i in range(int(a.seconds * hz)):
            events.append((int(i * 1e9 / hz), k, i))
    events.sort()
    phase = rng.uniform(0, 2 * np.pi, 6)
    for t_ns, k, i in events:
        s = t_ns / 1e9
        q = 0.8 * np.sin(0.3 * s + phase)
        if k == "joint_state":
            data = messages.joint_state(q, 0.24 * np.cos(0.3 * s + phase), False, 0.03, "", utime=t_ns // 1000).encode()
        elif k == "joint_command":
            if (s % 10.0) > 6.0:          # executing 60 % of the time
                continue
            m = t.joint_command_t()
            m.utime, m.seq, m.position_rad, m.velocity_rad_s = t_ns // 1000, i, list(q), [0.0] * 6
            m.auth.key_id, m.auth.counter, m.auth.utime, m.auth.tag = "daemon", i, t_ns // 1000, rng.bytes(32)
            data = m.encode()
        else:
            pool = by.get(k) or [None]
            data = pool[i % len(pool)]
            if data is None:
                continue
        rec.on_message(k, data, log_time_ns=t_ns)
    rec.close()
    size = out.stat().st_size
    print(json.dumps({"seconds": a.seconds, "bytes": size, "mb": round(size / 1e6, 2),
                      "mb_per_minute": round(size / 1e6 / a.seconds * 60, 2),
                      "standard_topics": not a.no_standard, "source_depth_frames": len(by["depth_frame"]),
                      "counts": rec.counts, "standard_counts": rec.std_counts}))
    out.unlink()
    return 0


if __name__ == "__main__":
    sys.exit(main())
