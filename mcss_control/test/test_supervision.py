"""Supervisor core (mcss_control.supervision): checks, latched faults, stop and reset."""
import dataclasses

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_core.config import load_scenario
from mcss_core.geometry import ObstacleSet, Sphere
from mcss_control.supervision import Supervisor, SupervisorParams
from mcss_core.freshness import StreamWindows
from mcss_drivers.fake import initial_joints_for

SC = load_scenario("scenario1")
RIG = SC.rig
Q0 = initial_joints_for(RIG, SC.start_m)
STATIC = ObstacleSet.from_shapes(SC.static_obstacles)


# started a minute before the tests' clock: past the startup grace, every check armed
ARMED = -60.0


def fed(sup, t, tensions=(37.0, 37.0, 37.0), valid=(True, True, True), q=Q0, H=SC.start_m):
    sup.update_tensions(t, tensions, valid)
    for k in range(RIG.n_robots):
        sup.update_joints(k, t, q[k])
    sup.update_object(t, H, True)
    sup.update_obstacles(t, ObstacleSet.empty())


def test_all_fresh_and_in_limits_is_idle_then_executing():
    sup = Supervisor(RIG, STATIC, start_s=ARMED)
    fed(sup, 1.0)
    a = sup.evaluate(1.05)
    assert a.state == "IDLE" and a.active_faults == ()
    assert np.isfinite(a.min_clearance_m) and a.min_clearance_m > 0
    sup.set_motion(True)
    assert sup.evaluate(1.1).state == "EXECUTING"


def test_tension_fault_is_debounced_latched_and_reset():
    sup = Supervisor(RIG, STATIC, SupervisorParams(tension_debounce=2), start_s=ARMED)
    fed(sup, 1.0, tensions=(37.0, 120.0, 37.0))
    assert sup.evaluate(1.0).active_faults == ()  # one reading out of range: noise
    fed(sup, 1.01, tensions=(37.0, 120.0, 37.0))
    a = sup.evaluate(1.01)
    assert a.state == "FAULT" and a.active_faults == ("tension_out_of_range:robot_2",)
    assert a.new_faults == ("tension_out_of_range:robot_2",)
    fed(sup, 1.02)
    assert sup.evaluate(1.02).state == "FAULT"  # latched
    ok, _ = sup.reset(1.02)
    assert ok and sup.evaluate(1.03).state == "IDLE"


def test_reset_is_refused_while_a_check_fails():
    sup = Supervisor(RIG, STATIC, SupervisorParams(tension_debounce=1), start_s=ARMED)
    fed(sup, 1.0, tensions=(37.0, 37.0, 2.0))
    assert sup.evaluate(1.0).state == "FAULT"
    ok, msg = sup.reset(1.0)
    assert not ok and "tension_out_of_range:robot_3" in msg
    assert sup.evaluate(1.0).state == "FAULT"


def test_invalid_reading_is_a_fault_even_in_range():
    sup = Supervisor(RIG, STATIC, start_s=ARMED)
    fed(sup, 1.0, valid=(True, False, True))
    assert "tension_out_of_range:robot_2" in sup.evaluate(1.0).active_faults


def test_stale_and_startup_grace():
    sup = Supervisor(RIG, STATIC, SupervisorParams(windows=StreamWindows.uniform(0.3), startup_grace_s=5.0), start_s=0.0)
    for t in np.arange(0.0, 5.0, 0.1):
        a = sup.evaluate(t)
        assert a.active_faults == () and a.state == "STARTING"  # nothing heard yet, still in the grace period
    a = sup.evaluate(5.05)
    assert "tension_stale:robot_1" in a.active_faults and "object_state_stale" in a.active_faults
    assert a.state == "FAULT"
    # a stream heard once and then silent for longer than stale_after_s *during* the grace (a starved
    # driver while the graph starts) is shown STALE but is no fault; after the grace it is one
    sup = Supervisor(RIG, STATIC, SupervisorParams(windows=StreamWindows.uniform(0.3), startup_grace_s=5.0), start_s=0.0)
    fed(sup, 1.0)
    for t in np.round(np.arange(1.05, 5.0, 0.05), 2):  # robot 1's motion card silent from t = 1 s on
        sup.update_tensions(t, 37.0 + 0.2 * np.sin(7.0 * t + np.arange(3)), (True, True, True))  # live noise
        for k in (1, 2):
            sup.update_joints(k, t, Q0[k])
        sup.update_object(t, SC.start_m, True)
        sup.update_obstacles(t, ObstacleSet.empty())
        a = sup.evaluate(t)
        assert a.active_faults == () and a.state == "STARTING"
        assert [c.name for c in a.checks if c.level == "STALE"] == (["motion_card/robot_1"] if t - 1.0 > 0.3 else [])
    a = sup.evaluate(5.0)
    assert "joint_states_stale:robot_1" in a.active_faults and a.state == "FAULT"
    # other checks are armed from the start: a tension out of the limits faults during the grace
    sup = Supervisor(RIG, STATIC, SupervisorParams(startup_grace_s=5.0), start_s=0.0)
    fed(sup, 1.0, tensions=(37.0, 1.0, 37.0))
    fed(sup, 1.02, tensions=(37.0, 1.0, 37.0))
    a = sup.evaluate(1.05)
    assert "tension_out_of_range:robot_2" in a.active_faults and a.state == "FAULT"
    sup2 = Supervisor(RIG, STATIC, start_s=ARMED)
    fed(sup2, 1.0)
    # the default stale_after_s (0.5 s): everything but the object heard again 0.6 s later
    sup2.update_tensions(1.6, (37.0, 37.0, 37.0), (True, True, True))
    for k in range(3):
        sup2.update_joints(k, 1.6, Q0[k])
    sup2.update_obstacles(1.6, ObstacleSet.empty())
    sup2.evaluate(1.55)
    assert sup2.evaluate(1.6).active_faults == ("object_state_stale",)


def test_stop_holds_until_reset():
    sup = Supervisor(RIG, STATIC, start_s=ARMED)
    fed(sup, 1.0)
    sup.stop()
    assert sup.evaluate(1.0).state == "HOLDING"
    assert sup.reset(1.0)[0] and sup.evaluate(1.0).state == "IDLE"


def test_separation_and_collision_faults():
    close = dataclasses.replace(RIG, min_robot_separation_m=50.0)
    sup = Supervisor(close, STATIC, start_s=ARMED)
    fed(sup, 1.0)
    assert any(f.startswith("robot_separation:") for f in sup.evaluate(1.0).active_faults)
    sup = Supervisor(RIG, STATIC, start_s=ARMED)
    fed(sup, 1.0)
    sup.update_obstacles(1.0, ObstacleSet.from_shapes([Sphere(tuple(SC.start_m), 0.2)]))
    assert "collision:object" in sup.evaluate(1.0).active_faults


def test_a_late_evaluation_judges_every_stream_by_its_arrival_times_and_is_counted():
    # issue 15: the supervisor never skips a freshness check because it woke up late. Its inputs carry
    # the time they arrived (DDS receive time), so a late evaluation sees live streams as live...
    sup = Supervisor(RIG, STATIC, SupervisorParams(windows=StreamWindows.uniform(0.3)), start_s=ARMED)
    fed(sup, 1.0)
    assert sup.evaluate(1.05).active_faults == ()
    fed(sup, 1.9)  # arrived at 1.9 while the supervisor was not scheduled
    a = sup.evaluate(1.99)  # 0.94 s after the previous evaluation
    assert [f for f in a.active_faults if "stale" in f] == [] and sup.late_evaluations == 1
    assert a.active_faults == ("supervisor_late",) and "0.94 s after the previous" in sup.latched["supervisor_late"]
    check = next(c for c in a.checks if c.name == "supervisor")
    assert dict(check.values)["late_evaluations"] == "1" and dict(check.values)["max_gap_s/object_state"] == "0.900"
    # ... and a dead one as dead, by its true age, saying the age and the window
    sup = Supervisor(RIG, STATIC, SupervisorParams(windows=StreamWindows.uniform(0.3),
                                                   max_evaluation_gap_s=5.0), start_s=ARMED)
    fed(sup, 1.0)
    assert sup.evaluate(1.05).active_faults == ()
    a = sup.evaluate(2.0)
    assert "tension_stale:robot_1" in a.active_faults and sup.late_evaluations == 1
    assert sup.latched["tension_stale:robot_1"] == "no tension reading for 1.00 s (window 0.30 s)"


def test_an_unsolved_setpoint_is_a_fault_until_reset():
    sup = Supervisor(RIG, STATIC, start_s=ARMED)
    fed(sup, 1.0)
    sup.update_expected(1.0, True)
    assert sup.evaluate(1.0).active_faults == ()
    sup.update_expected(1.01, False)
    assert sup.evaluate(1.02).active_faults == ("coordination_infeasible",)
    assert sup.reset(1.03)[0] and sup.evaluate(1.04).state == "IDLE"


def test_stuck_and_noisy_sensors():
    rng = np.random.default_rng(0)
    sup = Supervisor(RIG, STATIC, SupervisorParams(stuck_window=20, noise_window=10, noise_limit_n=2.0), start_s=ARMED)
    t = 1.0
    for i in range(30):  # live sensors with 0.2 N noise: nothing
        t += 0.02
        fed(sup, t, tensions=37.0 + 0.2 * rng.standard_normal(3))
        assert sup.evaluate(t).active_faults == ()
    for i in range(25):  # cable 1 frozen, cable 3 noisy
        t += 0.02
        fed(sup, t, tensions=(37.123, 37.0 + 0.2 * rng.standard_normal(), 37.0 + 6.0 * rng.standard_normal()))
        a = sup.evaluate(t)
    assert "tension_stuck:robot_1" in a.active_faults and "tension_noisy:robot_3" in a.active_faults
    assert "tension_stuck:robot_2" not in a.active_faults and "tension_noisy:robot_2" not in a.active_faults
    for i in range(25):
        t += 0.02
        fed(sup, t, tensions=37.0 + 0.2 * rng.standard_normal(3))
        sup.evaluate(t)
    assert sup.reset(t)[0]


def test_a_smooth_physical_oscillation_at_rest_is_not_a_noisy_sensor():
    """A payload swinging at rest (the MuJoCo plant after a stop) moves the tensions by several N at
    1-2 Hz: smooth, not noise. White noise of the same size is."""
    rng = np.random.default_rng(2)
    sup = Supervisor(RIG, STATIC, SupervisorParams(noise_window=25, noise_limit_n=2.0), start_s=ARMED)
    t = 1.0
    for i in range(60):  # 10 N at 2 Hz on cable 1 (first differences up to 2.5 N), sensor noise 0.2 N
        t += 0.02
        fed(sup, t, tensions=37.0 + np.array([10.0 * math.sin(2 * math.pi * 2.0 * t), 0.0, 0.0])
            + 0.2 * rng.standard_normal(3))
        assert "tension_noisy:robot_1" not in sup.evaluate(t).active_faults
    for i in range(30):
        t += 0.02
        fed(sup, t, tensions=37.0 + np.array([3.0 * rng.standard_normal(), 0.0, 0.0]) + 0.2 * rng.standard_normal(3))
        a = sup.evaluate(t)
    assert "tension_noisy:robot_1" in a.active_faults


def test_setpoints_stopping_mid_motion_is_a_fault_and_the_hold_ends_the_motion():
    sup = Supervisor(RIG, STATIC, SupervisorParams(windows=StreamWindows.uniform(0.3)), start_s=ARMED)
    fed(sup, 1.0)
    sup.set_motion(True, 1.0)
    assert sup.evaluate(1.1).state == "EXECUTING"
    fed(sup, 1.2)
    assert sup.evaluate(1.25).active_faults == ()
    fed(sup, 1.4)
    sup.evaluate(1.35)
    a = sup.evaluate(1.4)  # 0.4 s without a setpoint while moving
    assert a.active_faults == ("setpoints_stale",) and not sup.motion_active
    fed(sup, 1.45)
    assert sup.reset(1.45)[0] and sup.evaluate(1.5).state == "IDLE"


def test_noise_is_judged_only_while_every_joint_is_still():
    """Tension transients while an arm moves (no setpoint seen yet) are not a noisy sensor; the same
    spread with the arms still is."""
    rng = np.random.default_rng(1)
    sup = Supervisor(RIG, STATIC, SupervisorParams(noise_window=10, noise_limit_n=2.0), start_s=ARMED)
    t = 1.0
    q = np.array(Q0, dtype=float)
    for i in range(40):  # robot 2 moves 5 mrad a reading; cable 3 swings by several N
        t += 0.02
        q[1, 0] += 0.005
        fed(sup, t, tensions=(37.0, 37.0, 37.0 + 6.0 * rng.standard_normal()), q=q)
        assert "tension_noisy:robot_3" not in sup.evaluate(t).active_faults
    for i in range(15):  # the arms still, the spread unchanged: noisy once the window is at rest
        t += 0.02
        fed(sup, t, tensions=(37.0 + 0.2 * rng.standard_normal(), 37.0 + 0.2 * rng.standard_normal(),
                               37.0 + 6.0 * rng.standard_normal()), q=q)
        a = sup.evaluate(t)
    assert "tension_noisy:robot_3" in a.active_faults


def test_a_lossy_or_late_motion_link_is_a_fault_after_the_debounce_and_resets_when_clean():
    sup = Supervisor(RIG, STATIC, SupervisorParams(max_link_loss=0.1, max_link_delay_s=0.25, link_debounce=2),
                     start_s=ARMED)
    fed(sup, 1.0)
    sup.update_link(0, 1.0, 0.0, 0.001)
    sup.update_link(1, 1.0, float("nan"), float("nan"))  # not measured yet: no verdict
    assert sup.evaluate(1.0).active_faults == ()
    sup.update_link(0, 1.25, 0.2, 0.001)
    fed(sup, 1.25)
    assert sup.evaluate(1.25).active_faults == ()  # one report: debounced
    sup.update_link(0, 1.5, 0.2, 0.001)
    sup.update_link(2, 1.5, 0.0, 0.4)
    sup.update_link(2, 1.5, 0.0, 0.4)
    fed(sup, 1.5)
    a = sup.evaluate(1.5)
    assert a.active_faults == ("motion_link_late:robot_3", "motion_link_lossy:robot_1")
    assert [c.level for c in a.checks if c.name == "motion_link/robot_1"] == ["ERROR"]
    assert not sup.reset(1.5)[0]  # still failing
    for k in range(3):
        sup.update_link(k, 1.75, 0.0, 0.0)
    fed(sup, 1.75)
    assert sup.reset(1.75)[0] and sup.evaluate(1.75).state == "IDLE"


@settings(max_examples=40, deadline=None)
@given(steps=st.lists(st.tuples(st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-0.08, 0.08),
                                st.floats(-0.05, 0.05), st.floats(-0.1, 0.1)), min_size=1, max_size=6))
def test_a_skipped_clearance_check_is_a_true_lower_bound_and_never_hides_a_fault(steps):
    """Issue 15: the supervisor skips the full Eq. 7 computation while a displacement bound proves no
    clearance can be below the threshold. Against a supervisor that computes in full every time: the
    reported value never exceeds the true minimum, and the collision faults are the same."""
    from mcss_core.geometry import Sphere

    skip = Supervisor(RIG, STATIC, start_s=ARMED)
    full = Supervisor(RIG, STATIC, start_s=ARMED)
    H = np.array(SC.start_m, dtype=float)
    q = np.array(Q0, dtype=float)
    ball = np.array(SC.start_m, dtype=float) + [0.6, 0.0, 0.0]
    t = 0.0
    for dx, dy, dz, dq, db in steps:
        t += 0.05
        H = H + [dx, dy, dz]
        q = q + dq
        ball = ball + [db, -db, 0.0]
        for sup in (skip, full):
            fed(sup, t, q=q, H=H)
            sup.update_obstacles(t, ObstacleSet.from_shapes([Sphere(tuple(ball), 0.2)]))
        full._last_clearance = None  # always the full computation
        a, b = skip.evaluate(t), full.evaluate(t)
        assert a.min_clearance_m <= b.min_clearance_m + 1e-9
        assert [f for f in a.active_faults if f.startswith("collision")] == \
            [f for f in b.active_faults if f.startswith("collision")]
