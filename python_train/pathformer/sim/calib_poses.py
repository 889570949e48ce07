"""Tilted calibration poses for `pathformer_calibrate collect`: reach targets with the tool tilted
from pointing down, each reachable and showing the board to the calibration camera.

  python -m pathformer.sim.calib_poses --setup eye_in_hand --board board.png --out poses.yaml [--count 15]

Why: the daemon's reach primitive points the tool down, so tool-down poses turn the flange about
the vertical only and hand-eye cannot be solved from them (solve refuses: too similar). A tilted
reach ("reach X Y Z tilt A B": A deg about the base x axis, then B about y, at most 45) turns
the tool about the TCP at the end of the reach; these poses mix tilts about both axes.

Candidates (deterministic): for eye_in_hand, TCP positions on lines through the board centre at
several distances, tilted so that the tool axis points at the board (the camera looks along the
flange axis, 10 deg off); for eye_to_hand, TCP positions in front of the fixed camera with the
board (on the flange) facing it. Each is kept when IK reaches it (the tool-down reach, then the
tilt about the TCP, inside the URDF limits with the IK's margin), the target cell is in the
daemon's workspace Omega, and the renderer's visibility test passes for the twin's camera model (the whole board
in the image, facing the camera, in the distance band, links above the table, no link hiding
it). From the kept ones, `count` are chosen greedily far apart in flange rotation.

The file holds targets_mm ([x, y, z, tilt_x_deg, tilt_y_deg], what collect reads) and, per pose,
joints_rad (the IK solution, which `calib_render render --poses` renders for the twin test). For a
real cell the visibility test uses the twin's camera layout: check the poses against your cell
before a run (dry run, low speed).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from .. import robot, workspace
from ..lattice import DEFAULT_SPEC
from .calib_render import RenderConfig, _Scene, build_model
from .depth_camera import CameraConfig

MAX_TILT_DEG = 45.0
# Partial boards: a 7 x 5 board of 40 mm squares fills a 1280 x 720 image at the distances a
# Lite 6 reaches with the tool tilted; ChArUco needs only some corners (collect checks >= 8), so
# the board may run up to 120 px past the image edges.
IMAGE_MARGIN_PX = -120
TILTS_DEG = [(a, b) for a in (-30.0, -15.0, 0.0, 15.0, 30.0) for b in (-30.0, -15.0, 0.0, 15.0, 30.0)
             if abs(a) + abs(b) <= MAX_TILT_DEG]


def _rot(axis: int, rad: float) -> np.ndarray:
    c, s = math.cos(rad), math.sin(rad)
    R = np.eye(3)
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    if axis == 1:
        R[0, 2], R[2, 0] = s, -s
    return R


def tilt_rotation(a_rad: float, b_rad: float) -> np.ndarray:
    """Extrinsic: a about the base x axis, then b about the base y axis (the daemon's TiltTool)."""
    return _rot(1, b_rad) @ _rot(0, a_rad)


def ik_pose(chain, p: np.ndarray, R: np.ndarray, seed: np.ndarray, iterations: int = 120,
            margin_rad: float = math.radians(1.0)) -> np.ndarray | None:
    """Damped least squares for the full TCP pose from seed; None unless within 0.5 mm / 0.2 deg."""
    lo, hi = chain.lower + margin_rad, chain.upper - margin_rad
    q = np.clip(np.asarray(seed, float).copy(), lo, hi)
    for _ in range(iterations):
        T, o, a = robot.forward_kinematics(chain, q[None])
        T, o, a = T[0], o[0], a[0]
        dR = R @ T[:3, :3].T
        ang = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) * 0.5
        e = np.concatenate([p - T[:3, 3], ang])
        if np.linalg.norm(e[:3]) < 1e-5 and np.linalg.norm(e[3:]) < 1e-5:
            break
        J = np.concatenate([np.cross(a, T[:3, 3] - o), a], axis=1).T
        dq = J.T @ np.linalg.solve(J @ J.T + 0.02 ** 2 * np.eye(6), e)
        q = np.clip(q + np.clip(dq, -0.3, 0.3), lo, hi)
    T, _, _ = robot.forward_kinematics(chain, q[None])
    cos_err = (np.trace(R @ T[0, :3, :3].T) - 1.0) / 2.0
    if np.linalg.norm(T[0, :3, 3] - p) > 5e-4 or math.degrees(math.acos(np.clip(cos_err, -1, 1))) > 0.2:
        return None
    return q


def _candidates(cfg: RenderConfig) -> list[tuple[np.ndarray, float, float, np.ndarray]]:
    """(TCP position m, tilt x deg, tilt y deg, the point the camera aims at), in a fixed order."""
    out = []
    if cfg.setup == "eye_in_hand":
        c = np.asarray(cfg.board_centre_m, float)
        for d in (0.38, 0.44):
            for dx in (-0.04, 0.0, 0.04):
                for dy in (-0.05, 0.0, 0.05):
                    for a, b in TILTS_DEG:
                        tool_z = tilt_rotation(math.radians(a), math.radians(b)) @ np.array([0.0, 0.0, -1.0])
                        aim = c + np.array([dx, dy, 0.0])
                        out.append((aim - d * tool_z, a, b, aim))
    else:
        for x in (0.22, 0.28, 0.34):
            for y in (-0.12, 0.0, 0.12):
                for z in (0.20, 0.28):
                    out += [(np.array([x, y, z]), a, b, None) for a, b in TILTS_DEG]
    return out


def generate(cfg: RenderConfig, board_png: bytes, count: int) -> dict:
    chain = robot.load_chain(tip="tcp")
    flange_chain = robot.load_chain(tip="link6")
    scene = _Scene(cfg, build_model(cfg, board_png, CameraConfig(width=cfg.width, height=cfg.height)),
                   CameraConfig(width=cfg.width, height=cfg.height))
    omega = workspace.omega_mask()       # the cells the daemon plans reaches into

    def in_omega(p_m: np.ndarray) -> bool:
        c = DEFAULT_SPEC.cell_of_m(p_m)
        return DEFAULT_SPEC.in_bounds(c) and bool(omega[c[0] - DEFAULT_SPEC.x_min, c[1] - DEFAULT_SPEC.y_min,
                                                        c[2] - DEFAULT_SPEC.z_min])
    kept = []
    rejected = {"outside_workspace": 0, "no_ik": 0, "board_not_seen": 0}
    for p, a, b, aim in _candidates(cfg):
        if not in_omega(p):
            rejected["outside_workspace"] += 1
            continue
        q = None
        for it in range(4):
            # The tool-down reach, then the tilt about the TCP (the daemon's order); eye_in_hand:
            # the TCP is moved until the camera's optical axis (off the tool axis) meets the
            # board centre, the orientation unchanged.
            q0, ok = robot.ik_tool_down(chain, p[None], robot.TOOL_DOWN_SEEDS)
            if not ok[0]:
                q = None
                break
            T0, _, _ = robot.forward_kinematics(chain, q0)
            q = ik_pose(chain, p, tilt_rotation(math.radians(a), math.radians(b)) @ T0[0, :3, :3], q0[0])
            if q is None or np.max(np.abs(q - q0[0])) > 1.6:     # the daemon refuses a far IK branch too
                q = None
                break
            if cfg.setup != "eye_in_hand" or it == 3:   # q is the solution for p
                break
            scene.set_q(q)
            Tc = scene.camera_pose()
            on_axis = Tc[:3, 3] + Tc[:3, 2] * float(np.dot(aim - Tc[:3, 3], Tc[:3, 2]))
            if np.linalg.norm(aim - on_axis) < 0.003:
                break
            p = p + (aim - on_axis)
        if q is None:
            rejected["no_ik"] += 1
            continue
        if not in_omega(p):
            rejected["outside_workspace"] += 1
            continue
        scene.set_q(q)
        if scene.acceptable():
            kept.append((p, a, b, q))
        else:
            rejected["board_not_seen"] += 1
    if len(kept) < count:
        raise RuntimeError(f"only {len(kept)} reachable poses show the board (asked for {count}; rejected: {rejected})")
    R = [robot.forward_kinematics(flange_chain, k[3][None])[0][0, :3, :3] for k in kept]

    def geodesic(i, j):
        return math.acos(np.clip((np.trace(R[i] @ R[j].T) - 1.0) / 2.0, -1.0, 1.0))
    chosen = [0]
    while len(chosen) < count:
        best = max((i for i in range(len(kept)) if i not in chosen),
                   key=lambda i: min(geodesic(i, j) for j in chosen))
        chosen.append(best)
    chosen.sort()
    poses = [kept[i] for i in chosen]
    return {"setup": cfg.setup, "candidates_kept": len(kept), "rejected": rejected,
            "targets_mm": [[round(float(v) * 1e3, 1) for v in p] + [a, b] for p, a, b, _ in poses],
            "joints_rad": [[round(float(v), 6) for v in q] for *_, q in poses]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pathformer.sim.calib_poses", description=__doc__.split("\n")[0])
    ap.add_argument("--setup", choices=("eye_in_hand", "eye_to_hand"), default="eye_in_hand")
    ap.add_argument("--board", required=True, help="board PNG from `pathformer_calibrate board`")
    ap.add_argument("--out", required=True, help="poses YAML (collect --poses; calib_render render --poses)")
    ap.add_argument("--count", type=int, default=15)
    ap.add_argument("--board-facing", choices=("tool", "back"), default=RenderConfig.board_facing)
    ap.add_argument("--image-margin-px", type=int, default=IMAGE_MARGIN_PX,
                    help="the board may run this far past the image edges when negative (render with the same)")
    args = ap.parse_args(argv)
    try:
        cfg = dataclasses.replace(RenderConfig(), setup=args.setup, board_facing=args.board_facing,
                                  image_margin_px=args.image_margin_px)
        doc = generate(cfg, Path(args.board).read_bytes(), args.count)
    except (OSError, ValueError, RuntimeError) as e:
        print(f"calib_poses: {e}", file=sys.stderr)
        return 1
    import yaml
    Path(args.out).write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    print(json.dumps({"out": args.out, "poses": len(doc["targets_mm"]), "candidates_kept": doc["candidates_kept"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
