"""The obstacle set of spec §3.1 as a struct of read-only arrays, optionally batched over samples
(moving obstacles at T times, spec §3.4)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

from .shapes import (KIND_CUBOID, KIND_CYLINDER, KIND_SPHERE, Cuboid, Cylinder, Shape, Sphere, as_vec3,
                     bounding_radius, check_cuboid_divisor, shape_parameters)

__all__ = ["ObstacleSet"]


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
      Minkowski-sum parameters of :func:`~mcss_core.geometry.shapes.shape_parameters`.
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
            kind, centre, offset, p = shape_parameters(shape, f"shapes[{i}]")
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
        divisor = check_cuboid_divisor(cuboid_divisor)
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
                out.append(Sphere(as_vec3(c, "center_m"), float(self.rounding_m[i])))
            elif k == KIND_CYLINDER:
                out.append(Cylinder(as_vec3(c - self.reference_offsets_m[i], "base_center_m"),
                                    float(self.radius_xy_m[i]), float(2.0 * self.half_z_m[i])))
            else:
                size = (2.0 * self.half_xy_m[i, 0], 2.0 * self.half_xy_m[i, 1], 2.0 * self.half_z_m[i])
                out.append(Cuboid(as_vec3(c, "center_m"), as_vec3(size, "size_m")))
        return tuple(out)

    def sample(self, index) -> "ObstacleSet":
        """The unbatched set at batch index ``index`` (an int or tuple of ints)."""
        if not self.is_batched:
            raise ValueError("ObstacleSet.sample: set is not batched")
        return self._with_centers(self.centers_m[index])

