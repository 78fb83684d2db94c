"""Injected faults through the whole graph on the fake rig (the reliability tests).

In file order on one graph: a tension sensor goes silent in the middle of a motion (detected by name
within a bounded time, object held, mission HARDWARE_FAULT, tensions in limits, reset refused while
silent, the next goal reached); the local planner killed mid-motion
(setpoints_stale, the coordinator holds the arms, restart + reset, the next goal reached; the restarted
planner is stopped at the end of that test, so every test that needs one runs before it); eight
faults at rest (reported by name in system_status and /diagnostics, goals refused while they last,
reset after); finally the emulator's own account: no out-of-limit command reached a card and no
physical tension left the limits over the whole run. A lossy motion card mid-motion runs on a fresh
graph of its own (test_system_link_faults.py): the online coordination's tension level creeps over
consecutive goals (README, "Not done yet"), and more goals on this graph pushed it into T_max.

The fake rig runs its MuJoCo plant (issue 16: the fault detection must hold on physics). "The next goal
reached" after a reset is :func:`graph_harness.assert_recovered_goal`: NONE, or the mission's settle
TIMEOUT with the payload inside the goal tolerance, swinging (the motion's swing is issue 17's; measured
in CI: a recovered goal 0.014 m from the goal after 10 s of swing).
"""
from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode
from mcss_control.run_analysis import analyse_truth

sys.path.insert(0, str(Path(__file__).resolve().parent))  # --import-mode=importlib adds no test folder
from graph_harness import (assert_recovered_goal, goal_in_motion, graph_and_client,  # noqa: E402
                           stop_and_check_the_emulator)

SC = load_scenario("scenario1")
STALE_AFTER_S = 0.5  # mcss.yaml


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    with graph_and_client(tmp_path_factory.mktemp("faults")) as gc:
        yield gc


def test_silent_tension_sensor_mid_motion_is_detected_held_and_reset(graph):
    g, client = graph
    out = {}
    feedback = []

    def run():
        out["result"], fb = client.move_object(SC.goal_m, timeout_s=240)
        feedback.extend(fb)

    th = threading.Thread(target=run)
    th.start()
    deadline = time.monotonic() + 120
    while not any(f.phase == "executing" for f in _feedback(client)) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(4.0)  # well into the motion
    reply = g.set_faults(tension_silent=True, robots=[1])  # robot index 1 = robot_2's DAQ channel
    t_inject = time.monotonic()
    assert reply["ok"] and reply["faults"]["tension_silent"] is True
    th.join(timeout=120)
    assert not th.is_alive()
    res = out["result"]
    assert res.error_code == int(ErrorCode.HARDWARE_FAULT), res.error_msg
    assert "tension_stale:robot_2" in res.error_msg
    faulted = [t for (t, state, faults) in client.status_log
               if t >= t_inject and state == "FAULT" and "tension_stale:robot_2" in faults]
    assert faulted, client.status_log[-5:]
    detection_s = faulted[0] - t_inject
    print(f"\ntension_silent robot_2: FAULT seen {detection_s * 1e3:.0f} ms after the injection "
          f"(stale_after_s {STALE_AFTER_S})")
    assert detection_s < STALE_AFTER_S + 1.0
    # the hold: the object comes to rest, and no physical tension left the limits at any point
    time.sleep(3.0)
    rows = g.truth_rows()
    states = [r for r in rows if r.get("kind") == "state"]
    tail = [r for r in states if r["t_s"] >= states[-1]["t_s"] - 1.5]
    assert np.max(np.ptp(np.array([r["object_m"] for r in tail]), axis=0)) < 0.01
    truth = analyse_truth(rows, SC)
    assert truth.samples_outside_limits == 0 and truth.collision_samples == 0
    # reset is refused while the sensor is still silent, accepted once it is back
    refused = client.trigger("reset")
    assert not refused.success and "tension_stale:robot_2" in refused.message
    assert g.set_faults()["ok"]
    time.sleep(1.0)
    ok = client.trigger("reset")
    assert ok.success, ok.message
    res, _ = client.move_object(SC.goal_m, timeout_s=240)
    assert_recovered_goal(g, res, SC.goal_m)


def _feedback(client):
    return client.last_feedback


def _process_of(g, module: str):
    """(pid, argv) of this graph's process running ``module`` (found by its params file in /proc)."""
    key = str(g.log_dir / "params.yaml")
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                argv = [a.decode() for a in (p / "cmdline").read_bytes().split(b"\0") if a]
            except OSError:
                continue
            if module in argv and key in argv:
                return int(p.name), argv
    raise AssertionError(f"{module} of this graph not found")


_AFTER_KILL: dict = {}  # the truth rows of the last 1.5 s of the hold after the kill (for the swing test)


def test_local_planner_killed_mid_motion_holds_then_restarts(graph):
    import os
    import signal
    import subprocess

    g, client = graph
    if client.status is not None and client.status.state_name in ("FAULT", "HOLDING"):
        assert client.trigger("reset").success
    came_from = [r for r in g.truth_rows() if r.get("kind") == "state"][-1]["object_m"]
    th, out = goal_in_motion(client, (0.5, -1.0, 3.0), 3.0, "the kill")
    pid, argv = _process_of(g, "mcss_planning.nodes.local_planner")
    os.kill(pid, signal.SIGKILL)
    t_kill = time.monotonic()
    th.join(timeout=90)
    assert not th.is_alive()
    res = out["r"]
    assert res.error_code == int(ErrorCode.HARDWARE_FAULT) and "setpoints_stale" in res.error_msg, res.error_msg
    seen = [t for (t, state, faults) in client.status_log if t >= t_kill and "setpoints_stale" in faults]
    print(f"\nlocal planner killed: setpoints_stale seen {(seen[0] - t_kill) * 1e3:.0f} ms after the kill")
    assert seen and seen[0] - t_kill < STALE_AFTER_S + 1.0
    states = [r for r in g.truth_rows() if r.get("kind") == "state"]
    tail = [r for r in states if r["t_s"] >= states[-1]["t_s"] - 1.5]
    _AFTER_KILL["tail"] = tail
    assert np.max(np.ptp(np.array([r["ends_m"] for r in tail]), axis=0)) < 0.001  # held by the coordinator
    # restart it as the bringup did; after reset a goal works again
    log = open(g.log_dir / "local_planner.restarted.log", "w")
    proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ), start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while "ready" not in (g.log_dir / "local_planner.restarted.log").read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        ok = client.trigger("reset")
        assert ok.success, ok.message
        # back to where the killed goal started (about 0.5 m): the path on to (0.5, -1, 3) from the hold
        # point can turn robot 3's base joint into its +π margin, where the coordinator finds no balanced
        # formation (seen in CI: a cable at 1.4 N, coordination_infeasible); seeing that coming is issue 17
        res, _ = client.move_object(tuple(came_from), timeout_s=240)
        assert_recovered_goal(g, res, came_from)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()



# Faults injected with the object at rest after the motion above: each must be reported by name in
# system_status and /diagnostics within a bounded time, a new goal is refused with HARDWARE_FAULT while
# it lasts, and once the fault is cleared `reset` succeeds. (fault switches, expected fault name, bound s)
AT_REST = [
    ({"tension_stuck": True, "robots": [0]}, "tension_stuck:robot_1", 3.0),
    ({"tension_noisy": True, "tension_noisy_std_n": 6.0, "robots": [2]}, "tension_noisy:robot_3", 3.0),
    ({"tension_out_of_range": True, "robots": [1]}, "tension_out_of_range:robot_2", 1.5),
    ({"motion_silent": True, "robots": [0]}, "joint_states_stale:robot_1", 1.5),
    ({"tracker_silent": True}, "object_state_stale", 1.5),
    ({"obstacle_tracker_silent": True}, "obstacles_stale", 1.5),
    ({"motion_drop_fraction": 0.2, "robots": [0]}, "motion_link_lossy:robot_1", 6.0),
    ({"motion_late_s": 0.35, "robots": [1]}, "motion_link_late:robot_2", 3.0),
]


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="issue 17 (Motions the physics can follow): on the MuJoCo plant the payload swings "
                          "on in the hold after the stop (28 mm peak to peak over 1.5 s, measured), nothing "
                          "damps it and the stop is not shaped")
def test_in_the_hold_after_the_kill_the_payload_hangs_still():
    if "tail" not in _AFTER_KILL:
        pytest.fail("test_local_planner_killed_mid_motion_holds_then_restarts did not record the hold")
    assert np.max(np.ptp(np.array([r["object_m"] for r in _AFTER_KILL["tail"]]), axis=0)) < 0.01


@pytest.mark.parametrize("faults,name,bound_s", AT_REST, ids=[c[1] for c in AT_REST])
def test_fault_at_rest_is_reported_blocks_goals_and_resets(graph, faults, name, bound_s):
    g, client = graph
    if client.status is not None and client.status.state_name == "FAULT":  # a previous case left one
        assert client.trigger("reset").success
    n_log = len(client.status_log)
    assert g.set_faults(**faults)["ok"]
    t_inject = time.monotonic()
    try:
        deadline = t_inject + bound_s + 2.0
        seen = None
        while time.monotonic() < deadline and seen is None:
            for t, state, active in client.status_log[n_log:]:
                if state == "FAULT" and name in active:
                    seen = t
                    break
            time.sleep(0.05)
        assert seen is not None, f"{name} not reported: {client.status_log[-3:]}"
        detection_s = seen - t_inject
        print(f"\n{name}: FAULT seen {detection_s * 1e3:.0f} ms after the injection")
        assert detection_s < bound_s
        diag = [d for d in client.diagnostics if d[0] >= t_inject]
        assert any(level == 2 or level == 3 for (_t, check, level) in diag), "no ERROR/STALE in /diagnostics"
        res, _ = client.move_object((0.0, -1.5, 3.0), timeout_s=30)
        assert res.error_code == int(ErrorCode.HARDWARE_FAULT) and name in res.error_msg
    finally:  # cleared even when a check above failed, so the next case starts clean
        assert g.set_faults()["ok"]
    time.sleep(3.0)  # histories, freshness and link windows (2 s) refill with live readings
    ok = client.trigger("reset")
    assert ok.success, ok.message


def test_no_command_outside_the_limits_reached_the_cards_under_any_fault(graph):
    """Emulator side, after every fault above: the cards never received a command outside the joint
    limits (they count them), and no physical tension left [T_min, T_max] over the whole run."""
    g, client = graph
    stop_and_check_the_emulator(g, client)
