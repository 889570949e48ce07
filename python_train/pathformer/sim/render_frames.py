"""RGB-D frames of the twin with their ground truth, for perception tests and measurements.

    python -m pathformer.sim.render_frames --out DIR [--per-level N] [--levels light,medium,heavy]
                                           [--seed S] [--width W --height H] [--no-noise]

(or --scene-json FILE: that scene, unturned) writes DIR/frames.json (one record per frame: file, clutter level, scene seed, intrinsics,
T_base_camera 4x4, and per object: label, shape, centre_m (the solid's centre, base frame),
size_m (box / container (x, y, h) extents along the object's own axes; cylinder (2r, 2r, h)),
yaw_rad, color, visible_px (depth pixels that see it)) and DIR/frame_NNNN.npz holding
depth_mm_le (uint8 [H, W, 2]: the uint16 millimetre depth as little-endian byte pairs, 0 = no
return, as depth_frame_t carries it) and rgb (uint8 [H, W, 3], aligned).

Scenes come from the corpus generator (pathformer.scenes.generate_scene) at the given clutter
levels; each object is turned about z by a random yaw (the generator's footprints are circles, so
a turn never makes two overlap). Depth noise, dropouts and the palette are the twin's own.
A frame is a pure function of (seed, level, index).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

from ..scenes import DENSITIES, Scene, SceneObject, generate_scene
from .depth_camera import CameraConfig
from .physics import TwinConfig, TwinSim


def _yaw_quat_wxyz(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def truth_record(sim: TwinSim) -> dict:
    """The frame record's camera and truth part for the sim's current state: intrinsics,
    T_base_camera and per object its label, shape, centre, size, yaw, colour and visible_px (depth
    pixels whose exact, noise-free ray hits it)."""
    c = sim.camera
    mujoco.mj_multiRay(sim.model, sim.data, c._pnt, c._vec, c._groups, 1, -1, c._geomid, c._dist, None,
                       c._dist.size, 16.0)
    body = np.where(c._geomid >= 0, sim.model.geom_bodyid[np.maximum(c._geomid, 0)], -1)
    objects = []
    for i, obj in enumerate(sim.scene.objects):
        T = sim.object_pose(i)
        size = [2 * obj.size_m[0], 2 * obj.size_m[0], obj.size_m[1]] if obj.shape == "cylinder" else list(obj.size_m)
        R = T[:3, :3]
        objects.append({"label": obj.label, "shape": obj.shape, "centre_m": T[:3, 3].round(5).tolist(),
                        "size_m": [round(float(s), 5) for s in size],
                        "yaw_rad": round(float(np.arctan2(R[1, 0], R[0, 0])), 5), "color": sim.object_colors[i],
                        "visible_px": int((body == sim._obj_body[i]).sum())})
    return {"width": c.cfg.width, "height": c.cfg.height, "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
            "T_base_camera": np.asarray(c.T_base_camera).round(9).tolist(), "objects": objects}


def render_frame(seed: int, level: str, width: int, height: int, noise: bool = True,
                 scene: Scene | None = None, turn: bool = True) -> tuple[dict, np.ndarray, np.ndarray]:
    rng = np.random.default_rng([seed, DENSITIES.index(level) if level in DENSITIES else 99])
    if scene is None:
        scene = generate_scene(rng, density=level)
    sim = TwinSim(scene, TwinConfig(noise=noise, seed=seed, camera=CameraConfig(width=width, height=height)))
    yaws = rng.uniform(-np.pi, np.pi, len(scene.objects)) if turn else np.zeros(len(scene.objects))
    for i, obj in enumerate(scene.objects):
        q = sim._obj_qadr[i]
        if q >= 0:
            sim.data.qpos[q + 3:q + 7] = _yaw_quat_wxyz(yaws[i])
    mujoco.mj_forward(sim.model, sim.data)
    z = sim.render_depth()
    rgb = sim.render_color()
    rec = {"level": level, "seed": seed, **truth_record(sim)}
    sim.close_renderers()
    c = sim.camera
    mm = c.to_uint16_mm(z)
    return rec, np.ascontiguousarray(mm.astype("<u2")).view(np.uint8).reshape(height, width, 2), rgb


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pathformer.sim.render_frames", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--per-level", type=int, default=10)
    ap.add_argument("--levels", default="light,medium,heavy")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--no-noise", action="store_true")
    ap.add_argument("--scene-json", help="render this scene dict (.json) instead, --per-level noise draws, no turns")
    args = ap.parse_args(argv)
    levels = [s for s in args.levels.split(",") if s]
    bad = [s for s in levels if s not in DENSITIES]
    if bad:
        print(f"render_frames: unknown clutter levels {bad} (known: {list(DENSITIES)})", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    records = []
    if args.scene_json:
        d = json.loads(Path(args.scene_json).read_text())
        scene = Scene(d.get("density", "custom"), tuple(SceneObject.from_dict(o) for o in d["objects"]))
        levels = []
        for k in range(args.per_level):
            rec, depth, rgb = render_frame(args.seed + k, scene.density, args.width, args.height, not args.no_noise,
                                           scene=scene, turn=False)
            rec["file"] = f"frame_{len(records):04d}.npz"
            np.savez_compressed(out / rec["file"], depth_mm_le=depth, rgb=rgb)
            records.append(rec)
    for level in levels:
        for k in range(args.per_level):
            rec, depth, rgb = render_frame(args.seed + k, level, args.width, args.height, not args.no_noise)
            rec["file"] = f"frame_{len(records):04d}.npz"
            np.savez_compressed(out / rec["file"], depth_mm_le=depth, rgb=rgb)
            records.append(rec)
    (out / "frames.json").write_text(json.dumps({"frames": records}, indent=1))
    print(f"render_frames: {len(records)} frames -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
