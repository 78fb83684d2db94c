"""Obstacle primitives, bounding sizes and distances (spec §3.1–§3.2).

Pure numpy; no ROS imports. Shapes are frozen dataclasses with units in their field names.

* Table 1 bounding sizes: :func:`bounding_radius` (cuboid /2 by default, printed /4 as an option).
* :class:`ObstacleSet`: struct of arrays, optionally batched over samples (moving obstacles).
* Distances, ``mode="exact"`` or ``"paper"`` (Eq. 7 bounding spheres), vectorised over a batch:
  :func:`point_distances` (robot ends), :func:`segment_distances` / :func:`min_segment_distances`
  (cables), :func:`body_distances` (payload), :func:`eq7_collision` / :func:`eq7_penetration_depth`.

Exact mode represents every primitive as (rectangle ⊕ horizontal disc) × vertical interval ⊕ ball,
which makes all point, shape–shape and (by convex 1-D search) segment distances exact.  Negative
values (penetration):
  - points: exactly −(distance to the surface);
  - payload vs obstacle: exactly −(translational penetration depth);
  - segments: −(depth of the deepest point of the segment), a lower bound on the segment's
    translational penetration depth (the collision decision itself is exact).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple, Union

import numpy as np

from .validation import positive as _positive

Vec3 = Tuple[float, float, float]


def _vec3(value, field: str) -> Vec3:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{field}: expected 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class Sphere:
    """Sphere obstacle (Table 1): centre Q_1 and radius r_1."""

    center_m: Vec3
    radius_m: float

    @property
    def reference_point_m(self) -> np.ndarray:
        """The point that a moving obstacle's `from`/`to` refer to: the centre."""
        return np.asarray(self.center_m, dtype=float)

    @property
    def geometric_center_m(self) -> np.ndarray:
        return np.asarray(self.center_m, dtype=float)

    def moved_to(self, reference_point_m) -> "Sphere":
        return Sphere(_vec3(reference_point_m, "center_m"), self.radius_m)


@dataclass(frozen=True)
class Cylinder:
    """Vertical cylinder obstacle (Table 1): bottom centre Q_2, radius r_2, height h_2."""

    base_center_m: Vec3
    radius_m: float
    height_m: float

    @property
    def reference_point_m(self) -> np.ndarray:
        """The point that a moving obstacle's `from`/`to` refer to: the bottom centre."""
        return np.asarray(self.base_center_m, dtype=float)

    @property
    def geometric_center_m(self) -> np.ndarray:
        c = np.asarray(self.base_center_m, dtype=float).copy()
        c[2] += 0.5 * self.height_m
        return c

    def moved_to(self, reference_point_m) -> "Cylinder":
        return Cylinder(_vec3(reference_point_m, "base_center_m"), self.radius_m, self.height_m)


@dataclass(frozen=True)
class Cuboid:
    """Axis-aligned cuboid obstacle (Table 1): geometric centre Q_3, edges (c_1, c_2, c_3)."""

    center_m: Vec3
    size_m: Vec3

    @property
    def reference_point_m(self) -> np.ndarray:
        """The point that a moving obstacle's `from`/`to` refer to: the centre."""
        return np.asarray(self.center_m, dtype=float)

    @property
    def geometric_center_m(self) -> np.ndarray:
        return np.asarray(self.center_m, dtype=float)

    def moved_to(self, reference_point_m) -> "Cuboid":
        return Cuboid(_vec3(reference_point_m, "center_m"), self.size_m)


Shape = Union[Sphere, Cylinder, Cuboid]


# ---------------------------------------------------------------------------------------------------
# Table 1 bounding sizes
# ---------------------------------------------------------------------------------------------------

KIND_SPHERE = 0
KIND_CYLINDER = 1
KIND_CUBOID = 2
KIND_NAMES = {KIND_SPHERE: "sphere", KIND_CYLINDER: "cylinder", KIND_CUBOID: "cuboid"}

_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0  # golden-section ratio 0.618...




def inflated(shape: Shape, delta_m: float) -> Shape:
    """``shape`` grown by ``delta_m`` >= 0 on every side: a sphere's or cylinder's radius + δ (the cylinder
    also δ below its base and above its top), a cuboid's size + 2δ. Exact for the sphere (every distance
    drops by δ); for the cylinder and cuboid it contains the Minkowski sum with a δ-ball, so distances
    drop by at least δ (conservative)."""
    d = float(delta_m)
    if not math.isfinite(d) or d < 0.0:
        raise ValueError(f"delta_m: expected a finite number >= 0, got {delta_m!r}")
    if isinstance(shape, Sphere):
        return Sphere(tuple(shape.center_m), shape.radius_m + d)
    if isinstance(shape, Cylinder):
        b = np.asarray(shape.base_center_m, dtype=float) - (0.0, 0.0, d)
        return Cylinder(tuple(b.tolist()), shape.radius_m + d, shape.height_m + 2.0 * d)
    if isinstance(shape, Cuboid):
        return Cuboid(tuple(shape.center_m), tuple((np.asarray(shape.size_m, dtype=float) + 2.0 * d).tolist()))
    raise ValueError(f"shape: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")


def cross3(a, b) -> np.ndarray:
    """a × b over the last axis (length 3), broadcast like ``np.cross`` but without its axis shuffling:
    on the few-vector arrays of the per-step code (the fake rig's statics at 100 Hz) np.cross cost
    about 0.18 ms a call, this a tenth of it."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _check_divisor(cuboid_divisor) -> float:
    return _positive(cuboid_divisor, "cuboid_divisor")


def bounding_radius(shape: Shape, cuboid_divisor: float = 2.0) -> float:
    """Bounding size D_G of a primitive (spec §3.1, Table 1): circumscribed-sphere radius.

    sphere r_1; cylinder sqrt(h_2^2/4 + r_2^2) (about the geometric centre); cuboid
    sqrt(c_1^2 + c_2^2 + c_3^2)/cuboid_divisor.

    [DESIGN CHOICE §3.1] ``cuboid_divisor=2.0`` (half space diagonal, geometrically correct) is the
    default; ``cuboid_divisor=4.0`` reproduces the paper's printed /4 (which under-bounds the box).
    """
    divisor = _check_divisor(cuboid_divisor)
    if isinstance(shape, Sphere):
        return _positive(shape.radius_m, "Sphere.radius_m")
    if isinstance(shape, Cylinder):
        r = _positive(shape.radius_m, "Cylinder.radius_m")
        h = _positive(shape.height_m, "Cylinder.height_m")
        return float(np.sqrt(0.25 * h * h + r * r))
    if isinstance(shape, Cuboid):
        c = np.asarray(shape.size_m, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any(c <= 0.0):
            raise ValueError(f"Cuboid.size_m: expected 3 positive finite edges, got {shape.size_m!r}")
        return float(np.sqrt(np.sum(c * c)) / divisor)
    raise ValueError(f"shape: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")


def _shape_parameters(shape: Shape, field: str = "shape"):
    """Decompose a primitive into the Minkowski-sum form used by every exact distance here.

    Every supported solid is  K = (R_xy(hx, hy) ⊕ D_xy(r)) × [−hz, hz] ⊕ B(s)  about its geometric
    centre: an axis-aligned rectangle R_xy rounded by a horizontal disc D_xy, extruded over a vertical
    interval, then rounded by a ball B.  Sphere: (0, 0, 0, 0, r); vertical cylinder: (0, 0, r, h/2, 0);
    axis-aligned cuboid: (c1/2, c2/2, 0, c3/2, 0).  The class is closed under Minkowski sums, which
    makes shape–shape distances between these primitives exact (see :func:`body_distances`).

    Returns (kind, geometric_centre (3,), reference_offset (3,), (hx, hy, r, hz, s)).
    """
    if isinstance(shape, Sphere):
        r = _positive(shape.radius_m, f"{field}.radius_m")
        centre = np.asarray(_vec3(shape.center_m, f"{field}.center_m"))
        return KIND_SPHERE, centre, np.zeros(3), (0.0, 0.0, 0.0, 0.0, r)
    if isinstance(shape, Cylinder):
        r = _positive(shape.radius_m, f"{field}.radius_m")
        h = _positive(shape.height_m, f"{field}.height_m")
        base = np.asarray(_vec3(shape.base_center_m, f"{field}.base_center_m"))
        offset = np.array([0.0, 0.0, 0.5 * h])
        return KIND_CYLINDER, base + offset, offset, (0.0, 0.0, r, 0.5 * h, 0.0)
    if isinstance(shape, Cuboid):
        c = np.asarray(shape.size_m, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any(c <= 0.0):
            raise ValueError(f"{field}.size_m: expected 3 positive finite edges, got {shape.size_m!r}")
        centre = np.asarray(_vec3(shape.center_m, f"{field}.center_m"))
        return KIND_CUBOID, centre, np.zeros(3), (0.5 * c[0], 0.5 * c[1], 0.0, 0.5 * c[2], 0.0)
    raise ValueError(f"{field}: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, copy=True)
    arr.setflags(write=False)
    return arr


# ---------------------------------------------------------------------------------------------------
# ObstacleSet: struct of arrays
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class ObstacleSet:
    """A set of n obstacles as read-only arrays (spec §3.1), optionally batched over samples.

    Fields (n = number of obstacles, ``*B`` = optional leading batch shape, e.g. (T,) for moving
    obstacles sampled at T times):

    * ``kinds`` (n,) int: KIND_SPHERE / KIND_CYLINDER / KIND_CUBOID.
    * ``centers_m`` (*B, n, 3): geometric centres (the Table 1 reference centre for distances; for a
      cylinder the bottom centre + [0, 0, h/2]).
    * ``reference_offsets_m`` (n, 3): geometric centre − reference point (the point a moving
      obstacle's from/to refer to; non-zero only for cylinders).
    * ``half_xy_m`` (n, 2), ``radius_xy_m`` (n,), ``half_z_m`` (n,), ``rounding_m`` (n,): the
      Minkowski-sum parameters of :func:`_shape_parameters`.
    * ``bounding_radii_m`` (n,): Table 1 D_G with the geometric /2 for cuboids.

    Distances against a batched set broadcast over the *leading* axes of the query points: points
    (N, k, 3) against centres (N, n, 3) give (N, k, n).
    """

    kinds: np.ndarray
    centers_m: np.ndarray
    reference_offsets_m: np.ndarray
    half_xy_m: np.ndarray
    radius_xy_m: np.ndarray
    half_z_m: np.ndarray
    rounding_m: np.ndarray
    bounding_radii_m: np.ndarray

    def __post_init__(self):
        kinds = np.asarray(self.kinds)
        if kinds.ndim != 1 or not np.issubdtype(kinds.dtype, np.integer):
            raise ValueError(f"ObstacleSet.kinds: expected a 1-D integer array, got {kinds.dtype} {kinds.shape}")
        if np.any((kinds < KIND_SPHERE) | (kinds > KIND_CUBOID)):
            raise ValueError("ObstacleSet.kinds: values must be KIND_SPHERE, KIND_CYLINDER or KIND_CUBOID")
        n = kinds.size
        expected = {
            "reference_offsets_m": (n, 3), "half_xy_m": (n, 2), "radius_xy_m": (n,),
            "half_z_m": (n,), "rounding_m": (n,), "bounding_radii_m": (n,),
        }
        for name, shape in expected.items():
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise ValueError(f"ObstacleSet.{name}: expected finite array of shape {shape}, got {arr.shape}")
            if name != "reference_offsets_m" and np.any(arr < 0.0):
                raise ValueError(f"ObstacleSet.{name}: sizes must be non-negative")
            object.__setattr__(self, name, _readonly(arr))
        centers = np.asarray(self.centers_m, dtype=float)
        if centers.ndim < 2 or centers.shape[-2:] != (n, 3) or not np.all(np.isfinite(centers)):
            raise ValueError(f"ObstacleSet.centers_m: expected finite array of shape (..., {n}, 3), got {centers.shape}")
        object.__setattr__(self, "centers_m", _readonly(centers))
        object.__setattr__(self, "kinds", _readonly(kinds.astype(np.int8)))

    # -- construction --------------------------------------------------------------------------------
    @classmethod
    def from_shapes(cls, shapes) -> "ObstacleSet":
        """Build an (unbatched) set from a sequence of Sphere / Cylinder / Cuboid."""
        shapes = tuple(shapes)
        if not shapes:
            return cls.empty()
        kinds, centres, offsets, params = [], [], [], []
        for i, shape in enumerate(shapes):
            kind, centre, offset, p = _shape_parameters(shape, f"shapes[{i}]")
            kinds.append(kind)
            centres.append(centre)
            offsets.append(offset)
            params.append(p)
        params = np.asarray(params, dtype=float)
        bounds = np.array([bounding_radius(s, 2.0) for s in shapes])
        return cls(
            kinds=np.asarray(kinds, dtype=np.int8), centers_m=np.asarray(centres),
            reference_offsets_m=np.asarray(offsets), half_xy_m=params[:, 0:2],
            radius_xy_m=params[:, 2], half_z_m=params[:, 3], rounding_m=params[:, 4],
            bounding_radii_m=bounds,
        )

    @classmethod
    def empty(cls) -> "ObstacleSet":
        return cls(
            kinds=np.zeros(0, dtype=np.int8), centers_m=np.zeros((0, 3)),
            reference_offsets_m=np.zeros((0, 3)), half_xy_m=np.zeros((0, 2)),
            radius_xy_m=np.zeros(0), half_z_m=np.zeros(0), rounding_m=np.zeros(0),
            bounding_radii_m=np.zeros(0),
        )

    @classmethod
    def from_dynamic(cls, dynamic_obstacles, times_s) -> "ObstacleSet":
        """Batched set of moving obstacles at times (T,) (spec §3.4): centres (T, n_d, 3).

        ``dynamic_obstacles`` is a sequence of objects with ``.shape`` (a Shape placed at its start)
        and ``.position_at(t)`` returning reference points (T, 3) for t of shape (T,).
        """
        times = np.asarray(times_s, dtype=float)
        if times.ndim != 1 or not np.all(np.isfinite(times)):
            raise ValueError(f"times_s: expected a finite 1-D array, got shape {times.shape}")
        dyn = tuple(dynamic_obstacles)
        base = cls.from_shapes([o.shape for o in dyn])
        if not dyn:
            return base.at_positions(np.zeros((times.size, 0, 3)))
        refs = []
        for i, o in enumerate(dyn):
            p = np.asarray(o.position_at(times), dtype=float)
            if p.shape == (3,) and times.size == 1:
                p = p.reshape(1, 3)
            if p.shape != (times.size, 3):
                raise ValueError(f"dynamic_obstacles[{i}].position_at: expected shape ({times.size}, 3), got {p.shape}")
            refs.append(p)
        return base.at_positions(np.stack(refs, axis=1))

    def at_positions(self, reference_points_m) -> "ObstacleSet":
        """The same obstacles with their reference points moved to ``reference_points_m`` (*B, n, 3).

        Returns a batched set (batch shape *B); e.g. (T, n, 3) for n moving obstacles at T times.
        """
        refs = np.asarray(reference_points_m, dtype=float)
        n = self.n_obstacles
        if refs.ndim < 2 or refs.shape[-2:] != (n, 3) or not np.all(np.isfinite(refs)):
            raise ValueError(f"reference_points_m: expected finite array of shape (..., {n}, 3), got {refs.shape}")
        return self._with_centers(refs + self.reference_offsets_m)

    def translated(self, offset_m) -> "ObstacleSet":
        """All centres shifted by ``offset_m`` (3,) or a broadcastable (..., 1, 3) array."""
        off = np.asarray(offset_m, dtype=float)
        return self._with_centers(self.centers_m + off)

    def _with_centers(self, centers) -> "ObstacleSet":
        return ObstacleSet(
            kinds=self.kinds, centers_m=centers, reference_offsets_m=self.reference_offsets_m,
            half_xy_m=self.half_xy_m, radius_xy_m=self.radius_xy_m, half_z_m=self.half_z_m,
            rounding_m=self.rounding_m, bounding_radii_m=self.bounding_radii_m,
        )

    @staticmethod
    def concatenate(sets) -> "ObstacleSet":
        """Join sets along the obstacle axis; batch shapes broadcast (static (n_s,3) with (T, n_d, 3))."""
        sets = tuple(sets)
        if not sets:
            return ObstacleSet.empty()
        batch = np.broadcast_shapes(*[s.batch_shape for s in sets])
        centers = np.concatenate(
            [np.broadcast_to(s.centers_m, batch + (s.n_obstacles, 3)) for s in sets], axis=-2)
        cat = lambda name: np.concatenate([getattr(s, name) for s in sets], axis=0)  # noqa: E731
        return ObstacleSet(
            kinds=cat("kinds"), centers_m=centers, reference_offsets_m=cat("reference_offsets_m"),
            half_xy_m=cat("half_xy_m"), radius_xy_m=cat("radius_xy_m"), half_z_m=cat("half_z_m"),
            rounding_m=cat("rounding_m"), bounding_radii_m=cat("bounding_radii_m"),
        )

    # -- properties ----------------------------------------------------------------------------------
    @property
    def n_obstacles(self) -> int:
        return int(self.kinds.size)

    def __len__(self) -> int:
        return self.n_obstacles

    @property
    def batch_shape(self) -> Tuple[int, ...]:
        return tuple(self.centers_m.shape[:-2])

    @property
    def is_batched(self) -> bool:
        return len(self.batch_shape) > 0

    @property
    def reference_points_m(self) -> np.ndarray:
        return self.centers_m - self.reference_offsets_m

    @property
    def center_depths_m(self) -> np.ndarray:
        """Depth of the geometric centre inside each solid (= −signed distance there), (n,)."""
        return (np.minimum(np.minimum(self.half_xy_m[:, 0], self.half_xy_m[:, 1]) + self.radius_xy_m,
                           self.half_z_m) + self.rounding_m)

    def bounding_radii(self, cuboid_divisor: float = 2.0) -> np.ndarray:
        """Table 1 D_G with the chosen cuboid divisor (see :func:`bounding_radius`)."""
        divisor = _check_divisor(cuboid_divisor)
        return np.where(self.kinds == KIND_CUBOID, self.bounding_radii_m * (2.0 / divisor),
                        self.bounding_radii_m)

    def to_shapes(self) -> Tuple[Shape, ...]:
        """The obstacles as Shape objects (unbatched sets only)."""
        if self.is_batched:
            raise ValueError(f"ObstacleSet.to_shapes: set is batched (batch shape {self.batch_shape}); index a sample first")
        out = []
        for i in range(self.n_obstacles):
            k = int(self.kinds[i])
            c = self.centers_m[i]
            if k == KIND_SPHERE:
                out.append(Sphere(_vec3(c, "center_m"), float(self.rounding_m[i])))
            elif k == KIND_CYLINDER:
                out.append(Cylinder(_vec3(c - self.reference_offsets_m[i], "base_center_m"),
                                    float(self.radius_xy_m[i]), float(2.0 * self.half_z_m[i])))
            else:
                size = (2.0 * self.half_xy_m[i, 0], 2.0 * self.half_xy_m[i, 1], 2.0 * self.half_z_m[i])
                out.append(Cuboid(_vec3(c, "center_m"), _vec3(size, "size_m")))
        return tuple(out)

    def sample(self, index) -> "ObstacleSet":
        """The unbatched set at batch index ``index`` (an int or tuple of ints)."""
        if not self.is_batched:
            raise ValueError("ObstacleSet.sample: set is not batched")
        return self._with_centers(self.centers_m[index])


# ---------------------------------------------------------------------------------------------------
# Distances (all computed per coordinate component: reductions over a length-3 axis are slow)
# ---------------------------------------------------------------------------------------------------

_MODES = ("exact", "paper")


def _check_mode(mode: str) -> str:
    if mode not in _MODES:
        raise ValueError(f"mode: expected one of {_MODES}, got {mode!r}")
    return mode


def _as_points(points, field: str) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim < 1 or p.shape[-1] != 3:
        raise ValueError(f"{field}: expected an array of shape (..., 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{field}: contains non-finite values")
    return p


def _align(points: np.ndarray, obs: ObstacleSet, field: str):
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


def point_distances(points, obstacles: ObstacleSet, mode: str = "exact", cuboid_divisor: float = 2.0) -> np.ndarray:
    """Distance from points (..., 3) to every obstacle -> (..., n_obs) (spec §3.2).

    * ``mode="exact"``: exact signed distance to the solid surface (sphere; vertical solid cylinder with
      dr = max(0, ρ − r_2), dz = max(0, |z − z_c| − h_2/2); axis-aligned box).  Negative inside, equal
      to −(penetration depth of the point) = −(distance to the surface).  D_G = 0.
    * ``mode="paper"``: ‖p − geometric centre‖ − D_G with D_G from Table 1 (``cuboid_divisor`` as in
      :func:`bounding_radius`).

    The caller subtracts the element size D_C (robot-end radius + s_th) to apply Eq. 7.
    """
    _check_mode(mode)
    p = _as_points(points, "points")
    (px, py, pz), (cx, cy, cz), _ = _align(p, obstacles, "points")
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
    _check_mode(mode)
    _, _, _, (bhx, bhy, br, bhz, bs) = _shape_parameters(body, "body")
    p = _as_points(centers, "centers")
    (px, py, pz), (cx, cy, cz), _ = _align(p, obstacles, "centers")
    dx, dy, dz = px - cx, py - cy, pz - cz
    o = obstacles
    if mode == "paper":
        return (np.sqrt(dx * dx + dy * dy + dz * dz) - o.bounding_radii(cuboid_divisor)
                - bounding_radius(body, cuboid_divisor))
    return signed_distance_core(dx, dy, dz, o.half_xy_m[:, 0] + bhx, o.half_xy_m[:, 1] + bhy,
                                 o.radius_xy_m + br, o.half_z_m + bhz, o.rounding_m + bs)


def shape_distance(shape_a: Shape, shape_b: Shape, mode: str = "exact", cuboid_divisor: float = 2.0) -> float:
    """Distance between two placed primitives (exact: signed, see :func:`body_distances`)."""
    _, centre_a, _, _ = _shape_parameters(shape_a, "shape_a")
    return float(body_distances(centre_a, shape_a, ObstacleSet.from_shapes([shape_b]), mode,
                                cuboid_divisor)[0])


# ---------------------------------------------------------------------------------------------------
# Segment (cable) distances
# ---------------------------------------------------------------------------------------------------

def _sd_cylinder(px, py, pz, r, hz):
    """Signed distance to the vertical solid cylinder ρ <= r, |z| <= hz (offsets from its centre)."""
    sa = np.sqrt(px * px + py * py) - r
    sz = np.abs(pz) - hz
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    return np.sqrt(oa * oa + oz * oz) + np.minimum(np.maximum(sa, sz), 0.0)


def _sd_box(px, py, pz, hx, hy, hz):
    """Signed distance to the axis-aligned box |x| <= hx, |y| <= hy, |z| <= hz."""
    qx = np.abs(px) - hx
    qy = np.abs(py) - hy
    qz = np.abs(pz) - hz
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    oz = np.maximum(qz, 0.0)
    return np.sqrt(ox * ox + oy * oy + oz * oz) + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)


def _box_stationary(t, ox, oy, oz, dx, dy, dz, hx, hy, hz):
    """Stationary point of the exterior squared distance on the piece containing t: with the set S of
    axes outside their slab at t, |q(t)|^2 = Σ_S (σ_i (o_i + t d_i) − h_i)^2 is quadratic in t."""
    num = np.zeros_like(t)
    den = np.zeros_like(t)
    for o, d, h in ((ox, dx, hx), (oy, dy, hy), (oz, dz, hz)):
        p = o + t * d
        sg = np.sign(p)
        act = np.abs(p) > h
        beta = np.where(act, sg * d, 0.0)
        num += (sg * o - h) * beta
        den += beta * beta
    return np.where(den > 0.0, -np.divide(num, den, out=np.zeros_like(num), where=den > 0.0), t)


def _cylinder_stationary(t, ox, oy, oz, dx, dy, dz, r, hz, newton_steps=3):
    """Stationary point of the exterior distance on the piece containing t: side piece in closed form
    (closest approach of the line to the axis); rim piece by Newton steps on (ρ − r)² + (|z| − hz)²."""
    dxy2 = dx * dx + dy * dy
    px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
    rho = np.sqrt(px * px + py * py)
    side = (rho > r) & (np.abs(pz) <= hz) & (dxy2 > 0.0)
    t_side = -np.divide(ox * dx + oy * dy, dxy2, out=np.zeros_like(t), where=dxy2 > 0.0)
    rim = (rho > r) & (np.abs(pz) > hz)
    tn = t
    for _ in range(newton_steps):
        px, py, pz = ox + tn * dx, oy + tn * dy, oz + tn * dz
        rho = np.maximum(np.sqrt(px * px + py * py), 1e-300)
        rp = (px * dx + py * dy) / rho
        a = rho - r
        sg = np.sign(pz)
        b = np.abs(pz) - hz
        g1 = a * rp + b * sg * dz
        g2 = rp * rp + a * (dxy2 - rp * rp) / rho + dz * dz
        tn = tn - np.divide(g1, g2, out=np.zeros_like(g1), where=g2 > 0.0)
    return np.where(side, t_side, np.where(rim, tn, t))


def _convex_segment_min(f, stationary, lo, hi, length, tol_m, coarse_m=0.02):
    """min over t ∈ [lo, hi] ⊂ [0, 1] of a convex 1-Lipschitz (per metre of segment) f; flat (M,) arrays.

    1. Golden-section search (exact for convex functions) until every bracket is <= ``coarse_m``.
    2. ``stationary(t)`` proposes the exact minimiser of the smooth piece containing the current best
       point; it is accepted when convexity certifies it: f(t_s ± ε) >= f(t_s) with ε = tol_m (then
       the minimiser lies within ε of t_s, so f(t_s) − min f <= tol_m).
    3. Elements without a certificate continue golden-section search to bracket length <= tol_m.

    Returns the smallest value of f actually evaluated: never below the true minimum, at most
    ``tol_m`` above it.
    """
    m = lo.size
    if m == 0:
        return np.zeros(0)
    g = _INV_PHI
    best = np.minimum(f(lo, None), f(hi, None))
    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1 = f(x1, None)
    f2 = f(x2, None)

    def iterations(width_m, target_m):
        return 0 if width_m <= target_m else int(np.ceil(np.log(target_m / width_m) / np.log(g)))

    def golden(n_iter, lo, hi, x1, x2, f1, f2, sel):
        for _ in range(n_iter):
            left = f1 <= f2                       # convex: a minimiser lies in [lo, x2]
            lo = np.where(left, lo, x1)
            hi = np.where(left, x2, hi)
            x_new = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
            f_new = f(x_new, sel)
            x1, x2 = np.where(left, x_new, x2), np.where(left, x1, x_new)
            f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
        return lo, hi, x1, x2, f1, f2

    w0 = float(np.max((hi - lo) * length))
    lo, hi, x1, x2, f1, f2 = golden(iterations(w0, coarse_m), lo, hi, x1, x2, f1, f2, None)
    best = np.minimum(best, np.minimum(f1, f2))
    # certificate step
    t_b = np.where(f1 <= f2, x1, x2)
    t_s = np.clip(stationary(t_b, None), lo, hi)
    eps = np.divide(tol_m, length, out=np.ones_like(length), where=length > 0.0)
    f_s = f(t_s, None)
    ok = (f(np.maximum(t_s - eps, lo), None) >= f_s) & (f(np.minimum(t_s + eps, hi), None) >= f_s)
    best = np.minimum(best, f_s)
    ok |= (hi - lo) * length <= tol_m
    if np.all(ok):
        return best
    sel = np.nonzero(~ok)[0]
    w = float(np.max((hi[sel] - lo[sel]) * length[sel]))
    *_, f1s, f2s = golden(iterations(w, tol_m), lo[sel], hi[sel], x1[sel], x2[sel], f1[sel], f2[sel], sel)
    best[sel] = np.minimum(best[sel], np.minimum(f1s, f2s))
    return best


def _round_mask(obstacles: ObstacleSet) -> np.ndarray:
    """Obstacles that are pure balls (spheres): their segment distance is closed-form."""
    o = obstacles
    return (o.half_xy_m[:, 0] == 0.0) & (o.half_xy_m[:, 1] == 0.0) & (o.radius_xy_m == 0.0) & (o.half_z_m == 0.0)


class _SegmentFrame:
    """Segments a + t·ab against obstacle centres, per component, broadcast to (*batch, n)."""

    def __init__(self, a: np.ndarray, b: np.ndarray, obstacles: ObstacleSet):
        (ax, ay, az), (cx, cy, cz), out = _align(a, obstacles, "a")
        (bx, by, bz), _, _ = _align(b, obstacles, "b")
        self.shape = out
        self.ab = (bx - ax, by - ay, bz - az)
        abx, aby, abz = self.ab
        l2 = abx * abx + aby * aby + abz * abz
        self.length = np.sqrt(l2)
        inv_l2 = np.divide(1.0, l2, out=np.zeros_like(l2), where=l2 > 0.0)
        self.off = (ax - cx, ay - cy, az - cz)          # segment start relative to each centre
        ox, oy, oz = self.off
        self.t_c = np.clip(-(ox * abx + oy * aby + oz * abz) * inv_l2, 0.0, 1.0)
        ex = ox + self.t_c * abx
        ey = oy + self.t_c * aby
        ez = oz + self.t_c * abz
        self.u = np.sqrt(ex * ex + ey * ey + ez * ez)   # segment distance to each centre

    def gather(self, obstacles: ObstacleSet, mask: np.ndarray) -> dict:
        """Per-candidate flat arrays for the True entries of ``mask`` (shape self.shape)."""
        idx = np.nonzero(mask)
        take = lambda arr: np.broadcast_to(arr, self.shape)[idx]  # noqa: E731
        obs_i = idx[-1]
        o = obstacles
        rec = {"o": tuple(take(v) for v in self.off), "d": tuple(take(v) for v in self.ab),
               "length": take(self.length), "obs": obs_i}
        u = self.u[idx] if self.u.shape == self.shape else take(self.u)
        t_c = take(self.t_c)
        # Window: sd(p) >= |p - c| - D_G and min sd <= u - depth(c), so a minimiser has
        # |p - c| <= rho = u - depth + D_G, while |p(t) - c|^2 >= u^2 + L^2 (t - t_c)^2.
        rho = u - o.center_depths_m[obs_i] + o.bounding_radii_m[obs_i]
        half = np.divide(np.sqrt(np.maximum(rho * rho - u * u, 0.0)), rec["length"],
                         out=np.zeros_like(u), where=rec["length"] > 0.0)
        rec["lo"] = np.maximum(t_c - half, 0.0)
        rec["hi"] = np.minimum(t_c + half, 1.0)
        return rec


def _solve_candidates(recs, obstacles: ObstacleSet, tol_m: float) -> np.ndarray:
    """Exact (to tol_m) segment signed distances for gathered candidates of non-round obstacles."""
    cat = lambda key: np.concatenate([r[key] for r in recs]) if recs else np.zeros(0)  # noqa: E731
    obs_i = np.concatenate([r["obs"] for r in recs]).astype(np.intp) if recs else np.zeros(0, np.intp)
    if obs_i.size == 0:
        return np.zeros(0)
    ox, oy, oz = (np.concatenate([r["o"][k] for r in recs]) for k in range(3))
    dx, dy, dz = (np.concatenate([r["d"][k] for r in recs]) for k in range(3))
    length, lo, hi = cat("length"), cat("lo"), cat("hi")
    o = obstacles
    out = np.empty(obs_i.size)
    is_cyl = o.radius_xy_m[obs_i] > 0.0
    for group, cyl in ((np.nonzero(is_cyl)[0], True), (np.nonzero(~is_cyl)[0], False)):
        if group.size == 0:
            continue
        gx, gy, gz = ox[group], oy[group], oz[group]
        ex, ey, ez = dx[group], dy[group], dz[group]
        j = obs_i[group]
        hx, hy, r, hz = o.half_xy_m[j, 0], o.half_xy_m[j, 1], o.radius_xy_m[j], o.half_z_m[j]

        def pick(arr, sel):
            return arr if sel is None else arr[sel]

        if cyl:
            def f(t, sel):
                return _sd_cylinder(pick(gx, sel) + t * pick(ex, sel), pick(gy, sel) + t * pick(ey, sel),
                                    pick(gz, sel) + t * pick(ez, sel), pick(r, sel), pick(hz, sel))

            def stationary(t, sel):
                return _cylinder_stationary(t, gx, gy, gz, ex, ey, ez, r, hz)
        else:
            def f(t, sel):
                return _sd_box(pick(gx, sel) + t * pick(ex, sel), pick(gy, sel) + t * pick(ey, sel),
                               pick(gz, sel) + t * pick(ez, sel), pick(hx, sel), pick(hy, sel), pick(hz, sel))

            def stationary(t, sel):
                return _box_stationary(t, gx, gy, gz, ex, ey, ez, hx, hy, hz)

        out[group] = _convex_segment_min(f, stationary, lo[group], hi[group], length[group], tol_m)
    return out


def _chunks(a: np.ndarray, obstacles: ObstacleSet, chunk_size: int):
    """Split along the leading point axis (and the aligned obstacle batch axis) for cache-sized work."""
    n_pb = a.ndim - 1
    cb = obstacles.batch_shape
    if n_pb == 0 or len(cb) > n_pb or a.shape[0] <= chunk_size:
        yield slice(None), obstacles
        return
    slice_obs = len(cb) > 0 and cb[0] == a.shape[0]
    for start in range(0, a.shape[0], chunk_size):
        sl = slice(start, min(start + chunk_size, a.shape[0]))
        yield sl, (obstacles.sample(sl) if slice_obs else obstacles)


def _segment_inputs(a, b, obstacles: ObstacleSet, chunk_size):
    a = _as_points(a, "a")
    b = _as_points(b, "b")
    if a.shape != b.shape:
        raise ValueError(f"b: shape {b.shape} differs from a: {a.shape}")
    _, _, out_shape = _align(a, obstacles, "a")
    chunk = int(chunk_size)
    if chunk < 1:
        raise ValueError(f"chunk_size: expected a positive integer, got {chunk_size!r}")
    return a, b, out_shape, chunk


def segment_distances(a, b, obstacles: ObstacleSet, mode: str = "exact", cuboid_divisor: float = 2.0, *,
                      method: str = "exact", tol_m: float = 1e-6, sample_spacing_m: float = 0.05,
                      chunk_size: int = 1024) -> np.ndarray:
    """Distance from segments [a, b] (..., 3) (cable centre lines) to every obstacle -> (..., n_obs).

    * ``mode="paper"`` (spec §3.2 table): distance from the obstacle's geometric centre to the
      segment, minus D_G.
    * ``mode="exact"``: min over the segment of the exact signed point distance (negative = the
      deepest point of the segment lies that far inside; this is a lower bound on the segment's
      translational penetration depth, the sign is exact).
      - ``method="exact"`` (default): spheres in closed form (segment–centre distance − r); cylinders and
        boxes by a convex 1-D minimisation along the segment (sd is convex along a line for a convex
        solid): golden-section search inside the window of t that can hold the minimiser, then a
        closed-form/Newton stationary point certified by convexity, else golden-section to the end.
        Never under-estimates; at most ``tol_m`` above the true value.
      - ``method="sampled"``: the spec's literal §3.2 rule [DESIGN CHOICE, superseded]: samples every
        ``sample_spacing_m`` (0.05 m) along each segment (both ends included), minimum taken;
        over-estimates by up to half the spacing.
    """
    _check_mode(mode)
    o = obstacles
    a, b, out_shape, chunk = _segment_inputs(a, b, o, chunk_size)
    if method not in ("exact", "sampled"):
        raise ValueError(f"method: expected 'exact' or 'sampled', got {method!r}")
    tol = _positive(tol_m, "tol_m")
    out = np.empty(out_shape)
    if o.n_obstacles == 0:
        return out
    round_ = _round_mask(o)
    recs, positions = [], []
    flat_index = np.arange(out.size).reshape(out_shape)
    for sl, obs in _chunks(a, o, chunk):
        seg = _SegmentFrame(a[sl], b[sl], obs)
        if mode == "paper":
            out[sl] = seg.u - o.bounding_radii(cuboid_divisor)
        elif method == "sampled":
            spacing = _positive(sample_spacing_m, "sample_spacing_m")
            n = int(np.ceil(float(np.max(seg.length, initial=0.0)) / spacing)) + 1
            step = np.divide(spacing, seg.length, out=np.ones_like(seg.length), where=seg.length > 0.0)
            best = np.full(seg.shape, np.inf)
            (ox, oy, oz), (dx, dy, dz) = seg.off, seg.ab
            for k in range(n):
                t = np.minimum(k * step, 1.0)
                best = np.minimum(best, signed_distance_core(
                    ox + t * dx, oy + t * dy, oz + t * dz, o.half_xy_m[:, 0], o.half_xy_m[:, 1],
                    o.radius_xy_m, o.half_z_m, o.rounding_m))
            out[sl] = best
        else:
            out[sl] = seg.u - o.rounding_m       # exact for spheres
            mask = np.broadcast_to(~round_, seg.shape)
            recs.append(seg.gather(o, mask))
            positions.append(flat_index[sl][mask])
    if recs:
        out.reshape(-1)[np.concatenate(positions)] = _solve_candidates(recs, o, tol)
    return out


def min_segment_distances(a, b, obstacles: ObstacleSet, mode: str = "exact", cuboid_divisor: float = 2.0, *,
                          tol_m: float = 1e-6, chunk_size: int = 1024):
    """Nearest obstacle to each segment: (distance (...,), index (...,)); +inf and −1 if there are none.

    Same values as ``segment_distances(...)`` reduced with min/argmin, but in exact mode only the
    obstacles whose lower bound (centre distance − D_G) does not exceed the smallest upper bound
    (centre distance − depth of the centre) are evaluated exactly; the others cannot be the minimum.
    """
    _check_mode(mode)
    o = obstacles
    a, b, out_shape, chunk = _segment_inputs(a, b, o, chunk_size)
    if o.n_obstacles == 0:
        return np.full(out_shape[:-1], np.inf), np.full(out_shape[:-1], -1, dtype=np.int64)
    tol = _positive(tol_m, "tol_m")
    d = np.empty(out_shape)
    round_ = _round_mask(o)
    recs, positions = [], []
    flat_index = np.arange(d.size).reshape(out_shape)
    for sl, obs in _chunks(a, o, chunk):
        seg = _SegmentFrame(a[sl], b[sl], obs)
        u = seg.u
        if mode == "paper":
            d[sl] = u - o.bounding_radii(cuboid_divisor)
            continue
        upper = u - o.center_depths_m
        lower = u - o.bounding_radii_m
        candidates = np.broadcast_to((lower <= np.min(upper, axis=-1, keepdims=True)) & ~round_, seg.shape)
        d[sl] = np.where(round_, u - o.rounding_m, np.inf)
        recs.append(seg.gather(o, candidates))
        positions.append(flat_index[sl][candidates])
    if recs:
        d.reshape(-1)[np.concatenate(positions)] = _solve_candidates(recs, o, tol)
    idx = np.argmin(d, axis=-1)
    return np.take_along_axis(d, idx[..., None], axis=-1)[..., 0], idx


# ---------------------------------------------------------------------------------------------------
# Eq. 7
# ---------------------------------------------------------------------------------------------------

def eq7_collision(distance_m, element_size_m, obstacle_size_m=0.0) -> np.ndarray:
    """Eq. 7 (spec §3.2): collision(C, G) ⇔ D_CG < D_C + D_G (sizes include s_th where applicable).

    In exact mode pass the surface distance as D_CG and D_G = 0.
    """
    return np.asarray(distance_m) < np.asarray(element_size_m) + np.asarray(obstacle_size_m)


def eq7_penetration_depth(distance_m, element_size_m, obstacle_size_m=0.0) -> np.ndarray:
    """Penetration depth δ_CG = max(0, D_C + D_G − D_CG) used in the penalties (spec §3.2)."""
    return np.maximum(0.0, np.asarray(element_size_m) + np.asarray(obstacle_size_m) - np.asarray(distance_m))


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
    _check_mode(mode)
    if obstacles.is_batched:
        raise ValueError("obstacles: body_penetration_sums takes an unbatched ObstacleSet")
    p = _as_points(centers, "centers").reshape(-1, 3)
    out = np.zeros(p.shape[0])
    if obstacles.n_obstacles == 0 or p.shape[0] == 0:
        return out
    margin = np.asarray(margin_m, dtype=float)
    if margin.ndim not in (0, 1) or (margin.ndim == 1 and margin.shape[0] != p.shape[0]):
        raise ValueError(f"margin_m: expected a scalar or shape ({p.shape[0]},), got {margin.shape}")
    _, _, _, (bhx, bhy, br, bhz, bs) = _shape_parameters(body, "body")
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
        _check_mode(mode)
        if obstacles.is_batched:
            raise ValueError("obstacles: BodyPenetration takes an unbatched ObstacleSet")
        _, _, _, (bhx, bhy, br, bhz, bs) = _shape_parameters(body, "body")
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
    _check_mode(mode)
    p = _as_points(centers, "centers").reshape(-1, 3)
    refs = np.asarray(reference_points_m, dtype=float)
    n = template.n_obstacles
    if refs.shape != (p.shape[0], n, 3):
        raise ValueError(f"reference_points_m: expected shape ({p.shape[0]}, {n}, 3), got {refs.shape}")
    if n == 0 or p.shape[0] == 0:
        return np.zeros(p.shape[0])
    _, _, _, (bhx, bhy, br, bhz, bs) = _shape_parameters(body, "body")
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
