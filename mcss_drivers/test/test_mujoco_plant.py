"""The MuJoCo plant against physics computed by hand (issue 16, point 3), on both rigs: statics at rest,
the payload's pendulum (spec §15.2), a translation at constant acceleration (dynamic equilibrium and tilt),
a lengthened cable (exactly 0 N, the sensor within its noise of 0), the swing energy without damping and
its decay with the default damping; the servo model of the arms. No ROS."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mcss_core import kinematics as kin
from mcss_core import statics
from mcss_core.config import load_rig, load_scenario
from mcss_core.geometry import tilt_rad
from mcss_drivers.fake import FakeRig, FaultSwitches
from mcss_drivers.fake.mujoco_plant import LOAD_ERROR_RAD, MujocoPlant, model_xml
from mcss_drivers.fake.quasi_static import QuasiStaticPlant, hanging_point
from mcss_drivers.fake.rig import initial_joints_for

RIGS = {"paper_sim": "scenario1", "lab_rig": "lab"}
PAPER_FREQUENCY_HZ = {"paper_sim": 1.02, "lab_rig": 1.59}  # spec §15.2
TICK_S = 0.01


def setup(rig_name):
    rig = load_rig(rig_name)
    sc = load_scenario(RIGS[rig_name])
    q0 = initial_joints_for(rig, sc.start_m)
    return rig, sc, q0


def hold(plant, q0, seconds):
    """The servos holding q0 for ``seconds`` (device ticks of 10 ms); the states of every tick."""
    v = np.ones_like(q0)
    return [plant.advance_servos(q0, v, TICK_S) for _ in range(int(round(seconds / TICK_S)))]


def pendulum_frequency_hz(rig):
    """ω² = m g d / I_A about a horizontal axis through the attachment (spec §15.2)."""
    obj = rig.object
    d = float(np.linalg.norm(obj.attachment_offsets_m(rig.n_robots)[0]))
    i_a = obj.inertia_kgm2[0] + obj.mass_kg * d * d
    return math.sqrt(obj.mass_kg * rig.gravity_mps2 * d / i_a) / (2.0 * math.pi)


def swing_about_attachment(plant, rate_radps):
    """Start a small swing: the payload turning about its attachment point (which stays at rest)."""
    d = plant.data
    a = d.site_xpos[plant._attach].copy()
    c = d.xpos[plant._body].copy()
    w = np.array([rate_radps, 0.0, 0.0])  # body x = world x while upright
    d.qvel[plant._pv + 3:plant._pv + 6] = w
    d.qvel[plant._pv:plant._pv + 3] = np.cross(w, c - a)


@pytest.mark.parametrize("rig_name", sorted(RIGS))
def test_at_rest_the_tensions_are_the_lumped_statics(rig_name):
    rig, _, q0 = setup(rig_name)
    plant = MujocoPlant(rig, q0)
    st_ = hold(plant, q0, 0.5)[-1]
    expected = QuasiStaticPlant(rig).advance(q0, 0.0).tensions.tensions_n
    np.testing.assert_allclose(st_.tensions.tensions_n, expected, rtol=0.005)
    stretch = plant.cable_lengths_m - rig.cable.length_m
    print(f"\n{rig_name}: rest tensions {np.round(st_.tensions.tensions_n, 3)} N vs statics "
          f"{np.round(expected, 3)} N; cable stretch {np.round(stretch * 1e6, 3)} um")
    assert np.all(stretch > 0.0) and np.all(stretch < 2.5e-4)  # taut, and far below 1 mm
    assert math.degrees(tilt_rad(st_.object_quat_wxyz)) < 0.05  # hangs upright
    np.testing.assert_allclose(plant.joints_rad, q0, atol=LOAD_ERROR_RAD)  # the arms hold under the load


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(sorted(RIGS)), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_rest_statics_hold_wherever_the_payload_starts(rig_name, fx, fy, fz):
    """Property: for start points around the scenario's start (±20 % of the cable length), wherever a
    rest placement exists, the plant's rest tensions are the lumped statics within 0.5 %."""
    rig, sc, _ = setup(rig_name)
    start = np.asarray(sc.start_m) + 0.2 * rig.cable.length_m * np.array([fx, fy, 0.5 * fz])
    try:
        q0 = initial_joints_for(rig, start)
    except ValueError:
        return  # no rest placement there: nothing to check
    plant = MujocoPlant(rig, q0)
    got = hold(plant, q0, 0.3)[-1].tensions.tensions_n
    ends = kin.forward_kinematics(q0, rig.bases_m, rig.links_m)
    expected = QuasiStaticPlant(rig).advance(q0, 0.0).tensions.tensions_n
    assert np.all(expected > 0.0), (ends, expected)
    np.testing.assert_allclose(got, expected, rtol=0.005)


@pytest.mark.parametrize("rig_name", sorted(RIGS))
def test_a_small_swing_has_the_pendulum_frequency(rig_name):
    rig, _, q0 = setup(rig_name)
    plant = MujocoPlant(rig, q0)
    swing_about_attachment(plant, 0.05)
    xs = np.array([s.object_quat_wxyz[1] for s in hold(plant, q0, 8.0)])
    up = np.nonzero((xs[:-1] < 0.0) & (xs[1:] >= 0.0))[0]
    frac = -xs[up] / (xs[up + 1] - xs[up])  # linear interpolation of the crossings
    t = (up + frac) * TICK_S
    f = (len(t) - 1) / (t[-1] - t[0])
    f_closed = pendulum_frequency_hz(rig)
    print(f"\n{rig_name}: swing {f:.4f} Hz, closed form {f_closed:.4f} Hz, spec §15.2 {PAPER_FREQUENCY_HZ[rig_name]} Hz")
    assert len(t) >= 6
    assert abs(f - f_closed) <= 0.02 * f_closed
    assert abs(f - PAPER_FREQUENCY_HZ[rig_name]) <= 0.02 * PAPER_FREQUENCY_HZ[rig_name]


# (acceleration m/s², direction, hold in swing periods): the directions with room in each scenario's
# formation whose joints stay clear of the ±π wrap of joint 1 (the lab rig's robot 3 rests near φ1 = π)
TRANSLATION = {"paper_sim": (0.5, np.array([0.0, -1.0, 0.0]), 2.0), "lab_rig": (0.15, np.array([1.0, 0.0, 0.0]), 1.5)}


def reach_interval(rig, ends0, direction, span_m, step_m):
    """The shifts s (m) along ``direction`` for which the rigidly shifted ends stay within the arms' reach."""
    s = np.arange(-span_m, span_m + 1e-9, step_m)
    ends = ends0[None] + s[:, None, None] * direction
    ok = np.asarray(kin.joint_trajectory(ends, rig.bases_m, rig.links_m, rig.joint_limits_rad).ok)
    ok = ok.reshape(len(s), -1).all(axis=1)
    inside = s[ok]
    return float(inside.min()), float(inside.max())


@pytest.mark.parametrize("rig_name", sorted(RIGS))
def test_at_constant_acceleration_tensions_and_tilt_are_the_dynamic_equilibrium(rig_name):
    """The ends translate rigidly and exactly (not through the servos) with an acceleration ramped up
    smoothly over three swing periods (no residual swing) and then held at a for one and a half or two: the tensions
    match U T = m (a − g⃗) at the plant's own geometry within 1 %, and the payload hangs tilted back by
    atan(a / g) within 0.2°."""
    rig, sc, q_start = setup(rig_name)
    a, direction, holds = TRANSLATION[rig_name]
    dt = 1e-3
    period = 1.0 / pendulum_frequency_hz(rig)
    t_ramp, t_hold = 3.0 * period, holds * period
    t = np.arange(0.0, t_ramp + t_hold, dt)
    acc = np.where(t < t_ramp, 0.5 * a * (1.0 - np.cos(np.pi * np.minimum(t, t_ramp) / t_ramp)), a)
    vel = np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1])) * dt])
    pos = np.concatenate([[0.0], np.cumsum(0.5 * (vel[1:] + vel[:-1])) * dt])
    ends_start = kin.forward_kinematics(q_start, rig.bases_m, rig.links_m)
    lo, hi = reach_interval(rig, ends_start, direction, 0.8 * rig.cable.length_m, 0.01 * rig.cable.length_m)
    assert hi - lo > pos[-1], "the translation does not fit the arms' reach"
    shift = lo + 0.5 * (hi - lo - pos[-1])
    ends = ends_start[None] + (shift + pos)[:, None, None] * direction
    choice = kin.joint_trajectory(ends, rig.bases_m, rig.links_m, rig.joint_limits_rad)
    assert np.all(choice.ok)
    q = np.asarray(choice.joints_rad)
    qd = np.gradient(q, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    plant = MujocoPlant(rig, q[0])
    n_hold = int(round(t_hold / dt))
    plant.advance_prescribed(q[:-n_hold], qd[:-n_hold], qdd[:-n_hold])
    m = rig.object.mass_kg
    g = np.array([0.0, 0.0, -rig.gravity_mps2])
    tens, expect, tilt, lag = [], [], [], []
    for i in range(len(q) - n_hold, len(q) - 9, 10):
        s = plant.advance_prescribed(q[i:i + 10], qd[i:i + 10], qdd[i:i + 10])
        u = np.asarray(s.ends_m) - np.asarray(s.attachment_m)
        u /= np.linalg.norm(u, axis=1)[:, None]
        expect.append(np.linalg.solve(u.T, m * (a * direction - g)))
        tens.append(np.asarray(s.tensions.tensions_n))
        tilt.append(math.degrees(tilt_rad(s.object_quat_wxyz)))
        lag.append(float((np.asarray(s.object_m) - np.asarray(s.attachment_m)) @ direction))
    tens, expect, tilt = np.array(tens), np.array(expect), np.array(tilt)
    rel = np.abs(tens - expect) / expect
    theta = math.degrees(math.atan(a / rig.gravity_mps2))
    print(f"\n{rig_name}: a {a} m/s²: tension error max {rel.max() * 100:.3f} % (median "
          f"{np.median(rel) * 100:.3f} %), tilt {tilt.mean():.3f}° ({tilt.min():.3f}..{tilt.max():.3f}) vs "
          f"atan(a/g) {theta:.3f}°")
    assert rel.max() <= 0.01
    assert np.all(np.abs(tilt - theta) <= 0.2)
    assert all(x < 0.0 for x in lag)  # the centre trails the attachment


@pytest.mark.parametrize("rig_name", sorted(RIGS))
def test_a_lengthened_cable_carries_nothing_and_the_payload_settles_on_the_others(rig_name):
    """Cable 1 lengthened by half its length (so far that the payload's swing on the other two never
    reaches it: at 5 % or 20 % the swing does snap it taut again, as a real one would)."""
    rig, sc, q0 = setup(rig_name)
    fr = FakeRig.from_scenario(sc, np.random.default_rng(3), plant="mujoco")
    noise = fr.tension_daq.noise_std_n
    fr.set_faults(FaultSwitches(cable_slack_m=0.5 * rig.cable.length_m, robots=(0,)))
    forces, readings, speeds, centres = [], [], [], []
    for _ in range(int(30.0 / TICK_S)):
        fr.advance(TICK_S)
        forces.append(fr.tensions.tensions_n[0])
        readings.append(fr.tension_daq.readings_from(fr.tensions)[0].tension_n)
        speeds.append(float(np.linalg.norm(fr.state.object_velocity_mps)))
        centres.append(np.asarray(fr.state.object_m))
    forces, readings, speeds, centres = map(np.array, (forces, readings, speeds, centres))
    first_slack = int(np.argmax(forces == 0.0))
    assert np.all(forces[first_slack:] == 0.0)  # exactly 0 N once slack
    assert first_slack * TICK_S < 0.5
    assert np.all(np.abs(readings[first_slack:]) <= 5.0 * noise)  # the load cell reads its noise about 0
    assert np.all(fr.tensions.tensions_n[1:] > 0.0)  # the other two carry the payload
    # where it settles: the payload hangs from the other two at the lowest point of their spheres; the
    # swing about the line through their ends is damped by nothing in the model but the cables' axial
    # damping, so the swing goes on: it passes through that rest point (its lowest), and does not grow
    ends = kin.forward_kinematics(q0, rig.bases_m, rig.links_m)
    rest = hanging_point(ends[1:], rig.cable.length_m).attachment_m - rig.object.attachment_offsets_m(3)[0]
    pass_err = float(np.linalg.norm(centres[-1000:] - rest, axis=1).min())
    first = centres[:300] - rest
    last = centres[-300:] - rest
    amp0, amp1 = float(np.linalg.norm(first, axis=1).max()), float(np.linalg.norm(last, axis=1).max())
    print(f"\n{rig_name}: cable 1 lengthened by {0.5 * rig.cable.length_m:.3f} m: 0 N from {first_slack * TICK_S:.2f} s, "
          f"its sensor within {np.abs(readings[first_slack:]).max():.2f} N of 0; the other two carry "
          f"{np.round(fr.tensions.tensions_n[1:], 2)} N; the payload swings about their rest point: "
          f"{amp0 * 1e3:.0f} mm in the first 3 s, {amp1 * 1e3:.0f} mm after 27 s (speed {speeds[-1] * 1e3:.0f} mm/s), "
          f"passing within {pass_err * 1e3:.1f} mm of it in the last 10 s: undamped but for the cables")
    assert pass_err < 0.01 * rig.cable.length_m
    assert amp1 <= 1.01 * amp0  # no energy from nowhere


@pytest.mark.parametrize("rig_name", sorted(RIGS))
def test_without_damping_the_swing_energy_does_not_grow(rig_name):
    """Cable damping set to 0 (after the start has settled): over 60 s the swing energy never rises by
    more than 1 %; with the default damping its decay is reported."""
    rig, _, q0 = setup(rig_name)
    out = {}
    for label, undamped in (("zero", True), ("default", False)):
        plant = MujocoPlant(rig, q0)
        if undamped:
            plant.model.tendon_solref_lim[:, 1] = 0.0  # the damping term of the cable limits
        swing_about_attachment(plant, 0.05)
        e0 = plant.swing_energy_j()
        es = np.array([plant.swing_energy_j() for _ in hold(plant, q0, 60.0)])
        out[label] = (e0, es)
    e0, es = out["zero"]
    assert e0 > 0.0
    assert es.max() <= 1.01 * e0, es.max() / e0
    d0, ds = out["default"]
    rate = -math.log(ds[-100:].mean() / d0) / 60.0
    print(f"\n{rig_name}: swing energy over 60 s without damping: max {es.max() / e0:.4f}, end {es[-1] / e0:.4f} "
          f"of the start; with the default damping ({rig.cable.damping_ns_per_m} N s/m) it decays at "
          f"{rate * 100:.3f} %/s (end {ds[-1] / d0:.4f})")
    assert ds[-1] < d0  # the default damping takes energy out


def test_the_servos_follow_the_card_model_and_its_speed_limit():
    """In the linear range a joint follows the critically damped servo q̈ = ω²(q* − q) − 2ζω q̇ exactly;
    a far target is approached at the speed limit, never faster."""
    rig, _, q0 = setup("paper_sim")
    w = 4.0
    plant = MujocoPlant(rig, q0, natural_frequency_radps=w)
    step = 0.01
    tgt = q0.copy()
    tgt[0, 0] += step
    qs = np.array([s.joints_rad[0][0] for s in
                   (plant.advance_servos(tgt, np.ones_like(q0), TICK_S) for _ in range(150))])
    t = np.arange(1, 151) * TICK_S
    closed = q0[0, 0] + step * (1.0 - (1.0 + w * t) * np.exp(-w * t))
    assert np.abs(qs - closed).max() <= 0.02 * step
    plant = MujocoPlant(rig, q0, natural_frequency_radps=w)
    tgt = q0.copy()
    tgt[0, 0] += 1.0
    vlim = 0.3
    vs = np.array([s.joint_velocities_radps[0][0] for s in
                   (plant.advance_servos(tgt, np.full_like(q0, vlim), TICK_S) for _ in range(600))])
    assert vs.max() <= vlim * 1.01
    assert vs.max() >= vlim * 0.95  # it does reach the limit on the way
    assert abs(plant.joints_rad[0][0] - tgt[0, 0]) < 1e-3


def test_bad_plant_parameters_are_refused_naming_the_field():
    rig, _, q0 = setup("lab_rig")
    with pytest.raises(ValueError, match="timestep_s"):
        model_xml(rig, natural_frequency_radps=4.0, damping_ratio=1.0, max_accel_radps2=1.0, timestep_s=2e-3)
    with pytest.raises(ValueError, match="cable_stiffness_n_per_m"):
        MujocoPlant(rig, q0, cable_stiffness_n_per_m=0.0)
    with pytest.raises(ValueError, match="cable.stiffness_n_per_m: .* too fast"):
        MujocoPlant(rig, q0, cable_stiffness_n_per_m=1e6)
    with pytest.raises(ValueError, match="cable.damping_ns_per_m: .* too much damping"):
        MujocoPlant(rig, q0, cable_damping_ns_per_m=1500.0)  # diverged on the lab rig (measured)
    with pytest.raises(ValueError, match="initial_joints_rad"):
        MujocoPlant(rig, q0 + np.array([0.0, 0.0, 10.0]))
    with pytest.raises(ValueError, match="extension_m"):
        MujocoPlant(rig, q0).set_cable_extensions([-0.1, 0.0, 0.0])


def test_contacts_name_every_part_inside_an_obstacle_and_only_those():
    """The plant reports contacts instead of simulating them: an obstacle in the payload's side, one across
    cable 2 and one around robot end 3 are each named with its depth, a far one is not; the payload is not
    pushed."""
    from mcss_core.geometry import ObstacleSet, Sphere

    rig, _, q0 = setup("paper_sim")
    plant = MujocoPlant(rig, q0)
    s = hold(plant, q0, 0.1)[-1]
    centre, att, ends = np.asarray(s.object_m), np.asarray(s.attachment_m), np.asarray(s.ends_m)
    mid2 = 0.5 * (att + ends[1])
    shapes = [Sphere(tuple(centre + np.array([0.2, 0.0, 0.0])), 0.1),  # 5 cm into the payload's side
              Sphere(tuple(mid2), 0.05), Sphere(tuple(ends[2]), 0.02), Sphere((50.0, 50.0, 50.0), 1.0)]
    found = plant.contacts(ObstacleSet.from_shapes(shapes), ["side", "across", "at_end", "far"])
    parts = {(c["part"], c["obstacle"]) for c in found}
    # the sphere at end 3 holds the end and the cable's first centimetres too
    assert parts == {("payload", "side"), ("cable_2", "across"), ("end_3", "at_end"), ("cable_3", "at_end")}, found
    depth = {c["part"]: c["depth_m"] for c in found}
    assert depth["payload"] == pytest.approx(0.05, abs=2e-3)  # cylinder r 0.15: 0.2 - 0.1 leaves 0.05 inside
    assert depth["cable_2"] == pytest.approx(0.05 + rig.cable.radius_m, abs=1e-3)
    after = hold(plant, q0, 0.5)[-1]
    np.testing.assert_allclose(after.object_m, centre, atol=1e-4)  # no contact force moved it
