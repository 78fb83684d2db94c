"""Tests of mcss_core.stability (spec §5.5 Eq. 13, §2.5 stability map)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from mcss_core import stability as sb
from mcss_core import statics as st

S3 = np.sqrt(3.0)
BASES = np.array([[0.0, 5.0, 0.0], [-2.5 * S3, -2.5, 0.0], [2.5 * S3, -2.5, 0.0]])
LINKS = np.tile([4.0, 3.0, 2.0], (3, 1))
LIMITS = np.tile([[-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, 0.0]], (3, 1, 1))
TLIM = (5.0, 100.0)
OFFSET = np.array([0.0, 0.0, 0.15])


def prob(**kw):
    return st.make_anchor_problem(BASES, LINKS, LIMITS, 5.0, 10.0, TLIM, OFFSET, **kw)


def sym_ends(A, beta, n=3, L=5.0):
    psi = np.pi / 2 + 2 * np.pi * np.arange(n) / n
    return A + L * np.stack([np.cos(beta) * np.cos(psi), np.cos(beta) * np.sin(psi), np.full(n, np.sin(beta))], 1)


def test_symmetric_configuration_components():
    H = np.array([0.0, 0.0, 2.0])
    beta = np.radians(45.0)
    P = sym_ends(H, beta)
    T = np.full(3, 52.5)  # mid-range
    r = sb.stability_factor(H, P, T, TLIM)
    assert r.lambda_p == pytest.approx(1.0)  # payload at the anchor centroid
    # face through u_i, u_j of a symmetric cone: tilt of the vertical to the face = 90° − atan(2 tan β)
    phi = np.pi / 2 - np.arctan(2 * np.tan(beta))
    assert r.lambda_q == pytest.approx(min(phi / np.radians(30.0), 1.0))
    assert r.tau_p == pytest.approx(1.0) and r.tau_q == pytest.approx(1.0)
    assert r.sc == pytest.approx((0.5 + 0.5 * r.lambda_q) * 1.0)
    assert r.feasible


def test_cone_margin_narrow_cone_and_outside():
    H = np.zeros(3)
    steep = sb.cone_margin_rad((sym_ends(H, np.radians(85.0)) - H) / 5.0)
    wide = sb.cone_margin_rad((sym_ends(H, np.radians(20.0)) - H) / 5.0)
    assert 0 < steep < wide
    tilted = np.array([[1.0, 0.2, 1.0], [1.0, -0.2, 1.0], [2.0, 0.0, 1.0]])
    assert sb.cone_margin_rad(tilted / np.linalg.norm(tilted, axis=1, keepdims=True)) < 0  # vertical outside


def test_sc_zero_when_payload_projection_leaves_the_polygon():
    A = np.array([0.0, 0.0, 2.0])
    P = np.array([[1.0, 1.0, 6.0], [2.0, -1.0, 6.0], [3.0, 0.5, 6.0]])
    tr = st.tensions(P, A[None, :], 10.0, TLIM)
    assert np.min(tr.tensions_n) < 0
    r = sb.stability_factor(A, P, tr.tensions_n, TLIM)
    assert r.lambda_p == 0.0 and r.lambda_q == 0.0 and r.tau_q == 0.0
    assert r.sc == 0.0 and not r.feasible
    raw = sb.stability_factor(A, P, tr.tensions_n, TLIM, zero_if_infeasible=False)
    assert raw.sc == 0.0  # the formula itself vanishes there


def test_sc_zero_when_tension_over_limit():
    H = np.zeros(3)
    P = sym_ends(H, np.radians(45.0))
    r = sb.stability_factor(H, P, np.array([50.0, 60.0, 101.0]), TLIM)
    assert r.tau_p == 0.0 and r.sc == 0.0 and not r.feasible
    r2 = sb.stability_factor(H, P, np.array([50.0, 60.0, 100.0]), TLIM)
    assert r2.sc > 0 and r2.tau_p == 0.0  # at the limit: feasible, tension margin zero


@settings(max_examples=150, deadline=None)
@given(hs.integers(2, 5), hs.integers(0, 100_000))
def test_sc_in_unit_interval_random_states(n, seed):
    rng = np.random.default_rng(seed)
    H = rng.uniform(-2, 2, size=(20, 3))
    psi = rng.uniform(-np.pi, np.pi, size=(20, n))
    beta = rng.uniform(0.05, 1.5, size=(20, n))
    P = H[:, None, :] + 5 * np.stack([np.cos(beta) * np.cos(psi), np.cos(beta) * np.sin(psi), np.sin(beta)], -1)
    T = rng.uniform(-20, 120, size=(20, n))
    for zero in (True, False):
        r = sb.stability_factor(H, P, T, TLIM, zero_if_infeasible=zero)
        for v in (r.sc, r.lambda_p, r.lambda_q, r.tau_p, r.tau_q):
            assert np.all((v >= 0) & (v <= 1))


def test_signed_distance_to_hull_square():
    V = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [1.0, 1.0]])  # interior point too
    pts = np.array([[1.0, 1.0], [0.5, 1.0], [3.0, 1.0], [3.0, 3.0]])
    d = sb.signed_distance_to_hull(pts, np.broadcast_to(V, (4, 5, 2)))
    np.testing.assert_allclose(d, [1.0, 0.5, -1.0, -np.sqrt(2.0)], atol=1e-12)


def test_two_robot_design_choice():
    H = np.array([0.0, 0.0, 2.0])
    P = np.array([[0.0, 3.0, 5.0], [0.0, -3.0, 5.0]])
    r = sb.stability_factor(H, P, np.array([60.0, 60.0]), TLIM)
    assert r.lambda_p == pytest.approx(1.0) and r.lambda_q > 0 and r.feasible
    r_end = sb.stability_factor(np.array([0.0, 3.5, 2.0]), P, np.array([60.0, 60.0]), TLIM)
    assert r_end.sc == 0.0


def test_invariance_permutation_translation():
    rng = np.random.default_rng(2)
    H = np.array([0.3, -0.4, 2.0])
    P = sym_ends(H, np.radians(50.0), n=4) + rng.normal(0, 0.2, (4, 3))
    T = np.array([40.0, 45.0, 50.0, 42.0])
    r = sb.stability_factor(H, P, T, TLIM)
    perm = [3, 1, 0, 2]
    rp = sb.stability_factor(H, P[perm], T[perm], TLIM)
    shift = np.array([5.0, -2.0, 0.0])
    rt = sb.stability_factor(H + shift, P + shift, T, TLIM)
    for a in (rp, rt):
        np.testing.assert_allclose([a.sc, a.lambda_p, a.lambda_q, a.tau_p, a.tau_q],
                                   [r.sc, r.lambda_p, r.lambda_q, r.tau_p, r.tau_q], atol=1e-12)


def test_bad_inputs():
    H = np.zeros(3)
    P = sym_ends(H, 0.8)
    with pytest.raises(ValueError, match="mu"):
        sb.stability_factor(H, P, np.full(3, 50.0), TLIM, mu=(0.7, 0.7))
    with pytest.raises(ValueError, match="tensions_n"):
        sb.stability_factor(H, P, np.full(2, 50.0), TLIM)
    with pytest.raises(ValueError, match="position_m"):
        sb.stability_factor(np.zeros(2), P, np.full(3, 50.0), TLIM)


# ------------------------------------------------------------------ stability map
@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    m = sb.build_stability_map(prob(), (-1.0, 1.0, 1.0), (0.0, 2.0, 2.0), spacing_m=0.5, cache_dir=cache)
    return m, cache


def test_map_grid_and_values(small_map):
    m, _ = small_map
    assert m.shape == (3, 3, 3)
    G = m.grid_points()
    np.testing.assert_allclose(G[0, 0, 0], [-1.0, 1.0, 1.0])
    np.testing.assert_allclose(G[-1, -1, -1], [0.0, 2.0, 2.0])
    # interpolation reproduces the stored values at grid points
    np.testing.assert_allclose(m.evaluate(G), m.sc, atol=1e-12)
    # stored S_c is the direct evaluation of the stored anchors
    f = m.feasible
    A = G + OFFSET
    r = sb.stability_factor(G[f], m.ends_m[f], m.tensions_n[f], TLIM, A[f])
    np.testing.assert_allclose(r.sc, m.sc[f], atol=1e-12)
    assert np.all(m.sc[~f] == 0.0)
    assert np.all((m.sc >= 0) & (m.sc <= 1))
    assert f.mean() > 0.5
    # stored anchors are feasible placements: exact equilibrium within limits
    tr = st.tensions(m.ends_m[f], A[f][:, None, :], 10.0, TLIM)
    assert np.all(tr.feasible)
    np.testing.assert_allclose(tr.tensions_n, m.tensions_n[f], rtol=1e-10)


def test_map_interpolation_close_to_direct_between_grid_points(small_map):
    m, _ = small_map
    rng = np.random.default_rng(4)
    pts = rng.uniform([-1.0, 1.0, 1.0], [0.0, 2.0, 2.0], size=(12, 3))
    interp = m.evaluate(pts, strict=True)
    direct = sb.direct_stability(prob(), pts, initial_ends_m=m.nearest_ends(pts)).sc
    ok = interp > 0
    assert ok.sum() >= 6
    # the least-variance anchors are not unique (flat optimum), so the direct value depends on the
    # configuration the solver reaches; the map is close on average and never far off
    err = np.abs(interp[ok] - direct[ok])
    assert err.mean() < 0.05 and err.max() < 0.15


def test_map_outside_is_zero_and_cache_roundtrip(small_map, tmp_path):
    m, cache = small_map
    assert np.all(m.evaluate(np.array([[5.0, 5.0, 5.0], [-1.0, 1.0, 0.5]])) == 0.0)
    again = sb.build_stability_map(prob(), (-1.0, 1.0, 1.0), (0.0, 2.0, 2.0), spacing_m=0.5, cache_dir=cache)
    assert again.key == m.key and again.build_seconds == m.build_seconds  # loaded, not rebuilt
    np.testing.assert_array_equal(again.sc, m.sc)
    np.testing.assert_array_equal(again.ends_m, m.ends_m)
    other = sb.map_key(st.make_anchor_problem(BASES, LINKS, LIMITS, 5.0, 11.0, TLIM, OFFSET),
                       (-1.0, 1.0, 1.0), (0.0, 2.0, 2.0), 0.5, (0.5, 0.5), (0.5, 0.5), sb.DEFAULT_PHI_REF_RAD)
    assert other != m.key
    p = tmp_path / "m.npz"
    m.save(p)
    np.testing.assert_array_equal(sb.StabilityMap.load(p).feasible, m.feasible)


def test_map_default_cache_dir_from_env(monkeypatch, tmp_path):
    monkeypatch.setenv("MCSS_CACHE_DIR", str(tmp_path / "c"))
    assert sb.default_cache_dir() == tmp_path / "c"


def test_map_for_rig_paper_sim(tmp_path):
    config = pytest.importorskip("mcss_core.config")
    rig = config.load_rig("paper_sim")
    m = sb.stability_map_for_rig(rig, workspace_min_m=(0.0, 1.5, 0.5), workspace_max_m=(0.5, 2.0, 1.0),
                                 spacing_m=0.5, cache_dir=tmp_path)
    assert m.shape == (2, 2, 2) and np.all(m.feasible)
    v = m.evaluate(np.array([0.0, 2.0, 1.0]))
    assert 0.3 < v <= 1.0
