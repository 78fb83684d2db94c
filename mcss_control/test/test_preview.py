"""The coordination preview (mcss_control.coordination.preview): the online coordination run ahead along a
planned path, on both rigs, against the coordinator itself."""
import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode
from mcss_core.trajectory import time_parametrise
from mcss_control.coordination.online import OnlineCoordinator, OnlineParams
from mcss_control.coordination.preview import preview_path
from mcss_drivers.fake import initial_joints_for

#: (scenario, a reachable leg from its start, a pose far outside every arm's reach)
CASES = {"paper_sim": ("scenario1", (0.0, 1.0, 2.0), (0.0, 0.0, 40.0)),
         "lab_rig": ("lab", (0.1, -0.1, 0.31), (0.0, 0.0, 4.0))}


def case(rig):
    """(scenario, measured joints at its start, the leg's poses and times, the unreachable pose)."""
    name, end, far = CASES[rig]
    sc = load_scenario(name)
    traj = time_parametrise(np.array([sc.start_m, end], dtype=float), 0.3, 0.5, 0.1)
    return sc, initial_joints_for(sc.rig, sc.start_m), traj.positions_m, traj.t_s, np.array(far, dtype=float)


@pytest.mark.parametrize("rig", sorted(CASES))
def test_a_reachable_leg_previews_as_the_coordinator_solves_it(rig):
    sc, q0, pts, ts, _ = case(rig)
    pv = preview_path(sc.rig, OnlineParams(), q0, pts, ts)
    assert pv.feasible, pv.describe()
    lo, hi = sc.rig.tension_limits_n
    assert lo <= pv.tension_range_n[0] <= pv.tension_range_n[1] <= hi
    # the same setpoints through the coordinator (one per 0.1 s, the end pose held after the path's end),
    # with the reference accelerations (Δv/Δt over the setpoints, as the local planner sends them), give
    # the same tensions: it is the coordinator, run ahead
    t = 0.1 * np.arange(int(np.ceil(ts[-1] / 0.1 - 1e-9)) + 1)
    pts = np.stack([np.interp(t, ts, pts[:, j]) for j in range(3)], axis=1)
    ts = t
    oc = OnlineCoordinator(sc.rig, OnlineParams())
    oc.seed_from_joints(q0)
    seen = []
    for k in range(1, len(pts)):
        if k < len(pts) - 1:
            v0 = (pts[k] - pts[k - 1]) / (ts[k] - ts[k - 1])
            v1 = (pts[k + 1] - pts[k]) / (ts[k + 1] - ts[k])
            acc = (v1 - v0) / (0.5 * (ts[k + 1] - ts[k - 1]))
        else:
            acc = np.zeros(3)
        seen.append(oc.solve(pts[k], acc, ts[k] - ts[k - 1]))
    assert all(s.feasible for s in seen)
    T = np.array([s.tensions_n for s in seen])
    np.testing.assert_allclose(pv.tension_range_n, (T.min(), T.max()), rtol=1e-9)
    assert pv.max_joint_speed_radps > 0.0


@pytest.mark.parametrize("rig", sorted(CASES))
def test_a_path_through_an_unreachable_pose_is_refused_at_that_pose(rig):
    sc, q0, pts, ts, far = case(rig)
    k = len(pts) // 2
    bad = pts.copy()
    bad[k] = far
    pv = preview_path(sc.rig, OnlineParams(), q0, bad, ts)
    assert not pv.feasible
    # at the pose, or one before it: the acceleration toward it is the second difference of the poses
    assert pv.failed_index in (k - 1, k) and np.allclose(pv.failed_position_m, bad[pv.failed_index])
    assert pv.error_code in (ErrorCode.UNREACHABLE, ErrorCode.TENSION_INFEASIBLE)
    assert f"pose {pv.failed_index}" in pv.describe() and pv.reason


def test_bad_input_names_the_field():
    sc, q0, pts, ts, _ = case("paper_sim")
    with pytest.raises(ValueError, match="times_s"):
        preview_path(sc.rig, None, q0, pts, ts[::-1])
    with pytest.raises(ValueError, match="positions_m"):
        preview_path(sc.rig, None, q0, pts[:1], ts[:1])
    with pytest.raises(ValueError, match="joints_rad"):
        preview_path(sc.rig, None, q0[:2], pts, ts)


def test_the_speed_scale_keeps_the_previewed_joint_speeds_within_their_share_of_the_cap():
    sc, q0, pts, ts, _ = case("lab_rig")
    pv = preview_path(sc.rig, None, q0, pts, ts)
    assert pv.max_joint_speed_radps > 0.4  # the lab arms at the paper's 0.3 m/s: well above the 0.5 rad/s cap
    s = pv.speed_scale(0.5, 0.8)
    assert 0.0 < s < 1.0 and s * pv.max_joint_speed_radps == pytest.approx(0.4)
    slow = preview_path(sc.rig, None, q0, pts, ts / s)  # the same poses, later: the joint speeds about x s
    # resampled at 0.1 s the slower path gives other (closer) setpoints and a somewhat different formation
    # sequence (0.43 rad/s here): the share left by joint_speed_use keeps it under the cap
    assert slow.feasible and slow.max_joint_speed_radps <= 0.5
    assert pv.speed_scale(100.0, 1.0) == 1.0
    with pytest.raises(ValueError, match="use"):
        pv.speed_scale(0.5, 0.0)
