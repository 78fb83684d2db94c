"""The whole graph on the fake rig, across real processes (`mcss bringup`, loopback DDS, loopback UDP).

One graph for the module (start-up costs ~15 s); the tests run in file order and share it:
services and bad goals first, then a goal to the paper's goal, a cancelled goal, a second goal, and
finally a clean stop with the fake rig's own statistics and the MCAP recording checked. The physical
checks use the fake rig's ground truth (mcss_control.run_analysis), not what the nodes believe.

The fake rig runs its quasi-static plant here (``--plant quasi-static``): these tests check the graph's
goal handling (services, refusals, a goal, a cancel and its hold, a second goal, the recording), and on the
MuJoCo plant the payload's swing, which nothing in the motion yet prevents (issue 17), makes the mission's
settle criterion time out on some runs and leaves the payload swinging 15-18 mm peak to peak in the hold
after the cancel (measured). The same goals on the physics plant: test_system_physics.py.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode
from mcss_control.run_analysis import analyse_truth
from mcss_planning.idwa import LocalWorld

sys.path.insert(0, str(Path(__file__).resolve().parent))  # --import-mode=importlib adds no test folder
from graph_harness import graph_and_client  # noqa: E402

SC = load_scenario("scenario1")
LO, HI = SC.rig.tension_limits_n


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    with graph_and_client(tmp_path_factory.mktemp("graph"), record=True,
                          extra_args=["--plant", "quasi-static"]) as gc:
        yield gc


def _valid_tensions(client, since: float):
    vals = [t for (ts, tens, valid) in client.tensions if ts >= since for t, ok in zip(tens, valid) if ok]
    return np.array(vals)


def test_solve_configuration_feasible_and_infeasible(graph):
    _, client = graph
    ok = client.solve(SC.start_m)
    assert ok.feasible and ok.error_code == int(ErrorCode.NONE), ok.reason
    assert len(ok.robot_ends) == 3 and len(ok.joint_angles_rad) == 9
    assert all(LO <= t <= HI for t in ok.tensions_n)
    far = client.solve((0.0, 0.0, 8.5))
    assert not far.feasible
    assert far.error_code in (int(ErrorCode.UNREACHABLE), int(ErrorCode.TENSION_INFEASIBLE)) and far.reason
    bad = client.solve((float("nan"), 0.0, 1.0))
    assert not bad.feasible and bad.error_code == int(ErrorCode.INVALID_GOAL)


def test_bad_goals_are_refused_and_the_mission_keeps_serving(graph):
    _, client = graph
    res, _ = client.move_object((float("nan"), 0.0, 2.0), timeout_s=30)
    assert res.error_code == int(ErrorCode.INVALID_GOAL) and "finite" in res.error_msg
    res, _ = client.move_object(SC.goal_m, planner="astar", timeout_s=30)
    assert res.error_code == int(ErrorCode.UNKNOWN_PLANNER) and "astar" in res.error_msg
    res, _ = client.move_object((0.0, 0.0, 50.0), timeout_s=30)
    assert res.error_code == int(ErrorCode.OUTSIDE_WORKSPACE)
    res, _ = client.move_object(tuple(SC.static_obstacles[0].center_m), timeout_s=30)
    assert res.error_code == int(ErrorCode.GOAL_OCCUPIED), res.error_msg
    res, _ = client.move_object((0.0, 0.0, 8.9), timeout_s=30)  # free, but the arms cannot hold it there
    assert res.error_code in (int(ErrorCode.UNREACHABLE), int(ErrorCode.TENSION_INFEASIBLE)), res.error_msg
    # a goal while another runs: BUSY, and the first one still ends normally (canceled while planning)
    g1 = client.MoveObject.Goal()
    g1.goal = client.cv.point(SC.goal_m)
    fb = []
    handle = client.send_goal(client.move, g1, feedback_callback=lambda f: fb.append(f.feedback))
    assert handle.accepted
    deadline = time.monotonic() + 30.0
    while not any(f.phase == "planning" for f in fb) and time.monotonic() < deadline:
        time.sleep(0.05)
    res, _ = client.move_object(SC.goal_m, timeout_s=30)
    assert res.error_code == int(ErrorCode.BUSY), res.error_msg
    client.cancel(handle)
    first = client.result_of(handle, 60.0)
    assert first.error_code == int(ErrorCode.CANCELED), first.error_msg


def test_plan_path_alone_returns_a_collision_free_path_and_moves_nothing(graph):
    g, client = graph
    rows_before = len(g.truth_rows())
    res = client.plan_path(SC.start_m, SC.goal_m, planner="sdbo", seed=3)
    assert res.error_code == int(ErrorCode.NONE), res.error_msg
    pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in res.path.poses])
    assert pts.shape[0] > 10
    np.testing.assert_allclose(pts[0], SC.start_m, atol=1e-6)
    np.testing.assert_allclose(pts[-1], SC.goal_m, atol=1e-6)
    assert np.min(LocalWorld.from_scenario(SC).static_clearance(pts)) >= 0.0  # Eq. 7, exact, static
    assert res.length_m > np.linalg.norm(np.subtract(SC.goal_m, SC.start_m)) and len(res.convergence) == 100
    time.sleep(1.5)
    states = [r for r in g.truth_rows()[rows_before:] if r.get("kind") == "state"]
    assert states, "the fake rig stopped logging"
    assert max(np.linalg.norm(np.subtract(s["object_m"], SC.start_m)) for s in states) < 0.02  # nothing moved


def test_goal_is_reached_with_tensions_in_limits_and_no_collision(graph):
    g, client = graph
    t0 = time.monotonic()
    n_rows = len(g.truth_rows())
    res, feedback = client.move_object(SC.goal_m, planner="sdbo", timeout_s=240)
    assert res.error_code == int(ErrorCode.NONE), f"{res.error_code}: {res.error_msg}\n{g.logs_tail()}"
    assert {f.phase for f in feedback} >= {"planning", "executing"}
    assert res.executed_length_m > 4.0 and res.duration_s > 5.0
    assert LO <= res.min_tension_n <= res.max_tension_n <= HI
    published = _valid_tensions(client, t0)
    assert published.size > 100 and published.min() >= LO and published.max() <= HI
    truth = analyse_truth(g.truth_rows()[n_rows:], SC)
    assert truth.final_distance_to_goal_m <= 0.05
    assert truth.samples_outside_limits == 0, (truth.tension_min_n, truth.tension_max_n)
    assert truth.min_dynamic_clearance_contact_m >= 0.0, "collision with a moving obstacle"
    assert truth.collision_samples == 0, truth.collision_elements


def test_cancel_stops_the_motion_and_holds(graph):
    g, client = graph
    res, feedback = client.move_object(SC.start_m, cancel_after_s=5.0, timeout_s=120)
    assert res.error_code == int(ErrorCode.CANCELED), res.error_msg
    assert "holding" in {f.phase for f in feedback}
    time.sleep(3.0)  # let the arms settle on their hold targets
    rows = [r for r in g.truth_rows() if r.get("kind") == "state"]
    tail = [r for r in rows if r["t_s"] >= rows[-1]["t_s"] - 2.0]
    drift = np.ptp(np.array([r["object_m"] for r in tail]), axis=0)
    assert np.max(drift) < 0.01, f"object still moving after the cancel: {drift}"
    far = np.linalg.norm(np.subtract(tail[-1]["object_m"], SC.start_m))
    assert far > 0.1, "the cancel came too late to test the hold"
    assert client.status is not None and client.status.state_name == "HOLDING"


def test_a_second_goal_after_the_cancel_works(graph):
    # back to the paper's goal from where the cancel held the object (the full return to the start,
    # past the parked S1, is a known failure: see the README's "Not done yet")
    g, client = graph
    n_rows = len(g.truth_rows())
    res, _ = client.move_object(SC.goal_m, timeout_s=240)
    assert res.error_code == int(ErrorCode.NONE), f"{res.error_code}: {res.error_msg}\n{g.logs_tail()}"
    truth = analyse_truth(g.truth_rows()[n_rows:], SC, goal_m=SC.goal_m)
    assert truth.final_distance_to_goal_m <= 0.05
    assert truth.samples_outside_limits == 0 and truth.collision_samples == 0


def test_mcss_status_reports_the_graph(graph):
    """`mcss status --json` (the operator's snapshot, issue 18): every node of the graph, the supervisor's
    state, the tensions at the rig's level, the object at the goal just reached, that goal as the last
    planned one and the local planner's last event; and exit 2 with a message where there is no graph. The
    8 s wait: in a clean-clone run a fresh process had not yet discovered two of the nodes after 3 s."""
    import json
    import os
    import subprocess

    r = subprocess.run([sys.executable, "-m", "mcss_control.cli", "status", "--json", "--wait", "8"],
                       capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout.strip().splitlines()[-1])
    names = {n.rsplit("/", 1)[-1] for n in doc["nodes"]}
    assert {"supervisor", "mission", "coordinator", "local_planner", "global_planner", "object_tracker",
            "obstacle_tracker"} <= names, doc["nodes"]
    assert doc["state"] in ("IDLE", "HOLDING") and doc["faults"] == [], doc
    assert "mcss/supervisor" in doc["checks"], doc["checks"]
    assert len(doc["tensions_n"]) == 3 and all(doc["tensions_valid"])
    assert np.all(np.abs(np.array(doc["tensions_n"]) - SC.rig.tension_target_n) < 0.15 * SC.rig.tension_target_n)
    np.testing.assert_allclose(doc["object_m"], SC.goal_m, atol=0.06)
    np.testing.assert_allclose(doc["last_goal_m"], SC.goal_m, atol=1e-6)
    assert doc["last_decision"]["event"] == "finished" and doc["last_decision"]["reason"] == "reached"
    elsewhere = dict(os.environ, ROS_DOMAIN_ID=str((int(os.environ.get("ROS_DOMAIN_ID", "0")) + 17) % 200))
    r = subprocess.run([sys.executable, "-m", "mcss_control.cli", "status", "--wait", "1"],
                       capture_output=True, text=True, timeout=60, env=elsewhere)
    assert r.returncode == 2 and "no system_status" in r.stderr, (r.returncode, r.stderr)


def test_clean_stop_no_out_of_limit_command_and_a_readable_recording(graph):
    g, client = graph
    client.close()
    rc = g.stop()
    assert rc == 0, g.output()
    assert "stopped" in g.output()
    final = [r for r in g.truth_rows() if r.get("event") == "final"]
    assert final, "the fake rig wrote no final statistics"
    for card in final[-1]["cards"]:
        assert card["out_of_limit_commands"] == 0
        assert card["commands_accepted"] > 0
    assert final[-1]["tension_left_limits"] is False
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(g.mcap, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        n, tens = 0, []
        for _schema, channel, _message, ros_msg in reader.iter_decoded_messages(topics=["/mcss/tensions"]):
            n += 1
            tens.append(list(ros_msg.tensions_n))
    assert n > 100
    assert all(math.isfinite(t) for row in tens[-10:] for t in row)
