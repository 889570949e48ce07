"""The twin and a peer as two real processes on LCM, inside a private network namespace.

`unshare -n` gives the test its own network stack with only a loopback interface; multicast is
routed onto lo, so no LCM packet can leave the machine (and parallel runs cannot hear each
other). Not being allowed to create the namespace is a failure, never a silent skip.
"""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
NETNS_SETUP = "ip link set lo up && ip route add 224.0.0.0/4 dev lo"


def run_in_private_netns(args, timeout_s):
    for tool in ("unshare", "ip"):
        if shutil.which(tool) is None:
            pytest.fail(f"'{tool}' is not installed: the LCM tests need util-linux unshare and iproute2 ip "
                        "to run inside a private network namespace")
    probe = subprocess.run(["unshare", "-n", "bash", "-c", NETNS_SETUP], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.fail("cannot create a private network namespace (unshare -n + loopback multicast route): "
                    f"{probe.stderr.strip()}. Run the tests as root or with CAP_SYS_ADMIN/CAP_NET_ADMIN; "
                    "LCM traffic of the tests must never reach a real network.")
    cmd = " ".join(f"'{a}'" for a in args)
    return subprocess.run(["unshare", "-n", "bash", "-c", f"{NETNS_SETUP} && exec {cmd}"],
                          capture_output=True, text=True, timeout=timeout_s)


def test_private_netns_has_only_loopback():
    r = run_in_private_netns(["ip", "-o", "link"], 30)
    assert r.returncode == 0, r.stderr
    links = [l.split(":")[1].strip() for l in r.stdout.splitlines()]
    assert links == ["lo"]


def test_twin_round_trip_over_lcm_between_two_processes(tmp_path):
    r = run_in_private_netns([sys.executable, str(HERE / "sim_lcm_peer.py"), str(tmp_path)], 180)
    assert r.returncode == 0, f"peer failed:\n{r.stderr[-4000:]}"
    res = json.loads(r.stdout.strip().splitlines()[-1])
    # Joint states at >= 100 Hz (configured 200 Hz).
    assert res["joint_state_hz"] >= 100.0, res
    # The commanded motion arrived and was executed: joint1 +0.3 rad, nothing else moved.
    assert res["joint1_moved_rad"] == pytest.approx(0.3, abs=1e-6)
    assert res["other_joints_max_change_rad"] < 1e-9
    # Depth frames decode with the configured size and a unit camera quaternion.
    assert res["depth_shape"] == [240, 320]
    assert res["depth_valid_fraction"] > 0.5
    assert res["depth_quat_norm"] == pytest.approx(1.0, abs=1e-9)
    assert res["n_detections"] >= 1
    # Clean SIGTERM shutdown with the monitor summary written.
    assert res["twin_exit_code"] == 0, res["twin_log_tail"]
    mon = res["monitor"]
    rejected = mon["rejected_messages"]
    assert rejected["joint_command"] == {"malformed": 2, "not_finite": 1, "bad_enum": 1, "wrong_type": 2,
                                         "auth_unauthenticated": 1, "auth_bad_tag": 1, "auth_unknown_key": 1}, rejected
    assert rejected["estop"] == {"wrong_type": 1, "auth_unauthenticated": 1}
    # Every valid command is received; each drain applies its newest (none is lost, older ones of a
    # drain are superseded), and the last one is always applied.
    fresh = mon["fresh_data"]
    assert fresh["commands_received"] == 60 and fresh["commands_seq_gaps"] == 0, fresh
    assert fresh["commands_applied"] + fresh["commands_superseded"] == 60, fresh
    assert fresh["last_applied_seq"] == 60 and mon["commands_accepted"] == fresh["commands_applied"]
    assert mon["auth"]["joint_command"]["accepted"] == 60
    assert mon["collisions"]["count"] == 0
    assert mon["velocity_violations"]["count"] == 0 and mon["joint_limit_violations"]["count"] == 0
    assert mon["published"]["joint_state"] > 100
