"""The smooth model of the §2.5 placement problem in the solver's angle variables x: robot ends on the cable
spheres, reach/IK constraints, tensions with their derivatives, and the objective residuals and scaled
constraints with analytic Jacobians (what `anchor_solver` minimises)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import kinematics as kin
from .anchor_problem import AnchorProblem

__all__ = ["SampleContext", "n_vars", "ends_from_x", "x_from_ends", "best_branch", "evaluate", "jacobians_fd",
           "shape_rows"]

# Constraint scaling: every g_j ≥ 0 is made dimensionless (tension / (T_max − T_min), length / (a2 + a3),
# separation / d_safe, angle in rad) so that one set of tolerances fits all rigs.

_FD_STEP = 1e-7  # forward-difference step of the reach-row Jacobians (rad)


@dataclass(frozen=True)
class SampleContext:
    """Per-sample data aligned with the rows of x (the solver's working data, not an API of the package)."""

    A: np.ndarray  # (K,3) attachment point
    f: np.ndarray  # (K,3) load m(v̇ − g)
    prev: Optional[np.ndarray]  # (K,n,3) previous ends (continuity) or None
    branch: np.ndarray  # (K,n) IK branch per robot
    psi_fix: np.ndarray  # (K,) n = 2: plane azimuth fixed by a horizontal load (NaN: free)
    x_ref: np.ndarray  # (K,nv) the start, for the tie-break pull
    sqrt_eps: float  # √ε of the tie-break pull ε‖x − x_ref‖²

    def take(self, idx) -> "SampleContext":
        return SampleContext(self.A[idx], self.f[idx], None if self.prev is None else self.prev[idx], self.branch[idx],
                             self.psi_fix[idx], self.x_ref[idx], self.sqrt_eps)

    def repeat(self, k: int) -> "SampleContext":
        r = lambda a: None if a is None else np.repeat(a, k, axis=0)
        return SampleContext(r(self.A), r(self.f), r(self.prev), r(self.branch), r(self.psi_fix), r(self.x_ref),
                             self.sqrt_eps)


def shape_rows(prob: AnchorProblem) -> int:
    """Number of leading residual rows of `evaluate` that the optimum drives to zero when it can (the
    variance rows and the level row), as opposed to the trade-off rows (continuity, tie-break)."""
    return prob.n + (1 if prob.level_on else 0)


def n_vars(n: int) -> int:
    """Number of angle variables of n robots: (ψ, β1, β2) for n = 2, (ψ_k, β_k) otherwise."""
    return 3 if n == 2 else 2 * n


def ends_from_x(prob: AnchorProblem, x, A, psi_fix=None):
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


def x_from_ends(prob: AnchorProblem, P, A):
    """The angle variables x of ends P (M,n,3) about attachments A (M,3) (inverse of `ends_from_x`)."""
    d = P - A[:, None, :]
    psi = np.arctan2(d[..., 1], d[..., 0])
    beta = np.arcsin(np.clip(d[..., 2] / np.linalg.norm(d, axis=-1), -1.0, 1.0))
    if prob.n == 2:
        return np.concatenate([psi[:, :1], beta], axis=1)
    return np.concatenate([psi, beta], axis=1)


def _reach_constraints(prob: AnchorProblem, P, branch, ref1=None):
    """Smooth reach / IK constraints (metres, ≥ 0 feasible) of ends P (M,n,3) on IK branch (M,n):
    ρ − ρ_lo, ρ_hi − ρ (shell with margin m_r and φ3 limits) and, when joint limits are enforced, the φ2
    margins and a limited φ1's margins as arc lengths. Returns (M, n, k), k = 2, 4 or 6.

    ``ref1`` (M,n): the base joint's angle at the previous solution (continuity on). φ1 is then taken
    continuously from it (ref + its turn within ±π) rather than modulo 2π: modulo 2π a stop at ±π is a
    barrier only the margin deep (past it φ1 is inside the range again, on the other side), which the
    solver stepped across (seen: a formation carried a base joint through ±π, a 6.3 rad step); taken
    from the previous angle, a crossing violates the limit by its full depth."""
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
    if prob.axis_margin > 0.0:  # away from the base's vertical axis (the base joint's singularity)
        axis = np.sqrt(r2) - prob.axis_margin * (prob.links_m[:, 1] + prob.links_m[:, 2])
        return np.concatenate([_reach_rows(prob, out, k, rx, ry, rz, r2, rho, branch, ref1), axis[..., None]],
                              axis=-1)
    return _reach_rows(prob, out, k, rx, ry, rz, r2, rho, branch, ref1)


def _reach_rows(prob: AnchorProblem, out, k, rx, ry, rz, r2, rho, branch, ref1):
    """The φ2 and φ1 rows of :func:`_reach_constraints` into ``out`` (…, k)."""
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
        if ref1 is None:
            d1 = (f1 - c1 + np.pi) % kin.TWO_PI - np.pi
        else:
            d1 = ref1 + (f1 - ref1 + np.pi) % kin.TWO_PI - np.pi - c1
        out[..., 4] = np.where(full1, 1.0, (hw1 + d1) * r)
        out[..., 5] = np.where(full1, 1.0, (hw1 - d1) * r)
    return out


def base_reference(prob: AnchorProblem, prev, branch):
    """φ1 of the previous ends ``prev`` (M,n,3) on ``branch`` (M,n), within the limits' centre ± π (the
    reference of :func:`_reach_constraints`); None without previous ends or a base joint that is not
    limited (a full turn)."""
    if prev is None or prob.reach_rows != 6:
        return None
    rel = prev - prob.shoulders_m
    f1 = np.arctan2(rel[..., 1], rel[..., 0]) + np.where(branch < 2, 0.0, np.pi)
    lim = prob.joint_limits_rad
    c1 = 0.5 * (lim[:, 0, 0] + lim[:, 0, 1])
    return c1 + (f1 - c1 + np.pi) % kin.TWO_PI - np.pi


def best_branch(prob: AnchorProblem, P):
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
    nv = n_vars(n)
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


def evaluate(prob: AnchorProblem, x, ctx: SampleContext, w_c: float, jac: bool = False):
    """Objective residuals r (Σ r² = Var(T)/T̄² [+ w_T (T̄ − T_ref)²/T_ref²] + w_c Σ‖P − P_prev‖²/L²
    + ε‖x − x_ref‖²; rows: the n variance rows, the level row when `prob.level_on`, then the rest) and scaled
    constraints g ≥ 0; with `jac` also their Jacobians (M,R,nv), (M,m,nv) (analytic, except the reach
    rows: forward differences, one per angle type since each robot's reach depends on its own angles)."""
    n, M = prob.n, len(x)
    nv = n_vars(n)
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
    level = prob.level_on
    if level:  # the level term (spec §15.1): √w_T (T̄ − T_ref)/T_ref
        sw_t = np.sqrt(prob.level_weight) / prob.tension_target_n
        r.append(sw_t * (Tbar - prob.tension_target_n))
    span = tmax - tmin
    scale_len = prob.scale_len_m
    ref1 = base_reference(prob, ctx.prev, ctx.branch)
    reach = _reach_constraints(prob, P, ctx.branch, ref1)  # (M,n,k)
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
    if level:
        Jr.append(sw_t * np.swapaxes(dTbar, 1, 2))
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
    ref1p = None if ref1 is None else np.concatenate([ref1, ref1])
    dreach = (_reach_constraints(prob, Pp, np.concatenate([ctx.branch, ctx.branch]), ref1p) -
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


def jacobians_fd(prob, x, ctx, w_c):
    """Forward-difference Jacobians of r and g (reference for `evaluate(..., jac=True)`; used in tests)."""
    k, nv = x.shape
    r, g = evaluate(prob, x, ctx, w_c)
    X = (x[:, None, :] + _FD_STEP * np.eye(nv)[None]).reshape(-1, nv)
    rp, gp = evaluate(prob, X, ctx.repeat(nv), w_c)
    Jr = np.swapaxes((rp.reshape(k, nv, -1) - r[:, None, :]) / _FD_STEP, 1, 2)
    Jg = np.swapaxes((gp.reshape(k, nv, -1) - g[:, None, :]) / _FD_STEP, 1, 2)
    return Jr, Jg
