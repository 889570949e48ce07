"""A depth camera rendered without GL: one MuJoCo ray per pixel (mj_multiRay).

The camera frame is the optical frame (x right, y down, z forward). Pixel (u, v) looks along
d = ((u - cx) / fx, (v - cy) / fy, 1) in the camera frame; since the rays are cast with this
non-normalised direction, the distance MuJoCo returns is the z depth itself (what depth images
hold), not the ray length. Noise: z + N(0, (sigma0 + sigma_z2 * z^2)^2), random dropouts, then
uint16 millimetre quantisation (0 = no return), as depth_frame_t ENCODING_UINT16_MM carries it.
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from .mjcf import ARM_GROUP, OBJECT_GROUP, OCCLUDER_GROUP, VISUAL_GROUP


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    width: int = 320
    height: int = 240
    hfov_deg: float = 75.0
    # Above and in front of the arm, looking at the base: sees the whole annulus the scenes use.
    position_m: tuple[float, float, float] = (0.62, 0.0, 0.95)
    look_at_m: tuple[float, float, float] = (0.02, 0.0, 0.0)
    min_range_m: float = 0.1
    max_range_m: float = 4.0
    noise_sigma0_m: float = 0.0005
    noise_sigma_z2_per_m: float = 0.0015   # sigma grows with z^2 as for structured-light sensors
    dropout_p: float = 0.002
    sees_robot: bool = False               # False: an ideal self-filter (the arm is invisible)

    def __post_init__(self):
        if not (8 <= self.width <= 1280 and 8 <= self.height <= 720):
            raise ValueError(f"camera resolution {self.width}x{self.height} is outside 8x8 .. 1280x720")
        if not 10.0 <= self.hfov_deg <= 150.0:
            raise ValueError("camera hfov_deg must be in [10, 150]")


def look_at_rotation(position_m, look_at_m, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """R_base_camera of an optical frame at position_m looking at look_at_m, image 'up' along `up`."""
    z = np.asarray(look_at_m, float) - np.asarray(position_m, float)
    n = np.linalg.norm(z)
    if n < 1e-9:
        raise ValueError("camera position equals its look-at point")
    z /= n
    up = np.asarray(up, float)
    y = -(up - np.dot(up, z) * z)            # image down = minus the up direction, orthogonal to z
    if np.linalg.norm(y) < 1e-6:             # looking straight along `up`: image down = base -x
        y = np.array([-1.0, 0.0, 0.0]) - np.dot([-1.0, 0.0, 0.0], z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=1)


def matrix_to_quat_xyzw(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())  # (w, x, y, z)
    return np.array([q[1], q[2], q[3], q[0]])


class DepthCamera:
    """Constant model (intrinsics, pose, ray directions) plus preallocated ray buffers."""

    def __init__(self, model: mujoco.MjModel, cfg: CameraConfig = CameraConfig(), seed: int = 0):
        self.model = model
        self.cfg = cfg
        w, h = cfg.width, cfg.height
        self.fx = self.fy = (w / 2.0) / np.tan(np.deg2rad(cfg.hfov_deg) / 2.0)
        self.cx, self.cy = (w - 1) / 2.0, (h - 1) / 2.0
        self.T_base_camera = np.eye(4)
        self.T_base_camera[:3, :3] = look_at_rotation(cfg.position_m, cfg.look_at_m)
        self.T_base_camera[:3, 3] = cfg.position_m
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        d_cam = np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones_like(u)], axis=-1)
        self._vec = np.ascontiguousarray((d_cam.reshape(-1, 3) @ self.T_base_camera[:3, :3].T).ravel())
        self._dist = np.zeros(w * h)
        self._geomid = np.zeros(w * h, dtype=np.int32)
        self._pnt = np.ascontiguousarray(self.T_base_camera[:3, 3], dtype=np.float64)
        groups = np.zeros(6, dtype=np.uint8)
        groups[[OBJECT_GROUP, OCCLUDER_GROUP]] = 1
        if cfg.sees_robot:
            groups[[ARM_GROUP, VISUAL_GROUP]] = 1
        self._groups = groups
        self._rng = np.random.default_rng(seed)
        self._init_culling(model)

    @property
    def quaternion_xyzw(self) -> np.ndarray:
        return matrix_to_quat_xyzw(self.T_base_camera[:3, :3])

    def ray_directions(self) -> np.ndarray:
        """[H*W, 3] base-frame ray directions with unit z in the camera frame."""
        return self._vec.reshape(-1, 3)

    def render(self, data: mujoco.MjData, method: str = "analytic") -> np.ndarray:
        """True z depth [H, W] float32 in metres, 0 = no return (nothing hit or out of range).

        method "mujoco": one mj_multiRay over all pixels (the reference).
        method "analytic": the table top is a constant image, and each other visible geom (box,
        cylinder, sphere) is intersected in closed form only for the pixels inside the image
        rectangle of its bounding sphere; the tests check it against "mujoco". Falls back to
        "mujoco" when the model has other geom types."""
        c = self.cfg
        if method == "analytic" and self._analytic_ok:
            z = self._table_depth.copy()
            self._cast_analytic(data, z)
        elif method in ("analytic", "mujoco"):
            mujoco.mj_multiRay(self.model, data, self._pnt, self._vec, self._groups, 1, -1,
                               self._geomid, self._dist, None, self._dist.size, c.max_range_m * 4.0)
            z = np.where(self._geomid >= 0, self._dist, np.inf)
        else:
            raise ValueError(f"unknown render method {method!r}")
        valid = (z >= c.min_range_m) & (z <= c.max_range_m)
        return np.where(valid, z, 0.0).astype(np.float32).reshape(c.height, c.width)

    def _init_culling(self, model: mujoco.MjModel) -> None:
        table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
        vec = self._vec.reshape(-1, 3)
        z = np.full(vec.shape[0], np.inf)
        if table >= 0:
            # The table is static: its top face z = top gives a constant depth image.
            half = model.geom_size[table]
            pos = model.geom_pos[table]
            top = pos[2] + half[2]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (top - self._pnt[2]) / vec[:, 2]
                hit = self._pnt[None, :] + t[:, None] * vec
                ok = (t > 0) & (np.abs(hit[:, 0] - pos[0]) <= half[0]) & (np.abs(hit[:, 1] - pos[1]) <= half[1])
            z[ok] = t[ok]
        self._table_depth = z
        visible = self._groups[np.clip(model.geom_group, 0, 5)] > 0
        if table >= 0:
            visible[table] = False
        self._cull_geoms = np.nonzero(visible & (model.geom_rbound > 0))[0]
        supported = (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_SPHERE)
        self._analytic_ok = bool(np.all(np.isin(model.geom_type[self._cull_geoms], supported)))
        self._mask = np.zeros((self.cfg.height, self.cfg.width), dtype=bool)

    def _pixel_rect(self, centre_cam: np.ndarray, r: float):
        """Conservative pixel rectangle (u0, u1, v0, v1) of a sphere, or None if behind the camera."""
        c = self.cfg
        x, y, z = centre_cam
        if z + r <= 0.0:
            return None
        if z - r <= 1e-3:                    # reaches the camera plane: the whole image
            return 0, c.width, 0, c.height
        # x/z over the box [x-r, x+r] x [z-r, z+r] peaks at its corners.
        us = [(x + sx * r) / (z + sz * r) for sx in (-1, 1) for sz in (-1, 1)]
        vs = [(y + sy * r) / (z + sz * r) for sy in (-1, 1) for sz in (-1, 1)]
        u0 = max(int(np.floor(self.cx + self.fx * min(us))), 0)
        u1 = min(int(np.ceil(self.cx + self.fx * max(us))) + 1, c.width)
        v0 = max(int(np.floor(self.cy + self.fy * min(vs))), 0)
        v1 = min(int(np.ceil(self.cy + self.fy * max(vs))) + 1, c.height)
        return (u0, u1, v0, v1) if (u0 < u1 and v0 < v1) else None

    def _cast_analytic(self, data: mujoco.MjData, z_flat: np.ndarray) -> None:
        c = self.cfg
        m = self.model
        R_cam = self.T_base_camera[:3, :3]
        vec_img = self._vec.reshape(c.height, c.width, 3)
        z_img = z_flat.reshape(c.height, c.width)
        for g in self._cull_geoms:
            rect = self._pixel_rect((data.geom_xpos[g] - self._pnt) @ R_cam, m.geom_rbound[g])
            if rect is None:
                continue
            u0, u1, v0, v1 = rect
            R = data.geom_xmat[g].reshape(3, 3)
            d = vec_img[v0:v1, u0:u1].reshape(-1, 3) @ R          # ray directions in the geom frame
            o = (self._pnt - data.geom_xpos[g]) @ R               # camera position in the geom frame
            t = _intersect(int(m.geom_type[g]), m.geom_size[g], o, d)
            block = z_img[v0:v1, u0:u1]
            np.minimum(block, t.reshape(block.shape), out=block)

    def add_noise(self, depth_m: np.ndarray) -> np.ndarray:
        c = self.cfg
        z = depth_m.astype(np.float64)
        sigma = c.noise_sigma0_m + c.noise_sigma_z2_per_m * z * z
        noisy = z + self._rng.standard_normal(z.shape) * sigma
        drop = self._rng.random(z.shape) < c.dropout_p
        noisy[(z <= 0) | drop | (noisy < c.min_range_m) | (noisy > c.max_range_m)] = 0.0
        return noisy.astype(np.float32)

    @staticmethod
    def to_uint16_mm(depth_m: np.ndarray) -> np.ndarray:
        mm = np.rint(depth_m.astype(np.float64) * 1000.0)
        mm[(mm < 0) | (mm > 65535)] = 0
        return mm.astype("<u2")

    def backproject(self, depth_m: np.ndarray) -> np.ndarray:
        """[N, 3] base-frame points of the valid pixels (for tests and debugging)."""
        valid = depth_m.ravel() > 0
        return self._pnt + self.ray_directions()[valid] * depth_m.ravel()[valid, None]

    def first_hit(self, data: mujoco.MjData, target_m: np.ndarray) -> tuple[int, float]:
        """(geom id, distance as a fraction of |target - camera|) of the first surface on the line of
        sight to target_m; (-1, inf) when nothing is in between."""
        vec = np.asarray(target_m, float) - self._pnt
        geomid = np.array([-1], dtype=np.int32)
        x = mujoco.mj_ray(self.model, data, self._pnt, vec, self._groups, 1, -1, geomid)
        return (int(geomid[0]), float(x)) if x >= 0 else (-1, float("inf"))


def _intersect(geom_type: int, size: np.ndarray, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Ray parameter t >= 0 of the first hit of rays o + t d (geom frame) with a box (half extents
    size), a cylinder along z (radius, half length) or a sphere; inf where they miss. The camera is
    assumed outside the geom."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if geom_type == mujoco.mjtGeom.mjGEOM_BOX:
            t1 = (-size[:3] - o) / d
            t2 = (size[:3] - o) / d
            t_near = np.nanmax(np.minimum(t1, t2), axis=1)
            t_far = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (t_far >= t_near) & (t_near >= 0)
            return np.where(hit, t_near, np.inf)
        if geom_type == mujoco.mjtGeom.mjGEOM_SPHERE:
            b = d @ o
            a = np.einsum("ij,ij->i", d, d)
            disc = b * b - a * (o @ o - size[0] ** 2)
            t = (-b - np.sqrt(disc)) / a
            return np.where((disc >= 0) & (t >= 0), t, np.inf)
        # Cylinder: the side (x^2 + y^2 = r^2 within |z| <= h) and the two caps.
        r, h = size[0], size[1]
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = o[0] * d[:, 0] + o[1] * d[:, 1]
        cc = o[0] ** 2 + o[1] ** 2 - r * r
        disc = b * b - a * cc
        t_side = (-b - np.sqrt(disc)) / a
        z_side = o[2] + t_side * d[:, 2]
        t_side = np.where((disc >= 0) & (a > 0) & (t_side >= 0) & (np.abs(z_side) <= h), t_side, np.inf)
        best = t_side
        for cap in (-h, h):
            t_cap = (cap - o[2]) / d[:, 2]
            x = o[0] + t_cap * d[:, 0]
            y = o[1] + t_cap * d[:, 1]
            t_cap = np.where((t_cap >= 0) & (x * x + y * y <= r * r), t_cap, np.inf)
            best = np.minimum(best, t_cap)
        return best
