"""Python side of the wire contract: decode + validate incoming LCM bytes, build outgoing messages.

Mirrors the C++ codecs (cpp/include/pathformer/io/lcm_codecs.h): a message is rejected as a whole
(MessageRejected with a short reason, which the twin counts per channel) when it does not decode
(wrong type / truncated / trailing bytes) or breaks an invariant of its .lcm comment.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import lcm_types

MAX_STRING_BYTES = 4096
MAX_ABS_POSITION_RAD = 2 * math.pi + 0.1
MAX_ABS_VELOCITY_RAD_S = 10.0
MAX_PLAN_WAYPOINTS = 8192


class MessageRejected(ValueError):
    """`reason` is a short stable key (for counters); str(e) has the details."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


def now_utime() -> int:
    return int(time.time() * 1e6)


def _decode(cls, data: bytes):
    try:
        msg = cls.decode(data)
    except ValueError as e:            # the generated decoder's fingerprint check
        raise MessageRejected("wrong_type", str(e)) from e
    except Exception as e:             # struct.error, UnicodeError, MemoryError on hostile counts...
        raise MessageRejected("malformed", f"{type(e).__name__}: {e}") from e
    # The generated decoder reads a fixed byte array short without complaint (auth.tag at the end
    # of a truncated message): check it before re-encoding.
    if hasattr(msg, "auth") and len(msg.auth.tag) != 32:
        raise MessageRejected("malformed", "truncated message (auth.tag)")
    enc = msg.encode()
    if len(enc) != len(data):
        raise MessageRejected("malformed", "trailing bytes after the message")
    if enc != data:
        # e.g. a string's terminator or a boolean byte that decodes like another: the bytes a
        # signature covers must be the ones acted upon.
        raise MessageRejected("malformed", "not the canonical encoding of its fields")
    return msg


def _finite_vector(values, n: int, bound: float, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (n,):
        raise MessageRejected("wrong_size", f"{what} has shape {a.shape}, expected ({n},)")
    if not np.all(np.isfinite(a)):
        raise MessageRejected("not_finite", f"{what} has NaN/inf")
    if np.any(np.abs(a) > bound):
        raise MessageRejected("out_of_bounds", f"{what} exceeds {bound}")
    return a


def decode_joint_command(data: bytes, last_seq: int | None = None):
    t = lcm_types.load()
    msg = _decode(t.joint_command_t, data)
    if msg.utime < 0 or msg.seq < 0:
        raise MessageRejected("negative_time_or_seq")
    if last_seq is not None and msg.seq <= last_seq:
        raise MessageRejected("stale_seq", f"seq {msg.seq} after {last_seq}")
    pos = _finite_vector(msg.position_rad, 6, MAX_ABS_POSITION_RAD, "position_rad")
    vel = _finite_vector(msg.velocity_rad_s, 6, MAX_ABS_VELOCITY_RAD_S, "velocity_rad_s")
    if msg.gripper not in (t.joint_command_t.GRIPPER_HOLD, t.joint_command_t.GRIPPER_OPEN,
                           t.joint_command_t.GRIPPER_CLOSE):
        raise MessageRejected("bad_enum", f"gripper = {msg.gripper}")
    return msg, pos, vel


def decode_estop(data: bytes):
    msg = _decode(lcm_types.load().estop_t, data)
    if len(msg.source.encode()) > MAX_STRING_BYTES:
        raise MessageRejected("string_too_long")
    return msg


def decode_plan(data: bytes):
    msg = _decode(lcm_types.load().plan_t, data)
    if not (0 <= msg.n_waypoints <= MAX_PLAN_WAYPOINTS) or len(msg.waypoints_m) != msg.n_waypoints:
        raise MessageRejected("wrong_size", "n_waypoints")
    w = np.asarray(msg.waypoints_m, dtype=np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(w)):
        raise MessageRejected("not_finite", "waypoints_m")
    return msg, w


def joint_state(q, qd, gripper_closed: bool, gripper_width_m: float, holding_label: str, utime: int | None = None):
    m = lcm_types.load().joint_state_t()
    m.utime = now_utime() if utime is None else int(utime)
    m.position_rad = [float(v) for v in q]
    m.velocity_rad_s = [float(v) for v in qd]
    m.gripper_closed = bool(gripper_closed)
    m.gripper_width_m = float(gripper_width_m)
    m.holding_label = holding_label
    return m


def depth_frame(depth_mm_u16: np.ndarray, fx: float, fy: float, cx: float, cy: float, T_base_camera: np.ndarray,
                quaternion_xyzw, utime: int | None = None, color_rgb8: np.ndarray | None = None):
    """A depth_frame_t; `color_rgb8` ([H, W, 3] uint8, aligned: same size, intrinsics and pose) is optional."""
    t = lcm_types.load()
    d = np.ascontiguousarray(depth_mm_u16, dtype="<u2")
    m = t.depth_frame_t()
    m.utime = now_utime() if utime is None else int(utime)
    m.height, m.width = int(d.shape[0]), int(d.shape[1])
    m.encoding = t.depth_frame_t.ENCODING_UINT16_MM
    m.fx, m.fy, m.cx, m.cy = float(fx), float(fy), float(cx), float(cy)
    m.T_base_camera_position_m = [float(v) for v in T_base_camera[:3, 3]]
    m.T_base_camera_quaternion_xyzw = [float(v) for v in quaternion_xyzw]
    m.data = d.tobytes()
    m.data_size = len(m.data)
    if color_rgb8 is None:
        m.color_encoding = t.depth_frame_t.COLOR_NONE
        m.color_data = b""
    else:
        c = np.ascontiguousarray(color_rgb8, dtype=np.uint8)
        if c.shape != (d.shape[0], d.shape[1], 3):
            raise ValueError(f"colour image {c.shape} is not aligned to the depth image {d.shape} (need [H, W, 3])")
        m.color_encoding = t.depth_frame_t.COLOR_RGB8
        m.color_data = c.tobytes()
    m.color_data_size = len(m.color_data)
    return m


def decode_depth_frame(data: bytes) -> tuple[object, np.ndarray]:
    """(message, depth [H, W] float32 metres, 0 = no return) with the depth_frame_t invariants checked."""
    t = lcm_types.load()
    m = _decode(t.depth_frame_t, data)
    if not (1 <= m.width and 1 <= m.height and m.width * m.height <= 1280 * 720):
        raise MessageRejected("bad_size", f"{m.width}x{m.height}")
    bpp = {t.depth_frame_t.ENCODING_UINT16_MM: 2, t.depth_frame_t.ENCODING_FLOAT32_M: 4}.get(m.encoding)
    if bpp is None:
        raise MessageRejected("bad_enum", f"encoding = {m.encoding}")
    if m.data_size != m.width * m.height * bpp or len(m.data) != m.data_size:
        raise MessageRejected("wrong_size", "data_size")
    if bpp == 2:
        z = np.frombuffer(m.data, dtype="<u2").astype(np.float32) / 1000.0
    else:
        z = np.frombuffer(m.data, dtype="<f4").astype(np.float32)
        z = np.where(np.isfinite(z) & (z > 0), z, 0.0).astype(np.float32)
    expected_color = {t.depth_frame_t.COLOR_NONE: 0, t.depth_frame_t.COLOR_RGB8: m.width * m.height * 3}.get(m.color_encoding)
    if expected_color is None:
        raise MessageRejected("bad_enum", f"color_encoding = {m.color_encoding}")
    if m.color_data_size != expected_color or len(m.color_data) != expected_color:
        raise MessageRejected("wrong_size", "color_data_size")
    return m, z.reshape(m.height, m.width)


def color_of(m) -> np.ndarray | None:
    """The aligned colour image of a decoded depth_frame_t as [H, W, 3] uint8, or None (COLOR_NONE)."""
    if m.color_data_size == 0:
        return None
    return np.frombuffer(m.color_data, dtype=np.uint8).reshape(m.height, m.width, 3)


def detections(dets, utime: int | None = None):
    t = lcm_types.load()
    m = t.detections_t()
    m.utime = now_utime() if utime is None else int(utime)
    m.detections = []
    for d in dets:
        e = t.detection_t()
        e.label = d.label
        e.position_m = [float(v) for v in d.position_m]
        e.size_m = [float(v) for v in d.size_m]
        e.confidence = float(d.confidence)
        e.colour = str(getattr(d, "colour", "") or "")
        m.detections.append(e)
    m.n_detections = len(m.detections)
    return m
