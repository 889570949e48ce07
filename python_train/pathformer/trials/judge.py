"""Success and failure mode of one trial, from the twin's monitor summary (its ground truth: where
every object ended, what the gripper holds, where the TCP is, contacts, limit checks) and the
daemon's final status. The daemon's own claim of success is recorded but never trusted.

Success (docs/trials.md):
  reach       the TCP within REACH_TOL_MM of the target and the arm settled (max joint speed below
              SETTLED_RAD_S when the task ended)
  pick        the named object lifted at least LIFT_MIN_M and held at the end
  d3          the named object released inside the named container, or on the table within the
              named relation's band of the anchor (SPOT_TOL_M slack), nothing else moved more than
              DISTURB_M, no collision
All: no collision, no joint-limit or velocity violation.
"""
from __future__ import annotations

import numpy as np

from ..scenes import CONTAINER_WALL_M
from . import phrasing

REACH_TOL_MM = 10.0
SETTLED_RAD_S = 0.01
LIFT_MIN_M = 0.030
DISTURB_M = 0.020
SPOT_TOL_M = 0.020
BESIDE_MAX_GAP_M = 0.070     # the task builder's beside_max_gap_m
ON_TABLE_TOL_M = 0.015       # an object on the table: its centre within this of half its height
# Failure modes, in the order of the paper's table and then the rest.
MODES = ("no_state", "occlusion", "blocked_grasp", "mis_identification", "language", "grasp", "placement",
         "planning", "collision", "limit_violation", "disturbed", "stale_state", "timeout", "other")


def _half_xy(o: dict) -> np.ndarray:
    s = o["size_m"]
    return np.array([s[0], s[0]]) if o["shape"] == "cylinder" else np.array([s[0] / 2, s[1] / 2])


def _start_pos(o: dict) -> np.ndarray:
    return np.array([o["centre_m"][0], o["centre_m"][1], o["size_m"][-1] / 2])


def _final(mon: dict, i: int) -> np.ndarray | None:
    objs = mon.get("objects_final") or []
    return np.asarray(objs[i]["position_m"], float) if i < len(objs) else None


def _safety(mon: dict) -> tuple[int, int]:
    col = int(mon.get("collisions", {}).get("count", 0))
    lim = int(mon.get("joint_limit_violations", {}).get("count", 0)) + \
        int(mon.get("velocity_violations", {}).get("count", 0)) + \
        int(mon.get("velocity_violations", {}).get("implied_count", 0))
    return col, lim


def classify_error(err: str, injected: list[str]) -> str:
    """Failure mode from the daemon's error message (the status text of docs/language.md and of
    the daemon's request handling)."""
    e = err.lower()
    if "stale" in e or "no joint state" in e:
        return "stale_state"
    if "timed out" in e or "timeout" in e:
        return "timeout"
    if "not found" in e or "no detections" in e or "nothing seen" in e:
        # The injected occlusion starts with the first joint command, after the task was grounded:
        # only a target lost while re-grounding can be its doing.
        return "occlusion" if "occlusion" in injected and "re-grounding" in e else "no_state"
    if "ambiguous" in e or "cannot tell colour" in e:
        return "mis_identification"
    if "unknown word" in e or "unknown action" in e or "cannot parse" in e:
        return "language"
    if "approach above" in e:
        return "blocked_grasp"
    if "grasp missed" in e:
        return "grasp"
    if any(w in e for w in ("plan", "cannot place", "blocked", "out of reach", "outside", "re-grounding", "no path")):
        return "planning"
    return "other"


def _grasped(mon: dict) -> list[int]:
    return [int(e["index"]) for e in mon.get("events", []) if e.get("event") == "grasp" and "index" in e]


def judge_reach(trial: dict, mon: dict) -> dict:
    tcp = mon.get("tcp_final_m")
    err = None if tcp is None else float(np.linalg.norm(np.asarray(tcp) * 1e3 - np.asarray(trial["target_mm"])))
    settled = mon.get("joint_speed_final_rad_s", np.inf) < SETTLED_RAD_S
    return {"tcp_error_mm": None if err is None else round(err, 2), "settled": bool(settled),
            "goal_ok": err is not None and err <= REACH_TOL_MM and settled}


def judge_pick(trial: dict, mon: dict) -> dict:
    t = trial["target_index"]
    o = trial["scene"]["objects"][t]
    fin = _final(mon, t)
    lift = None if fin is None else float(fin[2] - _start_pos(o)[2])
    held = mon.get("held_final", {}).get("index") == t
    grasped = _grasped(mon)
    wrong = [g for g in grasped if g != t]
    return {"lift_mm": None if lift is None else round(lift * 1e3, 1), "held_at_end": bool(held),
            "grasp_ok": bool(held and lift is not None and lift >= LIFT_MIN_M), "wrong_object": bool(wrong),
            "goal_ok": bool(held and lift is not None and lift >= LIFT_MIN_M)}


def _placed(trial: dict, mon: dict, fin: np.ndarray) -> tuple[bool, float | None]:
    """Whether object 0 ended at its destination, and its placement error in mm (distance to the
    container's centre; beyond the relation's band for a table spot; None for the plain table)."""
    objs = trial["scene"]["objects"]
    o = objs[trial["target_index"]]
    dest = trial["destination"]
    on_table = abs(fin[2] - o["size_m"][-1] / 2) <= ON_TABLE_TOL_M
    if dest["kind"] == "container":
        b = objs[dest["index"]]
        c = _final(mon, dest["index"])
        if c is None:
            return False, None
        d = np.abs(fin[:2] - c[:2])
        inner = np.array([b["size_m"][0], b["size_m"][1]]) / 2 - CONTAINER_WALL_M
        inside = bool(np.all(d < inner)) and fin[2] < b["size_m"][2] + o["size_m"][-1]
        return inside, round(float(np.hypot(*(fin[:2] - c[:2]))) * 1e3, 1)
    if dest["kind"] == "table":
        return bool(on_table), None
    a = objs[dest["anchor"]]
    af = _final(mon, dest["anchor"])
    if af is None:
        return False, None
    off = fin[:2] - af[:2]
    ha, ho = _half_xy(a), _half_xy(o)
    # Gap between the two footprints along each axis (negative: they overlap along that axis).
    gap = np.abs(off) - ha - ho
    direction = phrasing.RELATIONS[dest["relation"]]
    if direction is None:   # next to / beside: beside on some side, not on top
        along = int(np.argmax(gap))
        g = float(gap[along])
        across_ok = bool(gap[1 - along] <= SPOT_TOL_M)
    else:
        ax = 0 if direction[0] != 0 else 1
        sign = np.sign(direction[ax])
        g = float(sign * off[ax] - ha[ax] - ho[ax])
        across_ok = bool(abs(off[1 - ax]) <= ha[1 - ax] + ho[1 - ax] + SPOT_TOL_M)
    miss = max(0.0, -g - SPOT_TOL_M / 2, g - BESIDE_MAX_GAP_M - SPOT_TOL_M)
    ok = on_table and across_ok and -SPOT_TOL_M / 2 <= g <= BESIDE_MAX_GAP_M + SPOT_TOL_M
    return bool(ok), round(miss * 1e3, 1)


def judge_d3(trial: dict, mon: dict) -> dict:
    t = trial["target_index"]
    objs = trial["scene"]["objects"]
    fin = _final(mon, t)
    grasped = _grasped(mon)
    held_end = mon.get("held_final", {}).get("index") == t
    grasp_ok = t in grasped
    placed, err = (False, None) if fin is None or held_end or not grasp_ok else _placed(trial, mon, fin)
    moved = []
    dest_idx = {trial["destination"].get("index"), trial["destination"].get("anchor")} - {None}
    for k, o in enumerate(objs):
        f = _final(mon, k)
        if k == t or f is None:
            continue
        d = float(np.hypot(*(f[:2] - _start_pos(o)[:2])))
        if d > DISTURB_M:
            moved.append({"label": o["label"], "index": k, "moved_mm": round(d * 1e3, 1), "destination": k in dest_idx})
    return {"grasp_ok": bool(grasp_ok), "wrong_object": bool([g for g in grasped if g != t]),
            "placement_ok": bool(placed), "placement_error_mm": err, "disturbed": moved,
            "goal_ok": bool(placed and not moved)}


def judge(trial: dict, mon: dict, rc: int | None, err: str) -> dict:
    """The record's judged fields: success, failure_mode and what they rest on."""
    col, lim = _safety(mon)
    if trial["suite"] == "d2":
        j = judge_reach(trial, mon) if trial["task"] == "reach" else judge_pick(trial, mon)
    else:
        j = judge_d3(trial, mon)
    j.update(collisions=col, limit_violations=lim, daemon_ok=rc == 0)
    success = bool(j["goal_ok"] and col == 0 and lim == 0)
    mode = None
    if not success:
        if col:
            mode = "collision"
        elif lim:
            mode = "limit_violation"
        elif j.get("wrong_object"):
            mode = "mis_identification"
        elif rc != 0:
            mode = classify_error(err, trial.get("injected", []))
        elif trial["suite"] == "d2":
            mode = "grasp" if trial["task"] == "pick" else "other"
        elif not j["grasp_ok"]:
            mode = "grasp"
        elif not j["placement_ok"]:
            mode = "placement"
        else:
            mode = "disturbed"
    j.update(success=success, failure_mode=mode)
    return j
