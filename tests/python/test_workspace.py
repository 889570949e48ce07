"""Omega from the URDF, the free-cell rule and the scene rasteriser."""
import numpy as np

from pathformer.lattice import DEFAULT_SPEC as S
from pathformer.robot import TOOL_DOWN_SEEDS, forward_kinematics, ik_tool_down, link_frames, load_chain
from pathformer.scenes import SceneObject, object_cells
from pathformer.workspace import DEFAULT_WORKSPACE, free_cells, inflate_obstacles, omega_mask


def test_zero_pose_matches_the_published_flange_position():
    chain = load_chain()
    T, _, _ = forward_kinematics(chain, np.zeros((1, 6)))
    # flange at (87, 0, 154.2) mm pointing down; the TCP is 70 mm further along the tool axis
    np.testing.assert_allclose(T[0, :3, 3], [0.087, 0.0, 0.0842], atol=1e-6)
    np.testing.assert_allclose(T[0, :3, 2], [0, 0, -1], atol=1e-9)


def test_link_frames_name_every_link_and_end_at_the_forward_kinematics():
    chain = load_chain()
    q = np.array([0.3, -0.5, 0.9, 0.2, -0.7, 1.1])
    frames = link_frames(chain, q)
    assert [n for n, _ in frames] == ["link_base", "link1", "link2", "link3", "link4", "link5", "link6", "gripper", "tcp"]
    T, origins, _ = forward_kinematics(chain, q[None])
    np.testing.assert_allclose(frames[-1][1], T[0], atol=1e-12)
    # joint i's origin is the frame of link i (the rotation does not move it)
    np.testing.assert_allclose([f[1][:3, 3] for f in frames[1:7]], origins[0], atol=1e-12)


def test_ik_solutions_reproduce_the_target():
    chain = load_chain()
    targets = np.array([[0.2, -0.23, 0.0], [0.25, -0.2, 0.02], [0.3, 0.1, 0.2]])
    q, ok = ik_tool_down(chain, targets, TOOL_DOWN_SEEDS)
    assert ok.all()
    assert (q >= chain.lower).all() and (q <= chain.upper).all()
    T, _, _ = forward_kinematics(chain, q)
    np.testing.assert_allclose(T[:, :3, 3], targets, atol=1e-3)


def test_omega_shape_and_reach():
    om = omega_mask()
    assert om.shape == S.shape and om.dtype == bool
    centres = S.cell_centres_m()
    r = np.linalg.norm(centres[..., :2], axis=-1)
    assert not om[r < DEFAULT_WORKSPACE.keepout_radius_m].any()       # keep-out around the base
    assert not om[r > 0.45].any()                                      # beyond the 440 mm reach
    assert om[S.index((10, -11, 0))]                                   # paper's reach range 1
    assert not om[:, :, 34].any()                                      # top of the box is out of reach
    assert 20000 < om.sum() < 40000


def test_inflation_is_upward_and_lateral():
    occ = np.zeros(S.shape, dtype=bool)
    occ[S.index((0, 10, 5))] = True
    blocked = inflate_obstacles(occ)
    assert blocked[S.index((0, 10, 5))] and blocked[S.index((1, 11, 5))]
    assert blocked[S.index((0, 10, 0))]          # the gripper body above the TCP would hit it
    assert not blocked[S.index((0, 10, 6))]      # above the obstacle is free
    assert not blocked[S.index((2, 10, 5))]
    assert not blocked[S.index((0, 10, 5 - DEFAULT_WORKSPACE.clearance_up_cells - 1))]
    free = free_cells(omega_mask(), occ)
    assert not (free & ~omega_mask()).any()


def test_rasterised_cup():
    cup = SceneObject("cup", "cylinder", (0.2, -0.2), (0.04, 0.1))
    occ = object_cells(cup)
    zs = np.nonzero(occ.any(axis=(0, 1)))[0]
    assert list(zs) == list(range(0, 6))         # 100 mm tall: cells 0..5 (cell 5 spans 90-110 mm)
    assert occ[S.index((10, -10, 0))]
    assert not occ[S.index((13, -10, 0))]
