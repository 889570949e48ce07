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
from .color_camera import ColorCamera, apply_colors, draw_colors
from .depth_camera import CameraConfig, DepthCamera
from .mjcf import MjcfConfig, arm_joint_names, build_mjcf, object_body_name
from .monitor import Monitor, MonitorConfig

GRIPPER_HOLD, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2
INJECTIONS = ("slip", "occlusion", "drift", "nudge", "miss", "drop")
TRIGGERS = ("command", "plan", "grasp")
DRIFTER_LABEL = "bottle"
PARKED_M = (1.0, 1.0, -5.0)        # where the drifter waits, far below the table (unseen, no contacts)


@dataclasses.dataclass(frozen=True)
class InjectConfig:
    """Injected events. Every timed event happens once, delay_s after the trigger:
    "command" the first accepted joint command, "plan" the first plan_t, "grasp" the gripper
    closing on an object. slip happens at the first grasp whatever the trigger; miss at the first
    close: the fingers close beside the object, which stays where it stands (a grasp that did not
    hold, as a real gripper gives it: nothing held, no signal); drop: the held object falls out of
    the still closed gripper delay_s after the trigger (use trigger "grasp": mid-carry)."""
    events: tuple[str, ...] = ()
    trigger: str = "command"
    delay_s: float = 0.5
    duration_s: float = 3.0         # occlusion: how long the occluder stays
    slip_m: float = 0.03            # slip: the grasped object shifts this far (horizontally) at grasp
    slip_drop_m: float = 0.01       # ... and this far down along the fingers
    # drift: a tall obstacle appears drift_approach_m beside the remaining plan path (on the side
    # away from the robot base, so it never sweeps through the arm) and slides onto the path at
    # drift_speed_m_s; the point is the middle of the path still ahead of the TCP, kept at least
    # drift_clearance_m from the TCP and from the path's end (the goal stays reachable); skipped
    # (and recorded) when no point of the path ahead is that far from both.
    drift_speed_m_s: float = 0.3
    drift_approach_m: float = 0.12
    drift_clearance_m: float = 0.10
    # nudge: the pick target (the graspable object under the plan's grasp cell) is pushed nudge_m
    # horizontally, in the direction that keeps it clear of other objects and of the TCP; skipped
    # (and recorded) if the gripper holds something or is closed by then.
    nudge_m: float = 0.04
    occluder_fraction: float = 0.4  # occluder at this fraction of the camera -> target line

    def __post_init__(self):
        bad = [e for e in self.events if e not in INJECTIONS]
        if bad:
            raise ValueError(f"unknown injections {bad} (known: {list(INJECTIONS)})")
        if self.trigger not in TRIGGERS:
            raise ValueError(f"unknown injection trigger {self.trigger!r} (known: {list(TRIGGERS)})")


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
    color: bool = True            # render the aligned colour image (needs GL: MUJOCO_GL=egl)
    camera: CameraConfig = CameraConfig()
    inject: InjectConfig = InjectConfig()
    monitor: MonitorConfig = MonitorConfig()


@dataclasses.dataclass(frozen=True)
class Detection:
    label: str
    position_m: np.ndarray   # bounding-box centre, base frame
    size_m: np.ndarray       # full extents along base x, y, z
    confidence: float
    colour: str = ""         # the palette colour the twin painted it (objects.json "colors")


def _local_half_extents(obj: SceneObject) -> np.ndarray:
    h = obj.height_m / 2
    if obj.shape == "cylinder":
        return np.array([obj.size_m[0], obj.size_m[0], h])
    return np.array([obj.size_m[0] / 2, obj.size_m[1] / 2, h])


def _with_drifter(scene: Scene) -> Scene:
    """The scene plus the tall obstacle of the drift injection (parked out of sight until it is
    triggered; the MJCF spot is irrelevant)."""
    return Scene(scene.density, scene.objects + (SceneObject(DRIFTER_LABEL, "cylinder", PARKED_M[:2], (0.035, 0.25)),))


class TwinSim:
    def __init__(self, scene: Scene, cfg: TwinConfig = TwinConfig(), urdf=None):
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)            # injections (physics thread)
        self._det_rng = np.random.default_rng(cfg.seed + 2)   # detection noise (sensor thread)
        self.drift_index = -1
        if "drift" in cfg.inject.events:
            scene = _with_drifter(scene)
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
        if self._drift_mocap >= 0:
            # Standing on the table at the MJCF spot gives the height of the body frame.
            self._drift_z = float(self.data.mocap_pos[self._drift_mocap][2])
            self.data.mocap_pos[self._drift_mocap] = PARKED_M
        self._obj_geoms = [np.nonzero(m.geom_bodyid == b)[0] for b in self._obj_body]
        self._occluder_mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "occluder")]
        self.camera = DepthCamera(m, cfg.camera, seed=cfg.seed + 1)
        # Appearance: a colour per object from its label's palette, drawn from the seed.
        self.object_colors = draw_colors(scene, cfg.seed)
        apply_colors(m, self._obj_geoms, self.object_colors)
        self._color_camera: ColorCamera | None = None  # made by the first render_color (its GL thread)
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
        self.plan_grasp_m: np.ndarray | None = None   # xy of the latest plan's grasp cell
        self._trigger_s: float | None = None
        self._drift_target: np.ndarray | None = None
        self._drift_done = False
        self._nudged = False
        self._slipped = False
        self._missed = False
        self._dropped = False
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

    def object_pose(self, i: int, data: mujoco.MjData | None = None) -> np.ndarray:
        d = self.data if data is None else data
        b = self._obj_body[i]
        T = np.eye(4)
        T[:3, :3] = d.xmat[b].reshape(3, 3)
        T[:3, 3] = d.xpos[b]
        return T

    def object_positions(self) -> list[dict]:
        """Where every scene object is now (for the monitor summary: did the task put it there)."""
        return [{"label": o.label, "position_m": self.object_pose(i)[:3, 3].round(4).tolist()}
                for i, o in enumerate(self.scene.objects) if i != self.drift_index or self._drift_target is not None]

    def snapshot(self, out: mujoco.MjData | None = None) -> mujoco.MjData:
        """A copy of the world's pose state (positions of the arm, the objects and the mocap bodies)
        with its kinematics computed, for the sensors to render from while physics goes on in
        another thread. Cheap (copies a few hundred numbers); call it under the caller's lock. The
        model is shared: the sensors only read its constant geometry."""
        d = mujoco.MjData(self.model) if out is None else out
        d.qpos[:] = self.data.qpos
        d.mocap_pos[:] = self.data.mocap_pos
        d.mocap_quat[:] = self.data.mocap_quat
        d.time = self.data.time
        mujoco.mj_kinematics(self.model, d)
        return d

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
        self._trigger("command")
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

    def set_plan(self, waypoints_m: np.ndarray, cells=None, phases=None, resolution_m: float = 0.02) -> None:
        """The daemon's latest plan: TCP waypoints (m) and, when given, its lattice cells with their
        phase names (the last "descend" cell is the grasp cell: the nudge's target)."""
        w = np.asarray(waypoints_m, float).reshape(-1, 3)
        if not w.size:
            return
        self.plan_waypoints_m = w
        if cells is not None and phases is not None:
            grasp = [c for c, ph in zip(cells, phases) if ph == "descend"]
            self.plan_grasp_m = np.asarray(grasp[-1][:2], float) * resolution_m if grasp else None
        self._trigger("plan")

    def _trigger(self, what: str) -> None:
        if self._trigger_s is None and what == self.cfg.inject.trigger:
            self._trigger_s = self.time_s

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
        if "miss" in self.cfg.inject.events and not self._missed:
            self._missed = True
            self.monitor.event("inject_miss", self.time_s, object=self.scene.objects[i].label)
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
        self._trigger("grasp")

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
        if "drift" in ev and self._injection_active() and not self._drift_done:
            if self._drift_target is None:
                self._start_drift()
        if "drift" in ev and self._drift_target is not None and not self._drift_done:
            # A mocap body: kinematic, pushes the objects in its way, ignores the table.
            pos = self.data.mocap_pos[self._drift_mocap]
            delta = self._drift_target[:2] - pos[:2]
            dist = float(np.linalg.norm(delta))
            step = self.cfg.inject.drift_speed_m_s * self.cfg.timestep_s
            if dist <= step:
                pos[:2] = self._drift_target[:2]
                self._drift_done = True          # it stays there
                self.monitor.event("inject_drift_end", self.time_s, position_m=pos.round(4).tolist())
            else:
                pos[:2] += delta * (step / dist)
        if "nudge" in ev and self._injection_active() and not self._nudged:
            self._nudge()
        if "drop" in ev and self._injection_active() and not self._dropped and self.held >= 0:
            # The fingers stay closed; the object falls from where it is (physics takes it back).
            self._dropped = True
            i = self.held
            for g in self._obj_geoms[i]:
                self.model.geom_contype[g] = 1
            self.data.qvel[self._obj_dadr[i]:self._obj_dadr[i] + 6] = 0
            self.held = -1
            self.monitor.event("inject_drop", self.time_s, object=self.scene.objects[i].label,
                               position_m=self.object_pose(i)[:3, 3].round(4).tolist())

    def _occlusion_target(self) -> np.ndarray:
        for i, o in enumerate(self.scene.objects):
            if o.label in GRASPABLE:
                return self.object_pose(i)[:3, 3]
        return np.array([0.25, 0.0, 0.0])

    def _remaining_path_xy(self) -> np.ndarray:
        """xy of the plan's TCP waypoints from the one nearest the TCP on (the path still ahead),
        or the straight line TCP -> first graspable object without a plan."""
        tcp = self.tcp_pose()[:3, 3]
        if self.plan_waypoints_m is None or not len(self.plan_waypoints_m):
            return np.stack([tcp[:2], self._occlusion_target()[:2]])
        w = self.plan_waypoints_m
        k = int(np.argmin(np.linalg.norm(w - tcp, axis=1)))
        return np.vstack([tcp[:2], w[k:, :2]])

    def _free_xy(self, xy: np.ndarray, radius_m: float, skip: int = -1) -> bool:
        """No scene object (but `skip` and the drifter) within radius_m + its footprint of xy."""
        for i, o in enumerate(self.scene.objects):
            if i in (skip, self.drift_index):
                continue
            if np.linalg.norm(self.object_pose(i)[:2, 3] - xy) < radius_m + o.footprint_radius_m:
                return False
        return True

    def _start_drift(self) -> None:
        """Picks the point of the remaining path to block and makes the obstacle appear beside it."""
        cfg = self.cfg.inject
        path = self._remaining_path_xy()
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        L = float(s[-1])
        if L > 0.0:   # every 1 cm along the path, not only its vertices (a plan may have few)
            s_dense = np.union1d(np.linspace(0.0, L, max(2, int(np.ceil(L / 0.01)) + 1)), s)
            path = np.stack([np.interp(s_dense, s, path[:, 0]), np.interp(s_dense, s, path[:, 1])], axis=1)
            s = s_dense
        tcp_xy, end_xy = path[0], path[-1]
        r_obj = self.scene.objects[self.drift_index].footprint_radius_m
        # Middle of the remaining path, moved along it until it is clear of the TCP, of the goal (a
        # blocked goal would make the task unsolvable, not re-plannable) and of the other objects
        # (it would shove them).
        order = np.argsort(np.abs(s - L / 2))
        clear = [int(j) for j in order
                 if np.linalg.norm(path[j] - tcp_xy) >= cfg.drift_clearance_m
                 and np.linalg.norm(path[j] - end_xy) >= cfg.drift_clearance_m]
        if not clear:
            # No point of the path ahead is drift_clearance_m from both the TCP and the goal (a
            # short carry, or the arm nearly there): an obstacle put there would be driven onto the
            # arm itself, which no planner can avoid. No drift, and the monitor says why.
            self._drift_done = True
            self.monitor.event("inject_drift_skipped", self.time_s, remaining_path_m=round(L, 3),
                               reason="no point of the remaining path is clear of the TCP and the goal")
            return
        k = next((j for j in clear if self._free_xy(path[j], r_obj + 0.01)), clear[0])
        target = path[k].copy()
        d = path[min(k + 1, len(path) - 1)] - path[max(k - 1, 0)]
        d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else np.array([1.0, 0.0])
        normal = np.array([-d[1], d[0]])
        if np.dot(normal, target) < 0:               # the side away from the base
            normal = -normal
        start = target + cfg.drift_approach_m * normal
        if not self._free_xy(start, r_obj + 0.01):
            start = target + cfg.drift_approach_m * normal * 1.5   # further out rather than toward the arm
        self._drift_target = np.array([target[0], target[1], self._drift_z])
        self.data.mocap_pos[self._drift_mocap] = (start[0], start[1], self._drift_z)
        self.monitor.event("inject_drift_start", self.time_s, start_m=np.round(start, 3).tolist(),
                           target_m=self._drift_target.round(3).tolist(), remaining_path_m=round(L, 3))

    def _nudge(self) -> None:
        cfg = self.cfg.inject
        self._nudged = True
        if self.held >= 0 or self.gripper_closed:
            self.monitor.event("inject_nudge_skipped", self.time_s, reason="gripper closed")
            return
        ref = self.plan_grasp_m if self.plan_grasp_m is not None else self.tcp_pose()[:2, 3]
        cands = [(float(np.linalg.norm(self.object_pose(i)[:2, 3] - ref)), i)
                 for i, o in enumerate(self.scene.objects) if o.label in GRASPABLE and i != self.drift_index]
        if not cands or min(cands)[0] > 0.06:
            self.monitor.event("inject_nudge_skipped", self.time_s, reason="no graspable object under the grasp cell")
            return
        i = min(cands)[1]
        obj = self.scene.objects[i]
        T = self.object_pose(i)
        here = T[:2, 3].copy()
        tcp = self.tcp_pose()[:2, 3]
        # 16 directions; keep the object on the reachable annulus and clear of the other objects,
        # and prefer the one farthest from the TCP (the gripper is coming down toward `here`).
        best, best_score = None, -np.inf
        for a in np.linspace(-np.pi, np.pi, 16, endpoint=False):
            xy = here + cfg.nudge_m * np.array([np.cos(a), np.sin(a)])
            if not 0.16 <= np.linalg.norm(xy) <= 0.38 or not self._free_xy(xy, obj.footprint_radius_m + 0.02, skip=i):
                continue
            score = float(np.linalg.norm(xy - tcp))
            if score > best_score:
                best, best_score = xy, score
        if best is None:
            self.monitor.event("inject_nudge_skipped", self.time_s, reason="no free spot", object=obj.label)
            return
        T[:2, 3] = best
        self._set_free_pose(i, T)
        mujoco.mj_kinematics(self.model, self.data)
        self.monitor.event("inject_nudge", self.time_s, object=obj.label, from_m=np.round(here, 4).tolist(),
                           to_m=np.round(best, 4).tolist())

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
            if T_held is not None and self.held >= 0:   # (a drop injection may have let it go)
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
    def render_depth(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """[H, W] float32 metres (0 = no return), with noise and dropouts unless cfg.noise is off.
        data: a snapshot() to render from (another thread may step the live data meanwhile)."""
        z = self.camera.render(self.data if data is None else data)
        return self.camera.add_noise(z) if self.cfg.noise else z

    def close_renderers(self) -> None:
        """Frees the colour camera's GL context (call from the thread that rendered)."""
        if self._color_camera is not None:
            self._color_camera.close()
            self._color_camera = None

    def render_color(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """[H, W, 3] uint8 RGB aligned with render_depth (same size, intrinsics and pose).
        The GL context belongs to the thread of the first call: render from one thread only."""
        if self._color_camera is None:
            self._color_camera = ColorCamera(self.model, self.cfg.camera, self.camera.fy)
        return self._color_camera.render(self.data if data is None else data)

    def detections(self, data: mujoco.MjData | None = None) -> list[Detection]:
        """Ground-truth axis-aligned boxes of every scene object, with noise, and the colour it
        wears: what the twin knows, the oracle that perception is measured against. Nothing is
        left out for being hidden (a partly or wholly hidden object is still where it is; the
        daemon's own perception keeps such a track at its last pose), only the drift event's
        obstacle while it is still parked under the table. data: as for render_depth."""
        d = self.data if data is None else data
        out = []
        for i, obj in enumerate(self.scene.objects):
            if i == self.drift_index and self._drift_target is None:
                continue                                     # still parked
            T = self.object_pose(i, d)
            half = _local_half_extents(obj)
            extent = np.abs(T[:3, :3]) @ half                # AABB half extents of the rotated box
            centre = T[:3, 3].copy()
            size = 2 * extent
            conf = 0.95
            if self.cfg.noise:
                centre = centre + self._det_rng.normal(0, self.cfg.detection_pos_sigma_m, 3)
                size = np.maximum(size + self._det_rng.normal(0, self.cfg.detection_size_sigma_m, 3), 0.0)
                conf = float(np.clip(self._det_rng.normal(0.9, 0.04), self.cfg.detection_min_confidence, 1.0))
            colour = self.object_colors[i] if i < len(self.object_colors) else ""
            out.append(Detection(obj.label, centre, size, conf, colour))
        return out
