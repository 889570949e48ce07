"""The xArm adapter's LCM side: joint_command_t and detections_t in on one receive thread, estop_t
on a second one of its own (its own LCM instance: an e-stop never waits behind the decoding and
authentication of joint commands; optionally at a real-time priority), joint_state_t and status_t
out on a publish-only instance. Nothing here talks to the arm; the e-stop handler is the
adapter's stop call, every other handler only hands data over.
Channels, URL and queue length are config/lcm_channels.yaml's (pathformer.sim.config).
"""
from __future__ import annotations

import threading
from collections import Counter
from typing import Callable

import numpy as np

from ..sim import lcm_types, messages
from ..sim.config import LcmConfig

STATE_IDLE, STATE_EXECUTING, STATE_STOPPED_ESTOP, STATE_STOPPED_STALE_STATE, STATE_ERROR = 0, 2, 3, 4, 5
LOG_PREFIX = "pathformer-xarm: "


def set_rt_priority(priority: int) -> str:
    """SCHED_FIFO at `priority` for the calling thread (Linux: pid 0 is the thread); "fifo N", or
    why it stayed at normal scheduling (no CAP_SYS_NICE / RLIMIT_RTPRIO, not Linux, 0 asked)."""
    import os
    if priority <= 0:
        return "normal (not asked)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return f"fifo {priority}"
    except (AttributeError, OSError) as e:
        return f"normal ({e})"


class LcmEdge:
    def __init__(self, cfg: LcmConfig, on_command: Callable[[bytes], None], on_estop: Callable[[bool, str], None],
                 on_detections: Callable[[list], None] | None = None, url: str | None = None,
                 verify_clear: Callable[[bytes, object], None] | None = None, estop_rt_priority: int = 0):
        import lcm
        self.cfg = cfg
        self.t = lcm_types.load()
        self.rx = lcm.LCM(url or cfg.lcm_url)
        self.estop_rx = lcm.LCM(url or cfg.lcm_url)    # the e-stop channel only
        self.tx = lcm.LCM(url or cfg.lcm_url)          # publish-only: never waits for the receive thread
        self._tx_lock = threading.Lock()
        self.rejected: Counter = Counter()
        self._on_command, self._on_estop, self._on_det = on_command, on_estop, on_detections
        self._verify_clear = verify_clear   # an engage is obeyed from anyone; a clear must be authenticated
        ch = cfg.channels
        subs = [self.rx.subscribe(ch.joint_command, lambda c, d: self._guard("joint_command", self._on_command, d)),
                self.estop_rx.subscribe(ch.estop, lambda c, d: self._guard("estop", self._estop, d))]
        if on_detections is not None:
            # An outside detector's (detections) and the daemon's own perception (perceived): with
            # the daemon perceiving the table itself, the second is the only one there is.
            for name in (ch.detections, ch.perceived):
                subs.append(self.rx.subscribe(name, lambda c, d: self._guard("detections", self._dets, d)))
        for s in subs:
            try:
                s.set_queue_capacity(cfg.queue.length)
            except AttributeError:
                pass
        self._stop = False
        self.estop_rt_priority = estop_rt_priority
        self.estop_rt = ""               # what the e-stop thread got: "" before start, "fifo N" or why not
        self._thread = threading.Thread(target=self._run, args=(self.rx, False), name="xarm-lcm", daemon=True)
        self._estop_thread = threading.Thread(target=self._run, args=(self.estop_rx, True), name="xarm-estop",
                                              daemon=True)

    def start(self) -> None:
        self._thread.start()
        self._estop_thread.start()

    def close(self) -> None:
        self._stop = True
        self._thread.join(timeout=1.0)
        self._estop_thread.join(timeout=1.0)

    def _run(self, lc, estop: bool) -> None:
        if estop:
            self.estop_rt = set_rt_priority(self.estop_rt_priority)
        while not self._stop:
            lc.handle_timeout(20)

    def _guard(self, name: str, fn, data: bytes) -> None:
        try:
            fn(data)
        except Exception as e:        # a handler bug or a hostile message never ends the receive thread
            self.rejected[f"{name}:internal_error"] += 1
            print(f"{LOG_PREFIX}error handling {name}: {e!r}", flush=True)

    def _estop(self, data: bytes) -> None:
        try:
            m = messages.decode_estop(data)
        except messages.MessageRejected as e:
            # Fail safe: something undecodable on the e-stop channel may have been meant as a stop.
            self.rejected[f"estop:{e.reason}"] += 1
            self._on_estop(True, f"malformed estop_t ({e.reason})")
            return
        if not m.engage and self._verify_clear is not None:
            try:
                self._verify_clear(data, m)
            except ValueError as e:             # xarm_guards.Rejected
                self.rejected[f"estop_clear:{getattr(e, 'reason', 'rejected')}"] += 1
                return
        self._on_estop(bool(m.engage), m.source)

    def _dets(self, data: bytes) -> None:
        try:
            m = self.t.detections_t.decode(data)
        except Exception:
            self.rejected["detections:malformed"] += 1
            return
        out = []
        for d in m.detections[:256]:
            p = np.asarray(d.position_m, float)
            if np.all(np.isfinite(p)) and isinstance(d.label, str) and d.label:
                out.append((d.label, p))
        self._on_det(out)

    def publish_joint_state(self, q, qd, closed: bool, width_m: float, label: str, utime: int) -> None:
        m = messages.joint_state(q, qd, closed, width_m, label, utime)
        with self._tx_lock:
            self.tx.publish(self.cfg.channels.joint_state, m.encode())

    def publish_status(self, state: int, log: str, error: str = "") -> None:
        m = self.t.status_t()
        m.utime = messages.now_utime()
        m.state = state
        m.request_id = 0
        m.result = 0
        m.error_message = error[:1000]
        m.log = (LOG_PREFIX + log)[:1000]
        with self._tx_lock:
            self.tx.publish(self.cfg.channels.status, m.encode())
