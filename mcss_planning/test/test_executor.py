"""Tests of the simulated-time executor (spec §6.5, §7) with IDWA, TRACK only and the DWA baseline."""
from __future__ import annotations

import numpy as np
import pytest

from mcss_core.collision import SystemGeometry
from mcss_core.config import DynamicObstacle, Scenario, Workspace, load_rig, load_scenario
from mcss_core.geometry import ObstacleSet, Sphere, body_distances
from mcss_core.timelaw import TrapezoidalProfile
from mcss_core.trajectory import time_parametrise

from mcss_planning.executor import (MODE_DWA, REASONS, execute_path, execute_with_dynamic_speeds,
                                    with_dynamic_speeds)
from mcss_planning.idwa import GlobalPath, IdwaParams
from mcss_planning.tracking import TrackerParams

RIG = load_rig("paper_sim")
BODY = SystemGeometry.from_rig(RIG).object_body
MARGIN = RIG.safety_margin_m
PARAMS = IdwaParams()
A_DT = PARAMS.a_max_mps2 * PARAMS.dt_s
WS = Workspace((-3.0, -3.0, 0.0), (3.0, 3.0, 6.0))
STRAIGHT = np.array([[0.0, -2.0, 2.0], [0.0, 2.0, 2.0]])
# Scenario 1 (§10.2): hand-made path through the static obstacles (from a 0.1 m voxel A* with 0.45 m
# inflation, shortcut), checked static-collision-free below.
SCENARIO1_PATH = np.array([[0.0, 2.0, 1.0], [0.2, -0.4, 1.2], [0.0, -2.0, 3.0]])  # static-free (>0.1 m), crosses C1


T_CROSS = 0.6 + (2.0 - 0.09) / 0.3      # TRACK (v_nom 0.3, a_max 0.5) reaches y = 0 at ≈ 6.97 s


def crossing_scenario(speed=0.15):
    """A sphere whose centre crosses the straight start→goal path exactly when TRACK gets there."""
    x0 = -speed * T_CROSS
    s = Sphere((x0, 0.0, 2.0), 0.25)
    dyn = DynamicObstacle("S", s, (x0, 0.0, 2.0), (2.5, 0.0, 2.0), speed)
    return Scenario("crossing", RIG, "paper_sim", WS, (0.0, -2.0, 2.0), (0.0, 2.0, 2.0), (), (dyn,), 0)


def undisturbed_track_min_clearance(scenario, path):
    """Clearance of Γ run at the TRACK time law to the end, ignoring the collision (how deep it would go)."""
    tr = time_parametrise(path, PARAMS.v_nom_mps, PARAMS.a_max_mps2, PARAMS.dt_s)
    d = np.inf
    for dyn in scenario.dynamic_obstacles:
        refs = dyn.position_at(tr.t_s)
        base = ObstacleSet.from_shapes([dyn.shape])
        c = np.array([body_distances(p, BODY, base.at_positions(r[None]))[0] for p, r in zip(tr.positions_m, refs)])
        d = min(d, float(c.min()) - MARGIN)
    return d


def parked_scenario(where=(0.0, 0.0, 2.0)):
    """A motionless 'dynamic' obstacle unknown to the global path (seen only by the tracker)."""
    s = Sphere(where, 0.3)
    return Scenario("parked", RIG, "paper_sim", WS, (0.0, -2.0, 2.0), (0.0, 2.0, 2.0), (),
                    (DynamicObstacle("P", s, where, where, 0.0),), 0)


def true_clearances(scenario, result):
    """Independent recomputation of the executed samples' Eq. 7 clearances with geometry."""
    pos, t = result.positions_m, result.t_s
    statics = ObstacleSet.from_shapes(scenario.static_obstacles)
    st = ((body_distances(pos, BODY, statics) - MARGIN).min(axis=1) if statics.n_obstacles
          else np.full(t.size, np.inf))
    dyn = np.full(t.size, np.inf)
    for d in scenario.dynamic_obstacles:
        c = np.array([body_distances(p, BODY, ObstacleSet.from_shapes([d.shape_at(float(ti))]))[0]
                      for p, ti in zip(pos, t)]) - MARGIN
        dyn = np.minimum(dyn, c)
    return st, dyn


def idwa_steps_velocity_jumps(result):
    v = result.velocities_mps
    modes = np.array(result.modes)
    idx = np.nonzero(modes != "TRACK")[0] + 1            # samples reached by an IDWA/DWA decision
    return np.abs(v[idx] - v[idx - 1])


# ---------------------------------------------------------------------------------------------------

def test_crossing_track_only_collides_idwa_avoids_and_reaches():
    sc = crossing_scenario()
    track = execute_path(sc, STRAIGHT, PARAMS, mode="track_only")
    assert track.reason == "collision" and not track.success
    assert track.min_dynamic_clearance_m < 0.0                           # the scenario is meaningful:
    assert undisturbed_track_min_clearance(sc, STRAIGHT) < -0.4          # Γ goes right through the sphere
    assert set(track.modes) == {"TRACK"}
    res = execute_path(sc, STRAIGHT, PARAMS, np.random.default_rng(3))
    assert res.success and res.reason == "reached"
    assert res.min_dynamic_clearance_m >= 0.0 and not res.collided
    assert res.n_avoid_cycles >= 1 and "AVOID" in res.modes
    assert np.linalg.norm(res.positions_m[-1] - sc.goal_m) <= PARAMS.goal_tolerance_m
    assert res.t_s[-1] <= res.t_max_s
    # executed velocities: V_d per axis everywhere (straight path: TRACK too), v_max in IDWA steps
    assert np.all(np.abs(np.diff(res.velocities_mps, axis=0)) <= A_DT + 1e-9)
    assert np.all(np.linalg.norm(res.velocities_mps, axis=1) <= PARAMS.v_max_mps + 1e-9)
    assert np.allclose(np.diff(res.t_s), PARAMS.dt_s)
    # the recorded clearances are the true ones
    st, dyn = true_clearances(sc, res)
    assert np.allclose(res.dynamic_clearance_m, dyn, atol=1e-9)
    assert np.all(np.isinf(res.static_clearance_m)) and np.all(np.isinf(st))


@pytest.mark.parametrize("seed", [0, 1])
def test_fast_crossing_needs_a_longer_lookahead(seed):
    # 0.36 m/s: with the spec's 2E look-ahead a collision is noticed only ~0.6 s ahead (about 1 seed in 5
    # then fails, see the report); 3E (option prediction_cycles) avoids it.
    sc = crossing_scenario(0.36)
    assert execute_path(sc, STRAIGHT, PARAMS, mode="track_only").reason == "collision"
    res = execute_path(sc, STRAIGHT, PARAMS.replace(prediction_cycles=3), np.random.default_rng(seed))
    assert res.success and res.min_dynamic_clearance_m >= 0.0


def test_scenario1_reaches_goal_without_collisions():
    sc = load_scenario("scenario1")
    path = GlobalPath(SCENARIO1_PATH)
    dense = path.point_at(np.linspace(0.0, path.length_m, 4000))
    statics = ObstacleSet.from_shapes(sc.static_obstacles)
    assert (body_distances(dense, BODY, statics) - MARGIN).min() > 0.1       # static-collision-free Γ
    assert np.allclose(path.start_m, sc.start_m) and np.allclose(path.end_m, sc.goal_m)
    track = execute_path(sc, SCENARIO1_PATH, PARAMS, mode="track_only")
    assert track.reason == "collision" and track.min_dynamic_clearance_m < 0.0   # S1/C1 do cross Γ
    res = execute_path(sc, SCENARIO1_PATH, PARAMS, np.random.default_rng(1000))
    assert res.success, res.reason
    assert res.min_static_clearance_m >= 0.0 and res.min_dynamic_clearance_m >= 0.0
    st, dyn = true_clearances(sc, res)
    assert np.allclose(res.static_clearance_m, st, atol=1e-9)
    assert np.allclose(res.dynamic_clearance_m, dyn, atol=1e-9)
    assert st.min() >= 0.0 and dyn.min() >= 0.0
    assert res.n_avoid_cycles >= 1
    assert np.all(idwa_steps_velocity_jumps(res) <= A_DT + 1e-9)
    assert len(res.steps) == res.trajectory.n_samples - 1
    avoid = [s for s in res.steps if s.mode == "AVOID"]
    assert all(s.local_target_m is not None and s.n_admissible >= 0 for s in avoid)


def test_deterministic_for_a_seed():
    sc = load_scenario("scenario1")
    a = execute_path(sc, SCENARIO1_PATH, PARAMS, np.random.default_rng(5))
    b = execute_path(sc, SCENARIO1_PATH, PARAMS, np.random.default_rng(5))
    assert np.array_equal(a.positions_m, b.positions_m) and a.modes == b.modes
    assert np.array_equal(a.velocities_mps, b.velocities_mps)
    c = execute_path(sc, SCENARIO1_PATH, PARAMS, np.random.default_rng(6))
    assert not (c.positions_m.shape == a.positions_m.shape and np.array_equal(c.positions_m, a.positions_m))


def test_unknown_parked_obstacle_detour_and_record_decisions():
    sc = parked_scenario()
    assert execute_path(sc, STRAIGHT, PARAMS, mode="track_only").reason == "collision"
    res = execute_path(sc, STRAIGHT, PARAMS, np.random.default_rng(0), record_decisions=True)
    assert res.success and res.min_dynamic_clearance_m >= 0.0
    assert np.max(np.abs(res.positions_m[:, 0])) > 0.3 or np.max(np.abs(res.positions_m[:, 2] - 2.0)) > 0.3
    decided = [s for s in res.steps if s.mode != "TRACK"]
    assert decided and all(s.decision is not None for s in decided)
    for s in decided:
        d = s.decision
        assert np.array_equal(d.velocity_mps, s.velocity_mps)
        if d.feasible:
            assert d.selected_index == int(np.argmax(d.total_score))
    assert all(s.decision is None for s in res.steps if s.mode == "TRACK")


def test_goal_occupied_ends_stuck_with_escapes():
    sc = parked_scenario(where=(0.0, 2.3, 2.0))                             # sits on the goal
    res = execute_path(sc, STRAIGHT, PARAMS.replace(stuck_fail_cycles=12), np.random.default_rng(0))
    assert res.reason == "stuck" and not res.success
    assert res.n_escapes >= 1
    assert any(s.target_source in ("escape", "backoff") for s in res.steps)
    assert res.min_dynamic_clearance_m >= 0.0


def test_timeout():
    res = execute_path(crossing_scenario(), STRAIGHT, PARAMS.replace(time_limit_factor=0.5),
                       np.random.default_rng(0))
    assert res.reason == "timeout" and not res.success
    assert res.t_s[-1] > res.t_max_s == pytest.approx(0.5 * 4.0 / 0.3)


def test_dwa_baseline_runs():
    sc = crossing_scenario()
    res = execute_path(sc, STRAIGHT, PARAMS, np.random.default_rng(2), mode="dwa")
    assert res.reason in REASONS and res.executor_mode == "dwa"
    assert set(res.modes) == {MODE_DWA}
    assert np.all(np.abs(np.diff(res.velocities_mps, axis=0)) <= A_DT + 1e-9)
    assert np.all(np.linalg.norm(res.velocities_mps, axis=1) <= PARAMS.v_max_mps + 1e-9)
    assert res.success                                                     # this crossing is easy for DWA
    st, dyn = true_clearances(sc, res)
    assert np.allclose(res.dynamic_clearance_m, dyn, atol=1e-9)


def test_paper_collision_mode_runs():
    res = execute_path(crossing_scenario(), STRAIGHT, PARAMS, np.random.default_rng(3), collision_mode="paper")
    assert res.reason in ("reached", "collision", "stuck", "timeout")
    assert res.success and res.min_dynamic_clearance_m >= 0.0              # in the paper (bounding-sphere) model


def test_dynamic_speed_helpers():
    sc = load_scenario("scenario1")
    fast = with_dynamic_speeds(sc, speed_mps=0.5)
    assert all(d.speed_mps == 0.5 for d in fast.dynamic_obstacles)
    assert all(d.speed_mps == 0.1 for d in sc.dynamic_obstacles)           # input untouched
    double = with_dynamic_speeds(sc, scale=2.0)
    assert [d.speed_mps for d in double.dynamic_obstacles] == pytest.approx([0.2, 0.2])
    assert np.allclose(double.dynamic_obstacles[0].position_at(3.0), sc.dynamic_obstacles[0].position_at(6.0))
    with pytest.raises(ValueError, match="exactly one"):
        with_dynamic_speeds(sc)
    with pytest.raises(ValueError, match="scale"):
        with_dynamic_speeds(sc, scale=-1.0)
    res = execute_with_dynamic_speeds(sc, SCENARIO1_PATH, PARAMS, np.random.default_rng(1), speed_mps=0.0,
                                      mode="track_only")
    assert res.reason in REASONS


def test_track_law():
    L = 4.0
    law = TrapezoidalProfile.from_state(0.0, 0.0, L, 0.3, 0.5)
    prof = TrapezoidalProfile(L, 0.3, 0.5)
    tau = np.linspace(0.0, prof.duration_s + 1.0, 400)
    assert np.allclose(law.arc_length_at(tau), prof.arc_length_at(tau))    # §4.3 trapezoid from rest
    assert law.duration_s == pytest.approx(prof.duration_s)
    for s0, v0 in ((1.0, 0.45), (1.0, 0.1), (3.7, 0.3), (3.95, 0.3)):
        law = TrapezoidalProfile.from_state(s0, v0, L, 0.3, 0.5)
        h = 1e-3
        t = np.arange(0.0, law.duration_s + 0.5, h)
        s = law.arc_length_at(t)
        v = np.diff(s) / h
        assert s[0] == pytest.approx(s0) and s[-1] == pytest.approx(L)
        assert v[0] == pytest.approx(v0, abs=1e-3)                          # speed continuous at the switch
        assert np.all(v >= -1e-9) and np.all(v <= max(v0, 0.3) + 1e-6)
        acc = np.abs(np.diff(v)) / h
        bound = 0.5 if not law.over_decelerates else v0 ** 2 / (2 * (L - s0))
        assert np.max(acc[np.isfinite(acc)]) <= bound * (1 + 1e-3) + 1e-6
    assert TrapezoidalProfile.from_state(3.95, 0.3, L, 0.3, 0.5).over_decelerates  # stop needs 0.09 m > 0.05 m left
    assert not TrapezoidalProfile.from_state(3.9, 0.3, L, 0.3, 0.5).over_decelerates


def test_bad_inputs():
    sc = crossing_scenario()
    with pytest.raises(ValueError, match="mode"):
        execute_path(sc, STRAIGHT, PARAMS, np.random.default_rng(0), mode="fly")
    with pytest.raises(ValueError, match="goal"):
        execute_path(sc, np.array([[0.0, -2.0, 2.0], [0.0, 1.0, 2.0]]), PARAMS, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        execute_path(sc, STRAIGHT, PARAMS)
    with pytest.raises(ValueError, match="global_path_points"):
        execute_path(sc, np.zeros((1, 3)), PARAMS, np.random.default_rng(0))
    res = execute_path(sc, STRAIGHT, PARAMS, np.random.default_rng(0), tracker_params=TrackerParams(noise_std_m=0.0))
    assert res.reason in REASONS


@pytest.mark.parametrize("scale", [1.0, 0.5, 0.157])
def test_a_path_stamped_slower_runs_at_its_stamps(scale):
    """The local planner's contract with the mission (schedule_scale, IdwaParams.slowed): a path stamped
    with the time law divided by s runs at s of the speeds and s² of a_max, and its TRACK run takes the
    stamped time; a path stamped with the law itself runs at full speed."""
    from mcss_planning.executor import schedule_scale

    traj = time_parametrise(STRAIGHT, PARAMS.v_nom_mps, PARAMS.a_max_mps2, PARAMS.dt_s)
    stamped = float(traj.t_s[-1]) / scale
    s = schedule_scale(GlobalPath(traj.positions_m).length_m, stamped, PARAMS)
    assert s == pytest.approx(scale, rel=1e-9)
    slow = PARAMS.slowed(s)
    assert (slow.v_nom_mps, slow.v_max_mps, slow.a_max_mps2) == pytest.approx(
        (PARAMS.v_nom_mps * scale, PARAMS.v_max_mps * scale, PARAMS.a_max_mps2 * scale ** 2))
    law = TrapezoidalProfile(GlobalPath(traj.positions_m).length_m, slow.v_nom_mps, slow.a_max_mps2)
    assert float(law.duration_s) == pytest.approx(stamped, rel=1e-9)
    assert schedule_scale(1.0, 0.5 * float(TrapezoidalProfile(1.0, 0.3, 0.5).duration_s), PARAMS) == 1.0  # never faster
    with pytest.raises(ValueError, match="scale"):
        PARAMS.slowed(0.0)
