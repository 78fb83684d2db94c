"""Cable tensions of the lumped / point-mass model for a given geometry (spec §2.4, force rows of Eq. 6),
batched: n = 2 planar model, n = 3 exact solve, n ≥ 4 least-variance distribution with bounds (exact
small QP)."""
from __future__ import annotations

import itertools

import numpy as np

from .. import validation
from ..geometry import cross3
from .loads import DEFAULT_GRAVITY_MPS2, cable_directions, load_vector, tension_limits
from .results import DET_TOL, OK, RESIDUAL_TOL_N, TENSION_TOL_N, TensionResult, reason_codes

__all__ = ["least_variance_unbounded", "tensions_from_directions", "tensions", "solve_tensions"]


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


def least_variance_unbounded(U, f):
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
    U = validation.array(U, "U")
    f = validation.array(f, "f")
    if U.ndim < 2 or U.shape[-2] != 3:
        raise ValueError(f"U: expected (..., 3, n), got {U.shape}")
    n = U.shape[-1]
    if n < 2:
        raise ValueError(f"U: need at least 2 cables, got {n}")
    tmin, tmax = tension_limits(tension_limits_n)
    batch = np.broadcast_shapes(U.shape[:-2], f.shape[:-1])
    Uf = np.broadcast_to(U, batch + (3, n)).reshape(-1, 3, n)
    ff = np.broadcast_to(f, batch + (3,)).reshape(-1, 3)
    M = Uf.shape[0]
    singular = np.zeros(M, dtype=bool)
    out_of_plane = np.zeros(M, dtype=bool)
    if n == 2:
        T, det = _planar2(Uf, ff)
        singular = np.abs(det) < DET_TOL ** 2
    elif n == 3:
        T, det = _solve3(Uf, ff)
        singular = np.abs(det) < DET_TOL
    else:
        T, T0, Nb, Q, c, s3 = least_variance_unbounded(Uf, ff)
        singular = s3 < DET_TOL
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
    code = reason_codes(T, tmin, tmax, singular, out_of_plane)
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
