"""Obstacle primitives of spec §3.1 (Table 1) and their bounding sizes.

Shapes are frozen dataclasses with units in their field names: :class:`Sphere`, the vertical
:class:`Cylinder` and the axis-aligned :class:`Cuboid`. :func:`bounding_radius` gives the Table 1
bounding size D_G (cuboid /2 by default, the printed /4 as an option), :func:`shape_parameters` the
Minkowski-sum form every exact distance of this package works on, :func:`inflated` a grown copy.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Tuple, Union

import numpy as np

from .. import validation

__all__ = ["Vec3", "Sphere", "Cylinder", "Cuboid", "Shape", "KIND_SPHERE", "KIND_CYLINDER", "KIND_CUBOID",
           "KIND_NAMES", "as_vec3", "inflated", "check_cuboid_divisor", "bounding_radius", "shape_parameters"]

Vec3 = Tuple[float, float, float]


def as_vec3(value, field: str) -> Vec3:
    """Three finite numbers as a tuple of floats (checked by :func:`mcss_core.validation.vector3`)."""
    v = validation.vector3(value, field)
    return (float(v[0]), float(v[1]), float(v[2]))


class _CentredShape:
    """Shapes whose reference point (what a moving obstacle's `from`/`to` refer to) is the centre."""

    @property
    def reference_point_m(self) -> np.ndarray:
        """The point that a moving obstacle's `from`/`to` refer to: the centre."""
        return np.asarray(self.center_m, dtype=float)

    @property
    def geometric_center_m(self) -> np.ndarray:
        return np.asarray(self.center_m, dtype=float)

    def moved_to(self, reference_point_m):
        """The same shape with its centre at ``reference_point_m``."""
        return replace(self, center_m=as_vec3(reference_point_m, "center_m"))


@dataclass(frozen=True)
class Sphere(_CentredShape):
    """Sphere obstacle (Table 1): centre Q_1 and radius r_1."""

    center_m: Vec3
    radius_m: float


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
        return Cylinder(as_vec3(reference_point_m, "base_center_m"), self.radius_m, self.height_m)


@dataclass(frozen=True)
class Cuboid(_CentredShape):
    """Axis-aligned cuboid obstacle (Table 1): geometric centre Q_3, edges (c_1, c_2, c_3)."""

    center_m: Vec3
    size_m: Vec3


Shape = Union[Sphere, Cylinder, Cuboid]

KIND_SPHERE = 0
KIND_CYLINDER = 1
KIND_CUBOID = 2
KIND_NAMES = {KIND_SPHERE: "sphere", KIND_CYLINDER: "cylinder", KIND_CUBOID: "cuboid"}


def inflated(shape: Shape, delta_m: float) -> Shape:
    """``shape`` grown by ``delta_m`` >= 0 on every side: a sphere's or cylinder's radius + δ (the cylinder
    also δ below its base and above its top), a cuboid's size + 2δ. Exact for the sphere (every distance
    drops by δ); for the cylinder and cuboid it contains the Minkowski sum with a δ-ball, so distances
    drop by at least δ (conservative)."""
    d = validation.non_negative(delta_m, "delta_m")
    if isinstance(shape, Sphere):
        return Sphere(tuple(shape.center_m), shape.radius_m + d)
    if isinstance(shape, Cylinder):
        b = np.asarray(shape.base_center_m, dtype=float) - (0.0, 0.0, d)
        return Cylinder(tuple(b.tolist()), shape.radius_m + d, shape.height_m + 2.0 * d)
    if isinstance(shape, Cuboid):
        return Cuboid(tuple(shape.center_m), tuple((np.asarray(shape.size_m, dtype=float) + 2.0 * d).tolist()))
    raise ValueError(f"shape: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")


def check_cuboid_divisor(cuboid_divisor) -> float:
    """The Table 1 cuboid divisor (2.0 geometric, 4.0 the paper's printed value) as a float > 0."""
    return validation.positive(cuboid_divisor, "cuboid_divisor")


def _cuboid_edges(size_m, field: str) -> np.ndarray:
    c = validation.array(size_m, field, (3,))
    if np.any(c <= 0.0):
        raise ValueError(f"{field}: expected 3 positive finite edges, got {size_m!r}")
    return c


def bounding_radius(shape: Shape, cuboid_divisor: float = 2.0) -> float:
    """Bounding size D_G of a primitive (spec §3.1, Table 1): circumscribed-sphere radius.

    sphere r_1; cylinder sqrt(h_2^2/4 + r_2^2) (about the geometric centre); cuboid
    sqrt(c_1^2 + c_2^2 + c_3^2)/cuboid_divisor.

    [DESIGN CHOICE §3.1] ``cuboid_divisor=2.0`` (half space diagonal, geometrically correct) is the
    default; ``cuboid_divisor=4.0`` reproduces the paper's printed /4 (which under-bounds the box).
    """
    divisor = check_cuboid_divisor(cuboid_divisor)
    if isinstance(shape, Sphere):
        return validation.positive(shape.radius_m, "Sphere.radius_m")
    if isinstance(shape, Cylinder):
        r = validation.positive(shape.radius_m, "Cylinder.radius_m")
        h = validation.positive(shape.height_m, "Cylinder.height_m")
        return float(np.sqrt(0.25 * h * h + r * r))
    if isinstance(shape, Cuboid):
        c = _cuboid_edges(shape.size_m, "Cuboid.size_m")
        return float(np.sqrt(np.sum(c * c)) / divisor)
    raise ValueError(f"shape: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")


def shape_parameters(shape: Shape, field: str = "shape"):
    """Decompose a primitive into the Minkowski-sum form used by every exact distance here.

    Every supported solid is  K = (R_xy(hx, hy) ⊕ D_xy(r)) × [−hz, hz] ⊕ B(s)  about its geometric
    centre: an axis-aligned rectangle R_xy rounded by a horizontal disc D_xy, extruded over a vertical
    interval, then rounded by a ball B.  Sphere: (0, 0, 0, 0, r); vertical cylinder: (0, 0, r, h/2, 0);
    axis-aligned cuboid: (c1/2, c2/2, 0, c3/2, 0).  The class is closed under Minkowski sums, which
    makes shape–shape distances between these primitives exact (see :func:`mcss_core.geometry.body_distances`).

    Returns (kind, geometric_centre (3,), reference_offset (3,), (hx, hy, r, hz, s)).
    """
    if isinstance(shape, Sphere):
        r = validation.positive(shape.radius_m, f"{field}.radius_m")
        centre = np.asarray(as_vec3(shape.center_m, f"{field}.center_m"))
        return KIND_SPHERE, centre, np.zeros(3), (0.0, 0.0, 0.0, 0.0, r)
    if isinstance(shape, Cylinder):
        r = validation.positive(shape.radius_m, f"{field}.radius_m")
        h = validation.positive(shape.height_m, f"{field}.height_m")
        base = np.asarray(as_vec3(shape.base_center_m, f"{field}.base_center_m"))
        offset = np.array([0.0, 0.0, 0.5 * h])
        return KIND_CYLINDER, base + offset, offset, (0.0, 0.0, r, 0.5 * h, 0.0)
    if isinstance(shape, Cuboid):
        c = _cuboid_edges(shape.size_m, f"{field}.size_m")
        centre = np.asarray(as_vec3(shape.center_m, f"{field}.center_m"))
        return KIND_CUBOID, centre, np.zeros(3), (0.5 * c[0], 0.5 * c[1], 0.0, 0.5 * c[2], 0.0)
    raise ValueError(f"{field}: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")
