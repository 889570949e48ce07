"""Rendered hand-eye calibration views of the twin (MuJoCo, offscreen GL), and the check of a
calibration against the twin's ground truth.

  python -m pathformer.sim.calib_render render --board board.png --setup eye_to_hand --out DIR
  python -m pathformer.sim.calib_render compare --truth DIR/truth.yaml --extrinsics extrinsics.yaml
  python -m pathformer.sim.calib_render snapshot --board board.png --lcm-url URL --channel CH OUT.png

render writes DIR/views.yaml (the format `pathformer_calibrate solve` reads), the PNG images and
DIR/truth.yaml (the camera pose the calibration must recover). The board image comes from
`pathformer_calibrate board` (the C++ tool is the one definition of the board's layout); its
physical size is given by --square-m and the margin the tool drew.

Set-ups (the twin's MJCF from pathformer.sim.mjcf, plus a textured plane and a camera):
  eye_to_hand  the twin's fixed camera (pose and pinhole model of depth_camera.CameraConfig, at
               --width x --height), the board on the flange (link6), face along the flange z axis,
               just past the fingers.
  eye_in_hand  the same pinhole model mounted on link6 at a known offset, the board fixed on the
               table top.
Views are joint configurations drawn uniformly inside the URDF limits (seeded) and kept when the
whole board is inside the image with a margin, faces the camera within --max-tilt-deg, lies within
the distance band, every link stays above the table, and rays from the camera to nine board points
hit the board first (no occlusion by the arm). eye_to_hand views carry joints_rad (the solver runs
FK through the URDF), eye_in_hand views carry T_base_flange (the twin's link6 pose): both paths of
the views file are exercised.
Needs offscreen GL: MUJOCO_GL=egl (or osmesa) works without a display.
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .depth_camera import CameraConfig, DepthCamera, look_at_rotation
from .mjcf import build_mjcf

FLANGE_BODY = "link6"
# MuJoCo cameras look along -z with y up; the optical frame looks along +z with y down.
_OPTICAL_TO_MJ = np.diag([1.0, -1.0, -1.0])


@dataclasses.dataclass(frozen=True)
class RenderConfig:
    setup: str = "eye_to_hand"
    views: int = 16
    seed: int = 0
    width: int = 1280
    height: int = 720
    squares_x: int = 7
    squares_y: int = 5
    square_m: float = 0.04
    marker_m: float = 0.03
    dictionary: str = "DICT_5X5_100"
    board_margin_px: int = 100          # the white border pathformer_calibrate board drew
    board_px_per_square: int = 200
    board_offset_m: float = 0.075       # eye_to_hand: board plane along link6 z (past the 0.07 m fingers)
    # eye_to_hand: "tool" = the board's face along the flange z axis (the tool's direction); "back"
    # = facing back along -z on a bracket board_side_offset_m beside the flange axis (seen from
    # above while the tool points down or tilts: the tilted reach poses of calib_poses).
    board_facing: str = "tool"
    board_side_offset_m: float = 0.22
    board_centre_m: tuple[float, float, float] = (0.30, 0.0, 0.0005)  # eye_in_hand: on the table top
    # eye_in_hand: camera on link6, beside the gripper, looking along the flange z axis tilted 10 deg.
    flange_camera_m: tuple[float, float, float] = (0.0, -0.055, 0.03)
    flange_camera_tilt_deg: float = 10.0
    max_tilt_deg: float = 60.0
    min_distance_m: float = 0.25
    max_distance_m: float = 1.1
    image_margin_px: int = 40
    noise_sigma_grey: float = 2.0       # Gaussian image noise, grey levels (seeded)
    max_draws: int = 400000


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    import mujoco
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _pose_dict(T: np.ndarray) -> dict:
    q = _quat_wxyz(T[:3, :3])
    return {"translation_m": [float(v) for v in T[:3, 3]],
            "rotation_xyzw": [float(q[1]), float(q[2]), float(q[3]), float(q[0])]}


def flange_camera_pose(cfg: RenderConfig) -> np.ndarray:
    """T_flange_camera (optical frame) of the eye-in-hand camera."""
    a = math.radians(cfg.flange_camera_tilt_deg)
    T = np.eye(4)
    T[:3, :3] = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    T[:3, 3] = cfg.flange_camera_m
    return T


def board_size_m(cfg: RenderConfig) -> tuple[float, float]:
    """Full extent of the board image (squares + margin) in metres."""
    m = cfg.board_margin_px / cfg.board_px_per_square * cfg.square_m
    return cfg.squares_x * cfg.square_m + 2 * m, cfg.squares_y * cfg.square_m + 2 * m


def build_model(cfg: RenderConfig, board_png: bytes, camera: CameraConfig):
    """The twin's model plus the board plane, the calibration camera and offscreen buffers."""
    import mujoco
    root = ET.fromstring(build_mjcf())
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth=str(cfg.width), offheight=str(cfg.height))
    ET.SubElement(visual, "headlight", ambient="0.5 0.5 0.5", diffuse="0.4 0.4 0.4", specular="0 0 0")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="board_tex", type="2d", file="board.png")
    ET.SubElement(asset, "material", name="board_mat", texture="board_tex", texrepeat="1 1", texuniform="false",
                  specular="0", shininess="0", reflectance="0", emission="0.3")
    w, h = board_size_m(cfg)
    plane = dict(name="board", type="box", size=_fmt([w / 2, h / 2, 0.001]), material="board_mat",
                 contype="0", conaffinity="0", group="0", mass="0")
    world = root.find("worldbody")
    # Camera fovy from the pinhole model (square pixels): fy = fx.
    fx = (cfg.width / 2.0) / math.tan(math.radians(camera.hfov_deg) / 2.0)
    fovy = math.degrees(2.0 * math.atan((cfg.height / 2.0) / fx))
    if cfg.setup == "eye_to_hand":
        flange = next(b for b in root.iter("body") if b.get("name") == FLANGE_BODY)
        if cfg.board_facing == "back":
            ET.SubElement(flange, "geom", pos=_fmt([cfg.board_side_offset_m, 0, 0]), quat="0 1 0 0", **plane)
        elif cfg.board_facing == "tool":
            ET.SubElement(flange, "geom", pos=_fmt([0, 0, cfg.board_offset_m]), **plane)
        else:
            raise ValueError(f"board_facing must be tool or back, not {cfg.board_facing!r}")
        R = look_at_rotation(camera.position_m, camera.look_at_m)
        ET.SubElement(world, "camera", name="calib_cam", pos=_fmt(camera.position_m),
                      quat=_fmt(_quat_wxyz(R @ _OPTICAL_TO_MJ)), fovy=repr(fovy))
    elif cfg.setup == "eye_in_hand":
        ET.SubElement(world, "geom", pos=_fmt(cfg.board_centre_m), **plane)
        flange = next(b for b in root.iter("body") if b.get("name") == FLANGE_BODY)
        T = flange_camera_pose(cfg)
        ET.SubElement(flange, "camera", name="calib_cam", pos=_fmt(T[:3, 3]),
                      quat=_fmt(_quat_wxyz(T[:3, :3] @ _OPTICAL_TO_MJ)), fovy=repr(fovy))
    else:
        raise ValueError(f"setup must be eye_to_hand or eye_in_hand, not {cfg.setup!r}")
    xml = ET.tostring(root, encoding="unicode")
    return mujoco.MjModel.from_xml_string(xml, assets={"board.png": board_png})


class _Scene:
    def __init__(self, cfg: RenderConfig, model, camera: CameraConfig):
        import mujoco
        self.mj = mujoco
        self.cfg, self.m = cfg, model
        self.d = mujoco.MjData(model)
        self.board = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "board")
        self.cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "calib_cam")
        self.flange = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, FLANGE_BODY)
        self.arm_joints = [model.joint(i) for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
        assert len(self.arm_joints) == 6, "the twin's arm has six hinges"
        self.lo = np.array([j.range[0] for j in self.arm_joints])
        self.hi = np.array([j.range[1] for j in self.arm_joints])
        self.qadr = np.array([j.qposadr[0] for j in self.arm_joints])
        # The arm's bodies (the hinges' bodies and everything below them), not the parked occluder.
        arm = {int(model.jnt_bodyid[j.id]) for j in self.arm_joints}
        self.arm_bodies = np.array([b for b in range(model.nbody)
                                    if any(self._descends(model, b, a) for a in arm)])
        self.fx = (cfg.width / 2.0) / math.tan(math.radians(camera.hfov_deg) / 2.0)
        self.cx, self.cy = (cfg.width - 1) / 2.0, (cfg.height - 1) / 2.0
        bw, bh = board_size_m(cfg)
        inner_w, inner_h = cfg.squares_x * cfg.square_m / 2, cfg.squares_y * cfg.square_m / 2
        self.board_points = np.array([[sx * inner_w, sy * inner_h, 0.0] for sx in (-1, 0, 1) for sy in (-1, 0, 1)])
        self.board_corners = np.array([[sx * bw / 2, sy * bh / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])

    @staticmethod
    def _descends(model, body: int, ancestor: int) -> bool:
        while body > 0:
            if body == ancestor:
                return True
            body = int(model.body_parentid[body])
        return False

    def set_q(self, q: np.ndarray) -> None:
        self.d.qpos[self.qadr] = q
        self.mj.mj_kinematics(self.m, self.d)
        self.mj.mj_camlight(self.m, self.d)

    def camera_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.d.cam_xmat[self.cam].reshape(3, 3) @ _OPTICAL_TO_MJ
        T[:3, 3] = self.d.cam_xpos[self.cam]
        return T

    def flange_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.d.xmat[self.flange].reshape(3, 3)
        T[:3, 3] = self.d.xpos[self.flange]
        return T

    def board_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.d.geom_xmat[self.board].reshape(3, 3)
        T[:3, 3] = self.d.geom_xpos[self.board]
        return T

    def acceptable(self) -> bool:
        c = self.cfg
        if np.min(self.d.xpos[self.arm_bodies, 2]) < 0.02:  # every link above the table
            return False
        Tc, Tb = self.camera_pose(), self.board_pose()
        to_cam = Tc[:3, 3] - Tb[:3, 3]
        dist = np.linalg.norm(to_cam)
        if not c.min_distance_m <= dist <= c.max_distance_m:
            return False
        if np.dot(Tb[:3, 2], to_cam / dist) < math.cos(math.radians(c.max_tilt_deg)):
            return False
        pts = (Tb[:3, :3] @ self.board_corners.T).T + Tb[:3, 3]
        if np.min(pts[:, 2]) < 0.0 and c.setup == "eye_to_hand":
            return False
        p_cam = (pts - Tc[:3, 3]) @ Tc[:3, :3]
        if np.min(p_cam[:, 2]) < 0.05:
            return False
        u = self.fx * p_cam[:, 0] / p_cam[:, 2] + self.cx
        v = self.fx * p_cam[:, 1] / p_cam[:, 2] + self.cy
        mgn = c.image_margin_px
        if u.min() < mgn or v.min() < mgn or u.max() > c.width - 1 - mgn or v.max() > c.height - 1 - mgn:
            return False
        geomid = np.zeros(1, dtype=np.int32)
        for p in (Tb[:3, :3] @ self.board_points.T).T + Tb[:3, 3]:
            vec = p - Tc[:3, 3]
            self.mj.mj_ray(self.m, self.d, Tc[:3, 3], vec, None, 1, -1, geomid)
            if geomid[0] != self.board:
                return False
        return True


def render(cfg: RenderConfig, board_png_path: Path, out: Path, poses: list | None = None) -> dict:
    """Renders cfg.views accepted views into `out` (or one per joint vector of `poses`, each of
    which must pass the visibility test: calib_poses' tilted set); returns the summary (also in
    truth.yaml)."""
    import mujoco
    import yaml
    from PIL import Image
    board_png = Path(board_png_path).read_bytes()
    with Image.open(io.BytesIO(board_png)) as im:
        expect = (cfg.squares_x * cfg.board_px_per_square + 2 * cfg.board_margin_px,
                  cfg.squares_y * cfg.board_px_per_square + 2 * cfg.board_margin_px)
        if im.size != expect:
            raise ValueError(f"board image {board_png_path} is {im.size[0]}x{im.size[1]}, expected "
                             f"{expect[0]}x{expect[1]} for the given squares, px per square and margin")
    camera = CameraConfig(width=cfg.width, height=cfg.height)
    model = build_model(cfg, board_png, camera)
    scene = _Scene(cfg, model, camera)
    rng = np.random.default_rng(cfg.seed)
    out.mkdir(parents=True, exist_ok=True)
    renderer = mujoco.Renderer(model, cfg.height, cfg.width)
    scene_opt = mujoco.MjvOption()
    views, draws = [], 0
    n_views = cfg.views if poses is None else len(poses)
    while len(views) < n_views:
        draws += 1
        if draws > cfg.max_draws:
            raise RuntimeError(f"only {len(views)} acceptable views in {cfg.max_draws} draws")
        q = rng.uniform(scene.lo, scene.hi) if poses is None else np.asarray(poses[len(views)], float)
        scene.set_q(q)
        if not scene.acceptable():
            if poses is not None:
                raise ValueError(f"pose {len(views)} does not show the board to the camera")
            continue
        renderer.update_scene(scene.d, camera=scene.cam, scene_option=scene_opt)
        rgb = renderer.render()
        grey = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
        grey += rng.normal(0.0, cfg.noise_sigma_grey, grey.shape)
        name = f"view_{len(views):03d}.png"
        Image.fromarray(np.clip(np.rint(grey), 0, 255).astype(np.uint8)).save(out / name)
        view = {"image": name, "utime": 0}
        if cfg.setup == "eye_to_hand":
            view["joints_rad"] = [float(v) for v in q]
        else:
            view["T_base_flange"] = _pose_dict(scene.flange_pose())
        views.append(view)
    renderer.close()
    # The twin's camera model: DepthCamera is the one definition of its pinhole model and its pose.
    cam = DepthCamera(mujoco.MjModel.from_xml_string(build_mjcf()), camera)
    doc = {"setup": cfg.setup, "camera_serial": f"twin-{cfg.setup}",
           "intrinsics": {"width": cfg.width, "height": cfg.height, "fx": float(cam.fx), "fy": float(cam.fy),
                          "cx": float(cam.cx), "cy": float(cam.cy), "distortion": [0.0] * 5},
           "board": {"squares_x": cfg.squares_x, "squares_y": cfg.squares_y, "square_m": cfg.square_m,
                     "marker_m": cfg.marker_m, "dictionary": cfg.dictionary},
           "views": views}
    (out / "views.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    if cfg.setup == "eye_to_hand":
        truth = {"setup": cfg.setup, "T_base_camera": _pose_dict(cam.T_base_camera)}
        scene.set_q(np.zeros(6))
        if np.abs(scene.camera_pose() - cam.T_base_camera).max() > 1e-9:
            raise AssertionError("the rendered camera is not the twin's camera")
    else:
        truth = {"setup": cfg.setup, "T_flange_camera": _pose_dict(flange_camera_pose(cfg))}
    truth["views"], truth["draws"] = len(views), draws
    (out / "truth.yaml").write_text(yaml.safe_dump(truth, sort_keys=False))
    return truth


def snapshot(cfg: RenderConfig, board_png_path: Path, out_png: Path, q: np.ndarray) -> None:
    """One rendered image of the calibration camera at joint angles q (collect's capture command)."""
    import mujoco
    from PIL import Image
    camera = CameraConfig(width=cfg.width, height=cfg.height)
    model = build_model(cfg, Path(board_png_path).read_bytes(), camera)
    scene = _Scene(cfg, model, camera)
    scene.set_q(np.asarray(q, float))
    renderer = mujoco.Renderer(model, cfg.height, cfg.width)
    renderer.update_scene(scene.d, camera=scene.cam, scene_option=mujoco.MjvOption())
    grey = renderer.render().astype(np.float64) @ np.array([0.299, 0.587, 0.114])
    renderer.close()
    grey += np.random.default_rng(cfg.seed).normal(0.0, cfg.noise_sigma_grey, grey.shape)
    Image.fromarray(np.clip(np.rint(grey), 0, 255).astype(np.uint8)).save(out_png)


def latest_joint_state(url: str, channel: str, timeout_s: float = 3.0) -> np.ndarray:
    """The arm's angles from the next joint_state_t on the bus (the twin's or the adapter's)."""
    import lcm
    from . import lcm_types
    types = lcm_types.load()
    bus = lcm.LCM(url)
    got: list[np.ndarray] = []
    bus.subscribe(channel, lambda ch, data: got.append(np.array(types.joint_state_t.decode(data).position_rad)))
    end = time.monotonic() + timeout_s
    while not got and time.monotonic() < end:
        bus.handle_timeout(50)
    if not got:
        raise RuntimeError(f"no joint state on {channel} within {timeout_s} s")
    if not np.all(np.isfinite(got[-1])):
        raise ValueError("the joint state is not finite")
    return got[-1]


def _pose_from_dict(d: dict) -> np.ndarray:
    import mujoco
    qx, qy, qz, qw = d["rotation_xyzw"]
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.array([qw, qx, qy, qz], float) / np.linalg.norm([qw, qx, qy, qz]))
    T = np.eye(4)
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = d["translation_m"]
    return T


def compare(truth_path: Path, extrinsics_path: Path) -> dict:
    """Translation (mm) and rotation (deg) error of a calibration against the twin's truth."""
    import yaml
    truth = yaml.safe_load(Path(truth_path).read_text())
    got = yaml.safe_load(Path(extrinsics_path).read_text())
    key = "T_base_camera" if truth["setup"] == "eye_to_hand" else "T_flange_camera"
    if key not in got:
        raise ValueError(f"{extrinsics_path} has no {key} (the truth is {truth['setup']})")
    T_true, T_est = _pose_from_dict(truth[key]), _pose_from_dict(got[key])
    D = np.linalg.inv(T_true) @ T_est
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(D[:3, :3]) - 1.0) / 2.0))))
    cal = got.get("calibration", {})
    return {"setup": truth["setup"], "pose": key, "views": cal.get("views"), "method": cal.get("method"),
            "translation_error_mm": float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]) * 1000.0),
            "rotation_error_deg": angle, "reprojection_rms_px": cal.get("reprojection_rms_px")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pathformer.sim.calib_render", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("render", help="render calibration views of the twin")
    r.add_argument("--board", required=True, help="board PNG from `pathformer_calibrate board`")
    r.add_argument("--out", required=True)
    r.add_argument("--poses", help="render these joint vectors (joints_rad of a calib_poses file) instead of random ones")
    for f in dataclasses.fields(RenderConfig):
        if f.type in ("int", "float", "str"):
            r.add_argument("--" + f.name.replace("_", "-"), type={"int": int, "float": float, "str": str}[f.type],
                           default=f.default)
    sn = sub.add_parser("snapshot", help="render one image at the joint state on the bus (a --capture-cmd)")
    sn.add_argument("--board", required=True)
    sn.add_argument("--setup", default=RenderConfig.setup)
    sn.add_argument("--width", type=int, default=RenderConfig.width)
    sn.add_argument("--height", type=int, default=RenderConfig.height)
    sn.add_argument("--lcm-url", required=True)
    sn.add_argument("--channel", required=True, help="joint state channel")
    sn.add_argument("out", help="image path (appended by pathformer_calibrate collect)")
    c = sub.add_parser("compare", help="error of a calibration against the twin's truth (JSON)")
    c.add_argument("--truth", required=True)
    c.add_argument("--extrinsics", required=True)
    c.add_argument("--max-translation-mm", type=float, default=None, help="exit 1 above this")
    c.add_argument("--max-rotation-deg", type=float, default=None, help="exit 1 above this")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "render":
            kw = {f.name: getattr(args, f.name) for f in dataclasses.fields(RenderConfig)
                  if f.type in ("int", "float", "str")}
            poses = None
            if args.poses:
                import yaml
                poses = yaml.safe_load(Path(args.poses).read_text())["joints_rad"]
            truth = render(RenderConfig(**kw), Path(args.board), Path(args.out), poses)
            print(json.dumps({"out": args.out, **truth}))
            return 0
        if args.cmd == "snapshot":
            cfg = RenderConfig(setup=args.setup, width=args.width, height=args.height)
            snapshot(cfg, Path(args.board), Path(args.out), latest_joint_state(args.lcm_url, args.channel))
            return 0
        res = compare(Path(args.truth), Path(args.extrinsics))
    except (OSError, ValueError, RuntimeError, KeyError) as e:
        print(f"calib_render: {e}", file=sys.stderr)
        return 1
    print(json.dumps(res))
    bad = ((args.max_translation_mm is not None and res["translation_error_mm"] > args.max_translation_mm) or
           (args.max_rotation_deg is not None and res["rotation_error_deg"] > args.max_rotation_deg))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
