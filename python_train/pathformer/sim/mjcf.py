"""URDF + scene -> MJCF for the MuJoCo twin.

Everything about the robot comes from the URDF (models/robots/lite6.urdf): the link tree, joint
origins, axes, limits, inertials and collision shapes become MJCF bodies, hinges and geoms, so the
twin's kinematics equal pathformer.robot's (the tests check the TCP at random q). The twin adds:
a table top at z = 0, the scene objects of pathformer.scenes (free bodies), two visual-only finger
geoms and a `tcp` site at the URDF's tcp link.

Collision bits (why): arm geoms never collide with each other (the URDF's conservative shapes
overlap at the joints), but do with objects and the table; objects collide with everything.
  arm:          contype 2, conaffinity 1, group 1
  table/objects contype 1, conaffinity 3, group 0
  visual-only   contype 0, conaffinity 0, group 2 (fingers), group 3 (the occlusion injector's occluder)
"""
from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .. import robot as robot_mod
from ..scenes import CONTAINER_FLOOR_M, CONTAINER_WALL_M, GRASPABLE, Scene, SceneObject

ARM_GROUP, OBJECT_GROUP, VISUAL_GROUP, OCCLUDER_GROUP = 1, 0, 2, 3
TABLE_HALF_M = (0.7, 0.7, 0.02)   # table top is the plane z = 0 of the base frame


@dataclasses.dataclass(frozen=True)
class UrdfGeom:
    kind: str                 # "box" | "cylinder" | "sphere"
    size: tuple[float, ...]   # box: full extents; cylinder: (radius, length); sphere: (radius,)
    T_link_geom: np.ndarray   # 4x4


@dataclasses.dataclass(frozen=True)
class UrdfInertial:
    mass: float
    T_link_com: np.ndarray
    inertia: tuple[float, float, float, float, float, float]  # ixx iyy izz ixy ixz iyz


@dataclasses.dataclass(frozen=True)
class UrdfLink:
    name: str
    inertial: UrdfInertial | None
    collisions: tuple[UrdfGeom, ...]


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str
    T_parent_joint: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float


@dataclasses.dataclass(frozen=True)
class UrdfModel:
    name: str
    root: str
    links: dict[str, UrdfLink]
    joints: tuple[UrdfJoint, ...]

    def children(self, link: str) -> list[UrdfJoint]:
        return [j for j in self.joints if j.parent == link]


def parse_urdf(path: str | Path | None = None) -> UrdfModel:
    """The full link tree of a URDF (pathformer.robot only keeps the root -> tcp chain)."""
    path = Path(path) if path is not None else robot_mod.default_urdf_path()
    try:
        root_el = ET.fromstring(path.read_bytes())
    except (OSError, ET.ParseError) as e:
        raise ValueError(f"cannot read URDF {path}: {e}") from e
    links: dict[str, UrdfLink] = {}
    for l in root_el.findall("link"):
        inertial = None
        ie = l.find("inertial")
        if ie is not None and ie.find("mass") is not None:
            i = ie.find("inertia")
            vals = tuple(float(i.get(k, "0")) if i is not None else 0.0
                         for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
            inertial = UrdfInertial(float(ie.find("mass").get("value")), robot_mod.origin_transform(ie.find("origin")), vals)
        geoms = []
        for c in l.findall("collision"):
            shape = robot_mod.geometry_shape(c.find("geometry"))
            if shape is None:
                continue
            if shape[0] not in ("box", "cylinder", "sphere"):
                raise ValueError(f"URDF {path}: link {l.get('name')}: collision <{shape[0]}> is not supported "
                                 "(the twin takes box, cylinder, sphere)")
            geoms.append(UrdfGeom(shape[0], shape[1], robot_mod.origin_transform(c.find("origin"))))
        links[l.get("name")] = UrdfLink(l.get("name"), inertial, tuple(geoms))
    joints = []
    for j in root_el.findall("joint"):
        lim = j.find("limit")
        axis_el = j.find("axis")
        axis = robot_mod._vec(axis_el.get("xyz") if axis_el is not None else None, "1 0 0")
        joints.append(UrdfJoint(
            j.get("name"), j.get("type", "fixed"), j.find("parent").get("link"), j.find("child").get("link"),
            robot_mod.origin_transform(j.find("origin")), axis / np.linalg.norm(axis),
            float(lim.get("lower", "0")) if lim is not None else 0.0,
            float(lim.get("upper", "0")) if lim is not None else 0.0,
            float(lim.get("velocity", "0")) if lim is not None else 0.0))
    for j in joints:
        if j.kind not in ("revolute", "fixed"):
            raise ValueError(f"URDF {path}: joint {j.name} of type {j.kind} is not supported by the twin")
    children = {j.child for j in joints}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise ValueError(f"URDF {path}: expected one root link, found {roots}")
    return UrdfModel(root_el.get("name", "robot"), roots[0], links, tuple(joints))


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    import mujoco
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


def _pose_attrs(el: ET.Element, T: np.ndarray) -> None:
    el.set("pos", _fmt(T[:3, 3]))
    el.set("quat", _fmt(_quat_wxyz(T[:3, :3])))


def _add_urdf_geom(body: ET.Element, g: UrdfGeom, name: str) -> None:
    el = ET.SubElement(body, "geom", name=name, group=str(ARM_GROUP), contype="2", conaffinity="1",
                       rgba="0.85 0.85 0.9 1")
    _pose_attrs(el, g.T_link_geom)
    if g.kind == "box":
        el.set("type", "box")
        el.set("size", _fmt(np.asarray(g.size) / 2))
    elif g.kind == "cylinder":
        el.set("type", "cylinder")
        el.set("size", _fmt([g.size[0], g.size[1] / 2]))   # MuJoCo: radius, half-length along z
    else:
        el.set("type", "sphere")
        el.set("size", _fmt(g.size))


def object_body_name(index: int, obj: SceneObject) -> str:
    return f"obj{index}_{obj.label}"


def _add_object(world: ET.Element, index: int, obj: SceneObject, density: float, mocap: bool = False) -> None:
    name = object_body_name(index, obj)
    h = obj.height_m
    body = ET.SubElement(world, "body", name=name, pos=_fmt([obj.centre_m[0], obj.centre_m[1], h / 2]))
    if mocap:
        body.set("mocap", "true")      # moved kinematically by the twin (the drift injection)
    else:
        ET.SubElement(body, "freejoint", name=f"{name}_free")
    common = dict(group=str(OBJECT_GROUP), contype="1", conaffinity="3", density=repr(density),
                  rgba="0.3 0.6 0.9 1" if obj.label in GRASPABLE else "0.7 0.5 0.3 1")
    if obj.shape == "box":
        ET.SubElement(body, "geom", name=f"{name}_g0", type="box",
                      size=_fmt([obj.size_m[0] / 2, obj.size_m[1] / 2, h / 2]), **common)
    elif obj.shape == "cylinder":
        ET.SubElement(body, "geom", name=f"{name}_g0", type="cylinder", size=_fmt([obj.size_m[0], h / 2]), **common)
    elif obj.shape == "container":
        sx, sy = obj.size_m[0] / 2, obj.size_m[1] / 2
        w, f = CONTAINER_WALL_M / 2, CONTAINER_FLOOR_M / 2
        parts = [((0, 0, -h / 2 + f), (sx, sy, f)),
                 ((sx - w, 0, 0), (w, sy, h / 2)), ((-sx + w, 0, 0), (w, sy, h / 2)),
                 ((0, sy - w, 0), (sx - 2 * w, w, h / 2)), ((0, -sy + w, 0), (sx - 2 * w, w, h / 2))]
        for k, (pos, half) in enumerate(parts):
            ET.SubElement(body, "geom", name=f"{name}_g{k}", type="box", pos=_fmt(pos), size=_fmt(half), **common)
    else:
        raise ValueError(f"scene object {obj.label}: unknown shape {obj.shape}")


@dataclasses.dataclass(frozen=True)
class MjcfConfig:
    timestep_s: float = 0.002
    object_density_kg_m3: float = 400.0
    finger_length_m: float = 0.025     # visual fingers: from the gripper box down to the TCP
    occluder_size_m: tuple[float, float, float] = (0.08, 0.08, 0.01)  # half extents


def build_mjcf(scene: Scene | None = None, urdf: str | Path | None = None, cfg: MjcfConfig = MjcfConfig(),
               tip_link: str = "tcp", mocap_objects: tuple[int, ...] = ()) -> str:
    """MJCF XML text of robot + table + scene (+ a parked occluder mocap body). Scene objects are
    free bodies except those listed in mocap_objects (kinematic, moved by the twin)."""
    model = parse_urdf(urdf)
    if tip_link not in model.links:
        raise ValueError(f"URDF has no link '{tip_link}' for the TCP site")
    root = ET.Element("mujoco", model=f"{model.name}_twin")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="auto")
    ET.SubElement(root, "option", timestep=repr(cfg.timestep_s), gravity="0 0 -9.81", integrator="implicitfast")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "geom", name="table", type="box", pos=_fmt([0, 0, -TABLE_HALF_M[2]]),
                  size=_fmt(TABLE_HALF_M), group=str(OBJECT_GROUP), contype="1", conaffinity="3",
                  rgba="0.55 0.5 0.45 1", friction="0.8 0.005 0.0001")

    def add_link(parent_el: ET.Element, link_name: str, T_parent_link: np.ndarray, joint: UrdfJoint | None):
        body = ET.SubElement(parent_el, "body", name=link_name, gravcomp="1")
        _pose_attrs(body, T_parent_link)
        link = model.links[link_name]
        if link.inertial is not None and link.inertial.mass > 0:
            # MJCF takes either a frame or a full tensor: express the tensor in the link frame.
            ixx, iyy, izz, ixy, ixz, iyz = link.inertial.inertia
            I_com = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            R = link.inertial.T_link_com[:3, :3]
            I_link = R @ I_com @ R.T
            ET.SubElement(body, "inertial", mass=repr(link.inertial.mass), pos=_fmt(link.inertial.T_link_com[:3, 3]),
                          fullinertia=_fmt([I_link[0, 0], I_link[1, 1], I_link[2, 2],
                                            I_link[0, 1], I_link[0, 2], I_link[1, 2]]))
        if joint is not None and joint.kind == "revolute":
            ET.SubElement(body, "joint", name=joint.name, type="hinge", pos="0 0 0", axis=_fmt(joint.axis),
                          range=_fmt([joint.lower, joint.upper]), limited="true", damping="0", armature="0.01")
        for k, g in enumerate(link.collisions):
            _add_urdf_geom(body, g, f"{link_name}_c{k}")
        if link_name == tip_link:
            ET.SubElement(body, "site", name="tcp", pos="0 0 0", size="0.005", group=str(VISUAL_GROUP))
            # Two visual-only fingers ending at the TCP (not part of the URDF's collision model).
            for s in (-1, 1):
                ET.SubElement(body, "geom", name=f"finger_{'l' if s < 0 else 'r'}", type="box",
                              pos=_fmt([s * 0.02, 0, -cfg.finger_length_m / 2]),
                              size=_fmt([0.004, 0.01, cfg.finger_length_m / 2]), group=str(VISUAL_GROUP),
                              contype="0", conaffinity="0", mass="0", rgba="0.2 0.2 0.2 1")
        for j in model.children(link_name):
            add_link(body, j.child, j.T_parent_joint, j)

    add_link(world, model.root, np.eye(4), None)
    for i, obj in enumerate(scene.objects if scene is not None else ()):
        _add_object(world, i, obj, cfg.object_density_kg_m3, mocap=i in mocap_objects)
    occ = ET.SubElement(world, "body", name="occluder", mocap="true", pos="0 0 -5")
    ET.SubElement(occ, "geom", name="occluder_g", type="box", size=_fmt(cfg.occluder_size_m),
                  group=str(OCCLUDER_GROUP), contype="0", conaffinity="0", rgba="0.9 0.7 0.6 1")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def arm_joint_names(urdf: str | Path | None = None, tip: str = "tcp") -> list[str]:
    """Movable joints from the root to the TCP, in chain order (= joint_state_t order)."""
    return [j.name for j in robot_mod.load_chain(urdf, tip=tip).movable]
