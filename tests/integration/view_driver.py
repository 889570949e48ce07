"""Integration test of the operator view in a real browser (netns_run.sh; real processes, real LCM):
the twin, pathformer_rt and pathformer-view, and Debian's Chromium driven headless by playwright
(software WebGL; no browser download: executable_path).

  netns_run.sh python view_driver.py --bin-dir build/cpp/apps/rt --lcm-py build/generated/python --out DIR

Checks: the page loads with no console errors; the 3D canvas renders a non-uniform frame; the arm
pose the page says it draws equals a joint state the twin published, and changes while the arm moves;
an instruction typed on the page becomes a task request the daemon admits as signed by the view's
key (its journal) and the twin executes (status ok); a malformed message on the bus is counted on
the page and the page keeps updating; the page's E-STOP stops the daemon's joint commands within one
command period of the estop_t on the bus and the arm comes to rest; the page's clear releases it.
Screenshots go to <out>/view_*.png, results to <out>/integration_view.json (with the view's CPU and
memory while streaming).

Timing: every wait is for an event (a status on the bus, a line on the page, a count in the page's
own log of drawn poses, joint states arriving) with a generous deadline, never a sleep that
assumes how fast the host is; the deadlines below are sized for a 2-core host at load 30. A check
whose purpose is motion (the twin executes the task, the e-stop stops a streaming arm) fails when
the daemon's watchdog refused every attempt, and says so (the trips, the host's load); a check
that only needs the arm to move to be meaningful (the mid-task screenshot) is reported as not
judged, with the reason, rather than failed. Nothing here widens a tolerance of what is asserted.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import driver
from driver import REPO, log

PORT = 8080
INSTRUCTION = "pick cube > place in container"
PAGE_TIMEOUT_MS = 240_000   # software WebGL on a loaded 2-core host: over 2 min to the first frame at load 30
PANEL_TIMEOUT_MS = 120_000  # a panel line / a count on a loaded page (pushed at 5 Hz; the browser runs niced)
TASK_TIMEOUT_S = 300.0      # a pick-and-place to its result (about 20 s on a quiet host)
BUS_TIMEOUT_S = 30.0        # a status / an e-stop on the bus after the event that causes it
REST_STATES = 100           # joint states judged for "at rest" after the e-stop (0.5 s at 200 Hz)
# The cube away from the page's default reach target (200, -230, 5) mm, so that the e-stop reach is free.
SCENE = {
    "density": "custom",
    "objects": [
        {"label": "cube", "shape": "box", "centre_m": [0.24, 0.02], "size_m": [0.045, 0.045, 0.045]},
        {"label": "can", "shape": "cylinder", "centre_m": [0.32, -0.08], "size_m": [0.033, 0.115]},
        {"label": "container", "shape": "container", "centre_m": [0.22, 0.32], "size_m": [0.22, 0.18, 0.09]},
    ],
}


class Taps(driver.LcmTap):
    """Joint states by utime, joint-command and e-stop arrival times (a separate LCM handle)."""

    def __init__(self, rig):
        self.js: dict[int, np.ndarray] = {}
        self.js_order: list[tuple[float, int]] = []
        self.cmds: list[float] = []
        self.cmd_utimes: list[int] = []
        self.estops: list[tuple[float, bool, str]] = []
        super().__init__(rig, [("joint_state", "joint_state_t", self._js, True),
                               ("joint_command", "joint_command_t", self._cmd, True),
                               ("estop", "estop_t", self._estop, False)])

    def _js(self, m, data, now):
        self.js[m.utime] = np.array(m.position_rad)
        self.js_order.append((now, m.utime))
        if len(self.js_order) > 60000:
            for _, u in self.js_order[:30000]:
                self.js.pop(u, None)
            del self.js_order[:30000]

    def _cmd(self, m, data, now):
        self.cmds.append(now)
        self.cmd_utimes.append(int(m.utime))

    def _estop(self, m, data, now):
        self.estops.append((now, bool(m.engage), m.source))


def _proc_cpu_s(pid: int) -> float:
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return -1.0


def _wait_port(port: int, timeout: float, proc=None) -> bool:
    """Until the port accepts, or `proc` exited (no point waiting for a dead server)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        if proc is not None and proc.poll() is not None:
            log("server exited before serving", proc.returncode)
            return False
        time.sleep(0.2)
    return False


def _wait(pred, timeout_s: float, step_s: float = 0.01):
    """pred() until truthy or the deadline: returns its last value."""
    end = time.monotonic() + timeout_s
    v = pred()
    while not v and time.monotonic() < end:
        time.sleep(step_s)
        v = pred()
    return v


def _load() -> float:
    return round(os.getloadavg()[0], 1)


def _drawn(page):
    """(utime, q) the page says it draws, or None."""
    m = re.search(r"measured \(drawn\) utime=(\d+) q=([-+0-9. ]+)", page.inner_text("body"))
    if not m:
        return None
    return int(m.group(1)), np.array([float(v) for v in m.group(2).split()])


# Records in the page every pose the Arm panel says it draws, as the DOM changes (no polling from
# here: on a loaded host a poll from the test sees only a few of them).
OBSERVE_DRAWN = """() => {
  window.__drawn = [];
  const re = /measured \\(drawn\\) utime=(\\d+) q=([-+0-9. ]+)/;
  let last = null;
  const note = () => {
    const m = (document.body.textContent || "").match(re);
    if (m && m[1] !== last) { last = m[1]; window.__drawn.push([performance.now(), m[1], m[2].trim()]); }
  };
  new MutationObserver(note).observe(document.body, {subtree: true, childList: true, characterData: true});
  note();
}"""


def _drawn_log(page) -> list[tuple[int, np.ndarray]]:
    return [(int(u), np.array([float(v) for v in q.split()])) for _, u, q in page.evaluate("window.__drawn")]


def _daemon_estop_utime(log_path: Path) -> int | None:
    """The daemon's own time (us) of handling the e-stop: its estop_engaged log line (ms resolution)."""
    m = None
    for line in log_path.read_text(errors="replace").splitlines():
        if "event=estop_engaged" in line and 'source="pathformer-view"' in line:
            m = re.search(r" t=(\d+\.\d+)", line)
    return None if m is None else int(round(float(m.group(1)) * 1e6))


def _pixels_vary(png: bytes) -> tuple[bool, int]:
    import io
    from PIL import Image
    im = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    colours = len(np.unique(im[:: max(1, len(im) // 20000)], axis=0))
    return bool(im.std(axis=0).max() > 2.0 and colours > 16), colours


def _standard_topics_check(path: Path, t) -> dict:
    """The session's Foxglove standard topics, each decoded with the schema the file carries: every
    topic present, the camera transform equal to the extrinsics the twin's depth frames carried, the
    last detections' box count equal to that message's detections, the TCP transform that of the
    recorded joint state with its utime (forward kinematics)."""
    from mcap.reader import make_reader

    from pathformer import robot
    from pathformer.view import foxglove_std
    got, depth_pose, dets, js = {}, None, {}, {}
    with open(path, "rb") as f:
        for schema, channel, msg in make_reader(f).iter_messages():
            if channel.topic in foxglove_std.topics():
                m = foxglove_std.protobuf_class(schema.name, schema.data).FromString(msg.data)
                got.setdefault(channel.topic, []).append(m)
            elif schema.encoding == "jsonschema" and schema.name == "pathformer_lcm.depth_frame_t" and depth_pose is None:
                d = json.loads(msg.data)
                depth_pose = d["T_base_camera_position_m"] + d["T_base_camera_quaternion_xyzw"]
            elif schema.name == "pathformer_lcm.detections_t" and channel.topic.endswith("DETECTIONS"):
                d = json.loads(msg.data)
                dets[d["utime"]] = d["n_detections"]
            elif schema.name == "pathformer_lcm.joint_state_t":
                d = json.loads(msg.data)
                js[d["utime"]] = d["position_rad"]
    missing = sorted(set(foxglove_std.topics()) - set(got))
    cams = [m for m in got.get(foxglove_std.TF_TOPIC, []) if m.child_frame_id == "camera"]
    tcps = [m for m in got.get(foxglove_std.TF_TOPIC, []) if m.child_frame_id == "tcp"]
    cam_ok = bool(cams) and depth_pose is not None and np.allclose(
        [cams[0].translation.x, cams[0].translation.y, cams[0].translation.z, cams[0].rotation.x, cams[0].rotation.y,
         cams[0].rotation.z, cams[0].rotation.w], depth_pose, atol=1e-12)
    det_pairs = [(len(m.entities[0].cubes), dets.get(m.entities[0].timestamp.seconds * 10**6
                                                     + m.entities[0].timestamp.nanos // 1000))
                 for m in got.get(foxglove_std.DETECTIONS_TOPIC, [])]
    det_ok = bool(det_pairs) and all(n == want for n, want in det_pairs)
    chain = robot.load_chain()
    tcp_err = []
    for m in tcps[:: max(1, len(tcps) // 50)]:
        u = m.timestamp.seconds * 10**6 + m.timestamp.nanos // 1000
        if u in js:
            T = robot.forward_kinematics(chain, np.array(js[u])[None])[0][0]
            tcp_err.append(float(np.max(np.abs(T[:3, 3] - [m.translation.x, m.translation.y, m.translation.z]))))
    return {"ok": not missing and cam_ok and det_ok and len(tcp_err) >= 5 and max(tcp_err) < 1e-9,
            "missing": missing, "counts": {k: len(v) for k, v in got.items()}, "camera_equals_extrinsics": cam_ok,
            "detection_boxes_match": det_ok, "detection_scenes": len(det_pairs), "tcp_checked": len(tcp_err), "tcp_max_err_m": max(tcp_err, default=None)}


def run(rig, args) -> dict:
    from playwright.sync_api import sync_playwright
    res: dict = {"checks": [], "figures": {}}

    def check(name, ok, **info):
        res["checks"].append({"name": name, "ok": bool(ok), **info})
        log("check", name, "ok" if ok else "FAIL", info)

    def not_judged(name, reason, **info):
        # Only for a check whose purpose is not motion and which the host's load left without
        # motion to judge: listed with its reason, not counted as passed.
        res.setdefault("not_judged", []).append({"name": name, "reason": reason, **info})
        log("check", name, "NOT JUDGED", reason, info)

    res["figures"]["load_at_start"] = _load()

    chromium = shutil.which("chromium")
    if chromium is None:
        raise SystemExit("Debian chromium is not installed (apt-get install -y chromium; .ci/debian-packages.txt)")
    # The browser runs niced: its software WebGL must not starve the twin's 200 Hz joint states
    # (the daemon's watchdog) on a small host; the page is a bystander, the twin is the robot.
    wrapper = rig.out / "chromium_niced.sh"
    wrapper.write_text(f'#!/bin/sh\nexec nice -n 15 {chromium} "$@"\n')
    wrapper.chmod(0o755)
    cache = rig.out / "view_cache"
    shutil.rmtree(cache, ignore_errors=True)
    cache.mkdir(parents=True)
    rig.env["PATHFORMER_CACHE"] = str(cache)          # the daemon's journal of this run
    taps = Taps(rig)
    rig.start_twin(scene_json=SCENE)
    rig.start_daemon()
    view_log = open(rig.out / "view_view.log", "w")
    session_mcap = rig.out / "view_session.mcap"
    view = subprocess.Popen([sys.executable, "-m", "pathformer.view", "--port", str(PORT), "--key-id", "cmd",
                             "--record", str(session_mcap)],
                            cwd=REPO / "python_train", env=rig.env, stdout=view_log, stderr=subprocess.STDOUT)
    console: list[tuple[str, str]] = []
    try:
        check("view_serves", _wait_port(PORT, 180, view))
        rig.wait_ready(timeout=180.0)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(wrapper), args=[
                "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": 960, "height": 600})
            page.on("console", lambda m: console.append((m.type, m.text)))
            page.on("pageerror", lambda e: console.append(("pageerror", str(e))))
            t0 = time.monotonic()
            page.goto(f"http://127.0.0.1:{PORT}", timeout=PAGE_TIMEOUT_MS)
            page.wait_for_selector("canvas", timeout=PAGE_TIMEOUT_MS)
            page.wait_for_function("document.body.innerText.includes('measured (drawn) utime=')",
                                   timeout=PAGE_TIMEOUT_MS)
            res["figures"]["page_load_s"] = round(time.monotonic() - t0, 1)
            page.evaluate(OBSERVE_DRAWN)
            shot = page.locator("canvas").first.screenshot(timeout=PAGE_TIMEOUT_MS)
            vary, colours = _pixels_vary(shot)
            check("canvas_renders", vary, distinct_colours=colours)

            # Malformed traffic on a channel the view decodes (status_t: the daemon only sends it).
            for i in range(5):
                rig.bus.publish(rig.ch["status"], b"\x00garbage" * (i + 1))
            # Waits for the count, not for the line (which reads "0 rejected" before they arrive).
            try:
                page.wait_for_function("() => { const m = document.body.innerText.match(/bus: ([0-9]+) rejected/);"
                                       " return m && Number(m[1]) >= 5; }", timeout=PANEL_TIMEOUT_MS)
            except Exception as e:      # reported as the check's failure below; the other checks still run
                log("malformed count did not reach 5", type(e).__name__)
            n_rej = int(re.search(r"bus: (\d+) rejected", page.inner_text("body")).group(1))
            check("malformed_counted_on_page", n_rej >= 5, rejected=n_rej)

            # Type the instruction and send it.
            box = page.locator("xpath=//*[text()='Instruction']/following::input[1]")
            box.fill(INSTRUCTION)
            box.press("Enter")
            cpu0, t_cpu0 = _proc_cpu_s(view.pid), time.monotonic()
            shot_saved, rids, final, task_trips = False, [], None, 0
            for attempt in range(1 + driver.MAX_RESENDS):   # resent only after a stale-state trip (load)
                t_send = time.monotonic()
                page.get_by_role("button", name="Send task", exact=True).dispatch_event("click")
                page.wait_for_function("(n) => (document.body.innerText.match(/sent task request [0-9]+/g) || [])"
                                       ".length > 0 && !document.body.innerText.includes('sent task request ' + n)",
                                       arg=str(rids[-1]) if rids else "none", timeout=PANEL_TIMEOUT_MS)
                rid = int(re.search(r"sent task request (\d+)", page.inner_text("body")).group(1))
                rids.append(rid)
                end = time.monotonic() + TASK_TIMEOUT_S
                final = None
                while time.monotonic() < end:
                    st = [m for _, m in rig.bus.statuses_of(rid)]
                    if not shot_saved and any(m.state == 2 for m in st):
                        # Mid-task: once the page has drawn a few poses of the moving arm (its own
                        # log of drawn poses grows), not after a fixed delay.
                        n = page.evaluate("window.__drawn.length")
                        try:
                            page.wait_for_function("(n) => window.__drawn.length >= n + 3", arg=n, timeout=20_000)
                        except Exception:
                            log("mid-task: the page drew fewer than 3 new poses in 20 s; screenshot anyway")
                        page.screenshot(path=str(rig.out / "view_midtask.png"), timeout=PAGE_TIMEOUT_MS)
                        shot_saved = True
                    final = next((m for m in st if m.result != 0), None)
                    if final is not None:
                        break
                    time.sleep(0.05)
                if final is None or final.result == 1 or "joint state" not in final.error_message:
                    break
                task_trips += 1
                rig.watchdog_trips.append({"task": INSTRUCTION, "attempt": attempt + 1, "last": final.error_message,
                                           "load": _load()})
                log("watchdog trip, resending from the page", final.error_message)
                # The daemon leaves stopped_stale_state after fresh joint states: wait for idle.
                rig.bus.wait_status(lambda m: m.state == 0, BUS_TIMEOUT_S, since=t_send)
            # Every pose the page said it drew (recorded in the page as the DOM changed, however late
            # the browser got to it) against the joint state the twin published with that utime (the
            # tap may get a state after the view did: wait until it has every drawn one, or 5 s).
            drawn = _drawn_log(page)

            def _tapped():
                with taps.lock:
                    return all(u in taps.js for u, _ in drawn[-20:])
            _wait(_tapped, 5.0)
            with taps.lock:
                samples = [(u, q, taps.js.get(u)) for u, q in drawn]
            res["figures"]["view_cpu_percent_streaming"] = round(
                100.0 * (_proc_cpu_s(view.pid) - cpu0) / (time.monotonic() - t_cpu0), 1)
            res["figures"]["view_rss_mb"] = round(_rss_mb(view.pid), 1)
            matched = [s for s in samples if s[2] is not None]
            exact = [s for s in matched if np.max(np.abs(s[1] - s[2])) <= 6e-5]   # printed with 4 decimals
            distinct = len({tuple(np.round(s[1], 3)) for s in matched})
            check("drawn_pose_is_a_published_joint_state", len(matched) >= 3 and len(exact) == len(matched)
                  and len(matched) >= 0.9 * len(samples),
                  samples=len(samples), matched=len(matched), exact=len(exact))
            check("drawn_pose_follows_the_arm", distinct >= 3, distinct_poses=distinct, watchdog_trips=task_trips)
            if shot_saved:
                check("midtask_screenshot", (rig.out / "view_midtask.png").stat().st_size > 10_000)
            elif task_trips == len(rids):
                not_judged("midtask_screenshot", "the daemon's watchdog stopped every attempt before it executed",
                           watchdog_trips=task_trips, load=_load())
            else:
                check("midtask_screenshot", False, reason="the task never reached executing")
            res["figures"]["task_attempts"] = len(rids)
            journal = cache / "journal.jsonl"
            recs = [json.loads(l) for l in journal.read_text().splitlines() if l.strip()] if journal.exists() else []
            got = [r for r in recs if r.get("request_id") == rid and r.get("event") == "received"]
            check("daemon_admitted_signed_request", bool(got) and got[0].get("key_id") == "cmd"
                  and got[0].get("instruction") == INSTRUCTION, journal=got[:1])
            check("twin_executed_task", final is not None and final.result == 1,
                  result=None if final is None else final.result, error=None if final is None else final.error_message,
                  attempts=len(rids), watchdog_trips=task_trips, load=_load())

            # A second browser that goes away mid-stream: the view says so and keeps serving the first.
            page2 = browser.new_page(viewport={"width": 640, "height": 400})
            page2.goto(f"http://127.0.0.1:{PORT}", timeout=PAGE_TIMEOUT_MS)
            page2.wait_for_function("document.body.innerText.includes('measured (drawn) utime=')", timeout=PAGE_TIMEOUT_MS)
            page.wait_for_function("document.body.textContent.includes('browsers: 2 connected')", timeout=PANEL_TIMEOUT_MS)
            page2.close()
            page.wait_for_function("document.body.textContent.includes('browsers: 1 connected, 1 disconnected')",
                                   timeout=PANEL_TIMEOUT_MS)
            n_drawn = page.evaluate("window.__drawn.length")
            page.wait_for_function("(n) => window.__drawn.length > n + 3", arg=n_drawn, timeout=PANEL_TIMEOUT_MS)
            check("browser_disconnect_shown_and_view_keeps_serving", view.poll() is None)

            # E-STOP mid-motion: the daemon's commands stop within one servo period of the estop_t.
            period_s = 1.0 / rig.cfg_servo_hz if hasattr(rig, "cfg_servo_hz") else 0.01
            streamed, reach_trips, reach_last = False, 0, ""
            for attempt in range(1 + driver.MAX_RESENDS):   # a loaded host may refuse a reach for stale joint states
                with taps.lock:
                    n0 = len(taps.cmds)
                t_click = time.monotonic()
                page.get_by_role("button", name="Reach", exact=True).dispatch_event("click")
                # Until 30 commands streamed (0.3 s of motion), or the daemon ended the request.
                end = time.monotonic() + TASK_TIMEOUT_S
                ended = None
                while time.monotonic() < end:
                    with taps.lock:
                        if len(taps.cmds) >= n0 + 30:
                            streamed = True
                            break
                    with rig.bus.lock:
                        ended = next((m for t, m in rig.bus.statuses if t >= t_click and m.result != 0
                                      and m.request_id > max(rids)), None)
                    if ended is not None:
                        break
                    time.sleep(0.002)
                if streamed:
                    break
                reach_last = ended.error_message if ended is not None else "no commands and no result"
                if ended is None or "joint state" not in ended.error_message:
                    break
                reach_trips += 1
                rig.watchdog_trips.append({"task": "reach (e-stop)", "attempt": attempt + 1, "last": reach_last,
                                           "load": _load()})
                rig.bus.wait_status(lambda m: m.state == 0, BUS_TIMEOUT_S, since=t_click)
            page.get_by_role("button", name="E-STOP", exact=True).dispatch_event("click")

            def _estop_seen():
                with taps.lock:
                    return next((t for t, engage, src in taps.estops if engage and src == "pathformer-view"), None)
            t_e = _wait(_estop_seen, BUS_TIMEOUT_S)
            # The daemon's own time of handling the e-stop (its log line), against the utime it put on
            # its joint commands: independent of when this process or the browser got scheduled.
            daemon_log = rig.out / "view_daemon.log"
            u_d = _wait(lambda: _daemon_estop_utime(daemon_log), BUS_TIMEOUT_S, 0.05)

            # Judged on REST_STATES joint states from 0.5 s after the e-stop reached the bus (and
            # every command in flight has arrived by then), however long the host takes to send them.
            def _rest_states():
                with taps.lock:
                    return sum(1 for t, _u in taps.js_order if t_e is not None and t > t_e + 0.5) >= REST_STATES
            _wait(_rest_states, BUS_TIMEOUT_S, 0.05)
            with taps.lock:
                cmd_u = list(taps.cmd_utimes)
                js_after = [taps.js[u] for t, u in taps.js_order if t_e is not None and t > t_e + 0.5]
            log_res_us = 1000                       # the log line's time has millisecond resolution
            after = [u for u in cmd_u if u_d is not None and u > u_d - log_res_us]
            before = [u for u in cmd_u if u_d is not None and u_d - 50_000 <= u <= u_d]
            last_after_ms = (max(after) - u_d) / 1e3 if after else 0.0
            check("estop_stops_commands_within_one_period", streamed and u_d is not None and bool(before)
                  and last_after_ms <= (period_s * 1e6 + log_res_us) / 1e3, last_command_after_ms=round(last_after_ms, 2),
                  command_period_ms=period_s * 1e3, commands_in_50ms_before=len(before),
                  daemon_estop_utime=u_d, reach_streamed=streamed, watchdog_trips=reach_trips,
                  **({} if streamed else {"reach_refused": reach_last, "load": _load()}))
            res["figures"]["estop_last_command_after_daemon_ms"] = round(last_after_ms, 2)
            rest = float(np.max(np.ptp(np.array(js_after), axis=0))) if len(js_after) >= REST_STATES else None
            check("arm_at_rest_after_estop", rest is not None and rest < 1e-3, joint_range_rad=rest,
                  states=len(js_after))
            st = rig.bus.wait_status(lambda m: m.state == 3, BUS_TIMEOUT_S, since=t_e or 0.0)
            check("daemon_in_estop", st is not None)
            page.wait_for_function("document.body.innerText.includes('e-stop: ENGAGED')", timeout=PANEL_TIMEOUT_MS)
            page.screenshot(path=str(rig.out / "view_estop.png"), timeout=PAGE_TIMEOUT_MS)
            t_c = time.monotonic()
            page.get_by_role("button", name="Clear e-stop", exact=True).dispatch_event("click")
            st = rig.bus.wait_status(lambda m: m.state != 3, BUS_TIMEOUT_S, since=t_c)
            check("clear_from_page_accepted", st is not None)
            check("view_alive", view.poll() is None)
            cpu_s = _proc_cpu_s(view.pid)
            view.terminate()                         # SIGTERM: the recording is closed
            view.wait(timeout=30)
            res["figures"]["view_cpu_s_total"] = round(cpu_s, 1)

            # The recording of this session plays back in the page.
            from pathformer.view import record
            rec = record.read_recording(session_mcap)
            js_utimes = set()
            t_js = rig.types.joint_state_t
            for _, k, d in rec.messages:
                if k == "joint_state":
                    js_utimes.add(t_js.decode(d).utime)
            res["figures"]["recording_mb"] = round(session_mcap.stat().st_size / 1e6, 2)
            res["figures"]["recording_s"] = round(rec.duration_s, 1)
            check("recording_complete", rec.complete and len(js_utimes) > 100, summary=rec.summary())
            check("recording_standard_topics", **_standard_topics_check(session_mcap, rig.types))
            replay = subprocess.Popen([sys.executable, "-m", "pathformer.view", "--port", str(PORT + 1),
                                       "--replay", str(session_mcap)], cwd=REPO / "python_train", env=rig.env,
                                      stdout=view_log, stderr=subprocess.STDOUT)
            try:
                check("replay_serves", _wait_port(PORT + 1, 180, replay))
                page3 = browser.new_page(viewport={"width": 960, "height": 600})
                page3.on("console", lambda m: console.append((m.type, m.text)))
                page3.on("pageerror", lambda e: console.append(("pageerror", str(e))))
                page3.goto(f"http://127.0.0.1:{PORT + 1}", timeout=PAGE_TIMEOUT_MS)
                page3.wait_for_function("document.body.innerText.includes('measured (drawn) utime=')",
                                        timeout=PAGE_TIMEOUT_MS)
                page3.evaluate(OBSERVE_DRAWN)
                page3.wait_for_function("window.__drawn.length >= 5", timeout=PANEL_TIMEOUT_MS)
                replayed = _drawn_log(page3)
                ok = [u for u, _q in replayed if u in js_utimes]
                check("replay_draws_recorded_joint_states", len(ok) == len(replayed) >= 5
                      and len({u for u, _ in replayed}) >= 5, drawn=len(replayed), recorded=len(ok))
                page3.screenshot(path=str(rig.out / "view_replay.png"), timeout=PAGE_TIMEOUT_MS)
            finally:
                replay.terminate()
                replay.wait(timeout=20)
            res["figures"]["load_at_end"] = _load()
            bad = [c for c in console if c[0] in ("error", "pageerror")]
            check("no_console_errors", not bad, errors=bad[:5])
            browser.close()
    finally:
        taps.close()
        if view.poll() is None:
            view.terminate()
            try:
                view.wait(timeout=10)
            except subprocess.TimeoutExpired:
                view.kill()
        view_log.close()
        rig.stop_twin()
    return res


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--lcm-py", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    if os.environ.get("PATHFORMER_IN_NETNS") != "1":
        print("view_driver.py: run me through netns_run.sh (private network namespace)", file=sys.stderr)
        return 2
    rig = driver.Rig(args, "view")
    from pathformer.sim.config import load_config
    rig.cfg_servo_hz = load_config(None).rates.servo_hz
    t0 = time.monotonic()
    try:
        res = run(rig, args)
    finally:
        rig.close()
    res["monitor"] = rig.monitor_totals()
    res["watchdog_trips_resent"] = rig.watchdog_trips
    res["wall_s"] = round(time.monotonic() - t0, 1)
    mon = res["monitor"]
    ok = all(c["ok"] for c in res["checks"]) and mon["collisions"] == 0 and mon["joint_limit_violations"] == 0 \
        and mon["velocity_violations"] == 0
    Path(args.out, "integration_view.json").write_text(json.dumps(res, indent=1, default=str))
    log("summary", json.dumps(res["figures"]), "PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
