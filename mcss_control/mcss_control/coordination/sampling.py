"""The inputs of the §8.4 robot-end problem: the payload trajectory at n_s equal time steps with its
accelerations and the nominal robot ends P_k^0(u) (spec §8.3), and the cubic B-spline offset bases φ_m
that vanish at the first and last sample (spec §8.4). Pure."""
from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.interpolate import BSpline

from mcss_core import statics as st
from mcss_core import trajectory as trj
from mcss_core import validation as val
from mcss_core.config import RigConfig

__all__ = ["offset_basis", "resample_object_trajectory", "nominal_placement", "fill_nominal", "largest_joint_step",
           "continuous_nominal", "START_ROTATIONS_RAD", "NOMINAL_MAX_STEP_RAD"]

#: rotations (rad) of the start formation about the vertical through the attachment that
#: :func:`continuous_nominal` tries in turn when the nominal jumps [DESIGN CHOICE]
START_ROTATIONS_RAD = tuple(np.radians([30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 180.0]))
#: rad; a joint step between two samples beyond this is a jump no arm follows (a wrap through the base
#: joint's ±π stop is 2π; the drivers' 0.5 rad/s allow 0.05 rad per 0.1 s sample) [DESIGN CHOICE]
NOMINAL_MAX_STEP_RAD = 0.15
#: samples at rest before the path in :func:`continuous_nominal` (dropped from the result)
PRE_ROLL_SAMPLES = 20


def offset_basis(n_samples: int, n_basis: int = 4, end_order: int = 1) -> np.ndarray:
    """Φ (n_samples, M): M cubic B-spline bases over the samples that vanish at the first and last sample
    (spec §8.4). Clamped knot vector on s ∈ [0, 1] with M + 2·end_order − 4 uniform interior knots gives
    M + 2·end_order bases; the first and last ``end_order`` are dropped [DESIGN CHOICE]: with 1 (the
    spec's) the only ones non-zero at s = 0 and s = 1, so the offsets vanish there; with 2 also the ones
    with a slope there, so the offsets start and end at rest too (a motion's ends begin to move with the
    payload, not at once while it hangs still)."""
    n_s = val.integer(n_samples, "n_samples", ge=3)
    M = val.integer(n_basis, "n_basis", ge=2)
    e = val.integer(end_order, "end_order", ge=1)
    if e > 2:
        raise ValueError(f"end_order: expected 1 or 2, got {end_order!r}")
    interior = np.linspace(0.0, 1.0, M + 2 * e - 2)[1:-1]
    knots = np.concatenate([np.zeros(4), interior, np.ones(4)])
    s = np.linspace(0.0, 1.0, n_s)
    full = BSpline.design_matrix(s, knots, 3).toarray()  # (n_s, M + 2e)
    phi = np.ascontiguousarray(full[:, e:-e])
    phi[0] = 0.0
    phi[-1] = 0.0
    return phi


def resample_object_trajectory(object_trajectory: trj.Trajectory, n_samples: Optional[int] = 100,
                               method: str = "linear", sg_window: int = trj.DEFAULT_SG_WINDOW,
                               sg_polyorder: int = trj.DEFAULT_SG_POLYORDER):
    """(t_s (n_s,), positions (n_s, 3), accelerations (n_s, 3)) at n_s equal time steps over the
    trajectory's span (spec §8.3), or at the trajectory's own time stamps when n_samples is None;
    accelerations by Savitzky–Golay smoothed finite differences."""
    if not isinstance(object_trajectory, trj.Trajectory):
        raise ValueError(f"object_trajectory: expected a mcss_core.trajectory.Trajectory, "
                         f"got {type(object_trajectory).__name__}")
    if object_trajectory.n_samples < 3:
        raise ValueError("object_trajectory: needs at least 3 samples (a positive duration)")
    if n_samples is None:
        t = np.array(object_trajectory.t_s)
    else:
        n_s = val.integer(n_samples, "n_samples", ge=3)
        t = np.linspace(float(object_trajectory.t_s[0]), float(object_trajectory.t_s[-1]), n_s)
        t[-1] = float(object_trajectory.t_s[-1])
    res = object_trajectory.resample(times_s=t, method=method)
    acc = res.derivative(2, window=sg_window, polyorder=sg_polyorder)
    return np.array(res.t_s), np.array(res.positions_m), np.asarray(acc, dtype=float)


def nominal_placement(rig: RigConfig, positions_m, accelerations_mps2=None, continuity_weight: float = 0.1,
                      attachments_m=None, axis_margin: float = 0.0):
    """Nominal robot ends P_k^0(u) of spec §8.3: ``statics.place_anchors_along_problem`` with w_c and the
    dynamic load (lumped attachment only), the attachment at ``attachments_m`` when given, the ends
    ``axis_margin`` × (a2 + a3) from their bases' axes (``AnchorProblem.axis_margin``)."""
    prob = st.anchor_problem_from_rig(rig, axis_margin=axis_margin)
    return st.place_anchors_along_problem(prob, positions_m, accelerations_mps2, continuity_weight,
                                          attachments_m=attachments_m)


def largest_joint_step(rig: RigConfig, ends_m) -> float:
    """The largest joint step (rad) between consecutive samples of the ends (K, n, 3) by IK with branch
    continuity (the base joint taken modulo 2π, so a wrap through its ±π stop counts ~2π); inf where
    some sample has no IK."""
    from mcss_core import kinematics as kin

    P = np.asarray(ends_m, dtype=float)
    if not np.all(np.isfinite(P)):
        return float("inf")
    ch = kin.joint_trajectory(P, rig.bases_m, rig.links_m, rig.joint_limits_rad)
    if not np.all(ch.ok):
        return float("inf")
    return float(np.max(np.abs(np.diff(ch.joints_rad, axis=0)))) if len(P) > 1 else 0.0


def continuous_nominal(rig: RigConfig, positions_m, accelerations_mps2=None, continuity_weight: float = 0.1,
                       attachments_m=None, max_step_rad: float = NOMINAL_MAX_STEP_RAD, axis_margin: float = 0.0):
    """The nominal placement of :func:`nominal_placement`, and when its joints jump somewhere (a step
    beyond ``max_step_rad``: the formation pushed onto a base joint's ±π stop until the solver, its warm
    start infeasible, lands on the far side, or a branch flip), the same placement from the start
    formation turned about the vertical through the attachment by each of :data:`START_ROTATIONS_RAD` in
    turn: the first whose joints stay continuous along the whole path is kept (issue 17: choose a
    formation that keeps every joint in its range, rotated about the vertical). Returns (placement,
    rotation rad or None when none is continuous: the first placement, its jump reported downstream)."""
    H = np.asarray(positions_m, dtype=float)
    acc = np.zeros_like(H) if accelerations_mps2 is None else np.asarray(accelerations_mps2, dtype=float)
    A = H + np.asarray(rig.attachment_offsets_m, dtype=float)[0] if attachments_m is None else \
        np.asarray(attachments_m, dtype=float)
    # a pre-roll at rest at the start, dropped afterwards: the chain settles the start formation there,
    # so the plan's first samples do not carry its relaxation (the ends moving while the payload hangs)
    pre = PRE_ROLL_SAMPLES
    Hp, accp, Ap = (np.concatenate([np.repeat(x[:1], pre, axis=0), x]) for x in (H, acc, A))
    accp[:pre] = 0.0
    prob = st.anchor_problem_from_rig(rig, axis_margin=axis_margin)

    def run(start):
        pl = st.place_anchors_along_problem(prob, Hp, accp, continuity_weight, initial_ends_m=start, attachments_m=Ap)
        return type(pl)(**{f: getattr(pl, f)[pre:] for f in pl.__dataclass_fields__})

    first = run(None)
    if largest_joint_step(rig, first.ends_m) <= max_step_rad:
        return first, 0.0
    P0 = np.asarray(first.ends_m[0], dtype=float)
    if not np.all(np.isfinite(P0)):
        return first, None
    A0 = A[0]
    for rot in START_ROTATIONS_RAD:
        c, s_ = np.cos(rot), np.sin(rot)
        d = P0 - A0
        pl = run(A0 + np.stack([c * d[:, 0] - s_ * d[:, 1], s_ * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1))
        if bool(pl.feasible[0]) and largest_joint_step(rig, pl.ends_m) <= max_step_rad:
            return pl, float(rot)
    return first, None


def fill_nominal(ends: np.ndarray, attach: np.ndarray, L: float) -> np.ndarray:
    """Replace non-finite nominal rows by linear interpolation over the samples (per robot and axis),
    projected back onto the cable sphere; ValueError-free only if some row is finite (checked by caller)."""
    P = np.array(ends, dtype=float)
    good = np.all(np.isfinite(P), axis=(1, 2))
    if np.all(good):
        return P
    idx = np.arange(P.shape[0])
    for k in range(P.shape[1]):
        for c in range(3):
            P[:, k, c] = np.interp(idx, idx[good], P[good, k, c])
    d = P - attach[:, None, :]
    return attach[:, None, :] + L * d / np.linalg.norm(d, axis=-1, keepdims=True)

