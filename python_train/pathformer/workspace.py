"""The workspace Omega and the free-cell rule, derived from the URDF and the lattice spec.

Omega: cells where the TCP can be placed with the tool pointing down, inside joint limits (with a
margin), outside a keep-out cylinder around the base. Computed once by batched IK and cached on
disk, keyed by the URDF hash, the lattice spec and this module's rule version.

Free cells: Omega minus cells blocked by obstacles inflated by the tool clearance: a TCP cell is
blocked when an occupied cell lies within `clearance_xy_cells` (Chebyshev, in x and y) at the TCP's
height or up to `clearance_up_cells` above it (the gripper body and flange above the fingertips).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from .lattice import DEFAULT_SPEC, LatticeSpec
from .robot import TOOL_DOWN_SEEDS, IkConfig, ik_tool_down, load_chain

OMEGA_RULE_VERSION = 1


@dataclasses.dataclass(frozen=True)
class WorkspaceConfig:
    keepout_radius_m: float = 0.12     # no TCP cell closer than this to the base axis
    clearance_xy_cells: int = 1        # lateral tool clearance (cells, Chebyshev)
    clearance_up_cells: int = 5        # gripper body above the TCP (cells), 100 mm

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


DEFAULT_WORKSPACE = WorkspaceConfig()


def _cache_dir() -> Path:
    env = os.environ.get("PATHFORMER_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "pathformer"


def omega_key(spec: LatticeSpec, cfg: WorkspaceConfig, urdf_sha: str) -> str:
    blob = json.dumps({"spec": spec.to_dict(), "ws": cfg.to_dict(), "urdf": urdf_sha,
                       "ik": dataclasses.asdict(IkConfig()), "v": OMEGA_RULE_VERSION}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def compute_omega(spec: LatticeSpec = DEFAULT_SPEC, cfg: WorkspaceConfig = DEFAULT_WORKSPACE,
                  urdf_path=None) -> np.ndarray:
    """Bool [sx, sy, sz] mask of Omega (uncached)."""
    chain = load_chain(urdf_path)
    centres = spec.cell_centres_m().reshape(-1, 3)
    r_xy = np.linalg.norm(centres[:, :2], axis=1)
    candidates = np.nonzero(r_xy >= cfg.keepout_radius_m)[0]
    _, ok = ik_tool_down(chain, centres[candidates], TOOL_DOWN_SEEDS)
    mask = np.zeros(centres.shape[0], dtype=bool)
    mask[candidates[ok]] = True
    return mask.reshape(spec.shape)


def omega_mask(spec: LatticeSpec = DEFAULT_SPEC, cfg: WorkspaceConfig = DEFAULT_WORKSPACE,
               urdf_path=None) -> np.ndarray:
    """Cached Omega mask. The cache file is written atomically."""
    chain = load_chain(urdf_path)
    key = omega_key(spec, cfg, chain.urdf_sha256)
    path = _cache_dir() / f"omega-{key}.npy"
    if path.exists():
        try:
            m = np.load(path)
            if m.shape == spec.shape and m.dtype == bool:
                return m
        except (OSError, ValueError):
            pass
    m = compute_omega(spec, cfg, urdf_path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{os.getpid()}.npy")
        np.save(tmp, m)
        os.replace(tmp, path)
    except OSError:
        pass  # read-only cache: recompute next time
    return m


def inflate_obstacles(occupied: np.ndarray, cfg: WorkspaceConfig = DEFAULT_WORKSPACE) -> np.ndarray:
    """Cells a TCP may not occupy because of obstacles: occupied cells dilated by the tool clearance.

    blocked[x, y, z] = any occupied[x+dx, y+dy, z+dz] for |dx|,|dy| <= r, 0 <= dz <= up.
    """
    occ = np.asarray(occupied, dtype=bool)
    r, up = cfg.clearance_xy_cells, cfg.clearance_up_cells
    # Vertical: look upward (a cell is blocked by what is at or above it, within `up` cells).
    vert = occ.copy()
    for dz in range(1, up + 1):
        vert[:, :, :-dz] |= occ[:, :, dz:]
    out = vert.copy()
    # Lateral Chebyshev dilation, separable in x then y.
    tmp = vert.copy()
    for d in range(1, r + 1):
        tmp[d:, :, :] |= vert[:-d, :, :]
        tmp[:-d, :, :] |= vert[d:, :, :]
    out = tmp.copy()
    for d in range(1, r + 1):
        out[:, d:, :] |= tmp[:, :-d, :]
        out[:, :-d, :] |= tmp[:, d:, :]
    return out


def free_cells(omega: np.ndarray, occupied: np.ndarray, cfg: WorkspaceConfig = DEFAULT_WORKSPACE) -> np.ndarray:
    return omega & ~inflate_obstacles(occupied, cfg)


def main(argv=None) -> int:
    """`python -m pathformer.workspace --dump-omega FILE [--dump-spec FILE]`: Omega as raw uint8
    bytes in flat lattice order ((i*sy + j)*sz + k), for the C++ parity test; the spec as JSON."""
    import argparse
    p = argparse.ArgumentParser(prog="pathformer.workspace")
    p.add_argument("--dump-omega", required=True)
    p.add_argument("--dump-spec")
    a = p.parse_args(argv)
    m = omega_mask()
    Path(a.dump_omega).write_bytes(np.ascontiguousarray(m, dtype=np.uint8).tobytes())
    if a.dump_spec:
        Path(a.dump_spec).write_text(json.dumps({"lattice": DEFAULT_SPEC.to_dict(),
                                                 "workspace": DEFAULT_WORKSPACE.to_dict()}, indent=2))
    print(f"omega: {int(m.sum())} cells -> {a.dump_omega}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
