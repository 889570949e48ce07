"""The 3-grid "what": task graphs of sub-tasks, and sampling concrete requests in a scene.

A task is a DAG of sub-tasks with pre -> post edges; every primitive here is a chain. Each
sub-task that moves the TCP ends on a waypoint and labels the path steps that lead to it with its
phase; `grasp` and `release` are gripper events attached to the waypoint they happen at.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .lattice import DEFAULT_SPEC, LatticeSpec
from .scenes import GRASPABLE, Scene, SceneObject, top_cell_z

PHASES: tuple[str, ...] = ("reach", "approach", "descend", "lift", "transport", "lower", "retreat")
TASKS: tuple[str, ...] = ("reach", "pick", "place", "pick_place")
EVENTS: tuple[str, ...] = ("grasp", "release")

# Sub-task chains (the DAG's topological order). A node is (name, phase or None for events).
TASK_GRAPHS: dict[str, tuple[tuple[str, str | None], ...]] = {
    "reach": (("reach", "reach"),),
    "pick": (("approach", "approach"), ("descend", "descend"), ("grasp", None), ("lift", "lift")),
    "place": (("transport", "transport"), ("lower", "lower"), ("release", None), ("retreat", "retreat")),
    "pick_place": (("approach", "approach"), ("descend", "descend"), ("grasp", None), ("lift", "lift"),
                   ("transport", "transport"), ("lower", "lower"), ("release", None), ("retreat", "retreat")),
}


def task_edges(task: str) -> list[tuple[str, str]]:
    """pre -> post dependency edges of a task graph."""
    nodes = [n for n, _ in TASK_GRAPHS[task]]
    return list(zip(nodes[:-1], nodes[1:]))


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    p_task: tuple[float, ...] = (0.25, 0.25, 0.2, 0.3)   # over TASKS
    approach_up_cells: int = 3      # pre-grasp height above the grasp cell
    lift_up_cells: int = 5          # lift height above the grasp cell
    place_up_cells: int = 4         # hover height above the place cell
    p_home_start: float = 0.15
    home_cell: tuple[int, int, int] = (4, 0, 4)   # TCP at the arm's zero pose, (87, 0, 84) mm
    p_low_reach: float = 0.5        # reach targets on the table plane (paper's D2 ranges)


@dataclasses.dataclass
class Request:
    task: str
    start: tuple[int, int, int]
    waypoints: list[dict]           # {"cell": [x,y,z], "phase": str, optional "action": str}
    target: str | None = None       # picked object label
    destination: str | None = None  # "container" | "table"
    instruction: str = ""


def _free_at(free: np.ndarray, spec: LatticeSpec, c) -> bool:
    return spec.in_bounds(c) and bool(free[spec.index(c)])


def _column_free(free, spec, x, y, z0, z1) -> bool:
    return all(_free_at(free, spec, (x, y, z)) for z in range(min(z0, z1), max(z0, z1) + 1))


def _random_free(rng, free, spec, z_lo, z_hi):
    idx = np.argwhere(free[:, :, z_lo - spec.z_min: z_hi - spec.z_min + 1])
    if idx.size == 0:
        return None
    i, j, k = idx[int(rng.integers(len(idx)))]
    return (int(i) + spec.x_min, int(j) + spec.y_min, int(k) + z_lo)


def _object_cell(obj: SceneObject, spec: LatticeSpec):
    return spec.cell_of_m(obj.centre_m + (0.0,))[:2]


def _pick_waypoints(obj, free, spec, cfg):
    gx, gy = _object_cell(obj, spec)
    gz = top_cell_z(obj, spec) + 1
    if not _column_free(free, spec, gx, gy, gz, gz + cfg.lift_up_cells):
        return None
    return [
        {"cell": [gx, gy, gz + cfg.approach_up_cells], "phase": "approach"},
        {"cell": [gx, gy, gz], "phase": "descend", "action": "grasp"},
        {"cell": [gx, gy, gz + cfg.lift_up_cells], "phase": "lift"},
    ]


def _place_waypoints(rng, scene, free, spec, cfg, held_cells: int, exclude=None):
    bins = [o for o in scene.objects if o.shape == "container"]
    if bins and rng.random() < 0.6:
        b = bins[int(rng.integers(len(bins)))]
        px, py = _object_cell(b, spec)
        pz = 1 + held_cells
        hover = max(pz + cfg.place_up_cells, top_cell_z(b, spec) + 3)
        dest = "container"
    else:
        c = _random_free(rng, free, spec, 1 + held_cells, 1 + held_cells)
        if c is None:
            return None, None
        px, py, pz = c
        hover = pz + cfg.place_up_cells
        dest = "table"
    if exclude is not None and (px, py) == tuple(exclude):
        return None, None
    if not _column_free(free, spec, px, py, pz, hover):
        return None, None
    return [
        {"cell": [px, py, hover], "phase": "transport"},
        {"cell": [px, py, pz], "phase": "lower", "action": "release"},
        {"cell": [px, py, hover], "phase": "retreat"},
    ], dest


def sample_request(rng: np.random.Generator, scene: Scene, free: np.ndarray,
                   spec: LatticeSpec = DEFAULT_SPEC, cfg: TaskConfig = TaskConfig()) -> Request | None:
    """One task request in a scene, or None when this draw is infeasible (caller redraws)."""
    task = TASKS[int(rng.choice(len(TASKS), p=cfg.p_task))]
    if rng.random() < cfg.p_home_start and _free_at(free, spec, cfg.home_cell):
        start = cfg.home_cell
    else:
        start = _random_free(rng, free, spec, 2, 10)
    if start is None:
        return None
    graspable = [o for o in scene.objects if o.label in GRASPABLE]
    if task == "reach":
        lo, hi = (0, 0) if rng.random() < cfg.p_low_reach else (0, 20)
        target = _random_free(rng, free, spec, lo, hi)
        if target is None:
            return None
        x, y, z = target
        mm = [round(v * spec.resolution_m * 1000) for v in target]
        return Request("reach", start, [{"cell": [x, y, z], "phase": "reach"}],
                       instruction=f"reach {mm[0]} {mm[1]} {mm[2]}")
    if task in ("pick", "pick_place"):
        if not graspable:
            return None
        obj = graspable[int(rng.integers(len(graspable)))]
        wps = _pick_waypoints(obj, free, spec, cfg)
        if wps is None:
            return None
        if task == "pick":
            return Request("pick", start, wps, target=obj.label, instruction=f"pickup {obj.label}")
        held = top_cell_z(obj, spec) + 1
        place, dest = _place_waypoints(rng, scene, free, spec, cfg, held, exclude=wps[1]["cell"][:2])
        if place is None:
            return None
        where = "in container" if dest == "container" else "on table"
        return Request("pick_place", start, wps + place, target=obj.label, destination=dest,
                       instruction=f"pickup {obj.label} > place {where}")
    held = int(rng.integers(1, 4))
    place, dest = _place_waypoints(rng, scene, free, spec, cfg, held)
    if place is None:
        return None
    where = "in container" if dest == "container" else "on table"
    return Request("place", start, place, destination=dest, instruction=f"place {where}")
