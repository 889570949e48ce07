"""`make demo`: the PathFormer runtime on the digital twin, plus a short offline metrics check.

1. Offline (short): a 300-trajectory corpus (seed 1) and the paper's metrics of the expert and the
   masked greedy heuristic on its validation split.
2. Live: the MuJoCo twin and pathformer_rt in a private network namespace (`unshare -n`, loopback
   multicast only; if namespaces are not allowed, the host loopback with ttl=0, and it says so),
   then a scripted session through pathformer_cmd: a millimetre reach, a pick-and-place from text
   with an injected slip at the grasp (the daemon re-grounds the place), and a final reach. Prints
   progress and a result table, writes out/demo-trajectory.png (executed TCP path over the scene),
   out/demo-session.json and the session's bus traffic as out/demo-session.mcap (pathformer.view.record;
   play it with `pathformer-view --replay out/demo-session.mcap` or open it in Foxglove), and shuts
   everything down.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
OUT = REPO / "out"
SCENE = {
    "density": "custom",
    "objects": [
        {"label": "cube", "shape": "box", "centre_m": [0.26, 0.02], "size_m": [0.045, 0.045, 0.045]},
        {"label": "can", "shape": "cylinder", "centre_m": [0.32, -0.10], "size_m": [0.033, 0.115]},
        {"label": "cup", "shape": "cylinder", "centre_m": [0.17, 0.12], "size_m": [0.04, 0.09]},
        {"label": "container", "shape": "container", "centre_m": [0.22, 0.32], "size_m": [0.22, 0.18, 0.09]},
        {"label": "bottle", "shape": "cylinder", "centre_m": [0.12, -0.30], "size_m": [0.035, 0.24]},
    ],
}
SESSION = [
    ("reach", ["reach", "200", "-230", "5"]),
    ("pick-and-place (slip injected)", ["task", "pick cube > place in container"]),
    ("reach", ["reach", "240", "-205", "5"]),
]


def log(msg: str) -> None:
    print(f"[demo] {msg}", flush=True)


def offline_metrics() -> dict:
    from .baselines import greedy_heuristic
    from .corpus import generate_corpus, load_scenes, load_trajectories
    from .metrics import aggregate, score_trajectory
    out = OUT / "demo-corpus"
    t0 = time.time()
    generate_corpus(300, 1, out, workers=2, force=True, progress=False)
    free, _ = load_scenes(out)
    val = load_trajectories(out, "val")
    rows = {}
    for name in ("expert", "masked greedy heuristic"):
        scores = []
        for r in val:
            wps = [w["cell"] for w in r["waypoints"]]
            pred = r["path"] if name == "expert" else greedy_heuristic(free[r["scene"]], r["start"], r["waypoints"])
            scores.append(score_trajectory(r["start"], wps, pred, r["path"], free[r["scene"]]))
        rows[name] = aggregate(scores)
    log(f"offline: corpus of 300 trajectories in {time.time() - t0:.1f} s, metrics on {len(val)} val trajectories")
    keys = ("stepwise_accuracy", "valid_rate", "collision_free_rate", "success_rate", "length_ratio")
    print(f"  {'planner':<26}" + "".join(f"{k[:14]:>16}" for k in keys))
    for name, m in rows.items():
        print(f"  {name:<26}" + "".join(f"{(m[k] if m[k] is not None else float('nan')):>16.4f}" for k in keys))
    return rows


def build_dir() -> Path:
    return Path(os.environ.get("PATHFORMER_BUILD_DIR", REPO / "build"))


class Recorder:
    """Joint states (-> executed TCP path), statuses and plans from the bus."""

    def __init__(self, types, url, ch):
        import lcm
        self.t, self.ch = types, ch
        self.lc = lcm.LCM(url)
        self.q: list[list[float]] = []
        self.status: list[tuple[float, object]] = []
        self.plans: list[object] = []
        self.lc.subscribe(ch.joint_state, self._js)
        self.lc.subscribe(ch.status, self._st)
        self.lc.subscribe(ch.plan, self._plan)
        self.stop = False
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _run(self):
        while not self.stop:
            self.lc.handle_timeout(50)

    def _js(self, _, data):
        m = self.t.joint_state_t.decode(data)
        if not self.q or np.abs(np.subtract(self.q[-1], m.position_rad)).max() > 1e-4:
            self.q.append(list(m.position_rad))

    def _st(self, _, data):
        self.status.append((time.monotonic(), self.t.status_t.decode(data)))

    def _plan(self, _, data):
        self.plans.append(self.t.plan_t.decode(data))

    def close(self):
        self.stop = True
        self.th.join(timeout=1)


def draw(path_png: Path, scene: dict, tcp: np.ndarray, plans: list) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    for o in scene["objects"]:
        cx, cy = o["centre_m"]
        if o["shape"] == "cylinder":
            r, h = o["size_m"]
            sx = sy = 2 * r
        else:
            sx, sy, h = o["size_m"]
        ax.bar3d(cx - sx / 2, cy - sy / 2, 0, sx, sy, h, alpha=0.25 if o["shape"] != "container" else 0.12,
                 color="tab:orange" if o["shape"] != "container" else "tab:blue", shade=True)
        ax.text(cx, cy, h + 0.02, o["label"], fontsize=8)
    for p in plans:
        w = np.asarray(p.waypoints_m)
        if len(w):
            ax.plot(w[:, 0], w[:, 1], w[:, 2], ":", color="gray", linewidth=1)
    if len(tcp):
        ax.plot(tcp[:, 0], tcp[:, 1], tcp[:, 2], color="tab:red", linewidth=2, label="executed TCP path")
        ax.scatter(*tcp[0], color="green", s=30, label="start")
        ax.scatter(*tcp[-1], color="black", s=30, label="end")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_xlim(0.0, 0.45)
    ax.set_ylim(-0.4, 0.45)
    ax.set_zlim(0.0, 0.35)
    ax.set_title("PathFormer on the twin: executed TCP path (red), plans (dotted)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path_png, dpi=120)
    plt.close(fig)


def session(transport: str) -> int:
    os.environ.setdefault("PATHFORMER_LCM_PY", str(build_dir() / "generated" / "python"))
    from . import robot
    from .sim import config as simcfg, lcm_types
    bins = build_dir() / "cpp" / "apps" / "rt"
    rt, cmd = bins / "pathformer_rt", bins / "pathformer_cmd"
    if not rt.exists() or not cmd.exists():
        log(f"no {rt} / {cmd}: build first (make build)")
        return 1
    from . import auth
    types = lcm_types.load()
    cfg = simcfg.load_config(None)
    # Authenticated commands: the keys of every sender the config names, created on first use
    # (mode 0600 in the key dir: $PATHFORMER_KEYS, $PATHFORMER_CACHE/keys or ~/.cache/pathformer/keys).
    made = auth.ensure_keys(dict.fromkeys([*cfg.auth.command_senders, *cfg.auth.servo_senders, cfg.auth.daemon_key]),
                            cfg.auth.key_dir or None)
    log(f"authenticated commands: keys in {auth.key_dir(cfg.auth.key_dir or None)}"
        + (f" (created {', '.join(p.stem for p in made)})" if made else ""))
    OUT.mkdir(exist_ok=True)
    omega = OUT / "demo-omega.bin"
    subprocess.run([sys.executable, "-m", "pathformer.workspace", "--dump-omega", str(omega)], check=True,
                   stdout=subprocess.DEVNULL, cwd=REPO / "python_train")
    scene_path = OUT / "demo-scene.json"
    scene_path.write_text(json.dumps(SCENE))
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    rec = Recorder(types, cfg.lcm_url, cfg.channels)
    procs = []
    logs = []
    try:
        log(f"live session over {transport}: {cfg.lcm_url}")
        logs.append(open(OUT / "demo-twin.log", "w"))
        twin = subprocess.Popen([sys.executable, "-m", "pathformer.sim.twin", "--scene-json", str(scene_path),
                                 "--inject", "slip", "--monitor-out", str(OUT / "demo-monitor.json")],
                                cwd=REPO / "python_train", env=env, stdout=logs[-1], stderr=subprocess.STDOUT)
        procs.append(twin)
        logs.append(open(OUT / "demo-daemon.log", "w"))
        daemon = subprocess.Popen([str(rt), "--omega", str(omega)], env=env, stdout=logs[-1], stderr=subprocess.STDOUT)
        procs.append(daemon)
        logs.append(open(OUT / "demo-record.log", "w"))
        recorder = subprocess.Popen([sys.executable, "-m", "pathformer.view.record", str(OUT / "demo-session.mcap")],
                                    cwd=REPO / "python_train", env=env, stdout=logs[-1], stderr=subprocess.STDOUT)
        procs.append(recorder)
        end = time.monotonic() + 60
        while time.monotonic() < end and not any(m.state == 0 for _, m in rec.status):
            time.sleep(0.1)
        if not any(m.state == 0 for _, m in rec.status):
            log("daemon not ready within 60 s (see out/demo-daemon.log)")
            return 1
        time.sleep(1.5)
        log("twin and daemon ready")
        rows = []
        for name, argv in SESSION:
            log(f"-> {name}: pathformer_cmd {' '.join(argv)}")
            t0 = time.monotonic()
            for attempt in range(3):
                p = subprocess.run([str(cmd), "--timeout", "90", *argv], env=env, capture_output=True, text=True)
                # A joint-state pause > 100 ms (the twin shares 2 cores) trips the watchdog, which
                # refuses the request; the daemon recovers by itself, so the request is sent again.
                if p.returncode == 0 or "stale" not in (p.stdout + p.stderr):
                    break
                log(f"   watchdog tripped (twin joint states paused); retrying {name}")
                time.sleep(1.0)
            dt = time.monotonic() - t0
            lines = (p.stdout + p.stderr).strip().splitlines()
            for line in lines:
                if "log=\"heartbeat" not in line:
                    print("   " + line, flush=True)
            final = lines[-1] if lines else ""
            rows.append({"step": name, "ok": p.returncode == 0, "s": round(dt, 2),
                         "fallback": "fallback" in final, "replans": final.split(" re-plans")[0].split(", ")[-1]
                         if " re-plans" in final else "-", "detail": final[-160:]})
        # Shut down: the twin writes its monitor summary on SIGTERM.
        for pr in (daemon, twin, recorder):
            pr.send_signal(signal.SIGINT if pr is daemon else signal.SIGTERM)
        for pr in (daemon, twin, recorder):
            try:
                pr.wait(timeout=20)
            except subprocess.TimeoutExpired:
                pr.kill()
        mon = json.loads((OUT / "demo-monitor.json").read_text()) if (OUT / "demo-monitor.json").exists() else {}
        slip = [e for e in mon.get("events", []) if e.get("event") == "inject_slip"]
        daemon_log = (OUT / "demo-daemon.log").read_text()
        print("\n[demo] result")
        print(f"  {'step':<34}{'result':>8}{'time s':>9}{'re-plans':>10}{'fallback':>13}")
        for r in rows:
            print(f"  {r['step']:<34}{'ok' if r['ok'] else 'FAILED':>8}{r['s']:>9.2f}{str(r['replans']):>10}"
                  f"{'yes' if r['fallback'] else 'no':>13}")
            if not r["ok"]:
                print(f"      {r['detail']}")
        print(f"  slip injected: {bool(slip)}; slip re-grounded by the daemon: {'event=slip' in daemon_log}")
        if mon:
            print(f"  twin monitor: collisions={mon['collisions']['count']} joint_limit_violations="
                  f"{mon['joint_limit_violations']['count']} velocity_violations={mon['velocity_violations']['count']}"
                  f" (implied {mon['velocity_violations']['implied_count']}) commands={mon.get('commands_accepted')}")
        chain = robot.load_chain()
        q = np.asarray(rec.q) if rec.q else np.zeros((0, 6))
        tcp = robot.forward_kinematics(chain, q)[0][:, :3, 3] if len(q) else np.zeros((0, 3))
        draw(OUT / "demo-trajectory.png", SCENE, tcp, rec.plans)
        (OUT / "demo-session.json").write_text(json.dumps({"transport": transport, "steps": rows, "monitor": {
            k: mon.get(k) for k in ("collisions", "joint_limit_violations", "velocity_violations")}}, indent=1))
        log(f"wrote {OUT / 'demo-trajectory.png'} and {OUT / 'demo-session.json'}")
        mcap_path = OUT / "demo-session.mcap"
        if mcap_path.exists():
            log(f"recorded the bus: {mcap_path} ({mcap_path.stat().st_size / 1e6:.1f} MB); "
                f"replay: pathformer-view --replay {mcap_path}")
        return 0 if all(r["ok"] for r in rows) else 1
    finally:
        rec.close()
        for pr in procs:
            if pr.poll() is None:
                pr.kill()
                pr.wait()
        for f in logs:
            f.close()


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--session-netns"]:
        subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
        subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)
        return session("a private network namespace (loopback multicast)")
    offline_metrics()
    if shutil.which("unshare") and subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode == 0:
        return subprocess.call(["unshare", "-n", sys.executable, "-m", "pathformer.demo", "--session-netns"],
                               cwd=REPO / "python_train")
    log("network namespaces are not allowed here: falling back to the host loopback with ttl=0 "
        "(multicast stays on this machine, but other LCM users on it would see the traffic)")
    return session("the host loopback (ttl=0)")


if __name__ == "__main__":
    sys.exit(main())
