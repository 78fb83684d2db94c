"""The exact signed distance of spec §3.2 and the paper's Eq. 7 criterion.

Exact mode represents every primitive as (rectangle ⊕ horizontal disc) × vertical interval ⊕ ball (see
:func:`~mcss_core.geometry.shapes.shape_parameters`), which makes all point, shape–shape and (by convex
1-D search) segment distances exact.  Negative values (penetration):
  - points: exactly −(distance to the surface);
  - payload vs obstacle: exactly −(translational penetration depth);
  - segments: −(depth of the deepest point of the segment), a lower bound on the segment's
    translational penetration depth (the collision decision itself is exact).

``mode="paper"`` uses the Table 1 bounding spheres instead; Eq. 7 then decides collision from the
distance and the element sizes (:func:`eq7_collision`, :func:`eq7_penetration_depth`).
"""
from __future__ import annotations

import numpy as np

__all__ = ["MODES", "check_mode", "signed_distance_core", "eq7_collision", "eq7_penetration_depth"]

#: the distance modes of every distance function: exact solids or the paper's bounding spheres
MODES = ("exact", "paper")


def check_mode(mode: str) -> str:
    """``mode`` if it is one of :data:`MODES`, else ValueError naming ``mode``."""
    if mode not in MODES:
        raise ValueError(f"mode: expected one of {MODES}, got {mode!r}")
    return mode


def signed_distance_core(dx, dy, dz, hx, hy, r, hz, s):
    """Exact signed distance from offsets (dx, dy, dz) (point − centre) to the solid
    (R_xy(hx,hy) ⊕ D_xy(r)) × [−hz, hz] ⊕ B(s).  Negative inside (= −depth to the surface).

    Signed distances of a convex A ⊂ R² and an interval I combine exactly for the product A × I as
    ‖max((sd_A, sd_I), 0)‖ + min(max(sd_A, sd_I), 0); a Minkowski sum with a disc/ball of radius ρ
    subtracts ρ exactly (convex sets)."""
    qx = np.abs(dx) - hx
    qy = np.abs(dy) - hy
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    sa = np.sqrt(ox * ox + oy * oy) + np.minimum(np.maximum(qx, qy), 0.0) - r  # 2-D rounded rectangle
    sz = np.abs(dz) - hz                                                         # interval
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    return np.sqrt(oa * oa + oz * oz) + np.minimum(np.maximum(sa, sz), 0.0) - s   # product, then ball


def eq7_collision(distance_m, element_size_m, obstacle_size_m=0.0) -> np.ndarray:
    """Eq. 7 (spec §3.2): collision(C, G) ⇔ D_CG < D_C + D_G (sizes include s_th where applicable).

    In exact mode pass the surface distance as D_CG and D_G = 0.
    """
    return np.asarray(distance_m) < np.asarray(element_size_m) + np.asarray(obstacle_size_m)


def eq7_penetration_depth(distance_m, element_size_m, obstacle_size_m=0.0) -> np.ndarray:
    """Penetration depth δ_CG = max(0, D_C + D_G − D_CG) used in the penalties (spec §3.2)."""
    return np.maximum(0.0, np.asarray(element_size_m) + np.asarray(obstacle_size_m) - np.asarray(distance_m))
