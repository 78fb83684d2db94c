"""Cable statics of the suspended object (spec §2.3–§2.5, Eqs. 2–6; §10.6 Fig. 20 team sizes).

Sign convention (spec §2.4): the cable forces on the object are Σ T_k u_k with u_k the unit vector from the
attachment B_k toward the robot end P_k; Newton gives Σ T_k u_k + m g = m v̇, so the force rows read

    U T = m (v̇ − g),   g = [0, 0, −g],  U = [u_1 … u_n]  (3 × n)

Tensions are always equilibrium solutions; they are NEVER clamped. A solution outside [T_min, T_max] (or a
geometry without a solution) is returned as it is and flagged infeasible with a reason code.

Contents
* `cable_directions`            Eq. 3: unit cable directions u_k and lengths.
* `tensions` (`solve_tensions`) lumped attachment, batched: n = 2 planar model, n = 3 exact solve,
                                n ≥ 4 least-variance distribution with bounds (exact small QP).
* `wrench_matrix`, `rigid_body_tensions`   Eqs. 4–6, 6-row wrench with least-squares T and residual.
* `virtual_apex_ends`           §2.4 rigid-body construction placing every cable through one point C.
* `forward_statics`             §2.4 forward static solver (SLSQP, min COM height), validation only.
* `place_anchors`, `place_anchors_along`   §2.5 / §8.3 robot-end placement by least tension variance.

All batch functions are vectorised over leading axes and do not modify their inputs.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property
from typing import Optional, Sequence

import numpy as np

from . import kinematics as kin
from .geometry import cross3

# ----------------------------------------------------------------------------------------------------
# reason codes
REASON_NAMES = ("ok", "singular", "out_of_plane", "negative", "slack", "over_limit")
OK, SINGULAR, OUT_OF_PLANE, NEGATIVE, SLACK, OVER_LIMIT = range(6)

DEFAULT_GRAVITY_MPS2 = 9.81
RESIDUAL_TOL_N = 1e-9  # equilibrium residual accepted as exact (out-of-plane test for n = 2)
TENSION_TOL_N = 1e-9  # rounding allowance on the bounds for a bounded (active-set) solution
_DET_TOL = 1e-9  # |det U| of unit vectors (n = 3) / third singular value (n ≥ 4): singular below this


def _arr(value, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a numeric array, got {type(value).__name__}") from exc
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains non-finite values")
    return a


def _limits(tension_limits_n):
    t = _arr(tension_limits_n, "tension_limits_n")
    if t.shape != (2,):
        raise ValueError(f"tension_limits_n: expected (T_min, T_max), got shape {t.shape}")
    tmin, tmax = float(t[0]), float(t[1])
    if not (0.0 < tmin < tmax):
        raise ValueError(f"tension_limits_n: need 0 < T_min < T_max, got ({tmin}, {tmax})")
    return tmin, tmax


def _positive(value, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name}: must be a positive number, got {value!r}")
    return v


def load_vector(mass_kg: float, accel_mps2=None, gravity_mps2: float = DEFAULT_GRAVITY_MPS2,
                batch_shape=()) -> np.ndarray:
    """f = m (v̇ − g) with g = [0, 0, −gravity] (spec §2.4, top block of Eq. 6); shape batch + (3,)."""
    m = _positive(mass_kg, "mass_kg")
    g = _positive(gravity_mps2, "gravity_mps2")
    a = np.zeros(3) if accel_mps2 is None else _arr(accel_mps2, "accel_mps2")
    if a.shape[-1:] != (3,):
        raise ValueError(f"accel_mps2: expected shape (..., 3), got {a.shape}")
    f = m * (a + np.array([0.0, 0.0, g]))
    return np.broadcast_to(f, np.broadcast_shapes(f.shape, tuple(batch_shape) + (3,)))


def rotation_zyx(euler_rad) -> np.ndarray:
    """R = Rz(α3) Ry(α2) Rx(α1) for euler (..., 3) = (α1, α2, α3) (spec §1.1 [DESIGN CHOICE])."""
    e = _arr(euler_rad, "euler_rad")
    if e.shape[-1:] != (3,):
        raise ValueError(f"euler_rad: expected (..., 3), got {e.shape}")
    c1, c2, c3 = np.cos(e[..., 0]), np.cos(e[..., 1]), np.cos(e[..., 2])
    s1, s2, s3 = np.sin(e[..., 0]), np.sin(e[..., 1]), np.sin(e[..., 2])
    R = np.empty(e.shape[:-1] + (3, 3))
    R[..., 0, 0] = c3 * c2
    R[..., 0, 1] = c3 * s2 * s1 - s3 * c1
    R[..., 0, 2] = c3 * s2 * c1 + s3 * s1
    R[..., 1, 0] = s3 * c2
    R[..., 1, 1] = s3 * s2 * s1 + c3 * c1
    R[..., 1, 2] = s3 * s2 * c1 - c3 * s1
    R[..., 2, 0] = -s2
    R[..., 2, 1] = c2 * s1
    R[..., 2, 2] = c2 * c1
    return R


# ----------------------------------------------------------------------------------------------------
# Eq. 3
def cable_directions(attachments, ends):
    """Unit cable directions u_k = (P_k − B_k)/‖P_k − B_k‖ and lengths (spec Eq. 3).

    attachments: broadcastable to ends (…, n, 3) — for the lumped model pass A[..., None, :];
    ends: (…, n, 3). Returns (u (…, n, 3), lengths (…, n)).
    """
    P = _arr(ends, "ends")
    B = _arr(attachments, "attachments")
    if P.ndim < 2 or P.shape[-1] != 3:
        raise ValueError(f"ends: expected shape (..., n, 3), got {P.shape}")
    try:
        B = np.broadcast_to(B, P.shape)
    except ValueError as exc:
        raise ValueError(f"attachments: shape {B.shape} does not broadcast to ends {P.shape} "
                         "(lumped model: pass A[..., None, :])") from exc
    d = P - B
    length = np.linalg.norm(d, axis=-1)
    if np.any(length <= 1e-12):
        raise ValueError("ends: a robot end coincides with its attachment point (zero cable length)")
    return d / length[..., None], length


# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TensionResult:
    """Cable tensions from equilibrium (spec §2.4); never clamped.

    tensions_n (…, n); feasible (…) — exact equilibrium with T_min ≤ T ≤ T_max; reason_code (…) index
    into REASON_NAMES (priority singular > out_of_plane > negative > slack > over_limit); residual_n (…)
    the equilibrium residual ‖U T − f‖ (force rows, or the 6-row wrench for the rigid body).
    """

    tensions_n: np.ndarray
    feasible: np.ndarray
    reason_code: np.ndarray
    residual_n: np.ndarray

    @property
    def reason(self) -> np.ndarray:
        return np.asarray(REASON_NAMES, dtype=object)[self.reason_code]


def _reason_codes(T, tmin, tmax, singular, out_of_plane, tol=TENSION_TOL_N):
    code = np.full(T.shape[:-1], OK, dtype=np.int8)
    over = np.any(T > tmax + tol, axis=-1)
    slack = np.any(T < tmin - tol, axis=-1)
    neg = np.any(T < 0.0, axis=-1)
    for mask, c in ((over, OVER_LIMIT), (slack, SLACK), (neg, NEGATIVE), (out_of_plane, OUT_OF_PLANE),
                    (singular, SINGULAR)):
        code = np.where(mask, c, code)
    return code


def _solve3(U, f):
    """T = U^{-1} f for U (N,3,3) with columns u_k, by cofactors (batched); returns (T, det)."""
    u1, u2, u3 = U[..., :, 0], U[..., :, 1], U[..., :, 2]
    c23, c31, c12 = cross3(u2, u3), cross3(u3, u1), cross3(u1, u2)
    det = np.einsum("...i,...i->...", u1, c23)
    safe = np.where(np.abs(det) < 1e-300, 1.0, det)
    T = np.stack([np.einsum("...i,...i->...", c, f) for c in (c23, c31, c12)], axis=-1) / safe[..., None]
    return T, det


def _planar2(U, f):
    """n = 2 planar model: least squares in the plane of the two cables; returns (T, residual vector)."""
    G = np.einsum("...ik,...il->...kl", U, U)
    rhs = np.einsum("...ik,...i->...k", U, f)
    det = G[..., 0, 0] * G[..., 1, 1] - G[..., 0, 1] * G[..., 1, 0]
    safe = np.where(np.abs(det) < 1e-300, 1.0, det)
    T = np.stack([G[..., 1, 1] * rhs[..., 0] - G[..., 0, 1] * rhs[..., 1],
                  G[..., 0, 0] * rhs[..., 1] - G[..., 1, 0] * rhs[..., 0]], axis=-1) / safe[..., None]
    return T, det


def _least_variance_unbounded(U, f):
    """min Σ(T − T̄)² s.t. U T = f in closed form via the null space (n ≥ 4).

    Returns T (N,n), T0 (min-norm particular solution), null basis Nb (N,n,d), Q = NbᵀCNb, c = NbᵀCT0,
    third singular value s3 (rank test).
    """
    n = U.shape[-1]
    Uu, S, Vh = np.linalg.svd(U, full_matrices=True)
    s3 = S[..., 2]
    safe = np.where(S < 1e-300, 1.0, S)
    T0 = np.einsum("...ki,...k->...i", Vh[..., :3, :], np.einsum("...ik,...i->...k", Uu, f) / safe)
    Nb = np.swapaxes(Vh[..., 3:, :], -1, -2)  # (N, n, d)
    C = np.eye(n) - 1.0 / n
    CN = C @ Nb
    Q = np.swapaxes(Nb, -1, -2) @ CN
    c = np.einsum("...kd,...k->...d", CN, T0)
    z = -np.einsum("...ij,...j->...i", np.linalg.pinv(Q), c)
    T = T0 + np.einsum("...kd,...d->...k", Nb, z)
    return T, T0, Nb, Q, c, s3


def _bounded_least_variance(T0, Nb, Q, c, tmin, tmax):
    """Exact bounded least-variance QP in null-space coordinates z (T = T0 + Nb z), batched.

    min zᵀQz + 2cᵀz  s.t.  T_min ≤ T0 + Nb z ≤ T_max.  Q is positive definite when 1 ∉ null(U). With
    d = n − 3 ≤ 2 (n ≤ 5) the optimum is the minimiser on the affine hull of some set of ≤ d linearly
    independent active constraints; all such sets are enumerated (an exhaustive active-set method) and
    the feasible candidate of least objective is returned. Returns (T (N,n), found (N,)).
    """
    N, n, d = Nb.shape
    A = np.concatenate([Nb, -Nb], axis=1)  # (N, 2n, d):  A z ≤ b
    b = np.concatenate([tmax - T0, T0 - tmin], axis=1)
    best_obj = np.full(N, np.inf)
    best_z = np.zeros((N, d))
    tol = TENSION_TOL_N
    for k in range(0, d + 1):
        for W in itertools.combinations(range(2 * n), k):
            if k == 0:
                try:
                    z = -np.linalg.solve(Q, c[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    z = -np.einsum("...ij,...j->...i", np.linalg.pinv(Q), c)
                ok = np.ones(N, dtype=bool)
            else:
                W = list(W)
                # skip sets holding both bounds of one cable (dependent rows)
                if len({w % n for w in W}) < k:
                    continue
                AW = A[:, W, :]
                K = np.zeros((N, d + k, d + k))
                K[:, :d, :d] = Q
                K[:, :d, d:] = np.swapaxes(AW, 1, 2)
                K[:, d:, :d] = AW
                rhs = np.concatenate([-c, b[:, W]], axis=1)
                det = np.linalg.det(K)
                ok = np.abs(det) > 1e-12
                Ks = np.where(ok[:, None, None], K, np.eye(d + k))
                z = np.linalg.solve(Ks, rhs[..., None])[:, :d, 0]
            viol = np.einsum("nij,nj->ni", A, z) - b
            ok &= np.all(viol <= tol, axis=1)
            obj = np.einsum("ni,nij,nj->n", z, Q, z) + 2.0 * np.einsum("ni,ni->n", c, z)
            better = ok & (obj < best_obj)
            best_obj = np.where(better, obj, best_obj)
            best_z = np.where(better[:, None], z, best_z)
    found = np.isfinite(best_obj)
    return T0 + np.einsum("nkd,nd->nk", Nb, best_z), found


def tensions_from_directions(U, f, tension_limits_n, residual_tol_n: float = RESIDUAL_TOL_N) -> TensionResult:
    """Tensions from unit directions as columns U (…, 3, n) and loads f (…, 3) (lumped model, §2.4)."""
    U = _arr(U, "U")
    f = _arr(f, "f")
    if U.ndim < 2 or U.shape[-2] != 3:
        raise ValueError(f"U: expected (..., 3, n), got {U.shape}")
    n = U.shape[-1]
    if n < 2:
        raise ValueError(f"U: need at least 2 cables, got {n}")
    tmin, tmax = _limits(tension_limits_n)
    batch = np.broadcast_shapes(U.shape[:-2], f.shape[:-1])
    Uf = np.broadcast_to(U, batch + (3, n)).reshape(-1, 3, n)
    ff = np.broadcast_to(f, batch + (3,)).reshape(-1, 3)
    M = Uf.shape[0]
    singular = np.zeros(M, dtype=bool)
    out_of_plane = np.zeros(M, dtype=bool)
    if n == 2:
        T, det = _planar2(Uf, ff)
        singular = np.abs(det) < _DET_TOL ** 2
    elif n == 3:
        T, det = _solve3(Uf, ff)
        singular = np.abs(det) < _DET_TOL
    else:
        T, T0, Nb, Q, c, s3 = _least_variance_unbounded(Uf, ff)
        singular = s3 < _DET_TOL
        viol = np.any((T < tmin - TENSION_TOL_N) | (T > tmax + TENSION_TOL_N), axis=1) & ~singular
        if np.any(viol):
            idx = np.nonzero(viol)[0]
            Tb, found = _bounded_least_variance(T0[idx], Nb[idx], Q[idx], c[idx], tmin, tmax)
            T = T.copy()
            T[idx[found]] = Tb[found]
    resid = np.linalg.norm(np.einsum("nik,nk->ni", Uf, T) - ff, axis=-1)
    if n == 2:
        out_of_plane = (resid > residual_tol_n) & ~singular
    else:  # an inexact solve of a square / redundant system means an ill-conditioned cable matrix
        singular = singular | (resid > residual_tol_n)
    code = _reason_codes(T, tmin, tmax, singular, out_of_plane)
    return TensionResult(tensions_n=T.reshape(batch + (n,)), feasible=(code == OK).reshape(batch),
                         reason_code=code.reshape(batch), residual_n=resid.reshape(batch))


def tensions(ends, attachments, mass_kg: float, tension_limits_n, accel_mps2=None,
             gravity_mps2: float = DEFAULT_GRAVITY_MPS2, residual_tol_n: float = RESIDUAL_TOL_N) -> TensionResult:
    """Cable tensions for the lumped / point-mass model, batched (spec §2.4).

    ends (…, n, 3); attachments broadcastable to ends (lumped: A[..., None, :]); accel_mps2 (…, 3) or
    None (quasi-static). Solves U T = m(v̇ − g):
    * n = 2: planar model — least squares in the plane of the two cables; an out-of-plane residual above
      `residual_tol_n` is reported as infeasible ('out_of_plane') [spec §2.4 DESIGN CHOICE];
    * n = 3: exact solve; coplanar cables (|det U| < 1e-9) are 'singular';
    * n ≥ 4: least-variance distribution min Σ(T−T̄)² s.t. U T = f, T_min ≤ T ≤ T_max — closed form via
      the null space, and only when that violates a bound the exact bounded QP; when no bounded solution
      exists the unbounded least-variance T is returned with its violation as the reason.
    """
    u, _ = cable_directions(attachments, ends)
    f = load_vector(mass_kg, accel_mps2, gravity_mps2)
    return tensions_from_directions(np.swapaxes(u, -1, -2), f, tension_limits_n, residual_tol_n)


solve_tensions = tensions


def lumped_attachment(position_m, attachment_offset_m=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A = H + B' for the lumped model at zero orientation (Eq. 2 with R = I); (…, 3)."""
    return _arr(position_m, "position_m") + _arr(attachment_offset_m, "attachment_offset_m")


# ----------------------------------------------------------------------------------------------------
# Rigid body, Eqs. 4–6
def wrench_matrix(ends, attachments, com) -> np.ndarray:
    """J^T = [J_1 … J_n] (…, 6, n), J_k = [u_k ; (B_k − H) × u_k] (Eq. 5; B_k − H = R B'_k)."""
    u, _ = cable_directions(attachments, ends)
    B = np.broadcast_to(_arr(attachments, "attachments"), u.shape)
    H = _arr(com, "com")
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
    P = _arr(ends, "ends")
    H = _arr(com, "com")
    R = _arr(rotation, "rotation")
    b = _arr(attachment_offsets_body_m, "attachment_offsets_body_m")
    if b.ndim != 2 or b.shape[-1] != 3 or b.shape[0] != P.shape[-2]:
        raise ValueError(f"attachment_offsets_body_m: expected ({P.shape[-2]}, 3), got {b.shape}")
    inertia = _arr(inertia_body_kgm2, "inertia_body_kgm2")
    if inertia.shape != (3,) or np.any(inertia < 0):
        raise ValueError("inertia_body_kgm2: expected 3 non-negative principal moments")
    tmin, tmax = _limits(tension_limits_n)
    B = H[..., None, :] + np.einsum("...ij,kj->...ki", R, b)
    JT = wrench_matrix(P, B, H)
    batch = JT.shape[:-2]
    n = JT.shape[-1]
    f = load_vector(mass_kg, accel_mps2, gravity_mps2, batch)
    IW = np.einsum("...ij,j,...kj->...ik", R, inertia, R)
    w = np.zeros(3) if omega_radps is None else _arr(omega_radps, "omega_radps")
    wd = np.zeros(3) if omega_dot_radps2 is None else _arr(omega_dot_radps2, "omega_dot_radps2")
    moment = np.einsum("...ij,...j->...i", IW, wd) + np.cross(w, np.einsum("...ij,...j->...i", IW, w))
    F = np.concatenate([f, np.broadcast_to(moment, batch + (3,))], axis=-1)
    T = np.einsum("...ij,...j->...i", np.linalg.pinv(JT), F)
    resid = np.linalg.norm(np.einsum("...ij,...j->...i", JT, T) - F, axis=-1)
    sv = np.linalg.svd(JT, compute_uv=False)
    singular = sv[..., min(n, 6) - 1] < _DET_TOL
    code = _reason_codes(T, tmin, tmax, singular, resid > residual_tol_n)
    return TensionResult(tensions_n=T, feasible=code == OK, reason_code=code, residual_n=resid)


def virtual_apex_ends(com, rotation, attachment_offsets_body_m, cable_length_m: float,
                      apex_depth_m: float) -> np.ndarray:
    """Robot ends of the "virtual apex" construction (spec §2.4, rigid-body mode).

    C = H − h_c ẑ; P_k = B_k + L (B_k − C)/‖B_k − C‖: every cable line and gravity pass through C, so the
    moment about C balances identically and the 3 force rows fix T. Returns (…, n, 3).
    """
    H = _arr(com, "com")
    R = _arr(rotation, "rotation")
    b = _arr(attachment_offsets_body_m, "attachment_offsets_body_m")
    L = _positive(cable_length_m, "cable_length_m")
    hc = _positive(apex_depth_m, "apex_depth_m")
    B = H[..., None, :] + np.einsum("...ij,kj->...ki", R, b)
    C = H - np.array([0.0, 0.0, hc])
    d = B - C[..., None, :]
    nd = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(nd < 1e-12):
        raise ValueError("apex_depth_m: the apex coincides with an attachment point")
    return B + L * d / nd


@dataclass(frozen=True)
class ForwardStaticsResult:
    """Static equilibrium pose for given robot ends (spec §2.4 forward solver)."""

    com_m: np.ndarray
    euler_rad: np.ndarray
    rotation: np.ndarray
    attachments_m: np.ndarray
    cable_lengths_m: np.ndarray
    tensions: TensionResult
    success: bool
    message: str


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

    P = _arr(ends, "ends")
    b = _arr(attachment_offsets_body_m, "attachment_offsets_body_m")
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"ends: expected (n, 3), got {P.shape}")
    if b.shape != P.shape:
        raise ValueError(f"attachment_offsets_body_m: expected {P.shape}, got {b.shape}")
    L = _positive(cable_length_m, "cable_length_m")
    H0 = _arr(initial_com_m, "initial_com_m")
    e0 = _arr(initial_euler_rad, "initial_euler_rad")
    if H0.shape != (3,) or e0.shape != (3,):
        raise ValueError("initial_com_m/initial_euler_rad: expected 3 numbers each")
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
    inertia = _arr(inertia_body_kgm2, "inertia_body_kgm2")
    tr = rigid_body_tensions(P, H, R, b, mass_kg, inertia, tension_limits_n, gravity_mps2=gravity_mps2)
    lengths = np.linalg.norm(P - B, axis=1)
    ok = bool(res.success) and bool(np.all(lengths <= L * (1 + 1e-6)))
    return ForwardStaticsResult(com_m=H, euler_rad=np.asarray(e, float), rotation=R, attachments_m=B,
                                cable_lengths_m=lengths, tensions=tr, success=ok, message=str(res.message))


# ----------------------------------------------------------------------------------------------------
# §2.5 anchor placement
ANCHOR_REASONS = ("ok", "unreachable", "reach", "joint_limits", "separation", "singular", "out_of_plane",
                  "negative", "slack", "over_limit", "not_converged")


@dataclass(frozen=True)
class AnchorPlacement:
    """Robot-end placement for payload positions (spec §2.5).

    ends_m (…, n, 3); tensions_n (…, n) exact equilibrium tensions (never clamped); feasible (…);
    reason_code (…) index into ANCHOR_REASONS; objective (…) Var(T)/T̄² + w_c Σ‖P − P_prev‖²/L²;
    attachment_m (…, 3); angles_rad (…, n, 2) = (ψ_k, β_k); residual_n (…) equilibrium residual.
    """

    ends_m: np.ndarray
    tensions_n: np.ndarray
    feasible: np.ndarray
    reason_code: np.ndarray
    objective: np.ndarray
    attachment_m: np.ndarray
    angles_rad: np.ndarray
    residual_n: np.ndarray

    @property
    def reason(self) -> np.ndarray:
        return np.asarray(ANCHOR_REASONS, dtype=object)[self.reason_code]


@dataclass(frozen=True)
class AnchorProblem:
    """Fixed data of the §2.5 problem (plain arrays; see `anchor_problem_from_rig`).

    reach_margin: m_r (spec default 0.02); min_separation_m: d_safe; beta_min_rad: ends above the object,
    β ≥ β_min [DESIGN CHOICE 1°]; enforce_joint_limits: IK must exist *within the joint limits* (True,
    default) or only inside the reach shell (False, the spec's "same as the reach shell").
    """

    bases_m: np.ndarray
    links_m: np.ndarray
    joint_limits_rad: np.ndarray
    cable_length_m: float
    mass_kg: float
    tension_limits_n: tuple
    attachment_offset_m: np.ndarray
    gravity_mps2: float = DEFAULT_GRAVITY_MPS2
    min_separation_m: float = 1.0
    reach_margin: float = 0.02
    beta_min_rad: float = np.radians(1.0)
    enforce_joint_limits: bool = True

    @property
    def n(self) -> int:
        return int(self.bases_m.shape[0])

    @cached_property
    def shoulders_m(self) -> np.ndarray:
        s = self.bases_m.copy()
        s[:, 2] += self.links_m[:, 0]
        return s

    @cached_property
    def scale_len_m(self) -> float:
        """Length scale of the reach constraints: mean a2 + a3."""
        return float(np.mean(self.links_m[:, 1] + self.links_m[:, 2]))

    @cached_property
    def robot_rows(self) -> np.ndarray:
        return np.arange(self.n)[None, :]

    @cached_property
    def pairs(self):
        """(i, j) index arrays of the robot pairs i < j."""
        return np.triu_indices(self.n, 1)

    @cached_property
    def reach_rows(self) -> int:
        """Number of smooth reach/IK constraints per robot (see `_reach_constraints`)."""
        if not self.enforce_joint_limits:
            return 2
        lim = self.joint_limits_rad
        return 4 if np.all((lim[:, 0, 1] - lim[:, 0, 0]) >= 2 * np.pi - 1e-9) else 6

    @cached_property
    def ik_consts(self):
        lim = self.joint_limits_rad
        return (self.links_m[:, 1], self.links_m[:, 2], 0.5 * (lim[:, 1, 0] + lim[:, 1, 1]),
                0.5 * (lim[:, 1, 1] - lim[:, 1, 0]))

    @cached_property
    def branch_table(self):
        """(rho_lo (n,4), rho_hi (n,4), possible (n,4)) of `_branch_params`."""
        return _branch_params(self)


def make_anchor_problem(bases_m, links_m, joint_limits_rad, cable_length_m, mass_kg, tension_limits_n,
                        attachment_offset_m=(0.0, 0.0, 0.0), gravity_mps2=DEFAULT_GRAVITY_MPS2,
                        min_separation_m=1.0, reach_margin=0.02, beta_min_rad=np.radians(1.0),
                        enforce_joint_limits=True) -> AnchorProblem:
    """Validated `AnchorProblem` from plain arrays."""
    bases, links, limits = kin.validate_robot_arrays(bases_m, links_m, joint_limits_rad)
    if bases.ndim != 2 or links.shape != bases.shape:
        raise ValueError(f"bases_m/links_m: expected matching (n,3), got {bases.shape} and {links.shape}")
    n = bases.shape[0]
    if n < 2:
        raise ValueError(f"bases_m: need at least 2 robots, got {n}")
    limits = np.broadcast_to(limits, (n, 3, 2)).copy()
    off = _arr(attachment_offset_m, "attachment_offset_m")
    if off.shape != (3,):
        raise ValueError(f"attachment_offset_m: expected 3 numbers (lumped attachment), got {off.shape}")
    if not 0.0 <= reach_margin < 0.5:
        raise ValueError(f"reach_margin: must be in [0, 0.5), got {reach_margin}")
    if min_separation_m < 0:
        raise ValueError(f"min_separation_m: must be ≥ 0, got {min_separation_m}")
    if not 0.0 <= beta_min_rad < np.pi / 2:
        raise ValueError(f"beta_min_rad: must be in [0, π/2), got {beta_min_rad}")
    tl = _limits(tension_limits_n)
    return AnchorProblem(bases_m=bases.copy(), links_m=links.copy(), joint_limits_rad=limits,
                         cable_length_m=_positive(cable_length_m, "cable_length_m"),
                         mass_kg=_positive(mass_kg, "mass_kg"), tension_limits_n=tl,
                         attachment_offset_m=off.copy(), gravity_mps2=_positive(gravity_mps2, "gravity_mps2"),
                         min_separation_m=float(min_separation_m), reach_margin=float(reach_margin),
                         beta_min_rad=float(beta_min_rad), enforce_joint_limits=bool(enforce_joint_limits))


def anchor_problem_from_rig(rig, **overrides) -> AnchorProblem:
    """`AnchorProblem` from a RigConfig-like object (duck-typed: bases_m, links_m, joint_limits_rad,
    cable.length_m, object.mass_kg, object.attachment_offsets_m(n), tension_limits_n, gravity_mps2,
    min_robot_separation_m). Only the lumped attachment is supported (spec §2.5)."""
    try:
        bases, links, limits = kin.rig_arrays(rig)
        offs = np.asarray(rig.object.attachment_offsets_m(rig.n_robots), float)
        kw = dict(cable_length_m=rig.cable.length_m, mass_kg=rig.object.mass_kg,
                  tension_limits_n=tuple(rig.tension_limits_n), gravity_mps2=rig.gravity_mps2,
                  min_separation_m=rig.min_robot_separation_m)
    except AttributeError as exc:
        raise ValueError(f"rig: not a RigConfig-like object ({exc})") from exc
    if not np.allclose(offs, offs[0]):
        raise ValueError("rig.object.attachment: anchor placement (spec §2.5) supports the lumped model only")
    kw.update(overrides)
    return make_anchor_problem(bases, links, limits, attachment_offset_m=offs[0], **kw)


# --- batched solver of the §2.5 problem --------------------------------------------------------------
# Constraint scaling: every g_j ≥ 0 is made dimensionless (tension / (T_max − T_min), length / (a2 + a3),
# separation / d_safe, angle in rad) so that one set of tolerances fits all rigs.
_MARGIN = 1e-4  # inner margin δ on every scaled constraint (the result meets the exact constraints)
_PENALTY = 1e8  # ρ of the quadratic penalty on margin violations
_GAIN_TOL = 1e-3  # LM stops when an accepted step lowers Φ by less than this fraction
_FD_STEP = 1e-7


@dataclass(frozen=True)
class _Ctx:
    """Per-sample data aligned with the rows of x (internal)."""

    A: np.ndarray  # (K,3) attachment point
    f: np.ndarray  # (K,3) load m(v̇ − g)
    prev: Optional[np.ndarray]  # (K,n,3) previous ends (continuity) or None
    branch: np.ndarray  # (K,n) IK branch per robot
    psi_fix: np.ndarray  # (K,) n = 2: plane azimuth fixed by a horizontal load (NaN: free)
    x_ref: np.ndarray  # (K,nv) the start, for the tie-break pull
    sqrt_eps: float  # √ε of the tie-break pull ε‖x − x_ref‖²

    def take(self, idx) -> "_Ctx":
        return _Ctx(self.A[idx], self.f[idx], None if self.prev is None else self.prev[idx], self.branch[idx],
                    self.psi_fix[idx], self.x_ref[idx], self.sqrt_eps)

    def repeat(self, k: int) -> "_Ctx":
        r = lambda a: None if a is None else np.repeat(a, k, axis=0)
        return _Ctx(r(self.A), r(self.f), r(self.prev), r(self.branch), r(self.psi_fix), r(self.x_ref),
                    self.sqrt_eps)


def _n_vars(n: int) -> int:
    return 3 if n == 2 else 2 * n


def _ends_from_x(prob: AnchorProblem, x, A, psi_fix=None):
    """Ends on the cable spheres: P_k = A + L [cos β cos ψ, cos β sin ψ, sin β] (spec §2.5).
    n = 2: x = (ψ, β1, β2) with ψ2 = ψ1 + π (both cables in one vertical plane, planar model)."""
    n = prob.n
    if n == 2:
        p = x[:, 0] if psi_fix is None else np.where(np.isnan(psi_fix), x[:, 0], psi_fix)
        psi = np.stack([p, p + np.pi], axis=1)
        beta = x[:, 1:3]
    else:
        psi, beta = x[:, :n], x[:, n:]
    cb = np.cos(beta)
    U = np.stack([cb * np.cos(psi), cb * np.sin(psi), np.sin(beta)], axis=1)  # (M, 3, n) columns u_k
    P = A[:, None, :] + prob.cable_length_m * np.swapaxes(U, 1, 2)
    return P, U, psi, beta


def _x_from_ends(prob: AnchorProblem, P, A):
    d = P - A[:, None, :]
    psi = np.arctan2(d[..., 1], d[..., 0])
    beta = np.arcsin(np.clip(d[..., 2] / np.linalg.norm(d, axis=-1), -1.0, 1.0))
    if prob.n == 2:
        return np.concatenate([psi[:, :1], beta], axis=1)
    return np.concatenate([psi, beta], axis=1)


def _branch_params(prob: AnchorProblem):
    """Per robot and IK branch (order of `kinematics.BRANCH_NAMES`): the reach-radius interval
    [ρ_lo, ρ_hi] from the reach shell with margin m_r and (when enforced) the φ3 limits — on one elbow
    branch ρ² = a2² + a3² + 2 a2 a3 cos φ3 is monotonic in φ3 — and whether the branch is possible.
    Returns (rho_lo (n,4), rho_hi (n,4), possible (n,4))."""
    a2, a3 = prob.links_m[:, 1], prob.links_m[:, 2]
    lim = prob.joint_limits_rad
    lo_shell = np.abs(a2 - a3) * (1 + prob.reach_margin)
    hi_shell = (a2 + a3) * (1 - prob.reach_margin)

    def rho_of(phi3):
        return np.sqrt(np.maximum(a2 ** 2 + a3 ** 2 + 2 * a2 * a3 * np.cos(phi3), 0.0))

    los, his, poss = [], [], []
    for _front in (True, False):
        for up in (True, False):
            if not prob.enforce_joint_limits:
                los.append(lo_shell)
                his.append(hi_shell)
                poss.append(np.full(a2.shape, up))  # without limits the two elbows reach the same shell
                continue
            if up:
                l3, h3 = np.maximum(lim[:, 2, 0], -np.pi), np.minimum(lim[:, 2, 1], 0.0)
                rlo, rhi = rho_of(l3), rho_of(h3)
            else:
                l3, h3 = np.maximum(lim[:, 2, 0], 0.0), np.minimum(lim[:, 2, 1], np.pi)
                rlo, rhi = rho_of(h3), rho_of(l3)
            rlo, rhi = np.maximum(rlo, lo_shell), np.minimum(rhi, hi_shell)
            los.append(rlo)
            his.append(rhi)
            poss.append((l3 <= h3) & (rlo < rhi))
    return np.stack(los, 1), np.stack(his, 1), np.stack(poss, 1)


def _reach_constraints(prob: AnchorProblem, P, branch):
    """Smooth reach / IK constraints (metres, ≥ 0 feasible) of ends P (M,n,3) on IK branch (M,n):
    ρ − ρ_lo, ρ_hi − ρ (shell with margin m_r and φ3 limits) and, when joint limits are enforced, the φ2
    margins and a limited φ1's margins as arc lengths. Returns (M, n, k), k = 2, 4 or 6."""
    rlo_all, rhi_all, _ = prob.branch_table
    rows = prob.robot_rows
    rlo, rhi = rlo_all[rows, branch], rhi_all[rows, branch]
    rel = P - prob.shoulders_m
    rx, ry, rz = rel[..., 0], rel[..., 1], rel[..., 2]
    r2 = rx * rx + ry * ry
    rho = np.sqrt(r2 + rz * rz)
    k = prob.reach_rows
    out = np.empty(P.shape[:-1] + (k,))
    out[..., 0] = rho - rlo
    out[..., 1] = rhi - rho
    if k == 2:
        return out
    a2, a3, c2, hw2 = prob.ik_consts
    front = branch < 2
    r = np.sqrt(r2)
    D = np.clip((rho * rho - a2 * a2 - a3 * a3) / (2 * a2 * a3), -1.0, 1.0)
    sq = np.sqrt(1.0 - D * D)
    s3 = np.where((branch % 2) == 0, -sq, sq)  # sin φ3 (cos φ3 = D)
    p2 = np.arctan2(rz, np.where(front, r, -r)) - np.arctan2(a3 * s3, a2 + a3 * D)
    d2 = (p2 - c2 + np.pi) % kin.TWO_PI - np.pi
    out[..., 2] = (hw2 + d2) * rho
    out[..., 3] = (hw2 - d2) * rho
    if k == 6:
        lim = prob.joint_limits_rad
        full1 = (lim[:, 0, 1] - lim[:, 0, 0]) >= kin.TWO_PI - 1e-9
        f1 = np.arctan2(ry, rx) + np.where(front, 0.0, np.pi)
        c1, hw1 = 0.5 * (lim[:, 0, 0] + lim[:, 0, 1]), 0.5 * (lim[:, 0, 1] - lim[:, 0, 0])
        d1 = (f1 - c1 + np.pi) % kin.TWO_PI - np.pi
        out[..., 4] = np.where(full1, 1.0, (hw1 + d1) * r)
        out[..., 5] = np.where(full1, 1.0, (hw1 - d1) * r)
    return out


def _best_branch(prob: AnchorProblem, P):
    """Per robot the IK branch with the largest smooth-constraint margin at P (M,n,3) -> (M,n)."""
    _, _, poss = prob.branch_table
    scores = []
    for b in range(4):
        g = _reach_constraints(prob, P, np.full(P.shape[:-1], b))
        scores.append(np.where(poss[:, b], g.min(axis=-1), -np.inf))
    return np.argmax(np.stack(scores, -1), axis=-1)


def _directions(prob: AnchorProblem, x, psi_fix, derivs: bool = True):
    """Unit cable directions U (M,3,n) and their derivatives dU (M,nv,3,n) w.r.t. x (§2.5 parametrisation)."""
    n, M = prob.n, len(x)
    nv = _n_vars(n)
    if n == 2:
        free = np.isnan(psi_fix) if psi_fix is not None else np.ones(M, bool)
        p = x[:, 0] if psi_fix is None else np.where(free, x[:, 0], psi_fix)
        psi = np.stack([p, p + np.pi], axis=1)
        beta = x[:, 1:3]
    else:
        psi, beta = x[:, :n], x[:, n:]
    if not derivs:
        return None, None, psi, beta
    cb, sb, cp, sp = np.cos(beta), np.sin(beta), np.cos(psi), np.sin(psi)
    U = np.empty((M, 3, n))
    U[:, 0], U[:, 1], U[:, 2] = cb * cp, cb * sp, sb
    dpsi = np.zeros((M, 3, n))
    dpsi[:, 0], dpsi[:, 1] = -cb * sp, cb * cp
    dbeta = np.empty((M, 3, n))
    dbeta[:, 0], dbeta[:, 1], dbeta[:, 2] = -sb * cp, -sb * sp, cb
    dU = np.zeros((M, nv, 3, n))
    if n == 2:
        dU[:, 0] = dpsi * free[:, None, None]
        dU[:, 1, :, 0] = dbeta[:, :, 0]
        dU[:, 2, :, 1] = dbeta[:, :, 1]
    else:
        k = np.arange(n)
        dU[:, k, :, k] = dpsi.transpose(2, 0, 1)
        dU[:, n + k, :, k] = dbeta.transpose(2, 0, 1)
    return U, dU, psi, beta


def _var_columns(n: int):
    """Columns of x holding (ψ_k, β_k) of each robot (n = 2: ψ is shared)."""
    if n == 2:
        return np.array([0, 0]), np.array([1, 2])
    return np.arange(n), n + np.arange(n)


def _tensions_and_jac(prob: AnchorProblem, U, dU, f, jac: bool):
    """Tensions used inside the optimiser — n = 2 in-plane least squares, n = 3 exact, n ≥ 4 unbounded
    least variance (KKT, closed form) — smooth in x, with dT/dx (M,nv,n) by implicit differentiation."""
    n, M = prob.n, U.shape[0]
    if n == 3:
        u1, u2, u3 = U[:, :, 0], U[:, :, 1], U[:, :, 2]
        c23 = np.stack([u2[:, 1] * u3[:, 2] - u2[:, 2] * u3[:, 1], u2[:, 2] * u3[:, 0] - u2[:, 0] * u3[:, 2],
                        u2[:, 0] * u3[:, 1] - u2[:, 1] * u3[:, 0]], axis=1)
        c31 = np.stack([u3[:, 1] * u1[:, 2] - u3[:, 2] * u1[:, 1], u3[:, 2] * u1[:, 0] - u3[:, 0] * u1[:, 2],
                        u3[:, 0] * u1[:, 1] - u3[:, 1] * u1[:, 0]], axis=1)
        c12 = np.stack([u1[:, 1] * u2[:, 2] - u1[:, 2] * u2[:, 1], u1[:, 2] * u2[:, 0] - u1[:, 0] * u2[:, 2],
                        u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0]], axis=1)
        det = np.sum(u1 * c23, axis=1)
        bad = np.abs(det) < 1e-12
        inv = np.stack([c23, c31, c12], axis=1) / np.where(bad, 1.0, det)[:, None, None]
        T = np.einsum("mki,mi->mk", inv, f)
        dT = -np.einsum("mki,mji->mjk", inv, np.einsum("mjil,ml->mji", dU, T)) if jac else None
    elif n == 2:
        G = np.einsum("mik,mil->mkl", U, U)
        det = G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] * G[:, 1, 0]
        bad = np.abs(det) < 1e-12
        Ginv = np.stack([np.stack([G[:, 1, 1], -G[:, 0, 1]], 1), np.stack([-G[:, 1, 0], G[:, 0, 0]], 1)], 1)
        Ginv = Ginv / np.where(bad, 1.0, det)[:, None, None]
        T = np.einsum("mkl,mil,mi->mk", Ginv, U, f)
        dT = None
        if jac:
            res = f - np.einsum("mik,mk->mi", U, T)
            a = np.einsum("mjik,mi->mjk", dU, res) - np.einsum("mik,mjil,ml->mjk", U, dU, T)
            dT = np.einsum("mkl,mjl->mjk", Ginv, a)
    else:
        K = np.zeros((M, n + 3, n + 3))
        K[:, :n, :n] = np.eye(n) - 1.0 / n
        K[:, :n, n:] = np.swapaxes(U, 1, 2)
        K[:, n:, :n] = U
        det = np.linalg.det(K)
        bad = ~(np.abs(det) > 1e-12)
        K[bad] = np.eye(n + 3)
        Kinv = np.linalg.inv(K)
        sol = Kinv[:, :, n:] @ f[..., None]
        sol = sol[..., 0]
        T, lam = sol[:, :n], sol[:, n:]
        dT = None
        if jac:
            rhs = np.concatenate([np.einsum("mjil,mi->mjl", dU, lam), np.einsum("mjil,ml->mji", dU, T)], axis=2)
            dT = -np.einsum("mab,mjb->mja", Kinv[:, :n, :], rhs)
    if np.any(bad):
        T = np.where(bad[:, None], np.nan, T)
        if dT is not None:
            dT = np.where(bad[:, None, None], 0.0, dT)
    return T, dT


def _eval(prob: AnchorProblem, x, ctx: _Ctx, w_c: float, jac: bool = False):
    """Objective residuals r (Σ r² = Var(T)/T̄² + w_c Σ‖P − P_prev‖²/L² + ε‖x − x_ref‖²) and scaled
    constraints g ≥ 0; with `jac` also their Jacobians (M,R,nv), (M,m,nv) (analytic, except the reach
    rows: forward differences, one per angle type since each robot's reach depends on its own angles)."""
    n, M = prob.n, len(x)
    nv = _n_vars(n)
    tmin, tmax = prob.tension_limits_n
    L = prob.cable_length_m
    U, dU, psi, beta = _directions(prob, x, ctx.psi_fix)
    P = ctx.A[:, None, :] + L * np.swapaxes(U, 1, 2)
    T, dT = _tensions_and_jac(prob, U, dU, ctx.f, jac)
    bad = ~np.all(np.isfinite(T), axis=1)
    if np.any(bad):
        T = np.where(bad[:, None], 1e6, T)
    Tbar = np.mean(T, axis=1, keepdims=True)
    floor = 1e-3 * np.linalg.norm(ctx.f, axis=1, keepdims=True)
    S = np.maximum(np.abs(Tbar), floor)
    sn = np.sqrt(n)
    dev = T - Tbar
    r = [dev / (sn * S)]
    span = tmax - tmin
    scale_len = prob.scale_len_m
    reach = _reach_constraints(prob, P, ctx.branch)  # (M,n,k)
    kr = reach.shape[-1]
    g = [(T - tmin) / span, (tmax - T) / span, beta - prob.beta_min_rad, np.pi / 2 - beta,
         reach.reshape(M, -1) / scale_len]
    iu, ju = prob.pairs
    use_sep = prob.min_separation_m > 0 and n > 1
    if use_sep:
        dPij = P[:, iu] - P[:, ju]
        sep = np.sqrt(np.sum(dPij * dPij, axis=-1))
        g.append((sep - prob.min_separation_m) / prob.min_separation_m)
    cont = ctx.prev is not None and w_c > 0
    if cont:
        r.append(np.sqrt(w_c) * (P - ctx.prev).reshape(M, -1) / L)
    if ctx.sqrt_eps > 0:
        r.append(ctx.sqrt_eps * (x - ctx.x_ref))
    r = np.concatenate(r, axis=1)
    g = np.concatenate(g, axis=1)
    if np.any(bad):
        r = np.where(bad[:, None], 1e6, r)
        g = np.where(bad[:, None], -1e6, g)
    if not jac:
        return r, g
    # --- Jacobians
    dTbar = np.mean(dT, axis=2, keepdims=True)  # (M,nv,1)
    dS = np.where(np.abs(Tbar) > floor, np.sign(Tbar), 0.0)[:, :, None] * dTbar
    dr_var = (dT - dTbar) / (sn * S[:, :, None]) - dev[:, None, :] * dS / (sn * S[:, :, None] ** 2)
    Jr = [np.swapaxes(dr_var, 1, 2)]
    dP = L * np.swapaxes(dU, 2, 3)  # (M,nv,n,3)
    if cont:
        Jr.append(np.sqrt(w_c) / L * np.moveaxis(dP.reshape(M, nv, -1), 1, 2))
    if ctx.sqrt_eps > 0:
        Jr.append(np.broadcast_to(ctx.sqrt_eps * np.eye(nv), (M, nv, nv)))
    Jr = np.concatenate(Jr, axis=1)
    m = g.shape[1]
    Jg = np.zeros((M, m, nv))
    dTs = np.swapaxes(dT, 1, 2) / span  # (M,n,nv)
    Jg[:, :n] = dTs
    Jg[:, n:2 * n] = -dTs
    cpsi, cbeta = _var_columns(n)
    k = np.arange(n)
    Jg[:, 2 * n + k, cbeta] = 1.0
    Jg[:, 3 * n + k, cbeta] = -1.0
    # reach rows: forward differences along each robot's own ψ and β, all robots at once (each robot's
    # reach depends on its own angles only); one call for both angle types
    xp = np.concatenate([x, x])
    xp[:M, np.unique(cpsi)] += _FD_STEP
    xp[M:, cbeta] += _FD_STEP
    pf = None if ctx.psi_fix is None else np.concatenate([ctx.psi_fix, ctx.psi_fix])
    _, _, psip, betap = _directions(prob, xp, pf, derivs=False)
    cbp = np.cos(betap)
    Pp = np.concatenate([ctx.A, ctx.A])[:, None, :] + L * np.stack(
        [cbp * np.cos(psip), cbp * np.sin(psip), np.sin(betap)], axis=-1)
    dreach = (_reach_constraints(prob, Pp, np.concatenate([ctx.branch, ctx.branch])) -
              np.concatenate([reach, reach])) / (_FD_STEP * scale_len)
    rows = 4 * n + (k[:, None] * kr + np.arange(kr)[None, :])  # (n,kr)
    Jg[:, rows, cpsi[:, None]] = dreach[:M]
    Jg[:, rows, cbeta[:, None]] = dreach[M:]
    if use_sep:
        e = dPij / np.maximum(sep, 1e-300)[..., None]  # (M,p,3)
        dsep = (np.einsum("mpc,mjpc->mpj", e, dP[:, :, iu] - dP[:, :, ju])) / prob.min_separation_m
        Jg[:, 4 * n + n * kr:] = dsep
    if np.any(bad):
        Jr = np.where(bad[:, None, None], 0.0, Jr)
        Jg = np.where(bad[:, None, None], 0.0, Jg)
    return r, g, Jr, Jg


def _jacobians_fd(prob, x, ctx, w_c):
    """Forward-difference Jacobians of r and g (reference for `_eval(..., jac=True)`; used in tests)."""
    k, nv = x.shape
    r, g = _eval(prob, x, ctx, w_c)
    X = (x[:, None, :] + _FD_STEP * np.eye(nv)[None]).reshape(-1, nv)
    rp, gp = _eval(prob, X, ctx.repeat(nv), w_c)
    Jr = np.swapaxes((rp.reshape(k, nv, -1) - r[:, None, :]) / _FD_STEP, 1, 2)
    Jg = np.swapaxes((gp.reshape(k, nv, -1) - g[:, None, :]) / _FD_STEP, 1, 2)
    return Jr, Jg


def _solve_lm(prob, x, ctx, w_c, max_iter=30):
    """Semismooth Gauss–Newton / Levenberg–Marquardt on Φ = ‖r‖² + ρ Σ_j max(0, δ − g_j)², batched.

    r: objective residuals (Σ r² = Var(T)/T̄² + continuity + tie-break pull), g: scaled constraints,
    δ = `_MARGIN` (inner margin, so the result satisfies the exact constraints), ρ = `_PENALTY`. Each step
    solves the linearised subproblem min ‖r + J_r d‖² + ρ Σ_j [δ − g_j − ∇g_j·d]_+² + λ‖d‖² by active-set
    sweeps (rows whose *linearised* violation is positive), so a constraint that the step would clear
    stops acting — the iterate can leave a boundary instead of being pinned to it. A sample stops when its
    tensions are equal (variance part < `_OBJ_TOL`/10) with every constraint met, when the relative decrease
    of Φ falls below `_GAIN_TOL`, or when the damping saturates. Returns x and Φ.
    """
    x = x.copy()
    M, nv = x.shape
    n = prob.n
    eye = np.eye(nv)
    r, g = _eval(prob, x, ctx, w_c)
    cost = np.sum(r * r, axis=1) + _PENALTY * np.sum(np.maximum(0.0, _MARGIN - g) ** 2, axis=1)
    lam = np.full(M, 1e-2)
    nu = np.full(M, 2.0)
    active = np.ones(M, dtype=bool)
    for _ in range(max_iter):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        xa, ca = x[idx], (ctx if idx.size == M else ctx.take(idx))
        ra, ga, Jr, Jg = _eval(prob, xa, ca, w_c, jac=True)
        JrT = np.swapaxes(Jr, 1, 2)
        HJ = JrT @ Jr
        gJ = (JrT @ ra[..., None])[..., 0]
        scale = np.maximum(np.trace(HJ, axis1=1, axis2=2) / nv, 1e-8)[:, None, None]
        base = HJ + (lam[idx, None, None] * scale + 1e-12) * eye
        viol = _MARGIN - ga
        W = viol > 0
        d = np.zeros_like(xa)
        todo = np.arange(idx.size)
        for _sweep in range(6):
            Jt, Wt, vt = Jg[todo], W[todo], viol[todo]
            JW = Jt * Wt[..., None]
            JWT = np.swapaxes(JW, 1, 2)
            Hm = base[todo] + _PENALTY * (JWT @ Jt)
            Hm = Hm + (1e-11 * np.trace(Hm, axis1=1, axis2=2) / nv)[:, None, None] * eye
            gv = gJ[todo] - _PENALTY * (JWT @ vt[..., None])[..., 0]
            d[todo] = -np.linalg.solve(Hm, gv[..., None])[..., 0]
            Wn = (vt - (Jt @ d[todo][..., None])[..., 0]) > 0
            changed = np.any(Wn != Wt, axis=1)
            W[todo] = Wn
            todo = todo[changed]
            if todo.size == 0:
                break
        # predicted decrease of the linearised model (Nielsen's damping update uses actual/predicted)
        Wf = W.astype(float)
        lin_r = ra + (Jr @ d[..., None])[..., 0]
        lin_v = (viol - (Jg @ d[..., None])[..., 0]) * Wf
        pred = cost[idx] - (np.sum(lin_r ** 2, axis=1) + _PENALTY * np.sum(lin_v ** 2, axis=1))
        xt = xa + d
        rt, gt = _eval(prob, xt, ca, w_c)
        ct = np.sum(rt * rt, axis=1) + _PENALTY * np.sum(np.maximum(0.0, _MARGIN - gt) ** 2, axis=1)
        # second-order correction: restore the active constraints lost to their curvature along d
        # (min-norm step with the old Jacobian), which lets the iterate slide along curved boundaries
        e = np.where(W, _MARGIN - gt, 0.0)
        if np.any(e > 0):
            JWt = Jg * Wf[..., None]
            Hc = np.swapaxes(JWt, 1, 2) @ JWt
            Hc = Hc + (1e-9 * np.trace(Hc, axis1=1, axis2=2)[:, None, None] / nv + 1e-12) * eye
            dc = np.linalg.solve(Hc, (np.swapaxes(JWt, 1, 2) @ e[..., None]))[..., 0]
            xs = xt + dc
            rs, gs = _eval(prob, xs, ca, w_c)
            cs = np.sum(rs * rs, axis=1) + _PENALTY * np.sum(np.maximum(0.0, _MARGIN - gs) ** 2, axis=1)
            use = cs < ct
            xt = np.where(use[:, None], xs, xt)
            rt = np.where(use[:, None], rs, rt)
            gt = np.where(use[:, None], gs, gt)
            ct = np.where(use, cs, ct)
        acc = ct < cost[idx]
        gain = (cost[idx] - ct) / np.maximum(cost[idx], 1e-300)
        with np.errstate(over="ignore", invalid="ignore"):
            ratio = np.nan_to_num((cost[idx] - ct) / np.maximum(pred, 1e-300), nan=0.0, posinf=1.0)
        x[idx] = np.where(acc[:, None], xt, xa)
        r[idx] = np.where(acc[:, None], rt, ra)
        g[idx] = np.where(acc[:, None], gt, ga)
        cost[idx] = np.where(acc, ct, cost[idx])
        shrink = np.maximum(1.0 / 3.0, 1.0 - (2.0 * np.clip(ratio, 0.0, 1.0) - 1.0) ** 3)
        lam[idx] = np.where(acc, np.maximum(lam[idx] * shrink, 1e-10), lam[idx] * nu[idx])
        nu[idx] = np.where(acc, 2.0, nu[idx] * 2.0)
        ri, gi = r[idx], g[idx]
        good = (np.sum(ri[:, :n] ** 2, axis=1) < 0.1 * _OBJ_TOL) & np.all(gi >= 0.5 * _MARGIN, axis=1)
        done = good | (acc & (gain < _GAIN_TOL)) | (np.linalg.norm(d, axis=1) < 1e-12) | (lam[idx] > 1e8)
        active[idx[done]] = False
    return x, cost


def _default_x0(prob: AnchorProblem, A, beta_rad=np.radians(60.0), psi_offset=0.0):
    """Spec §2.5 initial guess: ψ_k = azimuth from A toward O_k, β_k = 60° (n = 2: ψ along O_1 − O_2)."""
    d = prob.bases_m[None, :, :] - A[:, None, :]
    psi = np.arctan2(d[..., 1], d[..., 0]) + psi_offset
    if prob.n == 2:
        db = prob.bases_m[0] - prob.bases_m[1]
        psi1 = np.full((len(A), 1), np.arctan2(db[1], db[0]) + psi_offset)
        return np.concatenate([psi1, np.full((len(A), 2), beta_rad)], axis=1)
    return np.concatenate([psi, np.full_like(psi, beta_rad)], axis=1)


# further starts of the multi-start (β, ψ offset); the spec's initial guess is always tried first
_STARTS = ((np.radians(60.0), 0.0), (np.radians(45.0), 0.0), (np.radians(75.0), 0.0),
           (np.radians(30.0), 0.0), (np.radians(60.0), np.radians(25.0)), (np.radians(60.0), -np.radians(25.0)),
           (np.radians(40.0), np.radians(45.0)), (np.radians(40.0), -np.radians(45.0)))


def _prefilter(prob: AnchorProblem, A):
    """Necessary geometric conditions: the cable sphere's upper part meets every reach ball."""
    hi = (prob.links_m[:, 1] + prob.links_m[:, 2]) * (1 - prob.reach_margin)
    dist = np.linalg.norm(A[:, None, :] - prob.shoulders_m[None], axis=-1)
    L = prob.cable_length_m
    ok = np.all(np.abs(dist - L) <= hi, axis=1)
    ok &= np.all(prob.shoulders_m[None, :, 2] + hi >= A[:, None, 2] + L * np.sin(prob.beta_min_rad), axis=1)
    return ok


def _psi_fix(prob: AnchorProblem, f, x0):
    """n = 2 with a horizontal load component: the cable plane must contain f (planar model)."""
    out = np.full(len(f), np.nan)
    if prob.n != 2:
        return out
    fh = np.hypot(f[:, 0], f[:, 1])
    horiz = fh > 1e-12 * np.linalg.norm(f, axis=1)
    a = np.arctan2(f[:, 1], f[:, 0])
    # of the two azimuths a, a + π take the one nearer the start's ψ
    near = np.abs(kin.wrap_angle(a - x0[:, 0])) <= np.pi / 2
    return np.where(horiz, np.where(near, a, a + np.pi), np.nan)


def _evaluate_final(prob: AnchorProblem, x, ctx: _Ctx, w_c):
    """Exact checks of a candidate: tensions (`tensions_from_directions`), IK, separation, β."""
    P, U, psi, beta = _ends_from_x(prob, x, ctx.A, ctx.psi_fix)
    tr = tensions_from_directions(U, ctx.f, prob.tension_limits_n)
    T = tr.tensions_n
    M = len(x)
    code = np.zeros(M, dtype=np.int8)
    tmap = {SINGULAR: 5, OUT_OF_PLANE: 6, NEGATIVE: 7, SLACK: 8, OVER_LIMIT: 9}
    for c, a in tmap.items():
        code = np.where(tr.reason_code == c, a, code)
    if prob.n > 1 and prob.min_separation_m > 0:
        iu, ju = np.triu_indices(prob.n, 1)
        sep = np.linalg.norm(P[:, iu] - P[:, ju], axis=-1)
        code = np.where(np.any(sep < prob.min_separation_m, axis=1), 4, code)
    reach_ok = np.all(kin.reachable(P, prob.bases_m, prob.links_m, None, prob.reach_margin), axis=1)
    beta_ok = np.all((beta >= prob.beta_min_rad - 1e-12) & (beta <= np.pi / 2 + 1e-12), axis=1)
    if prob.enforce_joint_limits:
        ik = kin.inverse_kinematics(P, prob.bases_m, prob.links_m, prob.joint_limits_rad)
        code = np.where(reach_ok & ~np.all(ik.any_valid, axis=1), 3, code)
    code = np.where(~reach_ok | ~beta_ok, 2, code)
    Tbar = np.mean(T, axis=1)
    obj = np.var(T, axis=1) / np.maximum(Tbar ** 2, 1e-300)
    if ctx.prev is not None and w_c > 0:
        obj = obj + w_c * np.sum((P - ctx.prev) ** 2, axis=(1, 2)) / prob.cable_length_m ** 2
    return P, T, code, obj, tr.residual_n, psi, beta


def _psi_beta(psi, beta):
    return np.stack([psi, beta], axis=-1)


DEFAULT_START_WEIGHT = 1e-8  # ε of the tie-break pull toward the start [DESIGN CHOICE]
_MAX_STARTS_FEASIBLE = 3  # starts tried for a feasible sample whose tensions are not yet equal
_MAX_STARTS_HOPELESS = 2  # starts after which a clearly infeasible sample is given up
_HOPELESS = 0.02  # scaled constraint violation regarded as clearly infeasible
_OBJ_TOL = 1e-10  # objective regarded as the global minimum of an equal-tension problem


_PARALLEL_MAX = 4  # batches up to this size run their further starts side by side (call overhead)
_KEYS = ("P", "T", "code", "obj", "res", "psi", "beta", "x")


def _attempt(prob, A, f, prev, w_c, x0, start_weight):
    """One start per row: IK branch per robot with the largest margin at the start, `_solve_lm`, exact
    final check. Returns a dict of row arrays (keys `_KEYS` + "gmin")."""
    psi_fix = _psi_fix(prob, f, x0)
    P0, _, _, _ = _ends_from_x(prob, x0, A, psi_fix)
    ctx = _Ctx(A, f, prev, _best_branch(prob, P0), psi_fix, x0, float(np.sqrt(start_weight)))
    xb, _ = _solve_lm(prob, x0, ctx, w_c)
    P, T, code, obj, res, psi, beta = _evaluate_final(prob, xb, ctx, w_c)
    bad = code != 0
    if np.any(bad):  # an exact check failed although the smooth constraints held: not converged
        code[bad] = np.where(np.isin(code[bad], (2, 3, 4, 5, 6, 7, 8, 9)), code[bad], 10)
    _, g = _eval(prob, xb, ctx, w_c)
    return dict(P=P, T=T, code=code, obj=obj, res=res, psi=psi, beta=beta, x=xb, gmin=g.min(axis=1))


def _solve_batch(prob: AnchorProblem, A, f, prev=None, w_c=0.0, x_init=None, multistart=True,
                 start_weight=DEFAULT_START_WEIGHT, extra_starts: Sequence[np.ndarray] = ()):
    """Solve the §2.5 problem for a batch A (M,3), f (M,3); returns a dict of arrays (M, …).

    Starts, in order: `x_init` (warm start) if given, the spec's initial guess, then `_STARTS[1:]` and
    `extra_starts` (multi-start). A sample is done when it is feasible with objective ≤ `_OBJ_TOL` (equal
    tensions), feasible after `_MAX_STARTS_FEASIBLE` starts (the feasible result of least objective is
    kept) or clearly infeasible after `_MAX_STARTS_HOPELESS` starts; an infeasible sample keeps its first
    start's diagnosis. Small batches run the further starts side by side (same result, less overhead)."""
    M, n = len(A), prob.n
    nv = _n_vars(n)
    out = dict(P=np.full((M, n, 3), np.nan), T=np.full((M, n), np.nan), code=np.full(M, 1, dtype=np.int8),
               obj=np.full(M, np.inf), res=np.full(M, np.nan), psi=np.full((M, n), np.nan),
               beta=np.full((M, n), np.nan), x=np.full((M, nv), np.nan))
    todo = np.nonzero(_prefilter(prob, A))[0]
    starts = []
    if x_init is not None:
        starts.append(np.asarray(x_init, float))
    for beta, off in (_STARTS if multistart else _STARTS[:1]):
        starts.append((beta, off))
    starts.extend(np.asarray(s_, float) for s_ in extra_starts)
    done = np.zeros(M, dtype=bool)
    feasible = np.zeros(M, dtype=bool)
    tried = np.zeros(M, dtype=int)
    worst = np.full(M, -np.inf)

    def x0_of(spec, idx):
        if isinstance(spec, np.ndarray):
            x0 = spec[idx]
            good = np.all(np.isfinite(x0), axis=1)
            return idx[good], x0[good]
        return idx, _default_x0(prob, A[idx], *spec)

    def absorb(idx, res):
        feas = res["code"] == 0
        upd = (feas & (~feasible[idx] | (res["obj"] < out["obj"][idx]))) | ((tried[idx] == 0) & ~feasible[idx])
        sel = idx[upd]
        for key in _KEYS:
            out[key][sel] = res[key][upd]
        worst[idx] = np.maximum(worst[idx], res["gmin"])
        tried[idx] += 1
        feasible[idx[feas]] = True
        fi = feasible[idx]
        # with a continuity term the optimum is a trade-off (objective > 0): the first feasible start
        # (the warm start from the previous sample, spec §8.3) is kept
        good = (out["obj"][idx] <= _OBJ_TOL) | (w_c > 0)
        stop = (fi & good) | (fi & (tried[idx] >= _MAX_STARTS_FEASIBLE)) | \
            (~fi & (tried[idx] >= _MAX_STARTS_HOPELESS) & (worst[idx] < -_HOPELESS))
        done[idx[stop]] = True

    def run(spec, idx):
        idx, x0 = x0_of(spec, idx)
        if idx.size:
            absorb(idx, _attempt(prob, A[idx], f[idx], None if prev is None else prev[idx], w_c, x0,
                                 start_weight))

    k = 0
    while k < len(starts):
        idx = todo[~done[todo]]
        if idx.size == 0:
            break
        if k == 0 or idx.size > _PARALLEL_MAX:
            run(starts[k], idx)
            k += 1
            continue
        # side by side: every remaining start for the pending samples in one batch, absorbed in order
        pieces = [x0_of(sp, idx) for sp in starts[k:]]
        rows = np.concatenate([p[0] for p in pieces])
        x0s = np.concatenate([p[1] for p in pieces])
        res = _attempt(prob, A[rows], f[rows], None if prev is None else prev[rows], w_c, x0s, start_weight)
        pos = 0
        for pidx, _ in pieces:
            sl = slice(pos, pos + pidx.size)
            pos += pidx.size
            live = ~done[pidx]
            if np.any(live):
                absorb(pidx[live], {key: val[sl][live] for key, val in res.items()})
        break
    out["solved"] = feasible
    return out


def _prep_points(position_m, name="position_m"):
    H = _arr(position_m, name)
    if H.shape[-1:] != (3,):
        raise ValueError(f"{name}: expected shape (..., 3), got {H.shape}")
    return H


def _x_init_from(prob, initial_ends_m, A, batch):
    if initial_ends_m is None:
        return None
    try:
        P0 = np.broadcast_to(np.asarray(initial_ends_m, dtype=float), batch + (prob.n, 3)).reshape(-1, prob.n, 3)
    except ValueError as exc:
        raise ValueError(f"initial_ends_m: expected shape {batch + (prob.n, 3)} (NaN rows: no warm start)") from exc
    with np.errstate(invalid="ignore"):
        return _x_from_ends(prob, P0, A)


def _placement(out, A, batch, n) -> AnchorPlacement:
    return AnchorPlacement(ends_m=out["P"].reshape(batch + (n, 3)), tensions_n=out["T"].reshape(batch + (n,)),
                           feasible=(out["code"] == 0).reshape(batch), reason_code=out["code"].reshape(batch),
                           objective=out["obj"].reshape(batch), attachment_m=A.reshape(batch + (3,)),
                           angles_rad=_psi_beta(out["psi"], out["beta"]).reshape(batch + (n, 2)),
                           residual_n=out["res"].reshape(batch))


def place_anchors_problem(prob: AnchorProblem, position_m, accel_mps2=None, continuity_weight: float = 0.0,
                          previous_ends_m=None, initial_ends_m=None, multistart: bool = True,
                          start_weight: float = DEFAULT_START_WEIGHT) -> AnchorPlacement:
    """§2.5 anchor placement for payload positions (…, 3), vectorised over the batch.

    min Var(T)/T̄² + w_c Σ‖P_k − P_k^prev‖²/L² over ends on the cable spheres
    P_k = A + L[cos β cos ψ, cos β sin ψ, sin β], A = H + B' (lumped attachment), s.t. reach shell with
    margin m_r, IK exists (within the joint limits when `prob.enforce_joint_limits`), T_min ≤ T ≤ T_max
    (quasi-static, or with `accel_mps2` (…, 3)), ‖P_i − P_j‖ ≥ d_safe, β ∈ [β_min, π/2]. n = 2 keeps both
    ends in one vertical plane through A (ψ_2 = ψ_1 + π; the plane contains a horizontal load), n ≥ 4 uses
    least-variance tensions.

    Solver, batched over all points (`_solve_batch`): from `initial_ends_m` (warm start; NaN rows: none)
    and/or the spec's initial guess (ψ_k toward O_k, β = 60°), per robot the IK branch with the largest
    margin, then a semismooth Levenberg–Marquardt on objective + quadratic penalties with an inner margin
    (`_solve_lm`) and an exact final check (tensions from `tensions_from_directions`, IK from
    `kinematics`). Failed or unequal-tension samples are retried from further starts (multi-start,
    `_STARTS`). The minimum set of Var/T̄² is flat (every equal-tension configuration), so a small pull
    `start_weight`·‖x − x_start‖² [DESIGN CHOICE, default 1e-6] picks the optimum near the start.
    Infeasible samples carry NaN-free diagnostics where available and a reason (ANCHOR_REASONS):
    'unreachable' (no end position on the cable sphere within some robot's reach, geometric pre-check),
    'reach', 'joint_limits', 'separation', 'singular', 'out_of_plane', 'negative', 'slack', 'over_limit',
    'not_converged'.
    """
    H = _prep_points(position_m)
    batch = H.shape[:-1]
    Hf = H.reshape(-1, 3)
    A = Hf + prob.attachment_offset_m
    acc = None if accel_mps2 is None else np.broadcast_to(_prep_points(accel_mps2, "accel_mps2"), H.shape).reshape(-1, 3)
    f = np.ascontiguousarray(load_vector(prob.mass_kg, acc, prob.gravity_mps2, (len(Hf),)))
    w_c = float(continuity_weight)
    if w_c < 0:
        raise ValueError(f"continuity_weight: must be ≥ 0, got {w_c}")
    if start_weight < 0:
        raise ValueError(f"start_weight: must be ≥ 0, got {start_weight}")
    n = prob.n
    prev = None
    if previous_ends_m is not None:
        prev = np.broadcast_to(_arr(previous_ends_m, "previous_ends_m"), batch + (n, 3)).reshape(-1, n, 3)
    out = _solve_batch(prob, A, f, prev, w_c, _x_init_from(prob, initial_ends_m, A, batch), multistart,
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
                                continuity_weight: float = 0.1, initial_ends_m=None) -> AnchorPlacement:
    """Nominal robot-end trajectory (spec §8.3): §2.5 per sample with w_c = 0.1, warm-started from the
    previous sample, continuity measured to the last feasible sample's ends; multi-start on failure.
    Samples are sequential by nature (each depends on the previous one)."""
    H = _prep_points(positions_m, "positions_m")
    if H.ndim != 2:
        raise ValueError(f"positions_m: expected (N, 3), got {H.shape}")
    N, n = len(H), prob.n
    acc = None
    if accelerations_m is not None:
        acc = np.broadcast_to(_prep_points(accelerations_m, "accelerations_m"), H.shape)
    w_c = float(continuity_weight)
    if w_c < 0:
        raise ValueError(f"continuity_weight: must be ≥ 0, got {w_c}")
    A = H + prob.attachment_offset_m
    f = np.ascontiguousarray(load_vector(prob.mass_kg, acc, prob.gravity_mps2, (N,)))
    keys = ("P", "T", "code", "obj", "res", "psi", "beta")
    rows = {k: [] for k in keys}
    last = None if initial_ends_m is None else _arr(initial_ends_m, "initial_ends_m").reshape(1, n, 3)
    for i in range(N):
        Ai, fi = A[i:i + 1], f[i:i + 1]
        x_init = None if last is None else _x_from_ends(prob, last, Ai)
        o = _solve_batch(prob, Ai, fi, last if w_c > 0 else None, w_c, x_init, True)
        for k in keys:
            rows[k].append(o[k][0])
        if o["code"][0] == 0:
            last = o["P"][:1]
    # The first sample had no predecessor, so it may sit on another member of the flat equal-tension family
    # than the rest (seen: a 1.4 m robot-end jump between t = 0 and 0.1 s). Re-solve it from sample 1 with
    # the same continuity term, and keep the result when it is feasible.
    if N > 1 and initial_ends_m is None and rows["code"][1] == 0:
        nxt = rows["P"][1][None]
        o = _solve_batch(prob, A[:1], f[:1], nxt if w_c > 0 else None, w_c, _x_from_ends(prob, nxt, A[:1]), True)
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


def place_anchors_rig(rig, position_m, accel_mps2=None, **kw) -> AnchorPlacement:
    """`place_anchors_problem` with the problem read from a RigConfig-like object."""
    opts = {k: kw.pop(k) for k in ("reach_margin", "beta_min_rad", "enforce_joint_limits") if k in kw}
    return place_anchors_problem(anchor_problem_from_rig(rig, **opts), position_m, accel_mps2, **kw)


def place_anchors_along_rig(rig, positions_m, accelerations_m=None, **kw) -> AnchorPlacement:
    """`place_anchors_along_problem` with the problem read from a RigConfig-like object."""
    opts = {k: kw.pop(k) for k in ("reach_margin", "beta_min_rad", "enforce_joint_limits") if k in kw}
    return place_anchors_along_problem(anchor_problem_from_rig(rig, **opts), positions_m, accelerations_m, **kw)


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
    H = _prep_points(position_m)
    if np.allclose(offs, offs[0]):
        return tensions(ends, H[..., None, :] + offs, mass, limits, accel_mps2, g)
    inertia = cylinder_inertia(mass, obj.radius_m, obj.height_m) if getattr(obj, "shape", "") == "cylinder" \
        else np.full(3, 0.4 * mass * obj.radius_m ** 2)
    R = np.broadcast_to(np.eye(3), H.shape[:-1] + (3, 3))
    return rigid_body_tensions(ends, H, R, offs, mass, inertia, limits, accel_mps2, gravity_mps2=g)


def cylinder_inertia(mass_kg: float, radius_m: float, height_m: float) -> np.ndarray:
    """Principal moments of a solid cylinder (spec §1.2): I_x = I_y = m(3r² + h²)/12, I_z = m r²/2."""
    m, r, h = float(mass_kg), float(radius_m), float(height_m)
    return np.array([m * (3 * r * r + h * h) / 12.0, m * (3 * r * r + h * h) / 12.0, 0.5 * m * r * r])
