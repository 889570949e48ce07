"""pathformer-sim: the MuJoCo digital twin of the Lite 6 on the LCM bus.

Publishes joint_state_t (joint_state_hz), depth_frame_t (depth_hz) and detections_t
(detections_hz); executes joint_command_t signed by a key of auth.servo_senders (the newest of
each drain; a command watchdog holds the arm when commands stop mid-motion); obeys estop_t (a
clear only when signed by a key of auth.command_senders); listens to plan_t (for the drift and
nudge injections). Channels, URL and rates come from config/lcm_channels.yaml. Runs in real time
until --duration-s, SIGINT or SIGTERM, then writes the monitor summary (--monitor-out), which also
holds the objects' final positions, the TCP's final position, joint speed and held object, and the
largest gap between two joint states.

Injections (--inject, repeatable; each happens once, --inject-delay-s after --inject-trigger:
the first joint command, the first plan, or the gripper closing on an object):
  slip       the grasped object shifts 3 cm sideways and 1 cm down in the gripper (at the first grasp)
  occlusion  a plate hides the first graspable object from the camera for --inject-duration-s
  drift      a tall obstacle appears 12 cm beside the middle of the remaining plan path and slides
             onto it (0.3 m/s), then stays (use --inject-trigger grasp to block a carry)
  nudge      the pick target (the object under the plan's grasp cell) is pushed 4 cm before the
             grasp (use --inject-trigger plan); skipped if the gripper is already closed
  miss       the first close misses: the fingers close, the object stays where it stands
  drop       the held object falls out of the closed gripper (use --inject-trigger grasp: mid-carry)

--no-grasp-signal publishes holding_label "" always, as the real Lite 6 gripper (no grasp sensing):
the daemon must then judge each grasp from what its camera sees.

  python -m pathformer.sim.twin --scene-seed 3 --monitor-out out/monitor.json
  python -m pathformer.sim.twin --inject nudge --inject-trigger plan --inject-delay-s 0.4
  python -m pathformer.sim.twin --dump-config
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import select
import signal
import sys
import threading
import time
from pathlib import Path

import mujoco
import numpy as np

from .. import auth
from .. import robot as robot_mod
from ..scenes import DENSITIES, Scene, SceneConfig, generate_scene
from . import lcm_types, messages
from .config import LcmConfig, load_config
from .depth_camera import CameraConfig
from .color_camera import ColorCamera
from .physics import GRIPPER_HOLD, INJECTIONS, TRIGGERS, InjectConfig, TwinConfig, TwinSim

MAX_CATCH_UP_STEPS = 50   # beyond this the twin drops sim time rather than spiral (counted)
# The servo thread waits for the GIL at most this long when the sensor thread runs Python code
# (CPython's default is 5 ms; one joint-state period is 5 ms at 200 Hz).
GIL_SWITCH_INTERVAL_S = 0.001
MAX_MESSAGES_PER_DRAIN = 256  # a flood on the bus cannot hold joint states back longer than this


class GapStats:
    """Intervals between consecutive publications of one stream (wall clock, monotonic)."""

    def __init__(self, name: str):
        self.name = name
        self.last: float | None = None
        self.max_s = 0.0
        self.over_50ms = 0
        self.over_100ms = 0

    def tick(self, now: float) -> None:
        if self.last is not None:
            gap = now - self.last
            self.max_s = max(self.max_s, gap)
            self.over_50ms += gap > 0.05
            self.over_100ms += gap > 0.1
        self.last = now

    def summary(self) -> dict:
        return {"max_s": round(self.max_s, 4), "over_50ms": self.over_50ms, "over_100ms": self.over_100ms}


class TwinNode:
    """TwinSim on the bus, in two threads.

    servo (the calling thread, run()): LCM receive (commands, e-stop, plans), physics in real time
      and joint states at joint_state_hz. Its work per period is well under 1 ms of CPU.
    sensors (a second thread): depth frames and detections, rendered from a snapshot of the world
      that is copied under `lock` (microseconds) and ray cast outside it; published on a second,
      publish-only LCM instance.
    Why: with one thread a depth frame (~10 ms of ray casting in numpy, 50-80 ms when the 2-core
    machine is loaded) plus the physics catch-up after it delayed the next joint state by up to
    175 ms (measured), and the daemon's 100 ms joint-state watchdog tripped. Now ray casting can
    only take the GIL from the servo thread for GIL_SWITCH_INTERVAL_S at a time.
    Invariant: only the servo thread mutates the sim; the sensor thread reads it only inside
    `lock` (snapshot) and otherwise touches its own snapshot and RNGs.
    """

    def __init__(self, sim: TwinSim, cfg: LcmConfig, lcm_url: str | None = None,
                 servo_verifier: auth.Verifier | None = None, command_verifier: auth.Verifier | None = None,
                 arm_on_bus: bool = True):
        """arm_on_bus=False: the arm is driven by someone else (the xArm controller stand-in of the
        tests, which takes servo_j over TCP): no joint_command_t / estop_t subscriptions and no
        joint_state_t; physics, depth, detections and plans as usual."""
        import lcm
        self.arm_on_bus = arm_on_bus
        self.grasp_signal = True   # False: holding_label always "" (a gripper that senses no grasp)
        self.sim = sim
        self.cfg = cfg
        self.lock = threading.Lock()
        self.lc = lcm.LCM(lcm_url or cfg.lcm_url)
        # Publish-only (LCM creates the receive socket on the first subscribe/handle): depth
        # frames and detections never share a handle with the servo thread.
        self.lc_sensors = lcm.LCM(lcm_url or cfg.lcm_url)
        # Authenticated commands (docs/security.md): joint commands only from cfg.auth.servo_senders,
        # e-stop clears only from cfg.auth.command_senders; an engaging e-stop from anyone.
        window_us = int(cfg.auth.window_ms * 1000)
        kd = cfg.auth.key_dir or None
        self.servo_verifier = servo_verifier or auth.Verifier.from_key_ids(cfg.auth.servo_senders, kd, window_us)
        self.command_verifier = command_verifier or auth.Verifier.from_key_ids(cfg.auth.command_senders, kd, window_us)
        ch = cfg.channels
        # Fresh data by construction: LCM discards the NEW message when a subscription's queue is
        # full, so every queue is unlimited (0) and the handlers only collect bytes; after each
        # drain the newest valid command is applied (older ones are superseded and counted) and
        # the e-stops are applied in order (see config/lcm_channels.yaml, queue).
        self._pending_cmds: list[bytes] = []
        self._pending_estops: list[bytes] = []
        self._pending_plan: bytes | None = None
        self._subs = [self.lc.subscribe(ch.plan, self._on_plan)]
        if arm_on_bus:
            self._subs += [self.lc.subscribe(ch.joint_command, lambda c, d: self._pending_cmds.append(d)),
                           self.lc.subscribe(ch.estop, lambda c, d: self._pending_estops.append(d))]
        for s in self._subs:
            try:
                s.set_queue_capacity(0)
            except AttributeError:  # older bindings
                pass
        self._last_seq: int | None = None
        self.stop = False       # set by the signal handler (main thread) or at the end of run()
        self.published = {"joint_state": 0, "depth_frame": 0, "detections": 0}
        self.dropped_sim_time_s = 0.0
        self.js_gaps = GapStats("joint_state")
        self.depth_gaps = GapStats("depth_frame")
        self.render_ms: list[float] = []
        self.color_render_ms: list[float] = []
        self.color_errors = 0
        self.oracle_detections = False
        self.sensor_errors = 0
        # Commands: received (valid), applied (the newest of a drain), superseded (a newer valid one
        # came in the same drain), seq_gaps (seq numbers never received: lost before the twin saw them).
        self.fresh = {"commands_received": 0, "commands_applied": 0, "commands_superseded": 0,
                      "commands_seq_gaps": 0, "largest_drain": 0, "last_applied_seq": None}
        # Command watchdog (watchdog.command_timeout_ms): commands stopped while the arm was moving
        # -> hold where it is.
        self.command_timeout_s = cfg.watchdog.command_timeout_ms / 1000.0
        self._last_cmd_t: float | None = None
        self._last_cmd_moving = False
        self.watchdog = {"trips": 0, "events": []}

    @property
    def max_joint_state_gap_s(self) -> float:
        return self.js_gaps.max_s

    # ---- handlers: validate, count what is rejected, never raise into the LCM loop
    def _guarded(self, name: str, fn, data: bytes) -> None:
        try:
            fn(data)
        except messages.MessageRejected as e:
            self.sim.monitor.reject(name, e.reason)
        except Exception as e:  # a bug must not take the twin down mid-run; it is counted and reported
            self.sim.monitor.reject(name, f"internal_error: {type(e).__name__}")
            print(f"pathformer-sim: error handling {name}: {e!r}", file=sys.stderr, flush=True)

    def _on_plan(self, channel: str, data: bytes) -> None:
        self._pending_plan = data   # latest-value slot

    def _apply_plan(self, d: bytes) -> None:
        msg, w = messages.decode_plan(d)
        self.sim.set_plan(w, cells=list(msg.cells), phases=list(msg.phases))

    def _estop(self, data: bytes) -> None:
        m = messages.decode_estop(data)
        if not m.engage:   # clearing needs an authorised sender; stopping is anyone's right
            try:
                self.command_verifier.verify(m, self.cfg.channels.estop)
            except auth.AuthRejected as e:
                raise messages.MessageRejected("auth_" + e.reason, str(e)) from e
        self.sim.set_estop(bool(m.engage), m.source)

    def _apply_pending(self) -> None:
        """Called with self.lock held after a drain: e-stops in order, then the newest valid command."""
        estops, self._pending_estops = self._pending_estops, []
        for d in estops:
            self._guarded("estop", self._estop, d)
        plan, self._pending_plan = self._pending_plan, None
        if plan is not None:
            self._guarded("plan", self._apply_plan, plan)
        cmds, self._pending_cmds = self._pending_cmds, []
        if not cmds:
            return
        self.fresh["largest_drain"] = max(self.fresh["largest_drain"], len(cmds))
        newest = None
        gripper = GRIPPER_HOLD
        for d in cmds:
            try:
                msg, pos, vel = messages.decode_joint_command(d, self._last_seq)
                self.servo_verifier.verify(msg, self.cfg.channels.joint_command)
            except messages.MessageRejected as e:
                self.sim.monitor.reject("joint_command", e.reason)
                continue
            except auth.AuthRejected as e:
                self.sim.monitor.reject("joint_command", "auth_" + e.reason)
                continue
            except Exception as e:  # a bug must not take the twin down mid-run; it is counted and reported
                self.sim.monitor.reject("joint_command", f"internal_error: {type(e).__name__}")
                print(f"pathformer-sim: error handling joint_command: {e!r}", file=sys.stderr, flush=True)
                continue
            if self._last_seq is not None and msg.seq > self._last_seq + 1:
                self.fresh["commands_seq_gaps"] += msg.seq - self._last_seq - 1
            self._last_seq = msg.seq
            self.fresh["commands_received"] += 1
            if newest is not None:
                self.fresh["commands_superseded"] += 1
            newest = (msg, pos, vel)
            # A gripper action is an event, not a state: a superseded OPEN / CLOSE is kept unless a
            # newer command names its own action.
            if msg.gripper != GRIPPER_HOLD:
                gripper = msg.gripper
        if newest is None:
            return
        msg, pos, vel = newest
        self.sim.command(pos, vel, gripper, msg.utime)
        self.fresh["commands_applied"] += 1
        self.fresh["last_applied_seq"] = int(msg.seq)
        self._last_cmd_t = time.monotonic()
        self._last_cmd_moving = bool(np.any(np.abs(vel) > 1e-6))

    def _check_command_watchdog(self) -> None:
        """No command for command_timeout_ms after one that was still moving: hold where the arm is."""
        if self._last_cmd_t is None or not self._last_cmd_moving:
            return
        silence = time.monotonic() - self._last_cmd_t
        if silence <= self.command_timeout_s:
            return
        self._last_cmd_moving = False
        s = self.sim
        s.q_target = s.q.copy()
        self.watchdog["trips"] += 1
        if len(self.watchdog["events"]) < 50:
            self.watchdog["events"].append({"t_s": round(s.time_s, 4), "silence_s": round(silence, 4),
                                            "last_applied_seq": self.fresh["last_applied_seq"]})
        s.monitor.event("command_watchdog_hold", s.time_s, silence_s=round(silence, 4))

    # ---- servo thread
    def publish_joint_state(self) -> None:
        if not self.arm_on_bus:
            return
        s = self.sim
        with self.lock:
            m = messages.joint_state(s.q, s.qd, s.gripper_closed, s.gripper_width_m,
                                     s.held_label if self.grasp_signal else "")
        self.lc.publish(self.cfg.channels.joint_state, m.encode())
        self.published["joint_state"] += 1

    def _drain_until(self, deadline: float) -> None:
        """Until `deadline` (monotonic): waits for messages; whenever some arrive, takes everything
        pending off the bus (at most MAX_MESSAGES_PER_DRAIN), then acts on it (_apply_pending).
        When already late, drains and applies once and returns."""
        fd = self.lc.fileno()
        while True:
            r, _, _ = select.select([fd], [], [], max(deadline - time.monotonic(), 0.0))
            if r:
                for _ in range(MAX_MESSAGES_PER_DRAIN):
                    self.lc.handle()      # only collects bytes (see __init__)
                    r, _, _ = select.select([fd], [], [], 0.0)
                    if not r:
                        break
                with self.lock:
                    self._apply_pending()
            with self.lock:
                self._check_command_watchdog()
            if not r or time.monotonic() >= deadline:
                return

    def run(self, duration_s: float | None = None) -> None:
        """Runs the servo loop in the calling thread and the sensors in a second one until
        self.stop or duration_s."""
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
        ready, go = threading.Event(), threading.Event()
        t0_box: list[float] = []
        sensors = threading.Thread(target=self._sensor_main, args=(ready, go, t0_box, duration_s), name="twin-sensors",
                                   daemon=True)
        sensors.start()
        # The colour camera's GL context is made in the sensor thread (it renders there) before the
        # clock starts: its set-up holds the interpreter for a few hundred ms, a joint-state gap otherwise.
        ready.wait(timeout=30.0)
        t0 = time.monotonic()
        t0_box.append(t0)
        go.set()
        try:
            self._servo_loop(t0, duration_s)
        finally:
            self.stop = True
            sensors.join(timeout=5.0)

    def _servo_loop(self, t0: float, duration_s: float | None) -> None:
        period = 1.0 / self.cfg.rates.joint_state_hz
        dt = self.sim.cfg.timestep_s
        sim_t0 = self.sim.time_s
        next_js = 0.0
        while not self.stop:
            now = time.monotonic() - t0
            if duration_s is not None and now >= duration_s:
                break
            if now >= next_js:
                self._drain_until(0.0)   # what arrived meanwhile (e.g. while this process was stopped) first
                with self.lock:
                    behind = now - (self.sim.time_s - sim_t0 + self.dropped_sim_time_s)
                    n = int(behind / dt)
                    if n > MAX_CATCH_UP_STEPS:
                        self.dropped_sim_time_s += (n - MAX_CATCH_UP_STEPS) * dt
                        n = MAX_CATCH_UP_STEPS
                    if n > 0:
                        self.sim.step(n)
                self.publish_joint_state()
                self.js_gaps.tick(time.monotonic())
                next_js = max(next_js + period, now)
            # Commands arriving meanwhile are applied at once (physics catches up in a batch at
            # the next joint state).
            self._drain_until(t0 + next_js)

    # ---- sensor thread
    def _sensor_main(self, ready: threading.Event, go: threading.Event, t0_box: list, duration_s: float | None) -> None:
        try:
            if self.sim.cfg.color:
                with self.lock:
                    self.sim.render_color()
        except Exception as e:  # reported; depth keeps flowing, every colour frame then counts an error
            print(f"pathformer-sim: colour camera: {e}", file=sys.stderr, flush=True)
        finally:
            ready.set()
        go.wait()
        self._sensor_loop(t0_box[0], duration_s)

    def _sensor_loop(self, t0: float, duration_s: float | None) -> None:
        r = self.cfg.rates
        periods = {"depth": 1.0 / r.depth_hz}
        if self.oracle_detections:   # ground truth on detections_t only when asked for (an oracle)
            periods["det"] = 1.0 / r.detections_hz
        next_due = {k: 0.0 for k in periods}
        snap = mujoco.MjData(self.sim.model)
        while not self.stop:
            now = time.monotonic() - t0
            if duration_s is not None and now >= duration_s:
                break
            due = [k for k in periods if now >= next_due[k]]
            if due:
                try:
                    with self.lock:
                        self.sim.snapshot(snap)
                    if "depth" in due:
                        self._publish_depth(snap)
                    if "det" in due:
                        self._publish_detections(snap)
                except Exception as e:  # counted and reported; the sensors keep running
                    self.sensor_errors += 1
                    if self.sensor_errors <= 5:
                        print(f"pathformer-sim: sensor error: {e!r}", file=sys.stderr, flush=True)
                for k in due:
                    next_due[k] = max(next_due[k] + periods[k], now)
            time.sleep(max(min(min(next_due.values()) - (time.monotonic() - t0), 0.05), 0.0))
        self.sim.close_renderers()   # the GL context belongs to this thread

    def _publish_depth(self, snap: mujoco.MjData) -> None:
        cam = self.sim.camera
        t = time.monotonic()
        mm = cam.to_uint16_mm(self.sim.render_depth(snap))
        t_color = time.monotonic()
        rgb = None
        if self.sim.cfg.color and self.color_errors < 5:
            try:
                rgb = self.sim.render_color(snap)
            except Exception as e:  # no GL: the frame goes out depth-only (COLOR_NONE), never not at all
                self.color_errors += 1
                print(f"pathformer-sim: colour render failed ({e!r}); publishing depth only", file=sys.stderr, flush=True)
        if len(self.render_ms) < 100_000:
            self.render_ms.append((t_color - t) * 1e3)
            if rgb is not None:
                self.color_render_ms.append((time.monotonic() - t_color) * 1e3)
        m = messages.depth_frame(mm, cam.fx, cam.fy, cam.cx, cam.cy, cam.T_base_camera, cam.quaternion_xyzw,
                                 color_rgb8=rgb)
        self.lc_sensors.publish(self.cfg.channels.depth_frame, m.encode())
        self.published["depth_frame"] += 1
        self.depth_gaps.tick(time.monotonic())

    def _publish_detections(self, snap: mujoco.MjData) -> None:
        dets = self.sim.detections(snap)
        self.lc_sensors.publish(self.cfg.channels.detections, messages.detections(dets).encode())
        self.published["detections"] += 1

    def timing_summary(self) -> dict:
        ms = np.asarray(self.render_ms) if self.render_ms else np.zeros(1)
        cms = np.asarray(self.color_render_ms) if self.color_render_ms else np.zeros(1)
        return {"color_render_ms": {"p50": round(float(np.median(cms)), 2), "max": round(float(cms.max()), 2)},
                "joint_state_gaps": self.js_gaps.summary(), "depth_frame_gaps": self.depth_gaps.summary(),
                "fresh_data": dict(self.fresh), "command_watchdog": dict(self.watchdog),
                "auth": {"joint_command": self.servo_verifier.summary(), "estop_clear": self.command_verifier.summary()},
                "depth_render_ms": {"p50": round(float(np.median(ms)), 2), "max": round(float(ms.max()), 2)},
                "sensor_errors": self.sensor_errors, "color_errors": self.color_errors}

    def close(self) -> None:
        for s in self._subs:
            try:
                self.lc.unsubscribe(s)
            except Exception:
                pass


def _parse_vector(text: str, n: int, what: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in text.replace(",", " ").split()])
    except ValueError as e:
        raise SystemExit(f"--{what}: {e}")
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise SystemExit(f"--{what}: expected {n} finite numbers, got {text!r}")
    return v


def load_scene(args) -> Scene:
    if args.scene_json:
        p = Path(args.scene_json)
        try:
            lines = [l for l in p.read_text().splitlines() if l.strip()]
            records = [json.loads(l) for l in lines] if p.suffix == ".jsonl" else [json.loads(p.read_text())]
        except (OSError, json.JSONDecodeError) as e:
            raise SystemExit(f"--scene-json {p}: {e}")
        if not 0 <= args.scene_index < len(records):
            raise SystemExit(f"--scene-index {args.scene_index}: {p} has {len(records)} scenes")
        from ..scenes import SceneObject
        rec = records[args.scene_index]
        return Scene(rec.get("density", "custom"), tuple(SceneObject.from_dict(o) for o in rec["objects"]))
    return generate_scene(np.random.default_rng(args.scene_seed), SceneConfig(), args.density)


def home_pose(chain, p_m: np.ndarray) -> np.ndarray:
    q, ok = robot_mod.ik_tool_down(chain, p_m[None], robot_mod.TOOL_DOWN_SEEDS)
    if not ok[0]:
        raise SystemExit(f"--home-m {p_m.tolist()}: no tool-down IK solution")
    return q[0]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pathformer-sim", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", help="LCM channel config (default: $PATHFORMER_LCM_CONFIG or config/lcm_channels.yaml)")
    ap.add_argument("--lcm-url", help="override the config's lcm_url")
    ap.add_argument("--dump-config", action="store_true", help="print the effective LCM config and exit")
    ap.add_argument("--dump-mjcf", metavar="FILE", help="write the generated MJCF and exit")
    g = ap.add_argument_group("scene")
    g.add_argument("--scene-seed", type=int, default=0, help="generate_scene(default_rng(seed))")
    g.add_argument("--density", choices=DENSITIES, help="clutter level of the generated scene")
    g.add_argument("--scene-json", help="a scene dict (.json) or a corpus scenes.jsonl")
    g.add_argument("--scene-index", type=int, default=0, help="line of --scene-json (.jsonl)")
    g.add_argument("--urdf", help="robot URDF (default: models/robots/lite6.urdf)")
    g.add_argument("--home-m", default="0.2 0 0.2", help="initial TCP position (tool down), metres")
    g = ap.add_argument_group("camera")
    g.add_argument("--width", type=int, default=CameraConfig.width)
    g.add_argument("--height", type=int, default=CameraConfig.height)
    g.add_argument("--hfov-deg", type=float, default=CameraConfig.hfov_deg)
    g.add_argument("--camera-position-m", default=" ".join(map(str, CameraConfig.position_m)))
    g.add_argument("--camera-look-at-m", default=" ".join(map(str, CameraConfig.look_at_m)))
    g.add_argument("--camera-sees-robot", action="store_true", help="render the arm too (default: ideal self-filter)")
    g.add_argument("--no-noise", action="store_true", help="exact depth and detections")
    g.add_argument("--oracle-detections", action="store_true",
                   help="publish ground-truth detections_t (an oracle for measuring what perception costs; "
                        "the daemon reads them only with its own --oracle-detections)")
    g.add_argument("--no-color", action="store_true",
                   help="publish depth only (no aligned colour image, no GL needed)")
    g = ap.add_argument_group("events and monitor")
    g.add_argument("--inject", action="append", choices=INJECTIONS, default=[],
                   help="inject an event (repeatable): slip at grasp, occlusion of the camera, drift of an "
                        "obstacle into the remaining path, nudge of the pick target, miss of the first grasp, drop of the held object (see above)")
    g.add_argument("--no-grasp-signal", action="store_true",
                   help="publish holding_label \"\" always, as the real Lite 6 gripper (which senses no grasp)")
    g.add_argument("--inject-trigger", choices=TRIGGERS, default=InjectConfig.trigger,
                   help="what --inject-delay-s counts from: the first joint command (default), the first "
                        "plan_t, or the gripper closing on an object")
    g.add_argument("--inject-delay-s", type=float, default=InjectConfig.delay_s,
                   help="seconds after the trigger")
    g.add_argument("--inject-duration-s", type=float, default=InjectConfig.duration_s,
                   help="occlusion: how long the occluder stays")
    g.add_argument("--nudge-m", type=float, default=InjectConfig.nudge_m, help="nudge: how far the target moves")
    g.add_argument("--drift-speed-m-s", type=float, default=InjectConfig.drift_speed_m_s,
                   help="drift: speed of the obstacle sliding onto the path")
    g.add_argument("--monitor-out", help="write the monitor summary JSON here on exit")
    g.add_argument("--duration-s", type=float, help="exit after this many seconds")
    g.add_argument("--seed", type=int, default=0, help="noise seed")
    return ap


def sim_from_args(args) -> TwinSim:
    """The TwinSim that the parsed arguments of build_parser() describe (also used by the xArm
    controller stand-in of the tests, which takes the same scene / camera / injection options)."""
    camera = CameraConfig(width=args.width, height=args.height, hfov_deg=args.hfov_deg,
                          position_m=tuple(_parse_vector(args.camera_position_m, 3, "camera-position-m")),
                          look_at_m=tuple(_parse_vector(args.camera_look_at_m, 3, "camera-look-at-m")),
                          sees_robot=args.camera_sees_robot)
    twin_cfg = TwinConfig(noise=not args.no_noise, seed=args.seed, camera=camera, color=not args.no_color,
                          inject=InjectConfig(events=tuple(dict.fromkeys(args.inject)), trigger=args.inject_trigger,
                                              delay_s=args.inject_delay_s, duration_s=args.inject_duration_s,
                                              nudge_m=args.nudge_m, drift_speed_m_s=args.drift_speed_m_s))
    return TwinSim(load_scene(args), twin_cfg, args.urdf)


class _StopFlag:
    """Set by SIGINT / SIGTERM; installed before the (slow) set-up so that a stop during it still
    ends in a clean exit with the monitor summary."""

    def __init__(self):
        self.node: TwinNode | None = None
        self.requested = False

    def __call__(self, signum, frame):
        self.requested = True
        if self.node is not None:
            self.node.stop = True


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    stop = _StopFlag()
    if not (args.dump_config or args.dump_mjcf):
        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)
    try:
        cfg = load_config(args.config)
    except ValueError as e:
        print(f"pathformer-sim: {e}", file=sys.stderr)
        return 2
    if args.lcm_url:
        cfg = dataclasses.replace(cfg, lcm_url=args.lcm_url)
    if args.dump_config:
        sys.stdout.write(cfg.to_yaml())
        return 0
    try:
        sim = sim_from_args(args)
        camera, twin_cfg = sim.cfg.camera, sim.cfg
    except ValueError as e:
        print(f"pathformer-sim: {e}", file=sys.stderr)
        return 2
    if args.dump_mjcf:
        Path(args.dump_mjcf).write_text(sim.mjcf)
        return 0
    if twin_cfg.color:
        try:   # a GL probe now, so that a machine without GL fails at start with the fix, not per frame
            ColorCamera(sim.model, camera, sim.camera.fy).close()
        except RuntimeError as e:
            print(f"pathformer-sim: {e}", file=sys.stderr)
            return 2
    sim.set_joint_positions(home_pose(sim.chain, _parse_vector(args.home_m, 3, "home-m")))
    sim.settle()
    try:
        lcm_types.load()
        node = TwinNode(sim, cfg)
    except auth.KeyFileError as e:   # refuse to start: a key is missing, malformed or readable by others
        print(f"pathformer-sim: {e}", file=sys.stderr)
        if args.monitor_out:
            sim.monitor.write(args.monitor_out, error=str(e), scene=sim.scene.to_dict())
        return 2
    except (RuntimeError, OSError) as e:   # lcm-gen missing, LCM cannot open the URL, ...
        print(f"pathformer-sim: cannot join the LCM bus {cfg.lcm_url}: {e}", file=sys.stderr)
        if args.monitor_out:
            sim.monitor.write(args.monitor_out, error=str(e), scene=sim.scene.to_dict())
        return 1
    node.oracle_detections = args.oracle_detections
    node.grasp_signal = not args.no_grasp_signal
    stop.node = node
    node.stop = stop.requested
    t_start = time.monotonic()
    print(f"pathformer-sim: {len(sim.scene.objects)} objects, camera {camera.width}x{camera.height}, "
          f"url {cfg.lcm_url}, injections {list(twin_cfg.inject.events) or 'none'}", file=sys.stderr, flush=True)
    try:
        node.run(args.duration_s)
    finally:
        node.close()
        if args.monitor_out:
            sim.monitor.write(args.monitor_out, wall_time_s=round(time.monotonic() - t_start, 3),
                              sim_time_s=round(sim.time_s, 4), published=node.published,
                              dropped_sim_time_s=round(node.dropped_sim_time_s, 4),
                              max_joint_state_gap_s=round(node.max_joint_state_gap_s, 4),
                              **node.timing_summary(), objects_final=sim.object_positions(),
                              # The arm's end state, for trials judged on the twin's truth (not
                              # on the daemon's claim): where the TCP is, whether it still moves,
                              # what the gripper holds.
                              tcp_final_m=sim.tcp_pose()[:3, 3].round(5).tolist(),
                              joint_speed_final_rad_s=round(float(np.max(np.abs(sim.qd))), 5),
                              held_final={"label": sim.held_label, "index": int(sim.held)},
                              scene=sim.scene.to_dict(), injections=list(twin_cfg.inject.events),
                              inject_trigger=twin_cfg.inject.trigger)
    return 0


if __name__ == "__main__":
    sys.exit(main())
