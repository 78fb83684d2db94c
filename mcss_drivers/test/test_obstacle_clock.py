"""The fake rig's obstacle clock: 'boot' (obstacle time = emulator time) or 'motion' (the obstacles wait
at their t = 0 positions until the object has first moved more than motion_threshold_m)."""
import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_drivers import fake as fd
from mcss_drivers import protocol as p

DT = 0.01


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("scenario1")  # dynamic obstacles S1 (sphere) and C1 (cylinder), both moving


def make(scenario, **opts):
    o = fd.FakeRigOptions(obstacle_position_noise_std_m=0.0, obstacle_velocity_noise_std_mps=0.0, **opts)
    return fd.FakeRig.from_scenario(scenario, np.random.default_rng(0), options=o)


def obstacle_frames(frames):
    return [p.decode_frame(f.data).message for f in frames if f.device.kind == fd.DeviceKind.OBSTACLE_TRACKER]


def run(rig, seconds):
    frames = []
    for _ in range(int(round(seconds / DT))):
        rig.step(DT)
        frames += rig.outgoing()
    return frames


def expected_positions(scenario, t):
    return np.array([d.position_at(t) for d in scenario.dynamic_obstacles])


def command_robot1(rig, dq=0.01):
    q = rig.state.joints_rad[0] + np.array([dq, 0.0, 0.0])
    f = p.encode_frame(p.JointCommand(tuple(q), (0.3, 0.3, 0.3)), device_id=0, sequence=1, timestamp_ns=0)
    rig.handle(f, fd.DeviceRef(fd.DeviceKind.MOTION_CARD, 0))


def test_the_boot_clock_moves_the_obstacles_from_the_start(scenario):
    assert fd.FakeRigOptions().obstacle_clock == "motion"  # the default (mcss.yaml's, the graph's)
    rig = make(scenario, obstacle_clock="boot")
    assert rig.options.obstacle_clock == "boot"
    frames = run(rig, 1.0)
    st = rig.state
    assert st.obstacle_time_s == pytest.approx(rig.time_s)
    np.testing.assert_allclose(st.obstacle_positions_m, expected_positions(scenario, rig.time_s), atol=1e-12)
    assert not np.allclose(st.obstacle_positions_m, expected_positions(scenario, 0.0))
    last = obstacle_frames(frames)[-1]
    np.testing.assert_allclose([r.position_m for r in last.obstacles], expected_positions(scenario, rig.time_s),
                               atol=1e-9)
    assert rig.motion_started_s is None  # the object never moved (the clock is still tracked)


def test_motion_clock_holds_the_obstacles_until_the_object_moves(scenario):
    rig = make(scenario, obstacle_clock="motion", motion_threshold_m=0.005)
    x0 = np.array(rig.state.object_m)
    frames = run(rig, 2.0)
    assert rig.motion_started_s is None and rig.obstacle_time_s == 0.0
    assert rig.state.obstacle_time_s == 0.0
    np.testing.assert_allclose(rig.state.obstacle_positions_m, expected_positions(scenario, 0.0), atol=1e-12)
    for m in obstacle_frames(frames):
        np.testing.assert_allclose([r.position_m for r in m.obstacles], expected_positions(scenario, 0.0),
                                   atol=1e-9)
        np.testing.assert_allclose([r.velocity_mps for r in m.obstacles], 0.0, atol=1e-12)

    command_robot1(rig)
    started = None
    while rig.time_s < 5.0:
        rig.step(DT)
        moved = float(np.linalg.norm(np.array(rig.state.object_m) - x0))
        if started is None and moved > 0.005:
            started = rig.time_s  # the first step beyond the threshold
        if started is None:
            assert rig.state.obstacle_time_s == 0.0
    assert started is not None and rig.motion_started_s == pytest.approx(started)
    assert 2.0 < started < 3.0
    assert rig.obstacle_time_s == pytest.approx(rig.time_s - started)
    assert rig.obstacle_time_at(started - 0.5) == 0.0
    np.testing.assert_allclose(rig.state.obstacle_positions_m,
                               expected_positions(scenario, rig.time_s - started), atol=1e-12)
    np.testing.assert_allclose(rig.obstacle_positions_m, rig.state.obstacle_positions_m)
    frames = rig.outgoing()  # may or may not be due; run a little to get a fresh list
    frames += run(rig, 0.2)
    last = obstacle_frames(frames)[-1]
    t_obs = rig.obstacle_time_at(rig.time_s)
    # the frame was emitted at a slot <= now: its positions lie on the obstacles' paths at an obstacle time
    # in the last tracker period
    pos = np.array([r.position_m for r in last.obstacles])
    ts = np.linspace(t_obs - 0.06, t_obs, 61)
    err = np.min([np.max(np.abs(pos - expected_positions(scenario, t))) for t in ts])
    assert err < 1e-3
    assert np.any(np.abs(np.array([r.velocity_mps for r in last.obstacles])) > 0.0)


def test_a_large_threshold_never_starts_the_motion_clock(scenario):
    rig = make(scenario, obstacle_clock="motion", motion_threshold_m=1.0)
    command_robot1(rig)
    run(rig, 3.0)
    assert rig.motion_started_s is None and rig.obstacle_time_s == 0.0


def test_obstacle_clock_options_are_checked():
    with pytest.raises(ValueError, match="FakeRigOptions.obstacle_clock: must be one of boot, motion"):
        fd.FakeRigOptions(obstacle_clock="wall")
    with pytest.raises(ValueError, match="FakeRigOptions.motion_threshold_m"):
        fd.FakeRigOptions(motion_threshold_m=-0.1)


def test_a_scenario_without_dynamic_obstacles(scenario):
    import dataclasses
    sc = dataclasses.replace(scenario, dynamic_obstacles=())
    rig = fd.FakeRig.from_scenario(sc, np.random.default_rng(0), options=fd.FakeRigOptions(obstacle_clock="motion"))
    run(rig, 0.1)
    assert rig.state.obstacle_positions_m.shape == (0, 3)
