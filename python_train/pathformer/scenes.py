"""Procedural tabletop scenes: household boxes and cylinders, a container, clutter from empty to heavy.

Objects are solids standing on the table (z = 0) in the robot base frame, sizes in metres.
A scene is a pure function of its seed. `rasterize` turns objects into lattice occupancy: a cell is
occupied when its 20 mm cube intersects an object's solid (the container is walls plus a floor).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .lattice import DEFAULT_SPEC, LatticeSpec

# label: (shape, size ranges).  box: (x, y, h) extents; cylinder: (radius, h); container: (x, y, h).
CATALOGUE: dict[str, tuple[str, tuple[tuple[float, float], ...]]] = {
    "cube":       ("box", ((0.04, 0.05), (0.04, 0.05), (0.04, 0.05))),
    "smartphone": ("box", ((0.07, 0.08), (0.14, 0.16), (0.008, 0.012))),
    "book":       ("box", ((0.14, 0.17), (0.20, 0.24), (0.02, 0.04))),
    "box":        ("box", ((0.08, 0.14), (0.08, 0.14), (0.06, 0.12))),
    "cup":        ("cylinder", ((0.035, 0.045), (0.08, 0.11))),
    "can":        ("cylinder", ((0.032, 0.034), (0.11, 0.125))),
    "bottle":     ("cylinder", ((0.03, 0.04), (0.20, 0.30))),        # tall: forces detours
    "cereal":     ("box", ((0.06, 0.08), (0.18, 0.20), (0.26, 0.32))),  # tall
    "kettle":     ("cylinder", ((0.07, 0.09), (0.22, 0.26))),           # tall
    "board":      ("box", ((0.02, 0.03), (0.22, 0.30), (0.25, 0.32))),  # tall cutting board on edge
    "container":  ("container", ((0.20, 0.24), (0.16, 0.20), (0.08, 0.10))),
}
GRASPABLE = ("cube", "smartphone", "book", "box", "cup", "can")
TALL = ("bottle", "cereal", "kettle", "board")
CONTAINER_WALL_M = 0.01
CONTAINER_FLOOR_M = 0.01

DENSITIES = ("empty", "light", "medium", "heavy")
_DENSITY_COUNTS = {"empty": (0, 0), "light": (2, 4), "medium": (5, 8), "heavy": (9, 14)}
_DENSITY_P = (0.05, 0.15, 0.3, 0.5)
# Tall objects per scene (inclusive range) by density: they stand above the travel heights.
_TALL_COUNTS = {"empty": (0, 0), "light": (0, 1), "medium": (2, 4), "heavy": (5, 7)}


@dataclasses.dataclass(frozen=True)
class SceneObject:
    label: str
    shape: str                   # "box" | "cylinder" | "container"
    centre_m: tuple[float, float]  # (x, y) on the table, base frame
    size_m: tuple[float, ...]    # box/container: (x, y, h); cylinder: (r, h)

    @property
    def height_m(self) -> float:
        return self.size_m[-1]

    @property
    def footprint_radius_m(self) -> float:
        if self.shape == "cylinder":
            return self.size_m[0]
        return 0.5 * float(np.hypot(self.size_m[0], self.size_m[1]))

    def to_dict(self) -> dict:
        return {"label": self.label, "shape": self.shape, "centre_m": list(self.centre_m),
                "size_m": list(self.size_m)}

    @classmethod
    def from_dict(cls, d: dict) -> "SceneObject":
        return cls(d["label"], d["shape"], tuple(d["centre_m"]), tuple(d["size_m"]))


@dataclasses.dataclass(frozen=True)
class SceneConfig:
    min_radius_m: float = 0.15   # objects stand in an annulus around the base
    max_radius_m: float = 0.42
    gap_m: float = 0.01          # minimum free gap between footprints
    p_container: float = 0.6


@dataclasses.dataclass(frozen=True)
class Scene:
    density: str
    objects: tuple[SceneObject, ...]

    def to_dict(self) -> dict:
        return {"density": self.density, "objects": [o.to_dict() for o in self.objects]}


def _sample_object(rng: np.random.Generator, label: str, centre) -> SceneObject:
    shape, ranges = CATALOGUE[label]
    size = tuple(float(rng.uniform(lo, hi)) for lo, hi in ranges)
    return SceneObject(label, shape, (float(centre[0]), float(centre[1])), size)


def generate_scene(rng: np.random.Generator, cfg: SceneConfig = SceneConfig(), density: str | None = None) -> Scene:
    if density is None:
        density = DENSITIES[int(rng.choice(len(DENSITIES), p=_DENSITY_P))]
    lo, hi = _DENSITY_COUNTS[density]
    n = int(rng.integers(lo, hi + 1)) if hi > 0 else 0
    labels: list[str] = []
    if n > 0 and rng.random() < cfg.p_container:
        labels.append("container")
    t_lo, t_hi = _TALL_COUNTS[density]
    n_tall = int(rng.integers(t_lo, t_hi + 1))
    labels += [TALL[int(rng.integers(len(TALL)))] for _ in range(n_tall)]
    while len(labels) < n:
        labels.append(GRASPABLE[int(rng.integers(len(GRASPABLE)))])
    objects: list[SceneObject] = []
    for label in labels:
        for _ in range(40):  # rejection sampling of a non-overlapping spot
            r = np.sqrt(rng.uniform(cfg.min_radius_m ** 2, cfg.max_radius_m ** 2))
            a = rng.uniform(-np.pi, np.pi)
            obj = _sample_object(rng, label, (r * np.cos(a), r * np.sin(a)))
            if all(np.hypot(obj.centre_m[0] - o.centre_m[0], obj.centre_m[1] - o.centre_m[1])
                   >= obj.footprint_radius_m + o.footprint_radius_m + cfg.gap_m for o in objects):
                objects.append(obj)
                break
    return Scene(density, tuple(objects))


def _interval_cells(lo_m: float, hi_m: float, res: float, c_min: int, c_max: int) -> np.ndarray:
    """Cells whose [c*res - res/2, c*res + res/2] interval overlaps the open interval (lo, hi)."""
    first = max(c_min, int(np.floor((lo_m + res / 2) / res + 1e-9)))
    last = min(c_max, int(np.ceil((hi_m - res / 2) / res - 1e-9)))
    return np.arange(first, last + 1)


def object_cells(obj: SceneObject, spec: LatticeSpec = DEFAULT_SPEC) -> np.ndarray:
    """Bool [sx, sy, sz] occupancy of one object."""
    res = spec.resolution_m
    occ = np.zeros(spec.shape, dtype=bool)
    cx, cy = obj.centre_m
    xs = np.arange(spec.x_min, spec.x_max + 1) * res
    ys = np.arange(spec.y_min, spec.y_max + 1) * res
    # Distance from the footprint to each cell square: the cell square intersects a box footprint
    # when the intervals overlap on both axes; a disc when the closest square point is inside.
    if obj.shape in ("box", "container"):
        hx, hy = obj.size_m[0] / 2, obj.size_m[1] / 2
        ox = (np.abs(xs - cx) < hx + res / 2)
        oy = (np.abs(ys - cy) < hy + res / 2)
        foot = ox[:, None] & oy[None, :]
    else:
        r = obj.size_m[0]
        dx = np.maximum(np.abs(xs - cx) - res / 2, 0.0)
        dy = np.maximum(np.abs(ys - cy) - res / 2, 0.0)
        foot = (dx[:, None] ** 2 + dy[None, :] ** 2) < r * r
    zc = _interval_cells(0.0, obj.height_m, res, spec.z_min, spec.z_max) - spec.z_min
    if obj.shape == "container":
        # Walls: the footprint minus the inner rectangle (cells fully inside the inner wall face).
        hx, hy = obj.size_m[0] / 2 - CONTAINER_WALL_M, obj.size_m[1] / 2 - CONTAINER_WALL_M
        ix = (np.abs(xs - cx) + res / 2 <= hx)
        iy = (np.abs(ys - cy) + res / 2 <= hy)
        inner = ix[:, None] & iy[None, :]
        walls = foot & ~inner
        occ[:, :, zc] = walls[:, :, None]
        zf = _interval_cells(0.0, CONTAINER_FLOOR_M, res, spec.z_min, spec.z_max) - spec.z_min
        occ[:, :, zf] |= foot[:, :, None]
    else:
        occ[:, :, zc] = foot[:, :, None]
    return occ


def rasterize(scene: Scene, spec: LatticeSpec = DEFAULT_SPEC) -> np.ndarray:
    occ = np.zeros(spec.shape, dtype=bool)
    for o in scene.objects:
        occ |= object_cells(o, spec)
    return occ


def top_cell_z(obj: SceneObject, spec: LatticeSpec = DEFAULT_SPEC) -> int:
    """Highest occupied cell z of an object (the container's walls)."""
    zc = _interval_cells(0.0, obj.height_m, spec.resolution_m, spec.z_min, spec.z_max)
    return int(zc[-1]) if zc.size else spec.z_min
