"""The trials of a suite, a pure function of (suite, seed, index): the scene the twin loads, what is
asked, what counts as done and which event is injected. Both detection sources run the same
trials, so a perception run and an oracle run compare pair by pair.

D2 (the paper's controlled bench): Reach and Pick in each of its three workspace ranges (x, y, z in
mm, base frame). Reach: a TCP target drawn in the range, in a light-clutter scene whose objects
keep clear of it. Pick: a small graspable object standing with its centre drawn in the range (x,
y), the rest of a light-clutter scene away from it, asked in the paper's form ("pickup cube").
D3: a medium or heavy clutter scene of the corpus generator, one graspable target the arm can
pick (its column free in Omega on the scene's truth, and a tool-down posture of the whole arm at
its approach, grasp and lift cells clear of the other objects by the planner's padding), a destination (the container, a table spot
beside another object, the table) and an instruction from phrasing.py; one injected event per
trial or none.
"""
from __future__ import annotations

import numpy as np

from .. import scenes as scenes_mod
from ..lattice import DEFAULT_SPEC
from ..scenes import GRASPABLE, Scene, SceneConfig, SceneObject, generate_scene
from ..sim.color_camera import draw_colors
from ..tasks import TaskConfig, _column_free, _pick_waypoints
from . import arm_clear, phrasing

# The paper's D2 ranges (x, y, z), millimetres, base frame (its Table "rr_success").
RANGES_MM = {
    "range1": ((190.0, 210.0), (-235.0, -225.0), (0.0, 10.0)),
    "range2": ((220.0, 235.0), (-185.0, -170.0), (0.0, 10.0)),
    "range3": ((240.0, 255.0), (-215.0, -200.0), (0.0, 10.0)),
}
D2_TASKS = ("reach", "pick")
D2_PICK_LABELS = ("cube", "can", "cup", "smartphone")   # the bench's objects: ones a gripper closes on
D2_CLEAR_M = 0.08             # other objects' footprints keep this far from the target's
# The generator's annulus starts 0.15 m from the base axis, so a long object's footprint can reach
# into the arm's base (a contact at t = 0 that no plan causes): such objects are left out.
BASE_CLEAR_M = 0.10
# The twin starts the arm tool-down at HOME_M (its --home-m default); a tall object standing under
# it would touch the gripper at t = 0, so no object taller than HOME_CLEAR_H_M comes within
# HOME_CLEAR_M of that column.
HOME_M = (0.2, 0.0, 0.2)
HOME_CLEAR_M = 0.08
HOME_CLEAR_H_M = 0.12
# D3 injected events (none, or one of the twin's --inject events with the trigger the integration
# suite uses for it) and their draw weights.
D3_EVENTS = {
    "none": ((), 0.4),
    "slip": (("--inject", "slip"), 0.15),
    "object_moved": (("--inject", "nudge", "--inject-trigger", "plan", "--inject-delay-s", "0.4"), 0.15),
    "occlusion": (("--inject", "occlusion", "--inject-trigger", "command", "--inject-delay-s", "0.0",
                   "--inject-duration-s", "2.5"), 0.15),
    "obstacle_drift": (("--inject", "drift", "--inject-trigger", "grasp", "--inject-delay-s", "0.6"), 0.15),
}
D3_DENSITIES = ("medium", "heavy")
D3_DEST_P = {"container": 0.6, "relation": 0.3, "table": 0.1}


def _rng(suite: str, seed: int, *key) -> np.random.Generator:
    tag = sum((i + 1) * ord(c) for i, c in enumerate(suite))
    return np.random.default_rng([int(seed), tag, *[int(k) for k in key]])


def _free_mask(scene: Scene) -> np.ndarray:
    from ..workspace import free_cells, omega_mask
    return free_cells(omega_mask(), scenes_mod.rasterize(scene))


def _off_base(objs) -> list[SceneObject]:
    """The objects that neither reach into the arm's base nor stand tall under its start pose."""
    return [o for o in objs if float(np.hypot(*o.centre_m)) - o.footprint_radius_m >= BASE_CLEAR_M and
            (o.height_m <= HOME_CLEAR_H_M or _clear_of(o, HOME_M[:2], HOME_CLEAR_M))]


def _clear_of(obj: SceneObject, xy, radius_m: float) -> bool:
    return float(np.hypot(obj.centre_m[0] - xy[0], obj.centre_m[1] - xy[1])) >= obj.footprint_radius_m + radius_m


def d2_trial(seed: int, task: str, range_name: str, index: int) -> dict:
    rng = _rng("d2", seed, D2_TASKS.index(task), list(RANGES_MM).index(range_name), index)
    r = RANGES_MM[range_name]
    twin_seed = int(rng.integers(1 << 30))
    clutter = _off_base(generate_scene(rng, SceneConfig(), "light").objects)
    trial = {"suite": "d2", "task": task, "range": range_name, "index": index, "seed": twin_seed,
             "key": f"d2/{task}/{range_name}/{index}", "injected": [], "twin_args": []}
    if task == "reach":
        target = [round(float(rng.uniform(*r[a])), 1) for a in range(3)]
        xy = (target[0] / 1e3, target[1] / 1e3)
        objs = [o for o in clutter if _clear_of(o, xy, D2_CLEAR_M)]
        trial.update(target_mm=target, command=["reach", *map(str, target)], instruction=f"reach {target[0]} {target[1]} {target[2]}")
    else:
        label = D2_PICK_LABELS[int(rng.integers(len(D2_PICK_LABELS)))]
        xy = (float(rng.uniform(*r[0])) / 1e3, float(rng.uniform(*r[1])) / 1e3)
        obj = scenes_mod._sample_object(rng, label, xy)
        objs = [obj] + [o for o in clutter if o.label != label and
                        _clear_of(o, xy, obj.footprint_radius_m + D2_CLEAR_M)]
        trial.update(target_index=0, target_label=label, target_xy_mm=[round(xy[0] * 1e3, 1), round(xy[1] * 1e3, 1)],
                     command=["task", f"pickup {label}"], instruction=f"pickup {label}")
    trial["scene"] = Scene("custom", tuple(objs)).to_dict()
    return trial


def d2_trials(n: int, seed: int) -> list[dict]:
    """n trials per task and range, interleaved (index-major) so that a partial run covers every cell."""
    return [d2_trial(seed, task, rng_name, i) for i in range(n) for task in D2_TASKS for rng_name in RANGES_MM]


def _container_ok(scene: Scene, free: np.ndarray, b: SceneObject, held_cells: int) -> bool:
    """Some interior column of container b has room from the payload's height to its hover."""
    spec, cfg = DEFAULT_SPEC, TaskConfig()
    res = spec.resolution_m
    pz = 1 + held_cells
    hover = max(pz + cfg.place_up_cells, scenes_mod.top_cell_z(b, spec) + 3)
    hx, hy = b.size_m[0] / 2 - 0.03, b.size_m[1] / 2 - 0.03
    for x in range(int(np.ceil((b.centre_m[0] - hx) / res)), int(np.floor((b.centre_m[0] + hx) / res)) + 1):
        for y in range(int(np.ceil((b.centre_m[1] - hy) / res)), int(np.floor((b.centre_m[1] + hy) / res)) + 1):
            if _column_free(free, spec, x, y, pz, hover):
                return True
    return False


def _half_xy(o: SceneObject) -> tuple[float, float]:
    """Footprint half extents in x, y (the twin stands objects without a yaw)."""
    if o.shape == "cylinder":
        return float(o.size_m[0]), float(o.size_m[0])
    return float(o.size_m[0]) / 2, float(o.size_m[1]) / 2


def _beside_ok(objs, free: np.ndarray, k: int, rel_dir, held_cells: int) -> bool:
    """Object objs[0] can stand beside objs[k]: its footprint 30-70 mm beyond the anchor's (on the
    named side, or any side for next to / beside), with a free column there from the payload's
    height to its hover, clear of the arm's base by BASE_CLEAR_M and of every other object by
    1 cm, where the whole arm fits tool-down. (A TCP column alone is not a place: a book's
    footprint there reached into the base.)"""
    spec, cfg = DEFAULT_SPEC, TaskConfig()
    res = spec.resolution_m
    pz = 1 + held_cells
    anchor, held = objs[k], objs[0]
    ax, ay = anchor.centre_m
    (ahx, ahy), (hhx, hhy) = _half_xy(anchor), _half_xy(held)
    dirs = [rel_dir] if rel_dir is not None else [(1, 0), (-1, 0), (0, 1), (0, -1)]
    for dx, dy in dirs:
        for gap in (0.03, 0.05, 0.07):
            x, y = ax + dx * (ahx + hhx + gap), ay + dy * (ahy + hhy + gap)
            if not _column_free(free, spec, int(round(x / res)), int(round(y / res)), pz - 1, pz + cfg.place_up_cells):
                continue
            if float(np.hypot(x, y)) - held.footprint_radius_m < BASE_CLEAR_M:
                continue
            if any(abs(x - o.centre_m[0]) < hhx + _half_xy(o)[0] + 0.01 and abs(y - o.centre_m[1]) < hhy + _half_xy(o)[1] + 0.01
                   for o in objs[1:]):
                continue
            # The whole arm must stand there too (as at the pick, trials/arm_clear.py): below the
            # release (where a later pick grasps it), at the release and at the hover.
            cx, cy = int(round(x / res)), int(round(y / res))
            tcps = np.array([[cx, cy, z] for z in (pz - 1, pz, pz + cfg.place_up_cells)], float) * res
            if not arm_clear.arm_fits(tcps, objs[1:]):
                continue
            return True
    return False


def _arm_can_pick(scene: Scene, t: int, free: np.ndarray) -> bool:
    """The whole arm, not only the TCP column, fits at the target's approach, grasp and lift cells
    (trials/arm_clear.py): a tall neighbour between the base and the target can block every
    tool-down posture there while the column stays free."""
    wps = _pick_waypoints(scene.objects[t], free, DEFAULT_SPEC, TaskConfig())
    if wps is None:
        return False
    tcps = np.array([w["cell"] for w in wps], float) * DEFAULT_SPEC.resolution_m
    return arm_clear.arm_fits(tcps, [o for k, o in enumerate(scene.objects) if k != t])


def d3_trial(seed: int, index: int) -> dict:
    """One D3 trial; redraws (deterministically) until the scene has a pickable target that can be
    named uniquely and a feasible destination."""
    for attempt in range(200):
        rng = _rng("d3", seed, index, attempt)
        density = D3_DENSITIES[int(rng.integers(len(D3_DENSITIES)))]
        scene = generate_scene(rng, SceneConfig(), density)
        scene = Scene(density, tuple(_off_base(scene.objects)))
        free = _free_mask(scene)
        cands = [k for k, o in enumerate(scene.objects)
                 if o.label in GRASPABLE and _pick_waypoints(o, free, DEFAULT_SPEC, TaskConfig()) is not None]
        if not cands:
            continue
        t = cands[int(rng.integers(len(cands)))]
        if not _arm_can_pick(scene, t, free):
            continue
        # The target first among the objects: the twin's occlusion event hides the first graspable one.
        order = [t] + [k for k in range(len(scene.objects)) if k != t]
        objs = [scene.objects[k] for k in order]
        scene = Scene(density, tuple(objs))
        held_cells = scenes_mod.top_cell_z(objs[0]) + 1
        kinds = list(D3_DEST_P)
        kind = kinds[int(rng.choice(len(kinds), p=list(D3_DEST_P.values())))]
        dest: dict = {"kind": kind}
        if kind == "container":
            bins = [k for k, o in enumerate(objs) if o.shape == "container" and _container_ok(scene, free, o, held_cells)]
            if not bins:
                continue
            dest["index"] = bins[0]
        elif kind == "relation":
            rels = list(phrasing.RELATIONS)
            rel = rels[int(rng.integers(len(rels)))]
            anchors = [k for k, o in enumerate(objs) if k > 0 and o.label in phrasing.NOUNS and
                       sum(p.label == o.label for p in objs) == 1 and
                       _beside_ok(objs, free, k, phrasing.RELATIONS[rel], held_cells)]
            if not anchors:
                continue
            dest.update(relation=rel, anchor=anchors[int(rng.integers(len(anchors)))])
        twin_seed = int(rng.integers(1 << 30))
        colours = draw_colors(scene, twin_seed)
        sd = scene.to_dict()
        made = phrasing.instruction(rng, sd["objects"], colours, 0, dest)
        if made is None:
            continue
        text, qual = made
        names = list(D3_EVENTS)
        ev = names[int(rng.choice(len(names), p=[w for _, w in D3_EVENTS.values()]))]
        return {"suite": "d3", "task": "pick_place", "index": index, "seed": twin_seed, "key": f"d3/{index}",
                "scene": sd, "density": density, "colours": colours, "target_index": 0, "target_label": objs[0].label,
                "destination": dest, "instruction": text, "qualifier": qual, "command": ["task", text],
                "injected": [] if ev == "none" else [ev], "twin_args": list(D3_EVENTS[ev][0]), "draws": attempt + 1}
    raise RuntimeError(f"d3 trial {index} (seed {seed}): no feasible scene in 200 draws")


def d3_trials(n: int, seed: int) -> list[dict]:
    return [d3_trial(seed, i) for i in range(n)]


def trials(suite: str, n: int, seed: int) -> list[dict]:
    if suite == "d2":
        return d2_trials(n, seed)
    if suite == "d3":
        return d3_trials(n, seed)
    raise ValueError(f"unknown suite {suite!r} (d2 or d3)")


def parse_only(text: str) -> list[int]:
    """'7' or '7,8' -> [7, 8]; a clear error for anything else."""
    out = []
    for part in text.split(","):
        part = part.strip()
        if not part.isdigit():
            raise ValueError(f"--only {text!r}: expected trial indices such as 7 or 7,8")
        out.append(int(part))
    return out
