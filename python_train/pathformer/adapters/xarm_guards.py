"""Validation of joint commands before they reach the arm: the adapter's own guards, whatever the
daemon already checked. Every command passes `CommandGuard.admit` (one place), in this order:

  1. decode       the bytes are a joint_command_t, every number finite, gripper a GRIPPER_* value
                  (pathformer.sim.messages, the Python side of the wire contract)
  2. verify       the authentication hook (make_verifiers: pathformer.auth, a callable raising
                  Rejected("auth_...")), None only in unit tests of the other steps
  3. sequence     seq strictly increasing (a restart from a lower seq is accepted only as a new
                  stream, after a silence of rearm_silence_ms)
  4. freshness    utime neither older than max_command_age_ms nor further ahead than max_command_lead_ms
  5. limits       inside the URDF joint limits minus limit_margin_rad (models/robots/lite6.urdf, the
                  one source of truth; the SDK's own check allows ~0.1 deg beyond them and lets NaN by)
  6. velocity     |velocity_rad_s| and the velocity implied by consecutive commands within
                  speed_scale x the URDF velocity limits
  7. lead         at most max_lead_rad from the measured position; the first command of a stream
                  (or after a pause) at most start_lead_rad (no joint-space jump off the path)
  8. fence        the TCP of the commanded angles inside the configured workspace box

A refused command raises Rejected(reason) and changes nothing; the caller counts it and stops the
stream (a hole in a servo stream is not skipped over).
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .. import robot as robot_mod
from ..sim import messages
from .real_config import AdapterConfig

VELOCITY_TOLERANCE = 0.05        # implied-velocity slack: the daemon's timestamps jitter by ~1 ms


class Rejected(ValueError):
    """`reason` is a short stable key for counters; str(e) carries the detail."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclasses.dataclass(frozen=True)
class Command:
    seq: int
    utime: int
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    gripper: int
    received_s: float            # monotonic time of arrival
    # utime since the command received before it (inf: the first): the sender's stream is
    # continuous when this is a few periods at most, however many commands the servo thread
    # skipped (it runs only the newest; on a loaded machine it falls behind by more than that).
    gap_s: float = float("inf")


Verify = Callable[[bytes, object], None]


class CommandGuard:
    def __init__(self, chain: robot_mod.Chain, cfg: AdapterConfig, servo_hz: float, verify: Verify | None = None):
        self.cfg = cfg
        self.chain = chain
        self.lower = chain.lower + cfg.limit_margin_rad
        self.upper = chain.upper - cfg.limit_margin_rad
        if np.any(self.lower >= self.upper):
            raise ValueError("limit_margin_rad leaves no range inside the URDF joint limits")
        self.vmax = chain.velocity_limits * cfg.speed_scale
        self.period_s = 1.0 / servo_hz
        self.verify = verify
        self.fence_lo = np.asarray(cfg.fence_lower_m, float)
        self.fence_hi = np.asarray(cfg.fence_upper_m, float)
        self.last_seq: int | None = None
        self.last_seq_s = -1e9
        self._last: Command | None = None     # the last command admitted into the current stream
        self._rx_utime: int | None = None     # utime of the last command decoded (LCM thread)

    def new_stream(self) -> None:
        """Forget the stream (after a stop): the next command is checked against the measured
        position only, not against the command before the stop."""
        self._last = None

    def decode(self, data: bytes, now_s: float) -> Command:
        """Steps 1-3: what can be checked without the arm's state (called on the LCM thread)."""
        try:
            msg, pos, vel = messages.decode_joint_command(data, None)
        except messages.MessageRejected as e:
            raise Rejected(e.reason, str(e)) from e
        if self.verify is not None:
            self.verify(data, msg)
        if self.last_seq is not None and msg.seq <= self.last_seq:
            if now_s - self.last_seq_s < self.cfg.rearm_silence_ms * 1e-3:
                raise Rejected("stale_seq", f"seq {msg.seq} after {self.last_seq}")
            self._last = None                 # a sender that restarted: a new stream
        self.last_seq, self.last_seq_s = int(msg.seq), now_s
        gap_s = float("inf") if self._rx_utime is None else (int(msg.utime) - self._rx_utime) * 1e-6
        self._rx_utime = int(msg.utime)
        return Command(int(msg.seq), int(msg.utime), pos, vel, int(msg.gripper), now_s, gap_s)

    def check_motion(self, c: Command, q_measured: np.ndarray, now_utime: int) -> None:
        """Steps 4-8, against the arm's measured state (called on the servo thread); on success
        the command becomes the stream's last."""
        age_ms = (now_utime - c.utime) * 1e-3
        if age_ms > self.cfg.max_command_age_ms:
            raise Rejected("stale_command", f"utime {age_ms:.0f} ms old")
        if -age_ms > self.cfg.max_command_lead_ms:
            raise Rejected("future_command", f"utime {-age_ms:.0f} ms ahead")
        q = c.position_rad
        out = np.nonzero((q < self.lower) | (q > self.upper))[0]
        if out.size:
            j = int(out[0])
            raise Rejected("joint_limit", f"joint{j + 1} {q[j]:.4f} rad outside [{self.lower[j]:.4f}, {self.upper[j]:.4f}]")
        vlim = self.vmax * (1 + VELOCITY_TOLERANCE)
        fast = np.nonzero(np.abs(c.velocity_rad_s) > vlim)[0]
        if fast.size:
            j = int(fast[0])
            raise Rejected("velocity_limit", f"joint{j + 1} feed-forward {c.velocity_rad_s[j]:.3f} rad/s > {self.vmax[j]:.3f}")
        if self._last is not None:
            dt = max((c.utime - self._last.utime) * 1e-6, 0.5 * self.period_s)
            implied = np.abs(q - self._last.position_rad) / dt
            fast = np.nonzero(implied > vlim)[0]
            if fast.size:
                j = int(fast[0])
                raise Rejected("step_limit", f"joint{j + 1} moves {implied[j]:.3f} rad/s between commands > {self.vmax[j]:.3f}")
        lead = np.abs(q - np.asarray(q_measured, float))
        # A stream that starts (or resumes after the sender paused for more than a few periods)
        # must start at the arm: in servo mode the controller runs straight to the newest
        # set-point, so a first command away from the arm would be a joint-space jump off the
        # planned path. The pause is the sender's (gap_s), not the servo thread's: commands it
        # skipped while it fell behind were sent on time and the stream goes on.
        starting = self._last is None or c.gap_s > 5 * self.period_s
        limit = self.cfg.start_lead_rad if starting else self.cfg.max_lead_rad
        if np.any(lead > limit):
            j = int(np.argmax(lead))
            raise Rejected("start_lead_limit" if starting else "lead_limit",
                           f"joint{j + 1} {lead[j]:.3f} rad from the measured position (limit {limit:.3f})")
        T, _, _ = robot_mod.forward_kinematics(self.chain, q[None])
        p = T[0, :3, 3]
        if np.any(p < self.fence_lo) or np.any(p > self.fence_hi):
            raise Rejected("workspace_fence", f"TCP {np.round(p, 3).tolist()} m outside the fence")
        self._last = c


def make_verifiers(lcm_cfg, command_channel: str, estop_channel: str):
    """(verify for joint commands, verify for e-stop clears, the two pathformer.auth Verifiers),
    as the twin does: joint commands only from a key of lcm_cfg.auth.servo_senders, e-stop clears
    only from auth.command_senders, window auth.window_ms, keys from auth.key_dir (else the
    default key dir). A key that cannot be loaded raises auth.KeyFileError (the adapter refuses to
    start): never a silent fall-back to unauthenticated commands. A refused message raises
    Rejected("auth_" + reason) with reason one of auth.REASONS."""
    from .. import auth
    acfg = lcm_cfg.auth
    window_us = int(acfg.window_ms * 1000)
    kd = acfg.key_dir or None
    v_servo = auth.Verifier.from_key_ids(acfg.servo_senders, kd, window_us)
    v_cmd = auth.Verifier.from_key_ids(acfg.command_senders, kd, window_us)

    def wrap(v, channel):
        def verify(data, msg):
            try:
                v.verify(msg, channel)
            except auth.AuthRejected as e:
                raise Rejected("auth_" + e.reason, str(e)) from e
        return verify
    return wrap(v_servo, command_channel), wrap(v_cmd, estop_channel), [v_servo, v_cmd]
