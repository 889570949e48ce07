"""Benchmark (prints JSON): the operator view's cost, and the daemon's plan latency with and without it.

  netns_run.sh python view_cost.py --bin-dir build/cpp/apps/rt --lcm-py build/generated/python --out DIR

The twin streams at its configured rates (joint states, RGB-D depth, detections) and pathformer_rt
runs in dry-run mode (plans, never moves: every request starts from the same state, so the same
requests are comparable across phases). Phases, in order: no view, the view with one page client
receiving its stream, both again (the host's load drifts), then the view with --record and
--foxglove and a Foxglove client subscribed to every channel. Each phase sends the same signed
requests; the latency of one is the daemon's own figure (its journal: request received -> plan
published and the dry-run result). Per phase: median / p90 / max latency, the view's CPU (one core =
100 %) and resident memory, and the load average. Writes <out>/view_cost.json.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

import driver
from driver import REPO, log
from view_driver import SCENE, _proc_cpu_s, _rss_mb, _wait_port

REQUESTS = [("reach", (200.0, -230.0, 5.0)), ("reach", (250.0, 100.0, 120.0)), ("reach", (150.0, -150.0, 60.0)),
            ("task", "pick cube > place in container"), ("task", "pick can > place in container")]
REPEATS = 5
PORT = 8090


def _send(rig, t, rid, kind, arg):
    m = t.task_request_t()
    m.utime = int(time.time() * 1e6)
    m.request_id = rid
    if kind == "reach":
        m.primitive, m.instruction, m.target_mm = t.task_request_t.PRIMITIVE_REACH, "", list(arg)
    else:
        m.primitive, m.instruction, m.target_mm = t.task_request_t.PRIMITIVE_PARSE, arg, [0.0, 0.0, 0.0]
    m.decoder, m.beam_width, m.preempt = "greedy", 1, False
    rig.bus.publish(rig.ch["task_request"], rig.signer.sign(m, rig.ch["task_request"]))


def _journal_latency_ms(journal: Path, rid: int) -> float | None:
    for line in journal.read_text().splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        if r.get("request_id") == rid and r.get("event") in ("executed", "failed", "rejected"):
            return float(r["ms_since_received"])
    return None


def _phase(rig, name, journal, rid0, view=None):
    t = rig.types
    lat, fails = [], []
    cpu0, w0 = (_proc_cpu_s(view.pid), time.monotonic()) if view else (0.0, 0.0)
    load = [os.getloadavg()[0]]
    t_phase = time.monotonic()
    rid = rid0
    for rep in range(REPEATS):
        for kind, arg in REQUESTS:
            rid += 1
            t0 = time.monotonic()
            _send(rig, t, rid, kind, arg)
            hit = rig.bus.wait_status(lambda m, rid=rid: m.request_id == rid and m.result != 0, 60.0, since=t0)
            st = None if hit is None else hit[1]
            time.sleep(0.3)
            ms = _journal_latency_ms(journal, rid)
            if st is None or st.result != 1 or ms is None:
                fails.append({"request": [kind, arg], "result": None if st is None else st.result,
                              "error": None if st is None else st.error_message})
            else:
                lat.append(ms)
        load.append(os.getloadavg()[0])
    out = {"phase": name, "requests": len(lat) + len(fails), "ok": len(lat), "failed": fails[:3],
           "latency_ms": {"median": round(float(np.median(lat)), 1) if lat else None,
                          "p90": round(float(np.percentile(lat, 90)), 1) if lat else None,
                          "max": round(max(lat), 1) if lat else None},
           "loadavg_1min": [round(v, 1) for v in (min(load), max(load))],
           "wall_s": round(time.monotonic() - t_phase, 1)}
    if view is not None:
        out["view_cpu_percent"] = round(100.0 * (_proc_cpu_s(view.pid) - cpu0) / (time.monotonic() - w0), 1)
        out["view_rss_mb"] = round(_rss_mb(view.pid), 1)
    log("phase", json.dumps(out))
    return out, rid


class _Client:
    """A page client (viser WebSocket: every scene and panel update) or a Foxglove client
    subscribed to every channel, receiving in a thread; counts bytes."""

    def __init__(self, kind: str, port: int):
        self.kind, self.port, self.bytes, self.stop = kind, port, 0, False
        self.th = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self.th.start()

    async def _run(self):
        import websockets
        sub = ["foxglove.sdk.v1"] if self.kind == "foxglove" else [f"viser-v{__import__('viser').__version__}"]
        async with websockets.connect(f"ws://127.0.0.1:{self.port}", subprotocols=sub, max_size=None) as ws:
            if self.kind == "viser":
                sys.path.insert(0, str(REPO / "tests" / "python"))
                from test_view_app import CAMERA
                await ws.send(CAMERA)
            while not self.stop:
                try:
                    m = await asyncio.wait_for(ws.recv(), 1.0)
                except asyncio.TimeoutError:
                    continue
                self.bytes += len(m)
                if self.kind == "foxglove" and isinstance(m, str):
                    j = json.loads(m)
                    if j.get("op") == "advertise":
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": c["id"], "channelId": c["id"]} for c in j["channels"]]}))

    def close(self):
        self.stop = True
        self.th.join(timeout=3)


def _start_view(rig, extra, log_f):
    v = subprocess.Popen([sys.executable, "-m", "pathformer.view", "--port", str(PORT), "--read-only", *extra],
                         cwd=REPO / "python_train", env=rig.env, stdout=log_f, stderr=subprocess.STDOUT)
    if not _wait_port(PORT, 60):
        raise SystemExit("the view did not serve")
    time.sleep(2.0)
    return v


def _stop_view(v):
    v.terminate()
    try:
        v.wait(timeout=20)
    except subprocess.TimeoutExpired:
        v.kill()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    if os.environ.get("PATHFORMER_IN_NETNS") != "1":
        print("view_cost.py: run me through netns_run.sh (private network namespace)", file=sys.stderr)
        return 2
    rig = driver.Rig(args, "view_cost")
    cache = rig.out / "view_cost_cache"
    cache.mkdir(parents=True, exist_ok=True)
    journal = cache / "journal.jsonl"
    journal.unlink(missing_ok=True)
    rig.env["PATHFORMER_CACHE"] = str(cache)
    cfg = rig.out / "view_cost_dry_run.yaml"
    cfg.write_text("safety:\n  dry_run: true\n")
    res: dict = {"phases": [], "host_cores": os.cpu_count()}
    view_log = open(rig.out / "view_cost_view.log", "w")
    t0 = time.monotonic()
    try:
        rig.start_twin(scene_json=SCENE)
        rig.daemon_log = open(rig.out / "view_cost_daemon.log", "w")
        rig.daemon = subprocess.Popen([str(Path(args.bin_dir) / "pathformer_rt"), "--omega", str(rig.omega),
                                       "--config", str(cfg)], env=rig.env, stdout=rig.daemon_log,
                                      stderr=subprocess.STDOUT)
        rig.wait_ready()
        rid = int(time.time()) * 1000
        for rnd in (1, 2):           # A B A B C: the host's load drifts, so each side twice
            r, rid = _phase(rig, f"no view ({rnd})", journal, rid)
            res["phases"].append(r)
            v = _start_view(rig, [], view_log)
            c = _Client("viser", PORT)
            r, rid = _phase(rig, f"view, one page client ({rnd})", journal, rid, v)
            r["page_client_kb_per_s"] = round(c.bytes / 1e3 / r["wall_s"], 1)
            res["phases"].append(r)
            c.close()
            _stop_view(v)

        mcap = rig.out / "view_cost.mcap"
        v = _start_view(rig, ["--record", str(mcap), "--foxglove", "--foxglove-port", str(PORT + 1)], view_log)
        c, f = _Client("viser", PORT), _Client("foxglove", PORT + 1)
        r, rid = _phase(rig, "view + --record + --foxglove, page and Foxglove clients", journal, rid, v)
        r["page_client_kb_per_s"] = round(c.bytes / 1e3 / r["wall_s"], 1)
        r["foxglove_client_kb_per_s"] = round(f.bytes / 1e3 / r["wall_s"], 1)
        res["phases"].append(r)
        c.close()
        f.close()
        _stop_view(v)
        res["recording_mb"] = round(mcap.stat().st_size / 1e6, 2)
    finally:
        view_log.close()
        if rig.daemon and rig.daemon.poll() is None:
            rig.daemon.terminate()
            rig.daemon.wait(timeout=20)
        rig.stop_twin()
        rig.close()
    res["wall_s"] = round(time.monotonic() - t0, 1)
    Path(args.out, "view_cost.json").write_text(json.dumps(res, indent=1))
    print(json.dumps(res))
    return 0     # a benchmark: the figures are the result (refused requests are listed per phase)


if __name__ == "__main__":
    sys.exit(main())
