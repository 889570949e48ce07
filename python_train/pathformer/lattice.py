"""The 3-grid "where" lattice: cell coordinates, array indexing and the 6-connected move set.

Cell (x, y, z) is the TCP at (res*x, res*y, res*z) in the robot base frame; z = 0 is the
mounting/table plane. Arrays over the lattice are indexed [x - x_min, y - y_min, z - z_min].
The lattice is defined once, in `lattice.json` beside this module (package data): this module reads
it, CMake compiles the same file into the C++ runtime, and the ONNX export writes
`LatticeSpec.to_dict()` into the model metadata, which the runtime checks at load.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

LATTICE_JSON = Path(__file__).with_name("lattice.json")
_DEF = json.loads(LATTICE_JSON.read_text())

# Move vocabulary. The order is also the expert's tie-break priority (rise, travel x, travel y,
# descend) and the model's output index; TERMINAL is the extra "stop here" choice.
MOVES: tuple[tuple[int, int, int], ...] = tuple(tuple(int(v) for v in m) for m in _DEF["moves"])
MOVE_NAMES: tuple[str, ...] = tuple(_DEF["move_names"])
NUM_MOVES = len(MOVES)
TERMINAL = NUM_MOVES  # index of the stop choice in the model's output
MOVES_NP = np.asarray(MOVES, dtype=np.int64)


@dataclasses.dataclass(frozen=True)
class LatticeSpec:
    resolution_m: float = float(_DEF["resolution_m"])
    x_min: int = int(_DEF["x_min"])
    x_max: int = int(_DEF["x_max"])
    y_min: int = int(_DEF["y_min"])
    y_max: int = int(_DEF["y_max"])
    z_min: int = int(_DEF["z_min"])
    z_max: int = int(_DEF["z_max"])

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.x_max - self.x_min + 1, self.y_max - self.y_min + 1, self.z_max - self.z_min + 1)

    @property
    def num_cells(self) -> int:
        sx, sy, sz = self.shape
        return sx * sy * sz

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["shape"] = list(self.shape)
        d["moves"] = [list(m) for m in MOVES]
        d["index_order"] = "[x-x_min, y-y_min, z-z_min]"
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, d: dict) -> "LatticeSpec":
        fields = {f.name for f in dataclasses.fields(cls)}
        spec = cls(**{k: d[k] for k in fields if k in d})
        if "moves" in d and [tuple(m) for m in d["moves"]] != list(MOVES):
            raise ValueError("lattice spec has a different move vocabulary")
        return spec

    def in_bounds(self, cell: Sequence[int]) -> bool:
        x, y, z = cell
        return (self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max
                and self.z_min <= z <= self.z_max)

    def index(self, cell: Sequence[int]) -> tuple[int, int, int]:
        x, y, z = cell
        return (x - self.x_min, y - self.y_min, z - self.z_min)

    def flat(self, cell: Sequence[int]) -> int:
        _, sy, sz = self.shape
        i, j, k = self.index(cell)
        return (i * sy + j) * sz + k

    def unflat(self, flat: int) -> tuple[int, int, int]:
        _, sy, sz = self.shape
        i, rem = divmod(int(flat), sy * sz)
        j, k = divmod(rem, sz)
        return (i + self.x_min, j + self.y_min, k + self.z_min)

    def cell_centres_m(self) -> np.ndarray:
        """[sx, sy, sz, 3] TCP positions in metres, base frame."""
        xs = np.arange(self.x_min, self.x_max + 1)
        ys = np.arange(self.y_min, self.y_max + 1)
        zs = np.arange(self.z_min, self.z_max + 1)
        g = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1)
        return g.astype(np.float64) * self.resolution_m

    def cell_of_m(self, p_m: Sequence[float]) -> tuple[int, int, int]:
        """Nearest cell of a base-frame point in metres (may be out of bounds)."""
        return tuple(int(round(v / self.resolution_m)) for v in p_m)  # type: ignore[return-value]


DEFAULT_SPEC = LatticeSpec()


def is_unit_step(a: Sequence[int], b: Sequence[int]) -> bool:
    return sum(abs(int(p) - int(q)) for p, q in zip(a, b)) == 1


def move_index(a: Sequence[int], b: Sequence[int]) -> int:
    d = (int(b[0]) - int(a[0]), int(b[1]) - int(a[1]), int(b[2]) - int(a[2]))
    return MOVES.index(d)


def manhattan(a: Iterable[int], b: Iterable[int]) -> int:
    return sum(abs(int(p) - int(q)) for p, q in zip(a, b))
