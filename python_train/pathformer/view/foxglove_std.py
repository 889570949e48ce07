"""The bus in Foxglove's standard schemas, beside the JSON channels of the LCM types: what
Foxglove's 3D, Log and transform panels draw with no custom layout. The live bridge
(foxglove_bridge.py) and the recorder (record.py) both publish these topics.

  topic                          schema                  content (frame ids: base, camera, tcp)
  /pathformer/scene/arm          foxglove.SceneUpdate    the URDF's visual shapes of every link at the measured joint state
  /pathformer/scene/detections   foxglove.SceneUpdate    one box per detection (translucent) and its label "cube 0.93"
  /pathformer/scene/plan         foxglove.SceneUpdate    the decoded plan's TCP waypoints as a line strip
  /pathformer/scene/tcp_trail    foxglove.SceneUpdate    the executed TCP trail (line strip), restarted by each plan
  /pathformer/depth_points       foxglove.PointCloud     the depth points in the base frame (every stride-th pixel)
  /tf                            foxglove.FrameTransform base -> camera (the frame's T_base_camera), base -> tcp
  /pathformer/log                foxglove.Log            the daemon's log and error lines with levels; e-stops seen

Each message is checked with the view's decoders (state.py) first: what the page rejects is not
converted either (it still goes to the JSON channel's `/undecodable` twin). Rates are bounded by
the log time passed in, so a recording converts the same way on every run: the arm and the TCP
transform at most arm_max_hz (20 live, 10 in a recording), the trail TRAIL_MAX_HZ (at most
TRAIL_PUBLISH_POINTS points, evenly thinned), the cloud and camera transform depth_max_hz (every
cloud_stride_px-th pixel: 4 live as on the page, 8 in a recording), unchanged detections once a
second. convert() never raises; failures are counted in `errors`.
"""
from __future__ import annotations

import collections
import math
import xml.etree.ElementTree as ET

import numpy as np

from .. import robot
from ..sim import messages
from .state import ViewConfig, decode_detections, decode_joint_state, decode_status, depth_points

ARM_TOPIC = "/pathformer/scene/arm"
DETECTIONS_TOPIC = "/pathformer/scene/detections"
PLAN_TOPIC = "/pathformer/scene/plan"
TRAIL_TOPIC = "/pathformer/scene/tcp_trail"
CLOUD_TOPIC = "/pathformer/depth_points"
TF_TOPIC = "/tf"
LOG_TOPIC = "/pathformer/log"
BASE_FRAME, CAMERA_FRAME, TCP_FRAME = "base", "camera", "tcp"

ARM_MAX_HZ = 20.0
RECORDING_ARM_MAX_HZ = 10.0
RECORDING_CLOUD_STRIDE_PX = 8   # 1,200 points of a 320 x 240 frame (19 kB): a recording's size
TRAIL_MAX_HZ = 2.0
TRAIL_PUBLISH_POINTS = 500
DETECTIONS_REPEAT_S = 1.0     # unchanged detections are sent again this often (late joiners see them)
TRAIL_MIN_STEP_M = 0.002
TRAIL_MAX_POINTS = 4000
ESTOP_STATE, ERROR_STATE = 3, 5
RESULT_FAILED, RESULT_REJECTED = 2, 3


def _fm():
    import foxglove.messages as fm
    return fm


def topics() -> dict:
    """{topic: foxglove message class} of every standard topic."""
    fm = _fm()
    return {ARM_TOPIC: fm.SceneUpdate, DETECTIONS_TOPIC: fm.SceneUpdate, PLAN_TOPIC: fm.SceneUpdate,
            TRAIL_TOPIC: fm.SceneUpdate, CLOUD_TOPIC: fm.PointCloud, TF_TOPIC: fm.FrameTransform, LOG_TOPIC: fm.Log}


def quat_xyzw(R: np.ndarray) -> tuple[float, float, float, float]:
    """A unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method: stable for any angle)."""
    m = np.asarray(R, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-300))
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = (v[0], v[1], v[2], (m[k, j] - m[j, k]) / s)
    n = math.sqrt(sum(c * c for c in q))
    q = tuple(c / n for c in q)
    return q if q[3] >= 0 else tuple(-c for c in q)


def link_visuals(urdf_path=None) -> dict[str, list[tuple[str, tuple, np.ndarray]]]:
    """{link: [(shape, size, T_link_visual)]} of the URDF's <visual> boxes, cylinders and spheres
    (size: box (x, y, z), cylinder (radius, length), sphere (radius,)); meshes are left out."""
    path = urdf_path or robot.default_urdf_path()
    root = ET.fromstring(open(path, "rb").read())
    out: dict[str, list] = {}
    for link in root.findall("link"):
        for vis in link.findall("visual"):
            shape = robot.geometry_shape(vis.find("geometry"))
            if shape is None or shape[0] not in ("box", "cylinder", "sphere"):
                continue          # meshes are not drawn
            out.setdefault(link.get("name"), []).append(
                (shape[0], shape[1], robot.origin_transform(vis.find("origin"))))
    return out


def _timestamp(utime: int, fallback_ns: int):
    ns = int(utime) * 1000 if isinstance(utime, int) and utime > 0 else int(fallback_ns)
    return _fm().Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _quat(R: np.ndarray):
    x, y, z, w = quat_xyzw(R)
    return _fm().Quaternion(x=x, y=y, z=z, w=w)


def _pose(T: np.ndarray):
    fm = _fm()
    return fm.Pose(position=fm.Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                   orientation=_quat(T[:3, :3]))


def _point(p):
    return _fm().Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _line_entity(entity_id: str, ts, points, rgba, thickness_px: float, meta: dict):
    fm = _fm()
    lines = []
    if len(points) >= 2:
        lines = [fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, pose=_pose(np.eye(4)),
                                  thickness=thickness_px, scale_invariant=True,
                                  points=[_point(p) for p in points], color=fm.Color(r=rgba[0], g=rgba[1],
                                                                                     b=rgba[2], a=rgba[3]))]
    return fm.SceneUpdate(entities=[fm.SceneEntity(
        timestamp=ts, frame_id=BASE_FRAME, id=entity_id, lines=lines,
        metadata=[fm.KeyValuePair(key=k, value=str(v)) for k, v in meta.items()])])


class StandardTopics:
    """LCM bytes of one channel -> [(topic, foxglove message)]; one caller thread at a time."""

    def __init__(self, chain=None, cfg: ViewConfig = ViewConfig(), depth_max_hz: float | None = None,
                 urdf_path=None, arm_max_hz: float = ARM_MAX_HZ, cloud_stride_px: int | None = None):
        self.chain = chain or robot.load_chain(urdf_path)
        self.visuals = link_visuals(urdf_path)
        self.cfg = cfg
        self.arm_period_ns = int(1e9 / arm_max_hz)
        self.cloud_stride_px = cloud_stride_px or cfg.depth_stride_px
        rate = cfg.depth_max_hz if depth_max_hz is None else depth_max_hz
        self.depth_min_period_ns = int(1e9 / rate) if rate > 0 else 0
        self._last_ns = collections.defaultdict(lambda: -(1 << 62))
        self.trail: collections.deque = collections.deque(maxlen=TRAIL_MAX_POINTS)
        self._trail_dirty = False
        self._det_key = None
        self._log_last = None
        self.errors: collections.Counter = collections.Counter()
        self.last_error = ""

    def _due(self, what: str, t_ns: int, period_ns: int) -> bool:
        if t_ns - self._last_ns[what] < period_ns:
            return False
        self._last_ns[what] = t_ns
        return True

    def convert(self, key: str, data: bytes, t_ns: int) -> list:
        fn = {"joint_state": self._joint_state, "depth_frame": self._depth, "detections": self._detections,
              "plan": self._plan, "status": self._status, "estop": self._estop}.get(key)
        if fn is None:
            return []
        try:
            return fn(data, t_ns)
        except messages.MessageRejected as e:
            self.errors[f"{key}: {e.reason}"] += 1
            self.last_error = f"{key}: {e}"[:200]
        except Exception as e:   # a conversion bug must not reach the LCM thread or the recorder
            self.errors[f"{key}: internal"] += 1
            self.last_error = f"{key}: {type(e).__name__}: {e}"[:200]
        return []

    # ---- channels
    def _joint_state(self, data: bytes, t_ns: int) -> list:
        if not self._due("arm", t_ns, self.arm_period_ns):
            return []                          # before decoding: most of the 200 Hz stream costs nothing
        fm = _fm()
        m, q = decode_joint_state(data)
        ts = _timestamp(m.utime, t_ns)
        frames = robot.link_frames(self.chain, q)
        cylinders, cubes, spheres = [], [], []
        grey = fm.Color(r=0.85, g=0.85, b=0.88, a=1.0)
        for link, T_base_link in frames:
            for shape, size, T_link_visual in self.visuals.get(link, ()):
                pose = _pose(T_base_link @ T_link_visual)
                if shape == "cylinder":       # URDF and Foxglove cylinders both run along their z
                    d = 2 * size[0]
                    cylinders.append(fm.CylinderPrimitive(pose=pose, size=fm.Vector3(x=d, y=d, z=size[1]),
                                                          bottom_scale=1.0, top_scale=1.0, color=grey))
                elif shape == "box":
                    cubes.append(fm.CubePrimitive(pose=pose, size=fm.Vector3(x=size[0], y=size[1], z=size[2]),
                                                  color=grey))
                else:
                    d = 2 * size[0]
                    spheres.append(fm.SpherePrimitive(pose=pose, size=fm.Vector3(x=d, y=d, z=d), color=grey))
        meta = {"utime": int(m.utime), "position_rad": " ".join(f"{v:.6f}" for v in q),
                "gripper": ("closed" if m.gripper_closed else "open") + f" {m.gripper_width_m * 1000:.1f} mm"}
        arm = fm.SceneUpdate(entities=[fm.SceneEntity(
            timestamp=ts, frame_id=BASE_FRAME, id="arm", cylinders=cylinders, cubes=cubes, spheres=spheres,
            metadata=[fm.KeyValuePair(key=k, value=str(v)) for k, v in meta.items()])])
        T_tcp = frames[-1][1]
        tf = fm.FrameTransform(timestamp=ts, parent_frame_id=BASE_FRAME, child_frame_id=TCP_FRAME,
                               translation=fm.Vector3(x=float(T_tcp[0, 3]), y=float(T_tcp[1, 3]), z=float(T_tcp[2, 3])),
                               rotation=_quat(T_tcp[:3, :3]))
        out = [(ARM_TOPIC, arm), (TF_TOPIC, tf)]
        p = T_tcp[:3, 3].copy()
        if not self.trail or np.linalg.norm(p - self.trail[-1]) >= TRAIL_MIN_STEP_M:
            self.trail.append(p)
            self._trail_dirty = True
        if self._trail_dirty and self._due("trail", t_ns, int(1e9 / TRAIL_MAX_HZ)):
            self._trail_dirty = False
            pts = list(self.trail)
            if len(pts) > TRAIL_PUBLISH_POINTS:    # evenly thinned, the newest point always kept
                idx = np.unique(np.linspace(len(pts) - 1, 0, TRAIL_PUBLISH_POINTS).round().astype(int))
                pts = [pts[i] for i in idx]
            out.append((TRAIL_TOPIC, _line_entity("tcp_trail", ts, pts, (0.86, 0.16, 0.63, 1.0), 3.0,
                                                  {"points": len(self.trail)})))
        return out

    def _depth(self, data: bytes, t_ns: int) -> list:
        if not self._due("depth", t_ns, self.depth_min_period_ns):
            return []
        fm = _fm()
        m, z = messages.decode_depth_frame(data)
        pts, rgb = depth_points(m, z, messages.color_of(m), self.cloud_stride_px, self.cfg.depth_max_range_m)
        ts = _timestamp(m.utime, t_ns)
        packed = np.zeros(len(pts), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"),
                                           ("b", "u1"), ("a", "u1")])
        packed["x"], packed["y"], packed["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
        packed["r"], packed["g"], packed["b"], packed["a"] = rgb[:, 0], rgb[:, 1], rgb[:, 2], 255
        F, U = fm.PackedElementFieldNumericType.Float32, fm.PackedElementFieldNumericType.Uint8
        fields = [fm.PackedElementField(name=n, offset=o, type=t) for n, o, t in
                  (("x", 0, F), ("y", 4, F), ("z", 8, F), ("red", 12, U), ("green", 13, U), ("blue", 14, U),
                   ("alpha", 15, U))]
        cloud = fm.PointCloud(timestamp=ts, frame_id=BASE_FRAME, pose=_pose(np.eye(4)), point_stride=16,
                              fields=fields, data=packed.tobytes())
        t = m.T_base_camera_position_m
        x, y, zq, w = (float(v) for v in m.T_base_camera_quaternion_xyzw)
        tf = fm.FrameTransform(timestamp=ts, parent_frame_id=BASE_FRAME, child_frame_id=CAMERA_FRAME,
                               translation=fm.Vector3(x=float(t[0]), y=float(t[1]), z=float(t[2])),
                               rotation=fm.Quaternion(x=x, y=y, z=zq, w=w))
        return [(TF_TOPIC, tf), (CLOUD_TOPIC, cloud)]

    def _detections(self, data: bytes, t_ns: int) -> list:
        fm = _fm()
        m, dets = decode_detections(data)
        key = [(lbl, np.round(p, 3).tolist(), np.round(s, 3).tolist(), round(c, 2)) for lbl, p, s, c in dets]
        changed = key != self._det_key
        if not changed and not self._due("det", t_ns, int(DETECTIONS_REPEAT_S * 1e9)):
            return []
        self._det_key = key
        self._last_ns["det"] = t_ns
        ts = _timestamp(m.utime, t_ns)
        box = fm.Color(r=1.0, g=0.82, b=0.0, a=0.35)
        white = fm.Color(r=1.0, g=1.0, b=1.0, a=1.0)
        cubes, texts = [], []
        for lbl, p, s, c in dets:
            T = np.eye(4)
            T[:3, 3] = p
            cubes.append(fm.CubePrimitive(pose=_pose(T), size=fm.Vector3(x=float(max(s[0], 1e-3)),
                                                                         y=float(max(s[1], 1e-3)),
                                                                         z=float(max(s[2], 1e-3))), color=box))
            T[2, 3] = p[2] + s[2] / 2 + 0.02
            texts.append(fm.TextPrimitive(pose=_pose(T), billboard=True, font_size=14.0, scale_invariant=True,
                                          color=white, text=f"{lbl} {c:.2f}"))
        return [(DETECTIONS_TOPIC, fm.SceneUpdate(entities=[fm.SceneEntity(
            timestamp=ts, frame_id=BASE_FRAME, id="detections", cubes=cubes, texts=texts,
            metadata=[fm.KeyValuePair(key="count", value=str(len(dets)))])]))]

    def _plan(self, data: bytes, t_ns: int) -> list:
        m, w = messages.decode_plan(data)
        self.trail.clear()                     # a new plan starts a new executed trail
        self._trail_dirty = True
        rgba = (0.9, 0.47, 0.12, 1.0) if m.used_fallback else (0.16, 0.78, 0.35, 1.0)
        return [(PLAN_TOPIC, _line_entity("plan", _timestamp(m.utime, t_ns), w, rgba, 5.0,
                                          {"request_id": int(m.request_id), "waypoints": len(w),
                                           "cells": int(m.n_cells), "fallback": bool(m.used_fallback)}))]

    def _status(self, data: bytes, t_ns: int) -> list:
        fm = _fm()
        m = decode_status(data)
        line = m.log or m.error_message
        if not line:
            return []
        L = fm.LogLevel
        if m.state == ERROR_STATE or (m.error_message and line == m.error_message):
            level = L.Error
        elif m.state == ESTOP_STATE or m.state == 4 or m.result in (RESULT_FAILED, RESULT_REJECTED):
            level = L.Warning
        elif line.startswith("heartbeat"):
            level = L.Debug
        else:
            level = L.Info
        if (line, level.name) == self._log_last:
            return []                           # the 2 Hz status repeats its last line: once is enough
        self._log_last = (line, level.name)
        return [(LOG_TOPIC, fm.Log(timestamp=_timestamp(m.utime, t_ns), level=level, message=line,
                                   name="pathformer_rt"))]

    def _estop(self, data: bytes, t_ns: int) -> list:
        fm = _fm()
        m = messages.decode_estop(data)
        return [(LOG_TOPIC, fm.Log(timestamp=_timestamp(m.utime, t_ns),
                                   level=fm.LogLevel.Warning if m.engage else fm.LogLevel.Info,
                                   message=f"e-stop {'engage' if m.engage else 'clear'} from {m.source}",
                                   name="estop"))]


def protobuf_class(schema_name: str, schema_data: bytes):
    """The protobuf message class of a Foxglove schema as advertised (a FileDescriptorSet): how a
    client decodes these topics without the SDK (tests, tools)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    while pending:                              # add each file after the files it imports
        progressed = False
        for f in list(pending):
            try:
                pool.Add(f)
                pending.remove(f)
                progressed = True
            except Exception:
                pass
        if not progressed:
            raise ValueError(f"schema {schema_name}: unresolved imports in {[f.name for f in pending]}")
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))
