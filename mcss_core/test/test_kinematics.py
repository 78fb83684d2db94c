"""Tests of mcss_core.kinematics (spec §2.1–§2.2)."""
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as hs

from mcss_core import kinematics as kin

S3 = np.sqrt(3.0)
BASES = np.array([[0.0, 5.0, 0.0], [-2.5 * S3, -2.5, 0.0], [2.5 * S3, -2.5, 0.0]])  # spec §1.2
LINKS = np.tile([4.0, 3.0, 2.0], (3, 1))
LIMITS = np.tile([[-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, 0.0]], (3, 1, 1))


def test_fk_zero_pose_and_known_pose():
    P = kin.forward_kinematics(np.zeros((3, 3)), BASES, LINKS)
    np.testing.assert_allclose(P, BASES + [5.0, 0.0, 4.0], atol=1e-12)
    # φ2 = 90°, φ3 = −90°: link 2 straight up, link 3 horizontal along φ1 = 90°
    q = np.array([np.pi / 2, np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(kin.forward_kinematics(q, BASES[0], LINKS[0]), BASES[0] + [0.0, 2.0, 7.0],
                               atol=1e-12)


def test_fk_is_vectorised_over_batch():
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, size=(4, 5, 3, 3))
    P = kin.forward_kinematics(q, BASES, LINKS)
    assert P.shape == (4, 5, 3, 3)
    one = kin.forward_kinematics(q[2, 3, 1], BASES[1], LINKS[1])
    np.testing.assert_allclose(P[2, 3, 1], one, atol=1e-12)


joint = hs.tuples(hs.floats(-np.pi, np.pi), hs.floats(-np.pi / 2, np.pi / 2), hs.floats(-np.pi, 0.0))


@settings(max_examples=300, deadline=None)
@given(joint, hs.integers(0, 2))
def test_fk_ik_round_trip_every_valid_branch(q, k):
    q = np.array(q)
    a1, a2, a3 = LINKS[k]
    assume(abs(np.sin(q[2])) > 1e-3)  # away from the fully stretched / folded singular configurations
    r = a2 * np.cos(q[1]) + a3 * np.cos(q[1] + q[2])
    assume(abs(r) > 1e-3)  # away from the joint-1 axis (φ1 undefined)
    P = kin.forward_kinematics(q, BASES[k], LINKS[k])
    ik = kin.inverse_kinematics(P, BASES[k], LINKS[k], LIMITS[k])
    assert ik.in_shell
    # the original joints are among the valid branches (angles modulo 2π)
    err = np.max(np.abs(kin.wrap_angle(ik.joints_rad - q)), axis=-1)
    assert np.min(np.where(ik.valid, err, np.inf)) < 1e-7
    # every valid branch reaches the target and respects the limits
    for b in np.nonzero(ik.valid)[0]:
        qb = ik.joints_rad[b]
        np.testing.assert_allclose(kin.forward_kinematics(qb, BASES[k], LINKS[k]), P, atol=1e-9)
        assert np.all(qb >= LIMITS[k][:, 0] - 1e-9) and np.all(qb <= LIMITS[k][:, 1] + 1e-9)


def test_ik_without_limits_has_four_branches_all_exact():
    rng = np.random.default_rng(3)
    pts = BASES[0] + [0, 0, 4.0] + rng.normal(size=(200, 3)) * 1.5
    ik = kin.inverse_kinematics(pts, BASES[0], LINKS[0])
    rho = np.linalg.norm(pts - BASES[0] - [0, 0, 4.0], axis=1)
    inside = (rho > 1.0) & (rho < 5.0)
    assert np.array_equal(ik.in_shell, inside)
    assert np.all(ik.valid[inside]) and not np.any(ik.valid[~inside])
    P = kin.forward_kinematics(ik.joints_rad[inside], BASES[0], LINKS[0])
    np.testing.assert_allclose(P, np.broadcast_to(pts[inside][:, None, :], P.shape), atol=1e-9)
    assert np.all(np.isnan(ik.joints_rad[~inside]))


def test_joint_limits_make_points_above_the_shoulder_unreachable():
    # 1.26 m almost straight above shoulder 1: inside the shell, but needs φ2 > 90° or φ3 > 0 (spec limits)
    p = BASES[0] + [0.0, -0.13, 4.0 + 1.25]
    assert kin.reachable(p, BASES[0], LINKS[0])
    assert not kin.reachable(p, BASES[0], LINKS[0], LIMITS[0])
    ik = kin.inverse_kinematics(p, BASES[0], LINKS[0], LIMITS[0])
    assert ik.in_shell and not ik.any_valid


def test_reach_margin_shrinks_the_shell():
    p = BASES[0] + [0.0, -4.95, 4.0]  # 4.95 m from the shoulder
    assert kin.reachable(p, BASES[0], LINKS[0], LIMITS[0], margin=0.0)
    assert not kin.reachable(p, BASES[0], LINKS[0], LIMITS[0], margin=0.02)  # (a2+a3)(1−0.02) = 4.9


def test_singular_target_on_joint1_axis_keeps_reference():
    p = BASES[1] + [0.0, 0.0, 4.0 + 2.0]  # straight above the base
    ik = kin.inverse_kinematics(p, BASES[1], LINKS[1], phi1_ref=0.7)
    assert ik.on_axis
    assert np.allclose(ik.joints_rad[0, 0], 0.7)
    ik0 = kin.inverse_kinematics(p, BASES[1], LINKS[1])
    assert np.allclose(ik0.joints_rad[0, 0], 0.0)
    np.testing.assert_allclose(kin.forward_kinematics(ik.joints_rad[ik.valid], BASES[1], LINKS[1]),
                               np.broadcast_to(p, (ik.valid.sum(), 3)), atol=1e-9)


def test_branch_choice_continuity_and_default():
    # end circling around base 1 at constant reach/height: φ1 crosses ±π
    ang = np.linspace(0.9 * np.pi, 1.1 * np.pi, 41)
    pts = BASES[0] + np.stack([3.5 * np.cos(ang), 3.5 * np.sin(ang), np.full_like(ang, 4.5)], axis=1)
    ch = kin.joint_trajectory(pts, BASES[0], LINKS[0], LIMITS[0])
    assert np.all(ch.ok)
    assert np.all(ch.branch == kin.DEFAULT_BRANCH)  # front + elbow-up from the start, kept throughout
    steps = np.abs(kin.wrap_angle(np.diff(ch.joints_rad, axis=0)))
    assert steps.max() < 0.05  # no branch flip, φ1 wraps across ±π
    np.testing.assert_allclose(kin.forward_kinematics(ch.joints_rad, BASES[0], LINKS[0]), pts, atol=1e-9)


def test_branch_choice_follows_previous_sample():
    p = BASES[0] + [2.0, 0.0, 5.0]
    ik = kin.inverse_kinematics(np.stack([p, p]), BASES[0], LINKS[0])
    down = ik.joints_rad[0, 1]
    ch = kin.choose_branches(ik, initial_joints_rad=down + 0.01)
    assert np.all(ch.branch == 1)  # elbow-down is nearest the given previous joints


def test_team_arrays_and_no_valid_branch():
    pts = np.stack([BASES + [0, 0, 4.0] + [2.0, 0.5, 1.0], BASES + [0, 0, 20.0]])  # 2 samples × 3 robots
    ch = kin.joint_trajectory(pts, BASES, LINKS, LIMITS)
    assert ch.joints_rad.shape == (2, 3, 3) and ch.branch.shape == (2, 3)
    assert np.all(ch.ok[0]) and not np.any(ch.ok[1])
    assert np.all(np.isnan(ch.joints_rad[1]))


def test_bad_shapes_raise_value_error():
    with pytest.raises(ValueError, match="joints"):
        kin.forward_kinematics(np.zeros((3, 2)), BASES, LINKS)
    with pytest.raises(ValueError, match="bases"):
        kin.forward_kinematics(np.zeros((3, 3)), np.zeros((3, 2)), LINKS)
    with pytest.raises(ValueError, match="links"):
        kin.inverse_kinematics(np.zeros(3), BASES[0], [4.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="joint_limits"):
        kin.inverse_kinematics(np.zeros(3), BASES[0], LINKS[0], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="points"):
        kin.inverse_kinematics(np.full(3, np.nan), BASES[0], LINKS[0])
    with pytest.raises(ValueError, match="margin"):
        kin.reachable(np.zeros(3), BASES[0], LINKS[0], margin=1.5)


def test_rig_wrappers_with_paper_sim():
    config = pytest.importorskip("mcss_core.config")
    rig = config.load_rig("paper_sim")
    np.testing.assert_allclose(rig.bases_m, BASES, atol=1e-9)
    q = np.array([[0.3, 0.2, -0.5], [2.0, -0.3, -1.0], [-1.0, 1.0, -2.0]])
    P = kin.forward_kinematics_rig(rig, q)
    ik = kin.inverse_kinematics_rig(rig, P)
    err = np.max(np.abs(kin.wrap_angle(ik.joints_rad - q[:, None, :])), axis=-1)
    assert np.all(np.min(np.where(ik.valid, err, np.inf), axis=-1) < 1e-9)
    assert np.all(kin.reachable_rig(rig, P))
