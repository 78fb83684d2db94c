"""Online coordination (mcss_control.coordination.online): per-setpoint ends, joints and tensions from equilibrium."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_core import kinematics as kin
from mcss_core import statics
from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode
from mcss_control.coordination import solve_configuration
from mcss_control.coordination.online import OnlineCoordinator, OnlineParams
from mcss_drivers.fake import initial_joints_for

SC = load_scenario("scenario1")
RIG = SC.rig


def seeded(params=None):
    c = OnlineCoordinator(RIG, params)
    c.seed_from_joints(initial_joints_for(RIG, SC.start_m))
    return c


def check_solution(sol, H, acc=(0.0, 0.0, 0.0)):
    assert sol.feasible, sol.reason
    np.testing.assert_allclose(kin.forward_kinematics_rig(RIG, sol.joints_rad), sol.ends_m, atol=1e-6)
    A = np.asarray(H) + RIG.attachment_offsets_m[0]
    tr = statics.tensions(sol.ends_m, A, RIG.object.mass_kg, RIG.tension_limits_n, np.asarray(acc), RIG.gravity_mps2)
    np.testing.assert_allclose(sol.tensions_n, tr.tensions_n, rtol=1e-9)
    lo, hi = RIG.tension_limits_n
    assert np.all(sol.tensions_n >= lo) and np.all(sol.tensions_n <= hi)
    # equilibrium: Σ T_k u_k = m (a − g)
    u = (sol.ends_m - A) / np.linalg.norm(sol.ends_m - A, axis=1, keepdims=True)
    f = statics.load_vector(RIG.object.mass_kg, np.asarray(acc), RIG.gravity_mps2)
    np.testing.assert_allclose(u.T @ sol.tensions_n, f, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(sol.ends_m - A, axis=1), RIG.cable.length_m, atol=1e-6)


def test_a_line_of_setpoints_is_continuous_and_in_equilibrium():
    c = seeded()
    pts = np.linspace([0.0, 2.0, 1.0], [0.0, 0.5, 1.8], 15)
    prev_q = c.joints_rad.copy()
    for H in pts:
        sol = c.solve(H, (0.0, 0.0, 0.0), 0.1)
        check_solution(sol, H)
        assert np.max(np.abs(sol.joints_rad - prev_q)) < 0.3  # ~0.1 m steps: no branch flip
        assert np.all(sol.max_speeds_radps >= c.params.min_speed_radps)
        prev_q = sol.joints_rad


def test_acceleration_enters_the_tensions():
    c = seeded()
    sol = c.solve(SC.start_m, (0.0, 0.0, 1.0), 0.1)
    check_solution(sol, SC.start_m, (0.0, 0.0, 1.0))
    assert np.sum(sol.tensions_n) > 98.1


def test_infeasible_setpoint_keeps_the_previous_solution():
    c = seeded()
    before = c.ends_m.copy()
    sol = c.solve((0.0, 0.0, 12.0), (0.0, 0.0, 0.0), 0.1)
    assert not sol.feasible
    assert sol.error_code in (ErrorCode.UNREACHABLE, ErrorCode.TENSION_INFEASIBLE)
    assert "no robot-end placement" in sol.reason
    np.testing.assert_array_equal(c.ends_m, before)


def test_bad_input_and_unseeded():
    c = OnlineCoordinator(RIG)
    assert c.solve(SC.start_m).error_code == ErrorCode.UNKNOWN
    c = seeded()
    sol = c.solve((0.0, float("nan"), 1.0))
    assert sol.error_code == ErrorCode.INVALID_GOAL and "position_m" in sol.reason
    assert "dt_s" in c.solve(SC.start_m, (0, 0, 0), -1.0).reason
    with pytest.raises(ValueError, match="speed_margin"):
        OnlineParams(speed_margin=0.0)
    with pytest.raises(ValueError, match="joints_rad"):
        c.seed_from_joints(np.zeros((2, 3)))


@settings(max_examples=15, deadline=None)
@given(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4), st.floats(-0.3, 0.3))
def test_feasible_solutions_are_physical(dx, dy, dz):
    c = seeded()
    H = np.asarray(SC.start_m) + [dx, dy, dz]
    sol = c.solve(H, (0.0, 0.0, 0.0), 0.1)
    if sol.feasible:
        check_solution(sol, H)
    else:
        assert sol.reason


def _mean_tension_along(c, legs, step_m=0.04):
    out = []
    for a, b in zip(legs[:-1], legs[1:]):
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = int(np.ceil(np.linalg.norm(b - a) / step_m))
        for i in range(1, n + 1):
            q0 = c.joints_rad.copy()
            sol = c.solve(a + (b - a) * i / n, (0.0, 0.0, 0.0), 0.1)
            assert sol.feasible, sol.reason
            out.append((float(np.mean(sol.tensions_n)), float(np.abs(sol.joints_rad - q0).max())))
    return np.array(out)


def test_the_level_term_keeps_the_tension_level_from_creeping():
    """Var(T)/T̄² ignores the level: with continuity alone (level_weight 0) the formation spreads along the
    paper's path and the level creeps (40 N -> 60 N); with the rig's level term it stays at the rig's
    tension target (spec §15.1), and the joints still move smoothly."""
    legs = [SC.start_m, SC.goal_m, (0.5, -1.0, 3.0), SC.goal_m]
    target = RIG.tension_target_n
    plain = _mean_tension_along(seeded(OnlineParams(level_weight=0.0)), legs)
    held = _mean_tension_along(seeded(OnlineParams()), legs)
    assert plain[:, 0].max() > target + 15.0  # the creep is real
    assert np.all(np.abs(held[:, 0] - target) < 0.05 * target)
    assert held[:, 1].max() < 0.15
