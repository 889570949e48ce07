"""pathformer-view: the operator's browser page for a running cell (viser, served on loopback).

  pathformer-view                          # http://127.0.0.1:8080
  pathformer-view --host 0.0.0.0 --port 9000 --key-id cmd

Read-mostly: it subscribes to every channel of config/lcm_channels.yaml and draws what the cell
believes (the arm at its measured joint state and a ghost at the commanded one, the table, the depth
points, the decoded plan, the executed TCP trail, the detections) and the daemon's status. The only
things it publishes are what an operator asks for on the page: a task request, an e-stop, a clear,
signed like pathformer_cmd's (see commands.py); the daemon decides as it does for any sender.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from .. import robot
from ..sim import lcm_types
from ..sim.config import load_config
from ..sim.mjcf import TABLE_HALF_M
from .commands import CommandError, Commander
from .foxglove_bridge import DEFAULT_PORT as FOXGLOVE_PORT
from .foxglove_bridge import FoxgloveBridge
from .record import Recorder, channel_types, read_recording
from .replay import Player, handlers
from .state import RESULT_NAMES, STATE_NAMES, ViewConfig, ViewState

RENDER_HZ = 20.0             # scene updates per second pushed to the browsers
SLOW_EVERY = 4               # detections, trail, panels: every 4th render tick (5 Hz)
GHOST_RGBA = (0.3, 0.8, 1.0, 0.35)
ARM_RGB = (0.85, 0.85, 0.88)
PLAN_RGB = (40, 200, 90)
FALLBACK_RGB = (230, 120, 30)  # a plan of the classical fallback planner is drawn in another colour
TRAIL_RGB = (220, 40, 160)


def _fmt_q(q) -> str:
    return "—" if q is None else " ".join(f"{v:+.4f}" for v in q)


class View:
    def __init__(self, host: str, port: int, key_id: str | None, lcm_url: str | None = None,
                 cfg: ViewConfig = ViewConfig(), urdf: Path | None = None, record: Path | None = None,
                 replay: Path | None = None, foxglove_port: int | None = None, foxglove_host: str = "127.0.0.1"):
        import viser
        from viser.extras import ViserUrdf

        self.cfg_lcm = load_config(None)
        self.ch = self.cfg_lcm.channels
        lcm_types.load()
        self.chain = robot.load_chain(urdf)
        self.view_cfg = cfg
        self.recorder = self.bridge = self.player = self.lc = None
        self.recording = None
        self.clients = {"connected": 0, "disconnected": 0, "last": ""}
        self._clients_lock = threading.Lock()
        if replay is not None:
            # A replay never touches the bus: no LCM, no commands, no recording.
            self.recording = read_recording(replay, self.cfg_lcm)
            print(f"pathformer-view: replay {self.recording.summary()}", file=sys.stderr, flush=True)
            self.player = Player(self.recording, lambda clock: ViewState(cfg, self.chain, clock=clock), self._swap_state)
            self.state = self.player.state
            key_id = None
        else:
            import lcm
            self.state = ViewState(cfg, self.chain)
            self._handlers = handlers(self.state)
            self.lc = lcm.LCM(lcm_url or self.cfg_lcm.lcm_url)
            for key, (name, _t) in channel_types(self.cfg_lcm).items():
                s = self.lc.subscribe(name, lambda _ch, data, key=key: self._on_lcm(key, data))
                s.set_queue_capacity(self.cfg_lcm.queue.length * 4)
            if record is not None:
                self.recorder = Recorder(record, self.cfg_lcm, depth_max_hz=cfg.record_depth_max_hz,
                                         chain=self.chain)
            if foxglove_port is not None:
                self.bridge = FoxgloveBridge(self.cfg_lcm, foxglove_host, foxglove_port, depth_max_hz=cfg.depth_max_hz,
                                             chain=self.chain, view_cfg=cfg)
        self.commander = Commander(self.lc, self.ch, key_id) if key_id else None
        self.stop = False

        self.server = viser.ViserServer(host=host, port=port, label="PathFormer operator view", verbose=False)
        sc = self.server.scene
        cam = self.server.initial_camera   # beside and above the table, looking at the workspace
        cam.position, cam.look_at, cam.up = (0.95, -0.85, 0.75), (0.2, 0.0, 0.1), (0.0, 0.0, 1.0)
        urdf_path = urdf or robot.default_urdf_path()
        self.arm = ViserUrdf(self.server, urdf_path, root_node_name="/arm", mesh_color_override=ARM_RGB)
        self.ghost = ViserUrdf(self.server, urdf_path, root_node_name="/ghost", mesh_color_override=GHOST_RGBA)
        self.ghost.show_visual = False      # until the first joint command arrives
        sc.add_box("/table", color=(150, 120, 90), dimensions=tuple(2 * h for h in TABLE_HALF_M),
                   position=(0.0, 0.0, -TABLE_HALF_M[2]), opacity=0.6, cast_shadow=False)
        sc.add_grid("/grid", width=1.4, height=1.4, cell_size=0.1, section_size=0.5, position=(0, 0, 0.0005))
        sc.add_frame("/base", axes_length=0.1, axes_radius=0.004)
        self.cloud = sc.add_point_cloud("/depth_points", np.zeros((1, 3), np.float32), np.zeros((1, 3), np.uint8),
                                        point_size=0.003, visible=False)
        self.plan_h = None
        self.trail_h = None
        self.det_h: list = []
        self._build_gui()
        self._drawn = {}
        self._drawn_q = None        # (utime, q, gripper) of the pose last drawn
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    # ---- sources: the bus (live) or a recording (replay)
    def _on_lcm(self, key: str, data: bytes) -> None:
        for sink in (self.recorder, self.bridge):
            if sink is not None:
                sink.on_message(key, data)          # never raise (their own guards)
        h = self._handlers.get(key)
        if h is not None:
            h(data)

    def _swap_state(self, state: ViewState) -> None:
        """A replay seek: a new state, everything redrawn from it."""
        self.state = state
        self._drawn = {}
        self._drawn_q = None

    def _on_connect(self, client) -> None:
        with self._clients_lock:
            self.clients["connected"] += 1
        if self.player is not None:
            self.player.start_once()            # a replay plays from the start for the first page

    def _on_disconnect(self, client) -> None:
        # A browser closing, reloading or losing its network mid-stream: counted and shown, the
        # view keeps serving the others (viser drops that client's queue).
        with self._clients_lock:
            self.clients["connected"] -= 1
            self.clients["disconnected"] += 1
            self.clients["last"] = time.strftime("%H:%M:%S")
        print(f"pathformer-view: browser {client.client_id} disconnected", file=sys.stderr, flush=True)

    # ---- the page's panel and controls
    def _build_gui(self) -> None:
        g = self.server.gui
        with g.add_folder("Daemon"):
            self.md_status = g.add_markdown("**state**: waiting for status_t")
            self.md_log = g.add_markdown("")
        with g.add_folder("Command"):
            self.txt_instruction = g.add_text("Instruction", "",
                                              hint="free text, as pathformer_cmd task: pick cube > place in container")
            self.btn_task = g.add_button("Send task", icon=None)
            self.vec_reach = g.add_vector3("Reach (mm)", (200.0, -230.0, 5.0), step=1.0)
            self.btn_reach = g.add_button("Reach")
            self.btn_estop = g.add_button("E-STOP", color="red")
            self.btn_clear = g.add_button("Clear e-stop")
            self.md_cmd = g.add_markdown("commands: " + ("signed as key `%s`" % self.commander.key_id if self.commander
                                                         else "disabled (a replay)" if self.player
                                                         else "disabled (started with --read-only)"))
        if self.player is not None:
            with g.add_folder("Replay"):
                self.md_replay = g.add_markdown(self.recording.summary().replace("CUT SHORT", "**CUT SHORT**"))
                self.sl_time = g.add_slider("Time (s)", 0.0, max(self.player.duration_s, 0.1), 0.1, 0.0)
                self.btn_play = g.add_button("Play / pause")
                self.dd_speed = g.add_dropdown("Speed", ("0.25", "0.5", "1", "2", "4"), initial_value="1")
            self.sl_time.on_update(lambda e: self.player.seek(self.sl_time.value) if e.client is not None else None)
            self.btn_play.on_click(lambda _e: self.player.toggle())
            self.dd_speed.on_update(lambda _e: setattr(self.player, "speed", float(self.dd_speed.value)))
        with g.add_folder("Arm"):
            self.md_arm = g.add_markdown("")
        with g.add_folder("Bus", expand_by_default=False):
            self.md_bus = g.add_markdown("")
        for b, fn in ((self.btn_task, self._on_task), (self.btn_reach, self._on_reach),
                      (self.btn_estop, lambda: self._on_estop(True)), (self.btn_clear, lambda: self._on_estop(False))):
            b.on_click(lambda _e, fn=fn: fn())
        if self.commander is None:
            for b in (self.btn_task, self.btn_reach, self.btn_estop, self.btn_clear):
                b.disabled = True

    def _say(self, text: str) -> None:
        self.md_cmd.content = text

    def _on_task(self) -> None:
        try:
            rid = self.commander.task(self.txt_instruction.value)
            self._say(f"sent task request {rid}: {self.txt_instruction.value!s}")
        except CommandError as e:
            self._say(f"not sent: {e}")

    def _on_reach(self) -> None:
        try:
            rid = self.commander.task(reach_mm=self.vec_reach.value)
            self._say(f"sent reach request {rid}: {tuple(round(v, 1) for v in self.vec_reach.value)} mm")
        except CommandError as e:
            self._say(f"not sent: {e}")

    def _on_estop(self, engage: bool) -> None:
        self.commander.estop(engage)
        self._say("sent e-stop" if engage else "sent clear")

    # ---- threads
    def _lcm_loop(self) -> None:
        while not self.stop:
            self.lc.handle_timeout(50)

    def _render(self, tick: int) -> None:
        st = self.state
        with st.lock:
            v = dict(st.version)
            q, js_utime, q_cmd = st.q_measured, st.js_utime, st.q_commanded
            gripper = st.gripper
        if v.get("js") != self._drawn.get("js") and q is not None:
            self.arm.update_cfg(q)
            self._drawn["js"] = v.get("js")
            self._drawn_q = (js_utime, q, gripper)
        if v.get("cmd") != self._drawn.get("cmd") and q_cmd is not None:
            self.ghost.update_cfg(q_cmd)
            self.ghost.show_visual = True
            self._drawn["cmd"] = v.get("cmd")
        if v.get("cloud") != self._drawn.get("cloud"):
            with st.lock:
                pts, rgb = st.points
            if len(pts):
                self.cloud.points, self.cloud.colors, self.cloud.visible = pts, rgb, True
            else:
                self.cloud.visible = False
            self._drawn["cloud"] = v.get("cloud")
        if v.get("plan") != self._drawn.get("plan"):
            with st.lock:
                plan = st.plan
            self._draw_plan(plan)
            self._drawn["plan"] = v.get("plan")
        if tick % SLOW_EVERY:
            return
        st.update_trail()
        with st.lock:
            v = dict(st.version)
        if v.get("trail") != self._drawn.get("trail"):
            with st.lock:
                trail = np.array(st.trail)
            if self.trail_h is not None:
                self.trail_h.remove()
                self.trail_h = None
            if len(trail) >= 2:
                seg = np.stack([trail[:-1], trail[1:]], axis=1)
                self.trail_h = self.server.scene.add_line_segments("/trail", seg, TRAIL_RGB, thickness=3.0,
                                                                   thickness_units="screen")
            self._drawn["trail"] = v.get("trail")
        if v.get("det") != self._drawn.get("det"):
            with st.lock:
                dets = list(st.detections)
            self._draw_detections(dets)
            self._drawn["det"] = v.get("det")
        self._draw_panels()
        self._draw_arm_panel(q_cmd)
        if self.player is not None:
            p = self.player
            self.sl_time.value = round(p.position_s, 1)    # client None: not taken for a seek
            self.md_replay.content = (self.recording.summary().replace("CUT SHORT", "**CUT SHORT**") +
                                      f"  \n**t** = {p.position_s:.1f} / {p.duration_s:.1f} s, "
                                      + ("playing" if p.playing else "end of recording" if p.at_end else "paused")
                                      + f" x{p.speed:g}")

    def _draw_arm_panel(self, q_cmd) -> None:
        # The page states the joint state it draws (tests read it back; operators read the numbers).
        if self._drawn_q is None:
            return
        js_utime, q, gripper = self._drawn_q
        self.md_arm.content = (f"measured (drawn) utime={js_utime} q={_fmt_q(q)}  \n"
                               f"commanded q={_fmt_q(q_cmd)}  \n"
                               f"gripper {'closed' if gripper[0] else 'open'} {gripper[1] * 1000:.1f} mm"
                               + (f", holding {gripper[2]}" if gripper[2] else ""))

    def _draw_plan(self, plan) -> None:
        if self.plan_h is not None:
            self.plan_h.remove()
            self.plan_h = None
        if plan is None or len(plan[1]) < 2:
            return
        _, w, _, fallback = plan
        seg = np.stack([w[:-1], w[1:]], axis=1).astype(np.float32)
        self.plan_h = self.server.scene.add_line_segments("/plan", seg, FALLBACK_RGB if fallback else PLAN_RGB,
                                                          thickness=5.0, thickness_units="screen")

    def _draw_detections(self, dets) -> None:
        for h in self.det_h:
            h.remove()
        self.det_h = []
        sc = self.server.scene
        for i, (label, p, s, conf) in enumerate(dets):
            self.det_h.append(sc.add_box(f"/detections/{i}", color=(255, 210, 0), dimensions=tuple(np.maximum(s, 1e-3)),
                                         position=tuple(p), wireframe=True, cast_shadow=False))
            self.det_h.append(sc.add_label(f"/detections/{i}_label", f"{label} {conf:.2f}",
                                           position=tuple(p + np.array([0, 0, s[2] / 2 + 0.02]))))

    def _draw_panels(self) -> None:
        st = self.state
        with st.lock:
            s, lines, es = st.status, list(st.log_lines), st.estop_seen
            plan = st.plan
        if s is None:
            head = "**state**: no status_t yet"
        else:
            head = (f"**state**: {STATE_NAMES[s.state]}  \n**request**: {s.request_id} "
                    f"({RESULT_NAMES[s.result]})" + (f"  \n**error**: {s.error_message}" if s.error_message else ""))
        estop_on = (s is not None and s.state == 3)
        head += f"  \n**e-stop**: {'ENGAGED' if estop_on else 'clear'}"
        if es is not None:
            head += f" (last estop_t on the bus: {'engage' if es[0] else 'clear'} from {es[1]!s})"
        if plan is not None:
            head += (f"  \n**plan**: request {plan[0]}, {len(plan[2])} cells, {len(plan[1])} waypoints"
                     + (" (fallback planner)" if plan[3] else ""))
        head += f"  \n**bus**: {st.rejected_total()} rejected" + (" (see Bus)" if st.rejected_total() else "")
        self.md_status.content = head
        self.md_log.content = "  \n".join(f"`{rid}` {line}" for rid, line in lines[-8:]) or ""
        c = st.counters()
        rows = [f"| {ch} | {d['received']} | {d['accepted']} | {sum(d['rejected'].values())} |" for ch, d in c.items()]
        bad = [f"{ch}: {d['rejected']} — {d['last_error']}" for ch, d in c.items() if d["rejected"]]
        with self._clients_lock:
            cl = dict(self.clients)
        extra = [f"**browsers**: {cl['connected']} connected, {cl['disconnected']} disconnected"
                 + (f" (last at {cl['last']})" if cl["last"] else "")]
        if self.recorder is not None:
            n = sum(c["recorded"] for c in self.recorder.counts.values())
            extra.append(f"**recording** `{self.recorder.path}`: {n} messages"
                         + (f", ERROR {self.recorder.error}" if self.recorder.error else ""))
        if self.bridge is not None:
            nstd = sum(self.bridge.std.errors.values())
            extra.append(f"**foxglove** ws://…:{self.bridge.port}: {sum(self.bridge.published.values())} published"
                         + (f", {nstd} not converted to standard topics ({self.bridge.std.last_error})" if nstd else "")
                         + (f", ERROR {self.bridge.error}" if self.bridge.error else ""))
        self.md_bus.content = ("| channel | received | drawn | rejected |\n|---|---|---|---|\n" + "\n".join(rows) +
                               ("\n\n**rejected**: " + "; ".join(bad) if bad else "") + "\n\n" + "  \n".join(extra))

    def run(self, duration_s: float | None = None) -> None:
        th = threading.Thread(target=self._lcm_loop if self.player is None else self.player.run,
                              name="source", daemon=True)
        th.start()
        period = 1.0 / RENDER_HZ
        t_end = None if duration_s is None else time.monotonic() + duration_s
        tick = 0
        next_t = time.monotonic()
        while not self.stop and (t_end is None or time.monotonic() < t_end):
            try:
                self._render(tick)
            except Exception as e:   # a drawing bug is reported on the page and the view keeps serving
                self.md_cmd.content = f"render error: {type(e).__name__}: {e}"
            tick += 1
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
            if time.monotonic() - next_t > 1.0:
                next_t = time.monotonic()
        self.stop = True
        if self.player is not None:
            self.player.stop = True
        th.join(timeout=1)
        if self.recorder is not None:
            self.recorder.close()
            print(f"pathformer-view: recorded {self.recorder.path} ({self.recorder.path.stat().st_size} bytes)",
                  file=sys.stderr, flush=True)
        if self.bridge is not None:
            self.bridge.stop()
        self.server.stop()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="pathformer-view", description=__doc__.split("\n\n")[0])
    ap.add_argument("--host", default="127.0.0.1", help="listen address (loopback only by default)")
    ap.add_argument("--port", type=int, default=8080)
    ap.add_argument("--key-id", default="cmd", help="command-sender key that signs the page's commands")
    ap.add_argument("--read-only", action="store_true", help="no controls: never publish anything")
    ap.add_argument("--lcm-url", default=None, help="override lcm_url of config/lcm_channels.yaml")
    ap.add_argument("--depth-stride", type=int, default=ViewConfig.depth_stride_px)
    ap.add_argument("--duration-s", type=float, default=None, help="exit after this long (tests, benchmarks)")
    ap.add_argument("--record", type=Path, default=None, metavar="FILE.mcap", help="record the bus while serving")
    ap.add_argument("--record-depth-max-hz", type=float, default=ViewConfig.record_depth_max_hz)
    ap.add_argument("--replay", type=Path, default=None, metavar="FILE.mcap",
                    help="play a recording into the page (no bus, no commands)")
    ap.add_argument("--foxglove", action="store_true", help="also serve the bus on a Foxglove WebSocket server")
    ap.add_argument("--foxglove-port", type=int, default=FOXGLOVE_PORT)
    ap.add_argument("--nice", type=int, default=0,
                    help="once serving, lower the view's CPU priority by this much (a starved view drops bus "
                         "messages it would draw or record; the cell never waits for it)")
    a = ap.parse_args(argv)
    if a.depth_stride < 1:
        ap.error("--depth-stride must be >= 1")
    if a.replay is not None and (a.record is not None or a.foxglove):
        ap.error("--replay plays a file: it cannot --record or --foxglove")
    if a.replay is not None and not a.replay.is_file():
        ap.error(f"--replay {a.replay}: no such file")
    try:
        view = View(a.host, a.port, None if a.read_only else a.key_id, a.lcm_url,
                    ViewConfig(depth_stride_px=a.depth_stride, record_depth_max_hz=a.record_depth_max_hz),
                    record=a.record, replay=a.replay, foxglove_port=a.foxglove_port if a.foxglove else None,
                    foxglove_host=a.host)
    except Exception as e:
        print(f"pathformer-view: {type(e).__name__}: {e}", file=sys.stderr)
        return 1

    def _stop(*_):
        view.stop = True
    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    if a.nice > 0:
        # Once serving, a bystander on the robot's computer: on a small host the twin / the adapter
        # and the daemon must win every contest for a core (their 100 ms joint-state watchdog).
        os.nice(a.nice)
    print(f"pathformer-view: serving http://{a.host}:{a.port}" + (f", replaying {a.replay}" if a.replay else "")
          + (f", recording to {a.record}" if a.record else "")
          + (f", Foxglove on ws://{a.host}:{view.bridge.port}" if view.bridge else ""), flush=True)
    view.run(a.duration_s)
    return 0


if __name__ == "__main__":
    sys.exit(main())
