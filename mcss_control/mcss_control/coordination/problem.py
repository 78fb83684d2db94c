"""The §8.4 robot-end problem: precomputed data and the batched F_rob (Eqs. 20–22 and the penalties) of one
executed payload trajectory, as a ``mcss_planning.optim`` Problem over the offset coefficients.

Performance (not an API promise): the cost function uses n = 3 fast paths for the tensions
(cofactor solve, = ``statics.tensions`` for n = 3), for S_c (= ``stability.stability_factor``) and a
trigonometry-free joint-limit filter, and an exact three-stage broad phase for the collision penalties
(see ``RobotEndProblem._collision_penalties``): each actual end lies within the chord bound R(u) of its
nominal position (offset norm ≤ √3·c_max·Σ_m φ_m(u), radial projection on the cable sphere), so only
obstacles whose bounding sphere meets the nominal cable capsule / end ball grown by R(u) can be touched;
the exact distances come from ``mcss_core.geometry`` (the functions behind ``collision.system_clearances``)
and only for pairs whose bounding-sphere test fires (every other pair has zero penetration exactly).
Tests check every fast path against the reference functions. Pure.
"""
from __future__ import annotations


import numpy as np

from mcss_core import collision as col
from mcss_core import geometry as geom
from mcss_core import stability as sb
from mcss_core import statics as st
from mcss_core.config import RigConfig
from mcss_core.geometry import ObstacleSet
from mcss_planning.optim import Evaluation, Problem

from .fast_statics import stability3, tensions3
from .joint_limits import JointLimits, joint_violation
from .params import CoordinationParams
from .sampling import offset_basis

__all__ = ["RobotEndProblem"]

_TWO_PI = 2.0 * np.pi
_BROAD_EPS_M = 1e-6  # slack of the collision broad phase (rounding)


def _segment_point_distance(a, b, c):
    """Distance from points c to segments [a, b] (broadcast over leading axes, last axis 3)."""
    ab = b - a
    ac = c - a
    l2 = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", ac, ab) / np.where(l2 > 0.0, l2, 1.0), 0.0, 1.0)
    e = ac - t[..., None] * ab
    return np.sqrt(np.einsum("...i,...i->...", e, e))


class RobotEndProblem:
    """Precomputed data and the batched F_rob of spec §8.4 (internal to :func:`.offline.coordinate`)."""

    def __init__(self, rig: RigConfig, obstacles: ObstacleSet, t, H, acc, P0, params: CoordinationParams,
                 with_stability: bool, A=None):
        self.rig = rig
        self.params = params
        self.n = rig.n_robots
        self.n_s = H.shape[0]
        self.M = params.n_basis
        self.L = float(rig.cable.length_m)
        self.c_max = params.c_max_for(self.L)
        self.t = t
        self.H = H
        self.A = H + rig.attachment_offsets_m[0] if A is None else np.asarray(A, dtype=float)
        self.P0 = P0
        self.f = np.ascontiguousarray(st.load_vector(rig.object.mass_kg, acc, rig.gravity_mps2, (self.n_s,)))
        self.tlim = tuple(float(v) for v in rig.tension_limits_n)
        self.bases = rig.bases_m
        self.links = rig.links_m
        self.limits = rig.joint_limits_rad
        m = params.constraint_margin
        self.margin = m
        lim = self.limits
        full = (lim[..., 1] - lim[..., 0]) >= _TWO_PI - 1e-9
        shrink = np.where(full, 0.0, np.minimum(m, 0.25 * (lim[..., 1] - lim[..., 0])))
        self.limits_pen = np.stack([lim[..., 0] + shrink, lim[..., 1] - shrink], axis=-1)
        self.joint_pen = JointLimits(self.limits_pen)
        # the nominal ends' base-joint azimuth (front branch), followed continuously along the samples
        self.base_full = full[:, 0]
        self.base_limited = bool(np.any(~self.base_full))
        self.psi_nom = np.unwrap(np.arctan2(P0[..., 1] - self.bases[:, 1], P0[..., 0] - self.bases[:, 0]), axis=0)
        self.shoulders = rig.shoulders_m
        self.rmin = np.abs(self.links[:, 1] - self.links[:, 2])
        self.rmax = self.links[:, 1] + self.links[:, 2]
        self.d_safe = float(rig.min_robot_separation_m)
        mr = params.reach_margin
        self.rmin_pen = self.rmin * (1.0 + m + mr)
        self.rmax_pen = self.rmax * (1.0 - m - mr)
        self.d_safe_pen = self.d_safe * (1.0 + m)
        self.axis_min = params.axis_margin * self.rmax if params.axis_margin > 0.0 else None
        t_lo, t_hi = (float(v) for v in rig.tension_limits_n)
        self.tlim_pen = (t_lo + m * (t_hi - t_lo), t_hi - m * (t_hi - t_lo))
        self.pi, self.pj = np.triu_indices(self.n, 1)
        self.with_stability = with_stability
        self.phi = offset_basis(self.n_s, self.M, params.offset_end_order)
        steps = np.linalg.norm(np.diff(P0, axis=0), axis=-1)
        self.ds_bar = max(float(np.mean(steps)), 1e-9 * self.L)
        self.P0c = tuple(np.ascontiguousarray(P0[..., c]) for c in range(3))
        self.ones_n = np.ones(self.n)
        self.Ac = tuple(np.ascontiguousarray(np.broadcast_to(self.A[:, c, None], (self.n_s, self.n)))
                        for c in range(3))
        self.d0 = tuple(np.ascontiguousarray(P0[..., c] - self.Ac[c]) for c in range(3))
        self.geometry = col.SystemGeometry.from_rig(rig)
        self.mode = params.collision_mode
        self.obstacles = obstacles
        self._broad_phase()

    def _base_wrap_excess(self, px, py) -> np.ndarray:
        """(N,) Σ over samples and robots of how far (rad) the base joint, followed continuously from the
        nominal ends, goes beyond its limits. The wrapped excess of ``joint_violation`` is at most the
        margin inside a ±π stop (past it φ1 wraps to the other side, inside the range again), so an
        offset carrying an end across the stop cost almost nothing; here φ1 is the nominal's plus the
        offset's turn from it (within ±π: the offsets are far shorter than the reach), so a crossing
        costs its full depth. Robots whose base turns a full circle add nothing."""
        if not self.base_limited:
            return np.zeros(px.shape[0])
        turn = np.arctan2(py - self.bases[:, 1], px - self.bases[:, 0]) - self.psi_nom
        phi = self.psi_nom + (turn + np.pi) % _TWO_PI - np.pi
        lo, hi = self.limits_pen[:, 0, 0], self.limits_pen[:, 0, 1]
        ex = np.maximum(0.0, phi - hi) + np.maximum(0.0, lo - phi)
        return np.where(self.base_full, 0.0, ex).sum(axis=(1, 2))

    # -- collision broad phase ------------------------------------------------------------------------
    def _broad_phase(self) -> None:
        o = self.obstacles
        n_obs = o.n_obstacles
        self.C = np.broadcast_to(o.centers_m, (self.n_s, n_obs, 3)) if n_obs else np.zeros((self.n_s, 0, 3))
        shapes = (o.sample(0) if o.is_batched else o).to_shapes() if n_obs else ()
        self.single = [ObstacleSet.from_shapes([sh]) for sh in shapes]
        self.ref_off = o.reference_offsets_m
        # obstacles whose Eq. 7 distance is (centre distance − D_G): spheres, or all in paper mode
        self.closed_form = (o.kinds == geom.KIND_SPHERE) | (self.mode == "paper") if n_obs else np.zeros(0, bool)
        self.DG = o.bounding_radii(2.0) if n_obs else np.zeros(0)  # Table 1 D_G (cuboid /2)
        geo = self.geometry
        grow_m = self.margin * self.L  # constraint tightening of the penalties (CoordinationParams)
        self.cab_size = geo.cable_radius_m + geo.safety_margin_m + grow_m
        self.end_size = geo.robot_end_radius_m + geo.safety_margin_m + grow_m
        # chord bound of the end displacement: offset norm ≤ √3·c_max·Σφ, projected on the cable sphere
        rho = np.sqrt(3.0) * self.c_max * self.phi.sum(axis=1) / self.L
        chord = 2.0 * self.L * np.sin(0.5 * np.arcsin(np.minimum(rho, 1.0)))
        self.R = np.where(rho < 1.0, chord, 2.0 * self.L) + _BROAD_EPS_M  # (n_s,)
        if n_obs == 0:
            self.cab = self.end = (np.zeros(0, int),) * 3
            self.cab_need = self.end_need = np.zeros(0)
            return
        a = self.A[:, None, None, :]
        b = self.P0[:, :, None, :]
        c = self.C[:, None, :, :]
        grow = self.R[:, None, None] + self.DG[None, None, :]
        dc = _segment_point_distance(a, b, c)  # (n_s, n, n_obs)
        de = np.linalg.norm(b - c, axis=-1)
        self.cab = np.nonzero(dc < grow + self.cab_size)
        self.end = np.nonzero(de < grow + self.end_size)
        # nominal gap of each kept triple: the actual cable/end can only reach the bounding sphere if its
        # end moved by more than this (stage 2 of `_collision_penalties`)
        self.cab_need = dc[self.cab] - self.DG[self.cab[2]] - self.cab_size
        self.end_need = de[self.end] - self.DG[self.end[2]] - self.end_size

    def _collision_penalties(self, px, py, pz):
        """(P_cab, P_end) per candidate: Σ over samples and cables/ends of the Eq. 7 penetration depth of
        the nearest obstacle (spec §3.2, §8.4).

        Exact, in three stages: (1) the precomputed (sample, robot, obstacle) triples whose bounding sphere
        the chord bound allows to reach; (2) per candidate, the actual end displacement d = ‖P − P⁰‖ must
        exceed the nominal gap (every point of the actual cable lies within d of the nominal cable point);
        (3) the bounding-sphere test on the actual cable/end, then the exact distance (closed form for
        spheres and in paper mode, else the geometry functions behind ``collision.system_clearances``, one
        call per obstacle involved). Penetration of a cable/end = the largest over its obstacles, i.e. that
        of the nearest one (one obstacle per cable, §3.3)."""
        N = px.shape[0]
        n, n_s = self.n, self.n_s
        out = [np.zeros(N), np.zeros(N)]
        if self.cab[0].size == 0 and self.end[0].size == 0:
            return out[0], out[1]
        ddx, ddy, ddz = px - self.P0c[0], py - self.P0c[1], pz - self.P0c[2]
        disp = np.sqrt(ddx * ddx + ddy * ddy + ddz * ddz)  # (N, n_s, n)
        dmax = disp.max(axis=0)
        for slot, kind in enumerate(("cable", "end")):
            uu, kk, jj = self.cab if kind == "cable" else self.end
            if uu.size == 0:
                continue
            need = self.cab_need if kind == "cable" else self.end_need
            live = np.flatnonzero(dmax[uu, kk] > need)
            if live.size == 0:
                continue
            uu, kk, jj, need = uu[live], kk[live], jj[live], need[live]
            rows, cols = np.nonzero(disp[:, uu, kk] > need)
            if rows.size == 0:
                continue
            u_h, k_h, j_h = uu[cols], kk[cols], jj[cols]
            bx, by, bz = px[rows, u_h, k_h], py[rows, u_h, k_h], pz[rows, u_h, k_h]
            cx, cy, cz = self.C[u_h, j_h, 0], self.C[u_h, j_h, 1], self.C[u_h, j_h, 2]
            if kind == "cable":
                ax, ay, az = self.A[u_h, 0], self.A[u_h, 1], self.A[u_h, 2]
                bx, by, bz = bx - ax, by - ay, bz - az
                ox, oy, oz = cx - ax, cy - ay, cz - az
                t = np.clip((ox * bx + oy * by + oz * bz) / (bx * bx + by * by + bz * bz), 0.0, 1.0)
                ex, ey, ez = ox - t * bx, oy - t * by, oz - t * bz
                size = self.cab_size
            else:
                ex, ey, ez = bx - cx, by - cy, bz - cz
                size = self.end_size
            dist = np.sqrt(ex * ex + ey * ey + ez * ez)
            hit = np.flatnonzero(dist < self.DG[j_h] + size)
            if hit.size == 0:
                continue
            rows, u_h, k_h, j_h, dist = rows[hit], u_h[hit], k_h[hit], j_h[hit], dist[hit]
            # closed form where the Eq. 7 distance is the centre distance − D_G (sphere obstacles in exact
            # mode, every obstacle in paper mode)
            pen = np.maximum(0.0, size - (dist - self.DG[j_h]))
            for j in np.unique(j_h[~self.closed_form[j_h]]):
                sel = np.flatnonzero(j_h == j)
                us = u_h[sel]
                obs = self.single[j].at_positions((self.C[us, j] - self.ref_off[j])[:, None, :])
                ends = np.stack([px[rows[sel], us, k_h[sel]], py[rows[sel], us, k_h[sel]],
                                 pz[rows[sel], us, k_h[sel]]], axis=-1)[:, None, :]
                if kind == "cable":
                    d = geom.segment_distances(self.A[us][:, None, :], ends, obs, self.mode)
                else:
                    d = geom.point_distances(ends, obs, self.mode)
                pen[sel] = np.maximum(0.0, size - d.reshape(-1))
            key = (rows * n_s + u_h) * n + k_h
            uniq, inv = np.unique(key, return_inverse=True)
            deepest = np.zeros(uniq.size)
            np.maximum.at(deepest, inv, pen)
            out[slot] += np.bincount(uniq // (n_s * n), weights=deepest, minlength=N)
        return out[0], out[1]

    # -- ends from coefficients ------------------------------------------------------------------------
    def components(self, x: np.ndarray):
        """Actual ends and unit cable directions as components, each (N, n_s, n), for coefficient rows
        x (N, D) laid out as (robot k, basis m, axis c)."""
        N = x.shape[0]
        c = x.reshape(N, self.n, self.M, 3).transpose(0, 3, 2, 1)  # (N, 3, M, n)
        off = np.matmul(self.phi, c)  # (N, 3, n_s, n)
        dx = off[:, 0] + self.d0[0]
        dy = off[:, 1] + self.d0[1]
        dz = off[:, 2] + self.d0[2]
        inv = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx * inv, dy * inv, dz * inv
        L = self.L
        return (self.Ac[0] + L * ux, self.Ac[1] + L * uy, self.Ac[2] + L * uz), (ux, uy, uz)

    def ends(self, x: np.ndarray) -> np.ndarray:
        """Actual ends (N, n_s, n, 3) for coefficient rows x (N, D) (offsets + exact radial projection)."""
        (px, py, pz), _ = self.components(np.asarray(x, dtype=float))
        return np.stack([px, py, pz], axis=-1)

    # -- cost ------------------------------------------------------------------------------------------
    def terms(self, x: np.ndarray):
        """(dict of F_rob terms, each (N,), stability (N,) or None) for coefficient rows x (N, D)."""
        (px, py, pz), (ux, uy, uz) = self.components(x)
        N = px.shape[0]
        tmin, tmax = self.tlim
        sx, sy, sz = np.diff(px, axis=1), np.diff(py, axis=1), np.diff(pz, axis=1)
        K = np.sqrt(sx * sx + sy * sy + sz * sz).sum(axis=1)  # (N, n)
        smooth = 0.0
        for s_ in (sx, sy, sz):
            a_ = np.diff(s_, axis=1)
            smooth = smooth + np.einsum("nuk,nuk->n", a_, a_)
        smooth = smooth / self.ds_bar
        c_t = np.var(K, axis=1)
        if self.pi.size:
            qx, qy, qz = (p_[..., self.pi] - p_[..., self.pj] for p_ in (px, py, pz))
            dist = np.sqrt(qx * qx + qy * qy + qz * qz).reshape(N, -1)
            hinge = np.maximum(0.0, self.d_safe - dist).sum(axis=1)
            p_sep = np.maximum(0.0, self.d_safe_pen - dist).sum(axis=1)
        else:
            hinge = p_sep = np.zeros(N)
        # C_F: e = (P − P̄) − (P⁰ − P̄⁰) = d − mean_k d with d = P − P⁰,
        # so Σ_k ‖e‖² = Σ_k ‖d‖² − ‖Σ_k d‖²/n
        c_f = 0.0
        for p_, r_ in zip((px, py, pz), self.P0c):
            d_ = p_ - r_
            sk = d_ @ self.ones_n
            c_f = c_f + np.einsum("nuk,nuk->n", d_, d_) - np.einsum("nu,nu->n", sk, sk) / self.n
        c_f = np.maximum(c_f, 0.0)
        residual = 0.0
        if self.n == 3:
            T, cof, det = tensions3(ux, uy, uz, self.f[:, 0], self.f[:, 1], self.f[:, 2])
        else:
            U = np.stack([ux, uy, uz], axis=-2)  # (N, n_s, 3, n)
            tr = st.tensions_from_directions(U, self.f, self.tlim)
            # n = 2: out-of-plane loads leave an equilibrium residual (spec §2.4); n ≥ 4: ≈ 0
            T, residual = tr.tensions_n, tr.residual_n.sum(axis=1)
        T = np.nan_to_num(T, nan=1e12, posinf=1e12, neginf=-1e12)
        lo_t, hi_t = self.tlim_pen
        excess_t = (np.maximum(0.0, lo_t - T) + np.maximum(0.0, T - hi_t)).sum(axis=(1, 2))
        p_ten = (excess_t + residual) / (tmax - tmin)
        viol, rho = joint_violation(px, py, pz, self.bases, self.links, self.joint_pen, return_rho=True)
        p_joint = viol.sum(axis=(1, 2)) + self._base_wrap_excess(px, py)
        p_reach = (np.maximum(0.0, rho - self.rmax_pen) + np.maximum(0.0, self.rmin_pen - rho)).sum(axis=(1, 2))
        if self.axis_min is not None:  # the ends kept off their bases' vertical axes (params.axis_margin)
            r_h = np.hypot(px - self.bases[:, 0], py - self.bases[:, 1])
            p_reach = p_reach + np.maximum(0.0, self.axis_min - r_h).sum(axis=(1, 2))
        p_cab, p_end = self._collision_penalties(px, py, pz)
        t_mean = T.mean(axis=2)
        balance = (np.var(T, axis=2) / np.maximum(t_mean * t_mean, 1e-300)).sum(axis=1)
        terms = {"length": K.sum(axis=1), "smoothness": smooth, "C_T": c_t, "C_S": hinge, "C_F": c_f,
                 "balance": balance, "P_ten": p_ten, "P_reach": p_reach, "P_joint": p_joint, "P_cab": p_cab,
                 "P_end": p_end, "P_sep": p_sep}
        stab = None
        if self.with_stability:
            if self.n == 3:
                s = stability3(self.H[:, 0], self.H[:, 1], px, py, cof, det, T, self.tlim)
            else:
                P = np.stack([px, py, pz], axis=-1)
                s = sb.stability_factor(np.broadcast_to(self.H, (N, self.n_s, 3)), P, T, self.tlim,
                                        np.broadcast_to(self.A, (N, self.n_s, 3))).sc
            stab = s.min(axis=1)
        return terms, stab

    def combine(self, terms) -> np.ndarray:
        p = self.params
        pen = sum(terms[k] for k in ("P_ten", "P_reach", "P_joint", "P_cab", "P_end", "P_sep"))
        return (terms["length"] + p.w_sm * terms["smoothness"] + p.w_T * terms["C_T"] + p.w_S * terms["C_S"]
                + p.w_F * terms["C_F"] + p.w_tension_balance * terms["balance"] + p.w_pen * pen)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        terms, stab = self.terms(np.asarray(x, dtype=float))
        return Evaluation(self.combine(terms), stab)

    def problem(self) -> Problem:
        D = 3 * self.M * self.n
        return Problem("force_position_coordination", np.full(D, -self.c_max), np.full(D, self.c_max),
                       self.evaluate)
