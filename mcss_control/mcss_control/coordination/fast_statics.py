"""n = 3 fast paths of the §8.4 cost function: the lumped cable tensions by cofactors (= the solve of
``statics.tensions`` for n = 3) and the stability factor S_c of Eq. 13 (= ``stability.stability_factor``
with the default weights), both batched over candidates and samples. Tests check both against the
reference functions. Pure."""
from __future__ import annotations

import numpy as np

from mcss_core import stability as sb

__all__ = ["tensions3", "stability3"]

_TENSION_TOL_N = 1e-6  # the tolerance of stability.stability_factor on the tension bounds


def tensions3(ux, uy, uz, fx, fy, fz):
    """n = 3 lumped tensions by cofactors (the solve of ``statics.tensions`` for n = 3), batched, with the
    unit cable directions as components (..., 3 robots) and loads broadcastable to (...).

    Returns T (..., 3), the cofactors (u2×u3, u3×u1, u1×u2) as component triples and det U (...)."""
    x1, x2, x3 = ux[..., 0], ux[..., 1], ux[..., 2]
    y1, y2, y3 = uy[..., 0], uy[..., 1], uy[..., 2]
    z1, z2, z3 = uz[..., 0], uz[..., 1], uz[..., 2]
    c23 = (y2 * z3 - z2 * y3, z2 * x3 - x2 * z3, x2 * y3 - y2 * x3)
    c31 = (y3 * z1 - z3 * y1, z3 * x1 - x3 * z1, x3 * y1 - y3 * x1)
    c12 = (y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2)
    det = x1 * c23[0] + y1 * c23[1] + z1 * c23[2]
    inv = 1.0 / np.where(np.abs(det) < 1e-300, 1.0, det)
    T = np.empty(ux.shape)
    cof = (c23, c31, c12)
    for k, c in enumerate(cof):
        T[..., k] = (c[0] * fx + c[1] * fy + c[2] * fz) * inv
    return T, cof, det


def stability3(hx, hy, px, py, cof, det, T, tension_limits, phi_ref=sb.DEFAULT_PHI_REF_RAD):
    """S_c (Eq. 13, spec §5.5) for n = 3 with the default weights μ = ν = (0.5, 0.5), batched; the same
    value as ``stability.stability_factor(H, P, T, limits, attachment)``. Inputs: payload xy (...), end
    xy (..., 3 robots), the cofactors and det of the unit cable directions from `tensions3`, T (..., 3).

    λ_p: the anchor hull is the triangle; where the payload projection is inside (the only case with
    S_c ≠ 0) its signed hull distance is the smallest inward edge distance, and the centroid's is
    2·Area/(3·longest edge). λ_q: the face (i, j) of the cable cone has the inward unit normal
    sign(det U)·(u_i × u_j)/‖u_i × u_j‖ (the cofactors), and arcsin is increasing, so
    φ_m = asin(min over faces of the normals' z) (a face with |det|/‖u_i × u_j‖ ≤ 1e-12 counts
    −|n_z|)."""
    tmin, tmax = tension_limits
    x0, x1, x2 = px[..., 0], px[..., 1], px[..., 2]
    y0, y1, y2 = py[..., 0], py[..., 1], py[..., 2]
    edges = ((x0, y0, x1 - x0, y1 - y0), (x1, y1, x2 - x1, y2 - y1), (x2, y2, x0 - x2, y0 - y2))
    orient = edges[0][2] * edges[1][3] - edges[0][3] * edges[1][2]  # 2·signed area
    sgn = np.where(orient >= 0.0, 1.0, -1.0)
    d_h = emax = None
    for ax, ay, ex, ey in edges:
        elen = np.sqrt(ex * ex + ey * ey)
        lh = (ex * (hy - ay) - ey * (hx - ax)) * sgn / np.maximum(elen, 1e-300)
        d_h = lh if d_h is None else np.minimum(d_h, lh)
        emax = elen if emax is None else np.maximum(emax, elen)
    area2 = np.abs(orient)
    d_g = area2 / (3.0 * np.maximum(emax, 1e-300))
    ok = (area2 > 1e-12) & (d_g > 1e-12)
    lam_p = np.clip(d_h / np.where(ok, d_g, 1.0), 0.0, 1.0)
    if not ok.all():
        lam_p = np.where(ok, lam_p, 0.0)
    inside = (area2 > 1e-12) & (d_h > 0.0)
    sdet = np.where(det >= 0.0, 1.0, -1.0)
    adet = np.abs(det)
    vmin = None
    for cx, cy, cz in cof:
        norm = np.sqrt(cx * cx + cy * cy + cz * cz)
        inv = 1.0 / np.maximum(norm, 1e-300)
        v = sdet * cz * inv
        degenerate = adet * inv <= 1e-12
        if degenerate.any():
            v = np.where(degenerate, -np.abs(cz * inv), v)
        tiny = norm <= 1e-12
        if tiny.any():
            v = np.where(tiny, np.inf, v)
        vmin = v if vmin is None else np.minimum(vmin, v)
    lam_q = np.clip(np.arcsin(np.clip(vmin, -1.0, 1.0)) / phi_ref, 0.0, 1.0)
    if np.isinf(vmin).any():
        lam_q = np.where(np.isfinite(vmin), lam_q, 0.0)
    t0, t1, t2 = T[..., 0], T[..., 1], T[..., 2]
    tmn = np.minimum(np.minimum(t0, t1), t2)
    tmx = np.maximum(np.maximum(t0, t1), t2)
    tau_p = np.clip(np.minimum(tmn - tmin, tmax - tmx) / (0.5 * (tmax - tmin)), 0.0, 1.0)
    tau_q = np.where(tmn > 0.0, tmn / np.where(tmx > 0, tmx, 1.0), 0.0)
    sc = (0.5 * lam_p + 0.5 * lam_q) * (0.5 * tau_p + 0.5 * tau_q)
    feas = inside & (tmn >= tmin - _TENSION_TOL_N) & (tmx <= tmax + _TENSION_TOL_N)
    return np.where(feas, sc, 0.0)

