"""The mission's rules without ROS: acceptance, the supervisor gate, completion, faults, timeouts."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mcss_control.mission import MissionMonitor, MissionParams, Outcome
from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode, McssError

PLANNERS = ("sdbo", "pso")
START = np.array([0.0, 2.0, 1.0])
GOAL = np.array([0.0, -2.0, 3.0])


@pytest.fixture(scope="module")
def scen1():
    return load_scenario("scenario1")


def monitor(scen, **kw):
    m = MissionMonitor(scen, MissionParams(**kw), PLANNERS)
    m.update_object(START, np.zeros(3), True)
    return m


def running(scen, **kw):
    m = monitor(scen, **kw)
    assert m.begin(GOAL) is None
    m.update_status("IDLE", [])
    assert m.supervisor_gate(0.0) is None
    start, goal = m.check_start()
    np.testing.assert_array_equal(start, START)
    m.start_execution(20.0, 0.0)
    return m


def test_one_goal_at_a_time_and_bad_fields_are_refused(scen1):
    m = monitor(scen1)
    assert m.begin(GOAL) is None
    busy = m.begin(GOAL)
    assert busy.code == ErrorCode.BUSY
    m.end()
    assert m.begin([0.0, math.nan, 1.0]).code == ErrorCode.INVALID_GOAL
    m.end()
    assert m.begin(GOAL, "rrt").code == ErrorCode.UNKNOWN_PLANNER
    m.end()
    assert m.begin(GOAL) is None  # free again after end()


def test_the_gate_waits_for_a_starting_or_silent_supervisor_then_gives_up(scen1):
    m = monitor(scen1, supervisor_wait_s=5.0)
    assert m.begin(GOAL) is None
    w = m.supervisor_gate(100.0)
    assert w.how == "wait" and w.code == ErrorCode.NONE
    late = m.supervisor_gate(105.1)
    assert late.code == ErrorCode.HARDWARE_FAULT and "no system_status" in late.message
    m.end()
    assert m.begin(GOAL) is None
    m.update_status("STARTING", [])
    assert m.supervisor_gate(0.0).how == "wait"
    m.update_status("IDLE", [])
    assert m.supervisor_gate(1.0) is None
    m.update_status("FAULT", ["tension_stale:robot_2"])
    refused = m.supervisor_gate(2.0)
    assert refused.code == ErrorCode.HARDWARE_FAULT and "tension_stale:robot_2" in refused.message
    assert "reset" in refused.message


def test_start_checks_need_a_valid_object_and_a_reachable_goal(scen1):
    m = MissionMonitor(scen1, MissionParams(), PLANNERS)
    assert m.begin(GOAL) is None
    with pytest.raises(McssError) as exc:
        m.check_start()
    assert exc.value.code == ErrorCode.HARDWARE_FAULT
    m.end()
    m.update_object(START, np.zeros(3), True)
    assert m.begin([50.0, 0.0, 1.0]) is None
    with pytest.raises(McssError) as exc:
        m.check_start()
    assert exc.value.code == ErrorCode.OUTSIDE_WORKSPACE
    m.update_status("HOLDING", [])
    assert m.needs_reset


def test_success_needs_reached_settled_and_close(scen1):
    m = running(scen1, goal_tolerance_m=0.05, settle_speed_mps=0.02, settle_timeout_s=10.0)
    assert m.poll(1.0) is None
    m.on_decision("step")
    assert m.poll(2.0) is None and m.phase == "executing"
    m.on_decision("finished", "reached")
    assert m.phase == "settling"
    m.update_object(GOAL + [0.03, 0, 0], [0.05, 0, 0], True)  # close but still creeping
    assert m.poll(3.0) is None
    m.update_object(GOAL + [0.03, 0, 0], [0.01, 0, 0], True)
    done = m.poll(4.0)
    assert done.success and done.how == "succeed" and "settled" in done.message


def test_an_object_that_never_settles_times_out(scen1):
    m = running(scen1, settle_timeout_s=2.0)
    m.on_decision("finished", "reached")
    m.update_object(GOAL + [0.2, 0, 0], np.zeros(3), True)
    assert m.poll(10.0) is None
    out = m.poll(12.5)
    assert out.code == ErrorCode.TIMEOUT and "did not settle" in out.message and not out.stop_first


@pytest.mark.parametrize("reason,code", [("timeout", ErrorCode.TIMEOUT), ("stuck", ErrorCode.NO_VALID_PATH),
                                         ("held", ErrorCode.HARDWARE_FAULT)])
def test_the_local_planner_ending_otherwise_ends_the_goal(scen1, reason, code):
    m = running(scen1)
    m.on_decision("finished", reason)
    assert m.poll(1.0).code == code


def test_faults_cancel_refusal_and_deadline(scen1):
    m = running(scen1)
    m.update_status("FAULT", ["collision:cable_2"])
    out = m.poll(1.0)
    assert out.code == ErrorCode.COLLISION and out.stop_first
    m.update_status("FAULT", ["coordination_infeasible"])
    assert m.poll(1.0).code == ErrorCode.TENSION_INFEASIBLE
    m.update_status("FAULT", ["joint_states_stale:robot_1"])
    assert m.poll(1.0).code == ErrorCode.HARDWARE_FAULT
    m.update_status("EXECUTING", [])
    c = m.poll(1.0, cancel_requested=True)
    assert c.code == ErrorCode.CANCELED and c.how == "canceled" and c.stop_first
    # the deadline: factor 3 x 20 s + settle 10 s + 5 s
    assert m.poll(74.9) is None
    late = m.poll(75.1)
    assert late.code == ErrorCode.TIMEOUT and late.stop_first
    m.on_decision("path_refused", "a motion is running")
    assert m.poll(1.0).code == ErrorCode.UNKNOWN


def test_a_stop_is_confirmed_by_a_newer_finished_event(scen1):
    m = running(scen1)
    before = m.finished_events()
    assert not m.held_confirmed(before)
    m.on_decision("finished", "held")
    assert m.held_confirmed(before)


def test_run_record_length_clearance_and_tensions(scen1):
    m = running(scen1)
    rig = scen1.rig
    from mcss_core.statics import place_anchors_rig
    from mcss_core import kinematics as kin
    pl = place_anchors_rig(rig, START)
    q = kin.joint_trajectory(np.asarray(pl.ends_m)[None], rig.bases_m, rig.links_m, rig.joint_limits_rad).joints_rad[0]
    for i in range(rig.n_robots):
        m.update_joints(i, q[i])
    m.sample()
    m.update_object(START + [0.0, -0.3, 0.4], np.zeros(3), True)
    m.sample()
    m.update_tensions([30.0, 40.0, math.nan], [True, True, True])
    m.update_tensions([35.0, 50.0, 20.0], [True, True, False])
    f = m.result_fields(5.0)
    assert f["executed_length_m"] == pytest.approx(0.5)
    assert f["duration_s"] == pytest.approx(5.0)
    assert f["min_tension_n"] == 30.0 and f["max_tension_n"] == 50.0
    assert 0.0 < f["min_clearance_m"] < 10.0


@settings(max_examples=60, deadline=None)
@given(events=st.lists(st.sampled_from(["step", "started", "finished", "path_refused"]), max_size=6),
       reasons=st.lists(st.sampled_from(["reached", "timeout", "stuck", "held", ""]), min_size=6, max_size=6),
       state=st.sampled_from(["IDLE", "EXECUTING", "HOLDING", "FAULT", "STARTING"]),
       t=st.floats(0.0, 200.0), cancel=st.booleans())
def test_poll_answers_an_outcome_or_none_and_success_only_at_the_goal(scen1, events, reasons, state, t, cancel):
    m = running(scen1)
    for e, r in zip(events, reasons):
        m.on_decision(e, r)
    m.update_status(state, ["x"] if state == "FAULT" else [])
    out = m.poll(t, cancel)
    assert out is None or isinstance(out, Outcome)
    if out is not None and out.success:  # the object is still at the start: never a success
        pytest.fail(f"success away from the goal: {out}")
