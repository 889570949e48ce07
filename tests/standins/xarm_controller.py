"""A stand-in for the UFactory xArm controller of a Lite 6, for tests: it speaks the controller's
TCP protocol (as xarm-python-sdk 1.18.4 uses it) for the codes a servo adapter needs, and moves
the twin's arm (pathformer.sim.physics.TwinSim, MuJoCo) instead of motors. The twin's depth
camera and detector stay on the LCM bus (pathformer.sim.twin.TwinNode with arm_on_bus=False), so
the whole chain runs: pathformer_rt -> LCM -> pathformer-xarm -> the real SDK -> TCP -> here.

Wire format (checked against the SDK): a request is u16 transaction id, u16 protocol id, u16
length (= 1 + payload), u8 function code, payload; a reply echoes the header (length = 2 +
payload), the code, a state byte (0x40 error, 0x20 warning, 0x10 not ready) and the payload.
Integers big-endian, floats fp32 little-endian. Reports: u32 size, then state | mode << 4, u16
command count, 7 fp32 angles, 6 fp32 pose, 7 fp32 torques (87 B, 'real', port 30003); 'normal'
(30001, 145 B) adds brake / enable bits, error, warning, offsets, load, sensitivities, gravity;
'rich' (30002, 245 B) adds arm type and axes.

Controller model: states 0..5 (1 moving, 2 idle, 4 stopped), mode 0 / 1 (servo); servo_j is
obeyed only with motion enabled, mode 1, no error and state not 4; a target outside the URDF
limits raises C23 (the controller's own joint-limit error). A restarted controller sits in state
4, mode 0, motion disabled.

Faults (a JSON line per request on the control port, default 30099; the reply carries the
monotonic time it took effect):
  {"op": "error", "code": 22}         controller error now (state 4, replies flagged 0x40)
  {"op": "stall", "s": 0.15}          no reports for s seconds (connections stay up)
  {"op": "block_servo", "s": 1.0}     the next servo_j is answered s seconds late
  {"op": "drop", "down_s": 1.0}       every connection closed, listeners down for down_s, then a
                                      restarted controller
  {"op": "version", "text": "..."}    what code 1 answers (another arm type, garbage)
  {"op": "garbage_reports", "on": 1}  report frames with NaN angles
  {"op": "warn", "code": 11}          a controller warning (replies flagged 0x20; 0 clears it)
  {"op": "drag", "joint": 1, "scale": 0.0, "s": 2.0}
                                      joint (1-based) moves at scale x its speed limit for s
                                      seconds (0: stalled; a brake, a collision, a failing motor)
  {"op": "stats"}                     counters and timestamps so far

Timing: a real controller handles a stop in its real-time loop; here the command connections'
threads can run at SCHED_FIFO (--rt-priority) so that a stop is not read late behind the physics
and the sensors on a loaded machine. Every set_state(4) is timed when its bytes arrived
(stop_rx_s) and when the state was 4 (state4_s).

  python tests/standins/xarm_controller.py --density empty --summary-out out/standin.json
"""
from __future__ import annotations

import json
import math
import os
import socket
import struct
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python_train"))

from pathformer import robot as robot_mod  # noqa: E402
from pathformer.sim import lcm_types, twin as twin_mod  # noqa: E402
from pathformer.sim.config import load_config  # noqa: E402

LITE6_VERSION = "6,9,LI1006A000001,AC1303A000001,v2.6.0"   # NUL-terminated on the wire (< 40 B)
PORT_CMD, PORT_NORMAL, PORT_RICH, PORT_REAL = 502, 30001, 30002, 30003
ST_ERR, ST_WARN, ST_NOT_READY = 0x40, 0x20, 0x10
DIGITAL_OUT_ADDR = 0x0A15
MAX_SAMPLES = 200_000


def _fp32(vals) -> bytes:
    return struct.pack("<%df" % len(vals), *vals)


class Controller:
    def __init__(self, node, host="127.0.0.1", report_hz=100.0, control_port=30099, rt_priority=0):
        self.node = node
        self.sim = node.sim
        self.lock = node.lock            # the twin's lock: physics steps and sensor snapshots
        self.host = host
        self.report_period = 1.0 / report_hz
        self.control_port = control_port
        self.rt_priority = rt_priority
        self.rt = ""
        self.stop_rx_s: list[float] = []
        self._rx_s = 0.0                 # when the bytes of the request being handled arrived
        self.state, self.mode, self.error, self.warn = 4, 0, 0, 0
        self.enabled = False
        self.tool_out = [0, 0]
        self.version = LITE6_VERSION
        self.cmd_num = 0                 # commands in the controller's cache (servo mode: none)
        self.stall_until = 0.0
        self.block_next_s = 0.0
        self.garbage_reports = False
        self.down = threading.Event()    # set while "dropped"
        self.conns: list[socket.socket] = []
        self.conns_lock = threading.Lock()
        self.listeners: dict[int, socket.socket] = {}
        self.stop = False
        self.counts: dict[str, int] = {}
        self.servo_rx_s: list[float] = []
        self.state4_s: list[float] = []
        self.report_sent_s = 0.0
        self.faults: list[dict] = []
        self.arm_speed_ratio_max = 0.0
        self._tcp = self.sim.tcp_pose()
        self._pending_q = None
        self._pending_tool = None
        self._hold(True)

    # ------------------------------------------------------------------ model
    def _count(self, k: str) -> None:
        self.counts[k] = self.counts.get(k, 0) + 1

    def _hold(self, engage: bool) -> None:
        with self.lock:
            self.sim.set_estop(engage, "controller")

    def _set_state(self, s: int) -> None:
        if s != 0:
            self._pending_q = None                # a stop drops a target not yet applied
        if s == 4:
            self.state4_s.append(time.monotonic())
            self.state = 4
            self._hold(True)
        elif s == 0:
            if self.error == 0 and self.enabled:
                self.state = 2
                self._hold(False)
        elif s == 3:
            self.state = 3
            self._hold(True)

    def _raise_error(self, code: int) -> None:
        self.error = code
        self._set_state(4)

    def _status_byte(self) -> int:
        b = 0
        if self.error:
            b |= ST_ERR
        if self.warn:
            b |= ST_WARN
        if self.state in (4, 5) or not self.enabled:
            b |= ST_NOT_READY
        return b

    def _moving(self) -> bool:
        return bool(np.max(np.abs(self.sim.q_target - self.sim.q)) > 1e-4)

    def _report_state(self) -> int:
        if self.state in (3, 4, 5):
            return self.state
        return 1 if self._moving() else 2

    # ------------------------------------------------------------------ commands
    def handle(self, code: int, payload: bytes) -> bytes | None:
        """The reply payload, or None for an unknown code (answered with an empty payload)."""
        self._count(f"code_{code}")
        if code == 1:
            return self.version.encode()[:39].ljust(40, b"\0")
        if code == 2:
            return b"LI1006XXXXXXXX".ljust(40, b"\0")
        if code == 11:                                   # motion enable (axis id, enable)
            if len(payload) >= 2:
                self.enabled = bool(payload[1])
                if not self.enabled:
                    self._set_state(4)
            return b""
        if code == 12 and payload:
            if payload[0] == 4:
                self.stop_rx_s.append(self._rx_s)
            self._set_state(payload[0])
            return b""
        if code == 13:
            return bytes([self._report_state()])
        if code == 14:
            return struct.pack(">H", self.cmd_num)
        if code == 15:
            return bytes([self.error, self.warn])
        if code == 16:
            self.error = 0
            return b""
        if code == 17:
            self.warn = 0
            return b""
        if code == 19 and payload:
            self.mode = payload[0]
            return b""
        if code == 29:
            return self._servo_j(payload)
        if code == 41:
            with self.lock:
                T = self.sim.tcp_pose()
            return _fp32(list(T[:3, 3] * 1000.0) + [math.pi, 0.0, 0.0])
        if code == 42:
            with self.lock:
                q = self.sim.q.copy()
            return _fp32(list(q) + [0.0])
        if code == 127:
            return self._tool_gpio(payload)
        return None

    def _servo_j(self, payload: bytes) -> bytes:
        now = time.monotonic()
        if len(self.servo_rx_s) < MAX_SAMPLES:
            self.servo_rx_s.append(now)
        if self.block_next_s > 0:
            s, self.block_next_s = self.block_next_s, 0.0
            self.faults.append({"op": "servo_blocked", "t": now, "s": s})
            time.sleep(s)
        if len(payload) < 40:
            self._count("servo_j_short")
            return b""
        vals = struct.unpack("<10f", payload[:40])
        q = np.asarray(vals[:6], float)
        if self.error or self.state in (3, 4, 5) or self.mode != 1 or not self.enabled:
            self._count("servo_j_refused")
            return b""
        if not np.all(np.isfinite(q)) or np.any(q < self.sim.lower - 1e-3) or np.any(q > self.sim.upper + 1e-3):
            self._count("servo_j_out_of_limits")
            self._raise_error(23)
            return b""
        # Applied by the physics thread at its next period (apply_pending): a reply never waits
        # for a batch of physics steps, as a real controller's servo interface does not.
        self._pending_q = q
        # cmd_num is the length of the controller's command cache, not a count of commands: a
        # servo_j (mode 1) replaces the target and never waits in it, so it stays 0. (The SDK
        # holds every other call, e.g. the gripper's tool GPIO, while it reads >= its maximum.)
        self.state = 1
        return b""

    def _tool_gpio(self, payload: bytes) -> bytes:
        if len(payload) < 7:
            return b""
        addr = struct.unpack(">H", payload[1:3])[0]
        value = int(struct.unpack("<f", payload[3:7])[0])
        if addr != DIGITAL_OUT_ADDR:
            return b""
        for i in (0, 1):                                 # mask bit 8 + i selects output i
            if value & (0x0100 << i):
                self.tool_out[i] = 1 if value & (1 << i) else 0
        self._pending_tool = list(self.tool_out)
        return b""

    def apply_pending(self) -> None:
        """Physics thread, once per period: the newest servo_j target and tool outputs."""
        q, self._pending_q = self._pending_q, None
        tool, self._pending_tool = self._pending_tool, None
        if q is None and tool is None:
            return
        with self.lock:
            if q is not None and not self.sim.estopped:
                # utime = physics time: the monitor judges the motion the controller was asked
                # for at the rate the commands reached it
                self.sim.command(q, None, 0, None)
            if tool == [0, 1] and not self.sim.gripper_closed:
                self.sim.close_gripper()
            elif tool == [1, 0] and self.sim.gripper_closed:
                self.sim.open_gripper()

    # ------------------------------------------------------------------ reports
    def report_frame(self, kind: str) -> bytes:
        # Never waits for the physics lock (a catch-up of physics steps holds it for milliseconds):
        # TwinSim replaces q and qd with new arrays each step, so reading the references is
        # consistent; the TCP pose is refreshed only when the lock is free at once.
        q = self.sim.q.copy()
        ratio = float(np.max(np.abs(self.sim.qd) / self.sim.vmax))
        if self.lock.acquire(blocking=False):
            try:
                self._tcp = self.sim.tcp_pose()
            finally:
                self.lock.release()
        T = self._tcp
        if ratio > self.arm_speed_ratio_max:
            self.arm_speed_ratio_max = ratio      # the arm's own speed / the URDF limit, sampled
        if self.garbage_reports:
            q[:] = float("nan")
        st = self._report_state() & 0x0F | (self.mode & 0x0F) << 4
        pose = list(T[:3, 3] * 1000.0) + [math.pi, 0.0, 0.0]
        body = bytes([st]) + struct.pack(">H", self.cmd_num) + _fp32(list(q) + [0.0]) + _fp32(pose) + _fp32([0.0] * 7)
        if kind != "real":
            bits = 0xFF if self.enabled else 0x00
            body += bytes([0xFF, bits, self.error, self.warn]) + _fp32([0.0] * 6) + _fp32([0.0] * 4) + bytes([3, 3]) \
                + _fp32([0.0, 0.0, -1.0])
        if kind == "rich":
            body += bytes([9, 6, 0, 0, 0, 0]) + bytes(245 - 4 - len(body) - 6)
        return struct.pack(">I", len(body) + 4) + body

    # ------------------------------------------------------------------ sockets
    def _listen(self, port: int, handler) -> None:
        srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        srv.bind((self.host, port))
        srv.listen(8)
        srv.settimeout(0.1)
        self.listeners[port] = srv

        def accept_loop():
            while not self.stop:
                if self.down.is_set():
                    time.sleep(0.01)
                    continue
                try:
                    c, _ = srv.accept()
                except (socket.timeout, OSError):
                    continue
                c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                with self.conns_lock:
                    self.conns.append(c)
                threading.Thread(target=handler, args=(c,), daemon=True).start()
        threading.Thread(target=accept_loop, daemon=True).start()

    def _serve_cmd(self, c: socket.socket) -> None:
        if self.rt_priority > 0:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
                self.rt = f"fifo {self.rt_priority}"
            except (AttributeError, OSError) as e:
                self.rt = f"normal ({e})"
        buf = b""
        try:
            while not self.stop:
                data = c.recv(4096)
                if not data:
                    break
                self._rx_s = time.monotonic()
                buf += data
                while len(buf) >= 6:
                    length = struct.unpack(">H", buf[4:6])[0]
                    if len(buf) < 6 + length:
                        break
                    frame, buf = buf[:6 + length], buf[6 + length:]
                    tid, prot = struct.unpack(">HH", frame[:4])
                    if length < 1:
                        continue
                    code, payload = frame[6], frame[7:]
                    if tid == 0 and prot == 2 and code == 0:   # the SDK's heartbeat
                        continue
                    out = self.handle(code, payload)
                    if out is None:
                        self._count("unknown_code")
                        out = b""
                    reply = struct.pack(">HHH", tid, prot, 2 + len(out)) + bytes([code, self._status_byte()]) + out
                    c.sendall(reply)
        except OSError:
            pass
        finally:
            self._close(c)

    def _serve_report(self, kind: str):
        def serve(c: socket.socket) -> None:
            nxt = time.monotonic()
            try:
                while not self.stop:
                    now = time.monotonic()
                    if now < self.stall_until:
                        time.sleep(0.001)
                        continue
                    c.sendall(self.report_frame(kind))
                    self.report_sent_s = time.monotonic()
                    nxt = max(nxt + self.report_period, now)
                    time.sleep(max(nxt - time.monotonic(), 0.0))
            except OSError:
                pass
            finally:
                self._close(c)
        return serve

    def _close(self, c: socket.socket) -> None:
        try:
            c.close()
        except OSError:
            pass
        with self.conns_lock:
            if c in self.conns:
                self.conns.remove(c)

    def drop(self, down_s: float) -> None:
        """Every connection closed, nothing accepted for down_s, then a restarted controller."""
        self.down.set()
        with self.conns_lock:
            conns = list(self.conns)
        for c in conns:
            try:
                c.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            self._close(c)
        self.state, self.mode, self.enabled, self.error = 4, 0, False, 0
        self._hold(True)

        def up():
            time.sleep(down_s)
            self.down.clear()
        threading.Thread(target=up, daemon=True).start()

    def drag(self, j: int, scale: float, s: float) -> None:
        """Joint j moves at most scale x its speed limit for s seconds (the physics clips each
        step to vmax; a new array, so the monitor keeps judging against the real limits)."""
        if not 0 <= j < len(self.sim.vmax) or not 0.0 <= scale <= 1.0 or not 0.0 < s <= 30.0:
            raise ValueError("drag: joint 1-6, scale in [0, 1], s in (0, 30]")
        v = np.array(self.sim.vmax, float)
        full = v.copy()
        v[j] *= scale
        self.sim.vmax = v

        def release():
            time.sleep(s)
            self.sim.vmax = full
        threading.Thread(target=release, daemon=True).start()

    # ------------------------------------------------------------------ control
    def _serve_control(self, c: socket.socket) -> None:
        f = c.makefile("rwb")
        try:
            for line in f:
                try:
                    req = json.loads(line)
                    rep = self.control(req)
                except (ValueError, KeyError, TypeError) as e:
                    rep = {"ok": False, "error": str(e)}
                f.write((json.dumps(rep) + "\n").encode())
                f.flush()
        except OSError:
            pass
        finally:
            c.close()

    def control(self, req: dict) -> dict:
        op = req["op"]
        t = time.monotonic()
        if op == "error":
            self._raise_error(int(req["code"]))
        elif op == "stall":
            self.stall_until = t + float(req["s"])
        elif op == "block_servo":
            self.block_next_s = float(req["s"])
        elif op == "drop":
            self.drop(float(req.get("down_s", 1.0)))
        elif op == "version":
            self.version = str(req["text"])
        elif op == "warn":
            self.warn = int(req["code"]) & 0xFF
        elif op == "garbage_reports":
            self.garbage_reports = bool(req["on"])
        elif op == "drag":
            self.drag(int(req["joint"]) - 1, float(req["scale"]), float(req["s"]))
        elif op == "stats":
            return {"ok": True, "t": t, **self.summary()}
        else:
            return {"ok": False, "error": f"unknown op {op!r}"}
        self.faults.append({"op": op, "t": t, **{k: v for k, v in req.items() if k != "op"}})
        return {"ok": True, "t": t, "last_report_s": self.report_sent_s}

    def start(self) -> None:
        self._listen(PORT_CMD, self._serve_cmd)
        self._listen(PORT_REAL, self._serve_report("real"))
        self._listen(PORT_NORMAL, self._serve_report("normal"))
        self._listen(PORT_RICH, self._serve_report("rich"))
        srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        srv.bind((self.host, self.control_port))
        srv.listen(4)
        srv.settimeout(0.2)

        def accept_control():
            while not self.stop:
                try:
                    c, _ = srv.accept()
                except (socket.timeout, OSError):
                    continue
                threading.Thread(target=self._serve_control, args=(c,), daemon=True).start()
        threading.Thread(target=accept_control, daemon=True).start()

    def summary(self) -> dict:
        iv = np.diff(self.servo_rx_s) * 1e3 if len(self.servo_rx_s) > 1 else np.zeros(0)
        iv = iv[iv <= 100.0]                             # within a stream
        pct = {f"p{q}": round(float(np.percentile(iv, q)), 3) for q in (50, 99)} if iv.size else {}
        return {"counts": self.counts, "servo_j_received": len(self.servo_rx_s), "servo_interval_ms": pct,
                "servo_rx_last_s": self.servo_rx_s[-1] if self.servo_rx_s else None,
                "state4_s": self.state4_s[-50:], "stop_rx_s": self.stop_rx_s[-50:], "rt": self.rt, "faults": self.faults, "state": self.state, "mode": self.mode,
                "error": self.error, "arm_speed_ratio_max": round(self.arm_speed_ratio_max, 4),
                "tcp_m": [round(float(v), 5) for v in self.tcp_now_m()]}

    def tcp_now_m(self) -> np.ndarray:
        """The TCP of the arm's current angles (forward kinematics of the URDF chain, no lock)."""
        T, _, _ = robot_mod.forward_kinematics(self.sim.chain, self.sim.q[None])
        return T[0, :3, 3]

    def servo_rx_between(self, t0: float, t1: float) -> list[float]:
        return [t for t in self.servo_rx_s if t0 <= t <= t1]


class ControlClient:
    """The tests' side of the control port (one JSON line per request)."""

    def __init__(self, host="127.0.0.1", port=30099, timeout_s=30.0):
        end = time.monotonic() + timeout_s
        while True:
            try:
                self.sock = socket.create_connection((host, port), timeout=5.0)
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        self.f = self.sock.makefile("rwb")

    def send(self, op: str, **kw) -> dict:
        self.f.write((json.dumps({"op": op, **kw}) + "\n").encode())
        self.f.flush()
        return json.loads(self.f.readline())

    def close(self) -> None:
        self.sock.close()


class ControllerNode(twin_mod.TwinNode):
    """The twin's node with the arm off the bus; its physics thread applies what the controller
    received (publish_joint_state is the once-per-period hook of TwinNode's servo loop)."""
    controller: "Controller | None" = None

    def publish_joint_state(self) -> None:
        if self.controller is not None:
            self.controller.apply_pending()


def main(argv=None) -> int:
    ap = twin_mod.build_parser()
    ap.prog = "xarm_controller"
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--report-hz", type=float, default=100.0)
    ap.add_argument("--control-port", type=int, default=30099)
    ap.add_argument("--version-reply", default=LITE6_VERSION, help="what code 1 answers (another arm: '6,5,...')")
    ap.add_argument("--nice", type=int, default=0, help="CPU priority (a real controller has its own machine)")
    ap.add_argument("--summary-out", help="write the controller's counters (JSON) here on exit")
    ap.add_argument("--rt-priority", type=int, default=0,
                    help="SCHED_FIFO priority of the command connections' threads (0 = normal scheduling)")
    args = ap.parse_args(argv)
    import signal
    if args.nice:
        try:
            os.setpriority(os.PRIO_PROCESS, 0, args.nice)
        except OSError as e:
            print(f"xarm_controller: nice {args.nice} refused: {e}", file=sys.stderr)
    cfg = load_config(args.config)
    sim = twin_mod.sim_from_args(args)
    sim.set_joint_positions(twin_mod.home_pose(sim.chain, twin_mod._parse_vector(args.home_m, 3, "home-m")))
    sim.settle()
    lcm_types.load()
    node = ControllerNode(sim, cfg, lcm_url=args.lcm_url, arm_on_bus=False)
    ctl = Controller(node, args.host, args.report_hz, args.control_port, rt_priority=args.rt_priority)
    node.controller = ctl
    ctl.version = args.version_reply
    try:
        ctl.start()
    except OSError as e:
        print(f"xarm_controller: cannot listen on {args.host}: {e} (port 502 needs root or unshare -rn)",
              file=sys.stderr)
        return 1

    def on_signal(signum, frame):
        node.stop = True
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    print(f"xarm_controller: listening on {args.host} (502, 30001-30003, control {args.control_port})",
          file=sys.stderr, flush=True)
    t0 = time.monotonic()
    try:
        node.run(args.duration_s)
    finally:
        ctl.stop = True
        node.close()
        if args.monitor_out:
            sim.monitor.write(args.monitor_out, wall_time_s=round(time.monotonic() - t0, 3),
                              sim_time_s=round(sim.time_s, 4), published=node.published,
                              objects_final=sim.object_positions(), scene=sim.scene.to_dict(),
                              controller=ctl.summary())
        if args.summary_out:
            Path(args.summary_out).write_text(json.dumps(ctl.summary(), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

