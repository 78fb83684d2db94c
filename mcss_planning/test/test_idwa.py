"""Tests of IDWA (spec §6: Eqs. 16–19), the obstacle tracker (§3.4) and the DWA baseline."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mcss_core.collision import SystemGeometry
from mcss_core.config import DynamicObstacle, Workspace, load_rig
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Sphere, body_distances

from mcss_planning.dwa import DwaParams, dwa_decide
from mcss_planning.idwa import (GlobalPath, IdwaParams, IdwaPlanner, LocalWorld, fibonacci_sphere,
                                proximity_speed_limit, rollout, select_local_target, velocity_window,
                                escape_target)
from mcss_planning.tracking import ObstacleTracker, PredictedObstacles, TrackerParams

RIG = load_rig("paper_sim")
BODY = SystemGeometry.from_rig(RIG).object_body
MARGIN = RIG.safety_margin_m
WS = Workspace((-5.0, -5.0, 0.0), (5.0, 5.0, 8.0))
P0 = np.array([0.0, 0.0, 2.0])
PARAMS = IdwaParams()
PROPERTY = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                          HealthCheck.filter_too_much])


def make_world(statics=(), mode="exact", ws=WS):
    return LocalWorld(ObstacleSet.from_shapes(statics), ws, BODY, MARGIN, mode)


def predicted_of(shapes, velocities, t_ref=0.0):
    if not shapes:
        return PredictedObstacles.empty()
    return PredictedObstacles(tuple(f"D{i}" for i in range(len(shapes))), ObstacleSet.from_shapes(shapes),
                              np.full(len(shapes), t_ref), np.asarray(velocities, dtype=float).reshape(-1, 3))


def explicit_clearances(world, decision, predicted, n_steps):
    """Independent recomputation with geometry.body_distances: (static (N,J), dynamic (N,J), positions)."""
    steps = decision.t_s + PARAMS.dt_s * np.arange(1, n_steps + 1)
    rel = steps - decision.t_s
    pos = decision.position_m + rel[None, :, None] * decision.candidates_mps[:, None, :]
    if world.static.n_obstacles:
        stat = (body_distances(pos, BODY, world.static, world.collision_mode) - MARGIN).min(axis=-1)
    else:
        stat = np.full(pos.shape[:2], np.inf)
    if predicted.n_obstacles:
        obs = predicted.obstacles.at_positions(predicted.reference_points_at(steps)[None])
        dyn = (body_distances(pos, BODY, obs, world.collision_mode) - MARGIN).min(axis=-1)
    else:
        dyn = np.full(pos.shape[:2], np.inf)
    return stat, dyn, pos


# ---------------------------------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------------------------------

coord = st.floats(-1.6, 1.6)
size = st.floats(0.08, 0.5)


@st.composite
def shapes(draw, around=P0):
    kind = draw(st.sampled_from(["sphere", "cylinder", "cuboid"]))
    c = around + np.array([draw(coord), draw(coord), draw(coord)])
    if kind == "sphere":
        return Sphere(tuple(c), draw(size))
    if kind == "cylinder":
        h = draw(st.floats(0.2, 1.2))
        return Cylinder((c[0], c[1], c[2] - h / 2), draw(size), h)
    return Cuboid(tuple(c), (draw(size) * 2, draw(size) * 2, draw(size) * 2))


@st.composite
def layouts(draw):
    statics = draw(st.lists(shapes(), min_size=0, max_size=6))
    movers = draw(st.lists(shapes(), min_size=0, max_size=2))
    vel = [[draw(st.floats(-0.6, 0.6)) for _ in range(3)] for _ in movers]
    v_now = np.array([draw(st.floats(-0.35, 0.35)) for _ in range(3)])
    if np.linalg.norm(v_now) > PARAMS.v_max_mps:
        v_now *= PARAMS.v_max_mps / np.linalg.norm(v_now)
    target = P0 + np.array([draw(st.floats(-3, 3)) for _ in range(3)])
    mode = draw(st.sampled_from(["exact", "paper"]))
    return statics, movers, vel, v_now, target, mode


# ---------------------------------------------------------------------------------------------------
# parameters, window (Eq. 16)
# ---------------------------------------------------------------------------------------------------

def test_params_defaults_lab_and_validation():
    p = IdwaParams()
    assert (p.dt_s, p.cycle_s, p.horizon_s, p.v_max_mps, p.a_max_mps2, p.n_v) == (0.1, 0.5, 1.5, 0.5, 0.5, 7)
    assert (p.window_radius_m, p.n_rho, p.sensing_radius_m, p.d_cap_m) == (1.0, 64, 2.0, 1.0)
    assert (p.w_heading, p.w_velocity, p.w_static, p.w_dynamic, p.goal_tolerance_m) == (0.4, 0.2, 0.2, 0.2, 0.05)
    assert p.n_candidates == 343 and p.n_horizon == 15 and p.lookahead_m == pytest.approx(0.8)
    lab = IdwaParams.lab()
    assert (lab.v_max_mps, lab.a_max_mps2, lab.window_radius_m, lab.sensing_radius_m, lab.goal_tolerance_m,
            lab.v_nom_mps) == (0.15, 0.2, 0.25, 0.5, 0.005, 0.08)
    with pytest.raises(ValueError, match="window_radius_m"):
        IdwaParams(window_radius_m=0.2)                # E·v_max = 0.25 >= R_W (spec §6.1 constraint)
    with pytest.raises(ValueError, match="n_v"):
        IdwaParams(n_v=1)
    with pytest.raises(ValueError, match="horizon_s"):
        IdwaParams(horizon_s=0.55)
    with pytest.raises(ValueError, match="w_dynamic_closing"):
        IdwaParams(w_heading=0.1, w_dynamic=0.1)


@pytest.mark.parametrize("v_now", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.1), (0.5, 0.0, 0.0), (0.02, -0.49, 0.0)])
def test_window_grid_is_vs_cap_vd(v_now):
    v = np.asarray(v_now)
    win = velocity_window(v, dt_w_s=0.1, a_max_mps2=0.5, v_max_mps=0.5, n_v=7)
    cand = win.velocities_mps
    assert cand.shape == (343, 3)
    assert np.all(np.abs(cand - v) <= 0.05 + 1e-12)                       # V_d (1e-12: float residue)
    assert np.all(np.abs(cand) <= 0.5 + 1e-12)                            # V_s per axis
    norms = np.linalg.norm(cand, axis=1)
    assert np.all(norms[win.in_window] <= 0.5 + 1e-12)                    # V_s norm
    brake = cand[win.brake_index]
    assert win.in_window[win.brake_index]
    assert np.allclose(brake, np.clip(0.0, v - 0.05, v + 0.05))           # v = 0 when reachable, else max braking
    if np.all(np.abs(v) <= 0.05):
        assert np.any(np.all(cand[win.in_window] == 0.0, axis=1))         # v = 0 is a candidate


def test_proximity_speed_limit_and_window_norm():
    assert proximity_speed_limit(0.5, 0.0, 1.0) == pytest.approx(0.2)
    assert proximity_speed_limit(0.5, 0.5, 1.0) == pytest.approx(0.35)
    assert proximity_speed_limit(0.5, 3.0, 1.0) == pytest.approx(0.5)
    world = make_world([Sphere((0.45, 0.0, 2.0), 0.1)])                  # clearance ≈ 0.05 m
    planner = IdwaPlanner(world)
    d = planner.decide(P0, [0.0, 0.3, 0.0], 0.0, P0 + [0, 3, 0])
    assert d.d_min_m == pytest.approx(float(world.static_clearance(P0)))
    assert d.v_max_eff_mps < 0.25
    norms = np.linalg.norm(d.candidates_mps, axis=1)
    limit = max(d.v_max_eff_mps, 0.3 - 0.05)
    ok = d.in_window.copy()
    ok[d.window.brake_index] = False
    assert np.all(norms[ok] <= limit + 1e-12)
    assert np.linalg.norm(d.velocity_mps) <= limit + 1e-12


def test_window_respects_vmax_and_amax_in_closed_loop():
    world = make_world([Sphere((0.7, 1.5, 2.1), 0.3), Cuboid((-0.8, 3.0, 2.0), (0.4, 0.4, 0.4))])
    planner = IdwaPlanner(world)
    movers = predicted_of([Sphere((2.5, 2.5, 2.0), 0.25)], [[-0.3, 0.0, 0.0]])
    p, v = P0.copy(), np.zeros(3)
    target = P0 + np.array([0.0, 4.5, 0.0])
    vs = [v]
    for k in range(60):
        d = planner.decide(p, v, k * 0.1, target, movers)
        assert d.feasible
        v_new = d.velocity_mps
        assert np.all(np.abs(v_new - v) <= PARAMS.a_max_mps2 * PARAMS.dt_s + 1e-12)
        assert np.linalg.norm(v_new) <= PARAMS.v_max_mps + 1e-12 and np.all(np.abs(v_new) <= 0.5 + 1e-12)
        p, v = p + v_new * 0.1, v_new
        vs.append(v)
    speeds = np.linalg.norm(vs, axis=1)
    assert speeds.max() > 0.35                       # it really accelerates (not a vacuous check)
    assert p[1] > 1.8                                # and makes progress past the first obstacle


# ---------------------------------------------------------------------------------------------------
# rollout kernel and the Eq. 7 property
# ---------------------------------------------------------------------------------------------------

@PROPERTY
@given(layouts(), st.floats(0.0, 10.0))
def test_rollout_matches_geometry(layout, t):
    statics, movers, vel, v_now, target, mode = layout
    world = make_world(statics, mode)
    pred = predicted_of(movers, vel, t_ref=t - 0.3)
    d = IdwaPlanner(world).decide(P0, v_now, t, target, pred)
    stat, dyn, _ = explicit_clearances(world, d, pred, PARAMS.n_stop)
    ro = d.rollout
    for ours, ref in ((ro.static_clearance_m, stat), (ro.dynamic_clearance_m, dyn)):
        exact = ours <= PARAMS.d_cap_m
        assert np.allclose(ours[exact], ref[exact], atol=1e-9)
        assert np.all(ref[~exact] > PARAMS.d_cap_m - 1e-9)             # pruned/inf only beyond the cap


@PROPERTY
@given(layouts(), st.floats(0.0, 10.0))
def test_never_selects_candidate_violating_eq7(layout, t):
    statics, movers, vel, v_now, target, mode = layout
    world = make_world(statics, mode)
    pred = predicted_of(movers, vel, t_ref=t)
    assume(float(world.static_clearance(P0)) > 0.0)
    if pred.n_obstacles:
        assume(float(world.dynamic_clearance(P0[None], [t], pred)[0]) > 0.0)
    d = IdwaPlanner(world).decide(P0, v_now, t, target, pred)
    J = PARAMS.n_horizon
    stat, dyn, pos = explicit_clearances(world, d, pred, PARAMS.n_stop)
    static_ok = stat[:, :J].min(axis=1) > 0.0
    dynamic_ok = dyn[:, :J].min(axis=1) > 0.0
    in_ws = np.all(world.in_workspace(pos[:, :J]), axis=1)
    bad = (stat < 0) | (dyn < 0)
    speeds = np.linalg.norm(d.candidates_mps, axis=1)
    free = np.where(bad.any(axis=1), np.argmax(bad, axis=1) * PARAMS.dt_s * speeds, np.inf)
    stop_ok = speeds <= np.sqrt(2 * PARAMS.a_max_mps2 * free) + 1e-12
    admissible = d.in_window & static_ok & dynamic_ok & in_ws & stop_ok
    assert np.array_equal(d.admissible, admissible)
    assert d.feasible == bool(admissible.any())
    if d.feasible:
        i = d.selected_index
        assert admissible[i]
        assert stat[i, :J].min() > 0.0 and dyn[i, :J].min() > 0.0      # Eq. 7 holds at every p(t + jΔt)
        assert d.total_score[i] == np.max(d.total_score)
    assert d.in_window[d.selected_index]


def test_dynamic_clearance_is_time_indexed():
    # A sphere crossing the payload's straight-ahead route: frozen at t it is far, but predicted at t + jΔt
    # it meets the candidates that keep going straight.
    world = make_world()
    pred = predicted_of([Sphere((1.2, 0.7, 2.0), 0.2)], [[-0.6, 0.0, 0.0]])
    d = IdwaPlanner(world).decide(P0, [0.0, 0.3, 0.0], 0.0, P0 + [0, 3, 0], pred)
    straight = np.argmin(np.linalg.norm(d.candidates_mps - [0.0, 0.3, 0.0], axis=1))
    frozen = float(world.clearances(d.rollout.positions_m(P0, d.window)[straight][:PARAMS.n_horizon],
                                    pred.obstacles).min())
    assert frozen > 0.5
    assert not d.dynamic_ok[straight]
    assert d.feasible and d.dynamic_ok[d.selected_index]


def test_stopping_constraint_va():
    # Short horizon (0.2 s): a wall 0.2 m ahead is not hit within T_p at 0.45 m/s, but cannot be stopped for
    # (stopping distance 0.45²/(2·0.5) = 0.2 m).
    params = IdwaParams(horizon_s=0.2, proximity_scaling=False)        # isolate V_a from v_max,eff
    assert params.n_stop == 10 > params.n_horizon == 2
    wall = Cuboid((0.0, 0.15 + 0.05 + 0.2 + 0.5, 2.0), (3.0, 1.0, 3.0))    # face 0.2 m beyond the Eq. 7 margin
    world = make_world([wall])
    d = IdwaPlanner(world, params).decide(P0, [0.0, 0.45, 0.0], 0.0, P0 + [0, 3, 0])
    speeds = np.linalg.norm(d.candidates_mps, axis=1)
    fd = d.rollout.free_distance_m
    assert np.all(speeds[d.admissible] <= np.sqrt(2 * params.a_max_mps2 * fd[d.admissible]) + 1e-12)
    only_va = d.in_window & d.static_ok & d.dynamic_ok & ~d.stop_ok
    assert only_va.any()                                                  # V_a is what removes them
    # dist(v): distance to the last collision-free sample, checked against geometry
    stat, _, _ = explicit_clearances(world, d, PredictedObstacles.empty(), params.n_stop)
    bad = stat < 0
    ref = np.where(bad.any(axis=1), np.argmax(bad, axis=1) * params.dt_s * speeds, np.inf)
    assert np.allclose(np.where(np.isfinite(ref), ref, -1), np.where(np.isfinite(fd), fd, -1))
    assert np.linalg.norm(d.velocity_mps) < 0.45                          # it brakes


# ---------------------------------------------------------------------------------------------------
# critics (Eq. 17)
# ---------------------------------------------------------------------------------------------------

def test_critic_scores_recorded_and_argmax_selected():
    world = make_world([Sphere((0.5, 1.0, 2.0), 0.3), Cylinder((-0.7, 0.8, 1.2), 0.2, 1.0)])
    pred = predicted_of([Sphere((1.5, 1.5, 2.2), 0.25)], [[-0.2, -0.1, 0.0]])
    v0 = np.array([0.05, 0.25, 0.0])
    target = P0 + [0.2, 1.0, 0.3]
    d = IdwaPlanner(world).decide(P0, v0, 1.0, target, pred)
    assert [c.name for c in d.critics] == ["heading", "velocity", "static_clearance", "dynamic_clearance"]
    adm = d.admissible
    assert adm.sum() > 10
    v = d.candidates_mps
    # independent raw scores
    p_end = P0 + PARAMS.horizon_s * v
    to_t = target - p_end
    ang = np.arctan2(np.linalg.norm(np.cross(v, to_t), axis=1), np.einsum("ij,ij->i", v, to_t))
    zero = np.linalg.norm(v, axis=1) == 0
    ang[zero] = math.pi / 2
    assert np.allclose(d.critic("heading").raw, math.pi - ang, atol=1e-9)
    assert np.allclose(d.critic("velocity").raw, np.linalg.norm(v, axis=1))
    cos = (v @ v0) / np.maximum(np.linalg.norm(v, axis=1) * np.linalg.norm(v0), 1e-300)
    cos[zero] = 1.0
    assert np.allclose(d.critic("velocity").factor, cos)
    stat, dyn, _ = explicit_clearances(world, d, pred, PARAMS.n_horizon)
    assert np.allclose(d.critic("static_clearance").raw, np.minimum(1.0, stat.min(axis=1)), atol=1e-9)
    assert np.allclose(d.critic("dynamic_clearance").raw, np.minimum(1.0, dyn.min(axis=1)), atol=1e-9)
    total = np.zeros(v.shape[0])
    for c in d.critics:
        assert c.scaled[adm].sum() == pytest.approx(1.0)                # Υ: x / Σ_{V_r} x
        assert np.all(c.scaled[~adm] == 0.0)
        assert np.allclose(c.weighted, c.weight * c.factor * c.scaled)
        total += c.weighted
    assert np.allclose(d.total_score[adm], total[adm])
    assert np.all(np.isneginf(d.total_score[~adm]))
    assert d.selected_index == int(np.argmax(np.where(adm, total, -np.inf)))
    table = d.evaluation_table()
    assert set(table["critics"]) == {c.name for c in d.critics}
    assert table["selected_index"] == d.selected_index


def test_closing_boost_weights():
    world = make_world()
    planner = IdwaPlanner(world)
    closing = predicted_of([Sphere((0.0, 1.5, 2.0), 0.25)], [[0.0, -0.3, 0.0]])
    leaving = predicted_of([Sphere((0.0, 1.5, 2.0), 0.25)], [[0.0, 0.6, 0.0]])
    d1 = planner.decide(P0, [0.0, 0.2, 0.0], 0.0, P0 + [0, 3, 0], closing)
    d2 = planner.decide(P0, [0.0, 0.2, 0.0], 0.0, P0 + [0, 3, 0], leaving)
    assert d1.closing and not d2.closing
    assert d1.weights["dynamic_clearance"] == pytest.approx(0.35)
    assert d1.weights["heading"] == pytest.approx(0.25)
    assert d2.weights["dynamic_clearance"] == pytest.approx(0.2) and d2.weights["heading"] == pytest.approx(0.4)


# ---------------------------------------------------------------------------------------------------
# local target (Eqs. 18–19), escape, path helpers
# ---------------------------------------------------------------------------------------------------

STRAIGHT = GlobalPath(np.array([[0.0, -2.0, 2.0], [0.0, 3.0, 2.0]]))


def test_local_target_uses_pgg_when_reachable_and_free():
    world = make_world()
    lt = select_local_target(world, P0, 0.0, STRAIGHT, 0.0, PredictedObstacles.empty(), PARAMS)
    assert lt.source == "global"
    assert np.allclose(lt.point_m, [0.0, 0.8, 2.0])                      # s* + ℓ_look = 0.8·R_W ahead
    assert lt.s_star_m == pytest.approx(2.0)


def _independent_f(world, p, lt, pred, t):
    """g1 + g2 by plain per-point loops with geometry (the sampled segment of §6.4)."""
    out = np.full(lt.window_points_m.shape[0], np.inf)
    n_seg = int(math.ceil(PARAMS.window_radius_m / PARAMS.segment_spacing_m))
    for i, q in enumerate(lt.window_points_m):
        if not lt.valid[i]:
            continue
        fr = np.arange(1, n_seg + 1) / n_seg
        pts = p + fr[:, None] * (q - p)
        per = [body_distances(pts, BODY, world.static) - MARGIN] if world.static.n_obstacles else []
        if pred.n_obstacles:
            times = t + fr * PARAMS.window_radius_m / PARAMS.v_nom_mps
            per.append(np.stack([body_distances(pts[j], BODY, pred.at_times([times[j]]).sample(0)) - MARGIN
                                 for j in range(n_seg)]))
        per = np.concatenate(per, axis=1).min(axis=0)
        if per.min() < 0:
            continue
        g1 = np.linalg.norm(q - p) + PARAMS.kappa_o * np.maximum(0.0, PARAMS.d_infl_m - per).sum()
        out[i] = g1 + np.linalg.norm(lt.p_gg_m - q)
    return out


def test_local_target_window_point_when_pgg_occupied():
    world = make_world([Sphere((0.0, 0.8, 2.0), 0.3), Cuboid((0.8, 0.2, 2.0), (0.3, 0.3, 1.0))])
    lt = select_local_target(world, P0, 0.0, STRAIGHT, 0.0, PredictedObstacles.empty(), PARAMS)
    assert lt.source == "window"
    assert np.linalg.norm(lt.point_m - P0) == pytest.approx(PARAMS.window_radius_m)
    assert float(world.static_clearance(lt.point_m)) >= PARAMS.d_infl_m
    assert bool(world.in_workspace(lt.point_m))
    f = _independent_f(world, P0, lt, PredictedObstacles.empty(), 0.0)
    assert np.allclose(np.where(np.isfinite(f), f, -1), np.where(np.isfinite(lt.cost), lt.cost, -1))
    assert np.allclose(lt.point_m, lt.window_points_m[int(np.argmin(f))])


def test_local_target_window_point_when_pgg_predicted_blocked_or_out_of_reach():
    world = make_world()
    # a moving obstacle that will sit on P_gg at the arrival time t + 0.8/v_nom ≈ 2.67 s
    pred = predicted_of([Sphere((-0.8 * 0.3 * (0.8 / 0.3), 0.8, 2.0), 0.25)], [[0.3, 0.0, 0.0]])
    lt = select_local_target(world, P0, 0.0, STRAIGHT, 0.0, pred, PARAMS)
    assert lt.source == "window"
    f = _independent_f(world, P0, lt, pred, 0.0)
    assert np.allclose(lt.point_m, lt.window_points_m[int(np.argmin(f))])
    # far from the path: P_gg beyond R_W
    p_off = np.array([1.2, 0.0, 2.0])
    lt2 = select_local_target(world, p_off, 0.0, STRAIGHT, 0.0, PredictedObstacles.empty(), PARAMS)
    assert lt2.source == "window" and np.linalg.norm(lt2.point_m - p_off) == pytest.approx(1.0)
    assert lt2.point_m[0] < p_off[0]                                      # heads back toward Γ


@PROPERTY
@given(st.lists(shapes(), min_size=0, max_size=7), st.lists(shapes(), min_size=0, max_size=2),
       st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_local_target_never_inside_an_obstacle(statics, movers, vx, vy):
    world = make_world(statics)
    pred = predicted_of(movers, [[vx, vy, 0.0]] * len(movers))
    assume(float(world.static_clearance(P0)) > 0.0)
    lt = select_local_target(world, P0, 0.0, STRAIGHT, 0.0, pred, PARAMS)
    q = lt.point_m
    dist = float(np.linalg.norm(q - P0))
    if lt.source == "global":
        assert dist <= PARAMS.window_radius_m + 1e-12
        assert float(world.static_clearance(q)) >= 0.0
        if pred.n_obstacles:
            assert float(world.dynamic_clearance(q[None], [dist / PARAMS.v_nom_mps], pred)[0]) >= 0.0
    elif lt.source == "window":
        assert dist == pytest.approx(PARAMS.window_radius_m)
        assert float(world.static_clearance(q)) >= PARAMS.d_infl_m
        if pred.n_obstacles:
            assert float(world.dynamic_clearance(q[None], [dist / PARAMS.v_nom_mps], pred)[0]) >= PARAMS.d_infl_m
        assert np.isfinite(lt.cost.min()) and q in lt.window_points_m
    else:
        assert lt.source in ("window_fallback", "global_fallback")
        assert not np.isfinite(lt.cost).any()


def test_escape_target_progress_or_backoff():
    world = make_world([Cuboid((0.0, 0.75, 2.0), (0.4, 0.2, 0.4))])      # block on the path ahead
    lt = escape_target(world, P0, 0.0, STRAIGHT, 0.0, PredictedObstacles.empty(), PARAMS)
    assert lt.source == "escape"
    progress = np.linalg.norm(lt.p_gg_m - P0) - np.linalg.norm(lt.p_gg_m - lt.point_m)
    assert progress > 0.0
    seg = GlobalPath(np.array([P0, lt.point_m])).point_at(np.linspace(0, 1.0, 60))
    assert float(world.static_clearance(seg).min()) >= 0.0
    # boxed in on every side but below: nothing makes progress -> back off
    box = [Cuboid((0.0, 0.75, 2.0), (3.0, 0.4, 3.0)), Cuboid((0.0, -0.75, 2.0), (3.0, 0.4, 3.0)),
           Cuboid((0.75, 0.0, 2.0), (0.4, 1.1, 3.0)), Cuboid((-0.75, 0.0, 2.0), (0.4, 1.1, 3.0)),
           Cuboid((0.0, 0.0, 3.1), (1.1, 1.1, 0.4))]
    lt2 = escape_target(make_world(box), P0, 0.0, STRAIGHT, 0.0, PredictedObstacles.empty(), PARAMS)
    assert lt2.source == "backoff"
    assert lt2.point_m[2] < P0[2]                                          # the only way out is down


def test_global_path_projection_restricted_to_unpassed_part():
    u = GlobalPath(np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 0.4, 1.0], [0.0, 0.4, 1.0]]))
    assert u.length_m == pytest.approx(4.4)
    q = np.array([0.5, 0.1, 1.0])
    s_all, d_all = u.project(q)
    assert s_all == pytest.approx(0.5) and d_all == pytest.approx(0.1)
    s_un, d_un = u.project(q, s_min_m=2.2)
    assert s_un == pytest.approx(2.4 + 1.5) and d_un == pytest.approx(0.3)
    assert np.allclose(u.point_at(3.9), [0.5, 0.4, 1.0])
    ctg, s = u.cost_to_go(q, 2.2)
    assert ctg == pytest.approx(4.4 - 3.9 + 0.3)
    with pytest.raises(ValueError, match="global_path_points"):
        GlobalPath(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))


def test_fibonacci_sphere():
    e = fibonacci_sphere(64)
    assert e.shape == (64, 3)
    assert np.allclose(np.linalg.norm(e, axis=1), 1.0)
    assert np.linalg.norm(e.mean(axis=0)) < 0.05


# ---------------------------------------------------------------------------------------------------
# tracker (§3.4)
# ---------------------------------------------------------------------------------------------------

def _mover(v=(0.2, -0.1, 0.05), start=(1.0, 0.0, 2.0)):
    start = np.asarray(start)
    v = np.asarray(v)
    speed = float(np.linalg.norm(v))
    return DynamicObstacle("M", Sphere(tuple(start), 0.2), tuple(start), tuple(start + 100 * v / speed), speed)


def _track(tracker, obstacle, n, rng, payload=P0):
    for k in range(n):
        tracker = tracker.observe(k * tracker.params.period_s, payload, [obstacle], rng)
    return tracker


def test_tracker_noise_free_finite_difference_is_exact():
    m = _mover()
    tr = _track(ObstacleTracker(TrackerParams(noise_std_m=0.0)), m, 3, np.random.default_rng(0))
    pred = tr.predict([m])
    assert pred.ids == ("M",)
    assert np.allclose(pred.velocities_mps[0], m.velocity_at(1.0))
    assert np.allclose(pred.reference_points_at([2.7])[0, 0], m.position_at(2.7))   # constant-velocity prediction


@pytest.mark.parametrize("window", [2, 10])
def test_tracker_velocity_estimate_converges_with_noise(window):
    m = _mover()
    params = TrackerParams(noise_std_m=0.01, window=window)
    dt = params.period_s
    errs = []
    for seed in range(300):
        tr = _track(ObstacleTracker(params), m, window + 3, np.random.default_rng(seed))
        errs.append(tr.predict([m]).velocities_mps[0] - m.velocity_at(0.0))
    errs = np.asarray(errs)
    n = window
    sigma_v = params.noise_std_m / dt * math.sqrt(12.0 / (n * (n * n - 1)))  # LS slope std (FD: σ√2/Δt)
    rms = np.sqrt(np.mean(errs ** 2, axis=0))
    assert np.all(np.abs(rms / sigma_v - 1.0) < 0.2)
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * sigma_v / math.sqrt(len(errs)))   # unbiased: mean -> truth


def test_tracker_sensing_radius_max_age_and_determinism():
    far = _mover(start=(4.0, 0.0, 2.0))                                  # surface 3.8 m away > R_sense
    tr = _track(ObstacleTracker(TrackerParams()), far, 3, np.random.default_rng(0))
    assert tr.predict([far]).n_obstacles == 0
    near = _mover(v=(1.5, 0.0, 0.0), start=(1.0, 0.0, 2.0))             # leaves R_sense after ~0.8 s
    params = TrackerParams(max_age_s=1.0)
    tr = ObstacleTracker(params)
    rng = np.random.default_rng(0)
    seen = []
    for k in range(8):
        tr = tr.observe(k * 0.5, P0, [near], rng)
        seen.append(tr.predict([near]).n_obstacles)
    assert seen[:2] == [1, 1] and seen[-1] == 0                          # dropped after max_age
    a = _track(ObstacleTracker(), _mover(), 4, np.random.default_rng(7)).predict([_mover()])
    b = _track(ObstacleTracker(), _mover(), 4, np.random.default_rng(7)).predict([_mover()])
    assert np.array_equal(a.velocities_mps, b.velocities_mps)
    with pytest.raises(ValueError, match="t_s"):
        tr.observe(0.0, P0, [near], rng)
    with pytest.raises(ValueError, match="rng"):
        ObstacleTracker().observe(0.0, P0, [near], None)
    with pytest.raises(ValueError, match="window"):
        TrackerParams(window=1)


# ---------------------------------------------------------------------------------------------------
# DWA baseline
# ---------------------------------------------------------------------------------------------------

def test_dwa_baseline_decision():
    world = make_world([Sphere((0.0, 0.9, 2.0), 0.3)])
    pred = predicted_of([Sphere((1.5, 1.5, 2.0), 0.2)], [[-0.3, 0.0, 0.0]])
    params = DwaParams()
    goal = P0 + [0.0, 3.0, 0.0]
    d = dwa_decide(world, P0, [0.0, 0.2, 0.0], 0.0, goal, pred, params)
    assert [c.name for c in d.critics] == ["heading", "clearance", "velocity"]
    assert d.v_max_eff_mps == params.v_max_mps                            # no proximity scaling
    assert d.feasible and d.admissible[d.selected_index]
    assert np.all(d.critic("velocity").factor == 1.0)                     # no smoothness factor
    stat, dyn, _ = explicit_clearances(world, d, pred, params.n_horizon)
    assert np.allclose(d.critic("clearance").raw, np.minimum(1.0, np.minimum(stat, dyn).min(axis=1)), atol=1e-9)
    free = dwa_decide(make_world(), P0, [0.0, 0.0, 0.0], 0.0, goal, None, params)
    assert free.velocity_mps[1] > 0.0 and abs(free.velocity_mps[0]) < 1e-12   # heads for the goal
    assert DwaParams.from_idwa(IdwaParams.lab()).v_max_mps == 0.15


def test_public_rollout_equals_decide_rollout():
    world = make_world([Sphere((0.4, 0.6, 2.0), 0.25)])
    planner = IdwaPlanner(world)
    d = planner.decide(P0, [0.1, 0.2, 0.0], 0.0, P0 + [0, 3, 0])
    ro = rollout(world, P0, 0.0, d.window, PredictedObstacles.empty(), dt_s=0.1, n_horizon=15, n_stop=15,
                 d_cap_m=1.0)
    assert np.array_equal(ro.static_clearance_m, d.rollout.static_clearance_m)
    assert np.array_equal(ro.free_distance_m, d.rollout.free_distance_m)
