"""The Lite 6 gripper (and its vacuum gripper): two tool outputs, TO0 / TO1, written with the SDK's
tool-GPIO call (function code 127). open = TO0 1, TO1 0; close = TO0 0, TO1 1; stop = both 0.
It reports neither its width nor a grasp, so the joint state says what the adapter knows:
gripper_closed from the outputs last written, and what it holds from the detections. When it
closes, the label of the detection nearest the TCP (within grasp_radius_m in the table plane and
grasp_height_m below it) is taken as held; opening forgets it. Without a detection the label stays
"" (the daemon then reports a missed grasp, which is the safe reading).
"""
from __future__ import annotations

import dataclasses
import threading

import numpy as np

GRIPPER_HOLD, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2
OUTPUTS = {GRIPPER_OPEN: (1, 0), GRIPPER_CLOSE: (0, 1)}    # (TO0, TO1)
STOP_OUTPUTS = (0, 0)


@dataclasses.dataclass(frozen=True)
class GripperConfig:
    open_width_m: float = 0.08
    grasp_radius_m: float = 0.05
    grasp_height_m: float = 0.12


class GripperModel:
    """Thread-safe: detections arrive on the LCM thread, commands on the servo thread, the state is
    read by the report thread."""

    def __init__(self, cfg: GripperConfig = GripperConfig()):
        self.cfg = cfg
        self._lock = threading.Lock()
        self.closed = False
        self.holding_label = ""
        self._detections: list[tuple[str, np.ndarray]] = []

    def set_detections(self, dets: list[tuple[str, np.ndarray]]) -> None:
        with self._lock:
            self._detections = dets

    def outputs_for(self, gripper: int):
        """(TO0, TO1) to write for a command, or None when nothing changes."""
        if gripper == GRIPPER_CLOSE and not self.closed:
            return OUTPUTS[GRIPPER_CLOSE]
        if gripper == GRIPPER_OPEN and self.closed:
            return OUTPUTS[GRIPPER_OPEN]
        return None

    def written(self, outputs, tcp_m: np.ndarray) -> None:
        """The outputs were written (the SDK returned 0) with the TCP at tcp_m."""
        with self._lock:
            if tuple(outputs) == OUTPUTS[GRIPPER_CLOSE]:
                self.closed = True
                self.holding_label = self._nearest(tcp_m)
            elif tuple(outputs) == OUTPUTS[GRIPPER_OPEN]:
                self.closed = False
                self.holding_label = ""

    def nearest_miss(self, tcp_m: np.ndarray) -> str:
        """Why a close found nothing: the nearest detection's offsets from the TCP (for the log)."""
        with self._lock:
            dets = list(self._detections)
        if not dets:
            return "no detections"
        label, p = min(dets, key=lambda d: float(np.hypot(d[1][0] - tcp_m[0], d[1][1] - tcp_m[1])))
        return (f"nearest {label}: {np.hypot(p[0] - tcp_m[0], p[1] - tcp_m[1]) * 1e3:.0f} mm off in the table plane, "
                f"TCP {(tcp_m[2] - p[2]) * 1e3:.0f} mm above its centre ({len(dets)} detections)")

    def _nearest(self, tcp_m: np.ndarray) -> str:
        best, best_d = "", np.inf
        for label, p in self._detections:
            dxy = float(np.hypot(p[0] - tcp_m[0], p[1] - tcp_m[1]))
            dz = float(tcp_m[2] - p[2])
            if dxy <= self.cfg.grasp_radius_m and -0.03 <= dz <= self.cfg.grasp_height_m and dxy < best_d:
                best, best_d = label, dxy
        return best

    def state(self) -> tuple[bool, float, str]:
        """(gripper_closed, gripper_width_m, holding_label) for joint_state_t; the width is nominal."""
        with self._lock:
            return self.closed, (0.0 if self.closed else self.cfg.open_width_m), self.holding_label
