"""Stability constraint factor S_c (spec §5.5, Eq. 13) and the precomputed stability map (spec §2.5).

    S_c = (μ1 λ_p + μ2 λ_q) · (ν1 τ_p + ν2 τ_q),   defaults μ1 = μ2 = ν1 = ν2 = 0.5   [DESIGN CHOICE, §5.5]

* λ_p (centrality) = clip(d_∂(H_xy) / d_∂(G_xy), 0, 1): signed distance (positive inside) from the payload
  projection to the boundary of the convex hull of the anchors {P_k,xy}, relative to that of their centroid G.
* λ_q (gravity-cone margin) = clip(φ_m / φ_ref, 0, 1), φ_ref = 30°: for every face (u_i, u_j) of the cone
  spanned by the cable directions, the unit normal n_ij ∝ u_i × u_j oriented toward the remaining cables;
  face angle asin(n_ij · ẑ); φ_m = min over faces.
* τ_p (tension margin) = clip(min_k min(T_k − T_min, T_max − T_k) / ((T_max − T_min)/2), 0, 1).
* τ_q (tension balance) = min T / max T if min T > 0 else 0.

Two robots (spec §10.6, Fig. 20) make the anchor "polygon" a segment and the cone a planar wedge:
[DESIGN CHOICE] λ_p then measures the position along the segment (distance to the nearer end over half the
length) and λ_q uses the wedge's two edge normals inside the cable plane.

S_c is set to 0 where the state is infeasible (`feasible` false, a tension outside [T_min, T_max], or the
payload projection outside the anchor polygon), as §5.5 requires ("0 when either the position or the
tension is infeasible") [keyword `zero_if_infeasible`, default True].

`StabilityMap` precomputes S_c, feasibility, ends and tensions on a grid over the workspace with the §2.5
anchor placement, evaluates by vectorised trilinear interpolation (infeasible grid points hold S_c = 0;
points outside the grid get 0) and caches to disk (npz) keyed by a hash of everything it depends on.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Tuple

import numpy as np
from scipy import ndimage

from . import statics as st
from . import validation

DEFAULT_PHI_REF_RAD = np.radians(30.0)
DEFAULT_SPACING_M = 0.25  # spec §2.5 [DESIGN CHOICE]
STABILITY_THRESHOLD = 0.6  # spec §5.5
MAP_FORMAT_VERSION = "mcss-stability-map-2"
_TOL_N = 1e-6


def _weights(pair, name):
    w = validation.array(pair, name)
    if w.shape != (2,) or np.any(w < 0) or abs(w.sum() - 1.0) > 1e-9:
        raise ValueError(f"{name}: expected two non-negative weights summing to 1, got {pair!r}")
    return float(w[0]), float(w[1])


@dataclass(frozen=True)
class StabilityResult:
    """S_c and its components, each (…,) (spec §5.5)."""

    sc: np.ndarray
    lambda_p: np.ndarray
    lambda_q: np.ndarray
    tau_p: np.ndarray
    tau_q: np.ndarray
    feasible: np.ndarray


def signed_distance_to_hull(point_xy, vertices_xy) -> np.ndarray:
    """Signed distance (positive inside) from points (…, 2) to the boundary of the convex hull of
    vertices (…, n, 2), n ≥ 3, batched. Hull edges are found by testing, for every ordered pair (i, j),
    whether all vertices lie left of i→j (so vertices need not be ordered or in convex position).
    Degenerate (collinear) vertex sets give a non-positive distance everywhere."""
    p = validation.array(point_xy, "point_xy")
    V = validation.array(vertices_xy, "vertices_xy")
    if V.ndim < 2 or V.shape[-1] != 2 or V.shape[-2] < 3:
        raise ValueError(f"vertices_xy: expected (..., n>=3, 2), got {V.shape}")
    n = V.shape[-2]
    ii, jj = np.array([(i, j) for i in range(n) for j in range(n) if i != j]).T
    a, b = V[..., ii, :], V[..., jj, :]  # (..., E, 2)
    e = b - a
    elen = np.linalg.norm(e, axis=-1)
    rel = V[..., None, :, :] - a[..., :, None, :]  # (..., E, n, 2)
    cross = e[..., :, None, 0] * rel[..., 1] - e[..., :, None, 1] * rel[..., 0]
    scale = np.maximum(elen, 1e-300)[..., None] * np.max(np.abs(V), axis=(-2, -1))[..., None, None].clip(1.0)
    is_edge = np.all(cross >= -1e-12 * scale, axis=-1) & (elen > 1e-12)
    q = p[..., None, :] - a
    line = (e[..., 0] * q[..., 1] - e[..., 1] * q[..., 0]) / np.maximum(elen, 1e-300)  # + left (inside)
    inside_d = np.min(np.where(is_edge, line, np.inf), axis=-1)
    t = np.clip(np.sum(q * e, axis=-1) / np.maximum(elen ** 2, 1e-300), 0.0, 1.0)
    seg = np.linalg.norm(q - t[..., None] * e, axis=-1)
    outside_d = np.min(np.where(is_edge, seg, np.inf), axis=-1)
    inside = np.all(np.where(is_edge, line >= 0.0, True), axis=-1)
    d = np.where(inside, inside_d, -outside_d)
    return np.where(np.any(is_edge, axis=-1), d, -np.inf)


def cone_margin_rad(directions) -> np.ndarray:
    """φ_m (spec §5.5): the smallest face angle asin(n_ij·ẑ) of the cone spanned by the unit cable
    directions (…, n, 3), face normals oriented toward the remaining cables; negative when the vertical is
    outside the cone. n = 2: the wedge's edge normals inside the cable plane. −inf for a degenerate cone."""
    u = validation.array(directions, "directions")
    if u.ndim < 2 or u.shape[-1] != 3 or u.shape[-2] < 2:
        raise ValueError(f"directions: expected (..., n>=2, 3), got {u.shape}")
    n = u.shape[-2]
    if n == 2:
        angles = []
        for k, j in ((0, 1), (1, 0)):
            uk, uj = u[..., k, :], u[..., j, :]
            v = uj - np.sum(uj * uk, axis=-1, keepdims=True) * uk
            nv = np.linalg.norm(v, axis=-1)
            ang = np.arcsin(np.clip(v[..., 2] / np.maximum(nv, 1e-300), -1.0, 1.0))
            angles.append(np.where(nv > 1e-12, ang, -np.inf))
        return np.minimum(*angles)
    best = np.full(u.shape[:-2], np.inf)
    any_face = np.zeros(u.shape[:-2], dtype=bool)
    for i in range(n):
        for j in range(i + 1, n):
            nn = np.cross(u[..., i, :], u[..., j, :])
            norm = np.linalg.norm(nn, axis=-1)
            nn = nn / np.maximum(norm, 1e-300)[..., None]
            others = [k for k in range(n) if k not in (i, j)]
            s = np.einsum("...kc,...c->...k", u[..., others, :], nn)
            pos = np.all(s >= -1e-12, axis=-1)
            neg = np.all(s <= 1e-12, axis=-1)
            valid = (norm > 1e-12) & (pos | neg)
            sign = np.where(pos & ~neg, 1.0, np.where(neg & ~pos, -1.0, 1.0))
            ang = np.arcsin(np.clip(sign * nn[..., 2], -1.0, 1.0))
            # a coplanar set (pos and neg both true) is degenerate: both orientations are faces
            ang = np.where(pos & neg, -np.abs(ang), ang)
            best = np.where(valid, np.minimum(best, ang), best)
            any_face |= valid
    return np.where(any_face, best, -np.inf)


def stability_factor(position_m, ends_m, tensions_n, tension_limits_n, attachment_m=None,
                     mu=(0.5, 0.5), nu=(0.5, 0.5), phi_ref_rad: float = DEFAULT_PHI_REF_RAD, feasible=None,
                     zero_if_infeasible: bool = True) -> StabilityResult:
    """S_c (Eq. 13, spec §5.5) with its components, vectorised over the batch.

    position_m (…, 3) payload centre H; ends_m (…, n, 3) robot ends P_k; tensions_n (…, n);
    attachment_m (…, 3) the lumped attachment A where the cables act (default H); feasible (…) an
    optional external feasibility flag (e.g. `AnchorPlacement.feasible`).
    """
    H = validation.array(position_m, "position_m")
    P = validation.array(ends_m, "ends_m")
    T = validation.array(tensions_n, "tensions_n")
    if H.shape[-1:] != (3,):
        raise ValueError(f"position_m: expected (..., 3), got {H.shape}")
    if P.ndim < 2 or P.shape[-1] != 3:
        raise ValueError(f"ends_m: expected (..., n, 3), got {P.shape}")
    n = P.shape[-2]
    if n < 2:
        raise ValueError("ends_m: need at least 2 robots")
    if T.shape[-1:] != (n,):
        raise ValueError(f"tensions_n: expected (..., {n}), got {T.shape}")
    tmin, tmax = st.tension_limits(tension_limits_n)
    m1, m2 = _weights(mu, "mu")
    n1, n2 = _weights(nu, "nu")
    phi_ref_rad = validation.positive(phi_ref_rad, "phi_ref_rad")
    A = H if attachment_m is None else validation.array(attachment_m, "attachment_m")
    batch = np.broadcast_shapes(H.shape[:-1], P.shape[:-2], T.shape[:-1], A.shape[:-1])
    H = np.broadcast_to(H, batch + (3,))
    P = np.broadcast_to(P, batch + (n, 3))
    T = np.broadcast_to(T, batch + (n,))
    A = np.broadcast_to(A, batch + (3,))
    Pxy, Hxy = P[..., :2], H[..., :2]
    if n == 2:
        e = Pxy[..., 1, :] - Pxy[..., 0, :]
        length = np.linalg.norm(e, axis=-1)
        t = np.sum((Hxy - Pxy[..., 0, :]) * e, axis=-1) / np.maximum(length ** 2, 1e-300)
        lam_p = np.where(length > 1e-12, np.clip(np.minimum(t, 1.0 - t) / 0.5, 0.0, 1.0), 0.0)
        inside = (t > 0.0) & (t < 1.0)
    else:
        d_h = signed_distance_to_hull(Hxy, Pxy)
        d_g = signed_distance_to_hull(np.mean(Pxy, axis=-2), Pxy)
        ok = np.isfinite(d_g) & (d_g > 1e-12)
        lam_p = np.where(ok, np.clip(d_h / np.where(ok, d_g, 1.0), 0.0, 1.0), 0.0)
        inside = d_h > 0.0
    d = P - A[..., None, :]
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(norm <= 1e-12):
        raise ValueError("ends_m: a robot end coincides with the attachment point")
    phi_m = cone_margin_rad(d / norm)
    lam_q = np.clip(np.nan_to_num(phi_m / phi_ref_rad, neginf=0.0), 0.0, 1.0)
    margin = np.min(np.minimum(T - tmin, tmax - T), axis=-1)
    tau_p = np.clip(margin / (0.5 * (tmax - tmin)), 0.0, 1.0)
    tmn, tmx = np.min(T, axis=-1), np.max(T, axis=-1)
    tau_q = np.where(tmn > 0.0, tmn / np.where(tmx > 0, tmx, 1.0), 0.0)
    sc = (m1 * lam_p + m2 * lam_q) * (n1 * tau_p + n2 * tau_q)
    feas = inside & np.all((T >= tmin - _TOL_N) & (T <= tmax + _TOL_N), axis=-1)
    if feasible is not None:
        feas = feas & np.broadcast_to(np.asarray(feasible, dtype=bool), batch)
    if zero_if_infeasible:
        sc = np.where(feas, sc, 0.0)
    return StabilityResult(sc=sc, lambda_p=lam_p, lambda_q=lam_q, tau_p=tau_p, tau_q=tau_q, feasible=feas)


def stability_of_placement(placement: "st.AnchorPlacement", position_m, tension_limits_n, **kw) -> StabilityResult:
    """S_c of a `statics.AnchorPlacement` (infeasible placements give 0)."""
    n = placement.ends_m.shape[-2]
    bad = ~np.all(np.isfinite(placement.ends_m), axis=(-2, -1)) | ~np.all(np.isfinite(placement.tensions_n), -1)
    P = np.where(bad[..., None, None], placement.attachment_m[..., None, :] + _dummy_ends(n), placement.ends_m)
    T = np.where(bad[..., None], 1.0, placement.tensions_n)
    return stability_factor(position_m, P, T, tension_limits_n, placement.attachment_m,
                            feasible=placement.feasible & ~bad, **kw)


# ----------------------------------------------------------------------------------------------------
def default_cache_dir() -> Path:
    """$MCSS_CACHE_DIR, else ~/.cache/mcss."""
    env = os.environ.get("MCSS_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "mcss"


def _grid_axes(wmin, wmax, spacing):
    axes = []
    for lo, hi in zip(wmin, wmax):
        k = int(np.ceil((hi - lo) / spacing - 1e-9))
        axes.append(lo + spacing * np.arange(k + 1))
    return axes


def map_key(problem: "st.AnchorProblem", workspace_min_m, workspace_max_m, spacing_m, mu, nu, phi_ref_rad) -> str:
    """sha256 of everything the map depends on (layout, links, joint limits, L, m, g, T-limits, attachment,
    anchor options, tension level term, workspace, spacing, S_c weights, format version)."""
    def r(a):
        return np.round(np.asarray(a, dtype=float), 12).tolist()
    blob = dict(version=MAP_FORMAT_VERSION, bases=r(problem.bases_m), links=r(problem.links_m),
                limits=r(problem.joint_limits_rad), L=r(problem.cable_length_m), m=r(problem.mass_kg),
                g=r(problem.gravity_mps2), T=r(problem.tension_limits_n), att=r(problem.attachment_offset_m),
                dsafe=r(problem.min_separation_m), mr=r(problem.reach_margin), bmin=r(problem.beta_min_rad),
                jl=bool(problem.enforce_joint_limits), wmin=r(workspace_min_m), wmax=r(workspace_max_m),
                h=r(spacing_m), mu=r(mu), nu=r(nu), phi=r(phi_ref_rad),
                level=[None if problem.tension_target_n is None else r(problem.tension_target_n),
                       r(problem.level_weight)])
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class StabilityMap:
    """S_c on a regular grid (spec §2.5 "stability map"); arrays indexed [ix, iy, iz]."""

    origin_m: np.ndarray  # (3,) grid point [0,0,0]
    spacing_m: float
    sc: np.ndarray  # (nx,ny,nz), 0 where infeasible
    feasible: np.ndarray  # (nx,ny,nz) bool
    ends_m: np.ndarray  # (nx,ny,nz,n,3), NaN where no anchor solution
    tensions_n: np.ndarray  # (nx,ny,nz,n)
    reason_code: np.ndarray  # (nx,ny,nz) statics.ANCHOR_REASONS index
    key: str
    build_seconds: float

    @property
    def shape(self) -> Tuple[int, int, int]:
        return tuple(self.sc.shape)

    def grid_points(self) -> np.ndarray:
        """(nx,ny,nz,3) world coordinates of the grid points."""
        axes = [self.origin_m[i] + self.spacing_m * np.arange(self.sc.shape[i]) for i in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def evaluate(self, points_m, strict: bool = False) -> np.ndarray:
        """Trilinear interpolation of S_c at points (…, 3), vectorised; 0 outside the grid. With `strict`,
        0 wherever any of the 8 surrounding grid points is infeasible."""
        p = validation.array(points_m, "points_m")
        if p.shape[-1:] != (3,):
            raise ValueError(f"points_m: expected (..., 3), got {p.shape}")
        shape = np.array(self.sc.shape)
        u = (p - self.origin_m) / self.spacing_m
        eps = 1e-9
        inside = np.all((u >= -eps) & (u <= shape - 1 + eps), axis=-1)
        if not strict:
            # the planners' hot path: one C call does the trilinear interpolation (order=1, no prefilter)
            flat = np.clip(u.reshape(-1, 3), 0.0, shape - 1).T
            val = ndimage.map_coordinates(self.sc, flat, order=1, mode="nearest", prefilter=False)
            return np.where(inside, val.reshape(p.shape[:-1]), 0.0)
        u = np.clip(u, 0.0, shape - 1)
        i0 = np.minimum(np.floor(u).astype(int), np.maximum(shape - 2, 0))
        t = u - i0
        i1 = np.minimum(i0 + 1, shape - 1)
        val = np.zeros(p.shape[:-1])
        allfeas = np.ones(p.shape[:-1], dtype=bool)
        for cx in (0, 1):
            wx = t[..., 0] if cx else 1 - t[..., 0]
            ix = i1[..., 0] if cx else i0[..., 0]
            for cy in (0, 1):
                wy = t[..., 1] if cy else 1 - t[..., 1]
                iy = i1[..., 1] if cy else i0[..., 1]
                for cz in (0, 1):
                    wz = t[..., 2] if cz else 1 - t[..., 2]
                    iz = i1[..., 2] if cz else i0[..., 2]
                    w = wx * wy * wz
                    val = val + w * self.sc[ix, iy, iz]
                    allfeas &= self.feasible[ix, iy, iz] | (w <= 0.0)
        if strict:
            val = np.where(allfeas, val, 0.0)
        return np.where(inside, val, 0.0)

    def nearest_ends(self, points_m) -> np.ndarray:
        """Ends (…, n, 3) stored at the nearest grid point (NaN where none), e.g. as a warm start."""
        p = validation.array(points_m, "points_m")
        idx = np.clip(np.rint((p - self.origin_m) / self.spacing_m).astype(int), 0, np.array(self.sc.shape) - 1)
        return self.ends_m[idx[..., 0], idx[..., 1], idx[..., 2]]

    def translated_ends(self, points_m) -> np.ndarray:
        """Approximate robot ends (…, n, 3) for object positions: the ends stored at the nearest grid point,
        moved by the offset from that grid point (cable directions and lengths kept). NaN where the grid
        point has no anchor solution. Planners use it to see cables before the coordination stage."""
        p = validation.array(points_m, "points_m")
        idx = np.clip(np.rint((p - self.origin_m) / self.spacing_m).astype(int), 0, np.array(self.sc.shape) - 1)
        grid = self.origin_m + self.spacing_m * idx
        return self.ends_m[idx[..., 0], idx[..., 1], idx[..., 2]] + (p - grid)[..., None, :]

    def save(self, path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + f".tmp{os.getpid()}.npz")
        np.savez_compressed(tmp, origin_m=self.origin_m, spacing_m=self.spacing_m, sc=self.sc,
                            feasible=self.feasible, ends_m=self.ends_m, tensions_n=self.tensions_n,
                            reason_code=self.reason_code, key=np.array(self.key),
                            build_seconds=self.build_seconds)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path) -> "StabilityMap":
        with np.load(path, allow_pickle=False) as z:
            return cls(origin_m=z["origin_m"], spacing_m=float(z["spacing_m"]), sc=z["sc"],
                       feasible=z["feasible"].astype(bool), ends_m=z["ends_m"], tensions_n=z["tensions_n"],
                       reason_code=z["reason_code"], key=str(z["key"]), build_seconds=float(z["build_seconds"]))


def direct_stability(problem: "st.AnchorProblem", points_m, initial_ends_m=None, mu=(0.5, 0.5),
                     nu=(0.5, 0.5), phi_ref_rad=DEFAULT_PHI_REF_RAD) -> StabilityResult:
    """S_c at points (…, 3) from a fresh §2.5 anchor placement (optionally warm-started)."""
    pl = st.place_anchors_problem(problem, points_m, initial_ends_m=initial_ends_m)
    return stability_of_placement(pl, points_m, problem.tension_limits_n, mu=mu, nu=nu, phi_ref_rad=phi_ref_rad)


def build_stability_map(problem: "st.AnchorProblem", workspace_min_m, workspace_max_m,
                        spacing_m: float = DEFAULT_SPACING_M, cache_dir=None, use_cache: bool = True,
                        mu=(0.5, 0.5), nu=(0.5, 0.5), phi_ref_rad: float = DEFAULT_PHI_REF_RAD) -> StabilityMap:
    """Precompute the stability map over the box [min, max] (spec §2.5), or load it from the cache.

    Grid points cover the box at `spacing_m` (the last point per axis at or beyond max). Anchors are placed
    layer by layer in z: the lowest layer from the spec's initial guess, each further layer warm-started
    from the solution directly below (continuation along vertical grid lines; the tie-break pull then keeps
    neighbouring solutions alike), falling back to the multi-start; then one downward sweep retries the
    still-infeasible points from the solution above. Everything within a layer is one vectorised batch.
    cache_dir: directory of the npz cache (default `default_cache_dir()`); use_cache=False rebuilds and
    does not write.
    """
    wmin = validation.array(workspace_min_m, "workspace_min_m")
    wmax = validation.array(workspace_max_m, "workspace_max_m")
    if wmin.shape != (3,) or wmax.shape != (3,) or np.any(wmax < wmin):
        raise ValueError("workspace_min_m/workspace_max_m: expected two 3-vectors with min ≤ max")
    spacing = validation.positive(spacing_m, "spacing_m")
    mu_, nu_ = _weights(mu, "mu"), _weights(nu, "nu")
    key = map_key(problem, wmin, wmax, spacing, mu_, nu_, phi_ref_rad)
    cdir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cdir / f"stability_map_{key[:24]}.npz"
    if use_cache and path.exists():
        try:
            m = StabilityMap.load(path)
            if m.key == key:
                return m
        except (OSError, ValueError, KeyError):
            pass  # unreadable cache file: rebuild
    t0 = time.perf_counter()
    axes = _grid_axes(wmin, wmax, spacing)
    G = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)  # (nx,ny,nz,3)
    nx, ny, nz = G.shape[:3]
    n = problem.n
    ends = np.full((nx, ny, nz, n, 3), np.nan)
    tens = np.full((nx, ny, nz, n), np.nan)
    code = np.ones((nx, ny, nz), dtype=np.int8)
    feas = np.zeros((nx, ny, nz), dtype=bool)

    def solve_layer(iz, init):
        pts = G[:, :, iz].reshape(-1, 3)
        pl = st.place_anchors_problem(problem, pts, initial_ends_m=init)
        return pl

    def store(iz, pl, mask=None):
        e = pl.ends_m.reshape(nx, ny, n, 3)
        t = pl.tensions_n.reshape(nx, ny, n)
        c = pl.reason_code.reshape(nx, ny)
        f = pl.feasible.reshape(nx, ny)
        sel = np.ones((nx, ny), bool) if mask is None else mask
        ends[:, :, iz][sel] = e[sel]
        tens[:, :, iz][sel] = t[sel]
        code[:, :, iz][sel] = c[sel]
        feas[:, :, iz][sel] = f[sel]

    def retry_from(iz, jz):
        # points of layer iz still infeasible whose neighbour layer jz is feasible: warm start from there,
        # shifted by the grid step (same cable directions)
        retry = ~feas[:, :, iz] & feas[:, :, jz]
        if not np.any(retry):
            return
        near = ends[:, :, jz] + np.array([0.0, 0.0, (iz - jz) * spacing])
        pl = st.place_anchors_problem(problem, G[:, :, iz][retry], initial_ends_m=near[retry])
        if np.any(pl.feasible):
            sub = retry.copy()
            sub[retry] = pl.feasible
            ends[:, :, iz][sub] = pl.ends_m[pl.feasible]
            tens[:, :, iz][sub] = pl.tensions_n[pl.feasible]
            code[:, :, iz][sub] = pl.reason_code[pl.feasible]
            feas[:, :, iz][sub] = True

    # every node from the spec's initial guess, as `place_anchors_rig` solves a single point, so that at a
    # node the map's ends are the placement's (the planners' cable check sees the formation the fake rig
    # and the coordination start from); warm starts from the layer below / above only where that failed
    for iz in range(nz):
        store(iz, solve_layer(iz, None))
        if iz > 0:
            retry_from(iz, iz - 1)
    for iz in range(nz - 2, -1, -1):  # downward sweep for points still infeasible
        retry_from(iz, iz + 1)
    A = G + problem.attachment_offset_m
    Pf = np.where(feas[..., None, None], ends, A[..., None, :] + _dummy_ends(n))
    Tf = np.where(feas[..., None], tens, 1.0)
    sres = stability_factor(G, Pf, Tf, problem.tension_limits_n, A, mu=mu_, nu=nu_, phi_ref_rad=phi_ref_rad,
                            feasible=feas)
    m = StabilityMap(origin_m=G[0, 0, 0].copy(), spacing_m=spacing, sc=sres.sc, feasible=feas & sres.feasible,
                     ends_m=ends, tensions_n=tens, reason_code=code, key=key,
                     build_seconds=time.perf_counter() - t0)
    if use_cache:
        m.save(path)
    return m


def _dummy_ends(n):
    """Placeholder geometry (never used for a value: those points are infeasible, S_c = 0)."""
    ang = 2 * np.pi * np.arange(n) / n
    return np.stack([np.cos(ang), np.sin(ang), np.ones(n)], axis=-1)


def stability_map_for_rig(rig, workspace=None, workspace_min_m=None, workspace_max_m=None,
                          spacing_m: float = DEFAULT_SPACING_M, cache_dir=None, use_cache: bool = True,
                          **anchor_options) -> StabilityMap:
    """`build_stability_map` for a RigConfig-like object; workspace as a Workspace-like object (min_m,
    max_m) or explicit min/max. anchor_options go to `statics.anchor_problem_from_rig`."""
    if workspace is not None:
        try:
            workspace_min_m, workspace_max_m = workspace.min_m, workspace.max_m
        except AttributeError as exc:
            raise ValueError(f"workspace: expected an object with min_m and max_m ({exc})") from exc
    if workspace_min_m is None or workspace_max_m is None:
        raise ValueError("workspace: give a Workspace-like object or workspace_min_m and workspace_max_m")
    prob = st.anchor_problem_from_rig(rig, **anchor_options)
    return build_stability_map(prob, workspace_min_m, workspace_max_m, spacing_m, cache_dir, use_cache)
