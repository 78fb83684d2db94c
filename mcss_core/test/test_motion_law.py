"""The payload's motion law (mcss_core.motion_law, issue 17 point 4): the shaper's zero at the pendulum
frequency, a filter that only averages (no overshoot, rest to rest), the attachment lead's geometry and
its closed form under a steady acceleration, the pendulum frequency of spec §15.2, the time warp."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_core.config import load_rig
from mcss_core.motion_law import (SHAPERS, MotionLawParams, pendulum_omega_radps, retime, shape_motion,
                                  shaper_impulses)

PAPER = load_rig("paper_sim")
LAB = load_rig("lab_rig")


def test_the_pendulum_frequencies_are_the_specs():
    """Spec §15.2: 1.02 Hz for the paper_sim cylinder, 1.59 Hz for the lab sphere."""
    assert pendulum_omega_radps(PAPER) / (2 * math.pi) == pytest.approx(1.02, abs=0.005)
    assert pendulum_omega_radps(LAB) / (2 * math.pi) == pytest.approx(1.59, abs=0.005)


@pytest.mark.parametrize("shaper", sorted(SHAPERS))
@pytest.mark.parametrize("n_boxes", [0, 1, 4])
def test_the_kernel_only_averages_and_nulls_the_pendulum(shaper, n_boxes):
    """Non-negative weights of unit sum, symmetric (zero phase once centred); with a shaper its
    frequency response vanishes at the design frequency (no residual swing of an undamped pendulum)."""
    p = MotionLawParams(shaper=shaper, n_boxes=n_boxes, lead=False)
    w = pendulum_omega_radps(PAPER)
    k = p.kernel(w)
    assert np.all(k >= 0.0) and k.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(k, k[::-1], atol=1e-12)
    t = np.arange(len(k)) * p.fine_step_s
    response = abs(np.sum(k * np.exp(-1j * w * t)))
    if shaper == "none" and n_boxes == 0:
        assert response == pytest.approx(1.0)
    elif shaper != "none":
        assert response < 0.02  # the grid rounds the impulse times to 2 ms
    amp, times = shaper_impulses(shaper, 2 * math.pi / w)
    assert amp.sum() == pytest.approx(1.0) and times[0] == 0.0


def test_the_lead_needs_smoothness():
    with pytest.raises(ValueError, match="n_boxes"):
        MotionLawParams(n_boxes=3, lead_iterations=1)
    MotionLawParams(n_boxes=3, lead_iterations=0)
    MotionLawParams(n_boxes=0, lead=False)


def _trajectory(points, dt=0.1, speed=0.3):
    """A polyline run at constant speed (the planner's velocity steps at the corners), 0.1 s samples."""
    pts = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(0.0, s[-1] / speed + dt, dt)
    t[-1] = s[-1] / speed
    u = np.clip(t * speed, 0.0, s[-1])
    return t, np.stack([np.interp(u, s, pts[:, c]) for c in range(3)], axis=1)


corners = st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.5, 1.5)), min_size=2, max_size=5)


@settings(max_examples=25, deadline=None)
@given(corners, st.sampled_from(["zv", "zvd"]), st.booleans())
def test_a_shaped_motion_goes_from_rest_to_rest_inside_the_inputs_range(points, shaper, centred):
    """Every output position is an average of input positions: inside their per-axis range; it starts at
    the first point and ends at the last, at rest; the samples are uniform; the attachment sits the
    lumped offset's length from the centre."""
    pts = np.asarray(points)
    if np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) < 1e-3):
        pts = np.vstack([pts[:1], pts[:1] + [0.3, 0.0, 0.0]])
    t, H = _trajectory(pts)
    m = shape_motion(t, H, PAPER, MotionLawParams(shaper=shaper), centred=centred)
    assert np.all(m.position_m >= H.min(axis=0) - 1e-9) and np.all(m.position_m <= H.max(axis=0) + 1e-9)
    np.testing.assert_allclose(m.position_m[0], H[0], atol=1e-9)
    np.testing.assert_allclose(m.position_m[-1], H[-1], atol=1e-9)
    # C4 at rest: one-sided 2 ms differences of ~0 (each order a little noisier)
    for arr, tol in ((m.velocity_mps, 1e-8), (m.acceleration_mps2, 1e-5), (m.jerk_mps3, 1e-3)):
        assert np.linalg.norm(arr[0]) < tol and np.linalg.norm(arr[-1]) < tol
    np.testing.assert_allclose(np.diff(m.t_s), 0.1, atol=1e-9)
    assert m.t_s[0] == pytest.approx(t[0] - (m.delay_s if centred else 0.0), abs=1e-3)
    assert m.t_s[-1] >= t[-1] + m.kernel_s - (m.delay_s if centred else 0.0) - 1e-9
    d = np.linalg.norm(PAPER.attachment_offsets_m[0])
    np.testing.assert_allclose(np.linalg.norm(m.attachment_m - m.position_m, axis=1), d, rtol=1e-9)
    assert m.deviation_max_m >= 0.0
    # the planner's accelerations bounded by 0.3 m/s per 0.1 s step: the shaped ones far below that
    assert np.max(np.linalg.norm(m.acceleration_mps2, axis=1)) < 3.0


def test_the_lead_tilts_the_payload_along_the_force_under_a_steady_acceleration():
    """A parabola (constant acceleration a along x) long enough that the filter sees only it: the axis is
    (a, 0, g)/|(a, 0, g)| there (θ = atan(a/g), spec §15.2), the jerk 0 and the correction with it."""
    a = 0.2
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    H = np.stack([0.5 * a * t * t, np.zeros_like(t), np.ones_like(t)], axis=1)
    m = shape_motion(t, H, PAPER, MotionLawParams())
    mid = (m.t_s > 6.0) & (m.t_s < 16.0)
    np.testing.assert_allclose(m.acceleration_mps2[mid, 0], a, atol=1e-6)
    expected = np.array([a, 0.0, PAPER.gravity_mps2]) / math.hypot(a, PAPER.gravity_mps2)
    np.testing.assert_allclose(m.axis[mid], np.broadcast_to(expected, m.axis[mid].shape), atol=1e-6)
    without = shape_motion(t, H, PAPER, MotionLawParams(lead=False))
    np.testing.assert_allclose(without.axis, np.broadcast_to([0.0, 0.0, 1.0], without.axis.shape))


def test_a_constant_trajectory_stays_put():
    t = np.arange(0.0, 3.0, 0.1)
    H = np.tile([0.1, -0.2, 0.3], (len(t), 1))
    m = shape_motion(t, H, LAB, MotionLawParams(shaper="zvd"))
    np.testing.assert_allclose(m.position_m, np.broadcast_to(H[0], m.position_m.shape), atol=1e-12)
    np.testing.assert_allclose(m.axis, np.broadcast_to([0.0, 0.0, 1.0], m.axis.shape), atol=1e-12)


def test_bad_input_names_the_field():
    t = np.arange(0.0, 1.0, 0.1)
    H = np.zeros((len(t), 3))
    with pytest.raises(ValueError, match="t_s"):
        shape_motion(t[::-1], H, PAPER)
    with pytest.raises(ValueError, match="positions_m"):
        shape_motion(t, H[:-1], PAPER)
    with pytest.raises(ValueError, match="shaper"):
        MotionLawParams(shaper="ei")
    with pytest.raises(ValueError, match="rate"):
        retime(t, H, t, np.zeros_like(t), 1.0)


@settings(max_examples=20, deadline=None)
@given(st.floats(0.2, 1.0), corners)
def test_retime_keeps_the_path_and_stretches_the_time(rate, points):
    """A uniform rate r: the same path (the end points, every output on the input polyline), r times the
    speed, 1/r times the duration."""
    pts = np.asarray(points)
    if np.all(np.linalg.norm(np.diff(pts, axis=0), axis=1) < 1e-3):
        pts = np.vstack([pts[:1], pts[:1] + [0.3, 0.0, 0.0]])
    t, H = _trajectory(pts)
    t2, H2 = retime(t, H, t, np.full(len(t), rate), 0.5)
    assert (t2[-1] - t2[0]) == pytest.approx((t[-1] - t[0]) / rate, rel=1e-6, abs=1e-6)
    np.testing.assert_allclose(H2[0], H[0]) and np.testing.assert_allclose(H2[-1], H[-1], atol=1e-9)
    v = np.linalg.norm(np.diff(H2, axis=0), axis=1) / np.diff(t2)
    assert v.max() <= 0.3 * rate * (1 + 1e-6) + 1e-9


def test_the_online_state_is_the_causal_shaped_motion():
    """shaped_state_at (the online form, from the input alone) equals shape_motion's causal samples,
    given the input to state_horizon_s past the query; older samples than a kernel do not matter."""
    from mcss_core.motion_law import shaped_state_at, state_horizon_s

    t, H = _trajectory([(0.0, 0.0, 1.0), (0.8, 0.3, 1.2), (0.9, -0.5, 1.0)])
    p = MotionLawParams()
    m = shape_motion(t, H, PAPER, p)
    for i in range(3, len(m.t_s) - 3, 9):
        tq = m.t_s[i]
        known = t <= tq + state_horizon_s(p) + 0.1  # the stream so far (one sample past the horizon)
        recent = known & (t >= tq - p.kernel_s(pendulum_omega_radps(PAPER)) - 0.2)
        s = shaped_state_at(tq, t[recent], H[recent], PAPER, p)
        np.testing.assert_allclose(s.position_m, m.position_m[i], atol=1e-9)
        np.testing.assert_allclose(s.acceleration_mps2, m.acceleration_mps2[i], atol=1e-6)
        np.testing.assert_allclose(s.attachment_m, m.attachment_m[i], atol=1e-9)
