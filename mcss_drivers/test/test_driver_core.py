"""Pure logic of the hardware-side nodes: limit enforcement, frame checks, freshness, parameters."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_core.config import load_scenario
from mcss_core.geometry import Cuboid, Cylinder, Sphere
from mcss_drivers import driver_core as dc
from mcss_drivers import fake as fd
from mcss_drivers import protocol as p

PI = math.pi
LIMITS = np.array([[-PI, PI], [-PI / 2, PI / 2], [-PI, 0.0]])  # paper_sim
CAP = 0.5


def core(**kw):
    args = dict(robot_index=2, joint_limits_rad=LIMITS, max_joint_speed_radps=CAP, heartbeat_period_s=0.5)
    args.update(kw)
    return dc.MotionCardDriverCore(**args)


def decode_cmd(frame):
    f = p.decode_frame(frame)
    assert f.msg_type == p.MsgType.JOINT_COMMAND
    return f


# ---------------------------------------------------------------------------------------------------
# motion card: commands
def test_a_command_within_limits_is_encoded_for_the_robots_device_id():
    c = core()
    out = c.command([0.1, 0.2, -0.3], [0.1, 0.2, 0.3], timestamp_ns=123)
    assert out.accepted and out.frame is not None
    f = decode_cmd(out.frame)
    assert f.device_id == 1  # robot 2 -> wire device 1
    assert f.timestamp_ns == 123
    assert f.message.angles_rad == (0.1, 0.2, -0.3)
    assert f.message.max_speeds_radps == (0.1, 0.2, 0.3)
    assert c.commands_sent == 1 and not c.rejected_commands


def test_a_target_outside_the_joint_limits_is_rejected_and_not_encoded():
    c = core()
    seq = c.next_sequence
    out = c.command([0.0, 2.0, -0.5], [0.1, 0.1, 0.1])
    assert not out.accepted and out.frame is None
    assert out.reason == "outside_joint_limits" and out.field == "position[1]"
    assert "outside the joint limits" in out.problem and "joint_2" in out.problem
    assert c.next_sequence == seq  # nothing was encoded
    assert c.rejected_commands == {"outside_joint_limits": 1} and c.commands_sent == 0


def test_targets_exactly_at_the_limits_are_inside():
    c = core()
    assert c.command(LIMITS[:, 0]).accepted
    assert c.command(LIMITS[:, 1]).accepted
    assert not c.command([LIMITS[0, 1], LIMITS[1, 1], np.nextafter(0.0, 1.0)]).accepted


@settings(max_examples=300, deadline=None)
@given(q=st.lists(st.floats(min_value=-10, max_value=10) | st.sampled_from([math.nan, math.inf, -math.inf]),
                  min_size=0, max_size=4),
       v=st.lists(st.floats(min_value=-5, max_value=5) | st.sampled_from([math.nan, math.inf, 0.0]),
                  min_size=0, max_size=4))
def test_no_encoded_command_ever_leaves_the_limits_or_the_speed_cap(q, v):
    c = core()
    out = c.command(q, v)
    if out.frame is None:
        assert not out.accepted and out.reason in dc.COMMAND_REJECT_REASONS
        assert out.field.startswith(("position", "velocity"))
        return
    m = decode_cmd(out.frame).message
    a = np.array(m.angles_rad)
    assert np.all(a >= LIMITS[:, 0]) and np.all(a <= LIMITS[:, 1])
    s = np.array(m.max_speeds_radps)
    assert np.all(s > 0.0) and np.all(s <= CAP)
    assert len(q) == 3 and len(v) in (0, 3)


def test_speeds_are_capped_and_zero_or_missing_means_the_cap():
    c = core()
    m = decode_cmd(c.command([0.0, 0.0, -1.0], [0.0, 0.2, 7.0]).frame).message
    assert m.max_speeds_radps == (CAP, 0.2, CAP)
    m = decode_cmd(c.command([0.0, 0.0, -1.0], []).frame).message
    assert m.max_speeds_radps == (CAP, CAP, CAP)
    assert c.speeds_capped == 2


@pytest.mark.parametrize("q,v,reason,field,words", [
    ([0.0, 0.0], [], "wrong_length", "position", "expected 3"),
    ([0.0, 0.0, -1.0, 0.0], [], "wrong_length", "position", "got 4"),
    ([0.0, math.nan, -1.0], [], "non_finite", "position[1]", "finite"),
    ([0.0, 0.0, -math.inf], [], "non_finite", "position[2]", "finite"),
    ([0.0, 0.0, -1.0], [0.1, 0.1], "wrong_length", "velocity", "got 2"),
    ([0.0, 0.0, -1.0], [0.1, math.nan, 0.1], "non_finite", "velocity[1]", "finite"),
    ([0.0, 0.0, -1.0], [0.1, 0.1, -0.2], "negative_speed", "velocity[2]", ">= 0"),
    (["a", 0.0, -1.0], [], "non_finite", "position[0]", "expected a number"),
    ("abc", [], "wrong_length", "position", "sequence"),
    (None, [], "wrong_length", "position", "sequence"),
])
def test_bad_commands_are_rejected_naming_the_field(q, v, reason, field, words):
    c = core()
    out = c.command(q, v)
    assert not out.accepted and out.frame is None
    assert (out.reason, out.field) == (reason, field)
    assert words in out.problem
    assert out.message.startswith(field + ": ")
    assert c.rejected_commands[reason] == 1


def test_sequence_numbers_are_consecutive_and_wrap():
    c = core(initial_sequence=p.SEQUENCE_MODULUS - 2)
    seqs = [p.decode_frame(c.command([0.0, 0.0, -1.0]).frame).sequence for _ in range(2)]
    seqs.append(p.decode_frame(c.heartbeat(0.0)).sequence)
    assert seqs == [p.SEQUENCE_MODULUS - 2, p.SEQUENCE_MODULUS - 1, 0]


def test_heartbeat_every_period():
    c = core(heartbeat_period_s=0.5)
    assert c.heartbeat(10.0) is not None  # the first call emits
    assert c.heartbeat(10.2) is None
    hb = c.heartbeat(10.5)
    assert hb is not None and p.decode_frame(hb).msg_type == p.MsgType.HEARTBEAT
    assert c.heartbeat(10.9) is None and c.heartbeat(11.0) is not None
    assert c.heartbeats_sent == 3


def test_a_fake_card_accepts_what_the_driver_core_sends_and_never_sees_an_out_of_limit_command():
    sc = load_scenario("scenario1")
    rig = fd.FakeRig.from_scenario(sc, np.random.default_rng(0))
    q0 = rig.state.joints_rad
    drv = [dc.MotionCardDriverCore(k, sc.rig.joint_limits_rad[k - 1], CAP, initial_sequence=1000 * k)
           for k in (1, 2, 3)]
    rng = np.random.default_rng(1)
    for _ in range(200):
        k = int(rng.integers(1, 4))
        q = q0[k - 1] + rng.normal(0.0, 1.0, 3)  # many of these leave the limits
        out = drv[k - 1].command(q, rng.uniform(0.0, 2.0, 3))
        if out.frame is not None:
            rig.handle(out.frame, fd.DeviceRef(fd.DeviceKind.MOTION_CARD, k - 1))
    assert sum(d.commands_sent for d in drv) > 20
    assert sum(d.rejected_commands["outside_joint_limits"] for d in drv) > 20
    assert [c.out_of_limit_commands for c in rig.motion_cards] == [0, 0, 0]
    assert [c.commands_accepted for c in rig.motion_cards] == [d.commands_sent for d in drv]
    assert all(not c.rejected for c in rig.motion_cards)
    assert np.all(np.array([c.speed_limits_radps for c in rig.motion_cards]) <= CAP)


# ---------------------------------------------------------------------------------------------------
# motion card: received frames
def state_frame(seq, device_id=1, angles=(0.1, 0.2, -0.3), status=p.JointStatus.ENABLED):
    return p.encode_frame(p.JointState(angles, (0.0, 0.0, 0.0), status), device_id=device_id, sequence=seq,
                          timestamp_ns=seq * 1000)


def test_joint_states_are_decoded_and_bad_frames_counted_by_reason():
    c = core()
    s = c.receive(state_frame(5), now_s=1.0)
    assert s.angles_rad == (0.1, 0.2, -0.3) and s.enabled and not s.fault and s.sequence == 5
    assert c.last_state == s and c.silent_for(1.5) == pytest.approx(0.5)
    assert c.receive(state_frame(5), 1.1) is None  # replay
    assert c.receive(state_frame(3), 1.2) is None  # late
    assert c.receive(state_frame(6, device_id=0), 1.3) is None  # another card's frame
    bad = bytearray(state_frame(7))
    bad[-1] ^= 0xFF
    assert c.receive(bytes(bad), 1.4) is None  # CRC
    assert c.receive(b"garbage", 1.5) is None
    assert c.receive(p.encode_frame(p.TensionReading(3.0), device_id=1, sequence=8, timestamp_ns=0), 1.6) is None
    assert c.receive(12345, 1.7) is None  # not even bytes: counted, never raised
    assert c.frames.rejected == {"replay": 1, "out_of_order": 1, "wrong_device": 1, "checksum_mismatch": 1,
                                 "truncated": 1, "unexpected_type": 1, "not_bytes": 1}
    assert c.receive(state_frame(9), 2.0).sequence == 9  # still working
    hb = p.encode_frame(p.Heartbeat(), device_id=1, sequence=10, timestamp_ns=0)
    assert c.receive(hb, 2.1) is None and c.heartbeats_received == 1


@settings(max_examples=200, deadline=None)
@given(st.binary(min_size=0, max_size=120))
def test_random_bytes_never_raise(data):
    c = core()
    assert c.receive(data, 0.0) is None or isinstance(c.last_state, dc.JointStateSample)


def test_a_restarted_device_is_resynchronised_after_a_run_of_sequence_rejections():
    chk = dc.FrameChecker(1, [p.MsgType.JOINT_STATE], resync_after=5)
    assert chk.check(state_frame(1000)) is not None
    for s in range(5):  # the card restarted its counter at 0: locked out ...
        assert chk.check(state_frame(s)) is None
    assert chk.resyncs == 1
    assert chk.check(state_frame(5)) is not None  # ... until the tracker was reset
    assert chk.check(state_frame(5)) is None  # and replays are caught again


# ---------------------------------------------------------------------------------------------------
# tensions
def reading(seq, value, status=p.TensionStatus.OK, device_id=0):
    return p.encode_frame(p.TensionReading(value, status), device_id=device_id, sequence=seq, timestamp_ns=0)


@pytest.mark.parametrize("status,valid", [
    (p.TensionStatus.OK, True), (p.TensionStatus.OK | p.TensionStatus.SATURATED, False),
    (p.TensionStatus.SATURATED, False), (p.TensionStatus.FAULT, False), (p.TensionStatus.NONE, False)])
def test_tension_validity_from_the_status(status, valid):
    t = dc.TensionDriverCore(1)
    s = t.receive(reading(1, 250.0, status), 0.0)
    assert s.valid is valid
    assert s.tension_n == 250.0  # as measured, never clamped


def test_tension_driver_takes_its_own_channel_only():
    t = dc.TensionDriverCore(3)
    assert t.receive(reading(1, 10.0, device_id=2), 0.0).tension_n == 10.0
    assert t.receive(reading(2, 10.0, device_id=0), 0.0) is None
    assert t.frames.rejected == {"wrong_device": 1}


def test_aggregator_latest_values_nan_until_heard_and_freshness():
    a = dc.TensionAggregator(3, stale_after_s=0.3)
    s = a.snapshot(0.0)
    assert np.all(np.isnan(s.tensions_n)) and not s.valid.any() and np.all(np.isinf(s.age_s))
    a.update(1, 37.0, True, 10.0)
    a.update(2, -4.0, True, 10.1)  # a negative reading is kept as it is
    a.update(3, 150.0, False, 10.2)
    s = a.snapshot(10.25)
    np.testing.assert_array_equal(s.tensions_n, [37.0, -4.0, 150.0])
    np.testing.assert_array_equal(s.valid, [True, True, False])
    s = a.snapshot(10.35)  # robot 1's reading is now 0.35 s old
    np.testing.assert_array_equal(s.valid, [False, True, False])
    np.testing.assert_array_equal(s.tensions_n, [np.nan, -4.0, 150.0])  # stale: NaN; fresh but invalid: kept
    assert not a.update(4, 1.0, True, 10.0) and not a.update(0, 1.0, True, 10.0)
    assert a.rejected == {"unknown_robot": 2}


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 3), st.floats(-100, 300), st.booleans(), st.floats(0, 10)), max_size=30),
       st.floats(0, 12), st.floats(0.01, 2.0))
def test_aggregator_matches_a_direct_computation(updates, now, stale):
    a = dc.TensionAggregator(3, stale)
    latest = {}
    for k, v, ok, t in updates:
        a.update(k, v, ok, t)
        latest[k] = (v, ok, t)
    s = a.snapshot(now)
    for k in (1, 2, 3):
        if k not in latest:
            assert math.isnan(s.tensions_n[k - 1]) and not s.valid[k - 1]
        else:
            v, ok, t = latest[k]
            fresh = now - t <= stale
            assert (s.tensions_n[k - 1] == v) if fresh else math.isnan(s.tensions_n[k - 1])
            assert s.valid[k - 1] == (ok and fresh)


# ---------------------------------------------------------------------------------------------------
# trackers
def test_object_tracker_core():
    o = dc.ObjectTrackerCore()
    f = p.encode_frame(p.ObjectPose((0.0, 2.0, 1.0), (0.1, 0.0, 0.0), True), device_id=0, sequence=1, timestamp_ns=5)
    s = o.receive(f, 0.0)
    assert s.position_m == (0.0, 2.0, 1.0) and s.velocity_mps == (0.1, 0.0, 0.0) and s.valid
    assert o.receive(f, 0.1) is None and o.frames.rejected == {"replay": 1}


def test_obstacle_tracker_maps_wire_ids_to_the_scenario_ids():
    sc = load_scenario("scenario1")
    o = dc.ObstacleTrackerCore([d.id for d in sc.dynamic_obstacles], device_id=1)
    recs = [p.ObstacleRecord.from_shape(i, d.shape, (0.1 * i, 0.0, 0.0)) for i, d in enumerate(sc.dynamic_obstacles)]
    recs.append(p.ObstacleRecord.from_shape(7, Sphere((0.0, 0.0, 1.0), 0.25)))
    f = p.encode_frame(p.ObstacleList(tuple(recs)), device_id=1, sequence=1, timestamp_ns=0)
    got = o.receive(f, 0.0)
    assert [t.obstacle_id for t in got] == ["S1", "C1", "tracked_7"]
    assert o.unknown_ids == 1
    for t, d in zip(got, sc.dynamic_obstacles):
        assert type(t.shape) is type(d.shape)
        np.testing.assert_allclose(t.shape.reference_point_m, d.shape.reference_point_m)
    assert got[1].velocity_mps == (0.1, 0.0, 0.0)


def test_static_obstacle_entries():
    sc = load_scenario("scenario1")
    e = dc.static_obstacle_entries(sc)
    assert [i for i, _ in e] == [f"static_{i}" for i in range(12)]
    assert tuple(s for _, s in e) == sc.static_obstacles
    assert {type(s) for _, s in e} == {Sphere, Cylinder, Cuboid}


# ---------------------------------------------------------------------------------------------------
# parameters
def test_param_specs_defaults_are_valid_and_help_lists_every_parameter():
    for node, specs in dc.NODE_PARAMS.items():
        assert [s.name for s in specs][:8] == ["scenario", "rig", "udp_base_port", "device_host", "joint_state_rate_hz",
                                               "tension_rate_hz", "object_rate_hz", "obstacle_rate_hz"]
        text = dc.format_help(node)
        assert text.startswith(f"usage: {node}")
        for s in specs:
            assert f"  {s.name} (" in text
        assert dc.check_params(node, {}) == {s.name: s.default for s in specs}


@pytest.mark.parametrize("name,value,words", [
    ("udp_base_port", 80, "udp_base_port: must be in [1024"),
    ("udp_base_port", "x", "udp_base_port: expected an integer"),
    ("udp_base_port", 1.5, "udp_base_port: expected an integer"),
    ("tension_rate_hz", 0.0, "tension_rate_hz: must be in"),
    ("tension_rate_hz", True, "tension_rate_hz: expected a number"),
    ("max_joint_speed_radps", math.inf, "max_joint_speed_radps: must be finite"),
    ("scenario", 3, "scenario: expected a string"),
    ("device_host", "10.0.0.5", "device_host: '10.0.0.5' is not a loopback address"),
])
def test_bad_parameters_name_the_parameter(name, value, words):
    with pytest.raises(dc.DriverConfigError, match="parameter " + words.replace("[", r"\[").replace("(", r"\(")):
        dc.check_params("motion_card_driver", {name: value})


def test_an_integer_is_accepted_for_a_float_parameter():
    assert dc.check_params("obstacle_tracker", {"static_period_s": 2})["static_period_s"] == 2.0


def test_load_graph_scenario_and_robot_index():
    sc = dc.load_graph_scenario("scenario1")
    assert sc.name == "scenario1" and sc.rig.name == "paper_sim"
    with pytest.raises(dc.DriverConfigError, match="parameter scenario: cannot load 'no_such'"):
        dc.load_graph_scenario("no_such")
    with pytest.raises(dc.DriverConfigError, match="parameter rig: cannot load"):
        dc.load_graph_scenario("scenario1", "no_such_rig")
    assert dc.load_graph_scenario("scenario1", "lab_rig").rig.name == "lab_rig"
    assert dc.check_robot_index(3, 3) == 3
    with pytest.raises(dc.DriverConfigError, match=r"parameter robot_index: must be in \[1, 3\]"):
        dc.check_robot_index(4, 3)
    assert dc.device_id_of_robot(1) == 0
    assert dc.joint_names(2) == ("robot_2/joint_1", "robot_2/joint_2", "robot_2/joint_3")
