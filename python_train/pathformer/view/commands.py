"""Commands from the page, built and signed exactly as pathformer_cmd sends them.

The page never acts on the robot itself: it publishes a task_request_t or an estop_t, and the
daemon validates and authenticates it like any other sender's. Task requests and e-stop clears
carry an HMAC tag of a command-sender key (pathformer.auth; key id `cmd` by default); an engaging
e-stop is signed too when a key is at hand, though receivers accept it unsigned from anyone.
"""
from __future__ import annotations

import math
import random
import threading

from ..sim import lcm_types, messages

MAX_INSTRUCTION_BYTES = 1024


class CommandError(ValueError):
    """The page's input cannot become a valid request (shown to the operator, nothing is sent)."""


class Commander:
    def __init__(self, lc, channels, key_id: str = "cmd", seed: int | None = None):
        from .. import auth
        self._auth = auth
        self.lc = lc
        self.ch = channels
        self.key_id = key_id
        self.signer = auth.Signer.from_key_id(key_id)     # refuses a missing / unsafe key file now, not at the click
        self._rng = random.Random(seed)
        self._lock = threading.Lock()
        self.sent: list[tuple[str, int]] = []             # (kind, request_id or 0), for the panel

    def _request_id(self) -> int:
        # Same scheme as pathformer_cmd: time-based, unique per sender, > 0.
        return (messages.now_utime() & ((1 << 40) - 1)) * 16 + self._rng.randrange(16) + 1

    def _publish(self, channel: str, msg) -> None:
        with self._lock:
            data = self.signer.sign(msg, channel)
            self.lc.publish(channel, data)

    def task(self, instruction: str = "", reach_mm=None, preempt: bool = False) -> int:
        """Publishes a signed task request: free text, or a reach to reach_mm (x, y, z, base frame, mm)."""
        t = lcm_types.load().task_request_t
        m = t()
        m.utime = messages.now_utime()
        m.request_id = self._request_id()
        if reach_mm is not None:
            target = [float(v) for v in reach_mm]
            if len(target) != 3 or not all(math.isfinite(v) and abs(v) < 5000.0 for v in target):
                raise CommandError(f"reach target {reach_mm!r} is not three finite millimetre values")
            m.primitive, m.instruction, m.target_mm = t.PRIMITIVE_REACH, "", target
        else:
            text = (instruction or "").strip()
            if not text:
                raise CommandError("the instruction is empty")
            if len(text.encode()) > MAX_INSTRUCTION_BYTES:
                raise CommandError(f"the instruction is longer than {MAX_INSTRUCTION_BYTES} bytes")
            m.primitive, m.instruction, m.target_mm = t.PRIMITIVE_PARSE, text, [0.0, 0.0, 0.0]
        # the runtime's default decoder, as pathformer_cmd sends it (docs/decoding.md)
        m.decoder, m.beam_width, m.preempt = "wide_beam", 1, bool(preempt)
        self._publish(self.ch.task_request, m)
        self.sent.append(("task", m.request_id))
        return m.request_id

    def estop(self, engage: bool) -> None:
        m = lcm_types.load().estop_t()
        m.utime = messages.now_utime()
        m.engage = bool(engage)
        m.source = "pathformer-view"
        self._publish(self.ch.estop, m)
        self.sent.append(("estop" if engage else "clear", 0))
