"""Safety monitor of the twin: what the arm did wrong, summarised as JSON on exit.

Collisions are MuJoCo contacts between an arm geom and a scene geom (table or object) other than
the object held in the gripper; one event per contact onset of a (arm geom, other geom) pair, with
the deepest penetration seen while it lasted. Every clearance_every_steps physics steps the monitor
also measures the signed distance (mj_geomDistance; the physics model is untouched) of every arm
geom to every scene geom whose bounding spheres come within clearance_watch_m: the summary gives the
closest approach of each (arm link, scene body) pair that came that near, i.e. how close a run came
to a collision, not only whether it had one. Contacts of the held object with other objects are
recorded separately (carried_object_contacts). Joint-limit and velocity violations are judged on
the commands: a position outside the URDF limits (the twin clips it), a feed-forward velocity above
the URDF limit, or consecutive commands implying a speed above the limit (|dq| / d(utime)).
Rejected messages (undecodable, NaN, wrong enum, stale seq) are counted per channel and reason.
"""
from __future__ import annotations

import collections
import dataclasses
import json
import os
from pathlib import Path

import mujoco
import numpy as np

from .mjcf import ARM_GROUP

MAX_EVENTS = 200   # events listed in the summary (counts are always complete)


@dataclasses.dataclass(frozen=True)
class MonitorConfig:
    velocity_tolerance: float = 0.05       # implied speed may exceed the limit by 5 % (timing jitter)
    min_command_dt_s: float = 1e-3         # shorter utime gaps are not used for implied speeds
    limit_tolerance_rad: float = 1e-6
    clearance_watch_m: float = 0.03        # closest approaches nearer than this are reported
    clearance_every_steps: int = 10        # 50 Hz at the 2 ms physics step


class Monitor:
    def __init__(self, model: mujoco.MjModel, joint_names, lower, upper, velocity_limits,
                 cfg: MonitorConfig = MonitorConfig()):
        self.model = model
        self.cfg = cfg
        self.joint_names = list(joint_names)
        self.lower = np.asarray(lower, float)
        self.upper = np.asarray(upper, float)
        self.vmax = np.asarray(velocity_limits, float)
        self.is_arm_geom = model.geom_group == ARM_GROUP
        self.is_scene_geom = (model.geom_contype & 1).astype(bool) & ~self.is_arm_geom
        self.watch_m = cfg.clearance_watch_m
        self._arm_geoms = np.nonzero(self.is_arm_geom)[0]
        self._scene_geoms = np.nonzero(self.is_scene_geom)[0]
        self.is_table_geom = np.zeros(model.ngeom, dtype=bool)
        table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
        if table >= 0:
            self.is_table_geom[table] = True
        self._table = table
        self.geom_names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
                           for g in range(model.ngeom)]
        self.body_names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
                           for b in range(model.nbody)]
        self._active: dict[tuple[int, int], dict] = {}
        self._carried_active: set[tuple[int, int]] = set()
        self.collisions: list[dict] = []
        self.n_collisions = 0
        self.collision_pairs: collections.Counter = collections.Counter()
        self.max_penetration_m = 0.0
        self.clearance_m: dict[str, float] = {}   # "arm link|scene body" -> closest approach seen
        self._clearance_t: dict[str, float] = {}  # when that closest approach happened, s
        self.carried_contacts = 0
        self.carried_pairs: collections.Counter = collections.Counter()
        self.limit_violations = np.zeros(len(self.joint_names), dtype=int)
        self.velocity_violations = np.zeros(len(self.joint_names), dtype=int)
        self.implied_velocity_violations = np.zeros(len(self.joint_names), dtype=int)
        self.max_implied_speed_ratio = 0.0
        self.violation_events: list[dict] = []
        self.rejected: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
        self.n_commands = 0
        self.saturated_steps = 0
        self.steps = 0
        self.events: list[dict] = []      # grasps, releases, injections, estops
        self._last_cmd: tuple[int, np.ndarray] | None = None

    # ---- per physics step
    def check_contacts(self, data: mujoco.MjData, time_s: float, held_body: int) -> None:
        self.steps += 1
        if self.cfg.clearance_every_steps > 0 and self.steps % self.cfg.clearance_every_steps == 0:
            self._check_clearance(data, time_s, held_body)
        now: dict[tuple[int, int], float] = {}
        carried_now: set[tuple[int, int]] = set()
        body = self.model.geom_bodyid
        n = data.ncon
        if n:
            geom = data.contact.geom[:n]
            dist = data.contact.dist[:n]
            arm = self.is_arm_geom[geom]                 # [n, 2]
            swap = arm[:, 1] & ~arm[:, 0]
            g1 = np.where(swap, geom[:, 1], geom[:, 0])  # the arm side first
            g2 = np.where(swap, geom[:, 0], geom[:, 1])
            hit = self.is_arm_geom[g1] & self.is_scene_geom[g2]
            if held_body >= 0:
                hit &= body[g2] != held_body
                b1, b2 = body[geom[:, 0]] == held_body, body[geom[:, 1]] == held_body
                other = np.where(b1, geom[:, 1], geom[:, 0])
                carried = (b1 != b2) & self.is_scene_geom[other] & ~self.is_table_geom[other]
                for a, b in np.sort(geom[carried], axis=1):
                    carried_now.add((int(a), int(b)))
            for k in np.nonzero(hit)[0]:
                pair = (int(g1[k]), int(g2[k]))
                now[pair] = min(now.get(pair, 0.0), float(dist[k]))
        for pair, dist in now.items():
            pen = max(0.0, -dist)
            self.max_penetration_m = max(self.max_penetration_m, pen)
            if pair in self._active:
                self._active[pair]["max_penetration_m"] = max(self._active[pair]["max_penetration_m"], pen)
                continue
            arm, other = pair
            ev = {"t_s": round(time_s, 4), "arm_geom": self.geom_names[arm], "arm_link": self.body_names[body[arm]],
                  "other_geom": self.geom_names[other], "other_body": self.body_names[body[other]],
                  "max_penetration_m": pen}
            self._active[pair] = ev
            self.n_collisions += 1
            self.collision_pairs[f"{self.body_names[body[arm]]}|{self.body_names[body[other]]}"] += 1
            if len(self.collisions) < MAX_EVENTS:
                self.collisions.append(ev)
        for pair in list(self._active):
            if pair not in now:
                del self._active[pair]
        for pair in carried_now - self._carried_active:
            self.carried_contacts += 1
            a, b = pair
            self.carried_pairs[f"{self.body_names[body[a]]}|{self.body_names[body[b]]}"] += 1
        self._carried_active = carried_now

    def _check_clearance(self, data: mujoco.MjData, time_s: float, held_body: int) -> None:
        body = self.model.geom_bodyid
        scene = self._scene_geoms[body[self._scene_geoms] != held_body] if held_body >= 0 else self._scene_geoms
        if self._table >= 0:
            scene = scene[scene != self._table]     # a half-space slab: its bounding sphere is useless
        rb = self.model.geom_rbound
        for a in self._arm_geoms:
            gap = np.linalg.norm(data.geom_xpos[scene] - data.geom_xpos[a], axis=1) - rb[scene] - rb[a]
            for o in scene[gap < self.watch_m]:
                self._note_clearance(int(a), int(o), mujoco.mj_geomDistance(self.model, data, int(a), int(o),
                                                                            self.watch_m, None), time_s)
            if self._table >= 0 and self.model.body_weldid[body[a]] != 0:
                # (the base, welded to the world, stands on the table); the table top is z = 0
                z = data.geom_xpos[a][2] - rb[a]
                if z < self.watch_m:
                    self._note_clearance(int(a), self._table, mujoco.mj_geomDistance(
                        self.model, data, int(a), self._table, self.watch_m, None), time_s)

    def _note_clearance(self, arm: int, other: int, dist_m: float, time_s: float) -> None:
        if dist_m >= self.watch_m:
            return
        body = self.model.geom_bodyid
        key = f"{self.body_names[body[arm]]}|{self.body_names[body[other]]}"
        if dist_m < self.clearance_m.get(key, np.inf):
            self.clearance_m[key] = dist_m
            self._clearance_t[key] = time_s

    # ---- per accepted command
    def check_command(self, utime: int, position_rad: np.ndarray, velocity_rad_s: np.ndarray, time_s: float) -> None:
        self.n_commands += 1
        tol = self.cfg.limit_tolerance_rad
        bad_pos = (position_rad < self.lower - tol) | (position_rad > self.upper + tol)
        bad_vel = np.abs(velocity_rad_s) > self.vmax * (1 + 1e-9)
        self.limit_violations += bad_pos
        self.velocity_violations += bad_vel
        if self._last_cmd is not None:
            dt = (utime - self._last_cmd[0]) * 1e-6
            if dt >= self.cfg.min_command_dt_s:
                ratio = np.abs(position_rad - self._last_cmd[1]) / dt / self.vmax
                self.max_implied_speed_ratio = max(self.max_implied_speed_ratio, float(ratio.max()))
                bad_implied = ratio > 1.0 + self.cfg.velocity_tolerance
                self.implied_velocity_violations += bad_implied
            else:
                bad_implied = np.zeros_like(bad_pos)
        else:
            bad_implied = np.zeros_like(bad_pos)
        self._last_cmd = (utime, position_rad.copy())
        if (bad_pos.any() or bad_vel.any() or bad_implied.any()) and len(self.violation_events) < MAX_EVENTS:
            self.violation_events.append({
                "t_s": round(time_s, 4),
                "position_outside_limits": [self.joint_names[j] for j in np.nonzero(bad_pos)[0]],
                "velocity_over_limit": [self.joint_names[j] for j in np.nonzero(bad_vel)[0]],
                "implied_velocity_over_limit": [self.joint_names[j] for j in np.nonzero(bad_implied)[0]]})

    def reject(self, channel: str, reason: str) -> None:
        self.rejected[channel][reason] += 1

    def event(self, kind: str, time_s: float, **info) -> None:
        if len(self.events) < MAX_EVENTS:
            self.events.append({"t_s": round(time_s, 4), "event": kind, **info})

    # ---- output
    def summary(self, **extra) -> dict:
        per_joint = lambda a: {n: int(v) for n, v in zip(self.joint_names, a)}
        return {
            "steps": self.steps,
            "commands_accepted": self.n_commands,
            "collisions": {"count": self.n_collisions, "max_penetration_m": self.max_penetration_m,
                           "pairs": dict(self.collision_pairs), "events": self.collisions},
            "clearance": {"watch_m": self.watch_m,
                          "min_m": min(self.clearance_m.values()) if self.clearance_m else None,
                          "pairs": {k: {"min_m": round(v, 5), "t_s": round(self._clearance_t[k], 4)}
                                    for k, v in self.clearance_m.items()}},
            "carried_object_contacts": {"count": self.carried_contacts, "pairs": dict(self.carried_pairs)},
            "joint_limit_violations": {"count": int(self.limit_violations.sum()),
                                       "per_joint": per_joint(self.limit_violations)},
            "velocity_violations": {"count": int(self.velocity_violations.sum()),
                                    "per_joint": per_joint(self.velocity_violations),
                                    "implied_count": int(self.implied_velocity_violations.sum()),
                                    "implied_per_joint": per_joint(self.implied_velocity_violations),
                                    "max_implied_speed_ratio": self.max_implied_speed_ratio},
            "violation_events": self.violation_events,
            "tracking_saturated_steps": self.saturated_steps,
            "rejected_messages": {ch: dict(c) for ch, c in self.rejected.items()},
            "rejected_total": int(sum(sum(c.values()) for c in self.rejected.values())),
            "events": self.events,
            **extra,
        }

    def write(self, path: str | os.PathLike, **extra) -> dict:
        s = self.summary(**extra)
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text(json.dumps(s, indent=2, sort_keys=True) + "\n")
        os.replace(tmp, p)
        return s
