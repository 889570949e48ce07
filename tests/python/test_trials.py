"""`pathformer trials` without processes: the trial plans (deterministic, inside the paper's ranges,
feasible), the instruction generator (names the target uniquely), the judge on monitor summaries
and the report (Wilson intervals, tables, resumable records). The end-to-end run against the twin
and the daemon is the integration test `integration_trials` (tests/integration/trials_smoke.py)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from pathformer.trials import judge, phrasing, plan, report
from pathformer.trials.runner import load_records


def test_d2_plan_is_deterministic_and_inside_the_papers_ranges():
    a, b = plan.d2_trials(3, 5), plan.d2_trials(3, 5)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert json.dumps(a) != json.dumps(plan.d2_trials(3, 6))
    assert len(a) == 3 * 2 * 3 and len({t["key"] for t in a}) == len(a)
    for t in a:
        (x0, x1), (y0, y1), (z0, z1) = plan.RANGES_MM[t["range"]]
        if t["task"] == "reach":
            x, y, z = t["target_mm"]
            assert x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1
            assert t["command"] == ["reach", str(x), str(y), str(z)]
        else:
            x, y = t["target_xy_mm"]
            assert x0 <= x <= x1 and y0 <= y <= y1
            objs = t["scene"]["objects"]
            assert objs[0]["label"] == t["target_label"] and t["command"] == ["task", f"pickup {t['target_label']}"]
            assert sum(o["label"] == t["target_label"] for o in objs) == 1   # the bench names it plainly


def test_d3_plan_gives_120_feasible_instructions_in_many_styles():
    ts = plan.d3_trials(120, 0)
    assert len(ts) == 120 and len({t["instruction"] for t in ts}) >= 100
    assert {t["density"] for t in ts} == {"medium", "heavy"}
    assert set(phrasing.RELATIONS) >= {t["destination"].get("relation") for t in ts} - {None}
    kinds = {t["destination"]["kind"] for t in ts}
    assert kinds == {"container", "relation", "table"}
    events = {e for t in ts for e in t["injected"]}
    assert events == {"slip", "object_moved", "occlusion", "obstacle_drift"}
    assert len({t["qualifier"] for t in ts}) >= 4
    for t in ts:
        o = t["scene"]["objects"]
        assert o[0]["label"] in plan.GRASPABLE and t["target_index"] == 0
        # no object reaches into the arm's base
        assert all(np.hypot(*x["centre_m"]) > plan.BASE_CLEAR_M for x in o)


def _obj(label, shape, x, y, size):
    return {"label": label, "shape": shape, "centre_m": [x, y], "size_m": size}


def test_qualifiers_name_the_target_with_a_margin():
    cups = [_obj("cup", "cylinder", 0.25, 0.10, [0.04, 0.09]), _obj("cup", "cylinder", 0.25, -0.10, [0.04, 0.09]),
            _obj("bottle", "cylinder", 0.30, 0.20, [0.035, 0.25])]
    ph = dict((p, k) for k, p in phrasing.target_phrases(cups, ["red", "red", "green"], 0))
    assert "the left {n}" in ph and "the right {n}" not in ph            # +y is the speaker's left
    assert "the {n} nearest the bottle" in ph
    assert not any("red" in p for p in ph)                                # both cups are red
    # 10 mm apart across: neither is "the left one"
    close = [_obj("cup", "cylinder", 0.25, 0.005, [0.04, 0.09]), _obj("cup", "cylinder", 0.40, -0.005, [0.04, 0.09])]
    ph = [p for _, p in phrasing.target_phrases(close, ["red", "blue"], 0)]
    assert "the left {n}" not in ph and "the blue {n}" not in ph and "the red {n}" in ph
    assert "the nearest {n}" in ph and "the front {n}" in ph


def test_instruction_never_calls_an_anchor_or_a_box_targets_bin_box():
    rng = np.random.default_rng(0)
    objs = [_obj("box", "box", 0.25, 0.1, [0.1, 0.1, 0.08]), _obj("container", "container", 0.25, -0.2, [0.2, 0.18, 0.09])]
    for _ in range(50):
        text, _ = phrasing.instruction(rng, objs, ["white", "blue"], 0, {"kind": "container", "index": 1})
        assert not text.lower().endswith("the box")


def _mon(**kw):
    m = {"collisions": {"count": 0}, "joint_limit_violations": {"count": 0},
         "velocity_violations": {"count": 0, "implied_count": 0}, "events": [], "held_final": {"label": "", "index": -1}}
    m.update(kw)
    return m


def test_judge_reach_needs_the_twins_tcp_within_10_mm_and_settled():
    t = {"suite": "d2", "task": "reach", "target_mm": [200.0, -230.0, 5.0]}
    ok = judge.judge(t, _mon(tcp_final_m=[0.2050, -0.2300, 0.005], joint_speed_final_rad_s=0.0), 0, "")
    assert ok["success"] and ok["tcp_error_mm"] == pytest.approx(5.0)
    far = judge.judge(t, _mon(tcp_final_m=[0.2120, -0.2300, 0.005], joint_speed_final_rad_s=0.0), 0, "")
    assert not far["success"] and far["daemon_ok"]                 # the daemon's claim is not trusted
    moving = judge.judge(t, _mon(tcp_final_m=[0.2, -0.23, 0.005], joint_speed_final_rad_s=0.5), 0, "")
    assert not moving["success"]
    hit = judge.judge(t, _mon(tcp_final_m=[0.2, -0.23, 0.005], joint_speed_final_rad_s=0.0,
                              collisions={"count": 1}), 0, "")
    assert hit["failure_mode"] == "collision"


def _pick_trial():
    return {"suite": "d2", "task": "pick", "target_index": 0,
            "scene": {"objects": [_obj("cube", "box", 0.2, -0.23, [0.045, 0.045, 0.045])]}}


def test_judge_pick_needs_a_30_mm_lift_and_the_object_held():
    t = _pick_trial()
    grasp = [{"event": "grasp", "index": 0}]
    held = {"label": "cube", "index": 0}
    up = judge.judge(t, _mon(objects_final=[{"position_m": [0.2, -0.23, 0.0225 + 0.08]}], held_final=held, events=grasp), 0, "")
    assert up["success"] and up["lift_mm"] == pytest.approx(80.0)
    low = judge.judge(t, _mon(objects_final=[{"position_m": [0.2, -0.23, 0.0225 + 0.02]}], held_final=held, events=grasp), 0, "")
    assert not low["success"] and low["failure_mode"] == "grasp"
    lost = judge.judge(t, _mon(objects_final=[{"position_m": [0.2, -0.23, 0.0225]}]), 1, "task: not found: cube (seen: can)")
    assert lost["failure_mode"] == "no_state"


def _d3_trial(dest):
    objs = [_obj("cube", "box", 0.2, -0.2, [0.045, 0.045, 0.045]),
            _obj("container", "container", 0.25, 0.15, [0.22, 0.18, 0.09]),
            _obj("bottle", "cylinder", 0.30, -0.1, [0.035, 0.25])]
    return {"suite": "d3", "task": "pick_place", "target_index": 0, "injected": [], "destination": dest,
            "scene": {"objects": objs}}


def _final(cube_xyz, others=((0.25, 0.15, 0.045), (0.30, -0.1, 0.125))):
    return [{"position_m": list(cube_xyz)}] + [{"position_m": list(o)} for o in others]


def test_judge_d3_container_relation_and_failure_modes():
    t = _d3_trial({"kind": "container", "index": 1})
    ev = [{"event": "grasp", "index": 0}, {"event": "release", "index": 0}]
    ok = judge.judge(t, _mon(objects_final=_final((0.26, 0.16, 0.033)), events=ev), 0, "")
    assert ok["success"] and ok["placement_error_mm"] == pytest.approx(14.1, abs=0.1)
    off = judge.judge(t, _mon(objects_final=_final((0.26, 0.30, 0.0225)), events=ev), 0, "")
    assert not off["success"] and off["failure_mode"] == "placement"
    pushed = judge.judge(t, _mon(objects_final=_final((0.26, 0.16, 0.033), ((0.25, 0.15, 0.045), (0.35, -0.1, 0.125))),
                                 events=ev), 0, "")
    assert pushed["failure_mode"] == "disturbed"
    wrong = judge.judge(t, _mon(objects_final=_final((0.2, -0.2, 0.0225)), events=[{"event": "grasp", "index": 2}]), 0, "")
    assert wrong["failure_mode"] == "mis_identification"
    amb = judge.judge(t, _mon(objects_final=_final((0.2, -0.2, 0.0225))), 1, "task: ambiguous: 2 cubes; say which")
    assert amb["failure_mode"] == "mis_identification"
    occ = dict(t, injected=["occlusion"])
    assert judge.judge(occ, _mon(objects_final=_final((0.2, -0.2, 0.0225))), 1,
                       "re-grounding: not found: cube (seen: bottle)")["failure_mode"] == "occlusion"
    assert judge.judge(occ, _mon(objects_final=_final((0.2, -0.2, 0.0225))), 1,   # before the occluder came
                       "task: not found: cube (seen: bottle)")["failure_mode"] == "no_state"
    # left of the bottle (+y): the cube's footprint 10-70 mm beyond the bottle's
    left = _d3_trial({"kind": "relation", "relation": "left of", "anchor": 2})
    good = judge.judge(left, _mon(objects_final=_final((0.30, -0.1 + 0.035 + 0.0225 + 0.03, 0.0225)), events=ev), 0, "")
    assert good["success"]
    wrong_side = judge.judge(left, _mon(objects_final=_final((0.30, -0.1 - 0.035 - 0.0225 - 0.03, 0.0225)), events=ev), 0, "")
    assert wrong_side["failure_mode"] == "placement"


def test_classify_error_maps_the_daemons_statuses():
    c = judge.classify_error
    assert c("stopped_stale_state: no joint state within 100 ms", []) == "stale_state"
    assert c("task: the approach above the cube is blocked or out of reach", []) == "blocked_grasp"
    assert c("plan: no path found", []) == "planning"
    assert c("task: cannot place: container full", []) == "planning"
    assert c("grasp missed: the gripper holds nothing", []) == "grasp"
    assert c("task: 'pick up the shiny cup': unknown word 'shiny' before 'cup'", []) == "language"


def test_wilson_interval():
    assert report.wilson(0, 0) == (0.0, 1.0)
    lo, hi = report.wilson(100, 100)
    assert hi == 1.0 and 0.96 < lo < 0.97
    lo, hi = report.wilson(50, 100)
    assert lo < 0.5 < hi and hi - lo == pytest.approx(0.19, abs=0.01)


def _rec(key, source, ok, mode=None, task="reach", rng="range1"):
    return {"suite": "d2", "task": task, "range": rng, "key": key, "detection_source": source, "success": ok,
            "failure_mode": mode, "collisions": 0, "limit_violations": 0, "trial_wall_s": 10.0, "tcp_error_mm": 2.0}


def test_report_summary_side_by_side_and_resumable_records(tmp_path):
    recs = [_rec("d2/reach/range1/0", "perception", True), _rec("d2/reach/range1/1", "perception", False, "no_state"),
            _rec("d2/reach/range1/0", "oracle", True), _rec("d2/reach/range1/1", "oracle", True)]
    p = tmp_path / "trials.jsonl"
    p.write_text("".join(json.dumps(r) + "\n" for r in recs) + '{"cut by a ki')   # a torn last line is skipped
    assert len(load_records(p)) == 4
    s = report.write(tmp_path, "d2", 0)
    c = s["sources"]["perception"]["cells"]["reach"]["range1"]
    assert (c["k"], c["n"]) == (1, 2) and c["failure_modes"] == {"no_state": {"count": 1, "rate": 0.5}}
    assert s["cost_of_perception"]["perception_fails_oracle_ok"] == {"no_state": 1}
    md = (tmp_path / "summary.md").read_text()
    assert "perception SR" in md and "oracle SR" in md and "97.5" in md
    assert (tmp_path / "d2.png").stat().st_size > 10_000
    first = (tmp_path / "summary.json").read_text()
    report.write(tmp_path, "d2", 0)
    assert (tmp_path / "summary.json").read_text() == first


def test_trial_frames_are_the_trials_own_twin():
    """python -m pathformer.trials.frames: the trial's scene, palette and truth, fresh noise each frame."""
    import os
    os.environ.setdefault("MUJOCO_GL", "egl")
    from pathformer.trials import frames as tf
    trial = plan.d2_trial(0, "pick", "range1", 0)
    out = tf.trial_frames(trial, 2)
    assert len(out) == 2
    (rec, depth, rgb), (rec2, depth2, _) = out
    assert rec["sequence"] == trial["key"] and rec["instruction"] == trial["instruction"]
    assert rec["objects"][rec["target"]]["label"] == trial["target_label"]
    assert rec["objects"][rec["target"]]["visible_px"] > 50
    assert rec["destination"] == -1
    assert depth.shape == (rec["height"], rec["width"], 2) and rgb.shape == (rec["height"], rec["width"], 3)
    assert (depth != depth2).any(), "each frame draws its own depth noise"


def test_trial_frames_only_takes_d3_indices(tmp_path, capsys):
    """trials.frames --only: d3 trial indices; anything else is a clear error and writes nothing."""
    from pathformer.trials import frames as tf
    assert tf.main(["--suite", "d2", "--only", "3", "--out", str(tmp_path / "a")]) == 2
    assert "d3" in capsys.readouterr().err
    assert tf.main(["--suite", "d3", "--only", "3;9", "--out", str(tmp_path / "b")]) == 2
    assert "--only" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_only_picks_trial_indices_and_refuses_anything_else():
    from pathformer.trials.plan import parse_only
    assert parse_only("7") == [7]
    assert parse_only("7, 8") == [7, 8]
    for bad in ("", "x", "7,-1", "7;8"):
        with pytest.raises(ValueError, match="--only"):
            parse_only(bad)
    # The indices are the plan's own: running one alone gives the same trial as the full run.
    full = plan.trials("d3", 10, 0)
    assert [t["index"] for t in full] == list(range(10))


def test_beside_destination_needs_room_for_the_targets_footprint(monkeypatch):
    from pathformer.scenes import Scene, SceneObject
    from pathformer.trials import arm_clear
    # The footprint rule alone (the whole arm's is the next test's: beside this cereal box it refuses).
    monkeypatch.setattr(arm_clear, "arm_fits", lambda *a, **k: True)
    book = SceneObject("book", "box", (-0.35, 0.10), (0.159, 0.236, 0.035))
    # A cereal box whose right side (-y) is free for a TCP column but not for the book: the
    # book's footprint there would reach into the arm's base (the trial that hit link_base).
    cereal = SceneObject("cereal", "box", (-0.11, 0.176), (0.062, 0.184, 0.283))
    objs = [book, cereal]
    free = plan._free_mask(Scene("medium", tuple(objs)))
    held = 3
    assert not plan._beside_ok(objs, free, 1, (0.0, -1.0), held)
    # Behind it (+x) the book would reach into the base too; to its left (+y) there is room.
    assert not plan._beside_ok(objs, free, 1, (1.0, 0.0), held)
    assert plan._beside_ok(objs, free, 1, (0.0, 1.0), held)
    # ... unless another object stands where the book would go (but not on the TCP's column).
    can = SceneObject("can", "cylinder", (-0.05, 0.44), (0.033, 0.115))
    objs2 = [book, cereal, can]
    assert not plan._beside_ok(objs2, plan._free_mask(Scene("medium", tuple(objs2))), 1, (0.0, 1.0), held)


def test_arm_fits_refuses_a_pick_behind_a_tall_neighbour():
    from pathformer.scenes import Scene, SceneObject
    from pathformer.trials import arm_clear
    # A cube behind the base with a cereal box between it and the base: the TCP column above
    # the cube is free, but every tool-down posture at the grasp puts the forearm into the box's
    # top (the D3 trial that the daemon refused with "the goal is in collision").
    cube = SceneObject("cube", "box", (-0.314, 0.231), (0.047, 0.041, 0.044))
    cereal = SceneObject("cereal", "box", (-0.263, 0.100), (0.07, 0.181, 0.267))
    free = plan._free_mask(Scene("medium", (cube, cereal)))
    wps = plan._pick_waypoints(cube, free, plan.DEFAULT_SPEC, plan.TaskConfig())
    assert wps is not None  # what the harness checked before: the column alone
    grasp = np.array(wps[1]["cell"], float) * plan.DEFAULT_SPEC.resolution_m
    assert not arm_clear.arm_fits(grasp, [cereal])
    assert not plan._arm_can_pick(Scene("medium", (cube, cereal)), 0, free)
    # The same box beside the cube but off the arm's way (farther from the base), and no box.
    aside = SceneObject("cereal", "box", (-0.40, 0.100), (0.07, 0.181, 0.267))
    assert arm_clear.arm_fits(grasp, [aside])
    assert arm_clear.arm_fits(grasp, [])
    # The clearance is the planner's padding, read from the daemon's config.
    assert 0.0 < arm_clear.collision_padding_m() <= 0.05


def test_d3_targets_leave_room_for_the_whole_arm():
    from pathformer.scenes import Scene, SceneObject
    # Seed 0's trials 10, 11, 19 and 25 drew targets behind a kettle, a cereal box or a bottle
    # as tall as the arm's path, whose columns were free: each is redrawn or still pickable.
    for i in (10, 11, 19, 25):
        t = plan.d3_trial(0, i)
        objs = tuple(SceneObject(o["label"], o["shape"], tuple(o["centre_m"]), tuple(o["size_m"]))
                     for o in t["scene"]["objects"])
        scene = Scene(t["density"], objs)
        assert plan._arm_can_pick(scene, 0, plan._free_mask(scene)), (i, t["instruction"])


def test_beside_destination_needs_room_for_the_whole_arm(monkeypatch):
    from pathformer.scenes import Scene, SceneObject
    from pathformer.trials import arm_clear, phrasing
    # Seed 0's trial 86 asked for the cube to the right of a bottle where every tool-down posture
    # at the release puts the arm into the bottle (the daemon: "no free table spot ... within
    # reach"). Without the arm check the plan draws it again; with it, that spot is refused.
    with monkeypatch.context() as m:
        m.setattr(arm_clear, "arm_fits", lambda *a, **k: True)
        old = plan.d3_trial(0, 86)
    assert old["destination"]["kind"] == "relation"
    objs = [SceneObject(o["label"], o["shape"], tuple(o["centre_m"]), tuple(o["size_m"]))
            for o in old["scene"]["objects"]]
    free = plan._free_mask(Scene(old["density"], tuple(objs)))
    held = plan.scenes_mod.top_cell_z(objs[0]) + 1
    rel = phrasing.RELATIONS[old["destination"]["relation"]]
    assert not plan._beside_ok(objs, free, old["destination"]["anchor"], rel, held)
    new = plan.d3_trial(0, 86)
    assert new["instruction"] != old["instruction"]
