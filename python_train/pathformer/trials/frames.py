"""The trials' own scenes as rendered RGB-D frames with truth, for measuring perception offline.

    python -m pathformer.trials.frames --suite d2|d3 --seed S --trials N --out DIR
                                       [--frames-per-trial K] [--camera-sees-robot] [--only I,J]

Each trial of `pathformer trials --suite ... --seed S --trials N` (for d2 its pick trials only:
reach does not name objects) is set up as that trial's twin is: the same scene, noise and palette
seed, injection options, camera defaults and the arm at its home pose, settled. The twin is then
asked for K successive frames (fresh depth noise each, as its camera stream gives the daemon's
tracker before the command), written in the format of `pathformer.sim.render_frames` with three
more keys per frame: "sequence" (the trial's key: frames of one sequence go through one tracker
in order), "target" (index of the object the instruction picks), "destination" (of the container
or anchor it places into or beside, -1 for none), "instruction" and "q" (the arm's joint
positions, radians, joint1..joint6: for the robot self-filter when --camera-sees-robot).
Level names: "d2-pick", "d3-medium", "d3-heavy". No daemon and no bus are involved.
--only I,J (d3): those trial indices alone, as `pathformer trials --only` runs them.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..sim import twin as twin_mod
from ..sim.render_frames import truth_record
from . import plan


def _destination(trial: dict) -> int:
    """Index of the object the instruction places into or beside; -1 for none (d2, the table)."""
    dest = trial.get("destination") or {}
    return int(dest.get("index", dest.get("anchor", -1)))


def trial_frames(trial: dict, frames: int, sees_robot: bool = False):
    """[(record, depth_mm_le, rgb)] for one trial: K frames of the twin that trial starts."""
    with tempfile.TemporaryDirectory() as tmp:
        scene_path = Path(tmp) / "scene.json"
        scene_path.write_text(json.dumps(trial["scene"]))
        argv = ["--scene-json", str(scene_path), "--seed", str(trial["seed"]), *trial["twin_args"]]
        if sees_robot:
            argv.append("--camera-sees-robot")
        args = twin_mod.build_parser().parse_args(argv)
        sim = twin_mod.sim_from_args(args)
    sim.set_joint_positions(twin_mod.home_pose(sim.chain, twin_mod._parse_vector(args.home_m, 3, "home-m")))
    sim.settle()
    level = "d2-pick" if trial["suite"] == "d2" else f"d3-{trial['density']}"
    out = []
    try:
        for _ in range(frames):
            z = sim.render_depth()
            rgb = sim.render_color()
            rec = {"level": level, "seed": int(trial["seed"]), **truth_record(sim), "sequence": trial["key"],
                   "target": int(trial["target_index"]), "destination": _destination(trial),
                   "instruction": trial["instruction"], "q": [round(float(v), 6) for v in sim.q]}
            mm = sim.camera.to_uint16_mm(z)
            h, w = mm.shape
            out.append((rec, np.ascontiguousarray(mm.astype("<u2")).view(np.uint8).reshape(h, w, 2), rgb))
            sim.step(int(round(0.1 / sim.cfg.timestep_s)))   # 0.1 s apart (the arm holds still)
    finally:
        sim.close_renderers()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pathformer.trials.frames", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", choices=("d2", "d3"), required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=5, help="as pathformer trials --trials")
    ap.add_argument("--frames-per-trial", type=int, default=6)
    ap.add_argument("--camera-sees-robot", action="store_true", help="the arm in view (no ideal self-filter)")
    ap.add_argument("--only", default=None, help="d3: these trial indices alone (e.g. 3,9)")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    if a.trials < 1 or a.frames_per_trial < 1:
        print("trials.frames: --trials and --frames-per-trial must be >= 1", file=sys.stderr)
        return 2
    if a.only is not None:
        try:
            only = plan.parse_only(a.only)
        except ValueError as e:
            print(f"trials.frames: {e}", file=sys.stderr)
            return 2
        if a.suite != "d3":
            print("trials.frames: --only takes d3 trial indices", file=sys.stderr)
            return 2
        ts = [plan.d3_trial(a.seed, i) for i in only]
    else:
        ts = plan.trials(a.suite, a.trials, a.seed)
    if a.suite == "d2":
        ts = [t for t in ts if t["task"] == "pick"]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    records = []
    for t in ts:
        for rec, depth, rgb in trial_frames(t, a.frames_per_trial, a.camera_sees_robot):
            rec["file"] = f"frame_{len(records):04d}.npz"
            np.savez_compressed(out / rec["file"], depth_mm_le=depth, rgb=rgb)
            records.append(rec)
    (out / "frames.json").write_text(json.dumps({"frames": records}, indent=1))
    print(f"trials.frames: {len(ts)} trials, {len(records)} frames -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
