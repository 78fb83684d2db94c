"""Tests of mcss_core.statics (spec §2.3–§2.5, §10.6 Fig. 20 team sizes)."""
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as hs

from mcss_core import kinematics as kin
from mcss_core import statics as st
from mcss_core.statics import anchor_model, anchor_solver, lumped

S3 = np.sqrt(3.0)
BASES = np.array([[0.0, 5.0, 0.0], [-2.5 * S3, -2.5, 0.0], [2.5 * S3, -2.5, 0.0]])  # spec §1.2
LINKS = np.tile([4.0, 3.0, 2.0], (3, 1))
LIMITS = np.tile([[-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, 0.0]], (3, 1, 1))
MASS, G, TLIM, L = 10.0, 9.81, (5.0, 100.0), 5.0
OFFSET = np.array([0.0, 0.0, 0.15])  # lumped attachment at the top centre of the 0.30 m cylinder
W = MASS * G


def team(n):
    """Spec §10.6 Fig. 20 layout: bases on the radius-5 m circle from azimuth 90°."""
    ang = np.pi / 2 + 2 * np.pi * np.arange(n) / n
    b = np.stack([5 * np.cos(ang), 5 * np.sin(ang), np.zeros(n)], axis=1)
    return b, np.tile([4.0, 3.0, 2.0], (n, 1)), np.tile(LIMITS[0], (n, 1, 1))


def problem(n=3, **kw):
    b, lk, lim = (BASES, LINKS, LIMITS) if n == 3 else team(n)
    return st.make_anchor_problem(b, lk, lim, L, MASS, TLIM, OFFSET, **kw)


def ends_from_angles(A, psi, beta):
    psi, beta = np.asarray(psi, float), np.asarray(beta, float)
    u = np.stack([np.cos(beta) * np.cos(psi), np.cos(beta) * np.sin(psi), np.sin(beta)], axis=-1)
    return A[..., None, :] + L * u


# ------------------------------------------------------------------ cable directions and tensions
def test_cable_directions_units_and_lengths():
    A = np.array([0.0, 0.0, 1.0])
    P = np.array([[3.0, 0.0, 5.0], [0.0, 0.0, 3.0]])
    u, length = st.cable_directions(A[None, :], P)
    np.testing.assert_allclose(length, [5.0, 2.0])
    np.testing.assert_allclose(u, [[0.6, 0.0, 0.8], [0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match="zero cable length"):
        st.cable_directions(A[None, :], np.array([[0.0, 0.0, 1.0]]))
    with pytest.raises(ValueError, match="attachments"):
        st.cable_directions(np.zeros((4, 3)), P)
    with pytest.raises(ValueError, match="ends"):
        st.cable_directions(A, np.zeros(3))


def test_symmetric_three_cables_carry_a_third_each_vertically():
    A = np.array([0.0, 0.0, 2.0])
    beta = np.radians(50.0)
    P = ends_from_angles(A, np.radians([90, 210, 330]), np.full(3, beta))
    r = st.tensions(P, A[None, :], MASS, TLIM)
    np.testing.assert_allclose(r.tensions_n, W / (3 * np.sin(beta)), rtol=1e-12)
    assert r.feasible and r.reason == "ok" and r.residual_n < 1e-12


angles = hs.tuples(*(hs.floats(-np.pi, np.pi) for _ in range(3)), *(hs.floats(0.1, 1.5) for _ in range(3)))


@settings(max_examples=200, deadline=None)
@given(angles, hs.tuples(hs.floats(-2, 2), hs.floats(-2, 2), hs.floats(-2, 2)))
def test_three_cable_equilibrium_exact_and_pull_only_when_feasible(ang, acc):
    A = np.array([0.3, -0.2, 2.0])
    P = ends_from_angles(A, ang[:3], ang[3:])
    r = st.tensions(P, A[None, :], MASS, TLIM, accel_mps2=np.array(acc))
    U = np.swapaxes(st.cable_directions(A[None, :], P)[0], -1, -2)
    f = MASS * (np.array(acc) + [0.0, 0.0, G])
    if r.reason != "singular":
        np.testing.assert_allclose(U @ r.tensions_n, f, atol=1e-6 * max(1.0, np.abs(r.tensions_n).max()))
    if r.feasible:
        assert r.residual_n < 1e-9
        assert np.all(r.tensions_n >= TLIM[0] - 1e-9) and TLIM[0] > 0
        assert np.all(r.tensions_n <= TLIM[1] + 1e-9)
    else:
        assert r.reason in ("singular", "negative", "slack", "over_limit")


def test_infeasible_state_is_reported_not_clamped():
    # payload far outside the anchor triangle: one cable would have to push
    A = np.array([0.0, 0.0, 2.0])
    P = np.array([[1.0, 1.0, 6.0], [2.0, -1.0, 6.0], [3.0, 0.5, 6.0]])
    r = st.tensions(P, A[None, :], MASS, TLIM)
    assert not r.feasible and r.reason == "negative"
    assert np.min(r.tensions_n) < 0  # the equilibrium solution, not a clamped one
    assert r.residual_n < 1e-9


def test_slack_and_over_limit_and_singular_reasons():
    A = np.array([0.0, 0.0, 2.0])
    # nearly horizontal cables: huge tensions
    P = ends_from_angles(A, np.radians([90, 210, 330]), np.radians([3.0, 3.0, 3.0]))
    assert st.tensions(P, A[None, :], MASS, TLIM).reason == "over_limit"
    # very light payload: tensions below T_min
    assert st.tensions(ends_from_angles(A, np.radians([90, 210, 330]), np.full(3, 1.2)), A[None, :], 0.5,
                       TLIM).reason == "slack"
    # three cables in one vertical plane: singular
    P = np.array([[0.0, 3.0, 6.0], [0.0, -3.0, 6.0], [0.0, 1.0, 6.5]])
    r = st.tensions(P, A[None, :], MASS, TLIM)
    assert r.reason == "singular" and not r.feasible


def test_batched_tensions_shapes():
    rng = np.random.default_rng(1)
    A = rng.uniform(-1, 1, size=(4, 5, 3)) + [0, 0, 2]
    P = ends_from_angles(A, rng.uniform(-np.pi, np.pi, (4, 5, 3)), rng.uniform(0.3, 1.4, (4, 5, 3)))
    r = st.tensions(P, A[..., None, :], MASS, TLIM, accel_mps2=np.zeros((4, 5, 3)))
    assert r.tensions_n.shape == (4, 5, 3) and r.feasible.shape == (4, 5) and r.residual_n.shape == (4, 5)
    one = st.tensions(P[1, 2], A[1, 2][None, :], MASS, TLIM)
    np.testing.assert_allclose(r.tensions_n[1, 2], one.tensions_n, rtol=1e-12)


def test_two_cable_planar_model():
    A = np.array([0.0, 1.0, 2.0])
    P = ends_from_angles(A, [np.pi / 2, -np.pi / 2], np.radians([40.0, 60.0]))  # plane x = 0
    r = st.tensions(P, A[None, :], MASS, TLIM)
    assert r.feasible and r.residual_n < 1e-12
    U = np.swapaxes(st.cable_directions(A[None, :], P)[0], -1, -2)
    np.testing.assert_allclose(U @ r.tensions_n, [0, 0, W], atol=1e-10)
    # a horizontal acceleration out of the cable plane cannot be balanced
    r2 = st.tensions(P, A[None, :], MASS, TLIM, accel_mps2=np.array([0.5, 0.0, 0.0]))
    assert not r2.feasible and r2.reason == "out_of_plane"
    np.testing.assert_allclose(r2.residual_n, MASS * 0.5, rtol=1e-9)
    # ... one inside it can
    assert st.tensions(P, A[None, :], MASS, TLIM, accel_mps2=np.array([0.0, 0.5, 0.0])).feasible


def _qp_reference(U, f, tmin, tmax):
    from scipy.optimize import minimize
    n = U.shape[1]
    C = np.eye(n) - 1.0 / n
    x0 = np.linalg.lstsq(U, f, rcond=None)[0]
    res = minimize(lambda t: t @ C @ t, x0, jac=lambda t: 2 * C @ t, method="SLSQP",
                   bounds=[(tmin, tmax)] * n, constraints=[{"type": "eq", "fun": lambda t: U @ t - f,
                                                            "jac": lambda t: U}],
                   options={"ftol": 1e-14, "maxiter": 500})
    return res


@settings(max_examples=60, deadline=None)
@given(hs.integers(4, 5), hs.integers(0, 10_000))
def test_least_variance_n4_n5_matches_a_reference_qp(n, seed):
    rng = np.random.default_rng(seed)
    A = np.array([0.0, 0.0, 2.0])
    psi = np.pi / 2 + 2 * np.pi * np.arange(n) / n + rng.normal(0, 0.5, n)
    P = ends_from_angles(A, psi, rng.uniform(0.2, 1.3, n))
    r = st.tensions(P, A[None, :], MASS, TLIM)
    U = np.swapaxes(st.cable_directions(A[None, :], P)[0], -1, -2)
    f = np.array([0.0, 0.0, W])
    C = np.eye(n) - 1.0 / n
    ref = _qp_reference(U, f, *TLIM)
    ref_ok = ref.success and np.abs(U @ ref.x - f).max() < 1e-6 and np.all(ref.x >= TLIM[0] - 1e-6) \
        and np.all(ref.x <= TLIM[1] + 1e-6)
    if r.feasible:
        assert r.residual_n < 1e-9
        assert np.all(r.tensions_n >= TLIM[0] - 1e-9) and np.all(r.tensions_n <= TLIM[1] + 1e-9)
        if ref_ok:  # exact QP optimum is no worse than SLSQP's
            assert r.tensions_n @ C @ r.tensions_n <= ref.x @ C @ ref.x + 1e-6 * (1 + ref.x @ C @ ref.x)
    else:
        assert not ref_ok  # no bounded solution exists: the reference QP fails too
        assert r.reason in ("negative", "slack", "over_limit", "singular")


def test_least_variance_is_equal_for_symmetric_n4_and_bounds_active_case():
    A = np.array([0.0, 0.0, 2.0])
    P = ends_from_angles(A, np.pi / 2 + np.pi / 2 * np.arange(4), np.full(4, 0.9))
    r = st.tensions(P, A[None, :], MASS, TLIM)
    np.testing.assert_allclose(r.tensions_n, W / (4 * np.sin(0.9)), rtol=1e-12)
    # asymmetric geometry where the unbounded least-variance solution violates T_min: bounded QP instead
    P = ends_from_angles(A, np.radians([90, 100, 200, 330]), np.radians([30, 80, 40, 40]))
    U = np.swapaxes(st.cable_directions(A[None, :], P)[0], -1, -2)
    T_unb, *_ = lumped.least_variance_unbounded(U[None], np.array([[0, 0, W]]))
    r = st.tensions(P, A[None, :], MASS, TLIM)
    if np.min(T_unb) < TLIM[0]:
        assert r.feasible and np.min(r.tensions_n) >= TLIM[0] - 1e-9 and r.residual_n < 1e-9


def test_permutation_and_horizontal_translation_invariance_of_tensions():
    rng = np.random.default_rng(7)
    for n in (2, 3, 4, 5):
        A = np.array([0.2, 0.1, 2.0])
        if n == 2:
            P = ends_from_angles(A, [0.4, 0.4 + np.pi], [0.7, 1.1])
        else:
            P = ends_from_angles(A, np.pi / 2 + 2 * np.pi * np.arange(n) / n + rng.normal(0, .2, n),
                                 rng.uniform(0.5, 1.2, n))
        r = st.tensions(P, A[None, :], MASS, TLIM)
        perm = rng.permutation(n)
        rp = st.tensions(P[perm], A[None, :], MASS, TLIM)
        np.testing.assert_allclose(rp.tensions_n, r.tensions_n[perm], rtol=1e-9, atol=1e-9)
        shift = np.array([3.0, -4.0, 0.0])
        rt = st.tensions(P + shift, (A + shift)[None, :], MASS, TLIM)
        np.testing.assert_allclose(rt.tensions_n, r.tensions_n, rtol=1e-9, atol=1e-9)


def test_bad_inputs():
    A = np.zeros((1, 3))
    P = ends_from_angles(np.zeros(3), [0, 2, 4], [1, 1, 1])
    with pytest.raises(ValueError, match="tension_limits_n"):
        st.tensions(P, A, MASS, (10.0, 5.0))
    with pytest.raises(ValueError, match="mass_kg"):
        st.tensions(P, A, -1.0, TLIM)
    with pytest.raises(ValueError, match="accel_mps2"):
        st.tensions(P, A, MASS, TLIM, accel_mps2=np.zeros(2))
    with pytest.raises(ValueError, match="need at least 2 cables"):
        st.tensions(P[:1], A, MASS, TLIM)


# ------------------------------------------------------------------ rigid body, virtual apex, forward statics
def test_rigid_body_wrench_lumped_and_virtual_apex():
    H = np.array([0.0, 1.0, 2.0])
    P = ends_from_angles(H + OFFSET, np.radians([90, 210, 330]), np.radians([55, 60, 65]))
    lumped = st.tensions(P, (H + OFFSET)[None, :], MASS, TLIM)
    rb = st.rigid_body_tensions(P, H, np.eye(3), np.tile(OFFSET, (3, 1)), MASS, [0.1, 0.1, 0.1], TLIM)
    # lumped attachment above the COM: the moment rows do not balance unless the COM hangs below it —
    # it does at zero orientation (offset is vertical), so the 6-row solve agrees with the 3-row solve
    np.testing.assert_allclose(rb.tensions_n, lumped.tensions_n, rtol=1e-9)
    assert rb.residual_n < 1e-9 and rb.feasible
    # distinct attachments on the top rim; virtual apex below the COM: moments balance identically
    rim = 0.15 * np.stack([np.cos(np.radians([90, 210, 330])), np.sin(np.radians([90, 210, 330])),
                           np.zeros(3)], axis=1) + OFFSET
    R = st.rotation_zyx([0.1, -0.05, 0.3])
    Pv = st.virtual_apex_ends(H, R, rim, L, apex_depth_m=1.0)
    B = H + rim @ R.T
    np.testing.assert_allclose(np.linalg.norm(Pv - B, axis=1), L, rtol=1e-12)
    inertia = st.cylinder_inertia(MASS, 0.15, 0.30)
    rv = st.rigid_body_tensions(Pv, H, R, rim, MASS, inertia, TLIM)
    assert rv.residual_n < 1e-9 and np.all(rv.tensions_n > 0)
    # a generic (non-apex) placement leaves a moment residual
    Pg = ends_from_angles(B, np.radians([90, 210, 330]), np.radians([40, 70, 55]))[np.arange(3), np.arange(3)]
    assert st.rigid_body_tensions(Pg, H, R, rim, MASS, inertia, TLIM).residual_n > 1e-3


def test_forward_statics_recovers_the_pose_of_placed_anchors():
    H = np.array([0.0, 2.0, 1.0])
    pl = st.place_anchors_problem(problem(), H)
    assert pl.feasible
    res = st.forward_statics(pl.ends_m, np.tile(OFFSET, (3, 1)), L, MASS, [0.1, 0.1, 0.1], TLIM,
                             initial_com_m=H + [0.2, -0.1, 0.3])
    assert res.success
    np.testing.assert_allclose(res.com_m, H, atol=1e-5)
    np.testing.assert_allclose(res.tensions.tensions_n, pl.tensions_n, rtol=1e-3)
    assert res.tensions.residual_n < 1e-3


def test_forward_statics_of_virtual_apex_is_the_level_pose():
    H = np.array([0.5, 0.0, 2.0])
    rim = 0.15 * np.stack([np.cos(np.radians([90, 210, 330])), np.sin(np.radians([90, 210, 330])),
                           np.zeros(3)], axis=1) + OFFSET
    Pv = st.virtual_apex_ends(H, np.eye(3), rim, L, apex_depth_m=0.8)
    res = st.forward_statics(Pv, rim, L, MASS, st.cylinder_inertia(MASS, 0.15, 0.3), TLIM,
                             initial_com_m=H + [0.05, 0.05, 0.1], initial_euler_rad=[0.05, -0.05, 0.02])
    assert res.success
    np.testing.assert_allclose(res.com_m, H, atol=1e-4)
    np.testing.assert_allclose(res.euler_rad, 0.0, atol=1e-3)


# ------------------------------------------------------------------ anchor placement (spec §2.5)
def _check_placement(prob, pl, accel=None):
    """Every feasible placement satisfies every constraint exactly."""
    P, T = pl.ends_m[pl.feasible], pl.tensions_n[pl.feasible]
    A = pl.attachment_m[pl.feasible]
    if P.size == 0:
        return
    np.testing.assert_allclose(np.linalg.norm(P - A[:, None, :], axis=-1), L, rtol=1e-12)
    rho = np.linalg.norm(P - prob.shoulders_m, axis=-1)
    assert np.all(rho <= 5.0 * (1 - prob.reach_margin) + 1e-12) and np.all(rho >= 1.0 * (1 + prob.reach_margin))
    ik = kin.inverse_kinematics(P, prob.bases_m, prob.links_m,
                                prob.joint_limits_rad if prob.enforce_joint_limits else None)
    assert np.all(ik.any_valid)
    assert np.all(T >= TLIM[0] - 1e-9) and np.all(T <= TLIM[1] + 1e-9)
    assert np.all(pl.residual_n[pl.feasible] < 1e-9)
    iu, ju = np.triu_indices(prob.n, 1)
    assert np.all(np.linalg.norm(P[:, iu] - P[:, ju], axis=-1) >= prob.min_separation_m)
    assert np.all(P[..., 2] > A[:, None, 2])  # ends above the attachment
    r = st.tensions(P, A[:, None, :], MASS, TLIM, accel_mps2=accel)
    np.testing.assert_allclose(r.tensions_n, T, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("jl", [True, False])
def test_spec_key_values(jl):
    """Spec §2.5/§13: equal tensions at (0,2,1) and (0,−2,3) with Σ T u_z = m g; T_max reached near
    (3,−3,5). The equal-tension *level* (spec: 39.8 N, 42.7 N) depends on which of the flat set of
    least-variance configurations the solver returns; here it is only bounded (m g / 3 < T < T_max)."""
    prob = problem(enforce_joint_limits=jl)
    pts = np.array([[0.0, 2.0, 1.0], [0.0, -2.0, 3.0], [3.0, -3.0, 5.0]])
    pl = st.place_anchors_problem(prob, pts)
    assert np.all(pl.feasible)
    _check_placement(prob, pl)
    for i in (0, 1):
        T = pl.tensions_n[i]
        assert T.max() - T.min() < 1e-3 * T.mean()
        u = (pl.ends_m[i] - pl.attachment_m[i]) / L
        np.testing.assert_allclose(np.sum(T * u[:, 2]), 98.1, rtol=1e-9)
        assert W / 3 < T.mean() < TLIM[1]
    assert pl.tensions_n[2].max() > TLIM[1] - 0.1  # the tension limit is active near (3,−3,5)
    assert pl.objective[2] > 1e-4  # and equal tensions are out of reach there


def test_placement_batch_properties_and_infeasible_reasons():
    prob = problem()
    rng = np.random.default_rng(11)
    pts = rng.uniform([-3, -3, 0], [3, 3, 9], size=(120, 3))
    pl = st.place_anchors_problem(prob, pts)
    _check_placement(prob, pl)
    assert 0.3 < pl.feasible.mean() < 1.0
    assert np.all(pl.reason[pl.feasible] == "ok") and np.all(pl.reason[~pl.feasible] != "ok")
    high = st.place_anchors_problem(prob, np.array([0.0, 0.0, 8.8]))
    assert not high.feasible and high.reason in ("unreachable", "reach", "joint_limits")


def test_placement_with_acceleration_balances_the_dynamic_load():
    prob = problem()
    acc = np.array([0.8, -0.5, 1.0])
    pl = st.place_anchors_problem(prob, np.array([0.5, 0.5, 2.0]), accel_mps2=acc)
    assert pl.feasible
    _check_placement(prob, pl, accel=acc[None])
    u = (pl.ends_m - pl.attachment_m[None, :]) / L
    np.testing.assert_allclose(pl.tensions_n @ u, MASS * (acc + [0, 0, G]), atol=1e-9)


@pytest.mark.parametrize("n", [2, 4, 5])
def test_placement_other_team_sizes(n):
    prob = problem(n)
    pts = np.array([[0.0, 0.0, 2.0], [0.0, 1.0, 1.5], [0.5, -1.0, 3.0]])
    pl = st.place_anchors_problem(prob, pts)
    assert np.all(pl.feasible)
    _check_placement(prob, pl)
    if n == 2:  # both cables and gravity in one vertical plane
        d = pl.ends_m - pl.attachment_m[:, None, :]
        cross = d[:, 0, 0] * d[:, 1, 1] - d[:, 0, 1] * d[:, 1, 0]
        np.testing.assert_allclose(cross, 0.0, atol=1e-9)


def test_placement_invariant_under_relabelling_and_horizontal_translation():
    prob = problem()
    H = np.array([[0.5, 1.0, 2.0], [-1.0, -0.5, 3.0]])
    pl = st.place_anchors_problem(prob, H)
    perm = [2, 0, 1]
    pp = st.make_anchor_problem(BASES[perm], LINKS[perm], LIMITS[perm], L, MASS, TLIM, OFFSET)
    plp = st.place_anchors_problem(pp, H)
    np.testing.assert_allclose(plp.tensions_n, pl.tensions_n[:, perm], rtol=1e-5)
    np.testing.assert_allclose(plp.ends_m, pl.ends_m[:, perm], atol=1e-5)
    shift = np.array([7.0, -3.0, 0.0])
    pt = st.make_anchor_problem(BASES + shift, LINKS, LIMITS, L, MASS, TLIM, OFFSET)
    plt_ = st.place_anchors_problem(pt, H + shift)
    np.testing.assert_allclose(plt_.tensions_n, pl.tensions_n, rtol=1e-5)
    np.testing.assert_allclose(plt_.ends_m - shift, pl.ends_m, atol=1e-5)


def test_anchor_trajectory_is_continuous_and_feasible():
    prob = problem()
    s = np.linspace(0, 1, 25)[:, None]
    path = (1 - s) * np.array([0.0, 2.0, 1.0]) + s * np.array([0.0, -2.0, 3.0])
    acc = np.zeros_like(path)
    acc[:, 1] = np.sin(np.pi * s[:, 0])  # a smooth dynamic load as from a time law
    tr = st.place_anchors_along_problem(prob, path, acc)
    assert np.all(tr.feasible)
    for i in range(len(path)):
        _check_placement(prob, st.AnchorPlacement(*(a[i:i + 1] for a in (
            tr.ends_m, tr.tensions_n, tr.feasible, tr.reason_code, tr.objective, tr.attachment_m,
            tr.angles_rad, tr.residual_n))), accel=acc[i:i + 1])
    step_path = np.linalg.norm(np.diff(path, axis=0), axis=1).max()  # 0.19 m
    step_ends = np.linalg.norm(np.diff(tr.ends_m, axis=0), axis=-1).max()
    # warm start + continuity weight w_c = 0.1: no restart jumps (a fresh solve may land metres away);
    # where a robot slides along its joint-limit boundary its end moves faster than the payload
    assert step_ends < 4 * step_path


def test_analytic_jacobians_match_finite_differences():
    rng = np.random.default_rng(5)
    for n, level in ((2, False), (3, False), (4, False), (5, False), (2, True), (3, True), (5, True)):
        prob = problem(n, tension_target_n=45.0, level_weight=0.7) if level else problem(n)
        M = 20
        A = rng.uniform([-2, -2, 1], [2, 2, 4], (M, 3))
        acc = rng.normal(size=(M, 3)) * (n != 2)
        f = np.ascontiguousarray(st.load_vector(MASS, acc, G, (M,)))
        x = anchor_solver.default_x0(prob, A) + rng.normal(size=(M, anchor_model.n_vars(n))) * 0.2
        pf = anchor_solver.plane_azimuth(prob, f, x)
        P0, _, _, _ = anchor_model.ends_from_x(prob, x, A, pf)
        ctx = anchor_model.SampleContext(A, f, P0 + 0.1, anchor_model.best_branch(prob, P0), pf, x + 0.1, 1e-3)
        _, _, Jr, Jg = anchor_model.evaluate(prob, x, ctx, 0.1, jac=True)
        Jr2, Jg2 = anchor_model.jacobians_fd(prob, x, ctx, 0.1)
        assert np.abs(Jr - Jr2).max() < 1e-5 * max(1.0, np.abs(Jr2).max())
        assert np.abs(Jg - Jg2).max() < 1e-5 * max(1.0, np.abs(Jg2).max())


def test_bad_anchor_inputs():
    with pytest.raises(ValueError, match="reach_margin"):
        problem(reach_margin=0.7)
    with pytest.raises(ValueError, match="attachment_offset_m"):
        st.make_anchor_problem(BASES, LINKS, LIMITS, L, MASS, TLIM, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="position_m"):
        st.place_anchors_problem(problem(), np.zeros(2))
    with pytest.raises(ValueError, match="continuity_weight"):
        st.place_anchors_problem(problem(), np.zeros(3), continuity_weight=-1)


def test_rig_wrappers_with_paper_sim():
    config = pytest.importorskip("mcss_core.config")
    rig = config.load_rig("paper_sim")
    prob = st.anchor_problem_from_rig(rig)
    np.testing.assert_allclose(prob.attachment_offset_m, OFFSET)
    pl = st.place_anchors_rig(rig, np.array([0.0, 2.0, 1.0]))
    assert pl.feasible
    r = st.tensions_rig(rig, pl.ends_m, np.array([0.0, 2.0, 1.0]))
    np.testing.assert_allclose(r.tensions_n, pl.tensions_n, rtol=1e-12)
    four = st.place_anchors_rig(rig.with_robot_count(4), np.array([0.0, 0.0, 2.0]))
    assert four.feasible and four.ends_m.shape == (4, 3)


@settings(max_examples=25, deadline=None)
@given(hs.floats(-1.5, 1.5), hs.floats(-1.5, 1.5), hs.floats(1.0, 3.5), hs.floats(38.0, 60.0))
def test_the_level_term_puts_the_formation_at_the_target(x, y, z, target):
    """Spec §15.1: Var(T)/T̄² is blind to the level; with the level term a from-scratch placement has equal
    tensions at the target level wherever that is feasible, and the drop h is the one of T̄ = m g L/(n h)."""
    prob = problem(tension_target_n=target, level_weight=1.0)
    pl = st.place_anchors_problem(prob, np.array([x, y, z]))
    assume(bool(pl.feasible))
    T = pl.tensions_n
    # 2 %: at the domain's corners a reach constraint binds and holds the level a little off the target
    # (seen: 38.48 N for 38 N at (1.5, 1.5, 3.0)); the drift the term prevents is tens of percent
    assert abs(T.mean() - target) < 0.02 * target
    assert T.std() < 0.01 * target
    h = pl.ends_m[:, 2] - pl.attachment_m[2]
    np.testing.assert_allclose(T.mean(), MASS * G * L / (3 * h.mean()), rtol=0.02)
