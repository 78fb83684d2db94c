"""Real ROS 2 Jazzy across OS processes on loopback: a custom message, a service and an action.

Each pair runs as two separate Python processes in this session's private ROS_DOMAIN_ID with
localhost-only discovery (set in the root conftest.py and inherited by the children).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

PEER = str(Path(__file__).with_name("ros_peer.py"))


def _start(*args):
    return subprocess.Popen([sys.executable, PEER, *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))


def _finish(proc, timeout=40):
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
    return _finish(proc, timeout=10)


def test_environment_is_loopback_and_private_domain():
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 1 <= int(os.environ["ROS_DOMAIN_ID"]) <= 200


def test_custom_message_pub_sub_across_processes():
    listener = _start("listener", 5)
    talker = _start("talker", 1000)
    rc, out, err = _finish(listener)
    _stop(talker)
    assert rc == 0, err
    rows = [json.loads(line) for line in out.splitlines()]
    assert len(rows) == 5
    for row in rows:
        k = row["tensions_n"][0]
        assert row["tensions_n"] == [k, k + 0.5, k + 1.0]
        assert (row["min_n"], row["max_n"]) == (5.0, 100.0)
    firsts = [r["tensions_n"][0] for r in rows]
    assert firsts == sorted(firsts) and len(set(firsts)) == 5


def test_service_across_processes():
    server = _start("server")
    rc, out, err = _finish(_start("client", 0.5, -2.0, 3.25))
    _stop(server)
    assert rc == 0, err
    r = json.loads(out)
    assert r["feasible"] is True
    assert r["tensions_n"] == [0.5, -2.0, 3.25]
    assert r["ends"] == [[0.5 + k, -2.0 + 2 * k, 3.25 + 3 * k] for k in (1.0, 2.0, 3.0)]


def test_action_across_processes():
    server = _start("action_server")
    rc, out, err = _finish(_start("action_client", 7))
    _stop(server)
    assert rc == 0, err
    r = json.loads(out)
    assert abs(r["length_m"] - (4.0 ** 2 + 2.0 ** 2) ** 0.5) < 1e-12
    assert r["n_poses"] == 2 and r["convergence_len"] == 7
    # Feedback is best effort by design, but on loopback we expect most of it, in order.
    assert len(r["feedback"]) >= 3 and r["feedback"] == sorted(r["feedback"])
