"""The adapter's own timers. The SDK notices a stalled report stream only after about 4 s (its
socket timeout, three times over) and a servo_j can block its caller for the SDK's 2 s timeout;
the project's joint-state watchdog is 100 ms. So the adapter times both itself:

  Freshness  stamped in the SDK's report callback (the report thread); a gap over timeout_s trips it
  InFlight   stamped around every servo_j by the servo thread; one in flight over limit_s trips it

Both are read by the supervisor thread, which shares no lock with the servo calls: a stamp is one
float assignment (atomic under the GIL), so reading never waits for the thread being timed.
"""
from __future__ import annotations

import time


class Freshness:
    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self.last_s: float | None = None      # monotonic time of the last report
        self.max_gap_s = 0.0
        self.gaps_over = 0

    def tick(self, now_s: float | None = None) -> None:
        now_s = time.monotonic() if now_s is None else now_s
        if self.last_s is not None:
            gap = now_s - self.last_s
            if gap > self.max_gap_s:
                self.max_gap_s = gap
            if gap > self.timeout_s:
                self.gaps_over += 1
        self.last_s = now_s

    def reset(self) -> None:
        self.last_s = None

    def age_s(self, now_s: float | None = None) -> float:
        if self.last_s is None:
            return float("inf")
        return (time.monotonic() if now_s is None else now_s) - self.last_s

    def fresh(self, now_s: float | None = None) -> bool:
        return self.age_s(now_s) <= self.timeout_s


class InFlight:
    def __init__(self, limit_s: float):
        self.limit_s = limit_s
        self.since_s: float | None = None     # monotonic start of the call in flight, None = none

    def start(self) -> None:
        self.since_s = time.monotonic()

    def end(self) -> None:
        self.since_s = None

    def age_s(self, now_s: float | None = None) -> float:
        s = self.since_s
        return 0.0 if s is None else (time.monotonic() if now_s is None else now_s) - s

    def blocked(self, now_s: float | None = None) -> bool:
        return self.age_s(now_s) > self.limit_s
