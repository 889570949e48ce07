"""The soak's verdict arithmetic (tests/integration/soak.py): the growth judged between the first
sample after the warm-up and the end, what counts as a watchdog stop, the markdown verdict."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
import soak  # noqa: E402


def _series(values, step_s=5.0):
    return [{"t_s": i * step_s, "rss_kb": v, "fds": 10} for i, v in enumerate(values)]


def test_growth_is_judged_from_the_first_sample_after_the_warmup():
    # Fast start-up growth (100 -> 200) before the warm-up does not count; 200 -> 210 after it does.
    s = _series([100, 150, 200, 205, 210])
    g = soak.growth(s, "rss_kb", warmup_s=10.0, end={"rss_kb": 210, "fds": 10})
    assert g == {"start": 100, "after_warmup": 200, "end": 210, "growth": 0.05}


def test_growth_is_none_without_a_sample_after_the_warmup_or_an_end():
    s = _series([100, 110])
    assert soak.growth(s, "rss_kb", warmup_s=60.0, end={"rss_kb": 120}) is None
    assert soak.growth(s, "rss_kb", warmup_s=0.0, end=None) is None


def test_shrinking_is_negative_growth():
    g = soak.growth(_series([100, 200]), "rss_kb", warmup_s=5.0, end={"rss_kb": 150})
    assert g["growth"] == -0.25


def test_watchdog_stops_are_the_stale_joint_state_messages_only():
    assert soak.watchdog_stop("no joint state for 104 ms")
    assert soak.watchdog_stop("stopped_stale_state: no joint state within 100 ms")
    assert not soak.watchdog_stop("task: not found: can (seen: cup)")
    assert not soak.watchdog_stop("stopped: e-stop engaged")
    assert not soak.watchdog_stop("")


def _summary(checks):
    g = {"start": 1, "after_warmup": 2, "end": 2, "growth": 0.0}
    return {"duration_s": 60, "wall_s": 61, "warmup_s": 15, "load_average_1_5_15": {"start": [1, 1, 1], "end": [2, 2, 2]},
            "requests": {"sent": 3, "answered": 3, "lost": 0, "ok": 2, "failed": 1, "rejected": 0},
            "tasks": {"success_rate": 0.5, "ok": 1, "counted": 2, "stopped_on_purpose": 1,
                      "success_rate_without_watchdog_stops": 1.0, "watchdog_stopped": 1, "success_rate_judged": False},
            "estops": {"sent": 1, "honoured": 1, "cleared": 1},
            "bad_messages": {"sent": {"forged_tag": 20}, "admitted": []},
            "monitor": {"collisions": 0, "joint_limit_violations": 0},
            "watchdog": {"daemon_stale_state_stops": 1, "daemon_causes": {"no joint state for # ms": 1},
                         "twin_command_watchdog": {"trips": 2, "events": [{"silence_s": 0.12}, {"silence_s": 0.3}]}},
            "processes": {"daemon": {"rss_kb": g, "fds": g}}, "checks": checks, "pass": all(checks.values())}


def test_markdown_names_the_failed_invariants():
    md = soak.markdown(_summary({"every_request_terminal": True, "collisions_0": False}))
    assert "FAIL: collisions_0" in md
    assert "2 holds, longest silence 300 ms" in md
    assert "not judged" in md
    assert "PASS" in soak.markdown(_summary({"every_request_terminal": True}))
