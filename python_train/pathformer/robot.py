"""The robot, read from its URDF: a serial chain with batched forward kinematics and a batched
damped-least-squares IK for "TCP at p with the tool pointing down".

The URDF (models/robots/lite6.urdf) is the only robot description; nothing here hard-codes DH values.
Units: metres, radians.
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_URDF = REPO_ROOT / "models" / "robots" / "lite6.urdf"


def default_urdf_path() -> Path:
    env = os.environ.get("PATHFORMER_URDF")
    return Path(env) if env else DEFAULT_URDF


def _rpy_to_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    # URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _vec(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()], dtype=np.float64)


def origin_transform(el: ET.Element | None) -> np.ndarray:
    """The 4x4 transform of a URDF <origin> element (identity when absent)."""
    T = np.eye(4)
    if el is None:
        return T
    T[:3, :3] = _rpy_to_matrix(*_vec(el.get("rpy"), "0 0 0"))
    T[:3, 3] = _vec(el.get("xyz"), "0 0 0")
    return T


def geometry_shape(geometry: ET.Element | None) -> tuple[str, tuple[float, ...]] | None:
    """(kind, size) of a URDF <geometry> element: box (x, y, z) full extents, cylinder (radius,
    length), sphere (radius,); ("mesh", ()) or another tag for what is not a primitive; None when
    the element is missing or empty."""
    if geometry is None or len(geometry) == 0:
        return None
    shape = geometry[0]
    if shape.tag == "box":
        return "box", tuple(float(v) for v in shape.get("size").split())
    if shape.tag == "cylinder":
        return "cylinder", (float(shape.get("radius")), float(shape.get("length")))
    if shape.tag == "sphere":
        return "sphere", (float(shape.get("radius")),)
    return shape.tag, ()


@dataclasses.dataclass(frozen=True)
class Joint:
    name: str
    kind: str             # "revolute" | "fixed" | ...
    T_parent_joint: np.ndarray  # 4x4 fixed origin transform
    axis: np.ndarray      # unit axis in the joint frame
    lower: float
    upper: float
    velocity: float
    child: str = ""       # the link this joint moves (its frame is the joint frame after the rotation)


@dataclasses.dataclass(frozen=True)
class Chain:
    """Serial chain from the root link to the tip link (the TCP)."""
    joints: tuple[Joint, ...]
    root: str
    tip: str
    urdf_sha256: str

    @property
    def movable(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.kind != "fixed")

    @property
    def dof(self) -> int:
        return len(self.movable)

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.movable])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.movable])

    @property
    def velocity_limits(self) -> np.ndarray:
        return np.array([j.velocity for j in self.movable])


def load_chain(urdf_path: str | os.PathLike | None = None, tip: str = "tcp") -> Chain:
    path = Path(urdf_path) if urdf_path is not None else default_urdf_path()
    try:
        data = path.read_bytes()
        root_el = ET.fromstring(data)
    except OSError as e:
        raise ValueError(f"cannot read URDF {path}: {e}") from e
    except ET.ParseError as e:
        raise ValueError(f"URDF {path} is not valid XML: {e}") from e
    by_child: dict[str, Joint] = {}
    parent_of: dict[str, str] = {}
    for j in root_el.findall("joint"):
        origin = j.find("origin")
        xyz = _vec(origin.get("xyz") if origin is not None else None, "0 0 0")
        rpy = _vec(origin.get("rpy") if origin is not None else None, "0 0 0")
        T = np.eye(4)
        T[:3, :3] = _rpy_to_matrix(*rpy)
        T[:3, 3] = xyz
        axis_el = j.find("axis")
        axis = _vec(axis_el.get("xyz") if axis_el is not None else None, "1 0 0")
        axis = axis / np.linalg.norm(axis)
        lim = j.find("limit")
        kind = j.get("type", "fixed")
        lower = float(lim.get("lower", "0")) if lim is not None else 0.0
        upper = float(lim.get("upper", "0")) if lim is not None else 0.0
        vel = float(lim.get("velocity", "0")) if lim is not None else 0.0
        child = j.find("child").get("link")
        parent = j.find("parent").get("link")
        by_child[child] = Joint(j.get("name"), kind, T, axis, lower, upper, vel, child)
        parent_of[child] = parent
    if tip not in by_child:
        raise ValueError(f"URDF {path} has no joint leading to link '{tip}'")
    chain: list[Joint] = []
    link = tip
    while link in by_child:
        chain.append(by_child[link])
        link = parent_of[link]
    chain.reverse()
    return Chain(tuple(chain), link, tip, hashlib.sha256(data).hexdigest())


def _axis_rotation(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Batched Rodrigues: [N] angles about a fixed unit axis -> [N, 3, 3]."""
    kx, ky, kz = axis
    K = np.array([[0, -kz, ky], [kz, 0, -kx], [-ky, kx, 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3)[None] + s * K[None] + (1 - c) * (K @ K)[None]


def forward_kinematics(chain: Chain, q: np.ndarray):
    """q [N, dof] -> (T_base_tip [N,4,4], joint_origins [N,dof,3], joint_axes [N,dof,3]) in the base frame."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    n = q.shape[0]
    T = np.tile(np.eye(4), (n, 1, 1))
    origins, axes = [], []
    k = 0
    for j in chain.joints:
        T = T @ j.T_parent_joint[None]
        if j.kind != "fixed":
            origins.append(T[:, :3, 3].copy())
            axes.append(T[:, :3, :3] @ j.axis)
            R = np.tile(np.eye(4), (n, 1, 1))
            R[:, :3, :3] = _axis_rotation(j.axis, q[:, k])
            T = T @ R
            k += 1
    return T, np.stack(origins, axis=1), np.stack(axes, axis=1)


def link_frames(chain: Chain, q: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """q [dof] -> [(link name, T_base_link 4x4)] of the root and every link of the chain, root first
    (the same products as forward_kinematics, kept per link: the view draws each link's shapes)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1)
    T = np.eye(4)
    out = [(chain.root, T.copy())]
    k = 0
    for j in chain.joints:
        T = T @ j.T_parent_joint
        if j.kind != "fixed":
            R = np.eye(4)
            R[:3, :3] = _axis_rotation(j.axis, q[k:k + 1])[0]
            T = T @ R
            k += 1
        out.append((j.child, T.copy()))
    return out


@dataclasses.dataclass(frozen=True)
class IkConfig:
    iterations: int = 80
    damping: float = 0.02
    max_step_rad: float = 0.3
    pos_tol_m: float = 5e-4
    angle_tol_rad: float = np.deg2rad(0.5)
    # Joint-limit margin: Omega only keeps cells reachable with this much room on every joint,
    # so that borderline cells do not flip between IK implementations (Python DLS vs KDL).
    limit_margin_rad: float = np.deg2rad(1.0)


def ik_tool_down(chain: Chain, p_base_tcp: np.ndarray, seeds: np.ndarray, cfg: IkConfig = IkConfig()):
    """Batched IK: TCP at p [N,3] (m) with the tool z axis along -z of the base (yaw free).

    Returns (q [N,dof], ok [N] bool). Each target is tried from every seed in `seeds` [S,dof]
    (a seed of NaN in joint 0 means "atan2 of the target"), the first success wins.
    """
    p = np.atleast_2d(np.asarray(p_base_tcp, dtype=np.float64))
    n = p.shape[0]
    lo = chain.lower + cfg.limit_margin_rad
    hi = chain.upper - cfg.limit_margin_rad
    z_des = np.array([0.0, 0.0, -1.0])
    best_q = np.zeros((n, chain.dof))
    ok = np.zeros(n, dtype=bool)
    for seed in np.atleast_2d(seeds):
        todo = np.nonzero(~ok)[0]
        if todo.size == 0:
            break
        q = np.tile(seed, (todo.size, 1))
        if np.isnan(seed[0]):
            q[:, 0] = np.arctan2(p[todo, 1], p[todo, 0])
        q = np.clip(q, lo, hi)
        target = p[todo]
        for _ in range(cfg.iterations):
            T, o, a = forward_kinematics(chain, q)
            p_tip = T[:, :3, 3]
            z_tip = T[:, :3, 2]
            e = np.concatenate([target - p_tip, np.cross(z_tip, z_des)], axis=1)
            Jv = np.cross(a, p_tip[:, None, :] - o)            # [n, dof, 3]
            J = np.concatenate([Jv, a], axis=2).transpose(0, 2, 1)  # [n, 6, dof]
            JJt = J @ J.transpose(0, 2, 1) + (cfg.damping ** 2) * np.eye(6)[None]
            dq = (J.transpose(0, 2, 1) @ np.linalg.solve(JJt, e[:, :, None]))[:, :, 0]
            dq = np.clip(dq, -cfg.max_step_rad, cfg.max_step_rad)
            q = np.clip(q + dq, lo, hi)
        T, _, _ = forward_kinematics(chain, q)
        pos_err = np.linalg.norm(T[:, :3, 3] - target, axis=1)
        ang_err = np.arccos(np.clip(-T[:, 2, 2], -1.0, 1.0))
        good = (pos_err < cfg.pos_tol_m) & (ang_err < cfg.angle_tol_rad)
        best_q[todo[good]] = q[good]
        ok[todo[good]] = True
    return best_q, ok


# Seeds for the tool-down IK, joint 0 = NaN means "face the target". Elbow-up configurations
# spanning near/far and low/high targets; the first is the arm's zero pose (tool down).
TOOL_DOWN_SEEDS = np.array([
    [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0],
    [np.nan, 0.6, 1.2, 0.0, 0.6, 0.0],
    [np.nan, 1.0, 2.0, 0.0, 1.0, 0.0],
    [np.nan, 0.3, 0.3, 3.14159, 0.0, 0.0],
])
