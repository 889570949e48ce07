"""The Lite 6 gripper (and its vacuum gripper): two tool outputs, TO0 / TO1, written with the SDK's
tool-GPIO call (function code 127). open = TO0 1, TO1 0; close = TO0 0, TO1 1; stop = both 0.
It reports neither its width nor a grasp, so the joint state says only what the adapter knows:
gripper_closed is the outputs last written (what was commanded, not a measurement), the width is
nominal, and holding_label is always "": the adapter cannot know what the fingers hold and does
not guess. The daemon judges every grasp from what its camera sees (grasp_monitor.h).
"""
from __future__ import annotations

import dataclasses
import threading


GRIPPER_HOLD, GRIPPER_OPEN, GRIPPER_CLOSE = 0, 1, 2
OUTPUTS = {GRIPPER_OPEN: (1, 0), GRIPPER_CLOSE: (0, 1)}    # (TO0, TO1)
STOP_OUTPUTS = (0, 0)


@dataclasses.dataclass(frozen=True)
class GripperConfig:
    open_width_m: float = 0.08


class GripperModel:
    """Thread-safe: commands on the servo thread, the state read by the report thread."""

    def __init__(self, cfg: GripperConfig = GripperConfig()):
        self.cfg = cfg
        self._lock = threading.Lock()
        self.closed = False

    def outputs_for(self, gripper: int):
        """(TO0, TO1) to write for a command, or None when nothing changes."""
        if gripper == GRIPPER_CLOSE and not self.closed:
            return OUTPUTS[GRIPPER_CLOSE]
        if gripper == GRIPPER_OPEN and self.closed:
            return OUTPUTS[GRIPPER_OPEN]
        return None

    def written(self, outputs) -> None:
        """The outputs were written (the SDK returned 0)."""
        with self._lock:
            if tuple(outputs) == OUTPUTS[GRIPPER_CLOSE]:
                self.closed = True
            elif tuple(outputs) == OUTPUTS[GRIPPER_OPEN]:
                self.closed = False

    def state(self) -> tuple[bool, float, str]:
        """(gripper_closed, gripper_width_m, holding_label) for joint_state_t: the commanded state,
        the nominal width, and "" (no grasp sensing: the adapter never names a held object)."""
        with self._lock:
            return self.closed, (0.0 if self.closed else self.cfg.open_width_m), ""
