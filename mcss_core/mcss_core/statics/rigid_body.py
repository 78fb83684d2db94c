"""Rigid-body statics (spec §2.4, Eqs. 4–6): the 6-row wrench with least-squares tensions and residual,
the "virtual apex" construction, the forward static solver (validation only) and the tensions of a rig
(lumped or rigid body, by its attachment)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from .. import validation
from ..geometry import cross3
from .loads import DEFAULT_GRAVITY_MPS2, as_points, cable_directions, cylinder_inertia, load_vector, rotation_zyx, \
    tension_limits
from .lumped import tensions
from .results import DET_TOL, OK, ForwardStaticsResult, TensionResult, reason_codes

__all__ = ["wrench_matrix", "rigid_body_tensions", "virtual_apex_ends", "forward_statics", "tensions_rig"]


def wrench_matrix(ends, attachments, com) -> np.ndarray:
    """J^T = [J_1 … J_n] (…, 6, n), J_k = [u_k ; (B_k − H) × u_k] (Eq. 5; B_k − H = R B'_k)."""
    u, _ = cable_directions(attachments, ends)
    B = np.broadcast_to(validation.array(attachments, "attachments"), u.shape)
    H = validation.array(com, "com")
    lever = B - H[..., None, :]
    return np.swapaxes(np.concatenate([u, cross3(lever, u)], axis=-1), -1, -2)


def rigid_body_tensions(ends, com, rotation, attachment_offsets_body_m, mass_kg: float, inertia_body_kgm2,
                        tension_limits_n, accel_mps2=None, omega_radps=None, omega_dot_radps2=None,
                        gravity_mps2: float = DEFAULT_GRAVITY_MPS2,
                        residual_tol_n: float = 1e-6) -> TensionResult:
    """6-row wrench J^T T = F (Eqs. 4–6) with distinct attachments B_k = H + R B'_k; least-squares T.

    ends (…, n, 3); com (…, 3); rotation (…, 3, 3); attachment offsets (n, 3) in {O_B}; inertia_body_kgm2
    (3,) principal moments; F = [m(v̇ − g); I_W σ̇ + σ × I_W σ], I_W = R diag(I) Rᵀ. The residual ‖J^T T − F‖
    (N and N·m mixed, as in Eq. 4) is reported; feasible needs residual ≤ residual_tol_n and bounds.
    """
    P = validation.array(ends, "ends")
    H = validation.array(com, "com")
    R = validation.array(rotation, "rotation")
    b = validation.array(attachment_offsets_body_m, "attachment_offsets_body_m")
    if b.ndim != 2 or b.shape[-1] != 3 or b.shape[0] != P.shape[-2]:
        raise ValueError(f"attachment_offsets_body_m: expected ({P.shape[-2]}, 3), got {b.shape}")
    inertia = validation.vector3(inertia_body_kgm2, "inertia_body_kgm2")
    if np.any(inertia < 0):
        raise ValueError("inertia_body_kgm2: expected 3 non-negative principal moments")
    tmin, tmax = tension_limits(tension_limits_n)
    B = H[..., None, :] + np.einsum("...ij,kj->...ki", R, b)
    JT = wrench_matrix(P, B, H)
    batch = JT.shape[:-2]
    n = JT.shape[-1]
    f = load_vector(mass_kg, accel_mps2, gravity_mps2, batch)
    IW = np.einsum("...ij,j,...kj->...ik", R, inertia, R)
    w = np.zeros(3) if omega_radps is None else validation.array(omega_radps, "omega_radps")
    wd = np.zeros(3) if omega_dot_radps2 is None else validation.array(omega_dot_radps2, "omega_dot_radps2")
    moment = np.einsum("...ij,...j->...i", IW, wd) + np.cross(w, np.einsum("...ij,...j->...i", IW, w))
    F = np.concatenate([f, np.broadcast_to(moment, batch + (3,))], axis=-1)
    T = np.einsum("...ij,...j->...i", np.linalg.pinv(JT), F)
    resid = np.linalg.norm(np.einsum("...ij,...j->...i", JT, T) - F, axis=-1)
    sv = np.linalg.svd(JT, compute_uv=False)
    singular = sv[..., min(n, 6) - 1] < DET_TOL
    code = reason_codes(T, tmin, tmax, singular, resid > residual_tol_n)
    return TensionResult(tensions_n=T, feasible=code == OK, reason_code=code, residual_n=resid)


def virtual_apex_ends(com, rotation, attachment_offsets_body_m, cable_length_m: float,
                      apex_depth_m: float) -> np.ndarray:
    """Robot ends of the "virtual apex" construction (spec §2.4, rigid-body mode).

    C = H − h_c ẑ; P_k = B_k + L (B_k − C)/‖B_k − C‖: every cable line and gravity pass through C, so the
    moment about C balances identically and the 3 force rows fix T. Returns (…, n, 3).
    """
    H = validation.array(com, "com")
    R = validation.array(rotation, "rotation")
    b = validation.array(attachment_offsets_body_m, "attachment_offsets_body_m")
    L = validation.positive(cable_length_m, "cable_length_m")
    hc = validation.positive(apex_depth_m, "apex_depth_m")
    B = H[..., None, :] + np.einsum("...ij,kj->...ki", R, b)
    C = H - np.array([0.0, 0.0, hc])
    d = B - C[..., None, :]
    nd = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(nd < 1e-12):
        raise ValueError("apex_depth_m: the apex coincides with an attachment point")
    return B + L * d / nd


def forward_statics(ends, attachment_offsets_body_m, cable_length_m: float, mass_kg: float, inertia_body_kgm2,
                    tension_limits_n, initial_com_m, initial_euler_rad=(0.0, 0.0, 0.0),
                    gravity_mps2: float = DEFAULT_GRAVITY_MPS2, fix_orientation: Optional[bool] = None,
                    tol: float = 1e-12, max_iter: int = 500) -> ForwardStaticsResult:
    """Forward static solver (validation, spec §2.4): min z_com s.t. ‖P_k − B_k(H, R)‖ ≤ L, by SLSQP from
    the given pose; T then from Eq. 4 by least squares with the residual reported.

    fix_orientation: keep R at the initial value (default: True when all attachments coincide — the lumped
    model, whose orientation is free and irrelevant — else False).
    """
    from scipy.optimize import minimize

    P = validation.array(ends, "ends")
    b = validation.array(attachment_offsets_body_m, "attachment_offsets_body_m")
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"ends: expected (n, 3), got {P.shape}")
    if b.shape != P.shape:
        raise ValueError(f"attachment_offsets_body_m: expected {P.shape}, got {b.shape}")
    L = validation.positive(cable_length_m, "cable_length_m")
    H0 = validation.vector3(initial_com_m, "initial_com_m")
    e0 = validation.vector3(initial_euler_rad, "initial_euler_rad")
    if fix_orientation is None:
        fix_orientation = bool(np.allclose(b, b[0]))

    def unpack(x):
        e = e0 if fix_orientation else x[3:]
        return x[:3], e, rotation_zyx(e)

    def cons(x):
        H, _, R = unpack(x)
        B = H + b @ R.T
        return (L * L - np.sum((P - B) ** 2, axis=1)) / L

    def cons_jac(x):
        H, e, R = unpack(x)
        B = H + b @ R.T
        J = np.zeros((len(P), len(x)))
        J[:, :3] = 2.0 * (P - B) / L
        if not fix_orientation:
            h = 1e-7
            for i in range(3):
                ep = e.copy()
                ep[i] += h
                Bp = H + b @ rotation_zyx(ep).T
                J[:, 3 + i] = ((-np.sum((P - Bp) ** 2, axis=1)) - (-np.sum((P - B) ** 2, axis=1))) / (h * L)
        return J

    x0 = H0.copy() if fix_orientation else np.concatenate([H0, e0])
    grad = np.zeros(len(x0))
    grad[2] = 1.0
    res = minimize(lambda x: x[2], x0, jac=lambda x: grad, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                   options={"ftol": tol, "maxiter": max_iter})
    H, e, R = unpack(res.x)
    B = H + b @ R.T
    inertia = validation.array(inertia_body_kgm2, "inertia_body_kgm2")
    tr = rigid_body_tensions(P, H, R, b, mass_kg, inertia, tension_limits_n, gravity_mps2=gravity_mps2)
    lengths = np.linalg.norm(P - B, axis=1)
    ok = bool(res.success) and bool(np.all(lengths <= L * (1 + 1e-6)))
    return ForwardStaticsResult(com_m=H, euler_rad=np.asarray(e, float), rotation=R, attachments_m=B,
                                cable_lengths_m=lengths, tensions=tr, success=ok, message=str(res.message))


def tensions_rig(rig, ends, position_m, accel_mps2=None) -> TensionResult:
    """Tensions at zero orientation with the rig's mass, limits, gravity and attachment: the lumped model
    (`tensions`) when all attachments coincide, else the 6-row rigid-body wrench (`rigid_body_tensions`)."""
    try:
        n = rig.n_robots
        offs = np.asarray(rig.object.attachment_offsets_m(n), float)
        mass, limits, g = rig.object.mass_kg, rig.tension_limits_n, rig.gravity_mps2
        obj = rig.object
    except AttributeError as exc:
        raise ValueError(f"rig: not a RigConfig-like object ({exc})") from exc
    H = as_points(position_m)
    if np.allclose(offs, offs[0]):
        return tensions(ends, H[..., None, :] + offs, mass, limits, accel_mps2, g)
    inertia = cylinder_inertia(mass, obj.radius_m, obj.height_m) if getattr(obj, "shape", "") == "cylinder" \
        else np.full(3, 0.4 * mass * obj.radius_m ** 2)
    R = np.broadcast_to(np.eye(3), H.shape[:-1] + (3, 3))
    return rigid_body_tensions(ends, H, R, offs, mass, inertia, limits, accel_mps2, gravity_mps2=g)
