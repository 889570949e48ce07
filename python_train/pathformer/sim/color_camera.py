"""The colour half of the twin's RGB-D camera: MuJoCo's offscreen renderer, aligned to the depth camera.

Alignment (what depth_frame_t promises): the colour image has the depth camera's size, intrinsics
(fx = fy, principal point at the image centre) and pose, so colour pixel (u, v) and depth pixel
(u, v) see the same ray. The renderer's free camera is placed at the depth camera's position looking
at its look-at point with the world z up, which is exactly depth_camera.look_at_rotation; its
vertical field of view is set so that fy equals the depth camera's. The arm and the visual-only
geoms are hidden unless the depth camera sees the robot too (the same ideal self-filter).

Appearance: each scene object wears a named colour drawn from its label's palette
(pathformer/objects.json) with a seeded generator, so two cups in one scene usually differ.

GL: on a machine without a display MuJoCo needs MUJOCO_GL=egl (Mesa's software EGL) set before
`import mujoco`; pathformer.sim sets that default. A missing GL raises a clear error.
"""
from __future__ import annotations

import numpy as np
import mujoco

from ..scenes import COLORS, PALETTES, Scene
from .depth_camera import CameraConfig
from .mjcf import ARM_GROUP, OBJECT_GROUP, OCCLUDER_GROUP, VISUAL_GROUP


def draw_colors(scene: Scene, seed: int) -> list[str]:
    """One colour name per scene object, from its label's palette; a pure function of (scene, seed).
    Within a label the draw avoids repeats while the palette has unused colours."""
    rng = np.random.default_rng([int(seed), 0xC0102])
    used: dict[str, list[str]] = {}
    names = []
    for o in scene.objects:
        palette = list(PALETTES[o.label])
        free = [c for c in palette if c not in used.get(o.label, [])] or palette
        c = free[int(rng.integers(len(free)))]
        used.setdefault(o.label, []).append(c)
        names.append(c)
    return names


def apply_colors(model: mujoco.MjModel, object_geoms: list[np.ndarray], names: list[str]) -> None:
    """Writes each object's colour into geom_rgba (all geoms of its body)."""
    if len(object_geoms) != len(names):
        raise ValueError(f"{len(names)} colours for {len(object_geoms)} objects")
    for geoms, name in zip(object_geoms, names):
        model.geom_rgba[geoms, :3] = COLORS[name]
        model.geom_rgba[geoms, 3] = 1.0


class ColorCamera:
    """Renders [H, W, 3] uint8 RGB aligned with a DepthCamera of the same CameraConfig."""

    def __init__(self, model: mujoco.MjModel, cfg: CameraConfig, fy_px: float):
        self.cfg = cfg
        w, h = cfg.width, cfg.height
        # The offscreen buffer must hold the image; the model's default is 640x480.
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), w)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), h)
        # MuJoCo's vertical fov at the model level drives free cameras: fy = (h / 2) / tan(fovy / 2).
        model.vis.global_.fovy = float(np.rad2deg(2.0 * np.arctan((h / 2.0) / fy_px)))
        # A bright diffuse room light (the default headlight leaves the palette too dark to name).
        model.vis.headlight.ambient[:] = 0.45
        model.vis.headlight.diffuse[:] = 0.6
        model.vis.headlight.specular[:] = 0.05
        try:
            self._renderer = mujoco.Renderer(model, h, w)
        except Exception as e:  # no GL platform: say what to do instead of a bare FatalError
            raise RuntimeError(f"colour camera: MuJoCo cannot create an offscreen GL context ({e}); set "
                               "MUJOCO_GL=egl (Mesa EGL: libegl1 libegl-mesa0) before mujoco is imported, "
                               "or run the twin with --no-color") from e
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        pos = np.asarray(cfg.position_m, float)
        at = np.asarray(cfg.look_at_m, float)
        fwd = at - pos
        dist = float(np.linalg.norm(fwd))
        fwd /= dist
        self._cam.lookat[:] = at
        self._cam.distance = dist
        self._cam.azimuth = float(np.rad2deg(np.arctan2(fwd[1], fwd[0])))
        self._cam.elevation = float(np.rad2deg(np.arcsin(np.clip(fwd[2], -1.0, 1.0))))
        self._opt = mujoco.MjvOption()
        groups = np.zeros(6, dtype=np.uint8)
        groups[[OBJECT_GROUP, OCCLUDER_GROUP]] = 1
        if cfg.sees_robot:
            groups[[ARM_GROUP, VISUAL_GROUP]] = 1
        self._opt.geomgroup[:] = groups
        self._opt.sitegroup[:] = 0

    def render(self, data: mujoco.MjData) -> np.ndarray:
        self._renderer.update_scene(data, camera=self._cam, scene_option=self._opt)
        return self._renderer.render()

    def render_geom_ids(self, data: mujoco.MjData) -> np.ndarray:
        """[H, W] int32 id of the geom each pixel sees (-1 = none): ground truth for tests."""
        self._renderer.enable_segmentation_rendering()
        try:
            self._renderer.update_scene(data, camera=self._cam, scene_option=self._opt)
            seg = self._renderer.render()
        finally:
            self._renderer.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        self._renderer.close()
