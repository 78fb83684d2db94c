"""Path encoding, F_obj, global planning and the plan result (spec §4, §5, §7, §10.1)."""
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from mcss_core.config import Workspace, load_scenario, shipped_scenario_path
from mcss_core.errors import ErrorCode
from mcss_core.generator import generate_obstacles
from mcss_core.geometry import (BodyPenetration, ObstacleSet, body_distances, body_penetration_sums,
                                moving_body_penetration_sums)
from mcss_core.timelaw import trapezoid_time_of_arc
from mcss_core.trajectory import time_parametrise
from mcss_planning.fitness import PathFitness
from mcss_planning.path import PathEncoding, natural_cubic_spline
from mcss_planning.planners import PlanRequest, check_endpoints, evaluate_trajectory, make_fitness, plan_global
from mcss_planning.results import SCHEMA, plan_result_document


@pytest.fixture(scope="module")
def scenario1():
    return load_scenario("scenario1")


@pytest.fixture(scope="module")
def stability(scenario1, tmp_path_factory):
    from mcss_core.stability import stability_map_for_rig

    return stability_map_for_rig(scenario1.rig, workspace=scenario1.workspace).evaluate


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 9))
def test_batched_spline_equals_scipy_natural_spline(seed, m):
    P = np.random.default_rng(seed).normal(size=(4, m, 3))
    S = natural_cubic_spline(P, 57)
    for i in range(4):
        k = np.r_[0, np.cumsum(np.linalg.norm(np.diff(P[i], axis=0), axis=1))]
        ref = CubicSpline(k, P[i], bc_type="natural")(np.linspace(0, k[-1], 57))
        assert np.abs(ref - S[i]).max() < 1e-9
    assert np.allclose(S[:, 0], P[:, 0]) and np.allclose(S[:, -1], P[:, -1])


def test_encoding_round_trip_and_errors():
    enc = PathEncoding([0, 2, 1], [0, -2, 3], n_waypoints=4)
    X = enc.straight_line()
    pts = enc.control_points(X[None])[0]
    assert np.allclose(pts[0], [0, 2, 1]) and np.allclose(pts[-1], [0, -2, 3])
    assert np.allclose(np.diff(pts, axis=0), (np.array([0, -4, 2]) / 5.0))
    with pytest.raises(ValueError, match="n_waypoints"):
        PathEncoding([0, 0, 0], [1, 1, 1], n_waypoints=0)
    with pytest.raises(ValueError, match="columns"):
        enc.control_points(np.zeros((2, 5)))


@settings(max_examples=25, deadline=None)
@given(st.floats(0.05, 20.0), st.floats(0.05, 1.0), st.floats(0.05, 2.0))
def test_trapezoid_time_matches_the_executed_time_law(length, v, a):
    pts = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])
    tr = time_parametrise(pts, v, a, 0.1)
    t = trapezoid_time_of_arc(tr.positions_m[:, 0], np.array(length), v, a)
    assert np.abs(t - tr.t_s).max() < 1e-6


def test_broad_phase_penetration_equals_the_full_distance_sum(scenario1):
    fit = make_fitness(scenario1, PlanRequest())
    rng = np.random.default_rng(3)
    P = rng.uniform([-3, -3, 0], [3, 3, 4], size=(4000, 3))
    for mode in ("exact", "paper"):
        full = body_distances(P, fit.body, fit.static, mode)
        margin = rng.uniform(0.0, 0.2, size=P.shape[0])
        ref = np.maximum(0.0, margin[:, None] - full).sum(axis=1)
        got = body_penetration_sums(P, fit.body, fit.static, margin, mode)
        assert np.abs(ref - got).max() < 1e-12
        assert (ref > 0).sum() > 50  # the sample really hits obstacles
        checker = BodyPenetration(fit.body, fit.static, 0.05, mode)
        ref05 = np.maximum(0.0, 0.05 - full).sum(axis=1)
        assert max(abs(checker(*p) - r) for p, r in zip(P[:500], ref05[:500])) < 1e-12


def test_moving_penetration_equals_the_batched_obstacle_set(scenario1):
    fit = make_fitness(scenario1, PlanRequest())
    t = np.linspace(0.0, 30.0, 600)
    refs = np.stack([d.position_at(t) for d in scenario1.dynamic_obstacles], axis=1)
    rng = np.random.default_rng(4)
    P = refs[:, 0, :] + rng.normal(scale=0.4, size=(t.size, 3))  # near S1 along its route
    template = ObstacleSet.from_shapes([d.shape for d in scenario1.dynamic_obstacles])
    for mode in ("exact", "paper"):
        full = body_distances(P[:, None, :], fit.body, template.at_positions(refs), mode)[:, 0, :]
        ref = np.maximum(0.0, 0.05 - full).sum(axis=1)
        got = moving_body_penetration_sums(P, fit.body, template, refs, 0.05, mode)
        assert np.abs(ref - got).max() < 1e-12 and (ref > 0).sum() > 20


def test_fitness_is_length_on_a_clear_path_and_penalised_through_an_obstacle(scenario1):
    fit = make_fitness(scenario1, PlanRequest(), include_dynamic=False)
    high = np.array([[0, 2, 1], [0, 1.5, 5.0], [0, -1.5, 5.0], [0, -2, 3]], dtype=float)  # over everything
    H = natural_cubic_spline(high[None], 200)
    terms = fit.terms_of_samples(H)
    assert terms.collision[0] == 0.0 and terms.bounds[0] == 0.0
    assert terms.fitness[0] == pytest.approx(terms.length_m[0])
    assert terms.min_static_clearance_m[0] > 0
    # straight through the middle of a static obstacle
    ob = scenario1.static_obstacles[1]
    c = np.asarray(ob.geometric_center_m)
    through = np.stack([c - [0, 1.0, 0], c, c + [0, 1.0, 0]])
    t2 = fit.terms_of_samples(natural_cubic_spline(through[None], 100))
    assert t2.collision[0] > 0 and t2.fitness[0] > t2.length_m[0] + 10


def test_endpoint_checks(scenario1):
    check_endpoints(scenario1)
    inside = np.asarray(scenario1.static_obstacles[0].geometric_center_m)
    cases = [([np.nan, 0, 1], ErrorCode.INVALID_GOAL), ([0, 9, 1], ErrorCode.OUTSIDE_WORKSPACE),
             ([0, 0, 0.05], ErrorCode.START_OCCUPIED), (inside, ErrorCode.START_OCCUPIED)]
    for start, code in cases:
        with pytest.raises(Exception) as exc:
            check_endpoints(scenario1, start_m=start)
        assert getattr(exc.value, "code", None) == code, start
    with pytest.raises(Exception) as exc:
        check_endpoints(scenario1, goal_m=inside)
    assert exc.value.code == ErrorCode.GOAL_OCCUPIED


def test_unknown_algorithm_is_a_named_error():
    with pytest.raises(Exception) as exc:
        PlanRequest(algorithm="astar")
    assert exc.value.code == ErrorCode.UNKNOWN_PLANNER and "astar" in str(exc.value)


@pytest.mark.parametrize("algorithm", ["sdbo", "dbo", "pso", "idbo"])
def test_every_planner_returns_an_evaluated_plan(scenario1, stability, algorithm):
    out = plan_global(scenario1, PlanRequest(algorithm=algorithm, seed=5, iterations=25), stability)
    ev = out.evaluation
    assert out.trajectory.positions_m[0] == pytest.approx(scenario1.start_m)
    assert ev.reached_goal
    assert len(out.optim.convergence) == 25 and np.all(np.diff(out.optim.convergence) <= 1e-12)
    assert out.success == (ev.collisions == 0)
    # the reported fitness is F_obj of the executed samples, never below their length
    assert ev.fitness >= ev.length_m - 1e-9
    doc = plan_result_document(out)
    assert doc["schema"] == SCHEMA and doc["algorithm"] == algorithm
    assert len(doc["object"]["t_s"]) == len(doc["object"]["position_m"]) == out.trajectory.n_samples
    assert np.allclose(np.diff(doc["object"]["t_s"])[:-1], 0.1, atol=1e-6)
    json.dumps(doc, allow_nan=False)


def test_sdbo_plans_are_collision_free_with_exact_geometry_on_fresh_layouts(stability, scenario1):
    """Layouts the planner has never seen (generator seeds outside the shipped ones), checked with exact
    distances at the executed 0.1 s samples against static and moving obstacles."""
    from dataclasses import replace

    ws = Workspace((-3.0, -3.0, 0.0), (3.0, 3.0, 9.0))
    for seed in (101, 202):
        shapes = generate_obstacles(seed, 12, scenario1.start_m, scenario1.goal_m, ws,
                                    scenario1.rig.object_clearance_m)
        sc = replace(scenario1, name=f"fresh{seed}", static_obstacles=tuple(shapes))
        out = plan_global(sc, PlanRequest(algorithm="sdbo", seed=seed), stability)
        assert out.success, out.error_message
        H = out.trajectory.positions_m
        d = body_distances(H, make_fitness(sc, PlanRequest()).body, ObstacleSet.from_shapes(shapes), "exact")
        assert d.min() >= sc.rig.safety_margin_m - 1e-9
        assert out.evaluation.min_dynamic_clearance_m >= 0.0


def test_mcss_plan_cli_writes_the_result_and_rejects_bad_input(tmp_path):
    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "mcss_control.cli", "plan", "scenario5", "--algorithm", "pso",
                           "--iterations", "20", "--seed", "3", "--output", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr
    doc = json.loads(out.read_text())
    assert doc["schema"] == "mcss.plan_result/1" and doc["scenario"] == "scenario5"
    for key in ("rig", "algorithm", "seed", "success", "error", "runtime_s", "fitness", "path_length_m",
                "collisions", "min_clearance_m", "convergence", "object"):
        assert key in doc
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "x", "rig": "paper_sim"}))
    cases = [["plan", str(bad)], ["plan", "scenario1", "--algorithm", "astar"], ["plan", "no_such_scenario"]]
    for argv in cases:
        p = subprocess.run([sys.executable, "-m", "mcss_control.cli", *argv], capture_output=True, text=True,
                           timeout=120)
        assert p.returncode == 2, (argv, p.stderr)
        assert "Traceback" not in p.stderr and p.stderr.strip().count("\n") <= 1, p.stderr
    # an occupied start: a clear error code and a non-zero exit
    raw = json.loads(shipped_scenario_path("scenario1").read_text())
    raw["start"] = raw["static_obstacles"][0].get("center", raw["static_obstacles"][0].get("base_center"))
    occ = tmp_path / "occ.json"
    occ.write_text(json.dumps(raw))
    p = subprocess.run([sys.executable, "-m", "mcss_control.cli", "plan", str(occ)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2 and "START_OCCUPIED" in p.stderr, p.stderr


def test_cable_check_needs_anchors_and_reports_a_start_whose_cables_cross_an_obstacle(scenario1):
    """The shipped scenarios keep the endpoint cables clear (mcss_core generator rule); with a sphere on
    the middle of a least-variance cable at the start, --cable-check refuses the start."""
    from mcss_core.collision import SystemGeometry, system_clearances
    from mcss_core.geometry.shapes import Sphere
    from mcss_core.stability import stability_map_for_rig

    from dataclasses import replace

    with pytest.raises(ValueError, match="anchors"):
        make_fitness(scenario1, PlanRequest(cable_check=True))
    smap = stability_map_for_rig(scenario1.rig, workspace=scenario1.workspace)
    start = np.asarray(scenario1.start_m, dtype=float)
    ends = smap.translated_ends(start[None])
    attach = np.repeat((start + scenario1.rig.attachment_offsets_m[0])[None, None], 3, axis=1)
    mid = 0.5 * (ends[0, 0] + attach[0, 0])
    scenario1 = replace(scenario1, static_obstacles=scenario1.static_obstacles + (Sphere(tuple(map(float, mid)), 0.15),))
    # independent exact check: at the start a least-variance cable crosses that obstacle
    clr = system_clearances(start[None], ends, attach, ObstacleSet.from_shapes(scenario1.static_obstacles),
                            SystemGeometry.from_rig(scenario1.rig), "exact")
    assert clr.cable_clearance_m.min() < 0
    fit = make_fitness(scenario1, PlanRequest(cable_check=True), smap.evaluate, anchors=smap.translated_ends)
    assert fit.cable_and_end_penetration(start[None, None])[0, 0] > 0
    out = plan_global(scenario1, PlanRequest(cable_check=True), smap.evaluate, anchors=smap.translated_ends)
    assert not out.success and out.error_code == ErrorCode.START_OCCUPIED and "cable" in out.error_message
    # the same check passes where the cables are clear (scenario 5's start and goal)
    sc5 = load_scenario("scenario5")
    fit5 = make_fitness(sc5, PlanRequest(cable_check=True), smap.evaluate, anchors=smap.translated_ends)
    ends_pen = fit5.cable_and_end_penetration(np.stack([sc5.start_m, sc5.goal_m])[None].astype(float))
    assert np.all(ends_pen == 0.0)
