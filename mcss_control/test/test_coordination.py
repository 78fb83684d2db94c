"""Tests of mcss_control.coordination: force–position coordination (spec §8, §2.2–§2.5, §3.2, §10.5,
§10.9).

Every reported quantity is re-derived independently from the reported ends with the reference functions
of mcss_core (statics.tensions, kinematics, collision.system_clearances/dynamic_clearances); the fast
private paths of the cost function are checked against those references on random inputs.
"""
import dataclasses

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as hs

from mcss_control import coordination as co
from mcss_control.coordination.fast_statics import stability3, tensions3
from mcss_control.coordination.joint_limits import joint_violation
from mcss_control.coordination.problem import RobotEndProblem
from mcss_core.world import World
from mcss_core import collision as col
from mcss_core import kinematics as kin
from mcss_core import stability as sb
from mcss_core import statics as st
from mcss_core import trajectory as trj
from mcss_core.config import load_rig, load_scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_core.config import DynamicObstacle
from mcss_core.geometry import Cuboid, ObstacleSet, Sphere

# scenario 1 (6×6×9, 12 static obstacles, moving S1 and C1): a path above the obstacles, then down to the goal
PATH_A = np.array([[0.0, 2.0, 4.5], [0.0, -2.0, 4.5], [0.0, -2.0, 3.0]])
FAST = dict(iterations=40, population=20)


def traj_of(path, v=0.3, a=0.5):
    return trj.time_parametrise(np.asarray(path, float), v, a, 0.1)


def clearances(scenario, t, H, ends, geometry=None, mode="exact"):
    """Independent exact clearances of payload, cables and ends (static + moving obstacles at t)."""
    rig = scenario.rig
    geo = geometry or col.SystemGeometry.from_rig(rig)
    A = H + rig.attachment_offsets_m[0]
    att = np.broadcast_to(A[:, None, :], ends.shape)
    static = ObstacleSet.from_shapes(scenario.static_obstacles)
    if scenario.dynamic_obstacles:
        return col.dynamic_clearances(t, H, ends, att, scenario.dynamic_obstacles, geo, mode,
                                      static_obstacles=static)
    return col.system_clearances(H, ends, att, static, geo, mode)


@pytest.fixture(scope="module")
def scen1():
    return load_scenario("scenario1")


@pytest.fixture(scope="module")
def paper_run(scen1):
    return co.coordinate(scen1, traj_of(PATH_A), "sdbo", np.random.default_rng(0), **FAST)


@pytest.fixture(scope="module")
def repair_case(scen1):
    """Scenario 1 with an extra sphere put on cable 0 at mid-trajectory (70 % of the way to the end)."""
    traj = traj_of(PATH_A)
    t, H, acc = co.resample_object_trajectory(traj, 100)
    placement = co.nominal_placement(scen1.rig, H, acc)
    A = H + scen1.rig.attachment_offsets_m[0]
    centre = A[50] + 0.7 * (placement.ends_m[50, 0] - A[50])
    scen = dataclasses.replace(scen1, static_obstacles=scen1.static_obstacles + (Sphere(tuple(centre), 0.15),))
    return scen, traj


@pytest.fixture(scope="module")
def repair_run(repair_case):
    scen, traj = repair_case
    return co.coordinate(scen, traj, "sdbo", np.random.default_rng(1), iterations=40, population=20)


# ------------------------------------------------------------------------------------------ inputs
def test_path_a_is_collision_free_for_the_payload(scen1):
    traj = traj_of(PATH_A)
    z = np.zeros((traj.n_samples, 0, 3))
    c = col.dynamic_clearances(traj.t_s, traj.positions_m, z, z, scen1.dynamic_obstacles,
                               col.SystemGeometry.from_rig(scen1.rig),
                               static_obstacles=ObstacleSet.from_shapes(scen1.static_obstacles))
    assert c.object_clearance_m.min() > 0.1


def test_resampling_equal_steps_and_savgol_accelerations():
    traj = traj_of(PATH_A)
    t, H, acc = co.resample_object_trajectory(traj, 100)
    assert t.shape == (100,) and H.shape == (100, 3) and acc.shape == (100, 3)
    assert t[0] == traj.t_s[0] and t[-1] == traj.t_s[-1]
    np.testing.assert_allclose(np.diff(t), np.diff(t)[0], rtol=1e-9)
    np.testing.assert_allclose(H, traj.position_at(t), atol=1e-12)
    expected = trj.finite_derivative(t, trj.finite_derivative(t, H))
    np.testing.assert_allclose(acc, expected, atol=1e-12)
    # trapezoidal law with a_max = 0.5: the smoothed acceleration stays of that order
    assert np.max(np.linalg.norm(acc, axis=1)) < 1.0


@settings(max_examples=30, deadline=None)
@given(hs.integers(3, 200), hs.integers(2, 8))
def test_offset_basis_vanishes_at_both_ends(n_s, M):
    phi = co.offset_basis(n_s, M)
    assert phi.shape == (n_s, M)
    assert np.all(phi[0] == 0.0) and np.all(phi[-1] == 0.0)
    assert np.all(phi >= -1e-15)
    assert np.all(phi.sum(axis=1) <= 1.0 + 1e-12)  # partition of unity minus the two dropped bases
    if n_s >= 4 * M:
        assert np.linalg.matrix_rank(phi) == M


# ------------------------------------------------------------------------------------------ paper run
def test_paper_run_feasible(paper_run):
    r = paper_run
    assert r.all_feasible, sorted(set(r.reason))
    assert r.n_samples == 100 and r.ends_m.shape == (100, 3, 3) and r.joints_rad.shape == (100, 3, 3)
    assert r.cable_collisions == r.end_collisions == r.object_collisions == 0
    assert r.min_cable_clearance_m > 0 and r.min_end_clearance_m > 0 and r.min_object_clearance_m > 0


def test_tensions_recomputed_from_equilibrium_match_and_lie_within_limits(paper_run, scen1):
    r, rig = paper_run, scen1.rig
    tmin, tmax = rig.tension_limits_n
    for i in range(r.n_samples):  # independent recomputation, one sample at a time
        tr = st.tensions(r.ends_m[i], r.attachments_m[i], rig.object.mass_kg, rig.tension_limits_n,
                         r.object_accelerations_mps2[i], rig.gravity_mps2)
        np.testing.assert_allclose(tr.tensions_n, r.tensions_n[i], rtol=1e-10, atol=1e-9)
        assert bool(tr.feasible)
        assert np.all(tr.tensions_n >= tmin) and np.all(tr.tensions_n <= tmax)
        # the equilibrium itself: Σ T_k u_k = m (a − g)
        u = (r.ends_m[i] - r.attachments_m[i]) / np.linalg.norm(r.ends_m[i] - r.attachments_m[i], axis=1)[:, None]
        f = rig.object.mass_kg * (r.object_accelerations_mps2[i] + np.array([0, 0, rig.gravity_mps2]))
        np.testing.assert_allclose(u.T @ r.tensions_n[i], f, atol=1e-8)
    assert np.all(r.tension_feasible)
    lo, hi = r.tension_range_n
    print(f"paper_sim scenario1 path A tensions: {lo:.2f}..{hi:.2f} N")


def test_cable_length_restored_exactly(paper_run, scen1):
    L = scen1.rig.cable.length_m
    err = np.abs(np.linalg.norm(paper_run.ends_m - paper_run.attachments_m[:, None, :], axis=-1) - L)
    assert err.max() < 1e-9
    assert paper_run.cable_length_error_max_m == pytest.approx(err.max(), abs=1e-15)


def test_fk_of_reported_joints_reproduces_ends(paper_run, scen1):
    rig = scen1.rig
    assert np.all(paper_run.ik_ok)
    fk = kin.forward_kinematics(paper_run.joints_rad, rig.bases_m, rig.links_m)
    assert np.max(np.linalg.norm(fk - paper_run.ends_m, axis=-1)) < 1e-6
    assert paper_run.fk_error_max_m < 1e-6


def test_joints_within_limits_and_continuous(paper_run, scen1):
    lim = scen1.rig.joint_limits_rad
    q = paper_run.joints_rad
    assert np.all(q >= lim[None, :, :, 0] - 1e-9) and np.all(q <= lim[None, :, :, 1] + 1e-9)
    # no branch flip: one branch per robot along the whole trajectory, bounded joint steps
    assert np.all(paper_run.ik_branch == paper_run.ik_branch[0])
    step = kin.wrap_angle(np.diff(q, axis=0))
    end_step = np.max(np.linalg.norm(np.diff(paper_run.ends_m, axis=0), axis=-1))
    assert np.max(np.abs(step)) < 0.25, (np.max(np.abs(step)), end_step)


def test_offsets_vanish_at_first_and_last_sample(paper_run):
    np.testing.assert_allclose(paper_run.ends_m[0], paper_run.nominal_ends_m[0], atol=1e-12)
    np.testing.assert_allclose(paper_run.ends_m[-1], paper_run.nominal_ends_m[-1], atol=1e-12)
    # ...and the optimiser did move the interior
    assert np.max(np.abs(paper_run.ends_m - paper_run.nominal_ends_m)) > 1e-2


def test_optimised_fitness_not_worse_than_nominal(paper_run):
    r = paper_run
    assert r.fitness <= r.nominal_fitness
    assert r.optim is not None and r.optim.iterations == FAST["iterations"]
    assert np.all(np.diff(r.optim.convergence) <= 0)
    # with this seed SDBO beats the nominal: every other test of paper_run checks optimised ends
    assert not r.used_nominal
    assert r.fitness == pytest.approx(r.optim.best_fitness, rel=1e-12)
    assert r.fitness < r.nominal_fitness


def test_table3_metrics(paper_run):
    m = co.table3_metrics(paper_run)
    assert m.total_length_m == paper_run.total_length_m
    assert m.fitness == paper_run.fitness
    assert m.min_tension_n == pytest.approx(np.min(paper_run.tensions_n))
    assert m.max_tension_n == pytest.approx(np.max(paper_run.tensions_n))
    assert m.min_separation_m == pytest.approx(np.min(col.robot_separation(paper_run.ends_m)))
    assert m.cable_collisions == 0
    steps = np.linalg.norm(np.diff(paper_run.ends_m, axis=0), axis=-1)
    assert m.total_length_m == pytest.approx(steps.sum(), rel=1e-12)
    radii = [trj.average_curvature_radius_m(paper_run.ends_m[:, k]) for k in range(3)]
    assert m.average_curvature_radius_m == pytest.approx(np.mean(radii), rel=1e-12)
    assert set(m.as_dict()) == {"total_length_m", "fitness", "average_curvature_radius_m", "min_tension_n",
                                "max_tension_n", "min_separation_m", "cable_collisions"}
    with pytest.raises(ValueError, match="result"):
        co.table3_metrics("nope")


# ------------------------------------------------------------------------------------------ F_rob reference
def _excess(q, lo, hi):
    rep = lo + np.mod(q - lo, 2 * np.pi)
    return 0.0 if rep <= hi + 1e-9 else min(rep - hi, lo + 2 * np.pi - rep)


def reference_terms(scenario, t, H, acc, P0, P, params):
    """F_rob terms of spec §8.4 for one set of ends P (n_s, n, 3), written plainly with loops and the
    mcss_core reference functions (the margins of CoordinationParams.constraint_margin included)."""
    rig = scenario.rig
    n_s, n = P.shape[:2]
    m = params.constraint_margin
    L = rig.cable.length_m
    A = H + rig.attachment_offsets_m[0]
    tmin, tmax = rig.tension_limits_n
    dT = tmax - tmin
    K = [sum(np.linalg.norm(P[u + 1, k] - P[u, k]) for u in range(n_s - 1)) for k in range(n)]
    ds_bar = np.mean(np.linalg.norm(np.diff(P0, axis=0), axis=-1))
    smooth = sum(np.sum((P[u + 1, k] - 2 * P[u, k] + P[u - 1, k]) ** 2)
                 for k in range(n) for u in range(1, n_s - 1)) / ds_bar
    c_t = np.mean((np.array(K) - np.mean(K)) ** 2)
    d_safe = rig.min_robot_separation_m
    c_s = p_sep = 0.0
    for u in range(n_s):
        for k in range(n):
            for l in range(k + 1, n):
                d = np.linalg.norm(P[u, k] - P[u, l])
                c_s += max(0.0, d_safe - d)
                p_sep += max(0.0, d_safe * (1 + m) - d)
    c_f = sum(np.sum(((P[u] - P[u].mean(0)) - (P0[u] - P0[u].mean(0))) ** 2) for u in range(n_s))
    tr = st.tensions(P, A[:, None, :], rig.object.mass_kg, rig.tension_limits_n, acc, rig.gravity_mps2)
    T = tr.tensions_n
    balance = sum(np.var(T[u]) / np.mean(T[u]) ** 2 for u in range(n_s))
    p_ten = (np.sum(np.maximum(0, tmin + m * dT - T) + np.maximum(0, T - (tmax - m * dT)))
             + (np.sum(tr.residual_n) if n != 3 else 0.0)) / dT
    rho = np.linalg.norm(P - rig.shoulders_m, axis=-1)
    a2, a3 = rig.links_m[:, 1], rig.links_m[:, 2]
    p_reach = np.sum(np.maximum(0, rho - (a2 + a3) * (1 - m)) + np.maximum(0, np.abs(a2 - a3) * (1 + m) - rho))
    ik = kin.inverse_kinematics(P, rig.bases_m, rig.links_m)  # raw branches, no limits
    lim = rig.joint_limits_rad
    full = (lim[..., 1] - lim[..., 0]) >= 2 * np.pi - 1e-9
    p_joint = 0.0
    for u in range(n_s):
        for k in range(n):
            if not ik.in_shell[u, k]:
                continue  # outside the shell P_reach applies (all test points are inside)
            best = np.inf
            for b in range(4):
                v = 0.0
                for j in range(3):
                    if not full[k, j]:
                        v += _excess(ik.joints_rad[u, k, b, j], lim[k, j, 0] + m, lim[k, j, 1] - m)
                best = min(best, v)
            p_joint += best
    g0 = col.SystemGeometry.from_rig(rig)
    geo = dataclasses.replace(g0, safety_margin_m=g0.safety_margin_m + m * L)
    clr = clearances(scenario, t, H, P, geo, params.collision_mode)
    return {"length": sum(K), "smoothness": smooth, "C_T": c_t, "C_S": c_s, "C_F": c_f, "balance": balance,
            "P_ten": p_ten,
            "P_reach": p_reach, "P_joint": p_joint, "P_cab": float(clr.cable_penetration_m.sum()),
            "P_end": float(clr.end_penetration_m.sum()), "P_sep": p_sep}


def combine(terms, p):
    pen = sum(terms[k] for k in ("P_ten", "P_reach", "P_joint", "P_cab", "P_end", "P_sep"))
    return (terms["length"] + p.w_sm * terms["smoothness"] + p.w_T * terms["C_T"] + p.w_S * terms["C_S"]
            + p.w_F * terms["C_F"] + p.w_tension_balance * terms["balance"] + p.w_pen * pen)


def _compare_terms(got, want):
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-6, abs=1e-6), key


def test_reported_fitness_matches_reference_implementation(paper_run, scen1):
    r, p = paper_run, co.CoordinationParams()
    assert r.fitness_terms["P_joint"] == 0.0 or r.fitness_terms["P_joint"] < 1e-3
    want = reference_terms(scen1, r.t_s, r.object_positions_m, r.object_accelerations_mps2, r.nominal_ends_m,
                           r.ends_m, p)
    _compare_terms(r.fitness_terms, want)
    assert r.fitness == pytest.approx(combine(want, p), rel=1e-9)
    nominal = reference_terms(scen1, r.t_s, r.object_positions_m, r.object_accelerations_mps2,
                              r.nominal_ends_m, r.nominal_ends_m, p)
    assert r.nominal_fitness == pytest.approx(combine(nominal, p), rel=1e-9)


def _problem_for(scenario, result, params=co.CoordinationParams(), stability=True):
    obstacles = World(scenario).obstacles_at(result.t_s)
    return RobotEndProblem(scenario.rig, obstacles, result.t_s, result.object_positions_m,
                           result.object_accelerations_mps2, result.nominal_ends_m, params, stability)


def test_batched_cost_matches_reference_on_random_candidates(repair_case, repair_run):
    """Whole population at once (collisions with static and moving obstacles, penalties active) against
    the plain per-candidate reference."""
    scen, _ = repair_case
    params = co.CoordinationParams()
    prob = _problem_for(scen, repair_run, params)
    rng = np.random.default_rng(7)
    x = rng.uniform(-1, 1, (6, prob.problem().dimension)) * prob.c_max
    x[0] = 0.0
    x[1] *= 0.2
    terms, stab = prob.terms(x)
    ends = prob.ends(x)
    assert terms["P_cab"][0] > 0  # the nominal goes through the extra sphere
    for i in range(x.shape[0]):
        want = reference_terms(scen, repair_run.t_s, repair_run.object_positions_m,
                               repair_run.object_accelerations_mps2, repair_run.nominal_ends_m, ends[i], params)
        _compare_terms({k: v[i] for k, v in terms.items()}, want)
        # S_c on the actual ends with the dynamic tensions (reference stability_factor)
        A = repair_run.attachments_m
        tr = st.tensions(ends[i], A[:, None, :], scen.rig.object.mass_kg, scen.rig.tension_limits_n,
                         repair_run.object_accelerations_mps2, scen.rig.gravity_mps2)
        s_ref = sb.stability_factor(repair_run.object_positions_m, ends[i], tr.tensions_n,
                                    scen.rig.tension_limits_n, A).sc.min()
        assert stab[i] == pytest.approx(s_ref, abs=1e-9)
    ev = prob.evaluate(x)
    np.testing.assert_allclose(ev.fitness, prob.combine(terms))
    np.testing.assert_allclose(ev.stability, stab)


@pytest.fixture(scope="module")
def moving_case(scen1, repair_run):
    """Scenario 1 plus a moving cuboid that crosses cable 1 around the middle sample."""
    r = repair_run
    u = 50
    centre = r.attachments_m[u] + 0.6 * (r.nominal_ends_m[u, 1] - r.attachments_m[u])
    direction = np.array([1.0, 0.0, 0.0])
    start = centre - 0.1 * r.t_s[u] * direction
    box = DynamicObstacle("crossing", Cuboid(tuple(start), (0.3, 0.2, 0.4)), tuple(start),
                          tuple(centre + 2.0 * direction), 0.1)
    return dataclasses.replace(scen1, dynamic_obstacles=scen1.dynamic_obstacles + (box,))


def test_collision_broad_phase_is_exact(repair_case, repair_run, moving_case):
    """P_cab / P_end equal the brute-force system_clearances over every sample (paper mode too), with a
    static sphere and with a moving cuboid on a nominal cable."""
    for scen, mode in ((repair_case[0], "exact"), (repair_case[0], "paper"), (moving_case, "exact")):
        params = co.CoordinationParams(collision_mode=mode, constraint_margin=0.0)
        prob = _problem_for(scen, repair_run, params, stability=False)
        rng = np.random.default_rng(3)
        x = rng.uniform(-1, 1, (8, prob.problem().dimension)) * prob.c_max
        x[:4] *= 0.1
        p_cab, p_end = prob._collision_penalties(*prob.components(x)[0])
        ends = prob.ends(x)
        for i in range(x.shape[0]):
            clr = clearances(scen, repair_run.t_s, repair_run.object_positions_m, ends[i], mode=mode)
            assert p_cab[i] == pytest.approx(clr.cable_penetration_m.sum(), abs=1e-6), (mode, i)
            assert p_end[i] == pytest.approx(clr.end_penetration_m.sum(), abs=1e-6), (mode, i)
        assert np.any(p_cab > 0)


# ------------------------------------------------------------------------------------------ fast paths
PAPER = load_rig("paper_sim")


def _random_state(data, spread=1.2):
    A = np.array([data.draw(hs.floats(-2, 2)), data.draw(hs.floats(-2, 2)), data.draw(hs.floats(0.5, 4))])
    jitter = np.array([data.draw(hs.floats(-spread, spread)) for _ in range(3)])
    psi = np.pi / 2 + 2 * np.pi * np.arange(3) / 3 + jitter
    beta = np.array([data.draw(hs.floats(0.05, 1.5)) for _ in range(3)])
    u = np.stack([np.cos(beta) * np.cos(psi), np.cos(beta) * np.sin(psi), np.sin(beta)], -1)
    acc = np.array([data.draw(hs.floats(-2, 2)) for _ in range(3)])
    return A, A + 5.0 * u, u, acc


@settings(max_examples=150, deadline=None)
@given(hs.data())
def test_fast_tensions_and_stability_match_reference(data):
    A, P, u, acc = _random_state(data)
    H = A - np.array([0, 0, 0.15])
    f = st.load_vector(10.0, acc, 9.81)
    tr = st.tensions(P, A, 10.0, (5.0, 100.0), acc, 9.81)
    assume(abs(np.linalg.det(u)) > 1e-6)
    T, cof, det = tensions3(u[:, 0], u[:, 1], u[:, 2], f[0], f[1], f[2])
    np.testing.assert_allclose(T, tr.tensions_n, rtol=1e-9, atol=1e-9)
    ref = sb.stability_factor(H, P, tr.tensions_n, (5.0, 100.0), A).sc
    fast = stability3(H[0], H[1], P[:, 0], P[:, 1], cof, det, T, (5.0, 100.0))
    assert float(fast) == pytest.approx(float(ref), abs=1e-9)


def test_fast_stability_is_nonzero_somewhere():
    # the property test above must not be vacuous: a symmetric hanging state is stable
    ang = np.pi / 2 + 2 * np.pi * np.arange(3) / 3
    beta = np.radians(60.0)
    u = np.stack([np.cos(beta) * np.cos(ang), np.cos(beta) * np.sin(ang), np.full(3, np.sin(beta))], -1)
    A = np.array([0.0, 0.0, 2.0])
    P = A + 5 * u
    f = st.load_vector(10.0)
    T, cof, det = tensions3(u[:, 0], u[:, 1], u[:, 2], f[0], f[1], f[2])
    fast = stability3(A[0], A[1], P[:, 0], P[:, 1], cof, det, T, (5.0, 100.0))
    ref = sb.stability_factor(A, P, T, (5.0, 100.0), A).sc
    assert float(fast) == pytest.approx(float(ref), abs=1e-12) and float(fast) > 0.5


@settings(max_examples=200, deadline=None)
@given(hs.data())
def test_joint_violation_zero_iff_kinematics_finds_a_valid_branch(data):
    rig = PAPER
    k = data.draw(hs.integers(0, 2))
    a2, a3 = rig.links_m[k, 1], rig.links_m[k, 2]
    rho = data.draw(hs.floats(abs(a2 - a3) * 1.001, (a2 + a3) * 0.999))
    az = data.draw(hs.floats(-np.pi, np.pi))
    el = data.draw(hs.floats(-np.pi / 2, np.pi / 2))
    p = rig.shoulders_m[k] + rho * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    P = (rig.shoulders_m + np.array([0.0, 0.0, 3.0]))[None].copy()  # other robots: any in-shell point
    P[0, k] = p
    v = joint_violation(P[..., 0], P[..., 1], P[..., 2], rig.bases_m, rig.links_m, rig.joint_limits_rad)
    ik = kin.inverse_kinematics(P, rig.bases_m, rig.links_m, rig.joint_limits_rad)
    raw = kin.inverse_kinematics(P, rig.bases_m, rig.links_m)
    lim = rig.joint_limits_rad[k]
    want = min(sum(_excess(raw.joints_rad[0, k, b, j], *lim[j]) for j in (1, 2)) for b in range(4))
    assume(want == 0.0 or want > 1e-7)  # away from the 1e-9 rad tolerance band
    assert v[0, k] == pytest.approx(want, abs=1e-9)
    assert (v[0, k] == 0.0) == bool(ik.any_valid[0, k])


@settings(max_examples=200, deadline=None)
@given(hs.data())
def test_joint_violation_with_arbitrary_limits(data):
    """Random limits on every joint (φ1 included) and targets from joint angles drawn anywhere or just
    inside/outside a limit: the trig-free filter plus the exact excess equal the plain per-branch
    reference, and zero ⇔ kinematics finds a valid branch."""
    links = np.array([[4.0, 3.0, 2.0]])
    base = np.zeros((1, 3))
    lim, q = [], []
    for j in range(3):
        lo = data.draw(hs.floats(-np.pi, np.pi))
        hi = lo + data.draw(hs.floats(0.3, 5.5))
        lim.append((lo, hi))
        where = data.draw(hs.sampled_from(["any", "lo", "hi"]))
        delta = data.draw(hs.floats(-0.05, 0.05).filter(lambda d: abs(d) > 1e-6))
        q.append(data.draw(hs.floats(-np.pi, np.pi)) if where == "any" else (lo if where == "lo" else hi) + delta)
    lim = np.array(lim)[None]
    P = kin.forward_kinematics(np.array(q)[None, None], base, links)
    assume(1.001 < np.linalg.norm(P[0, 0] - [0.0, 0.0, 4.0]) < 4.999)  # inside the reach shell
    v = joint_violation(P[..., 0], P[..., 1], P[..., 2], base, links, lim)[0, 0]
    raw = kin.inverse_kinematics(P, base, links)
    want = min(sum(_excess(raw.joints_rad[0, 0, b, j], *lim[0, j]) for j in range(3)) for b in range(4))
    assume(want == 0.0 or want > 1e-7)
    assert v == pytest.approx(want, abs=1e-9)
    valid = kin.inverse_kinematics(P, base, links, lim).any_valid[0, 0]
    assert (v == 0.0) == bool(valid)


@settings(max_examples=60, deadline=None)
@given(hs.lists(hs.sampled_from([-1.0, -0.5, 0.0, 0.5, 1.0]), min_size=36, max_size=36), hs.integers(0, 2**31))
def test_chord_bound_of_the_collision_broad_phase(repair_run, scen1, pattern, seed):
    """Every actual end lies within R(u) of its nominal position, for any coefficients in the box
    (corners included): the premise that makes the precomputed triples and the nominal gaps exact."""
    prob = _problem_for(scen1, repair_run, stability=False)
    rng = np.random.default_rng(seed)
    x = np.stack([np.array(pattern), rng.uniform(-1, 1, 36), np.sign(rng.uniform(-1, 1, 36))]) * prob.c_max
    disp = np.linalg.norm(prob.ends(x) - repair_run.nominal_ends_m, axis=-1)  # (3, n_s, n)
    assert np.all(disp <= prob.R[None, :, None])
    assert np.max(disp / prob.R[None, :, None]) > 0.2  # the bound is not vacuous


# ------------------------------------------------------------------------------------------ repair
def test_cable_through_obstacle_on_nominal_is_repaired(repair_case, repair_run):
    scen, _ = repair_case
    r = repair_run
    nominal = clearances(scen, r.t_s, r.object_positions_m, r.nominal_ends_m)
    assert np.count_nonzero(nominal.cable_clearance_m < 0) > 0  # the nominal really collides
    assert r.nominal_cable_collisions == np.count_nonzero(nominal.cable_clearance_m < 0)
    final = clearances(scen, r.t_s, r.object_positions_m, r.ends_m)
    assert r.cable_collisions == np.count_nonzero(final.cable_clearance_m < 0)
    assert r.end_collisions == np.count_nonzero(final.end_clearance_m < 0)
    assert r.cable_collisions == 0 and r.end_collisions == 0  # repaired
    assert r.min_cable_clearance_m == pytest.approx(final.cable_clearance_m.min())
    assert r.all_feasible and r.fitness < r.nominal_fitness
    assert np.all(r.tensions_n >= scen.rig.tension_limits_n[0])


def test_unrepairable_start_collision_is_reported(scen1):
    """A sphere on the middle of robot 1's nominal cable at the start (0, 2, 1): the cable crosses it at
    the first sample, where the offsets vanish (§8.4), so the collision must be reported, not hidden."""
    from dataclasses import replace

    from mcss_core.geometry.shapes import Sphere

    path = [[0.0, 2.0, 1.0], [0.0, 2.0, 4.5], [0.0, -2.0, 4.5], [0.0, -2.0, 3.0]]
    params = co.CoordinationParams(n_samples=60)
    free = co.coordinate(scen1, traj_of(path), "pso", np.random.default_rng(2), iterations=1, population=5,
                         params=params)
    mid = 0.5 * (free.ends_m[0, 0] + free.object_positions_m[0] + scen1.rig.attachment_offsets_m[0])
    scen1 = replace(scen1, static_obstacles=scen1.static_obstacles + (Sphere(tuple(map(float, mid)), 0.15),))
    r = co.coordinate(scen1, traj_of(path), "pso", np.random.default_rng(2), iterations=10, population=10,
                      params=params)
    final = clearances(scen1, r.t_s, r.object_positions_m, r.ends_m)
    assert r.cable_collisions == np.count_nonzero(final.cable_clearance_m < 0) > 0
    assert final.cable_clearance_m[0].min() < 0 and r.reason[0] == "cable_collision"
    assert not r.all_feasible and not r.feasible[0]
    assert r.fitness <= r.nominal_fitness


def test_partly_unreachable_trajectory_is_reported_not_hidden(scen1):
    """The payload rises out of reach: the nominal fails there, the run still returns (filled) ends, and
    every infeasible sample carries its reason; tensions are the raw equilibrium values (never clamped)."""
    r = co.coordinate(scen1, traj_of([[0.5, 2.0, 4.2], [0.5, 0.0, 8.5]]), "nominal",
                      params=co.CoordinationParams(n_samples=12))
    assert not np.all(r.nominal_feasible) and np.all(np.isfinite(r.ends_m))
    assert not r.all_feasible and r.feasible[0]
    bad = ~r.feasible
    assert all(r.reason[i] != "ok" for i in np.flatnonzero(bad))
    tr = st.tensions(r.ends_m, r.attachments_m[:, None, :], scen1.rig.object.mass_kg, scen1.rig.tension_limits_n,
                     r.object_accelerations_mps2, scen1.rig.gravity_mps2)
    np.testing.assert_allclose(tr.tensions_n, r.tensions_n)
    np.testing.assert_array_equal(tr.feasible, r.tension_feasible)


# ------------------------------------------------------------------------------------------ lab rig
@pytest.fixture(scope="module")
def lab_case():
    lab = load_scenario("lab")
    assert lab.rig == load_rig("lab_rig")
    return lab, traj_of([lab.start_m, lab.goal_m], v=0.08)


def _check_lab_tensions(lab, r):
    tmin, tmax = lab.rig.tension_limits_n
    assert np.all(r.tension_feasible)
    assert r.tensions_n.min() >= tmin and r.tensions_n.max() <= tmax  # no slack, no overload
    for i in range(r.n_samples):
        tr = st.tensions(r.ends_m[i], r.attachments_m[i], lab.rig.object.mass_kg, lab.rig.tension_limits_n,
                         r.object_accelerations_mps2[i], lab.rig.gravity_mps2)
        np.testing.assert_allclose(tr.tensions_n, r.tensions_n[i], rtol=1e-10)
    assert r.cable_length_error_max_m < 1e-9 and r.fk_error_max_m < 1e-6
    # the straight segment crosses a generated static obstacle with the payload itself: reported per sample
    assert set(r.reason) <= {"ok", "object_collision"} and r.cable_collisions == r.end_collisions == 0


def test_lab_straight_line_tensions(lab_case, capsys):
    """Spec §1.3 / §10.9: maximum tension ≤ 8.2 N and no slack cable on the lab rig.

    The §8.3 nominal (least tension variance) meets ≤ 8.2 N; the spec's F_rob has no tension term, so the
    optimised ends trade tension balance for length (max ≈ 9 N, still no slack and within [0.5, 20] N);
    with the optional balance term (w_tension_balance = 1) the optimised run meets ≤ 8.2 N again."""
    lab, traj = lab_case
    r = co.coordinate(lab, traj, "sdbo", np.random.default_rng(4), iterations=40, population=20)
    assert r.c_max_m == pytest.approx(0.1 * lab.rig.cable.length_m)
    assert not r.used_nominal and r.fitness < r.nominal_fitness
    _check_lab_tensions(lab, r)
    nominal = st.tensions(r.nominal_ends_m, r.attachments_m[:, None, :], lab.rig.object.mass_kg,
                          lab.rig.tension_limits_n, r.object_accelerations_mps2, lab.rig.gravity_mps2)
    assert np.all(nominal.feasible) and nominal.tensions_n.max() <= 8.2
    balanced = co.coordinate(lab, traj, "sdbo", np.random.default_rng(4), iterations=40, population=20,
                             params=co.CoordinationParams(w_tension_balance=1.0))
    _check_lab_tensions(lab, balanced)
    assert balanced.tensions_n.max() <= 8.2
    assert balanced.fitness_terms["balance"] <= r.fitness_terms["balance"]
    with capsys.disabled():
        print(f"\nlab straight line 0.08 m/s tensions: nominal {nominal.tensions_n.min():.3f}.."
              f"{nominal.tensions_n.max():.3f} N, SDBO {r.tensions_n.min():.3f}..{r.tensions_n.max():.3f} N, "
              f"SDBO + balance {balanced.tensions_n.min():.3f}..{balanced.tensions_n.max():.3f} N; "
              f"payload-obstacle collisions at {r.object_collisions} samples")


# ------------------------------------------------------------------------------------------ algorithms
@pytest.mark.parametrize("algorithm", ["pso", "dbo", "idbo", "nominal"])
def test_every_registered_optimiser_runs(algorithm, scen1):
    params = co.CoordinationParams(n_samples=25)
    r = co.coordinate(scen1, traj_of([[0.5, 2.0, 4.2], [0.5, -2.0, 4.2]]), algorithm,
                      np.random.default_rng(5), iterations=5, population=8, params=params)
    assert r.algorithm == algorithm and r.n_samples == 25
    assert r.fitness <= r.nominal_fitness
    assert (r.optim is None) == (algorithm == "nominal")
    if algorithm == "nominal":
        assert r.used_nominal
        np.testing.assert_allclose(r.ends_m, r.nominal_ends_m, rtol=0, atol=1e-12)
    assert r.cable_length_error_max_m < 1e-9


@pytest.mark.parametrize("n_robots", [2, 4])
def test_other_team_sizes(n_robots, scen1):
    """Spec §10.6 Fig. 20 team sizes: reference paths for tensions (n = 2 planar, n ≥ 4 least variance)
    and S_c; the reported terms match the plain reference and the tensions are equilibrium solutions."""
    scen = dataclasses.replace(scen1, rig=scen1.rig.with_robot_count(n_robots))
    params = co.CoordinationParams(n_samples=20)
    r = co.coordinate(scen, traj_of([[0.5, 2.0, 4.2], [0.5, -2.0, 4.2]]), "sdbo", np.random.default_rng(3),
                      iterations=4, population=6, params=params)
    assert r.ends_m.shape == (20, n_robots, 3) and r.fitness <= r.nominal_fitness
    want = reference_terms(scen, r.t_s, r.object_positions_m, r.object_accelerations_mps2, r.nominal_ends_m,
                           r.ends_m, params)
    _compare_terms(r.fitness_terms, want)
    tr = st.tensions(r.ends_m, r.attachments_m[:, None, :], scen.rig.object.mass_kg, scen.rig.tension_limits_n,
                     r.object_accelerations_mps2, scen.rig.gravity_mps2)
    np.testing.assert_allclose(tr.tensions_n, r.tensions_n)
    assert r.cable_length_error_max_m < 1e-9 and r.fk_error_max_m < 1e-6


def test_seeded_runs_are_reproducible(scen1):
    params = co.CoordinationParams(n_samples=20)
    traj = traj_of([[0.5, 2.0, 4.2], [0.5, -2.0, 4.2]])
    a = co.coordinate(scen1, traj, "sdbo", np.random.default_rng(9), iterations=4, population=6, params=params)
    b = co.coordinate(scen1, traj, "sdbo", np.random.default_rng(9), iterations=4, population=6, params=params)
    np.testing.assert_array_equal(a.ends_m, b.ends_m)
    assert a.fitness == b.fitness


# ------------------------------------------------------------------------------------------ bad input
def test_coordinate_rejects_bad_input(scen1):
    traj = traj_of(PATH_A)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="scenario"):
        co.coordinate("scenario1", traj, "sdbo", rng)
    with pytest.raises(ValueError, match="object_trajectory"):
        co.coordinate(scen1, PATH_A, "sdbo", rng)
    with pytest.raises(ValueError, match="object_trajectory"):
        co.coordinate(scen1, trj.Trajectory([0.0], [[0.0, 2.0, 4.5]]), "sdbo", rng)
    with pytest.raises(ValueError, match="algorithm"):
        co.coordinate(scen1, traj, "ga", rng)
    with pytest.raises(ValueError, match="rng"):
        co.coordinate(scen1, traj, "sdbo", None)
    with pytest.raises(ValueError, match="iterations"):
        co.coordinate(scen1, traj, "sdbo", rng, iterations=0)
    with pytest.raises(ValueError, match="params"):
        co.coordinate(scen1, traj, "sdbo", rng, params={"n_samples": 10})


def test_coordinate_without_any_nominal_placement_raises_mcss_error(scen1):
    # far above every robot's reach: no sample has a robot-end placement
    with pytest.raises(McssError) as info:
        co.coordinate(scen1, traj_of([[0.0, 0.0, 20.0], [0.0, 0.5, 20.0]]), "nominal",
                      params=co.CoordinationParams(n_samples=5))
    assert info.value.code == ErrorCode.UNREACHABLE


@pytest.mark.parametrize("field, value", [
    ("n_samples", 2), ("n_basis", 1), ("c_max_m", 0.0), ("c_max_per_length", 0.6), ("w_pen", -1.0),
    ("w_sm", float("nan")), ("collision_mode", "fast"), ("resample_method", "spline"),
    ("constraint_margin", 0.5), ("optimizer_options", [1]), ("n_samples", True),
])
def test_params_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        co.CoordinationParams(**{field: value})


def test_params_c_max_scales_with_cable_length():
    p = co.CoordinationParams()
    assert p.c_max_for(5.0) == pytest.approx(0.5)
    assert p.c_max_for(1.25) == pytest.approx(0.125)
    assert co.CoordinationParams(c_max_m=0.1).c_max_for(1.25) == 0.1


# ------------------------------------------------------------------------------------------ solve_configuration
def test_solve_configuration_feasible_point():
    rig = PAPER
    r = co.solve_configuration(rig, (0.0, 2.0, 1.0))
    assert r.feasible and r.error_code == ErrorCode.NONE and r.reason == ""
    A = np.array([0.0, 2.0, 1.0]) + rig.attachment_offsets_m[0]
    np.testing.assert_allclose(np.linalg.norm(r.ends_m - A, axis=1), rig.cable.length_m, atol=1e-9)
    np.testing.assert_allclose(kin.forward_kinematics(r.joints_rad, rig.bases_m, rig.links_m), r.ends_m, atol=1e-9)
    tr = st.tensions(r.ends_m, A, rig.object.mass_kg, rig.tension_limits_n, None, rig.gravity_mps2)
    np.testing.assert_allclose(tr.tensions_n, r.tensions_n, rtol=1e-12)
    assert np.all(r.tensions_n >= 5.0) and np.all(r.tensions_n <= 100.0)
    assert np.ptp(r.tensions_n) < 0.05 * np.mean(r.tensions_n)  # least variance: about equal tensions


@pytest.mark.parametrize("position, acceleration, code", [
    ((0.0, 0.0, 20.0), (0.0, 0.0, 0.0), ErrorCode.UNREACHABLE),      # far above every robot
    ((40.0, 0.0, 1.0), (0.0, 0.0, 0.0), ErrorCode.UNREACHABLE),      # far outside the base triangle
    ((0.0, 2.0, 1.0), (0.0, 0.0, -9.81), ErrorCode.TENSION_INFEASIBLE),  # free fall: no load to carry
    ((0.0, 2.0, 1.0), (0.0, 0.0, 25.0), ErrorCode.TENSION_INFEASIBLE),   # 348 N > 3 T_max
    ((float("nan"), 2.0, 1.0), (0.0, 0.0, 0.0), ErrorCode.INVALID_GOAL),
    ((0.0, 2.0), (0.0, 0.0, 0.0), ErrorCode.INVALID_GOAL),
    ("here", (0.0, 0.0, 0.0), ErrorCode.INVALID_GOAL),
    ((0.0, 2.0, 1.0), (0.0, np.inf, 0.0), ErrorCode.INVALID_GOAL),
])
def test_solve_configuration_infeasible_codes(position, acceleration, code):
    r = co.solve_configuration(PAPER, position, acceleration)
    assert not r.feasible and r.error_code == code and r.reason


def test_solve_configuration_collision_and_bad_rig():
    rig = PAPER
    ok = co.solve_configuration(rig, (0.0, 2.0, 1.0))
    A = np.array([0.0, 2.0, 1.15])
    centre = A + 0.5 * (ok.ends_m[0] - A)
    r = co.solve_configuration(rig, (0.0, 2.0, 1.0), obstacles=[Sphere(tuple(centre), 0.1)])
    assert not r.feasible and r.error_code == ErrorCode.COLLISION and "cable 0" in r.reason
    far = co.solve_configuration(rig, (0.0, 2.0, 1.0), obstacles=[Sphere((20.0, 20.0, 20.0), 0.1)])
    assert far.feasible
    assert co.solve_configuration(None, (0, 2, 1)).error_code == ErrorCode.INVALID_GOAL
    assert co.solve_configuration(rig, (0, 2, 1), obstacles=["box"]).error_code == ErrorCode.INVALID_GOAL
