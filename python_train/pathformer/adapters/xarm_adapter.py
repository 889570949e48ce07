"""pathformer-xarm: the UFactory Lite 6 on the PathFormer bus, through UFactory's xarm-python-sdk.

  pathformer-xarm --ip 192.168.1.185 [--config config/real_lite6.yaml] [--report real|normal|rich]

Connects (TCP 502 commands, the report stream on 30003 / 30001 / 30002), checks that the controller
is a Lite 6 (version reply "6,9,...": 6 axes, type 9) with at least the configured firmware,
clears errors and warnings, enables motion, servo mode (1), state 0; then streams every admitted
joint_command_t as one servo_j and publishes joint_state_t from every report.
Authenticated commands (pathformer.auth, as the twin): joint commands only when signed by a key of
auth.servo_senders (config/lcm_channels.yaml, default daemon), e-stop clears only by a key of
auth.command_senders; an engaging e-stop from anyone. A refused one is counted
(rejected:auth_<reason>, stats "auth"); a missing or unsafe key file refuses the start (exit 2).

Threads, and why (a servo_j in flight can block its caller for the SDK's 2 s timeout):
  servo       the only caller of the main connection: servo_j, tool outputs, readying, reconnects
  report      the SDK's report thread: stamps freshness, publishes joint_state_t
  supervisor  every 5 ms: report freshness, servo_j in flight, connection; trips a stop
  stop        the only caller of a second, report-less connection: set_state(4) at once
  lcm         receive: commands to a one-slot mailbox
  estop       receive (the e-stop channel only, its own LCM instance, SCHED_FIFO when allowed):
              set_state(4) at once, on a third connection of its own
No lock is shared between the servo calls and the stop / supervisor paths.

Stops latch. After any stop (e-stop, stale report, blocked servo_j, controller error, refused
command, lost connection) no command reaches the arm until (a) the cause is gone (an e-stop and a
controller error need a clear: estop_t engage=false, e.g. `pathformer_cmd clear`) and (b) the
command stream has been silent for rearm_silence_ms (the aborted trajectory is over); then the
controller is readied (state 0, no motion) and (c) the next stream must start within max_lead_rad
of where the arm is. A reconnect never resumes motion by itself: it sends the stop the lost
connection could not carry and leaves the controller stopped until a new stream starts (after
rearm_silence_ms of silence), which readies it; commands of the trajectory that was interrupted
are dropped until that trajectory has ended.
LCM silence while streaming (command_timeout_ms of config/lcm_channels.yaml) -> hold: the arm
stays at its last set-point (servo mode runs only the newest command); a hold is not a stop, the
next command is checked as usual and continues the stream.
SIGINT / SIGTERM: stop the stream, controller state 4, stats (--stats-out), exit 0.
Exit codes: 0 clean, 2 bad configuration, 3 wrong or unusable controller.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import numpy as np

from .. import robot as robot_mod
from ..sim import lcm_types
from ..sim.config import load_config
from . import real_config
from .lcm_edge import (LcmEdge, STATE_ERROR, STATE_EXECUTING, STATE_IDLE, STATE_STOPPED_ESTOP,
                       STATE_STOPPED_STALE_STATE)
from .xarm_errors import describe_error, describe_warning
from .xarm_freshness import Freshness, InFlight
from .xarm_gripper import GripperModel, STOP_OUTPUTS
from .xarm_guards import Command, CommandGuard, Rejected, make_verifiers

LITE6_AXES, LITE6_TYPE = 6, 9
STATE_STOP = 4
SUPERVISOR_PERIOD_S = 0.005
# The controller's report periods: 'real' (30003) at 100 Hz; 'normal' / 'rich' at a few Hz (these
# floors only bound the velocity estimated from reports that arrive bunched).
REPORT_PERIOD_S = {"real": 0.01, "normal": 0.05, "rich": 0.05}
MAX_SAMPLES = 200_000


class ControllerRefused(RuntimeError):
    """The controller is not one this adapter may drive (another arm, old firmware, garbage)."""


def _percentiles(values, qs=(50, 99)) -> dict:
    if not values:
        return {}
    a = np.asarray(values, float)
    return {f"p{q}": round(float(np.percentile(a, q)), 3) for q in qs} | {"max": round(float(a.max()), 3), "n": int(a.size)}


class XarmAdapter:
    def __init__(self, ip: str, cfg: real_config.RealConfig, lcm_cfg, urdf=None, sdk=None, lcm_url: str | None = None):
        self.ip = ip
        self.cfg = cfg
        self.acfg = cfg.adapter
        self.lcm_cfg = lcm_cfg
        if sdk is None:
            from xarm.wrapper import XArmAPI as sdk
        self._sdk = sdk
        self.chain = robot_mod.load_chain(urdf)
        verify_cmd, verify_clear, self.verifiers = make_verifiers(lcm_cfg, lcm_cfg.channels.joint_command,
                                                                  lcm_cfg.channels.estop)
        self.guard = CommandGuard(self.chain, self.acfg, lcm_cfg.rates.servo_hz, verify=verify_cmd)
        self.gripper = GripperModel()
        self.fresh = Freshness(lcm_cfg.watchdog.joint_state_timeout_ms * 1e-3)
        self.inflight = InFlight(self.acfg.servo_block_ms * 1e-3)
        self.cmd_timeout_s = lcm_cfg.watchdog.command_timeout_ms * 1e-3
        self.edge = LcmEdge(lcm_cfg, self._on_command_bytes, self._on_estop, None, url=lcm_url,
                            verify_clear=verify_clear, estop_rt_priority=self.acfg.estop_rt_priority)
        self.arm = None                 # main connection (servo thread only)
        self.stop_arm = None            # stop connection (stop thread only)
        self.estop_arm = None           # e-stop connection (LCM thread only)
        self.shutdown = threading.Event()
        # Mailbox: the newest admitted command; the servo thread takes it. The lock guards two
        # assignments and is never held around an SDK call.
        self._mail_lock = threading.Lock()
        self._mail: Command | None = None
        self._mail_ev = threading.Event()
        self._last_rx_s = -1e9          # arrival of the newest decoded command
        self._next_rearm_s = 0.0        # after a failed readying, wait before the next try
        self._stop_ev = threading.Event()
        self._stop_reason = ""
        # Connection epochs: a stop is requested for the connection of its time. One requested
        # before a reconnect (its call may block on the dead connection for the SDK's 2 s) is
        # superseded by the reconnect's own stop, never sent on the new connection afterwards,
        # where it would stop a controller that was readied meanwhile.
        self._conn_epoch = 0
        self._stop_epoch = 0
        self._stop_busy_epoch: int | None = None   # the epoch of the stop call in flight
        self._latched_at_s = 0.0        # when the latch was set
        self._cause_gone_s = 0.0        # when a stop's cause last went away (clear, reconnect, fresh reports)
        self._stream_start_rx_s = -1e9  # arrival of the newest command that followed rearm_silence_ms of silence
        # After a reconnect the controller stays stopped (state 4) until a new command stream
        # starts; only then is it readied (never on silence alone: nothing asked for motion).
        self._stopped_until_stream = False
        self._clear_ev = threading.Event()
        # Latch: None = armed; else why motion is stopped. Written by any thread (one assignment).
        self.latched: str | None = "starting"
        self.estop_engaged = False
        self.controller_error = 0
        self.controller_warn = 0
        self.connected = False
        self.streaming = False
        self._stale_tripped = False
        self._block_tripped = False
        self.q_meas = np.zeros(6)
        self.qd_meas = np.zeros(6)
        self._last_report_q: np.ndarray | None = None
        self._report_period_s = REPORT_PERIOD_S.get(self.acfg.report, 0.01)
        self._last_report_s = 0.0
        self.report_state = -1
        self.report_mode = -1
        # Measurements (monotonic seconds unless named otherwise).
        self.counters: Counter = Counter()
        self.servo_send_s: list[float] = []
        self.servo_call_ms: list[float] = []
        self.cmd_to_report_ms: list[float] = []
        self._await_report: tuple[float, float] | None = None   # (command arrival, servo_j returned)
        self.events: list[dict] = []
        self.version = ""

    # ------------------------------------------------------------------ events / status
    def _event(self, kind: str, state: int, text: str, error: str = "") -> None:
        t = time.monotonic()
        if len(self.events) < 10_000:
            self.events.append({"t_mono": round(t, 6), "event": kind, "text": text, "error": error})
        print(f"pathformer-xarm: {kind}: {text} {error}".rstrip(), flush=True)
        try:
            self.edge.publish_status(state, f"{kind}: {text}", error)
        except Exception as e:          # the bus going away must not take the arm's stop path down
            print(f"pathformer-xarm: status not published: {e!r}", flush=True)

    def _latch(self, reason: str, state: int, text: str, error: str = "", stop_controller: bool = True) -> None:
        """Stops the stream (and the controller, through the stop thread) and records why."""
        self.latched = reason
        self._latched_at_s = time.monotonic()
        self.streaming = False
        if stop_controller:
            self._stop_reason = reason
            self._stop_epoch = self._conn_epoch
            self._stop_ev.set()
        self._event(reason, state, text, error)

    # ------------------------------------------------------------------ LCM thread
    def _on_command_bytes(self, data: bytes) -> None:
        now = time.monotonic()
        try:
            c = self.guard.decode(data, now)
        except Rejected as e:
            self.counters[f"rejected:{e.reason}"] += 1
            # A command that fails authentication is not part of the daemon's stream (unsigned,
            # forged, replayed, foreign key): it is refused and counted and changes nothing, not
            # even the stream's state, so that nobody without a servo key can hold up the arm.
            if self.streaming and not e.reason.startswith("auth_"):
                self._latch("command_rejected", STATE_ERROR, f"stream stopped: {e}", str(e), stop_controller=False)
            return
        if now - self._last_rx_s >= self.acfg.rearm_silence_ms * 1e-3:
            self._stream_start_rx_s = now       # a new stream: the sender paused before it
        self._last_rx_s = now
        with self._mail_lock:
            self._mail = c
        self._mail_ev.set()

    def _on_estop(self, engage: bool, source: str) -> None:
        if engage:
            # The stop goes out from this (the e-stop) thread at once, before anything else; the
            # e-stop connection is never used by another thread. t_rx: when LCM handed the
            # message over (the time from the publish to here is the bus and this thread's wake-up).
            t_rx = time.monotonic()
            self.estop_engaged = True
            self.latched, self.streaming = "estop", False
            self._latched_at_s = t_rx
            code = self._stop_controller(self.estop_arm)
            self.counters["stops"] += 1
            self.events.append({"t_mono": round(t_rx, 6), "event": "stop_sent", "reason": "estop", "code": code,
                                "ms": round((time.monotonic() - t_rx) * 1e3, 2), "thread": self.edge.estop_rt})
            self._latch("estop", STATE_STOPPED_ESTOP, f"engaged by {source or '?'}", stop_controller=False)
        else:
            self._clear_ev.set()
            self._mail_ev.set()

    # ------------------------------------------------------------------ report thread
    def _on_report(self, item: dict) -> None:
        now = time.monotonic()
        joints = item.get("joints")
        try:
            q = np.asarray(joints[:6], float)
        except (TypeError, ValueError):
            q = np.full(6, np.nan)
        if q.shape != (6,) or not np.all(np.isfinite(q)) or \
                np.any(q < self.chain.lower - 0.05) or np.any(q > self.chain.upper + 0.05):
            self.counters["report_invalid"] += 1      # not fresh: the watchdog will trip if it goes on
            return
        self.fresh.tick(now)
        if self._last_report_q is not None and now - self._last_report_s > 1e-4:
            # Reports read in a burst (a late reader) are still one report period apart at the
            # controller: arrival gaps shorter than that would inflate the velocity (x10 and more
            # on a loaded machine, and the daemon refuses such states as malformed).
            dt = max(now - self._last_report_s, self._report_period_s)
            self.qd_meas = (q - self._last_report_q) / dt
        self._last_report_q, self._last_report_s = q, now
        self.q_meas = q
        self.report_state = int(item.get("state", -1))
        err, warn = int(item.get("error_code", 0) or 0), int(item.get("warn_code", 0) or 0)
        if err and err != self.controller_error:
            self.controller_error = err
            self._latch("controller_error", STATE_ERROR, "streaming stopped", describe_error(err), stop_controller=False)
        if warn != self.controller_warn:
            self.controller_warn = warn
            if warn:
                self._event("controller_warning", STATE_EXECUTING if self.streaming else STATE_IDLE, "", describe_warning(warn))
        closed, width, label = self.gripper.state()
        self.edge.publish_joint_state(q, self.qd_meas, closed, width, label, int(time.time() * 1e6))
        aw = self._await_report
        if aw is not None and now >= aw[1]:
            self._await_report = None
            if len(self.cmd_to_report_ms) < MAX_SAMPLES:
                self.cmd_to_report_ms.append((time.monotonic() - aw[0]) * 1e3)

    def _on_error_warn(self, item: dict) -> None:
        # The SDK's error / warning callback: with the 'real' report (no error or warning fields)
        # the only way a controller warning reaches the adapter.
        err = int(item.get("error_code", 0) or 0)
        if err and err != self.controller_error:
            self.controller_error = err
            self._latch("controller_error", STATE_ERROR, "streaming stopped", describe_error(err), stop_controller=False)
        warn = int(item.get("warn_code", 0) or 0)
        if warn != self.controller_warn:
            self.controller_warn = warn
            if warn:
                self._event("controller_warning", STATE_EXECUTING if self.streaming else STATE_IDLE, "",
                            describe_warning(warn))

    # ------------------------------------------------------------------ supervisor thread
    def _supervise(self) -> None:
        while not self.shutdown.is_set():
            now = time.monotonic()
            if self.connected:
                if not self.fresh.fresh(now) and not self._stale_tripped:
                    self._stale_tripped = True
                    self._latch("report_stale", STATE_STOPPED_STALE_STATE,
                                f"no report for {self.fresh.age_s(now) * 1e3:.0f} ms (watchdog "
                                f"{self.fresh.timeout_s * 1e3:.0f} ms)")
                elif self._stale_tripped and self.fresh.fresh(now):
                    self._stale_tripped = False
                    self._cause_gone_s = now
                    self._event("report_fresh", STATE_IDLE, "reports fresh again; waiting for a new command stream")
                if self.inflight.blocked(now) and not self._block_tripped:
                    self._block_tripped = True
                    self._latch("servo_blocked", STATE_ERROR, f"servo_j in flight for {self.inflight.age_s(now) * 1e3:.0f} ms")
                elif self._block_tripped and self.inflight.since_s is None:
                    self._block_tripped = False
                arm = self.arm
                if arm is not None and not arm.connected:
                    self.connected = False
                    self._latch("connection_lost", STATE_ERROR, f"controller {self.ip} disconnected; reconnecting",
                                stop_controller=False)
            time.sleep(SUPERVISOR_PERIOD_S)

    # ------------------------------------------------------------------ stop thread
    def _stop_loop(self) -> None:
        while not self.shutdown.is_set():
            if not self._stop_ev.wait(0.05):
                continue
            self._stop_ev.clear()
            epoch = self._stop_epoch
            t0 = time.monotonic()
            if epoch != self._conn_epoch:
                # Requested on a connection that has since been replaced: the reconnect sent its
                # own stop, and the controller may have been readied after it.
                self.counters["stops_superseded"] += 1
                self.events.append({"t_mono": round(t0, 6), "event": "stop_superseded", "reason": self._stop_reason,
                                    "epoch": epoch, "now_epoch": self._conn_epoch})
                continue
            self._stop_busy_epoch = epoch
            try:
                code = self._stop_controller()
            finally:
                self._stop_busy_epoch = None
            self.counters["stops"] += 1
            if len(self.events) < 10_000:
                self.events.append({"t_mono": round(t0, 6), "event": "stop_sent", "reason": self._stop_reason,
                                    "code": code, "ms": round((time.monotonic() - t0) * 1e3, 2)})

    def _stop_controller(self, arm=None) -> int:
        # The stop thread uses the stop connection, an e-stop (LCM thread) its own one, so that an
        # e-stop never waits behind a stop in flight; the servo thread replaces both on reconnect.
        arm = arm if arm is not None else self.stop_arm
        if arm is None or not arm.connected:
            return -1
        try:
            return int(arm.set_state(STATE_STOP))
        except Exception as e:
            print(f"pathformer-xarm: stop failed: {e!r}", flush=True)
            return -1

    # ------------------------------------------------------------------ servo thread
    def _open(self, enable_report: bool):
        arm = self._sdk(self.ip, is_radian=True, do_not_open=True, report_type=self.acfg.report if enable_report else "real",
                        enable_report=enable_report, forbid_uds=True, check_robot_sn=False, baud_checkset=False,
                        check_joint_limit=True, timed_comm=False)
        if enable_report:
            arm.register_report_callback(self._on_report, report_cartesian=False, report_joints=True, report_state=True,
                                         report_error_code=True, report_warn_code=True, report_mtable=False,
                                         report_mtbrake=False, report_cmd_num=False)
            arm.register_error_warn_changed_callback(self._on_error_warn)
        arm.connect()
        if not arm.connected:
            raise ConnectionError(f"cannot connect to {self.ip}")
        self._identify(arm)
        return arm

    def _identify(self, arm) -> None:
        version = str(getattr(arm, "version", "") or "")
        self.version = version
        axis, dtype = getattr(arm, "axis", None), getattr(arm, "device_type", None)
        if axis != LITE6_AXES or dtype != LITE6_TYPE:
            arm.disconnect()
            raise ControllerRefused(f"controller {self.ip} is not a Lite 6 (version reply {version!r}: "
                                    f"{axis} axes, type {dtype}; a Lite 6 reads '6,9,...')")
        fw = tuple(arm.version_number)
        if fw < tuple(self.acfg.min_firmware):
            arm.disconnect()
            raise ControllerRefused(f"controller firmware {'.'.join(map(str, fw))} is older than the required "
                                    f"{'.'.join(map(str, self.acfg.min_firmware))}")

    def _connect(self) -> None:
        """Connects both connections, with back-off, until connected or shut down."""
        wait = self.acfg.reconnect_initial_s
        attempt = 0
        while not self.shutdown.is_set():
            attempt += 1
            try:
                for old in (self.arm, self.stop_arm, self.estop_arm):
                    if old is not None:
                        try:
                            old.disconnect()
                        except Exception:
                            pass
                self.arm = self.stop_arm = self.estop_arm = None
                self.fresh.reset()
                self.arm = self._open(enable_report=True)
                self.stop_arm = self._open(enable_report=False)
                self.estop_arm = self._open(enable_report=False)
                self._conn_epoch += 1
                if self.counters["connects"]:
                    # The stop that the lost connection could not carry: whatever the controller
                    # did meanwhile, it is stopped now, before anything is readied (servo thread,
                    # the new main connection: the stop thread may still wait on the old one).
                    t0 = time.monotonic()
                    code = int(self.arm.set_state(STATE_STOP))
                    self.counters["stops"] += 1
                    self.events.append({"t_mono": round(t0, 6), "event": "stop_sent", "reason": "reconnect",
                                        "code": code, "ms": round((time.monotonic() - t0) * 1e3, 2)})
                    self._stopped_until_stream = True
                self.connected = True
                self._cause_gone_s = time.monotonic()
                self.counters["connects"] += 1
                self._event("connected", STATE_IDLE, f"{self.ip}, version {self.version!r}, attempt {attempt}; "
                                                     "waiting for a command stream")
                return
            except ControllerRefused:
                raise
            except Exception as e:
                if "version" in str(e):          # the SDK could not parse what code 1 answered
                    raise ControllerRefused(f"controller {self.ip} answers no usable version reply ({e})") from e
                self.connected = False
                if attempt == 1 or attempt % 10 == 0:
                    self._event("connect_failed", STATE_ERROR, f"{self.ip}: {e}; next try in {wait:.1f} s")
                self.shutdown.wait(wait)
                wait = min(wait * 2, self.acfg.reconnect_max_s)

    def _ready(self) -> str:
        """Clears, enables, servo mode, state 0 (servo thread). Returns "" or why it failed."""
        arm = self.arm
        if self.controller_error:
            return describe_error(self.controller_error) + " (clear it: estop_t engage=false)"
        for name, call in (("clean_warn", lambda: arm.clean_warn()), ("motion_enable", lambda: arm.motion_enable(True)),
                           ("set_mode(1)", lambda: arm.set_mode(1)), ("set_state(0)", lambda: arm.set_state(0))):
            code = call()
            if code != 0:
                return f"{name} returned {code}"
        end = time.monotonic() + 1.0
        while time.monotonic() < end and (self.report_state in (STATE_STOP, 5) or arm.mode != 1):
            time.sleep(0.005)
        if self.report_state in (STATE_STOP, 5) or arm.mode != 1:
            return f"controller not ready (state {self.report_state}, mode {arm.mode})"
        return ""

    def _clear(self) -> None:
        """estop_t engage=false: the operator's acknowledgement; clears e-stop and controller errors."""
        self._clear_ev.clear()
        self.estop_engaged = False
        if self.arm is not None and self.connected:
            self.arm.clean_error()
            self.arm.clean_warn()
            code, ew = self.arm.get_err_warn_code()
            self.controller_error = int(ew[0]) if code == 0 else self.controller_error
        self._cause_gone_s = time.monotonic()
        self._event("cleared", STATE_IDLE, "stop cleared; waiting for a new command stream" if not self.controller_error
                    else "clear requested but the controller still reports an error",
                    describe_error(self.controller_error) if self.controller_error else "")

    def _poll_error(self) -> None:
        code, ew = self.arm.get_err_warn_code()
        if code == 0 and ew and ew[0] and ew[0] != self.controller_error:
            self.controller_error = int(ew[0])
            self._latch("controller_error", STATE_ERROR, "streaming stopped", describe_error(self.controller_error),
                        stop_controller=False)

    def _try_rearm(self, now: float, stream_started: bool = False) -> bool:
        """Readies the controller again once the stop's cause is gone and the command stream has
        been silent for rearm_silence_ms (the aborted trajectory is over), or (stream_started) a
        stream that began after that silence and after the cause went away is arriving. Called
        while no command waits where it can, so that the next stream is not delayed by the
        readying calls (tens of ms). Readying is not motion: the arm moves only on the next
        servo_j, which must start near the measured angles (guard: lead). Never while a stop for
        this connection is pending or in flight: it would undo the readying."""
        if now < self._next_rearm_s:
            return False
        if not stream_started and (self._stopped_until_stream or
                                   now - self._last_rx_s < self.acfg.rearm_silence_ms * 1e-3):
            return False
        if self.estop_engaged or self.controller_error or not self.fresh.fresh(now) or self.inflight.since_s is not None:
            return False
        if self._stop_ev.is_set() or self._stop_busy_epoch == self._conn_epoch:
            return False
        why = self._ready()
        if why:
            self.counters["rearm_failed"] += 1
            self._next_rearm_s = time.monotonic() + 1.0
            self._event("rearm_failed", STATE_ERROR, why)
            return False
        self.guard.new_stream()
        self._stopped_until_stream = False
        self.latched = None
        self._stale_tripped = False
        self._event("armed", STATE_IDLE, "controller ready; waiting for a new command stream")
        return True

    def _servo_once(self, c: Command) -> None:
        try:
            self.guard.check_motion(c, self.q_meas, int(time.time() * 1e6))
        except Rejected as e:
            self.counters[f"rejected:{e.reason}"] += 1
            self._latch("command_rejected", STATE_ERROR, "stream stopped (the arm holds its last set-point)", str(e),
                        stop_controller=False)
            return
        arm = self.arm
        out = self.gripper.outputs_for(c.gripper)
        if out is not None:
            codes = [arm.set_tgpio_digital(0, out[0]), arm.set_tgpio_digital(1, out[1])]
            if any(codes):
                self._latch("gripper_failed", STATE_ERROR, f"tool outputs {out} returned {codes}")
                return
            self.gripper.written(out)
            self.counters["gripper_writes"] += 1
        t0 = time.monotonic()
        self.inflight.start()
        try:
            code = arm.set_servo_angle_j(list(c.position_rad) + [0.0], is_radian=True)
        finally:
            self.inflight.end()
        t1 = time.monotonic()
        if len(self.servo_send_s) < MAX_SAMPLES:
            self.servo_send_s.append(t0)
            self.servo_call_ms.append((t1 - t0) * 1e3)
        if code == 0:
            self.counters["servo_j"] += 1
            self.streaming = self.latched is None
            if self._await_report is None:
                self._await_report = (c.received_s, t1)
            return
        self.counters[f"servo_j_code:{code}"] += 1
        if not arm.connected:
            return                       # the supervisor reports the lost connection
        self._poll_error()
        if self.latched is None:
            self._latch("servo_refused", STATE_ERROR, f"servo_j returned code {code}")

    def _servo_loop(self) -> None:
        period = 1.0 / self.lcm_cfg.rates.servo_hz
        poll_every = 1.0 / self.acfg.error_poll_hz
        next_poll = 0.0
        while not self.shutdown.is_set():
            if not self.connected:
                self.streaming = False
                if self.latched is None:
                    self.latched = "connection_lost"
                    self._latched_at_s = time.monotonic()
                self._connect()
                continue
            self._mail_ev.wait(period)
            self._mail_ev.clear()
            if self.shutdown.is_set():
                break
            if self._clear_ev.is_set():
                self._clear()
            with self._mail_lock:
                c, self._mail = self._mail, None
            now = time.monotonic()
            if c is None:
                if self.latched is not None and self.connected:
                    self._try_rearm(now)
                    continue
                if self.streaming and now - self._last_rx_s > self.cmd_timeout_s:
                    # Not a fault: the arm stays at its last set-point; a stream that resumes is
                    # checked like any other (lead on the measured position, implied velocity).
                    self.streaming = False
                    self.counters["holds"] += 1
                    self._event("hold", STATE_IDLE, f"no command for {self.cmd_timeout_s * 1e3:.0f} ms: holding")
                if not self.streaming and now >= next_poll and self.connected:
                    next_poll = now + poll_every
                    self._poll_error()
                continue
            if self.latched is not None:
                # A stream that began after the stop's cause went away (and after a silence of
                # rearm_silence_ms): ready the controller now rather than drop the whole stream
                # (a task right after a reconnect would otherwise go nowhere). This command is
                # old by the readying's tens of ms; the stream's next one is the first servo_j.
                started = self._stream_start_rx_s
                if started > max(self._latched_at_s, self._cause_gone_s) and self._try_rearm(now, stream_started=True):
                    self.counters["rearmed_on_stream_start"] += 1
                self.counters["dropped_while_stopped"] += 1
                continue
            self._servo_once(c)

    # ------------------------------------------------------------------ lifecycle
    def run(self, duration_s: float | None = None) -> int:
        # Short GIL hand-offs: the report callback and the stop path must not wait 5 ms (CPython's
        # default) behind the servo thread's SDK call.
        sys.setswitchinterval(0.001)
        if self.acfg.nice:
            try:
                os.setpriority(os.PRIO_PROCESS, 0, self.acfg.nice)
            except OSError as e:
                print(f"pathformer-xarm: cannot set nice {self.acfg.nice}: {e} (running at the default priority)",
                      flush=True)
        try:
            self._connect()
        except ControllerRefused as e:
            self._event("refused", STATE_ERROR, "no motion", str(e))
            return 3
        self.edge.start()
        threads = [threading.Thread(target=f, name=n, daemon=True)
                   for f, n in ((self._supervise, "xarm-supervisor"), (self._stop_loop, "xarm-stop"))]
        for t in threads:
            t.start()
        if duration_s is not None:
            threading.Timer(duration_s, self.shutdown.set).start()
        try:
            self._servo_loop()
        except ControllerRefused as e:
            self._event("refused", STATE_ERROR, "no motion", str(e))
            return 3
        finally:
            self.close()
        return 0

    def close(self) -> None:
        self.shutdown.set()
        self.streaming = False
        for arm, final in ((self.stop_arm, True), (self.estop_arm, False), (self.arm, False)):
            if arm is None:
                continue
            try:
                if final and arm.connected:
                    arm.set_state(STATE_STOP)
                arm.disconnect()
            except Exception:
                pass
        self.edge.close()

    def stats(self) -> dict:
        send = np.diff(self.servo_send_s) * 1e3 if len(self.servo_send_s) > 1 else []
        # Intervals inside a stream only (a gap over the command timeout separates two tasks).
        send = [float(x) for x in send if x <= self.cmd_timeout_s * 1e3]
        return {"version": self.version, "counters": dict(self.counters), "rejected_lcm": dict(self.edge.rejected),
                "servo_interval_ms": _percentiles(send), "servo_call_ms": _percentiles(self.servo_call_ms),
                "command_to_report_ms": _percentiles(self.cmd_to_report_ms),
                "report_max_gap_ms": round(self.fresh.max_gap_s * 1e3, 2),
                "auth": [v.summary() for v in self.verifiers], "events": self.events}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pathformer-xarm", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ip", required=True, help="controller address")
    ap.add_argument("--config", help="real cell config (default: config/real_lite6.yaml)")
    ap.add_argument("--report", choices=("real", "normal", "rich"), help="report stream (overrides adapter.report)")
    ap.add_argument("--lcm-url", help="override the bus URL of config/lcm_channels.yaml")
    ap.add_argument("--urdf", help="robot URDF (default: models/robots/lite6.urdf)")
    ap.add_argument("--stats-out", help="write counters, timings and events (JSON) here on exit")
    ap.add_argument("--duration-s", type=float, help="exit after this many seconds")
    return ap


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cfg = real_config.load(args.config)
        if args.report:
            import dataclasses
            cfg = real_config.validate(dataclasses.replace(cfg, adapter=dataclasses.replace(cfg.adapter, report=args.report)))
        lcm_cfg = load_config(cfg.lcm_channels or None)
        lcm_types.load()
        adapter = XarmAdapter(args.ip, cfg, lcm_cfg, urdf=args.urdf, lcm_url=args.lcm_url)
    except Exception as e:           # bad config, a key file refused by pathformer.auth, no bus
        print(f"pathformer-xarm: {e}", file=sys.stderr)
        return 2

    def on_signal(signum, frame):
        adapter.shutdown.set()
        adapter._mail_ev.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    rc = adapter.run(args.duration_s)
    if args.stats_out:
        Path(args.stats_out).write_text(json.dumps(adapter.stats(), indent=1))
    return rc


if __name__ == "__main__":
    sys.exit(main())
