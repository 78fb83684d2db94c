"""The coordinator's command law (issue 17, points 3 and 4): a C² spline through time-stamped setpoints
that reproduces cubics exactly and passes the setpoints, and the servo feed-forward that makes a second-
order servo follow a motion instead of trailing it; plus the offline pieces that keep plans followable
(offset bases at rest at the ends, no base joint through its ±π stop). No ROS."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_control.coordination.interpolation import SPLINE_LOOKAHEAD, ServoModel, SplineCommandLaw
from mcss_control.coordination.sampling import offset_basis

coeffs = st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4)


@settings(max_examples=40, deadline=None)
@given(coeffs, st.floats(0.0, 1.0), st.floats(0.05, 0.2))
def test_the_spline_reproduces_a_cubic_exactly(c, t0, period):
    """Setpoints sampled from a cubic: the curve, its speed and acceleration are the cubic's wherever the
    setpoints reach SPLINE_LOOKAHEAD periods beyond (the prefilter and the B-spline are exact for cubics)."""
    f = np.polynomial.Polynomial(c)
    law = SplineCommandLaw(period)
    for i in range(-6, 30):
        law.push(t0 + i * period, np.array([f(t0 + i * period)]))
    for t in np.linspace(t0, t0 + (29 - SPLINE_LOOKAHEAD) * period, 37):
        q, qd, qdd = law.evaluate(t)
        assert q[0] == pytest.approx(f(t), abs=1e-9)
        assert qd[0] == pytest.approx(f.deriv()(t), abs=1e-8)
        assert qdd[0] == pytest.approx(f.deriv(2)(t), abs=1e-6)


def test_the_spline_passes_the_setpoints_of_a_smooth_motion_and_holds_at_the_ends():
    """A sine sampled every 0.1 s: the curve within O(Δt⁴ q⁗) of it at every setpoint; before the first
    and after the last setpoint (a motion starts and ends at rest) it holds them."""
    law = SplineCommandLaw(0.1)
    t = np.arange(0.0, 6.0 + 1e-9, 0.1)
    q = 0.3 * np.sin(2.0 * t)[:, None] * np.ones((1, 3))
    for ti, qi in zip(t, q):
        law.push(ti, qi)
    err = max(abs(law.evaluate(ti)[0][0] - qi[0]) for ti, qi in zip(t[3:-3], q[3:-3]))
    assert err < 0.3 * 16 * 0.1 ** 4  # q⁗ = 0.3·16
    np.testing.assert_allclose(law.evaluate(-1.0)[0], q[0])
    np.testing.assert_allclose(law.evaluate(10.0)[0], q[-1])
    assert np.allclose(law.evaluate(10.0)[1], 0.0) and np.allclose(law.evaluate(-1.0)[2], 0.0)


def test_setpoints_must_come_one_period_apart():
    law = SplineCommandLaw(0.1)
    law.push(0.0, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="t_s"):
        law.push(0.25, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="q"):
        law.push(0.1, [0.0, 0.0])
    with pytest.raises(ValueError, match="no setpoint"):
        SplineCommandLaw(0.1).evaluate(0.0)
    with pytest.raises(ValueError, match="natural_frequency_radps"):
        ServoModel(0.0)


def _servo_run(model, plant_omega, zeta, law, t_end, h=1e-3, hold=0.02):
    """A second-order servo q̈ = ω²(q* − q) − 2ζω q̇ (exact enough at 1 ms), its command held ``hold`` s."""
    q = law.evaluate(0.0)[0].copy()
    v = np.zeros_like(q)
    out = []
    cmd = law.command(0.0)
    for i in range(int(round(t_end / h))):
        t = i * h
        if i % int(round(hold / h)) == 0:
            cmd = law.command(t)
        a = plant_omega ** 2 * (cmd - q) - 2 * zeta * plant_omega * v
        v = v + h * a
        q = q + h * v
        out.append((t + h, q.copy()))
    return out


@pytest.mark.parametrize("scale", [1.0, 0.9, 1.1])
def test_the_feedforward_makes_the_servo_follow_the_motion(scale):
    """The command q + (2ζ/ω_n) q̇ + q̈/ω_n², held 20 ms (evaluated half a hold ahead): the servo follows a
    smooth joint motion to a fraction of what it trails without feed-forward (2ζ/ω_n · q̇, 0.5 s of
    motion at ω_n 4); with the plant's ω_n 10 % off the model the residual is about |1 − 1/s| of it."""
    model = ServoModel(4.0, 1.0)
    period = 0.1
    t = np.arange(0.0, 12.0 + 1e-9, period)
    s = np.clip(t / 10.0, 0.0, 1.0)
    qref = (0.4 * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5))[:, None]
    with_ff = SplineCommandLaw(period, model, lead_s=0.01)
    without = SplineCommandLaw(period, None, lead_s=0.01)
    for ti, qi in zip(t, qref):
        with_ff.push(ti, qi)
        without.push(ti, qi)
    errs = {}
    for name, law in (("ff", with_ff), ("plain", without)):
        run = _servo_run(model, scale * 4.0, 1.0, law, 12.0)
        errs[name] = max(abs(q[0] - with_ff.evaluate(tt)[0][0]) for tt, q in run)
    v_max = 0.4 * 1.875 / 10.0
    print(f"\nplant ω_n ×{scale}: tracking error with feed-forward {errs['ff'] * 1e3:.3f} mrad, without "
          f"{errs['plain'] * 1e3:.2f} mrad (ramp lag 2ζ/ω·v {0.5 * v_max * 1e3:.2f} mrad)")
    assert errs["plain"] > 0.8 * 0.5 * v_max
    if scale == 1.0:
        assert errs["ff"] < 0.01 * errs["plain"]
    else:
        assert errs["ff"] < 1.5 * abs(1.0 - 1.0 / scale) * errs["plain"]


@pytest.mark.parametrize("end_order", [1, 2])
def test_offset_bases_vanish_at_the_ends_and_at_order_2_start_at_rest(end_order):
    phi = offset_basis(101, 4, end_order)
    assert phi.shape == (101, 4)
    assert np.all(phi[0] == 0.0) and np.all(phi[-1] == 0.0)
    # near the start a basis grows like u (order 1: a slope there) or like u² (order 2: at rest)
    k = int(np.argmax(phi[5]))
    ratio = phi[2, k] / phi[1, k]
    assert ratio == pytest.approx(4.0 if end_order == 2 else 2.0, rel=0.05)
