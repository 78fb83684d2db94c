"""The batched solver of the §2.5 placement problem: a semismooth Levenberg–Marquardt on the smooth model
(`anchor_model`) from the spec's initial guess and further starts (multi-start), with an exact final check
of every candidate (tensions, IK, separation, β)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .. import kinematics as kin
from .anchor_model import SampleContext, best_branch, ends_from_x, evaluate, n_vars, shape_rows
from .anchor_problem import AnchorProblem
from .lumped import tensions_from_directions
from .results import NEGATIVE, OUT_OF_PLANE, OVER_LIMIT, SINGULAR, SLACK

__all__ = ["DEFAULT_START_WEIGHT", "default_x0", "level_elevation_rad", "plane_azimuth", "solve_batch"]

_MARGIN = 1e-4  # inner margin δ on every scaled constraint (the result meets the exact constraints)
_PENALTY = 1e8  # ρ of the quadratic penalty on margin violations
_GAIN_TOL = 1e-3  # LM stops when an accepted step lowers Φ by less than this fraction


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
    n = shape_rows(prob)
    eye = np.eye(nv)
    r, g = evaluate(prob, x, ctx, w_c)
    cost = np.sum(r * r, axis=1) + _PENALTY * np.sum(np.maximum(0.0, _MARGIN - g) ** 2, axis=1)
    lam = np.full(M, 1e-2)
    nu = np.full(M, 2.0)
    active = np.ones(M, dtype=bool)
    for _ in range(max_iter):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        xa, ca = x[idx], (ctx if idx.size == M else ctx.take(idx))
        ra, ga, Jr, Jg = evaluate(prob, xa, ca, w_c, jac=True)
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
        rt, gt = evaluate(prob, xt, ca, w_c)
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
            rs, gs = evaluate(prob, xs, ca, w_c)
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


def default_x0(prob: AnchorProblem, A, beta_rad=np.radians(60.0), psi_offset=0.0):
    """Spec §2.5 initial guess: ψ_k = azimuth from A toward O_k, β_k = 60° (n = 2: ψ along O_1 − O_2)."""
    d = prob.bases_m[None, :, :] - A[:, None, :]
    psi = np.arctan2(d[..., 1], d[..., 0]) + psi_offset
    if prob.n == 2:
        db = prob.bases_m[0] - prob.bases_m[1]
        psi1 = np.full((len(A), 1), np.arctan2(db[1], db[0]) + psi_offset)
        return np.concatenate([psi1, np.full((len(A), 2), beta_rad)], axis=1)
    return np.concatenate([psi, np.full_like(psi, beta_rad)], axis=1)


def level_elevation_rad(prob: AnchorProblem) -> float:
    """β of equal cables at the target level: sin β = h / L = m g / (n T_ref) (clipped to [β_min, 80°])."""
    s_ = prob.mass_kg * prob.gravity_mps2 / (prob.n * prob.tension_target_n)
    return float(np.clip(np.arcsin(min(s_, 1.0)), prob.beta_min_rad, np.radians(80.0)))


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


def plane_azimuth(prob: AnchorProblem, f, x0):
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


def _evaluate_final(prob: AnchorProblem, x, ctx: SampleContext, w_c):
    """Exact checks of a candidate: tensions (`tensions_from_directions`), IK, separation, β."""
    P, U, psi, beta = ends_from_x(prob, x, ctx.A, ctx.psi_fix)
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
    if prob.level_on:
        obj = obj + prob.level_weight * ((Tbar - prob.tension_target_n) / prob.tension_target_n) ** 2
    if ctx.prev is not None and w_c > 0:
        obj = obj + w_c * np.sum((P - ctx.prev) ** 2, axis=(1, 2)) / prob.cable_length_m ** 2
    return P, T, code, obj, tr.residual_n, psi, beta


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
    psi_fix = plane_azimuth(prob, f, x0)
    P0, _, _, _ = ends_from_x(prob, x0, A, psi_fix)
    ctx = SampleContext(A, f, prev, best_branch(prob, P0), psi_fix, x0, float(np.sqrt(start_weight)))
    xb, _ = _solve_lm(prob, x0, ctx, w_c)
    P, T, code, obj, res, psi, beta = _evaluate_final(prob, xb, ctx, w_c)
    bad = code != 0
    if np.any(bad):  # an exact check failed although the smooth constraints held: not converged
        code[bad] = np.where(np.isin(code[bad], (2, 3, 4, 5, 6, 7, 8, 9)), code[bad], 10)
    _, g = evaluate(prob, xb, ctx, w_c)
    return dict(P=P, T=T, code=code, obj=obj, res=res, psi=psi, beta=beta, x=xb, gmin=g.min(axis=1))


def solve_batch(prob: AnchorProblem, A, f, prev=None, w_c=0.0, x_init=None, multistart=True,
                start_weight=DEFAULT_START_WEIGHT, extra_starts: Sequence[np.ndarray] = ()):
    """Solve the §2.5 problem for a batch A (M,3), f (M,3); returns a dict of arrays (M, …).

    Starts, in order: `x_init` (warm start) if given, the spec's initial guess, with the level term the
    spec's guess at the target level's elevation (`level_elevation_rad`), then `_STARTS[1:]` and
    `extra_starts` (multi-start). A sample is done when it is feasible with objective ≤ `_OBJ_TOL` (equal
    tensions), feasible after `_MAX_STARTS_FEASIBLE` starts (the feasible result of least objective is
    kept) or clearly infeasible after `_MAX_STARTS_HOPELESS` starts; an infeasible sample keeps its first
    start's diagnosis. Small batches run the further starts side by side (same result, less overhead)."""
    M, n = len(A), prob.n
    nv = n_vars(n)
    out = dict(P=np.full((M, n, 3), np.nan), T=np.full((M, n), np.nan), code=np.full(M, 1, dtype=np.int8),
               obj=np.full(M, np.inf), res=np.full(M, np.nan), psi=np.full((M, n), np.nan),
               beta=np.full((M, n), np.nan), x=np.full((M, nv), np.nan))
    todo = np.nonzero(_prefilter(prob, A))[0]
    # next to the spec's guess, with the level term, the same at the cables' elevation of the target level
    # (T̄ = m g L / (n h), spec §15.1): from β = 60° the iterate can stall on a reach boundary on its way to
    # the level. Second, not first: from the level's elevation the from-scratch formation put paper_sim's
    # robot 1 over its base axis at scenario 1's start, its base joint then ran into its ±π margin
    level = [(level_elevation_rad(prob), 0.0)] if prob.level_on else []
    starts = [] if x_init is None else [np.asarray(x_init, float)]
    starts += list(_STARTS[:1]) + level + (list(_STARTS[1:]) if multistart else [])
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
        return idx, default_x0(prob, A[idx], *spec)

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
