"""Replay of a recording into the view: the recorded bytes go through the same handlers as the
live bus (so a replay shows what the view showed live, rejections included), paced by the
recording's log times, with play / pause, speed and seek.

Thread model: Player.run is the source thread (in place of the LCM thread). A seek builds a fresh
ViewState, feeds it every message up to the target at once, and hands it to on_state (the view
swaps it in and redraws everything). The state's clock is the recording's time, so the depth
cloud's rate limit and the e-stop times follow the recording, not the wall clock.
"""
from __future__ import annotations

import threading
import time

from .record import Recording
from .state import ViewState


def handlers(state: ViewState) -> dict:
    """{channel key: handler(bytes)} of a state (channels the view does not draw are absent)."""
    return {"joint_state": state.on_joint_state, "joint_command": state.on_joint_command,
            "depth_frame": state.on_depth, "detections": state.on_detections, "plan": state.on_plan,
            "status": state.on_status, "estop": state.on_estop}


class Player:
    def __init__(self, rec: Recording, make_state, on_state):
        self.rec = rec
        self.msgs = rec.messages
        self.t0_ns = self.msgs[0][0] if self.msgs else 0
        self.t_end_ns = self.msgs[-1][0] if self.msgs else 0
        self._make_state, self._on_state = make_state, on_state
        self.lock = threading.Lock()
        self.t_ns = self.t0_ns          # recording time played up to
        self.idx = 0                    # next message to feed
        self.playing = False            # the view starts it when the first browser connects
        self.started = False
        self.speed = 1.0
        self._seek_ns: int | None = None
        self.stop = False
        self.state = make_state(self.clock)
        self._h = handlers(self.state)

    def clock(self) -> float:
        return self.t_ns / 1e9

    @property
    def position_s(self) -> float:
        return (self.t_ns - self.t0_ns) / 1e9

    @property
    def duration_s(self) -> float:
        return (self.t_end_ns - self.t0_ns) / 1e9

    @property
    def at_end(self) -> bool:
        return self.idx >= len(self.msgs)

    def seek(self, position_s: float) -> None:
        with self.lock:
            self._seek_ns = self.t0_ns + int(min(max(position_s, 0.0), self.duration_s) * 1e9)

    def start_once(self) -> None:
        with self.lock:
            if not self.started and self.msgs:
                self.started = self.playing = True

    def toggle(self) -> None:
        with self.lock:
            if self.at_end and not self.playing:       # play again from the start
                self._seek_ns = self.t0_ns
            self.playing = not self.playing

    def _feed_until(self, t_ns: int) -> None:
        while self.idx < len(self.msgs) and self.msgs[self.idx][0] <= t_ns:
            _, key, data = self.msgs[self.idx]
            h = self._h.get(key)
            if h is not None:
                self.t_ns = max(self.t_ns, self.msgs[self.idx][0])
                h(data)                  # never raises (ViewState._guarded)
            self.idx += 1
        self.t_ns = max(self.t_ns, t_ns)

    def _do_seek(self, target_ns: int) -> None:
        self.t_ns, self.idx = self.t0_ns, 0
        self.state = self._make_state(self.clock)
        self._h = handlers(self.state)
        self._feed_until(target_ns)
        self._on_state(self.state)

    def step(self, wall_dt_s: float) -> None:
        """Advances the replay by wall_dt_s of wall time (speed applied)."""
        with self.lock:
            seek, self._seek_ns = self._seek_ns, None
            playing, speed = self.playing, self.speed
        if seek is not None:
            self._do_seek(seek)
        elif playing:
            self._feed_until(min(self.t_ns + int(wall_dt_s * speed * 1e9), self.t_end_ns))
        if self.at_end:
            with self.lock:
                self.playing = False

    def run(self) -> None:
        last = time.monotonic()
        while not self.stop:
            time.sleep(0.005)
            now = time.monotonic()
            self.step(now - last)
            last = now
