"""Robot-end placement by least tension variance (spec §2.5) for payload positions, and the nominal robot-end
trajectory along a payload path (spec §8.3), in problem, plain-array and rig form."""
from __future__ import annotations

import numpy as np

from .. import validation
from .anchor_model import x_from_ends
from .anchor_problem import AnchorProblem, anchor_problem_from_rig, make_anchor_problem
from .anchor_solver import DEFAULT_START_WEIGHT, solve_batch
from .loads import DEFAULT_GRAVITY_MPS2, as_points, load_vector
from .results import AnchorPlacement

__all__ = ["place_anchors_problem", "place_anchors", "place_anchors_along_problem", "place_anchors_along",
           "place_anchors_rig", "place_anchors_along_rig"]


def _x_init_from(prob, initial_ends_m, A, batch):
    if initial_ends_m is None:
        return None
    try:
        P0 = np.broadcast_to(np.asarray(initial_ends_m, dtype=float), batch + (prob.n, 3)).reshape(-1, prob.n, 3)
    except ValueError as exc:
        raise ValueError(f"initial_ends_m: expected shape {batch + (prob.n, 3)} (NaN rows: no warm start)") from exc
    with np.errstate(invalid="ignore"):
        return x_from_ends(prob, P0, A)


def _placement(out, A, batch, n) -> AnchorPlacement:
    return AnchorPlacement(ends_m=out["P"].reshape(batch + (n, 3)), tensions_n=out["T"].reshape(batch + (n,)),
                           feasible=(out["code"] == 0).reshape(batch), reason_code=out["code"].reshape(batch),
                           objective=out["obj"].reshape(batch), attachment_m=A.reshape(batch + (3,)),
                           angles_rad=np.stack([out["psi"], out["beta"]], axis=-1).reshape(batch + (n, 2)),
                           residual_n=out["res"].reshape(batch))


def place_anchors_problem(prob: AnchorProblem, position_m, accel_mps2=None, continuity_weight: float = 0.0,
                          previous_ends_m=None, initial_ends_m=None, multistart: bool = True,
                          start_weight: float = DEFAULT_START_WEIGHT, attachments_m=None) -> AnchorPlacement:
    """§2.5 anchor placement for payload positions (…, 3), vectorised over the batch.

    min Var(T)/T̄² + w_c Σ‖P_k − P_k^prev‖²/L² over ends on the cable spheres
    P_k = A + L[cos β cos ψ, cos β sin ψ, sin β], A = H + B' (lumped attachment), s.t. reach shell with
    margin m_r, IK exists (within the joint limits when `prob.enforce_joint_limits`), T_min ≤ T ≤ T_max
    (quasi-static, or with `accel_mps2` (…, 3)), ‖P_i − P_j‖ ≥ d_safe, β ∈ [β_min, π/2]. n = 2 keeps both
    ends in one vertical plane through A (ψ_2 = ψ_1 + π; the plane contains a horizontal load), n ≥ 4 uses
    least-variance tensions.

    Solver, batched over all points (`anchor_solver.solve_batch`): from `initial_ends_m` (warm start; NaN
    rows: none) and/or the spec's initial guess (ψ_k toward O_k, β = 60°), per robot the IK branch with the
    largest margin, then a semismooth Levenberg–Marquardt on objective + quadratic penalties with an inner
    margin (`anchor_solver._solve_lm`) and an exact final check (tensions from `tensions_from_directions`, IK
    from `kinematics`). Failed or unequal-tension samples are retried from further starts (multi-start,
    `anchor_solver._STARTS`). The minimum set of Var/T̄² is flat (every equal-tension configuration), so a
    small pull `start_weight`·‖x − x_start‖² [DESIGN CHOICE, default 1e-6] picks the optimum near the start.
    ``attachments_m`` (…, 3): the attachment points where they are not H + B' (a tilted payload).
    Infeasible samples carry NaN-free diagnostics where available and a reason (ANCHOR_REASONS):
    'unreachable' (no end position on the cable sphere within some robot's reach, geometric pre-check),
    'reach', 'joint_limits', 'separation', 'singular', 'out_of_plane', 'negative', 'slack', 'over_limit',
    'not_converged'.
    """
    H = as_points(position_m)
    batch = H.shape[:-1]
    Hf = H.reshape(-1, 3)
    if attachments_m is None:
        A = Hf + prob.attachment_offset_m
    else:  # the payload tilted ahead of its centre (mcss_core.motion_law)
        A = as_points(attachments_m, "attachments_m")
        if A.shape != H.shape:
            raise ValueError(f"attachments_m: expected {H.shape} like position_m, got {A.shape}")
        A = A.reshape(-1, 3)
    acc = None if accel_mps2 is None else np.broadcast_to(as_points(accel_mps2, "accel_mps2"), H.shape).reshape(-1, 3)
    f = np.ascontiguousarray(load_vector(prob.mass_kg, acc, prob.gravity_mps2, (len(Hf),)))
    w_c = validation.non_negative(continuity_weight, "continuity_weight")
    validation.non_negative(start_weight, "start_weight")
    n = prob.n
    prev = None
    if previous_ends_m is not None:
        prev = np.broadcast_to(validation.array(previous_ends_m, "previous_ends_m"), batch + (n, 3)).reshape(-1, n, 3)
    out = solve_batch(prob, A, f, prev, w_c, _x_init_from(prob, initial_ends_m, A, batch), multistart,
                      start_weight)
    return _placement(out, A, batch, n)


def place_anchors(position_m, bases_m, links_m, joint_limits_rad, cable_length_m, mass_kg, tension_limits_n,
                  attachment_offset_m=(0.0, 0.0, 0.0), accel_mps2=None, gravity_mps2=DEFAULT_GRAVITY_MPS2,
                  min_separation_m=1.0, reach_margin=0.02, beta_min_rad=np.radians(1.0),
                  enforce_joint_limits=True, continuity_weight=0.0, previous_ends_m=None, initial_ends_m=None,
                  multistart=True, start_weight=DEFAULT_START_WEIGHT) -> AnchorPlacement:
    """Plain-array form of `place_anchors_problem` (spec §2.5; defaults m_r = 0.02, w_c = 0)."""
    prob = make_anchor_problem(bases_m, links_m, joint_limits_rad, cable_length_m, mass_kg, tension_limits_n,
                               attachment_offset_m, gravity_mps2, min_separation_m, reach_margin, beta_min_rad,
                               enforce_joint_limits)
    return place_anchors_problem(prob, position_m, accel_mps2, continuity_weight, previous_ends_m,
                                 initial_ends_m, multistart, start_weight)


def place_anchors_along_problem(prob: AnchorProblem, positions_m, accelerations_m=None,
                                continuity_weight: float = 0.1, initial_ends_m=None,
                                attachments_m=None) -> AnchorPlacement:
    """Nominal robot-end trajectory (spec §8.3): §2.5 per sample with w_c = 0.1, warm-started from the
    previous sample, continuity measured to the last feasible sample's ends; multi-start on failure.
    Samples are sequential by nature (each depends on the previous one). ``attachments_m`` (N, 3): the
    attachment point per sample where it is not H + B' (the payload tilted ahead of its centre,
    :mod:`mcss_core.motion_law`); default H + B'."""
    H = as_points(positions_m, "positions_m")
    if H.ndim != 2:
        raise ValueError(f"positions_m: expected (N, 3), got {H.shape}")
    N, n = len(H), prob.n
    acc = None
    if accelerations_m is not None:
        acc = np.broadcast_to(as_points(accelerations_m, "accelerations_m"), H.shape)
    w_c = validation.non_negative(continuity_weight, "continuity_weight")
    if attachments_m is None:
        A = H + prob.attachment_offset_m
    else:
        A = as_points(attachments_m, "attachments_m")
        if A.shape != H.shape:
            raise ValueError(f"attachments_m: expected {H.shape} like positions_m, got {A.shape}")
    f = np.ascontiguousarray(load_vector(prob.mass_kg, acc, prob.gravity_mps2, (N,)))
    keys = ("P", "T", "code", "obj", "res", "psi", "beta")
    rows = {k: [] for k in keys}
    last = None if initial_ends_m is None else validation.array(initial_ends_m, "initial_ends_m").reshape(1, n, 3)
    for i in range(N):
        Ai, fi = A[i:i + 1], f[i:i + 1]
        x_init = None if last is None else x_from_ends(prob, last, Ai)
        o = solve_batch(prob, Ai, fi, last if w_c > 0 else None, w_c, x_init, True)
        for k in keys:
            rows[k].append(o[k][0])
        if o["code"][0] == 0:
            last = o["P"][:1]
    # The first sample had no predecessor, so it may sit on another member of the flat equal-tension family
    # than the rest (seen: a 1.4 m robot-end jump between t = 0 and 0.1 s). Re-solve it from sample 1 with
    # the same continuity term, and keep the result when it is feasible.
    if N > 1 and initial_ends_m is None and rows["code"][1] == 0:
        nxt = rows["P"][1][None]
        o = solve_batch(prob, A[:1], f[:1], nxt if w_c > 0 else None, w_c, x_from_ends(prob, nxt, A[:1]), True)
        if o["code"][0] == 0:
            for k in keys:
                rows[k][0] = o[k][0]
    out = {k: np.stack(v) for k, v in rows.items()}
    return _placement(out, A, (N,), n)


def place_anchors_along(positions_m, accelerations_m, bases_m, links_m, joint_limits_rad, cable_length_m,
                        mass_kg, tension_limits_n, attachment_offset_m=(0.0, 0.0, 0.0),
                        gravity_mps2=DEFAULT_GRAVITY_MPS2, min_separation_m=1.0, reach_margin=0.02,
                        beta_min_rad=np.radians(1.0), enforce_joint_limits=True, continuity_weight=0.1,
                        initial_ends_m=None) -> AnchorPlacement:
    """Plain-array form of `place_anchors_along_problem` (spec §8.3)."""
    prob = make_anchor_problem(bases_m, links_m, joint_limits_rad, cable_length_m, mass_kg, tension_limits_n,
                               attachment_offset_m, gravity_mps2, min_separation_m, reach_margin, beta_min_rad,
                               enforce_joint_limits)
    return place_anchors_along_problem(prob, positions_m, accelerations_m, continuity_weight, initial_ends_m)


#: keyword arguments of the rig forms that go to the problem (`anchor_problem_from_rig`)
_PROBLEM_OPTIONS = ("reach_margin", "beta_min_rad", "enforce_joint_limits", "level_weight")


def place_anchors_rig(rig, position_m, accel_mps2=None, **kw) -> AnchorPlacement:
    """`place_anchors_problem` with the problem read from a RigConfig-like object."""
    opts = {k: kw.pop(k) for k in _PROBLEM_OPTIONS if k in kw}
    return place_anchors_problem(anchor_problem_from_rig(rig, **opts), position_m, accel_mps2, **kw)


def place_anchors_along_rig(rig, positions_m, accelerations_m=None, **kw) -> AnchorPlacement:
    """`place_anchors_along_problem` with the problem read from a RigConfig-like object."""
    opts = {k: kw.pop(k) for k in _PROBLEM_OPTIONS if k in kw}
    return place_anchors_along_problem(anchor_problem_from_rig(rig, **opts), positions_m, accelerations_m, **kw)
