"""The twin's colour image: aligned to the ray-cast depth pixel for pixel, palette drawn per scene."""
import mujoco
import numpy as np
import pytest

from pathformer.scenes import COLORS, PALETTES, Scene, SceneObject, generate_scene
from pathformer.sim import messages
from pathformer.sim.color_camera import draw_colors
from pathformer.sim.physics import TwinConfig, TwinSim


@pytest.fixture(scope="module")
def sim():
    s = TwinSim(generate_scene(np.random.default_rng(3), density="medium"), TwinConfig(noise=False, seed=4))
    s.settle(0.1)
    yield s
    s.close_renderers()


def test_colour_pixels_see_the_geoms_the_depth_rays_hit(sim):
    rgb = sim.render_color()
    assert rgb.shape == (sim.cfg.camera.height, sim.cfg.camera.width, 3) and rgb.dtype == np.uint8
    ids = sim._color_camera.render_geom_ids(sim.data)
    c = sim.camera
    mujoco.mj_multiRay(sim.model, sim.data, c._pnt, c._vec, c._groups, 1, -1, c._geomid, c._dist, None,
                       c._dist.size, 16.0)
    ray = c._geomid.reshape(ids.shape)
    assert (ray > 0).sum() > 2000, "the scene's objects are in view"
    assert (ids == ray).mean() > 0.995


def test_objects_wear_their_palette_colour(sim):
    rgb = sim.render_color().astype(float) / 255.0
    ids = sim._color_camera.render_geom_ids(sim.data)
    checked = 0
    for obj, geoms, name in zip(sim.scene.objects, sim._obj_geoms, sim.object_colors):
        assert name in PALETTES[obj.label]
        px = rgb[np.isin(ids, geoms)]
        if len(px) < 30:
            continue
        mean = px.mean(0)
        # The nearest named colour by chromaticity (shading scales brightness) is the drawn one,
        # except white / black, which differ in brightness only.
        if name in ("white", "black"):
            continue
        chroma = {k: np.asarray(v) / max(sum(v), 1e-6) for k, v in COLORS.items() if k not in ("white", "black")}
        got = min(chroma, key=lambda k: np.abs(chroma[k] - mean / mean.sum()).sum())
        assert got == name
        checked += 1
    assert checked >= 3


def test_palette_is_seeded_and_tells_two_cups_apart():
    cups = Scene("light", (SceneObject("cup", "cylinder", (0.2, 0.1), (0.04, 0.1)),
                           SceneObject("cup", "cylinder", (0.2, -0.1), (0.04, 0.1))))
    for seed in range(20):
        a = draw_colors(cups, seed)
        assert a == draw_colors(cups, seed)
        assert a[0] != a[1] and set(a) <= set(PALETTES["cup"])
    assert len({tuple(draw_colors(cups, s)) for s in range(20)}) > 3


def test_depth_frame_message_carries_the_aligned_colour(sim):
    cam = sim.camera
    rgb = sim.render_color()
    mm = cam.to_uint16_mm(sim.render_depth())
    m = messages.depth_frame(mm, cam.fx, cam.fy, cam.cx, cam.cy, cam.T_base_camera, cam.quaternion_xyzw, color_rgb8=rgb)
    msg, z = messages.decode_depth_frame(m.encode())
    np.testing.assert_array_equal(messages.color_of(msg), rgb)
