"""The twin's world without any I/O: MuJoCo model from the URDF and a scene, a position-controlled
arm, a parallel gripper that grasps by attachment, the depth camera, ground-truth detections, the
monitor and the injected events. twin.py puts it on the LCM bus; tests drive it directly.

Arm: a stiff position-controlled industrial arm is modelled kinematically: every physics step the
joints move toward the commanded position_rad by at most velocity_limit * dt (URDF limits), and
the arm pushes objects with unlimited force (contacts are recorded by the monitor). The
velocity_rad_s feed-forward of a command is checked against the limits but not integrated.
Gripper: CLOSE grasps the closest graspable object whose top face is within grasp_tol_m of the
TCP, which is then carried rigidly (its pose relative to the TCP frozen); OPEN releases it where it
is and physics takes over (it drops). Objects are free bodies under gravity otherwise.
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from .. import robot as robot_mod
from ..scenes import GRASPABLE, Scene, SceneObject
from .depth_camera import CameraConfig, DepthCamera
from .mjcf import MjcfConfig, arm_joint_names, build_mjcf, object_body_name
from .monitor import Monitor, MonitorConfig

GRIPPER_HOLD, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2
INJECTIONS = ("slip", "occlusion", "drift")
DRIFTER_LABEL = "bottle"


@dataclasses.dataclass(frozen=True)
class InjectConfig:
    events: tuple[str, ...] = ()
    delay_s: float = 0.5            # after the trigger (the first accepted joint command)
    duration_s: float = 3.0         # occlusion: how long the occluder stays
    slip_m: float = 0.03            # slip: the grasped object shifts this far (horizontally) at grasp
    slip_drop_m: float = 0.01       # ... and this far down along the fingers
    drift_speed_m_s: float = 0.05
    drift_radius_m: tuple[float, float] = (0.25, 0.40)  # where the drifting obstacle starts
    occluder_fraction: float = 0.4  # occluder at this fraction of the camera -> target line

    def __post_init__(self):
        bad = [e for e in self.events if e not in INJECTIONS]
        if bad:
            raise ValueError(f"unknown injections {bad} (known: {list(INJECTIONS)})")


@dataclasses.dataclass(frozen=True)
class TwinConfig:
    timestep_s: float = 0.002
    grasp_tol_m: float = 0.02
    gripper_open_width_m: float = 0.08
    gripper_speed_m_s: float = 0.2
    detection_pos_sigma_m: float = 0.003
    detection_size_sigma_m: float = 0.002
    detection_min_confidence: float = 0.6
    noise: bool = True
    seed: int = 0
    camera: CameraConfig = CameraConfig()
    inject: InjectConfig = InjectConfig()
    monitor: MonitorConfig = MonitorConfig()


@dataclasses.dataclass(frozen=True)
class Detection:
    label: str
    position_m: np.ndarray   # bounding-box centre, base frame
    size_m: np.ndarray       # full extents along base x, y, z
    confidence: float


def _local_half_extents(obj: SceneObject) -> np.ndarray:
    h = obj.height_m / 2
    if obj.shape == "cylinder":
        return np.array([obj.size_m[0], obj.size_m[0], h])
    return np.array([obj.size_m[0] / 2, obj.size_m[1] / 2, h])


def _with_drifter(scene: Scene, rng: np.random.Generator, cfg: InjectConfig) -> Scene:
    """The scene plus a tall obstacle on a free spot of the annulus, to drift into the path later."""
    r_obj, h = 0.035, 0.25
    for _ in range(200):
        r = rng.uniform(*cfg.drift_radius_m)
        a = rng.uniform(-np.pi, np.pi)
        c = (r * np.cos(a), r * np.sin(a))
        if all(np.hypot(c[0] - o.centre_m[0], c[1] - o.centre_m[1]) > r_obj + o.footprint_radius_m + 0.03
               for o in scene.objects):
            return Scene(scene.density, scene.objects + (SceneObject(DRIFTER_LABEL, "cylinder", c, (r_obj, h)),))
    raise ValueError("no free spot for the drifting obstacle")


class TwinSim:
    def __init__(self, scene: Scene, cfg: TwinConfig = TwinConfig(), urdf=None):
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.drift_index = -1
        if "drift" in cfg.inject.events:
            scene = _with_drifter(scene, self.rng, cfg.inject)
            self.drift_index = len(scene.objects) - 1
        self.scene = scene
        self.mjcf = build_mjcf(scene, urdf, MjcfConfig(timestep_s=cfg.timestep_s),
                               mocap_objects=(self.drift_index,) if self.drift_index >= 0 else ())
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.chain = robot_mod.load_chain(urdf)
        self.joint_names = arm_joint_names(urdf)
        self.lower, self.upper, self.vmax = self.chain.lower, self.chain.upper, self.chain.velocity_limits
        jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._dadr = np.array([m.jnt_dofadr[j] for j in jids])
        self._tcp_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self._obj_body = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, object_body_name(i, o))
                          for i, o in enumerate(scene.objects)]
        # Free bodies have a joint; the drifting obstacle is a mocap body (no joint, -1).
        self._obj_qadr = [m.jnt_qposadr[m.body_jntadr[b]] if m.body_jntadr[b] >= 0 else -1 for b in self._obj_body]
        self._obj_dadr = [m.jnt_dofadr[m.body_jntadr[b]] if m.body_jntadr[b] >= 0 else -1 for b in self._obj_body]
        self._drift_mocap = m.body_mocapid[self._obj_body[self.drift_index]] if self.drift_index >= 0 else -1
        self._obj_geoms = [np.nonzero(m.geom_bodyid == b)[0] for b in self._obj_body]
        self._occluder_mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "occluder")]
        self.camera = DepthCamera(m, cfg.camera, seed=cfg.seed + 1)
        self.monitor = Monitor(m, self.joint_names, self.lower, self.upper, self.vmax, cfg.monitor)
        self.q = np.zeros(len(self.joint_names))
        self.qd = np.zeros_like(self.q)
        self.q_target = self.q.copy()
        self.gripper_closed = False
        self.gripper_width_m = cfg.gripper_open_width_m
        self.held = -1                      # scene object index, -1 = nothing
        self._T_tcp_obj = np.eye(4)
        self.estopped = False
        self.plan_waypoints_m: np.ndarray | None = None
        self._trigger_s: float | None = None
        self._drift_target: np.ndarray | None = None
        self._slipped = False
        self._occluding = False
        self.set_joint_positions(self.q)

    # ------------------------------------------------------------------ state
    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def held_label(self) -> str:
        return self.scene.objects[self.held].label if self.held >= 0 else ""

    def set_joint_positions(self, q) -> None:
        """Teleports the arm (initial pose); the target follows."""
        q = np.clip(np.asarray(q, float), self.lower, self.upper)
        self.q = q.copy()
        self.q_target = q.copy()
        self.qd[:] = 0
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dadr] = 0
        mujoco.mj_forward(self.model, self.data)

    def tcp_pose(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self._tcp_site].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self._tcp_site]
        return T

    def object_pose(self, i: int) -> np.ndarray:
        b = self._obj_body[i]
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[b].reshape(3, 3)
        T[:3, 3] = self.data.xpos[b]
        return T

    # ------------------------------------------------------------------ inputs
    def command(self, position_rad, velocity_rad_s=None, gripper: int = GRIPPER_HOLD, utime: int | None = None) -> None:
        """A joint command (finite values assumed: the LCM layer has validated them). Positions
        outside the URDF limits are clipped and counted by the monitor; ignored under an estop."""
        p = np.asarray(position_rad, float)
        v = np.zeros_like(p) if velocity_rad_s is None else np.asarray(velocity_rad_s, float)
        if p.shape != self.q.shape or v.shape != self.q.shape:
            raise ValueError(f"a command needs {self.q.size} joints")
        if self.estopped:
            self.monitor.reject("joint_command", "estop_engaged")
            return
        self.monitor.check_command(int(utime if utime is not None else self.time_s * 1e6), p, v, self.time_s)
        self.q_target = np.clip(p, self.lower, self.upper)
        if self._trigger_s is None:
            self._trigger_s = self.time_s
        if gripper == GRIPPER_CLOSE and not self.gripper_closed:
            self.close_gripper()
        elif gripper == GRIPPER_OPEN and self.gripper_closed:
            self.open_gripper()

    def set_estop(self, engage: bool, source: str = "") -> None:
        if engage and not self.estopped:
            self.q_target = self.q.copy()           # stop where it is
        if engage != self.estopped:
            self.monitor.event("estop_engaged" if engage else "estop_cleared", self.time_s, source=source)
        self.estopped = engage

    def set_plan(self, waypoints_m: np.ndarray) -> None:
        w = np.asarray(waypoints_m, float).reshape(-1, 3)
        if w.size:
            self.plan_waypoints_m = w

    # ------------------------------------------------------------------ gripper
    def _grasp_candidate(self) -> int:
        p = self.tcp_pose()[:3, 3]
        best, best_d = -1, np.inf
        for i, obj in enumerate(self.scene.objects):
            if obj.label not in GRASPABLE:
                continue
            T = self.object_pose(i)
            local = T[:3, :3].T @ (p - T[:3, 3])         # TCP in the object frame
            half = _local_half_extents(obj)
            if obj.shape == "cylinder":
                rxy = np.hypot(local[0], local[1])
                dxy = max(rxy - half[0], 0.0)
            else:
                dxy = float(np.hypot(*np.maximum(np.abs(local[:2]) - half[:2], 0.0)))
            d = float(np.hypot(dxy, local[2] - half[2]))  # distance to the top face
            if d <= self.cfg.grasp_tol_m and d < best_d:
                best, best_d = i, d
        return best

    def close_gripper(self) -> None:
        self.gripper_closed = True
        i = self._grasp_candidate()
        if i < 0:
            self.monitor.event("close_empty", self.time_s)
            return
        T_tcp = self.tcp_pose()
        T_obj = self.object_pose(i)
        self._T_tcp_obj = np.linalg.inv(T_tcp) @ T_obj
        info = {}
        if "slip" in self.cfg.inject.events and not self._slipped:
            a = self.rng.uniform(-np.pi, np.pi)
            shift = np.array([np.cos(a) * self.cfg.inject.slip_m, np.sin(a) * self.cfg.inject.slip_m,
                              -self.cfg.inject.slip_drop_m])
            self._T_tcp_obj[:3, 3] += T_tcp[:3, :3].T @ shift    # the shift is given in the base frame
            self._slipped = True
            info["slip_m"] = shift.round(4).tolist()
            self.monitor.event("inject_slip", self.time_s, object=self.scene.objects[i].label, shift_m=info["slip_m"])
        self.held = i
        for g in self._obj_geoms[i]:
            self.model.geom_contype[g] = 4       # no contacts with the arm while held, still with objects
        self.monitor.event("grasp", self.time_s, object=self.scene.objects[i].label, index=i, **info)

    def open_gripper(self) -> None:
        self.gripper_closed = False
        if self.held < 0:
            return
        i = self.held
        for g in self._obj_geoms[i]:
            self.model.geom_contype[g] = 1
        self.data.qvel[self._obj_dadr[i]:self._obj_dadr[i] + 6] = 0
        self.held = -1
        self.monitor.event("release", self.time_s, object=self.scene.objects[i].label,
                           position_m=self.object_pose(i)[:3, 3].round(4).tolist())

    def _set_free_pose(self, i: int, T: np.ndarray) -> None:
        """Pose of free object i, at rest (the kinematically carried object)."""
        a = self._obj_qadr[i]
        self.data.qpos[a:a + 3] = T[:3, 3]
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(T[:3, :3]).ravel())
        self.data.qpos[a + 3:a + 7] = q
        d = self._obj_dadr[i]
        self.data.qvel[d:d + 6] = 0

    # ------------------------------------------------------------------ injections
    def _injection_active(self) -> bool:
        return self._trigger_s is not None and self.time_s >= self._trigger_s + self.cfg.inject.delay_s

    def _update_injections(self) -> None:
        ev = self.cfg.inject.events
        if "occlusion" in ev:
            active = self._injection_active() and \
                self.time_s < self._trigger_s + self.cfg.inject.delay_s + self.cfg.inject.duration_s
            if active and not self._occluding:
                target = self._occlusion_target()
                cam = self.camera.T_base_camera[:3, 3]
                self.data.mocap_pos[self._occluder_mocap] = cam + self.cfg.inject.occluder_fraction * (target - cam)
                self.monitor.event("inject_occlusion_start", self.time_s, target_m=target.round(3).tolist())
            elif not active and self._occluding:
                self.data.mocap_pos[self._occluder_mocap] = (0.0, 0.0, -5.0)
                self.monitor.event("inject_occlusion_end", self.time_s)
            self._occluding = active
        if "drift" in ev and self._injection_active():
            if self._drift_target is None:
                self._drift_target = self._path_midpoint()
                self.monitor.event("inject_drift_start", self.time_s, target_m=self._drift_target.round(3).tolist())
            # A mocap body: kinematic, pushes the objects in its way, ignores the table.
            pos = self.data.mocap_pos[self._drift_mocap]
            delta = self._drift_target[:2] - pos[:2]
            dist = float(np.linalg.norm(delta))
            step = self.cfg.inject.drift_speed_m_s * self.cfg.timestep_s
            if dist > 1e-9:
                pos[:2] += delta * min(1.0, step / dist)

    def _occlusion_target(self) -> np.ndarray:
        for i, o in enumerate(self.scene.objects):
            if o.label in GRASPABLE:
                return self.object_pose(i)[:3, 3]
        return np.array([0.25, 0.0, 0.0])

    def _path_midpoint(self) -> np.ndarray:
        if self.plan_waypoints_m is not None and len(self.plan_waypoints_m):
            p = self.plan_waypoints_m[len(self.plan_waypoints_m) // 2].copy()
        else:
            p = 0.5 * (self.tcp_pose()[:3, 3] + self._occlusion_target())
        p[2] = 0.0
        return p

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> None:
        dt = self.cfg.timestep_s
        for _ in range(int(n)):
            err = self.q_target - self.q
            lim = self.vmax * dt
            dq = np.clip(err, -lim, lim)
            if np.any(np.abs(err) > lim):
                self.monitor.saturated_steps += 1
            self.q = self.q + dq
            self.qd = dq / dt
            self.data.qpos[self._qadr] = self.q
            self.data.qvel[self._dadr] = self.qd
            target_w = self.gripper_open_width_m_target()
            self.gripper_width_m += np.clip(target_w - self.gripper_width_m, -self.cfg.gripper_speed_m_s * dt,
                                            self.cfg.gripper_speed_m_s * dt)
            if self.held >= 0 or self.cfg.inject.events:
                mujoco.mj_kinematics(self.model, self.data)
            T_held = None
            if self.held >= 0:
                T_held = self.tcp_pose() @ self._T_tcp_obj
                self._set_free_pose(self.held, T_held)
            self._update_injections()
            mujoco.mj_step(self.model, self.data)
            # Undo the integrator's effect on the kinematic parts (the arm is gravity-compensated but
            # feels contacts; the carried object feels gravity).
            self.data.qpos[self._qadr] = self.q
            if T_held is not None:
                self._set_free_pose(self.held, T_held)
            self.monitor.check_contacts(self.data, self.time_s, self._obj_body[self.held] if self.held >= 0 else -1)
        mujoco.mj_kinematics(self.model, self.data)

    def gripper_open_width_m_target(self) -> float:
        if not self.gripper_closed:
            return self.cfg.gripper_open_width_m
        if self.held >= 0:
            half = _local_half_extents(self.scene.objects[self.held])
            return float(min(2 * min(half[0], half[1]), self.cfg.gripper_open_width_m))
        return 0.0

    def settle(self, seconds: float = 0.3) -> None:
        """Lets objects come to rest (call before a run; the arm holds still)."""
        self.step(int(round(seconds / self.cfg.timestep_s)))

    # ------------------------------------------------------------------ sensors
    def render_depth(self) -> np.ndarray:
        """[H, W] float32 metres (0 = no return), with noise and dropouts unless cfg.noise is off."""
        z = self.camera.render(self.data)
        return self.camera.add_noise(z) if self.cfg.noise else z

    def detections(self) -> list[Detection]:
        """Ground-truth axis-aligned boxes of the objects the camera can see (line of sight to the
        top centre not blocked by another body), with noise."""
        out = []
        geom_body = self.model.geom_bodyid
        for i, obj in enumerate(self.scene.objects):
            T = self.object_pose(i)
            half = _local_half_extents(obj)
            extent = np.abs(T[:3, :3]) @ half                # AABB half extents of the rotated box
            centre = T[:3, 3].copy()
            top = centre + np.array([0.0, 0.0, extent[2] + 1e-3])
            g, frac = self.camera.first_hit(self.data, top)
            if g >= 0 and frac < 0.98 and geom_body[g] != self._obj_body[i]:
                continue                                     # occluded
            size = 2 * extent
            conf = 0.95
            if self.cfg.noise:
                centre = centre + self.rng.normal(0, self.cfg.detection_pos_sigma_m, 3)
                size = np.maximum(size + self.rng.normal(0, self.cfg.detection_size_sigma_m, 3), 0.0)
                conf = float(np.clip(self.rng.normal(0.9, 0.04), self.cfg.detection_min_confidence, 1.0))
            out.append(Detection(obj.label, centre, size, conf))
        return out
