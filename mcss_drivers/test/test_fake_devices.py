"""Hardware emulator: servo lag and limits, statics of the hanging object, sensors, faults, the rig."""
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from mcss_core import statics
from mcss_core.config import ObjectConfig, load_rig, load_scenario
from mcss_drivers import fake as fd
from mcss_drivers import protocol as p

KEY = b"k" * 32
START = np.array([0.0, 2.0, 1.0])


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("scenario1")  # paper_sim, start (0, 2, 1), dynamic obstacles S1, C1


@pytest.fixture(scope="module")
def placement(scenario):
    pl = statics.place_anchors_rig(scenario.rig, START)
    assert bool(pl.feasible)
    return pl


@pytest.fixture(scope="module")
def q_start(scenario):
    return fd.initial_joints_for(scenario.rig, START)


def make_rig(scenario, q_start, seed=0, faults=None, **opts):
    options = fd.FakeRigOptions(**opts) if opts else None
    return fd.FakeRig.from_scenario(scenario, np.random.default_rng(seed), faults, initial_joints_rad=q_start,
                                    options=options)


def run(rig, seconds, dt=0.01):
    frames = []
    for _ in range(int(round(seconds / dt))):
        rig.step(dt)
        frames += rig.outgoing()
    return frames


def decoded(frames, kind, index=None, key=None):
    return [p.decode_frame(f.data, key=key) for f in frames
            if f.device.kind == kind and (index is None or f.device.index == index)]


# ---------------------------------------------------------------------------------------------------
# physics of the hanging object
def test_rig_at_the_anchor_placement_hangs_the_object_where_it_was_planned(scenario, placement, q_start):
    rig = make_rig(scenario, q_start)
    st_ = rig.state
    L = scenario.rig.cable.length_m
    np.testing.assert_allclose(st_.ends_m, placement.ends_m, atol=1e-9)  # FK of the IK joints
    np.testing.assert_allclose(st_.object_m, START, atol=1e-9)  # the lower intersection of 3 spheres
    np.testing.assert_allclose(np.linalg.norm(st_.ends_m - st_.attachment_m, axis=1), L, rtol=1e-12)
    assert st_.taut.all() and st_.physics_ok
    np.testing.assert_allclose(st_.tensions_n, placement.tensions_n, rtol=1e-8)
    np.testing.assert_allclose(st_.tensions_n, scenario.rig.tension_target_n, atol=0.05)  # the rig's level
    # equal to the statics of the spec at those ends
    ref = statics.tensions(placement.ends_m, placement.attachment_m[None], 10.0, (5.0, 100.0))
    np.testing.assert_allclose(st_.tensions_n, ref.tensions_n, rtol=1e-9)


def test_tension_daq_reports_the_equilibrium_tensions(scenario, placement):
    rig = scenario.rig
    exact = fd.FakeTensionDaq(rig, np.random.default_rng(1), noise_std_n=0.0)
    readings = exact.measure(placement.ends_m, START)
    assert [r.tension_n for r in readings] == pytest.approx(list(placement.tensions_n), rel=1e-9)
    assert all(r.ok and not r.saturated and not r.fault for r in readings)
    noisy = fd.FakeTensionDaq(rig, np.random.default_rng(2), noise_std_n=0.2)
    samples = np.array([[r.tension_n for r in noisy.measure(placement.ends_m, START)] for _ in range(400)])
    np.testing.assert_allclose(samples.mean(axis=0), placement.tensions_n, atol=0.05)
    assert np.all((samples.std(axis=0) > 0.15) & (samples.std(axis=0) < 0.25))
    # seeded: the same generator seed gives the same readings
    again = fd.FakeTensionDaq(rig, np.random.default_rng(2), noise_std_n=0.2)
    assert again.measure(placement.ends_m, START) == tuple(
        p.TensionReading(v, p.TensionStatus.OK) for v in samples[0])


def test_tensions_are_reported_unclamped_and_flagged_beyond_full_scale(scenario, placement):
    rig = scenario.rig
    up = np.array([0.0, 0.0, 30.0])  # strong upward acceleration: T ≈ 37 (1 + 30/9.81) > T_max = 100 N
    daq = fd.FakeTensionDaq(rig, np.random.default_rng(0), noise_std_n=0.0)
    phys = daq.physical_tensions(placement.ends_m, START, up)
    ref = statics.tensions(placement.ends_m, placement.attachment_m[None], 10.0, (5.0, 100.0), up)
    np.testing.assert_allclose(phys.tensions_n, ref.tensions_n, rtol=1e-12)
    assert np.all(phys.tensions_n > 100.0) and not bool(ref.feasible)
    r = daq.measure(placement.ends_m, START, up)
    assert all(x.tension_n > 100.0 and x.ok for x in r)  # within the 200 N full scale
    small = fd.FakeTensionDaq(rig, np.random.default_rng(0), noise_std_n=0.0, full_scale_n=120.0)
    r = small.measure(placement.ends_m, START, up)
    assert [x.tension_n for x in r] == pytest.approx(list(phys.tensions_n))  # not clamped to 120
    assert all(x.saturated and not x.ok for x in r)


def test_a_slack_cable_carries_nothing_and_the_object_hangs_on_the_others(scenario, placement):
    rig = scenario.rig
    L = rig.cable.length_m
    ends = np.array(placement.ends_m)
    A = np.asarray(placement.attachment_m)
    ends[0] = A + 0.5 * (ends[0] - A)  # robot 0's end 2.5 m closer to the object
    hp = fd.hanging_point(ends, L)
    assert hp.ok and list(hp.taut) == [False, True, True]
    assert hp.attachment_m[2] < A[2]  # it hangs lower, on two cables
    daq = fd.FakeTensionDaq(rig, np.random.default_rng(0), noise_std_n=0.0)
    ct = daq.physical_tensions(ends, hp.attachment_m - rig.object.top_center_m)
    assert ct.defined and ct.tensions_n[0] == 0.0 and np.all(ct.tensions_n[1:] > 0.0)
    u = (ends - hp.attachment_m) / np.linalg.norm(ends - hp.attachment_m, axis=1)[:, None]
    np.testing.assert_allclose(u.T @ ct.tensions_n, [0.0, 0.0, 10.0 * 9.81], atol=1e-8)


def test_ends_too_far_apart_have_no_equilibrium(scenario):
    ends = np.array([[0.0, 0.0, 5.0], [10.5, 0.0, 5.0], [5.0, 8.0, 5.0]])
    hp = fd.hanging_point(ends, 5.0)
    assert not hp.ok and np.all(np.isnan(hp.attachment_m)) and not hp.taut.any()
    daq = fd.FakeTensionDaq(scenario.rig, np.random.default_rng(0))
    ct = daq.physical_tensions(ends, np.array([5.0, 2.0, 0.0]))
    assert not ct.defined and ct.reason == "overstretched"
    assert all(r.fault and not r.ok and r.tension_n == 0.0
               for r in daq.measure(ends, np.array([5.0, 2.0, 0.0])))


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 5), st.lists(st.floats(-1.0, 1.0), min_size=15, max_size=15),
       st.floats(-0.4, 0.4), st.floats(-0.4, 0.4))
def test_hanging_point_is_the_constrained_minimum(n, raw, dx, dy):
    """KKT: x is in every ball and the load direction is a non-negative combination of the taut cables'
    directions (sufficient for the convex problem: x is the global minimiser of d·x)."""
    L = 5.0
    ends = np.array(raw[:3 * n]).reshape(n, 3) * np.array([4.0, 4.0, 1.0]) + np.array([0.0, 0.0, 5.0])
    d = np.array([dx, dy, 1.0])
    d /= np.linalg.norm(d)
    hp = fd.hanging_point(ends, L, load_direction=d)
    if not hp.ok:  # then no common point exists: some pair or triple is too far apart
        assert n >= 2
        return
    x = hp.attachment_m
    assert np.all(np.linalg.norm(ends - x, axis=1) <= L * (1 + 1e-9))
    idx = np.nonzero(hp.taut)[0]
    assert len(idx) >= 1
    U = ((ends[idx] - x) / L).T
    lam, resid = nnls(U, d)
    assert resid < 1e-6, (ends, x, hp.taut)
    # any feasible point found by sampling is not lower
    rng = np.random.default_rng(0)
    pts = x + rng.normal(0.0, 0.5, (200, 3))
    ok = np.all(np.linalg.norm(pts[:, None] - ends[None], axis=2) <= L, axis=1)
    assert np.all(pts[ok] @ d >= x @ d - 1e-9)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 5), st.lists(st.floats(-1.0, 1.0), min_size=15, max_size=15))
def test_daq_tensions_balance_the_load_and_are_non_negative(n, raw):
    rig = load_rig("paper_sim").with_robot_count(n)
    ends = np.array(raw[:3 * n]).reshape(n, 3) * np.array([3.0, 3.0, 0.5]) + np.array([0.0, 0.0, 5.5])
    hp = fd.hanging_point(ends, rig.cable.length_m)
    if not hp.ok:
        return
    daq = fd.FakeTensionDaq(rig, np.random.default_rng(0), noise_std_n=0.0)
    ct = daq.physical_tensions(ends, hp.attachment_m - rig.object.top_center_m)
    if not ct.defined:
        assert ct.reason == "singular"
        return
    assert np.all(ct.tensions_n[~ct.taut] == 0.0)
    assert np.all(ct.tensions_n >= -1e-6 * 98.1)
    u = (ends - hp.attachment_m) / np.linalg.norm(ends - hp.attachment_m, axis=1)[:, None]
    np.testing.assert_allclose(u.T @ ct.tensions_n, [0.0, 0.0, 98.1], atol=1e-6 * 98.1 + 1e-9)


# ---------------------------------------------------------------------------------------------------
# motion card
LIMITS = np.array([[-math.pi, math.pi], [-math.pi / 2, math.pi / 2], [-math.pi, 0.0]])
Q0 = np.array([0.3, 0.2, -1.0])


def card(**kw):
    kw.setdefault("natural_frequency_radps", 8.0)
    return fd.FakeMotionCard(1, LIMITS, Q0, np.random.default_rng(0), **kw)


@pytest.mark.parametrize("order", [1, 2])
def test_servo_follows_its_lag_to_the_command(order):
    w = 8.0
    c = card(servo_order=order, max_speed_radps=5.0, max_accel_radps2=None)
    step = np.array([0.05, -0.04, 0.03])
    c.apply_command(p.JointCommand(tuple(Q0 + step), (5.0, 5.0, 5.0)))
    dt = 0.01
    worst = 0.0
    for i in range(1, 201):
        c.step(dt)
        t = i * dt
        lag = np.exp(-w * t) * ((1 + w * t) if order == 2 else 1.0)
        expected = Q0 + step * (1.0 - lag)
        worst = max(worst, float(np.max(np.abs(c.joints_rad - expected))))
    assert worst < 1e-12  # the analytic lag (exact sub-steps)
    np.testing.assert_allclose(c.joints_rad, Q0 + step, atol=1e-5)  # converged after 2 s = 16/ω


def test_servo_respects_the_speed_limits():
    c = card(max_speed_radps=(1.0, 1.0, 0.4), max_accel_radps2=None)
    target = Q0 + np.array([1.0, 0.5, -0.8])
    c.apply_command(p.JointCommand(tuple(target), (0.5, 2.0, 2.0)))
    np.testing.assert_allclose(c.speed_limits_radps, [0.5, 1.0, 0.4])  # min(command, card)
    traj = []
    for _ in range(500):
        c.step(0.01)
        assert np.all(np.abs(c.velocities_radps) <= c.speed_limits_radps + 1e-12)
        traj.append(c.joints_rad)
    traj = np.array(traj)
    # saturated: joint 1 needs 1.0 / 0.5 = 2 s; not there at 1.9 s, converged by 2 s + 10/ω
    assert abs(traj[189, 0] - Q0[0]) <= 0.5 * 1.9 + 1e-9
    assert np.all(np.abs(traj[int((2.0 + 10 / 8) / 0.01)] - target) < 2e-3)
    np.testing.assert_allclose(traj[-1], target, atol=1e-4)


@pytest.mark.parametrize("order", [1, 2])
def test_servo_respects_the_acceleration_limit(order):
    c = card(servo_order=order, max_speed_radps=1.0, max_accel_radps2=0.8)
    target = Q0 + np.array([0.6, -0.5, 0.4])
    c.apply_command(p.JointCommand(tuple(target), (1.0, 1.0, 1.0)))
    v_prev = c.velocities_radps
    for _ in range(600):
        c.step(0.01)
        v = c.velocities_radps
        assert np.all(np.abs(v - v_prev) <= 0.8 * 0.01 + 1e-12)
        assert np.all(np.abs(v) <= 1.0 + 1e-12)
        v_prev = v
    np.testing.assert_allclose(c.joints_rad, target, atol=2e-3)


def test_servo_in_its_linear_range_is_the_linear_servo():
    """A joint tracking a moving target well inside the speed and acceleration limits follows the
    linear servo exactly: the brake toward the target acts only where a limit does. (It used to clamp
    |q̇| to sqrt(2 a_max |q − q*|) whenever the joint moved toward its target, so each time a lagging
    joint caught up with a moving target it braked at up to a_max in one step: on the fake rig the
    payload's acceleration jumped to 1.4 m/s² for one physics step and a tension by 20 N.) The second-order
    servo only: the first-order one jumps its speed at every command step, which the limit always clips."""
    limited = card(max_speed_radps=1.0, max_accel_radps2=1.0)
    linear = card(max_speed_radps=1.0, max_accel_radps2=None)
    worst = 0.0
    for i in range(300):  # a 50 Hz staircase ramp out and back (±0.05 rad/s) and a hold: the lag changes sign
        t = i * 0.02
        ramp = 0.05 * (t if t < 2.0 else max(0.0, 4.0 - t))
        cmd = p.JointCommand(tuple(Q0 + np.array([ramp, -ramp, 0.5 * ramp])), (1.0, 1.0, 1.0))
        for c in (limited, linear):
            c.apply_command(cmd)
        for _ in range(2):
            limited.step(0.01)
            linear.step(0.01)
            worst = max(worst, float(np.max(np.abs(limited.joints_rad - linear.joints_rad))))
    assert worst == 0.0, worst
    np.testing.assert_allclose(limited.joints_rad, Q0, atol=1e-4)


@pytest.mark.parametrize("damping", [1.0, 0.3])
def test_card_enforces_joint_limits_and_counts_out_of_limit_commands(damping):
    c = card(damping_ratio=damping, max_speed_radps=3.0)
    c.apply_command(p.JointCommand((0.3, 3.0, 0.5), (3.0, 3.0, 3.0)))  # φ2 > π/2, φ3 > 0
    assert c.out_of_limit_commands == 1
    np.testing.assert_allclose(c.target_rad, [0.3, math.pi / 2, 0.0])
    assert c.state_message().at_limit
    for _ in range(300):
        c.step(0.01)
        q = c.joints_rad
        assert np.all(q >= LIMITS[:, 0]) and np.all(q <= LIMITS[:, 1])
    np.testing.assert_allclose(c.joints_rad[1:], [math.pi / 2, 0.0], atol=1e-6)
    # a command exactly at the limit with an underdamped servo: the hard stop holds, no count
    c.apply_command(p.JointCommand((-math.pi, 0.0, -math.pi), (3.0, 3.0, 3.0)))
    assert c.out_of_limit_commands == 1
    for _ in range(400):
        c.step(0.01)
        q = c.joints_rad
        assert np.all(q >= LIMITS[:, 0]) and np.all(q <= LIMITS[:, 1])
    assert c.state_message().at_limit  # resting on the lower limits
    c.apply_command(p.JointCommand((0.0, 0.0, -1.0), (3.0, 3.0, 3.0)))
    for _ in range(400):
        c.step(0.01)
    assert not c.state_message().at_limit and c.state_message().enabled


def test_card_speaks_the_protocol():
    c = card()
    seq = iter(range(100))

    def cmd_frame(angles, device=1, s=None, key=None):
        return p.encode_frame(p.JointCommand(angles, (1.0, 1.0, 1.0)), device_id=device,
                              sequence=next(seq) if s is None else s, timestamp_ns=0, key=key)

    first = cmd_frame((0.1, 0.1, -0.5))
    assert c.handle(first) == [] and c.commands_accepted == 1
    np.testing.assert_allclose(c.target_rad, [0.1, 0.1, -0.5])
    assert c.handle(first) == []  # replayed
    assert c.handle(cmd_frame((0.2, 0.2, -0.2), s=0)) == []  # stale number again
    assert c.handle(cmd_frame((0.2, 0.2, -0.2), device=2)) == []
    assert c.handle(b"garbage") == [] and c.handle(b"XCSS" + first[4:]) == []
    state_to_card = p.encode_frame(p.JointState((0, 0, 0), (0, 0, 0)), device_id=1, sequence=next(seq),
                                   timestamp_ns=0)
    assert c.handle(state_to_card) == []
    assert c.rejected == {"replay": 2, "wrong_device": 1, "truncated": 1, "bad_magic": 1, "unexpected_type": 1}
    np.testing.assert_allclose(c.target_rad, [0.1, 0.1, -0.5])  # nothing else got through
    reply = c.handle(p.encode_frame(p.Heartbeat(), device_id=1, sequence=next(seq), timestamp_ns=0))
    assert len(reply) == 1 and p.decode_frame(reply[0]).msg_type == p.MsgType.HEARTBEAT
    assert p.decode_frame(reply[0]).device_id == 1
    # state stream: rate-limited, monotonic sequence numbers
    frames = []
    for _ in range(100):
        c.step(0.01)
        frames += c.outgoing(c.time_s)
    decoded_ = [p.decode_frame(f) for f in frames]
    assert len(decoded_) == 100 and all(f.msg_type == p.MsgType.JOINT_STATE for f in decoded_)
    seqs = [f.sequence for f in decoded_]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert decoded_[-1].message.angles_rad == tuple(c.joints_rad)


def test_card_with_a_key_requires_authenticated_commands():
    c = card(key=KEY)
    plain = p.encode_frame(p.JointCommand((0.1, 0.1, -0.5), (1, 1, 1)), device_id=1, sequence=1, timestamp_ns=0)
    wrong = p.encode_frame(p.JointCommand((0.1, 0.1, -0.5), (1, 1, 1)), device_id=1, sequence=2, timestamp_ns=0,
                           key=b"x" * 32)
    good = p.encode_frame(p.JointCommand((0.1, 0.1, -0.5), (1, 1, 1)), device_id=1, sequence=3, timestamp_ns=0,
                          key=KEY)
    c.handle(plain)
    c.handle(wrong)
    assert c.commands_accepted == 0 and c.rejected == {"missing_hmac": 1, "bad_hmac": 1}
    c.handle(good)
    assert c.commands_accepted == 1
    c.step(0.01)
    out = c.outgoing(c.time_s)
    assert p.decode_frame(out[0], key=KEY).authenticated
    with pytest.raises(p.ProtocolError, match="unexpected_hmac"):
        p.decode_frame(out[0])


# ---------------------------------------------------------------------------------------------------
# faults
def test_motion_card_drop_fraction_drops_about_that_fraction():
    c = card(faults=fd.FaultSwitches(motion_drop_fraction=0.2))
    n_out = 0
    for _ in range(2000):
        c.step(0.01)
        n_out += len(c.outgoing(c.time_s))
    stats = c.sender_stats
    assert stats["emitted"] == 2000 and stats["dropped"] + stats["delivered"] == 2000
    assert n_out == stats["delivered"]
    assert abs(stats["dropped"] / 2000 - 0.2) < 0.035  # ±4 standard deviations of a binomial
    # incoming commands are lost too
    got = 0
    for s in range(500):
        before = c.commands_accepted
        c.handle(p.encode_frame(p.JointCommand(tuple(Q0), (1, 1, 1)), device_id=1, sequence=s, timestamp_ns=0))
        got += c.commands_accepted - before
    assert abs((500 - got) / 500 - 0.2) < 0.075 and c.stats["dropped_in"] == 500 - got
    # seeded: a second card with the same seed drops the same frames
    c2 = card(faults=fd.FaultSwitches(motion_drop_fraction=0.2))
    c3 = card(faults=fd.FaultSwitches(motion_drop_fraction=0.2))
    for _ in range(50):
        c2.step(0.01)
        c3.step(0.01)
        assert c2.outgoing(c2.time_s) == c3.outgoing(c3.time_s)


def test_motion_card_late_frames_arrive_late_with_their_emission_time():
    c = card(faults=fd.FaultSwitches(motion_late_s=0.25))
    arrivals = []
    for _ in range(100):
        c.step(0.01)
        arrivals += [(c.time_s, p.decode_frame(f)) for f in c.outgoing(c.time_s)]
    assert arrivals and arrivals[0][0] >= 0.25 - 1e-9
    for t, f in arrivals:
        assert t - f.timestamp_ns * 1e-9 == pytest.approx(0.25, abs=1e-6)
    seqs = [f.sequence for _, f in arrivals]
    assert seqs == sorted(seqs)
    assert c.sender_stats["delayed"] == 100 and len(arrivals) == 100 - 25


def test_silent_motion_card_neither_sends_nor_listens():
    c = card(faults=fd.FaultSwitches(motion_silent=True))
    cmd = p.encode_frame(p.JointCommand((0.0, 0.0, -0.5), (1, 1, 1)), device_id=1, sequence=0, timestamp_ns=0)
    hb = p.encode_frame(p.Heartbeat(), device_id=1, sequence=1, timestamp_ns=0)
    assert c.handle(cmd) == [] and c.handle(hb) == []
    frames = []
    for _ in range(100):
        c.step(0.01)
        frames += c.outgoing(c.time_s)
    assert frames == [] and c.commands_accepted == 0
    np.testing.assert_allclose(c.joints_rad, Q0)  # still holding the old target
    c.set_faults(fd.FaultSwitches())
    c.step(0.01)
    assert len(c.outgoing(c.time_s)) == 1  # speaks again, without a burst of missed frames


def test_tension_faults_silent_stuck_noisy_out_of_range(scenario, q_start):
    # the frame counts below are for 100 Hz streams (the defaults are the graph's 50 Hz tensions, 20 Hz joints)
    rig = make_rig(scenario, q_start, seed=3, faults=fd.FaultSwitches(tension_silent=True, robots=(1,)),
                   tension_rate_hz=100.0, joint_state_rate_hz=100.0)
    frames = run(rig, 0.5)
    counts = [len(decoded(frames, fd.DeviceKind.TENSION_SENSOR, k)) for k in range(3)]
    assert counts[1] == 0 and counts[0] == counts[2] == 50
    assert len(decoded(frames, fd.DeviceKind.MOTION_CARD, 1)) == 50  # only the sensor is silent
    # stuck: the value freezes while the physics changes (robot 0 is lowered)
    last = decoded(frames, fd.DeviceKind.TENSION_SENSOR, 0)[-1].message.tension_n
    rig.set_faults(fd.FaultSwitches(tension_stuck=True, robots=(0,)))
    q_new = np.array(q_start)
    q_new[0, 1] -= 0.1
    rig.handle(p.encode_frame(p.JointCommand(tuple(q_new[0]), (1, 1, 1)), device_id=0, sequence=0, timestamp_ns=0))
    frames = run(rig, 3.0)
    stuck = [f.message.tension_n for f in decoded(frames, fd.DeviceKind.TENSION_SENSOR, 0)]
    free = [f.message.tension_n for f in decoded(frames, fd.DeviceKind.TENSION_SENSOR, 2)]
    assert len(stuck) == 300 and set(stuck) == {last}
    assert abs(rig.state.tensions_n[0] - last) > 1.0  # the true tension moved away
    assert np.std(free) > 0.1
    rig.set_faults(fd.FaultSwitches())
    frames = run(rig, 0.3)
    unstuck = [f.message.tension_n for f in decoded(frames, fd.DeviceKind.TENSION_SENSOR, 0)]
    assert len(set(unstuck)) == len(unstuck) == 30
    np.testing.assert_allclose(np.mean(unstuck), rig.state.tensions_n[0], atol=0.15)  # settled: true ± noise
    # noisy
    rig.set_faults(fd.FaultSwitches(tension_noisy=True, tension_noisy_std_n=5.0))
    frames = run(rig, 1.0)
    vals = np.array([f.message.tension_n for f in decoded(frames, fd.DeviceKind.TENSION_SENSOR, 2)])
    assert 3.5 < np.std(vals) < 6.5
    # out of range
    rig.set_faults(fd.FaultSwitches(tension_out_of_range=True, robots=(2,)))
    frames = run(rig, 0.1)
    oor = decoded(frames, fd.DeviceKind.TENSION_SENSOR, 2)
    assert all(f.message.tension_n == 300.0 and f.message.saturated and not f.message.ok for f in oor)
    assert all(f.message.ok for f in decoded(frames, fd.DeviceKind.TENSION_SENSOR, 0))


def test_tracker_faults_silence_them(scenario, q_start):
    rig = make_rig(scenario, q_start, faults=fd.FaultSwitches(tracker_silent=True))
    frames = run(rig, 0.5)
    assert decoded(frames, fd.DeviceKind.OBJECT_TRACKER) == []
    assert len(decoded(frames, fd.DeviceKind.OBSTACLE_TRACKER)) == 11  # slots 0, 0.05, ..., 0.5 s
    rig.set_faults(fd.FaultSwitches(obstacle_tracker_silent=True))
    frames = run(rig, 0.5)
    assert decoded(frames, fd.DeviceKind.OBSTACLE_TRACKER) == []
    assert len(decoded(frames, fd.DeviceKind.OBJECT_TRACKER)) == 10  # the default 20 Hz over 0.5 s


def test_fault_switches_validate():
    with pytest.raises(ValueError, match="motion_drop_fraction"):
        fd.FaultSwitches(motion_drop_fraction=1.5)
    with pytest.raises(ValueError, match="motion_late_s"):
        fd.FaultSwitches(motion_late_s=-1.0)
    with pytest.raises(ValueError, match=r"robots\[0\]"):
        fd.FaultSwitches(robots=(-1,))
    with pytest.raises(ValueError, match="tension_stuck"):
        fd.FaultSwitches(tension_stuck=1)
    f = fd.FaultSwitches(motion_silent=True, tracker_silent=True, robots=(2,))
    assert f.for_robot(2).motion_silent and not f.for_robot(0).motion_silent
    assert f.for_robot(0).tracker_silent


# ---------------------------------------------------------------------------------------------------
# trackers and the whole rig
def test_obstacle_tracker_reports_the_scenario_obstacles(scenario):
    tr = fd.FakeObstacleTracker(scenario.dynamic_obstacles, np.random.default_rng(0), position_noise_std_m=0.0,
                                velocity_noise_std_mps=0.0)
    assert tr.obstacle_ids == ("S1", "C1")
    for t in (0.0, 3.7, 50.0):
        msg = tr.measure(t)
        assert [r.obstacle_id for r in msg.obstacles] == [0, 1]
        for r, d in zip(msg.obstacles, scenario.dynamic_obstacles):
            np.testing.assert_allclose(r.position_m, d.position_at(t), atol=1e-12)
            np.testing.assert_allclose(r.velocity_mps, d.velocity_at(t), atol=1e-12)
            shape = r.to_shape()
            assert type(shape) is type(d.shape)
    assert tr.measure(3.7).obstacles[1].dims_m == pytest.approx((0.2, 0.6, 0.0), rel=1e-7)
    noisy = fd.FakeObstacleTracker(scenario.dynamic_obstacles, np.random.default_rng(0))
    err = np.array([np.subtract(noisy.measure(1.0).obstacles[0].position_m, scenario.dynamic_obstacles[0]
                                .position_at(1.0)) for _ in range(300)])
    assert 0.003 < err.std() < 0.007
    frames = []
    for i in range(1, 101):
        frames += tr.outgoing(i * 0.01)
    assert len(frames) == 21  # 20 Hz: slots 0, 0.05, ..., 1.0 s
    assert all(p.decode_frame(f).device_id == 1 for f in frames)


def test_rig_moves_the_object_when_driven_over_the_wire(scenario, q_start):
    """A smooth (minimum-jerk) joint trajectory streamed as JOINT_COMMAND frames at 100 Hz, as the
    coordinator will: the object follows, the cables stay taut, the tensions positive."""
    rig = make_rig(scenario, q_start, seed=5)
    goal = np.array([0.3, 1.5, 1.6])
    q_goal = fd.initial_joints_for(scenario.rig, goal)
    L = scenario.rig.cable.length_m
    frames = []
    duration, dt = 4.0, 0.01
    for i in range(600):
        tau = min(1.0, (i + 1) * dt / duration)
        q_cmd = q_start + (q_goal - q_start) * (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5)
        for k in range(3):
            replies = rig.handle(p.encode_frame(p.JointCommand(tuple(q_cmd[k]), (1.0, 1.0, 1.0)), device_id=k,
                                                sequence=i, timestamp_ns=int(rig.time_s * 1e9)))
            assert replies == []
        st_ = rig.step(dt)
        assert st_.physics_ok and st_.taut.all()
        np.testing.assert_allclose(np.linalg.norm(st_.ends_m - st_.attachment_m, axis=1), L, rtol=1e-9)
        assert np.all(st_.tensions_n > 10.0)
        frames += rig.outgoing()
    assert all(c.commands_accepted == 600 and not c.rejected for c in rig.motion_cards)
    st_ = rig.state
    np.testing.assert_allclose(st_.joints_rad, q_goal, atol=1e-4)
    np.testing.assert_allclose(st_.object_m, goal, atol=1e-3)
    pl = statics.place_anchors_rig(scenario.rig, goal)
    np.testing.assert_allclose(st_.tensions_n, pl.tensions_n, rtol=1e-3)
    poses = decoded(frames, fd.DeviceKind.OBJECT_TRACKER)
    assert len(poses) == 121 and all(f.message.valid for f in poses)  # the default 20 Hz over 6 s
    np.testing.assert_allclose(poses[-1].message.position_m, goal, atol=5e-3)
    # every device numbers its frames monotonically and stamps them with its clock
    for kind in fd.DeviceKind:
        for k in range(3):
            fs = decoded(frames, kind, k)
            seqs = [f.sequence for f in fs]
            assert seqs == list(range(len(seqs)))
            ts = [f.timestamp_ns for f in fs]
            assert ts == sorted(ts)
    states = decoded(frames, fd.DeviceKind.MOTION_CARD, 0)
    assert states[-1].message.angles_rad == pytest.approx(tuple(st_.joints_rad[0]))


def test_rig_is_deterministic_for_a_seed(scenario, q_start):
    a = make_rig(scenario, q_start, seed=11, faults=fd.FaultSwitches(motion_drop_fraction=0.3))
    b = make_rig(scenario, q_start, seed=11, faults=fd.FaultSwitches(motion_drop_fraction=0.3))
    c = make_rig(scenario, q_start, seed=12, faults=fd.FaultSwitches(motion_drop_fraction=0.3))
    fa, fb, fc = run(a, 0.3), run(b, 0.3), run(c, 0.3)
    assert [f.data for f in fa] == [f.data for f in fb]
    assert [f.data for f in fa] != [f.data for f in fc]


def test_rig_routing_and_refusals(scenario, q_start):
    rig = make_rig(scenario, q_start)
    assert rig.handle(b"") == [] and rig.handle(b"\x00" * 40) == []
    reading = p.encode_frame(p.TensionReading(1.0), device_id=0, sequence=0, timestamp_ns=0)
    assert rig.handle(reading) == []
    hb = p.encode_frame(p.Heartbeat(), device_id=7, sequence=0, timestamp_ns=0)
    assert rig.handle(hb) == []
    assert rig.rejected == {"truncated": 1, "bad_magic": 1, "unroutable": 1, "unknown_device": 1}
    hb = p.encode_frame(p.Heartbeat(), device_id=2, sequence=0, timestamp_ns=0)
    out = rig.handle(hb)
    assert len(out) == 1 and out[0].device == fd.DeviceRef(fd.DeviceKind.MOTION_CARD, 2)
    assert rig.handle(hb, fd.DeviceRef(fd.DeviceKind.TENSION_SENSOR, 0)) == []
    with pytest.raises(ValueError, match="ahead"):
        rig.outgoing(1.0)
    with pytest.raises(ValueError, match="dt_s"):
        rig.step(0.0)
    # frames due at t = 0: one of each device
    kinds = sorted(f.device.kind.value for f in rig.outgoing(0.0))
    assert kinds == sorted(["motion_card"] * 3 + ["tension_sensor"] * 3 + ["object_tracker", "obstacle_tracker"])


def test_rig_from_scenario_start_and_refusals(scenario, q_start):
    rig = fd.FakeRig.from_scenario(scenario, np.random.default_rng(0))
    np.testing.assert_allclose(rig.state.joints_rad, q_start, atol=1e-12)
    np.testing.assert_allclose(rig.state.object_m, START, atol=1e-9)
    with pytest.raises(ValueError, match="object_m"):
        fd.initial_joints_for(scenario.rig, (0.0, 0.0, 20.0))
    with pytest.raises(ValueError, match="rng"):
        fd.FakeRig.from_scenario(scenario, 0, initial_joints_rad=q_start)
    with pytest.raises(ValueError, match="initial_joints_rad"):
        fd.FakeRig.from_scenario(scenario, np.random.default_rng(0), initial_joints_rad=np.zeros((2, 3)))
    o = scenario.rig.object
    distinct = dataclasses.replace(scenario.rig, object=ObjectConfig(o.mass_kg, o.shape, o.radius_m, o.height_m,
                                                                       "distinct"))
    with pytest.raises(ValueError, match="lumped"):
        fd.FakeRig(distinct, (), np.random.default_rng(0), q_start)
    with pytest.raises(ValueError, match="servo_order"):
        fd.FakeRigOptions(servo_order=3)
    with pytest.raises(ValueError, match="initial_joints_rad"):
        fd.FakeMotionCard(0, LIMITS, (0.0, 2.0, -1.0), np.random.default_rng(0))
