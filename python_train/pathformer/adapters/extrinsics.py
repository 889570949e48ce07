"""The calibration YAML in Python: T_base_camera as the daemon's loader reads it
(cpp/src/perception/extrinsics.cc), so the camera adapter and pathformer_rt agree on one file.

  camera_serial: "123456789012"        # optional; when present it must match the device
  T_base_camera:
    translation_m: [x, y, z]
    rotation_xyzw: [x, y, z, w]         # unit quaternion (+- 1e-3), or instead:
    # rotation_rpy_rad: [roll, pitch, yaw]   (R = Rz(yaw) Ry(pitch) Rx(roll))
  calibration: {...}                    # pathformer_calibrate's record; not needed here

Eye-in-hand files (T_flange_camera) give a pose that moves with the arm; pathformer-camera
refuses them with a clear error (it publishes a fixed T_base_camera).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

ROOT = "T_base_camera"


@dataclasses.dataclass(frozen=True)
class Extrinsics:
    T_base_camera: np.ndarray          # 4x4
    quaternion_xyzw: np.ndarray        # unit, w >= 0
    camera_serial: str = ""


def _vector(root: dict, key: str, n: int) -> np.ndarray:
    v = root.get(key)
    where = f"{ROOT}.{key}"
    if not isinstance(v, list) or len(v) != n:
        raise ValueError(f"{where} must be a list of {n} numbers")
    out = []
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ValueError(f"{where}[{i}] is not a number")
        if not math.isfinite(x):
            raise ValueError(f"{where}[{i}] is not finite")
        out.append(float(x))
    return np.array(out)


def quat_to_matrix(q_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = q_xyzw / np.linalg.norm(q_xyzw)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    q = np.array([x, y, z, w])
    return q / np.linalg.norm(q)


def parse(text: str, where: str = "extrinsics") -> Extrinsics:
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ValueError(f"{where}: not valid YAML: {e}") from e
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: the extrinsics file must be a YAML mapping")
    if "T_flange_camera" in doc:
        raise ValueError(f"{where}: an eye-in-hand calibration (T_flange_camera); pathformer-camera publishes a "
                         "fixed T_base_camera and needs an eye-to-hand file")
    root = doc.get(ROOT)
    if root is None:
        raise ValueError(f"{where}: missing key '{ROOT}'")
    if not isinstance(root, dict):
        raise ValueError(f"{where}: {ROOT} must be a mapping")
    t = _vector(root, "translation_m", 3)
    has_q, has_rpy = "rotation_xyzw" in root, "rotation_rpy_rad" in root
    if has_q == has_rpy:
        raise ValueError(f"{where}: {ROOT}: give rotation_xyzw or rotation_rpy_rad, " + ("not both" if has_q else "one of them"))
    if has_q:
        q = _vector(root, "rotation_xyzw", 4)
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise ValueError(f"{where}: {ROOT}.rotation_xyzw is not a unit quaternion (|q| = {np.linalg.norm(q):.6f})")
        R = quat_to_matrix(q)
    else:
        r, p, y = _vector(root, "rotation_rpy_rad", 3)
        Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
        Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
        Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
        R = Rz @ Ry @ Rx
    serial = doc.get("camera_serial", "")
    if not isinstance(serial, (str, int)) or isinstance(serial, bool):
        raise ValueError(f"{where}: camera_serial must be a string")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    q = matrix_to_quat(R)
    if q[3] < 0:
        q = -q
    return Extrinsics(T, q, str(serial))


def load(path: str | Path) -> Extrinsics:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ValueError(f"cannot open extrinsics file '{p}': {e.strerror}") from e
    return parse(text, str(p))
