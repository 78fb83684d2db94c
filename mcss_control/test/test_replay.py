"""`mcss replay` (issue 16, point 5): a known motion, a straight line on a quintic (minimum-jerk) time law,
written as a plan result the way `mcss plan` writes it and replayed through the MuJoCo plant by the
command line: with the ends exact, the lag and tilt are the closed forms of spec §15.2; through the
servos the lag is the command path's and the servo's; bad input is one line and exit 2. No ROS."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from mcss_control import replay as rp
from mcss_control.cli.app import main
from mcss_control.robots_result import robots_document
from mcss_core import kinematics as kin
from mcss_core import statics
from mcss_core.config import load_rig, load_scenario
from mcss_drivers.fake.faults import FakeRigOptions
from mcss_drivers.fake.rig import initial_joints_for
from mcss_planning.results import SCHEMA, json_safe

# The line: the paper_sim formation resting at (0, 0, 1) translated rigidly along x, 5.5 m (nearly all
# the arms' reach there) in 24 s. Peak acceleration (10/√3) D/T² = 0.055 m/s²: θ = 0.32°, d·sin θ = 0.84 mm.
# Why so slow: the quintic's jerk steps from 0 to 60 D/T³ at the start, which starts a free swing of
# amplitude j/(g ω) (ω the §15.2 pendulum's) that nothing damps; relative to the peak tilt it is
# 10.4/(ω T), 6.8 % at 24 s (16 % at 10 s). The settled plant also swings by ~0.03° from its start.
CENTRE_M = (0.0, 0.0, 1.0)
DIRECTION = np.array([1.0, 0.0, 0.0])
DISTANCE_M, DURATION_S, SAMPLE_S = 5.5, 24.0, 0.1
PEAK_S2 = 10.0 / math.sqrt(3.0)  # max of s''(τ) = 60τ − 180τ² + 120τ³, at τ = 1/2 − 1/(2√3)


def quintic(t, T):
    """s, s', s'' of the minimum-jerk law on [0, T] (s from 0 to 1), in 1/s^k."""
    tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    return (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5, (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / T,
            (60 * tau - 180 * tau ** 2 + 120 * tau ** 3) / T ** 2)


def line_plan_document(rig_name="paper_sim", scenario_name="scenario1", distance_m=DISTANCE_M,
                       duration_s=DURATION_S):
    """A plan result (mcss.plan_result/1) of the line: the top-level keys of `mcss plan`, and its robots
    part made by `mcss plan`'s own :func:`robots_document` (ends: the resting formation translated; joints
    by IK with branch continuity; tensions from equilibrium with the payload's acceleration)."""
    rig = load_rig(rig_name)
    scenario = load_scenario(scenario_name)
    assert scenario.rig.name == rig.name
    q_mid = initial_joints_for(rig, CENTRE_M)
    ends_mid = kin.forward_kinematics_rig(rig, q_mid)
    t = np.round(np.arange(0.0, duration_s - 1e-9, SAMPLE_S), 9)
    t = np.append(t, duration_s)  # the time law's end: the last sample, as mcss plan's
    s, _, s2 = quintic(t, duration_s)
    shift = (distance_m * s - 0.5 * distance_m)[:, None] * DIRECTION
    H = np.asarray(CENTRE_M) + shift
    acc = distance_m * s2[:, None] * DIRECTION
    ends = ends_mid[None] + shift[:, None, :]
    choice = kin.joint_trajectory(ends, *kin.rig_arrays(rig)[:2], rig.joint_limits_rad)
    assert np.all(choice.ok), "the line leaves the arms' reach"
    offs = np.asarray(rig.attachment_offsets_m)
    tens = statics.tensions_rig(rig, ends, H, acc)
    res = SimpleNamespace(  # the fields of a CoordinationResult that robots_document reads
        algorithm="line", t_s=t, ends_m=ends, attachments_m=H + offs[0], object_positions_m=H,
        joints_rad=np.asarray(choice.joints_rad), tensions_n=np.asarray(tens.tensions_n),
        feasible=np.ones(len(t), bool), reason=("ok",) * len(t), cable_length_error_max_m=0.0,
        fk_error_max_m=0.0, min_robot_separation_m=1.0, total_length_m=rig.n_robots * distance_m,
        fitness=0.0, average_curvature_radius_m=math.inf, runtime_s=0.0, nominal_start_rotation_rad=0.0)
    doc = {"schema": SCHEMA, "scenario": scenario.name, "rig": rig.name, "algorithm": "line",
           "algorithm_label": "LINE", "seed": 0, "success": True, "error": None, "runtime_s": 0.0,
           "fitness": distance_m, "path_length_m": distance_m, "collisions": 0, "min_clearance_m": 1.0,
           "convergence": [], "object": {"t_s": t.tolist(), "position_m": np.round(H, 6).tolist()},
           "parameters": {}}
    doc.update(robots_document(scenario, res))
    return json_safe(doc)


@pytest.fixture(scope="module")
def line_result(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "line.json"
    path.write_text(json.dumps(line_plan_document(), indent=1, allow_nan=False) + "\n")
    return path


def mcss(capsys, *argv):
    rc = main(["replay", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


def replay_json(capsys, *argv):
    rc, out, err = mcss(capsys, *argv, "--json")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1  # one JSON line
    return json.loads(lines[0])


def pendulum_omega(rig):
    """ω² = m g d / I_A about a horizontal axis through the attachment (spec §15.2)."""
    obj = rig.object
    d = float(np.linalg.norm(np.asarray(rig.attachment_offsets_m)[0]))
    i_a = obj.inertia_kgm2[0] + obj.mass_kg * d * d
    return math.sqrt(obj.mass_kg * rig.gravity_mps2 * d / i_a), d


def test_ideal_ends_lag_and_tilt_are_the_closed_forms(line_result, capsys):
    """The ends exactly on the line: the payload tilts by θ = atan(a/g) at the peak acceleration and its
    centre lags by d·sin θ (spec §15.2), within 10 %; with the free swing the quintic's jerk step starts
    added (amplitude j/(g ω)), within 5 %. The attachment follows the plan (its static sag aside), the
    tensions are the planned ones, no cable goes slack."""
    rig = load_rig("paper_sim")
    f = replay_json(capsys, line_result, "--ideal-ends")
    g = rig.gravity_mps2
    omega, d = pendulum_omega(rig)
    assert d == pytest.approx(0.15)
    a_max = PEAK_S2 * DISTANCE_M / DURATION_S ** 2
    theta = math.atan(a_max / g)
    free = 60.0 * DISTANCE_M / DURATION_S ** 3 / (g * omega)  # rad: the swing the start's jerk step starts
    tilt, lag = math.radians(f["tilt_max_deg"]), f["lag_max_mm"] * 1e-3
    print(f"\nideal ends: tilt {f['tilt_max_deg']:.4f}° vs atan(a/g) {math.degrees(theta):.4f}° "
          f"(+ free swing {math.degrees(theta + free):.4f}°); lag {lag * 1e3:.4f} mm vs d sin θ "
          f"{d * math.sin(theta) * 1e3:.4f} mm ({d * math.sin(theta + free) * 1e3:.4f} mm); {f}")
    assert f["mode"] == "ideal-ends" and f["n_samples"] == 241
    assert abs(tilt - theta) <= 0.10 * theta
    assert abs(lag - d * math.sin(theta)) <= 0.10 * d * math.sin(theta)
    assert abs(tilt - (theta + free)) <= 0.05 * (theta + free)
    assert abs(lag - d * math.sin(theta + free)) <= 0.05 * d * math.sin(theta + free)
    # the rest of the figures: the plan followed but for the payload's own swing
    assert f["fitting_degree_pct"]["x"] > 99.999
    assert f["fitting_degree_pct"]["y"] is None and f["fitting_degree_pct"]["z"] is None  # no motion there
    assert f["centre_error_max_mm"] < 2.0 and f["centre_error_rms_mm"] < f["centre_error_max_mm"]
    assert f["attachment_error_max_mm"] < f["start_offset_mm"] + 0.05  # the cables' static sag, then on the plan
    assert f["end_error_max_mm"] < 0.05  # the spline through the 0.1 s samples (rounded to µrad)
    assert f["tension_error_max_pct"] < 1.0 and f["tension_error_median_pct"] < 0.2
    assert f["slack_s"] == 0.0 and f["below_tmin_s"] == 0.0
    assert 0.0 < f["residual_swing_mm"] < 0.5
    assert f["commands_sent"] == 0 and f["command_path"] is None


def test_with_straight_lines_the_lag_is_the_command_path_plus_the_servo(line_result, capsys, tmp_path):
    """The earlier command law (--command-law linear): the commanded targets trail the plan by one
    setpoint period (the coordinator's interpolation toward each new setpoint) and a critically damped
    servo trails a ramp by 2ζ/ω_n, so at the peak speed v the centre lags by about v (Δt + 2ζ/ω_n);
    within 10 %. Every command is accepted, at the drivers' 0.5 rad/s; the text report and the plot come
    out."""
    plot = tmp_path / "out" / "replay.png"
    f = replay_json(capsys, line_result, "--plot", plot, "--command-law", "linear")
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    path = rp.CommandPath()
    card = FakeRigOptions()
    v_max = 1.875 * DISTANCE_M / DURATION_S  # s'(1/2) = 15/8 per T
    expected = v_max * (path.setpoint_period_s + 2.0 * card.servo_damping_ratio / card.servo_natural_frequency_radps)
    print(f"\nservo: lag {f['lag_max_mm']:.1f} mm vs v (Δt + 2ζ/ω) {expected * 1e3:.1f} mm; {f}")
    assert f["mode"] == "servo"
    assert abs(f["lag_max_mm"] * 1e-3 - expected) <= 0.10 * expected
    assert f["commands_sent"] > 0 and f["commands_refused"] == 0
    assert f["plan_joint_speed_max_radps"] < path.max_joint_speed_radps  # the cap never binds on this line
    assert 95.0 < f["fitting_degree_pct"]["x"] < 99.99
    assert f["tilt_max_deg"] > 0.0 and f["residual_swing_mm"] > 0.0
    assert f["tension_error_max_pct"] is not None and f["slack_s"] == 0.0
    for key, value in f.items():
        if isinstance(value, float):
            assert math.isfinite(value), key
    lines = rp.ReplayFigures(**f).describe()  # the text report of the same figures
    assert lines[0].startswith("mcss replay: scenario1 on paper_sim, servo")
    assert any("fitting degree R²" in ln for ln in lines) and any("residual swing" in ln for ln in lines)
    assert "straight lines" in f["command_path"]


@pytest.mark.parametrize("scale", [1.0, 0.9, 1.1])
def test_the_spline_with_the_servo_feedforward_follows_the_plan(line_result, capsys, scale):
    """The default command law (issue 17, points 3 and 4): a C2 spline through the setpoints, commanded
    with the servo's feed-forward q + (2ζ/ω_n) q̇ + q̈/ω_n². With the rig's servo model exact the ends
    follow the plan to a fraction of a millimetre and the centre lags only by the payload's own tilt
    (d sin θ, 0.84 mm at this line's peak: the line has no attachment lead); with the plant's servo 10 %
    off the model the ends trail by the uncompensated part of the ramp lag, |1 − 1/s| 2ζ/ω_n v (about
    26 mm at v = 0.43 m/s) — measured, and bounded here at 40 % above that."""
    f = replay_json(capsys, line_result, "--plant-servo-scale", scale)
    v_max = 1.875 * DISTANCE_M / DURATION_S
    rig = load_rig("paper_sim")
    ramp_lag = 2.0 * rig.servo_damping_ratio / rig.servo_natural_frequency_radps * v_max
    print(f"\nspline, plant servo x{scale}: lag {f['lag_max_mm']:.2f} mm, ends {f['end_error_max_mm']:.2f} mm, "
          f"centre {f['centre_error_max_mm']:.2f} mm (ramp lag without feed-forward {ramp_lag * 1e3:.1f} mm); {f}")
    assert f["commands_refused"] == 0 and "feed-forward" in f["command_path"]
    if scale == 1.0:
        assert f["end_error_max_mm"] < 0.5
        assert f["lag_max_mm"] < 1.5 and f["centre_error_max_mm"] < 2.0
        assert f["fitting_degree_pct"]["x"] > 99.999
    else:
        uncompensated = abs(1.0 - 1.0 / scale) * ramp_lag
        assert 0.3 * uncompensated * 1e3 < f["end_error_max_mm"] < 1.4 * uncompensated * 1e3
    assert f["tension_step_min_n"] > 0.0 and f["slack_s"] == 0.0


def test_the_replay_sends_the_graphs_commands():
    """The servo mode's setpoints are the plan's joints every dt_s with the last held (the preview's
    resampling), and the settings are the graph's defaults."""
    path = rp.CommandPath()
    assert (path.setpoint_period_s, path.command_rate_hz, path.max_joint_speed_radps, path.device_tick_s) == \
        (0.1, 50.0, 0.5, 0.01)
    motion = rp.plan_motion_from_document(line_plan_document(duration_s=2.05), "line")
    from mcss_control.coordination.preview import resample_at_period

    t, q = resample_at_period(motion.t_s, motion.joints_rad, 0.1)
    assert t[-1] == pytest.approx(2.1) and np.array_equal(q[-1], motion.joints_rad[-1])
    np.testing.assert_allclose(q[:-1], motion.joints_rad[:len(t) - 1])
    with pytest.raises(ValueError, match="device_tick_s"):
        rp.CommandPath(device_tick_s=0.0105)


def _one_error_line(rc, err, needle):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("mcss replay: error: "), err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in err


def test_bad_input_is_one_line_naming_the_problem(tmp_path, capsys, line_result):
    doc = json.loads(line_result.read_text())
    cases = []
    cases.append(([tmp_path / "missing.json"], "missing.json: no such file"))
    (tmp_path / "text.json").write_text("not json {")
    cases.append(([tmp_path / "text.json"], "not a plan result (not JSON"))
    (tmp_path / "scenario.json").write_text(json.dumps({"name": "x", "rig": "paper_sim"}))
    cases.append(([tmp_path / "scenario.json"], "not a plan result (no 'schema' key"))
    (tmp_path / "other.json").write_text(json.dumps({**doc, "schema": "mcss.bench/1"}))
    cases.append(([tmp_path / "other.json"], "not a plan result (schema 'mcss.bench/1'"))
    bare = {k: v for k, v in doc.items() if k not in ("robots", "tensions_n", "coordination")}
    (tmp_path / "no_robots.json").write_text(json.dumps(bare))
    cases.append(([tmp_path / "no_robots.json"], "no robots part"))
    short = json.loads(json.dumps(doc))
    short["robots"][1]["joints_rad"] = short["robots"][1]["joints_rad"][:-1]
    (tmp_path / "short.json").write_text(json.dumps(short))
    cases.append(([tmp_path / "short.json"], "robots[1].joints_rad: expected shape (241, 3)"))
    cases.append(([line_result, "--rig", "lab_rig"], "rig mismatch: the plan is for rig 'paper_sim'"))
    cases.append(([line_result, "--rig", "no_such_rig"], "--rig: "))
    unknown = {**doc, "rig": "my_rig"}
    (tmp_path / "unknown_rig.json").write_text(json.dumps(unknown))
    cases.append(([tmp_path / "unknown_rig.json"], "give the rig file with --rig"))
    moved = json.loads(json.dumps(doc))
    moved["robots"][2]["end_m"] = (np.asarray(moved["robots"][2]["end_m"]) + [0.0, 0.0, 0.01]).tolist()
    (tmp_path / "moved.json").write_text(json.dumps(moved))
    cases.append(([tmp_path / "moved.json"], "rig mismatch: on rig 'paper_sim' the plan's joints put robot 3's end"))
    lifted = json.loads(json.dumps(doc))
    lifted["object"]["position_m"] = (np.asarray(lifted["object"]["position_m"]) + [0.0, 0.0, 0.02]).tolist()
    (tmp_path / "lifted.json").write_text(json.dumps(lifted))
    cases.append(([tmp_path / "lifted.json"], "of the plan is 4.98"))  # not the rig's cables
    cases.append(([line_result, "--hold-s", "0"], "--hold-s: must be > 0"))
    for argv, needle in cases:
        rc, out, err = mcss(capsys, *argv)
        _one_error_line(rc, err, needle)
        assert out == ""


def test_a_step_no_arm_follows_is_refused():
    """A joint step beyond the coordinator's step guard (a wrap of the base joint through ±π, as the
    offline coordination of scenario 1 makes) is refused before anything runs."""
    motion = rp.plan_motion_from_document(line_plan_document(), "line.json")
    q = motion.joints_rad.copy()
    q[20:, 1, 1] += 0.5  # on steps of 0.03 rad at most
    bad = rp.PlanMotion(motion.t_s, motion.object_m, motion.ends_m, q, motion.tensions_n, motion.rig_name,
                        motion.scenario, motion.source)
    with pytest.raises(ValueError, match=r"line.json: robot 2 joint 2 steps 0\.[45]\d\d rad between t = 1.90 and "
                                         r"2.00 s, more than the coordinator's step guard \(0.350 rad"):
        rp.check_continuity(bad)
    rp.check_continuity(motion)


def test_a_process_error_has_no_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mcss_control.cli", "replay", str(tmp_path / "nope.json")],
                       capture_output=True, text=True, timeout=120)
    _one_error_line(p.returncode, p.stderr, "nope.json: no such file")


@pytest.fixture(scope="module")
def shaped_plans(tmp_path_factory):
    """`mcss plan --algorithm sdbo-idwa` on a shipped scenario of each rig: the motion law's plans."""
    out = {}
    for scenario in ("scenario1", "lab"):
        path = tmp_path_factory.mktemp("plans") / f"{scenario}.json"
        p = subprocess.run([sys.executable, "-m", "mcss_control.cli", "plan", scenario, "--algorithm", "sdbo-idwa",
                            "--seed", "1", "--output", str(path)], capture_output=True, text=True, timeout=900)
        assert p.returncode == 0, p.stderr
        out[scenario] = path
    return out


@pytest.mark.parametrize("scenario", ["scenario1", "lab"])
def test_a_shaped_plan_through_the_servos_meets_issue_17s_figures(shaped_plans, capsys, scenario):
    """Issue 17, point 5, on a shipped scenario of each rig (the ten generated per rig: `mcss bench
    motion`): through the servos with the graph's command law, the centre within 5 mm of the plan at every
    sample, R² ≥ 99.5 % on every axis the plan moves along, the residual swing ≤ 0.5°, the cable forces
    (averaged over each plan sample) within 5 % of the plan or 1 % of the weight, no slack at any physics
    step. The scenario1 plan is the one whose base joint went through its ±π stop before (robot 3, t ≈ 18 s)."""
    f = replay_json(capsys, shaped_plans[scenario])
    print(f"\n{scenario}: {f}")
    assert rp.ReplayFigures(**f).failed_criteria() == []
    assert f["commands_refused"] == 0 and f["motion_axes"]
    doc = json.loads(shaped_plans[scenario].read_text())
    q = np.stack([np.asarray(r["joints_rad"]) for r in doc["robots"]], axis=1)
    assert np.abs(np.diff(q[..., 0], axis=0)).max() < 0.1  # no base joint wraps through ±π
    lim = load_rig(doc["rig"]).joint_limits_rad
    assert np.all(q >= lim[None, ..., 0] + 0.02 - 1e-6) and np.all(q <= lim[None, ..., 1] - 0.02 + 1e-6)


def test_the_quasi_static_plan_of_the_same_path_swings(shaped_plans, tmp_path, capsys):
    """The same planner trajectory coordinated as the paper's quasi-static model (`--quasi-static`) and
    replayed the same way misses the figures by far: what the motion law is for."""
    path = tmp_path / "qs.json"
    p = subprocess.run([sys.executable, "-m", "mcss_control.cli", "plan", "lab", "--algorithm", "sdbo-idwa",
                        "--seed", "1", "--quasi-static", "--output", str(path)], capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr
    f = replay_json(capsys, path)
    shaped = replay_json(capsys, shaped_plans["lab"])
    print(f"\nlab quasi-static: centre {f['centre_error_max_mm']} mm, swing {f['residual_swing_deg']}°; shaped: "
          f"{shaped['centre_error_max_mm']} mm, {shaped['residual_swing_deg']}°")
    assert rp.ReplayFigures(**f).failed_criteria()
    assert f["centre_error_max_mm"] > 5.0 * shaped["centre_error_max_mm"]
