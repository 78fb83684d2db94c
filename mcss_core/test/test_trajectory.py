"""Tests for mcss_core.trajectory (spec §4.3 time law and derivatives, §10.8 metrics)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import savgol_filter

from mcss_core.timelaw import TrapezoidalProfile
from mcss_core.trajectory import (
    Trajectory,
    average_curvature_radius_m,
    finite_derivative,
    mean_average_curvature_radius_m,
    menger_curvature,
    path_length_m,
    savgol_smooth,
    time_parametrise,
)


def quadratic_trajectory(t):
    # p(t) = p0 + v0 t + a t^2 / 2 with a = (2, 0, -1)
    return np.stack([t * t, 3.0 * t + 1.0, 2.0 - 0.5 * t * t], axis=1)


# ---------------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("t, p, field", [
    ([0.0, 0.1, 0.1], np.zeros((3, 3)), "strictly increasing"),
    ([0.0, 0.2, 0.1], np.zeros((3, 3)), "strictly increasing"),
    ([0.0, np.nan, 0.3], np.zeros((3, 3)), "t_s"),
    ([0.0, 0.1, 0.2], np.zeros((2, 3)), "positions_m"),
    ([0.0, 0.1, 0.2], np.zeros((3, 2)), "positions_m"),
    ([0.0, 0.1, 0.2], np.full((3, 3), np.inf), "positions_m"),
    ([], np.zeros((0, 3)), "t_s"),
])
def test_trajectory_validation(t, p, field):
    with pytest.raises(ValueError, match=field):
        Trajectory(np.asarray(t, float), p)


def test_trajectory_is_immutable_copy():
    t = np.array([0.0, 1.0, 2.0])
    p = np.zeros((3, 3))
    tr = Trajectory(t, p)
    t[0] = -5.0
    assert tr.t_s[0] == 0.0
    with pytest.raises(ValueError):
        tr.positions_m[0, 0] = 1.0


# ---------------------------------------------------------------------------------------------------
# derivatives (spec §4.3)
# ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("smooth", [True, False])
def test_quadratic_gives_constant_acceleration(smooth):
    t = np.arange(0.0, 3.0 + 1e-9, 0.1)
    tr = Trajectory(t, quadratic_trajectory(t))
    v = tr.velocities_mps(smooth=smooth)
    a = tr.accelerations_mps2(smooth=smooth)
    j = tr.jerks_mps3(smooth=smooth)
    np.testing.assert_allclose(v, np.stack([2 * t, np.full_like(t, 3.0), -t], 1), atol=1e-9)
    np.testing.assert_allclose(a, np.tile([2.0, 0.0, -1.0], (t.size, 1)), atol=1e-8)
    np.testing.assert_allclose(j, 0.0, atol=1e-6)


def test_quadratic_on_non_uniform_times():
    # time_parametrise produces a shorter final step; the filter works in t, so quadratics pass exactly
    t = np.concatenate([np.arange(0.0, 2.0, 0.1), [2.03]])
    tr = Trajectory(t, quadratic_trajectory(t))
    np.testing.assert_allclose(tr.accelerations_mps2(), np.tile([2.0, 0.0, -1.0], (t.size, 1)), atol=1e-7)


def test_savgol_matches_scipy_on_uniform_samples():
    rng = np.random.default_rng(0)
    t = 0.1 * np.arange(40)
    y = rng.normal(size=(40, 3))
    for window, order in [(5, 2), (5, 3), (7, 2)]:
        np.testing.assert_allclose(savgol_smooth(t, y, window, order),
                                   savgol_filter(y, window, order, axis=0, mode="interp"), atol=1e-12)


def test_savgol_small_inputs_and_validation():
    t = np.array([0.0, 0.1, 0.2])
    y = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 5.0], [0.5, 0.5, 0.5]])
    np.testing.assert_allclose(savgol_smooth(t, y), y)        # 3 samples, order 2: interpolation
    with pytest.raises(ValueError, match="polyorder"):
        savgol_smooth(t, y, window=3, polyorder=3)
    with pytest.raises(ValueError, match="window"):
        savgol_smooth(t, y, window=0)
    with pytest.raises(ValueError, match="t_s"):
        finite_derivative(t[:1], y[:1])


def test_smoothing_reduces_noise():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 10.0, 0.1)
    clean = quadratic_trajectory(t)
    noisy = clean + rng.normal(scale=1e-3, size=clean.shape)
    tr = Trajectory(t, noisy)
    err_s = np.abs(tr.velocities_mps(smooth=True) - np.stack([2 * t, np.full_like(t, 3.0), -t], 1))[5:-5]
    err_r = np.abs(tr.velocities_mps(smooth=False) - np.stack([2 * t, np.full_like(t, 3.0), -t], 1))[5:-5]
    assert err_s.mean() < err_r.mean()


# ---------------------------------------------------------------------------------------------------
# resampling, length
# ---------------------------------------------------------------------------------------------------

def test_length_and_resample():
    p = np.array([[0.0, 0, 0], [3.0, 0, 0], [3.0, 4.0, 0]])
    tr = Trajectory(np.array([0.0, 1.0, 2.0]), p)
    assert tr.length_m == pytest.approx(7.0)
    assert path_length_m(p) == pytest.approx(7.0)
    r = tr.resample(dt_s=0.3)
    assert r.t_s[0] == 0.0 and r.t_s[-1] == 2.0
    np.testing.assert_allclose(np.diff(r.t_s)[:-1], 0.3)
    np.testing.assert_allclose(r.positions_m[-1], p[-1])
    np.testing.assert_allclose(tr.position_at(1.5), [3.0, 2.0, 0.0])
    with pytest.raises(ValueError, match="t_s"):
        tr.position_at(2.5)
    with pytest.raises(ValueError, match="exactly one"):
        tr.resample()


def test_cubic_resample_reproduces_cubic_polynomial():
    t = np.linspace(0.0, 2.0, 9)
    f = lambda s: np.stack([s ** 3 - s, 2 * s ** 2, np.sin(0 * s) + 1.0], 1)  # noqa: E731
    tr = Trajectory(t, f(t))
    times = np.linspace(0.0, 2.0, 37)
    np.testing.assert_allclose(tr.resample(times_s=times, method="cubic").positions_m, f(times), atol=1e-12)
    lin = tr.resample(times_s=times, method="linear").positions_m
    assert np.abs(lin - f(times)).max() > 1e-3     # linear interpolation is not exact for a cubic


# ---------------------------------------------------------------------------------------------------
# curvature (spec §10.8)
# ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("radius", [0.5, 3.0, 9.5])
def test_curvature_radius_of_circle(radius):
    th = np.linspace(0.0, 1.5 * np.pi, 200)
    pts = np.stack([radius * np.cos(th) + 1.0, radius * np.sin(th) - 2.0, np.full_like(th, 4.0)], 1)
    np.testing.assert_allclose(1.0 / menger_curvature(pts), radius, rtol=1e-9)
    assert average_curvature_radius_m(pts) == pytest.approx(radius, rel=1e-9)
    tr = Trajectory(np.arange(th.size) * 0.1, pts)
    assert tr.average_curvature_radius_m() == pytest.approx(radius, rel=1e-9)


def test_curvature_cap_and_degenerate_cases():
    th = np.linspace(0.0, 0.5, 50)
    big = np.stack([20.0 * np.cos(th), 20.0 * np.sin(th), 0 * th], 1)
    assert average_curvature_radius_m(big) == pytest.approx(10.0)                 # capped
    assert average_curvature_radius_m(big, cap_m=50.0) == pytest.approx(20.0, rel=1e-6)
    line = np.stack([np.linspace(0, 1, 10)] * 3, 1)
    assert average_curvature_radius_m(line) == pytest.approx(10.0)                # straight -> cap
    still = np.zeros((5, 3))
    assert np.isnan(average_curvature_radius_m(still))                           # undefined
    with pytest.raises(ValueError, match="points"):
        menger_curvature(line[:2])
    small = np.stack([1.0 * np.cos(th * 6), 1.0 * np.sin(th * 6), 0 * th], 1)
    assert mean_average_curvature_radius_m([big, small, line]) == pytest.approx((10.0 + 1.0 + 10.0) / 3)
    assert mean_average_curvature_radius_m(np.stack([small, small])) == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------------
# time law (spec §4.3)
# ---------------------------------------------------------------------------------------------------

def test_time_parametrise_trapezoid_on_straight_path():
    path = np.array([[0.0, 2.0, 1.0], [0.0, -2.0, 3.0]])
    L = np.sqrt(16.0 + 4.0)
    v, a, dt = 0.3, 0.5, 0.1
    tr = time_parametrise(path, v, a, dt)
    T = 2 * v / a + (L - v * v / a) / v
    assert tr.t_s[-1] == pytest.approx(T)
    np.testing.assert_array_equal(tr.positions_m[0], path[0])
    np.testing.assert_array_equal(tr.positions_m[-1], path[-1])      # a sample exactly at the end
    np.testing.assert_allclose(np.diff(tr.t_s)[:-1], dt)
    assert np.diff(tr.t_s)[-1] <= dt + 1e-12
    # finite differences of the samples respect v_nom and a_max (chords never exceed arcs)
    step = np.linalg.norm(np.diff(tr.positions_m, axis=0), axis=1)
    speed = step / np.diff(tr.t_s)
    assert speed.max() <= v + 1e-9
    assert speed.max() == pytest.approx(v, abs=1e-9)                  # cruise reached
    accel = np.diff(speed[:-1]) / dt                                  # uniform part only
    assert np.abs(accel).max() <= a + 1e-9
    np.testing.assert_allclose(tr.length_m, L, rtol=1e-12)
    # the unsmoothed derivative of the trajectory agrees
    assert np.linalg.norm(tr.velocities_mps(smooth=False), axis=1).max() <= v + 1e-9


def test_time_parametrise_triangular_profile_when_short():
    path = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]])
    v, a = 0.3, 0.5
    tr = time_parametrise(path, v, a, 0.1)
    prof = TrapezoidalProfile(0.1, v, a)
    assert prof.peak_speed_mps == pytest.approx(np.sqrt(a * 0.1)) and prof.peak_speed_mps < v
    assert tr.t_s[-1] == pytest.approx(2.0 * np.sqrt(0.1 / a))
    np.testing.assert_array_equal(tr.positions_m[-1], path[-1])
    speed = np.linalg.norm(np.diff(tr.positions_m, axis=0), axis=1) / np.diff(tr.t_s)
    assert speed.max() <= prof.peak_speed_mps + 1e-9


def test_time_parametrise_polyline_and_degenerate_paths():
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    tr = time_parametrise(path, 0.3, 0.5, 0.1, t0_s=5.0)
    assert tr.t_s[0] == 5.0
    np.testing.assert_array_equal(tr.positions_m[-1], path[-1])
    # every sample lies on the polyline
    p = tr.positions_m
    on_first = (np.abs(p[:, 1]) < 1e-12) & (p[:, 0] <= 1.0 + 1e-12)
    on_second = np.abs(p[:, 0] - 1.0) < 1e-12
    assert np.all(on_first | on_second)
    single = time_parametrise(np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]), 0.3, 0.5)
    assert single.n_samples == 1 and single.duration_s == 0.0
    with pytest.raises(ValueError, match="v_nom_mps"):
        time_parametrise(path, 0.0, 0.5)
    with pytest.raises(ValueError, match="a_max_mps2"):
        time_parametrise(path, 0.3, -1.0)
    with pytest.raises(ValueError, match="path_points"):
        time_parametrise(path[:, :2], 0.3, 0.5)


@settings(max_examples=60, deadline=None)
@given(length=st.floats(0.001, 20.0), v=st.floats(0.01, 2.0), a=st.floats(0.01, 3.0))
def test_trapezoidal_profile_properties(length, v, a):
    prof = TrapezoidalProfile(length, v, a)
    t = np.linspace(0.0, prof.duration_s, 2001)
    s = prof.arc_length_at(t)
    assert s[0] == 0.0 and s[-1] == pytest.approx(length, rel=1e-9, abs=1e-12)
    assert np.all(np.diff(s) >= -1e-12)
    speed = prof.speed_at(t)
    assert speed.max() <= v * (1 + 1e-12)
    assert np.all(np.abs(np.diff(speed)) <= a * (t[1] - t[0]) * (1 + 1e-9) + 1e-15)
    # s is the integral of the speed: the trapezoid rule is exact on each linear piece of v(t) and off by
    # at most a·dt² in an interval holding one of the (at most 3) kinks
    dt = t[1] - t[0]
    steps = np.diff(s)
    exact_steps = 0.5 * (speed[1:] + speed[:-1]) * dt
    assert np.sum(np.abs(steps - exact_steps) > 1e-12 * (1 + length)) <= 3
    assert np.abs(steps - exact_steps).max() <= a * dt * dt + 1e-12 * (1 + length)
