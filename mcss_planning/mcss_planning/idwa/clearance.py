"""Clearance kernels of IDWA: the payload against obstacle arrays, exact or 'paper' (spec §3.2, Eq. 7).

Vectorisation: the window is a tensor-product grid (n_v values per axis), so every per-axis offset of a
candidate's trajectory to an obstacle depends on one axis index only. The exact signed distance of the
Minkowski-summed solid (see ``geometry.signed_distance_core``) splits into a 2-D part (x, y indices) and an
interval part (z index), so the (n_v, n_v, n_v, horizon, obstacle) array is formed by a handful of
broadcast operations (:func:`grid_clearances`; a test checks it against ``geometry.body_distances``).
:func:`point_clearances` is the same formula for single points (the window-centre path and d_min).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

from mcss_core.geometry import Cuboid, Cylinder, Shape, Sphere

__all__ = ["KernelObstacles", "body_parameters", "grid_clearances", "point_clearances"]


def body_parameters(body: Shape) -> Tuple[float, float, float, float, float]:
    """Minkowski parameters (hx, hy, r, hz, s) of a body centred at its geometric centre (the same
    decomposition as ``geometry._shape_parameters``; re-derived here because that helper is private)."""
    if isinstance(body, Sphere):
        return 0.0, 0.0, 0.0, 0.0, float(body.radius_m)
    if isinstance(body, Cylinder):
        return 0.0, 0.0, float(body.radius_m), 0.5 * float(body.height_m), 0.0
    if isinstance(body, Cuboid):
        c = np.asarray(body.size_m, dtype=float)
        return 0.5 * c[0], 0.5 * c[1], 0.0, 0.5 * c[2], 0.0
    raise ValueError(f"body: expected Sphere, Cylinder or Cuboid, got {type(body).__name__}")


@dataclass(frozen=True, eq=False)
class KernelObstacles:
    """Per-obstacle arrays of the Minkowski sum obstacle ⊕ (−payload) used by :func:`grid_clearances`."""

    hx: np.ndarray
    hy: np.ndarray
    r: np.ndarray
    hz: np.ndarray
    s: np.ndarray
    paper_radius: np.ndarray     # D_G + D_body (paper mode)

    def take(self, idx: np.ndarray) -> "KernelObstacles":
        return KernelObstacles(self.hx[idx], self.hy[idx], self.r[idx], self.hz[idx], self.s[idx],
                               self.paper_radius[idx])

    def concatenate(self, other: "KernelObstacles") -> "KernelObstacles":
        """These obstacles followed by ``other``'s."""
        cat = lambda a, b: np.concatenate([a, b])  # noqa: E731
        return KernelObstacles(cat(self.hx, other.hx), cat(self.hy, other.hy), cat(self.r, other.r),
                               cat(self.hz, other.hz), cat(self.s, other.s),
                               cat(self.paper_radius, other.paper_radius))


def grid_clearances(p: np.ndarray, axes: np.ndarray, steps_s: np.ndarray, centres: np.ndarray,
                    k: KernelObstacles, mode: str, margin: float, reduce: bool = True) -> np.ndarray:
    """Min clearance over obstacles of every grid candidate at every step: (n_v, n_v, n_v, J)
    (``reduce=False``: per obstacle, (n, n_v, n_v, n_v, J)).

    Candidate (a, b, c) at step j is at p + steps_s[j]·(axes[0,a], axes[1,b], axes[2,c]); obstacle centres
    ``centres`` (J or 1, n, 3). Exact mode evaluates the signed distance of ``geometry.signed_distance_core``
    for the Minkowski sum obstacle ⊕ (−payload), split into its 2-D (x, y) part sa and interval (z) part sz:
    sd = ‖(max(sa,0), max(sz,0))‖ + max(min(sa,0), min(sz,0)) − s; paper mode the centre distance minus
    both bounding radii. Both minus the safety margin. The obstacle axis is the leading one so that the
    final reduction runs over contiguous blocks; the constants are folded into the small per-axis arrays.
    """
    # per-axis offsets (n, n_v, J): obstacle o, axis value a, step j
    cen = np.moveaxis(centres, 1, 0)                                    # (n, J|1, 3)
    off = [(p[i] - cen[:, None, :, i]) + axes[i][None, :, None] * steps_s[None, None, :] for i in range(3)]
    if mode == "paper":
        d = (off[0] * off[0])[:, :, None, None, :] + (off[1] * off[1])[:, None, :, None, :]
        d = d + (off[2] * off[2])[:, None, None, :, :]
        np.sqrt(d, out=d)
        d -= (k.paper_radius + margin)[:, None, None, None, None]
        return d.min(axis=0) if reduce else d
    col = (slice(None), None, None)
    qx = np.abs(off[0]) - k.hx[col]
    qy = np.abs(off[1]) - k.hy[col]
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    sa = (np.sqrt((ox * ox)[:, :, None, :] + (oy * oy)[:, None, :, :])
          + np.minimum(np.maximum(qx[:, :, None, :], qy[:, None, :, :]), 0.0) - k.r[:, None, None, None])
    sz = np.abs(off[2]) - k.hz[col]                                      # (n, n_v, J)
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    d = (oa * oa)[:, :, :, None, :] + (oz * oz)[:, None, None, :, :]   # (n, n_v, n_v, n_v, J)
    np.sqrt(d, out=d)                                                    # exterior distance (0 inside)
    # Inside term max(min(sa,0), min(sz,0)) is non-zero only where sa < 0 and sz < 0 at the same step:
    # evaluate it only for the obstacles where that can happen (rare: an Eq. 7 violation by far).
    inside = np.any(sa < 0.0, axis=(1, 2)) & np.any(sz < 0.0, axis=1)   # (n, J)
    rows = np.nonzero(inside.any(axis=1))[0]
    if rows.size:
        ia = np.minimum(sa[rows], 0.0)
        iz = np.minimum(sz[rows], 0.0)
        d[rows] += np.maximum(ia[:, :, :, None, :], iz[:, None, None, :, :])
    d -= (k.s + margin)[:, None, None, None, None]
    return d.min(axis=0) if reduce else d


def point_clearances(points: np.ndarray, centres: np.ndarray, k: KernelObstacles, mode: str,
                     margin: float) -> np.ndarray:
    """Clearance of payload centres ``points`` (K, 3) to obstacles at ``centres`` (K|1, n, 3) -> (K, n);
    the same formula as :func:`grid_clearances` (= ``body_distances`` − s_th, without building ObstacleSets)."""
    d = points[:, None, :] - centres
    if mode == "paper":
        return np.sqrt(np.einsum("kni,kni->kn", d, d)) - k.paper_radius - margin
    qx = np.abs(d[..., 0]) - k.hx
    qy = np.abs(d[..., 1]) - k.hy
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    sa = np.sqrt(ox * ox + oy * oy) + np.minimum(np.maximum(qx, qy), 0.0) - k.r
    sz = np.abs(d[..., 2]) - k.hz
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    return np.sqrt(oa * oa + oz * oz) + np.minimum(np.maximum(sa, sz), 0.0) - k.s - margin
