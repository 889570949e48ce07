"""Whether the arm's body can stand at a tool-down TCP position among a scene's true objects.

A D3 target is only pickable when the whole arm, not just the TCP column, fits at its approach,
grasp and lift cells: an object standing between the base and the target (a kettle or a cereal
box as tall as the elbow's path) can leave the TCP column free while every tool-down posture puts
the upper arm or the forearm into it. The daemon then refuses the plan ("the goal is in
collision"), which is right; the harness must not ask for it.

The test: tool-down IK (yaw free) from a fixed set of seeds; a posture is clear when every moving
link's URDF collision primitive, sampled on its surface every SAMPLE_STEP_M, keeps at least the
planner's collision padding (config/pathformer_rt.yaml, planning.collision_padding_m) from every
other object's true solid (axis-aligned boxes, vertical cylinders, a container as its whole box).
The cell passes when some seed gives a clear posture. Deterministic: fixed seeds, no randomness.
"""
from __future__ import annotations

import functools
import xml.etree.ElementTree as ET

import numpy as np
import yaml

from .. import robot
from ..scenes import SceneObject

# 40 LM steps: from the first corpus seed they converged on 300 random tool-down targets over the
# scenes' annulus (0.15-0.42 m, z 0.02-0.25 m); 80, the corpus default, serves Omega's boundary.
IK = robot.IkConfig(iterations=40)
RT_CONFIG = robot.REPO_ROOT / "config" / "pathformer_rt.yaml"
SAMPLE_STEP_M = 0.005  # arm surface samples; a convex solid's distance is off by at most ~1 mm at this spacing
# Seeds of the IK: the corpus's tool-down seeds (elbow up, facing the target) and the arm turned
# half a revolution (the same geometry reached with joint 1 on its other side), wrist yaw varied.
_EXTRA_SEEDS = np.array([
    [np.nan, 1.0, 2.0, 0.0, 1.0, 1.57],
    [np.nan, 0.6, 1.2, 0.0, 0.6, -1.57],
    [np.nan, 2.0, 3.6, 0.0, 1.6, 0.0],
])


@functools.lru_cache(maxsize=1)
def collision_padding_m() -> float:
    """The planner's padding of every link primitive against the map (the daemon's config)."""
    try:
        cfg = yaml.safe_load(RT_CONFIG.read_text())
        return float(cfg["planning"]["collision_padding_m"])
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as e:
        raise ValueError(f"cannot read planning.collision_padding_m from {RT_CONFIG}: {e}") from e


@functools.lru_cache(maxsize=1)
def _arm():
    """(chain, {link: [(T_link_shape, base-frame-free surface points in the shape frame)]}); the
    static root link (the base: no plan moves it) is left out."""
    chain = robot.load_chain()
    root = ET.parse(str(robot.default_urdf_path())).getroot()
    shapes: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for link in root.findall("link"):
        name = link.get("name")
        if name == chain.root:
            continue
        for col in link.findall("collision"):
            geo = robot.geometry_shape(col.find("geometry"))
            if geo is None:
                continue
            pts = _surface(*geo)
            if pts is not None:
                shapes.setdefault(name, []).append((robot.origin_transform(col.find("origin")), pts))
    return chain, shapes


def _surface(kind: str, dims: tuple[float, ...]) -> np.ndarray | None:
    """Points on a primitive's surface in its own frame (URDF conventions: cylinder along z)."""
    s = SAMPLE_STEP_M
    if kind == "cylinder":
        r, length = dims
        a = np.linspace(0, 2 * np.pi, max(8, int(np.ceil(2 * np.pi * r / s))), endpoint=False)
        z = np.linspace(-length / 2, length / 2, max(2, int(np.ceil(length / s)) + 1))
        side = np.stack([np.repeat(r * np.cos(a)[None], z.size, 0), np.repeat(r * np.sin(a)[None], z.size, 0),
                         np.repeat(z[:, None], a.size, 1)], -1).reshape(-1, 3)
        rr = np.linspace(0, r, max(2, int(np.ceil(r / s)) + 1))
        disc = np.stack([np.outer(rr, np.cos(a)), np.outer(rr, np.sin(a))], -1).reshape(-1, 2)
        caps = np.concatenate([np.c_[disc, np.full(len(disc), -length / 2)], np.c_[disc, np.full(len(disc), length / 2)]])
        return np.concatenate([side, caps])
    if kind == "box":
        h = np.asarray(dims, float) / 2
        g = [np.linspace(-h[i], h[i], max(2, int(np.ceil(2 * h[i] / s)) + 1)) for i in range(3)]
        pts = []
        for i in range(3):
            j, k = [a for a in range(3) if a != i]
            u, v = np.meshgrid(g[j], g[k], indexing="ij")
            for sign in (-1, 1):
                p = np.zeros((u.size, 3))
                p[:, i], p[:, j], p[:, k] = sign * h[i], u.ravel(), v.ravel()
                pts.append(p)
        return np.concatenate(pts)
    return None  # spheres and meshes: the Lite 6's description has none


def _object_distance(o: SceneObject, p: np.ndarray) -> np.ndarray:
    """Signed distance (m, < 0 inside) from base-frame points p [N, 3] to the object's solid."""
    cx, cy = o.centre_m
    h = float(o.height_m)
    if o.shape == "cylinder":
        dr = np.hypot(p[:, 0] - cx, p[:, 1] - cy) - float(o.size_m[0])
        dz = np.abs(p[:, 2] - h / 2) - h / 2
        return np.minimum(np.maximum(dr, dz), 0) + np.hypot(np.maximum(dr, 0), np.maximum(dz, 0))
    half = np.array([o.size_m[0] / 2, o.size_m[1] / 2, h / 2])
    e = np.abs(p - np.array([cx, cy, h / 2])) - half
    return np.linalg.norm(np.maximum(e, 0), axis=1) + np.minimum(e.max(axis=1), 0)


def posture_clearance_m(q: np.ndarray, objects) -> float:
    """Smallest distance from the arm's moving links at q to any of `objects` (+inf for none)."""
    chain, shapes = _arm()
    pts = []
    for name, T in robot.link_frames(chain, q):
        for T_ls, local in shapes.get(name, []):
            Tb = T @ T_ls
            pts.append(local @ Tb[:3, :3].T + Tb[:3, 3])
    if not pts or not objects:
        return float("inf")
    p = np.concatenate(pts)
    lo, hi = p.min(axis=0), p.max(axis=0)
    best = float("inf")
    for o in objects:
        # The gap between the arm's box and the object's box bounds the distance from below:
        # objects farther than the best so far need no point-wise distance.
        r = np.array([o.size_m[0], o.size_m[0]]) if o.shape == "cylinder" else np.asarray(o.size_m[:2]) / 2
        o_lo = np.array([o.centre_m[0] - r[0], o.centre_m[1] - r[1], 0.0])
        o_hi = np.array([o.centre_m[0] + r[0], o.centre_m[1] + r[1], o.height_m])
        gap = float(np.linalg.norm(np.maximum(0.0, np.maximum(o_lo - hi, lo - o_hi))))
        if gap < best:
            best = min(best, float(_object_distance(o, p).min()))
    return best


def arm_fits(tcps_m, objects, clearance_m: float | None = None) -> bool:
    """Every TCP position of tcps_m ([N, 3] or [3], base frame, m) has a tool-down posture that
    keeps clearance_m (default: the planner's collision padding) from every object in `objects`
    (the caller leaves the target out: the gripper closes on it). Each seed solves the positions
    still open in one batch; the first clear posture settles a position."""
    chain, _ = _arm()
    need = collision_padding_m() if clearance_m is None else clearance_m
    objects = list(objects)
    p = np.atleast_2d(np.asarray(tcps_m, float))
    open_ = np.ones(len(p), dtype=bool)
    for seed in np.concatenate([robot.TOOL_DOWN_SEEDS, _EXTRA_SEEDS]):
        idx = np.nonzero(open_)[0]
        q, ok = robot.ik_tool_down(chain, p[idx], seed[None], IK)
        for k, i in enumerate(idx):
            if ok[k] and posture_clearance_m(q[k], objects) >= need:
                open_[i] = False
        if not open_.any():
            return True
    return False
