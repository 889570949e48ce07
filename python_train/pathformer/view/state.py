"""What the operator view believes about the cell, built from LCM bytes (no browser, no viser here).

Every handler takes the raw bytes of one channel, decodes and checks them with the wire contract
of pathformer.sim.messages (plus the invariants of the .lcm comments for the types the twin never
receives), and either updates the state or counts the rejection per channel and reason. A handler
never raises: a malformed message on the bus is a number on the page, not a dead view.

Thread model: the LCM thread calls the on_* handlers; the render thread calls snapshot(). One lock
guards everything; each part carries a version number so the renderer redraws only what changed.
"""
from __future__ import annotations

import collections
import dataclasses
import math
import threading
import time

import numpy as np

from ..sim import lcm_types, messages
from ..sim.messages import MessageRejected

STATE_NAMES = {0: "idle", 1: "planning", 2: "executing", 3: "stopped (e-stop)", 4: "stopped (stale joint state)",
               5: "error"}
RESULT_NAMES = {0: "pending", 1: "ok", 2: "failed", 3: "rejected"}
MAX_DETECTIONS = 256          # detections_t invariant
MAX_LOG_LINES = 12            # distinct status log lines kept for the panel
TRAIL_MIN_STEP_M = 0.002      # a new TCP trail point only after the TCP moved this far
TRAIL_MAX_POINTS = 4000


@dataclasses.dataclass(frozen=True)
class ViewConfig:
    depth_stride_px: int = 4          # every n-th pixel in u and v becomes a point (320x240 -> 4,800)
    depth_max_hz: float = 2.0         # frames decoded for the cloud at most this often (others counted, skipped)
    depth_max_range_m: float = 2.0    # farther returns are dropped from the cloud
    record_depth_max_hz: float = 1.0  # depth frames kept in a recording at most this often (size)


def _quat_xyzw_to_matrix(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def depth_points(m, z: np.ndarray, color: np.ndarray | None, stride: int, max_range_m: float):
    """(points [N, 3] base frame metres, colours [N, 3] uint8) of every stride-th pixel with a return."""
    zs = z[::stride, ::stride]
    v, u = np.mgrid[0:z.shape[0]:stride, 0:z.shape[1]:stride]
    ok = (zs > 0) & (zs <= max_range_m)
    d = zs[ok].astype(np.float64)
    p_cam = np.stack([(u[ok] - m.cx) / m.fx * d, (v[ok] - m.cy) / m.fy * d, d], axis=1)
    q = np.asarray(m.T_base_camera_quaternion_xyzw, dtype=np.float64)
    t = np.asarray(m.T_base_camera_position_m, dtype=np.float64)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t)) and abs(np.linalg.norm(q) - 1.0) <= 1e-3):
        raise MessageRejected("bad_pose", "T_base_camera not finite or not a unit quaternion")
    if not (m.fx > 0 and m.fy > 0 and math.isfinite(m.fx) and math.isfinite(m.fy)):
        raise MessageRejected("bad_intrinsics")
    p_base = p_cam @ _quat_xyzw_to_matrix(q).T + t
    if color is not None:
        rgb = color[::stride, ::stride][ok]
    else:  # height above the table as a blue-to-orange ramp
        h = np.clip(p_base[:, 2] / 0.3, 0.0, 1.0)[:, None]
        rgb = ((1 - h) * np.array([60, 110, 220]) + h * np.array([250, 150, 40])).astype(np.uint8)
    return p_base.astype(np.float32), np.ascontiguousarray(rgb, dtype=np.uint8)


def decode_joint_state(data: bytes):
    m = messages._decode(lcm_types.load().joint_state_t, data)
    q = messages._finite_vector(m.position_rad, 6, messages.MAX_ABS_POSITION_RAD, "position_rad")
    messages._finite_vector(m.velocity_rad_s, 6, 1e6, "velocity_rad_s")
    if not (math.isfinite(m.gripper_width_m) and 0.0 <= m.gripper_width_m <= 0.1):
        raise MessageRejected("out_of_bounds", "gripper_width_m")
    return m, q


def decode_status(data: bytes):
    m = messages._decode(lcm_types.load().status_t, data)
    if m.state not in STATE_NAMES or m.result not in RESULT_NAMES:
        raise MessageRejected("bad_enum", f"state = {m.state}, result = {m.result}")
    if len(m.log.encode()) > messages.MAX_STRING_BYTES or len(m.error_message.encode()) > messages.MAX_STRING_BYTES:
        raise MessageRejected("string_too_long")
    return m


def decode_detections(data: bytes):
    m = messages._decode(lcm_types.load().detections_t, data)
    if not (0 <= m.n_detections <= MAX_DETECTIONS):
        raise MessageRejected("wrong_size", f"n_detections = {m.n_detections}")
    out = []
    for d in m.detections:
        p = np.asarray(d.position_m, dtype=np.float64)
        s = np.asarray(d.size_m, dtype=np.float64)
        if not d.label or not (np.all(np.isfinite(p)) and np.all(np.isfinite(s)) and np.all(s >= 0)):
            raise MessageRejected("bad_detection", repr(d.label))
        if not (0.0 <= d.confidence <= 1.0):
            raise MessageRejected("out_of_bounds", "confidence")
        out.append((d.label, p, s, float(d.confidence)))
    return m, out


@dataclasses.dataclass
class ChannelStats:
    received: int = 0
    accepted: int = 0
    skipped: int = 0                       # valid traffic not drawn (rate limit of the depth cloud)
    rejected: collections.Counter = dataclasses.field(default_factory=collections.Counter)
    last_error: str = ""


class ViewState:
    """The latest of everything, with versions; see the module comment for the thread model."""

    def __init__(self, cfg: ViewConfig = ViewConfig(), chain=None, clock=time.monotonic):
        self.cfg = cfg
        self.clock = clock                  # seconds; a replay passes the recording's time
        self.lock = threading.Lock()
        self.stats: dict[str, ChannelStats] = collections.defaultdict(ChannelStats)
        self.version: collections.Counter = collections.Counter()
        self.q_measured: np.ndarray | None = None
        self.js_utime = 0
        self.gripper = (False, 0.0, "")
        self.q_commanded: np.ndarray | None = None
        self.points = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8))
        self._last_cloud_t = -1e9
        self.detections: list = []
        self.plan = None                    # (request_id, waypoints [N, 3], cells [M, 3], used_fallback)
        self.status = None                  # decoded status_t
        self.log_lines: collections.deque = collections.deque(maxlen=MAX_LOG_LINES)
        self.estop_seen = None              # (engage, source, clock time) of the latest estop_t on the bus
        self.trail: collections.deque = collections.deque(maxlen=TRAIL_MAX_POINTS)
        self._chain = chain

    # ---- the LCM thread
    def _guarded(self, channel: str, fn, data: bytes) -> None:
        with self.lock:
            st = self.stats[channel]
            st.received += 1
            try:
                if fn(data) is not False:
                    st.accepted += 1
                else:
                    st.skipped += 1
            except MessageRejected as e:
                st.rejected[e.reason] += 1
                st.last_error = str(e)[:200]
            except Exception as e:   # a bug in a handler must not kill the LCM thread either
                st.rejected["internal"] += 1
                st.last_error = f"{type(e).__name__}: {e}"[:200]

    def on_joint_state(self, data: bytes) -> None:
        def f(d):
            m, q = decode_joint_state(d)
            self.q_measured, self.js_utime = q, int(m.utime)
            self.gripper = (bool(m.gripper_closed), float(m.gripper_width_m), m.holding_label)
            self.version["js"] += 1
        self._guarded("joint_state", f, data)

    def on_joint_command(self, data: bytes) -> None:
        def f(d):
            _, pos, _ = messages.decode_joint_command(d)   # no seq check: several senders may exist
            self.q_commanded = pos
            self.version["cmd"] += 1
        self._guarded("joint_command", f, data)

    def on_depth(self, data: bytes) -> None:
        def f(d):
            now = self.clock()
            if now - self._last_cloud_t < 1.0 / self.cfg.depth_max_hz:
                return False
            m, z = messages.decode_depth_frame(d)
            self.points = depth_points(m, z, messages.color_of(m), self.cfg.depth_stride_px, self.cfg.depth_max_range_m)
            self._last_cloud_t = now
            self.version["cloud"] += 1
        self._guarded("depth_frame", f, data)

    def on_detections(self, data: bytes) -> None:
        def f(d):
            _, dets = decode_detections(d)
            key = [(lbl, np.round(p, 3).tolist(), np.round(s, 3).tolist(), round(c, 2)) for lbl, p, s, c in dets]
            if key != [(lbl, np.round(p, 3).tolist(), np.round(s, 3).tolist(), round(c, 2))
                       for lbl, p, s, c in self.detections]:
                self.version["det"] += 1
            self.detections = dets
        self._guarded("detections", f, data)

    def on_plan(self, data: bytes) -> None:
        def f(d):
            m, w = messages.decode_plan(d)
            cells = np.asarray(m.cells, dtype=np.int64).reshape(-1, 3)
            self.plan = (int(m.request_id), w, cells, bool(m.used_fallback))
            self.trail.clear()              # a new plan starts a new executed trail
            self.version["plan"] += 1
        self._guarded("plan", f, data)

    def on_status(self, data: bytes) -> None:
        def f(d):
            m = decode_status(d)
            self.status = m
            line = m.log or m.error_message
            # Heartbeats repeat the auth counters every beat: shown in the state, not the log lines.
            if line and not line.startswith("heartbeat") and (not self.log_lines or self.log_lines[-1][1] != line):
                self.log_lines.append((int(m.request_id), line))
            self.version["status"] += 1
        self._guarded("status", f, data)

    def on_estop(self, data: bytes) -> None:
        def f(d):
            m = messages.decode_estop(d)
            self.estop_seen = (bool(m.engage), m.source, self.clock())
            self.version["status"] += 1
        self._guarded("estop", f, data)

    # ---- the render thread
    def tcp_of(self, q: np.ndarray) -> np.ndarray:
        from .. import robot
        if self._chain is None:
            self._chain = robot.load_chain()
        return robot.forward_kinematics(self._chain, q[None])[0][0, :3, 3]

    def update_trail(self) -> None:
        """Appends the TCP of the latest measured state when it moved (called by the renderer)."""
        with self.lock:
            q = self.q_measured
        if q is None:
            return
        p = self.tcp_of(q)
        with self.lock:
            if not self.trail or np.linalg.norm(p - self.trail[-1]) >= TRAIL_MIN_STEP_M:
                self.trail.append(p)
                self.version["trail"] += 1

    def counters(self) -> dict:
        """{channel: {received, accepted, skipped, rejected: {reason: n}, last_error}} (JSON-able)."""
        with self.lock:
            return {ch: {"received": s.received, "accepted": s.accepted, "skipped": s.skipped,
                         "rejected": dict(s.rejected), "last_error": s.last_error} for ch, s in sorted(self.stats.items())}

    def rejected_total(self) -> int:
        with self.lock:
            return sum(sum(s.rejected.values()) for s in self.stats.values())
