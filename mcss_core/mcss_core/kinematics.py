"""Arm kinematics of the 3-DOF fixed-base robots (spec §2.1–§2.2, Eq. 1).

Each robot k has joint 1 about the vertical axis through its base O_k, and joints 2–3 horizontal, in one
vertical plane (standard D-H table of spec §2.1; base yaw ψ_k = 0, [DESIGN CHOICE] of §1.1):

    r   = a2 cos φ2 + a3 cos(φ2 + φ3)                 # signed horizontal reach
    P   = O + [cos φ1 · r, sin φ1 · r, a1 + a2 sin φ2 + a3 sin(φ2 + φ3)]

Inverse kinematics (§2.2) has up to four branches, indexed as in `BRANCH_NAMES`:

    0 front / elbow-up     φ1 = atan2(y, x),      φ3 = atan2(-sqrt(1-D²), D)   (spec default)
    1 front / elbow-down   φ1 = atan2(y, x),      φ3 = atan2(+sqrt(1-D²), D)
    2 back  / elbow-up     φ1 = atan2(y, x) + π,  negative reach, φ3 = atan2(-sqrt(1-D²), D)
    3 back  / elbow-down   φ1 = atan2(y, x) + π,  negative reach, φ3 = atan2(+sqrt(1-D²), D)

A branch is valid when the target lies in the reach shell |a2 − a3| ≤ ‖p − [0,0,a1]‖ ≤ a2 + a3 and every
joint angle is inside its limits (angles compared modulo 2π; the returned angle is the in-limits
representative). All functions are vectorised over leading batch axes and never modify their inputs.

Array conventions: `bases` (n,3) or (3,), `links` (n,3) or (3,) = (a1, a2, a3), `joint_limits`
(n,3,2) or (3,2) = (lo, hi) per joint, in rad. Joint arrays are (..., n, 3) for a team, or (..., 3) for
one robot (then bases/links are (3,) or broadcastable).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validation

BRANCH_NAMES = ("front_elbow_up", "front_elbow_down", "back_elbow_up", "back_elbow_down")
DEFAULT_BRANCH = 0  # spec §2.2 [DESIGN CHOICE]: front φ1 branch, elbow-up
TWO_PI = 2.0 * np.pi
_ANGLE_TOL = 1e-9
_SHELL_TOL = 1e-9  # relative tolerance on the reach shell (rounding of FK∘IK)
_AXIS_TOL = 1e-12  # |r| below this (m): target on the joint-1 axis, φ1 undefined


def _check_last(arr: np.ndarray, name: str, size: int = 3) -> None:
    if arr.ndim < 1 or arr.shape[-1] != size:
        raise ValueError(f"{name}: expected shape (..., {size}), got {arr.shape}")


def validate_robot_arrays(bases, links, joint_limits=None):
    """Checked float copies (bases, links, joint_limits or None) of the team arrays of the module
    docstring: bases/links (n,3) or (3,), a2 and a3 > 0; joint limits (n,3,2) or (3,2) with lo <= hi."""
    bases = validation.array(bases, "bases")
    links = validation.array(links, "links")
    _check_last(bases, "bases")
    _check_last(links, "links")
    if bases.ndim > 2 or links.ndim > 2:
        raise ValueError(f"bases/links: expected (n,3) or (3,), got {bases.shape} and {links.shape}")
    if np.any(links[..., 1:] <= 0.0):
        raise ValueError("links: a2 and a3 must be positive")
    limits = None
    if joint_limits is not None:
        limits = validation.array(joint_limits, "joint_limits")
        if limits.ndim not in (2, 3) or limits.shape[-2:] != (3, 2):
            raise ValueError(f"joint_limits: expected (n,3,2) or (3,2), got {limits.shape}")
        if np.any(limits[..., 0] > limits[..., 1]):
            raise ValueError("joint_limits: lower limit above upper limit")
    return bases, links, limits


def wrap_angle(angle):
    """Wrap angles to [-π, π)."""
    a = np.asarray(angle, dtype=float)
    return (a + np.pi) % TWO_PI - np.pi


def _in_limits(angle: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """(ok, representative): `angle` modulo 2π inside [lo, hi]; the representative is inside when ok."""
    rep = lo + np.mod(angle - lo, TWO_PI)
    # rep is in [lo, lo + 2π); an angle just below lo (rounding) wraps to ≈ lo + 2π
    near_top = rep - TWO_PI >= lo - _ANGLE_TOL
    rep = np.where(near_top & (rep > hi + _ANGLE_TOL), rep - TWO_PI, rep)
    ok = (rep >= lo - _ANGLE_TOL) & (rep <= hi + _ANGLE_TOL)
    rep = np.where(ok, np.clip(rep, lo, hi), angle)
    return ok, rep


def forward_kinematics(joints, bases, links) -> np.ndarray:
    """End positions P_k^E (Eq. 1, spec §2.1) for joints (..., n, 3) or (..., 3).

    Returns (..., n, 3) or (..., 3) in the world frame (bases broadcast against the joint batch).
    """
    q = validation.array(joints, "joints")
    _check_last(q, "joints")
    bases, links, _ = validate_robot_arrays(bases, links)
    a1, a2, a3 = links[..., 0], links[..., 1], links[..., 2]
    p1, p2, p3 = q[..., 0], q[..., 1], q[..., 2]
    r = a2 * np.cos(p2) + a3 * np.cos(p2 + p3)
    z = a1 + a2 * np.sin(p2) + a3 * np.sin(p2 + p3)
    local = np.stack(np.broadcast_arrays(np.cos(p1) * r, np.sin(p1) * r, z), axis=-1)
    return local + bases


@dataclass(frozen=True)
class IKResult:
    """All inverse-kinematics branches (spec §2.2).

    joints_rad: (..., 4, 3) joint angles per branch (branch order `BRANCH_NAMES`); where the target is
        out of the shell the entries are NaN.
    valid: (..., 4) branch inside the reach shell and all joint limits.
    in_shell: (...,) target inside the reach shell |a2−a3| ≤ ‖p − shoulder‖ ≤ a2+a3.
    on_axis: (...,) target on the joint-1 axis (φ1 undefined; taken from `phi1_ref`, default 0).
    """

    joints_rad: np.ndarray
    valid: np.ndarray
    in_shell: np.ndarray
    on_axis: np.ndarray

    @property
    def any_valid(self) -> np.ndarray:
        return np.any(self.valid, axis=-1)


def inverse_kinematics(points, bases, links, joint_limits=None, phi1_ref=None) -> IKResult:
    """Closed-form IK, all four branches with a validity mask (spec §2.2).

    points: (..., n, 3) world targets for a team with bases (n,3), or (..., 3) for one robot.
    joint_limits: (n,3,2)/(3,2) rad; None means no limits (validity = reach shell only).
    phi1_ref: (..., n) or broadcastable; φ1 used when the target lies on the joint-1 axis
        (singular case), e.g. the previous sample's φ1. Default 0.
    """
    p = validation.array(points, "points")
    _check_last(p, "points")
    bases, links, limits = validate_robot_arrays(bases, links, joint_limits)
    a1, a2, a3 = links[..., 0], links[..., 1], links[..., 2]
    rel = p - bases
    x, y = rel[..., 0], rel[..., 1]
    s = rel[..., 2] - a1
    r = np.hypot(x, y)
    on_axis = r < _AXIS_TOL
    ref = np.zeros_like(r) if phi1_ref is None else np.broadcast_to(validation.array(phi1_ref, "phi1_ref"), r.shape)
    phi1 = np.where(on_axis, ref, np.arctan2(y, x))
    rho2 = r * r + s * s
    rho = np.sqrt(rho2)
    rmin, rmax = np.abs(a2 - a3), a2 + a3
    in_shell = (rho >= rmin * (1 - _SHELL_TOL) - 1e-12) & (rho <= rmax * (1 + _SHELL_TOL) + 1e-12)
    D = np.clip((rho2 - a2 * a2 - a3 * a3) / (2 * a2 * a3), -1.0, 1.0)
    sq = np.sqrt(1.0 - D * D)
    branches = []
    for front in (True, False):
        rb = r if front else -r
        f1 = phi1 if front else wrap_angle(phi1 + np.pi)
        for up in (True, False):
            p3 = np.arctan2(-sq if up else sq, D)
            p2 = np.arctan2(s, rb) - np.arctan2(a3 * np.sin(p3), a2 + a3 * np.cos(p3))
            branches.append(np.stack(np.broadcast_arrays(f1, wrap_angle(p2), p3), axis=-1))
    q = np.stack(branches, axis=-2)  # (..., 4, 3)
    valid = np.broadcast_to(in_shell[..., None], q.shape[:-1]).copy()
    if limits is not None:
        lo = limits[..., None, :, 0]
        hi = limits[..., None, :, 1]
        ok, rep = _in_limits(q, lo, hi)
        q = rep
        valid &= np.all(ok, axis=-1)
    q = np.where(in_shell[..., None, None], q, np.nan)
    return IKResult(joints_rad=q, valid=valid, in_shell=in_shell, on_axis=on_axis)


def reachable(points, bases, links, joint_limits=None, margin: float = 0.0) -> np.ndarray:
    """True where some IK branch exists (spec §2.2): inside the reach shell shrunk by the relative
    margin m_r, |a2−a3|(1+m_r) ≤ ‖p − shoulder‖ ≤ (a2+a3)(1−m_r), and (if given) within joint limits."""
    margin = validation.number(margin, "margin", ge=0.0, lt=1.0)
    p = validation.array(points, "points")
    _check_last(p, "points")
    bases, links, limits = validate_robot_arrays(bases, links, joint_limits)
    shoulders = bases + np.stack([np.zeros_like(links[..., 0]), np.zeros_like(links[..., 0]), links[..., 0]], -1)
    rho = np.linalg.norm(p - shoulders, axis=-1)
    a2, a3 = links[..., 1], links[..., 2]
    ok = (rho >= np.abs(a2 - a3) * (1 + margin)) & (rho <= (a2 + a3) * (1 - margin))
    if limits is not None:
        ok &= inverse_kinematics(p, bases, links, limits).any_valid
    return ok


def _joint_distance(q, q_prev, continuous):
    d = q - q_prev
    d = np.where(continuous, wrap_angle(d), d)
    return np.sum(d * d, axis=-1)


@dataclass(frozen=True)
class BranchChoice:
    """Joint trajectory picked from the IK branches (spec §2.2 [DESIGN CHOICE]).

    joints_rad (N, [n,] 3): chosen joints (NaN where no branch is valid); branch (N, [n]) index into
    `BRANCH_NAMES` (−1 where none is valid); ok (N, [n]).
    """

    joints_rad: np.ndarray
    branch: np.ndarray
    ok: np.ndarray


def choose_branches(ik: IKResult, joint_limits=None, initial_joints_rad=None,
                    default_branch: int = DEFAULT_BRANCH) -> BranchChoice:
    """Pick per sample the valid branch closest in joint space to the previous sample (spec §2.2).

    ik: result for a trajectory, joints_rad (N, [n,] 4, 3). Distances wrap joints whose limit range
    spans a full turn (no limits given: all joints wrap). At the first sample (and after a stretch with
    no valid branch) the branch nearest `initial_joints_rad` is taken if given, else `default_branch`
    (spec default front + elbow-up) when valid, else the first valid branch in index order.
    """
    q_all = np.asarray(ik.joints_rad, dtype=float)
    valid = np.asarray(ik.valid, dtype=bool)
    if q_all.ndim < 3 or q_all.shape[-2:] != (4, 3):
        raise ValueError(f"ik.joints_rad: expected (N, ..., 4, 3), got {q_all.shape}")
    default_branch = validation.integer(default_branch, "default_branch", ge=0, le=3)
    if joint_limits is None:
        continuous = np.ones(3, dtype=bool)
    else:
        lim = validation.array(joint_limits, "joint_limits")
        continuous = (lim[..., 1] - lim[..., 0]) >= TWO_PI - 1e-9
        continuous = continuous[..., None, :]  # broadcast over branches
    n_samples = q_all.shape[0]
    rest = q_all.shape[1:-2]
    out_q = np.full((n_samples,) + rest + (3,), np.nan)
    out_b = np.full((n_samples,) + rest, -1, dtype=int)
    prev = None if initial_joints_rad is None else np.broadcast_to(
        validation.array(initial_joints_rad, "initial_joints_rad"), rest + (3,))
    have_prev = np.zeros(rest, dtype=bool) if prev is None else np.ones(rest, dtype=bool)
    prev = np.zeros(rest + (3,)) if prev is None else prev.copy()
    order_penalty = np.array([0.0, 1.0, 2.0, 3.0])
    for i in range(n_samples):
        qi, vi = q_all[i], valid[i]
        dist = _joint_distance(np.nan_to_num(qi), prev[..., None, :], continuous)
        # without a previous sample: prefer the default branch, then index order
        pref = np.where(np.arange(4) == default_branch, -1.0, order_penalty)
        score = np.where(have_prev[..., None], dist, pref)
        score = np.where(vi, score, np.inf)
        b = np.argmin(score, axis=-1)
        ok = np.isfinite(np.take_along_axis(score, b[..., None], -1)[..., 0])
        chosen = np.take_along_axis(qi, b[..., None, None], -2)[..., 0, :]
        out_q[i] = np.where(ok[..., None], chosen, np.nan)
        out_b[i] = np.where(ok, b, -1)
        prev = np.where(ok[..., None], chosen, prev)
        have_prev = have_prev | ok
    return BranchChoice(joints_rad=out_q, branch=out_b, ok=out_b >= 0)


def joint_trajectory(points, bases, links, joint_limits=None, initial_joints_rad=None) -> BranchChoice:
    """IK along a trajectory of end positions (N, [n,] 3) with branch continuity (spec §2.2, §8.3).

    The singular case (target on the joint-1 axis) keeps the previous sample's φ1.
    """
    p = validation.array(points, "points")
    if p.ndim < 2:
        raise ValueError(f"points: expected (N, ..., 3), got {p.shape}")
    # first pass for the φ1 references on axis-singular samples
    ik = inverse_kinematics(p, bases, links, joint_limits)
    if np.any(ik.on_axis):
        phi1 = np.arctan2(p[..., 1] - np.asarray(bases, float)[..., 1], p[..., 0] - np.asarray(bases, float)[..., 0])
        ref = phi1.copy()
        start = 0.0 if initial_joints_rad is None else np.broadcast_to(
            np.asarray(initial_joints_rad, float)[..., 0], ref.shape[1:])
        last = np.broadcast_to(start, ref.shape[1:]).copy()
        for i in range(p.shape[0]):
            ref[i] = np.where(ik.on_axis[i], last, phi1[i])
            last = ref[i]
        ik = inverse_kinematics(p, bases, links, joint_limits, phi1_ref=ref)
    return choose_branches(ik, joint_limits, initial_joints_rad)


def rig_arrays(rig):
    """bases (n,3), links (n,3), joint limits (n,3,2) from a RigConfig-like object (duck-typed)."""
    try:
        return (np.asarray(rig.bases_m, float), np.asarray(rig.links_m, float),
                np.asarray(rig.joint_limits_rad, float))
    except AttributeError as exc:
        raise ValueError(f"rig: expected a RigConfig-like object with bases_m, links_m, joint_limits_rad ({exc})") from exc


def forward_kinematics_rig(rig, joints) -> np.ndarray:
    """`forward_kinematics` with the rig's bases and links; joints (..., n, 3)."""
    bases, links, _ = rig_arrays(rig)
    return forward_kinematics(joints, bases, links)


def inverse_kinematics_rig(rig, points, phi1_ref=None) -> IKResult:
    """`inverse_kinematics` with the rig's bases, links and joint limits; points (..., n, 3)."""
    bases, links, limits = rig_arrays(rig)
    return inverse_kinematics(points, bases, links, limits, phi1_ref)


def reachable_rig(rig, points, margin: float = 0.0) -> np.ndarray:
    """`reachable` with the rig's arrays (joint limits enforced); points (..., n, 3)."""
    bases, links, limits = rig_arrays(rig)
    return reachable(points, bases, links, limits, margin)
