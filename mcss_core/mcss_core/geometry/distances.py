"""Batched distances of points and bodies to an :class:`ObstacleSet` (spec §3.2), and the penetration sums
of the planners' collision penalties (spec §4.2 P_col, P_dyn).

All computed per coordinate component: reductions over a length-3 axis are slow. ``mode="exact"`` or
``"paper"`` (Eq. 7 bounding spheres), vectorised over a batch; a batched obstacle set lines its batch axes
up with the leading axes of the query points.
"""
from __future__ import annotations

import numpy as np

from .. import validation
from .obstacle_set import ObstacleSet
from .shapes import Shape, bounding_radius, shape_parameters
from .signed_distance import check_mode, signed_distance_core

__all__ = ["as_points", "align_points", "point_distances", "body_distances", "shape_distance",
           "body_penetration_sums", "BodyPenetration", "moving_body_penetration_sums"]


def as_points(points, field: str) -> np.ndarray:
    """``points`` as a finite float array of shape (..., 3)."""
    p = validation.array(points, field)
    if p.ndim < 1 or p.shape[-1] != 3:
        raise ValueError(f"{field}: expected an array of shape (..., 3), got {p.shape}")
    return p


def align_points(points: np.ndarray, obs: ObstacleSet, field: str):
    """Split points (*P, 3) and centres (*C, n, 3) into components shaped (*batch, 1) and
    (*batch', n), the batch axes of the centres lined up with the leading axes of the points."""
    if not isinstance(obs, ObstacleSet):
        raise ValueError(f"obstacles: expected an ObstacleSet, got {type(obs).__name__}")
    pb = points.shape[:-1]
    cb = obs.batch_shape
    nb = max(len(pb), len(cb))
    p = points.reshape((1,) * (nb - len(pb)) + pb + (1, 3))
    c = obs.centers_m.reshape(cb + (1,) * (nb - len(cb)) + (obs.n_obstacles, 3))
    try:
        out = np.broadcast_shapes(p.shape[:-1], c.shape[:-1])
    except ValueError:
        raise ValueError(
            f"{field}: batch shape {pb} does not broadcast with the obstacle batch shape {cb} "
            "(obstacle batch axes align with the leading point axes)") from None
    return (p[..., 0], p[..., 1], p[..., 2]), (c[..., 0], c[..., 1], c[..., 2]), out



def point_distances(points, obstacles: ObstacleSet, mode: str = "exact", cuboid_divisor: float = 2.0) -> np.ndarray:
    """Distance from points (..., 3) to every obstacle -> (..., n_obs) (spec §3.2).

    * ``mode="exact"``: exact signed distance to the solid surface (sphere; vertical solid cylinder with
      dr = max(0, ρ − r_2), dz = max(0, |z − z_c| − h_2/2); axis-aligned box).  Negative inside, equal
      to −(penetration depth of the point) = −(distance to the surface).  D_G = 0.
    * ``mode="paper"``: ‖p − geometric centre‖ − D_G with D_G from Table 1 (``cuboid_divisor`` as in
      :func:`bounding_radius`).

    The caller subtracts the element size D_C (robot-end radius + s_th) to apply Eq. 7.
    """
    check_mode(mode)
    p = as_points(points, "points")
    (px, py, pz), (cx, cy, cz), _ = align_points(p, obstacles, "points")
    dx, dy, dz = px - cx, py - cy, pz - cz
    o = obstacles
    if mode == "paper":
        return np.sqrt(dx * dx + dy * dy + dz * dz) - o.bounding_radii(cuboid_divisor)
    return signed_distance_core(dx, dy, dz, o.half_xy_m[:, 0], o.half_xy_m[:, 1], o.radius_xy_m,
                                o.half_z_m, o.rounding_m)


def body_distances(centers, body: Shape, obstacles: ObstacleSet, mode: str = "exact",
                   cuboid_divisor: float = 2.0) -> np.ndarray:
    """Surface-to-surface distance between a body and every obstacle -> (..., n_obs) (spec §3.2).

    ``body`` supplies the kind and size only (a Sphere, vertical Cylinder or axis-aligned Cuboid); its
    geometric centre is placed at each of ``centers`` (..., 3).  Used for the payload (vertical
    cylinder or sphere, assumed upright).

    * ``mode="exact"``: both solids are Minkowski sums of an axis-aligned rectangle, a horizontal disc,
      a vertical interval and a ball, so the Minkowski difference K_obs ⊕ (−K_body) is again of that
      form (radii, half extents and half heights add).  The signed distance of the body centre to it is
      the exact separation distance when positive and exactly −(translational penetration depth) when
      negative.  In particular a vertical cylinder against an axis-aligned box or a vertical cylinder
      gives sqrt(d_xy² + d_z²) with d_xy the 2-D distance and d_z the interval gap.
    * ``mode="paper"``: ‖c − geometric centre‖ − D_G − D_body, both bounding sizes from Table 1
      (the caller adds s_th, so D_CG − D_C − D_G = result − s_th).
    """
    check_mode(mode)
    _, _, _, (bhx, bhy, br, bhz, bs) = shape_parameters(body, "body")
    p = as_points(centers, "centers")
    (px, py, pz), (cx, cy, cz), _ = align_points(p, obstacles, "centers")
    dx, dy, dz = px - cx, py - cy, pz - cz
    o = obstacles
    if mode == "paper":
        return (np.sqrt(dx * dx + dy * dy + dz * dz) - o.bounding_radii(cuboid_divisor)
                - bounding_radius(body, cuboid_divisor))
    return signed_distance_core(dx, dy, dz, o.half_xy_m[:, 0] + bhx, o.half_xy_m[:, 1] + bhy,
                                o.radius_xy_m + br, o.half_z_m + bhz, o.rounding_m + bs)


def shape_distance(shape_a: Shape, shape_b: Shape, mode: str = "exact", cuboid_divisor: float = 2.0) -> float:
    """Distance between two placed primitives (exact: signed, see :func:`body_distances`)."""
    _, centre_a, _, _ = shape_parameters(shape_a, "shape_a")
    return float(body_distances(centre_a, shape_a, ObstacleSet.from_shapes([shape_b]), mode,
                                cuboid_divisor)[0])


def body_penetration_sums(centers, body: Shape, obstacles: ObstacleSet, margin_m: float = 0.0,
                          mode: str = "exact", cuboid_divisor: float = 2.0) -> np.ndarray:
    """Σ over obstacles of max(0, margin − distance(body at c, obstacle)) for centres (K, 3) -> (K,).

    The hot path of a planner's collision penalty (spec §4.2 P_col = Σ_i Σ_ℓ δ(H_i, Θ_ℓ)·Δs_i with
    δ the Eq. 7 penetration, s_th = ``margin_m``). Equal to
    ``np.maximum(0, margin − body_distances(...)).sum(-1)`` (a test checks it), but a broad phase on
    bounding spheres skips every pair that cannot be closer than the margin, so only the few near pairs
    get the exact distance. Unbatched obstacle sets only. ``margin_m`` is a scalar or one margin per
    centre (K,) (e.g. s_th plus half the sample spacing, for a conservative continuous check).
    """
    check_mode(mode)
    if obstacles.is_batched:
        raise ValueError("obstacles: body_penetration_sums takes an unbatched ObstacleSet")
    p = as_points(centers, "centers").reshape(-1, 3)
    out = np.zeros(p.shape[0])
    if obstacles.n_obstacles == 0 or p.shape[0] == 0:
        return out
    margin = np.asarray(margin_m, dtype=float)
    if margin.ndim not in (0, 1) or (margin.ndim == 1 and margin.shape[0] != p.shape[0]):
        raise ValueError(f"margin_m: expected a scalar or shape ({p.shape[0]},), got {margin.shape}")
    _, _, _, (bhx, bhy, br, bhz, bs) = shape_parameters(body, "body")
    body_r = bounding_radius(body, cuboid_divisor)
    c = obstacles.centers_m
    reach = obstacles.bounding_radii(cuboid_divisor if mode == "paper" else 2.0) + body_r + float(margin.max())
    # squared centre distances by one matrix product: |p|² − 2 p·c + |c|²
    d2 = (p * p).sum(axis=1)[:, None] - 2.0 * (p @ c.T) + (c * c).sum(axis=1)[None, :]
    ip, io = np.nonzero(d2 < (reach * reach)[None, :])
    if ip.size == 0:
        return out
    dx, dy, dz = (p[ip] - c[io]).T
    o = obstacles
    if mode == "paper":
        dist = np.sqrt(dx * dx + dy * dy + dz * dz) - o.bounding_radii(cuboid_divisor)[io] - body_r
    else:
        dist = signed_distance_core(dx, dy, dz, o.half_xy_m[io, 0] + bhx, o.half_xy_m[io, 1] + bhy,
                                    o.radius_xy_m[io] + br, o.half_z_m[io] + bhz, o.rounding_m[io] + bs)
    pen = np.maximum(0.0, (margin[ip] if margin.ndim else margin) - dist)
    return np.bincount(ip, weights=pen, minlength=p.shape[0])


class BodyPenetration:
    """body_penetration_sums with its per-obstacle constants precomputed once, for callers that test
    one centre at a time (sampling planners' state validity). ``self(x, y, z)`` returns the same number
    as ``body_penetration_sums([[x, y, z]], ...)[0]`` without the per-call validation."""

    def __init__(self, body: Shape, obstacles: ObstacleSet, margin_m: float = 0.0, mode: str = "exact",
                 cuboid_divisor: float = 2.0):
        check_mode(mode)
        if obstacles.is_batched:
            raise ValueError("obstacles: BodyPenetration takes an unbatched ObstacleSet")
        _, _, _, (bhx, bhy, br, bhz, bs) = shape_parameters(body, "body")
        o = obstacles
        self._mode = mode
        self._margin = float(margin_m)
        self._c = np.array(o.centers_m)
        body_r = bounding_radius(body, cuboid_divisor)
        self._paper_r = o.bounding_radii(cuboid_divisor) + body_r
        reach = o.bounding_radii(cuboid_divisor if mode == "paper" else 2.0) + body_r + self._margin
        self._reach2 = reach * reach
        self._grown = (o.half_xy_m[:, 0] + bhx, o.half_xy_m[:, 1] + bhy, o.radius_xy_m + br,
                       o.half_z_m + bhz, o.rounding_m + bs)

    def __call__(self, x: float, y: float, z: float) -> float:
        if self._c.shape[0] == 0:
            return 0.0
        d = np.array((x, y, z)) - self._c
        d2 = (d * d).sum(axis=1)
        near = d2 < self._reach2
        if not near.any():
            return 0.0
        if self._mode == "paper":
            dist = np.sqrt(d2[near]) - self._paper_r[near]
        else:
            g = [a[near] for a in self._grown]
            dn = d[near]
            dist = signed_distance_core(dn[:, 0], dn[:, 1], dn[:, 2], *g)
        return float(np.maximum(0.0, self._margin - dist).sum())


def moving_body_penetration_sums(centers, body: Shape, template: ObstacleSet, reference_points_m,
                                 margin_m: float = 0.0, mode: str = "exact",
                                 cuboid_divisor: float = 2.0) -> np.ndarray:
    """body_penetration_sums against obstacles that move: sample k has the obstacles of ``template``
    with their reference points at ``reference_points_m[k]`` (K, n, 3); centres (K, 3) -> (K,).

    The same numbers as building ``template.at_positions(reference_points_m)`` and summing
    max(0, margin − body_distances) (a test checks it), without constructing a batched set per call —
    the hot path of P_dyn when a planner scores thousands of space–time samples per iteration.
    """
    check_mode(mode)
    p = as_points(centers, "centers").reshape(-1, 3)
    refs = np.asarray(reference_points_m, dtype=float)
    n = template.n_obstacles
    if refs.shape != (p.shape[0], n, 3):
        raise ValueError(f"reference_points_m: expected shape ({p.shape[0]}, {n}, 3), got {refs.shape}")
    if n == 0 or p.shape[0] == 0:
        return np.zeros(p.shape[0])
    _, _, _, (bhx, bhy, br, bhz, bs) = shape_parameters(body, "body")
    d = p[:, None, :] - (refs + template.reference_offsets_m)  # (K, n, 3)
    o = template
    if mode == "paper":
        dist = (np.sqrt((d * d).sum(axis=2)) - o.bounding_radii(cuboid_divisor)
                - bounding_radius(body, cuboid_divisor))
    else:
        dist = signed_distance_core(d[..., 0], d[..., 1], d[..., 2], o.half_xy_m[:, 0] + bhx,
                                    o.half_xy_m[:, 1] + bhy, o.radius_xy_m + br, o.half_z_m + bhz,
                                    o.rounding_m + bs)
    return np.maximum(0.0, margin_m - dist).sum(axis=1)
