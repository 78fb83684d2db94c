"""Whole-system collision checks: payload, cables and robot ends against obstacles (spec §3.2–§3.4, §8.4).

Pure numpy, vectorised over a batch of N configurations.  Distances come from
:mod:`mcss_core.geometry`; this module applies the Eq. 7 distance–size criterion element by element:

    clearance = D_CG − D_C − D_G          (collision ⇔ clearance < 0, penetration δ = max(0, −clearance))

with the element sizes D_C of spec §3.2 (payload bounding size + s_th, cable r_c + s_th, robot end
r_e + s_th; the safety threshold s_th is counted once, on the element side).

§3.3 simplifications: cables are not checked against each other, nor against the robots or the
payload (kept).  "Each cable touches at most one obstacle; stop at the first obstacle found" is NOT
applied: every obstacle is checked for every cable and the nearest one is reported, which is stricter
(it can only find more collisions) and gives the deepest penetration for P_cab.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence, Union

import numpy as np

from mcss_core.geometry import (
    Cylinder,
    ObstacleSet,
    Shape,
    Sphere,
    bounding_radius,
    body_distances,
    check_mode,
    min_segment_distances,
    point_distances,
)
from mcss_core import validation

_OBJECT_SHAPES = ("cylinder", "sphere")




@dataclass(frozen=True)
class SystemGeometry:
    """Sizes of the checked elements (spec §1.2 geometry defaults, §3.2 table).

    The payload is a vertical cylinder (radius, height; centre of mass at its centre) or a sphere
    (``object_height_m`` ignored); it is assumed upright (attitude identity, spec §8.1 default).
    """

    object_shape: str = "cylinder"
    object_radius_m: float = 0.15
    object_height_m: float = 0.30
    cable_radius_m: float = 0.01
    robot_end_radius_m: float = 0.10
    safety_margin_m: float = 0.05

    def __post_init__(self):
        validation.one_of(self.object_shape, "object_shape", _OBJECT_SHAPES)
        object.__setattr__(self, "object_radius_m", validation.positive(self.object_radius_m, "object_radius_m"))
        if self.object_shape == "cylinder":
            validation.positive(self.object_height_m, "object_height_m")
        for name in ("cable_radius_m", "robot_end_radius_m", "safety_margin_m"):
            object.__setattr__(self, name, validation.non_negative(getattr(self, name), name))
        object.__setattr__(self, "object_height_m", float(self.object_height_m))

    @classmethod
    def from_rig(cls, rig) -> "SystemGeometry":
        """From a RigConfig-like object: rig.object.{shape, radius_m, height_m}, rig.cable.radius_m,
        rig.robot_end_radius_m, rig.safety_margin_m."""
        obj = rig.object
        shape = str(obj.shape)
        height = obj.height_m if shape == "cylinder" else (getattr(obj, "height_m", None) or 0.0)
        return cls(
            object_shape=shape, object_radius_m=obj.radius_m, object_height_m=height,
            cable_radius_m=rig.cable.radius_m, robot_end_radius_m=rig.robot_end_radius_m,
            safety_margin_m=rig.safety_margin_m,
        )

    @property
    def object_body(self) -> Shape:
        """The payload as a Shape with its geometric centre at the origin."""
        if self.object_shape == "sphere":
            return Sphere((0.0, 0.0, 0.0), self.object_radius_m)
        return Cylinder((0.0, 0.0, -0.5 * self.object_height_m), self.object_radius_m, self.object_height_m)

    @property
    def object_bounding_radius_m(self) -> float:
        """Table 1 bounding size of the payload: sqrt(h²/4 + r²) (cylinder) or r (sphere)."""
        return bounding_radius(self.object_body)

    def element_sizes_m(self, mode: str = "exact") -> dict:
        """D_C per element type (spec §3.2), safety threshold included.

        In exact mode the payload's own size is inside its shape–shape distance, so its D_C is s_th.
        """
        check_mode(mode)
        s = self.safety_margin_m
        obj = (self.object_bounding_radius_m + s) if mode == "paper" else s
        return {"object": obj, "cable": self.cable_radius_m + s, "end": self.robot_end_radius_m + s}


@dataclass(frozen=True, eq=False)
class ClearanceResult:
    """Per-element Eq. 7 clearances for N configurations with n robots (negative = collision).

    ``*_nearest`` is the index (into the obstacle set used) of the obstacle giving the minimum, −1 if
    there are no obstacles (clearance +inf).
    """

    mode: str
    object_clearance_m: np.ndarray   # (N,)
    object_nearest: np.ndarray       # (N,)
    cable_clearance_m: np.ndarray    # (N, n)
    cable_nearest: np.ndarray        # (N, n)
    end_clearance_m: np.ndarray      # (N, n)
    end_nearest: np.ndarray          # (N, n)
    collides: np.ndarray             # (N,) bool
    min_clearance_m: np.ndarray      # (N,)

    @property
    def object_penetration_m(self) -> np.ndarray:
        """δ of Eq. 7 for the payload (N,)."""
        return np.maximum(0.0, -self.object_clearance_m)

    @property
    def cable_penetration_m(self) -> np.ndarray:
        """δ of Eq. 7 per cable (N, n), nearest obstacle (the P_cab summand, spec §8.4)."""
        return np.maximum(0.0, -self.cable_clearance_m)

    @property
    def end_penetration_m(self) -> np.ndarray:
        """δ of Eq. 7 per robot end (N, n), nearest obstacle (the P_end summand, spec §8.4)."""
        return np.maximum(0.0, -self.end_clearance_m)


def _min_and_index(d: np.ndarray):
    if d.shape[-1] == 0:
        return np.full(d.shape[:-1], np.inf), np.full(d.shape[:-1], -1, dtype=np.int64)
    idx = np.argmin(d, axis=-1)
    return np.take_along_axis(d, idx[..., None], axis=-1)[..., 0], idx


def system_clearances(object_positions, ends, attachments, obstacles: ObstacleSet, geometry: SystemGeometry,
                      mode: str = "exact", *, cuboid_divisor: float = 2.0, segment_tol_m: float = 1e-6,
                      chunk_size: int = 1024) -> ClearanceResult:
    """Eq. 7 clearances of the payload, each cable [B_k, P_k] and each robot end P_k (spec §3.2, §8.4).

    Args:
        object_positions: (N, 3) payload geometric centres H.
        ends: (N, n, 3) robot ends P_k (cable anchors).
        attachments: (N, n, 3) cable attachment points B_k on the payload.
        obstacles: unbatched ObstacleSet, or batched with batch shape (N,) (one obstacle placement per
            configuration, e.g. moving obstacles at each sample's time).
        geometry: element sizes.
        mode: ``"exact"`` — exact shape/segment/point distances, D_G = 0; ``"paper"`` — bounding
            spheres of Table 1 and the centre distances of the §3.2 table.
        cuboid_divisor: Table 1 cuboid divisor (paper mode only; 4.0 reproduces the printed /4).
        segment_tol_m: accuracy of the exact cable distances (they never under-estimate).
        chunk_size: configurations per vectorised block (a pure performance knob: blocks whose
            temporaries stay in cache are several times faster than one huge batch).

    Each clearance is min over obstacles of (distance − element size − s_th); in paper mode this is
    D_CG − D_C − D_G with D_C = payload bounding size + s_th, r_c + s_th, r_e + s_th.
    """
    check_mode(mode)
    if not isinstance(geometry, SystemGeometry):
        raise ValueError(f"geometry: expected a SystemGeometry, got {type(geometry).__name__}")
    if not isinstance(obstacles, ObstacleSet):
        raise ValueError(f"obstacles: expected an ObstacleSet, got {type(obstacles).__name__}")
    h = validation.array(object_positions, "object_positions", (None, 3))
    p = validation.array(ends, "ends", (None, None, 3))
    b = validation.array(attachments, "attachments", (None, None, 3))
    n_cfg = h.shape[0]
    if p.shape[0] != n_cfg:
        raise ValueError(f"ends: expected {n_cfg} configurations (as object_positions), got {p.shape[0]}")
    if b.shape != p.shape:
        raise ValueError(f"attachments: shape {b.shape} differs from ends: {p.shape}")
    if obstacles.batch_shape not in ((), (n_cfg,)):
        raise ValueError(f"obstacles: batch shape must be () or ({n_cfg},), got {obstacles.batch_shape}")
    chunk = int(chunk_size)
    if chunk < 1:
        raise ValueError(f"chunk_size: expected a positive integer, got {chunk_size!r}")
    n_rob = p.shape[1]
    obj_c = np.empty(n_cfg)
    obj_i = np.empty(n_cfg, dtype=np.int64)
    end_c = np.empty((n_cfg, n_rob))
    end_i = np.empty((n_cfg, n_rob), dtype=np.int64)
    body = geometry.object_body
    for start in range(0, n_cfg, chunk):
        sl = slice(start, min(start + chunk, n_cfg))
        obs = obstacles if not obstacles.is_batched else obstacles.sample(sl)
        obj_c[sl], obj_i[sl] = _min_and_index(body_distances(h[sl], body, obs, mode, cuboid_divisor))
        end_c[sl], end_i[sl] = _min_and_index(point_distances(p[sl], obs, mode, cuboid_divisor))
    # cables: one call (chunks internally, then solves all exact candidates in one vectorised pass)
    cab_c, cab_i = min_segment_distances(b, p, obstacles, mode, cuboid_divisor, tol_m=segment_tol_m,
                                         chunk_size=chunk)

    s = geometry.safety_margin_m
    obj_c -= s
    cab_c -= geometry.cable_radius_m + s
    end_c -= geometry.robot_end_radius_m + s
    min_c = obj_c.copy()
    if n_rob:
        min_c = np.minimum(min_c, np.minimum(cab_c.min(axis=1), end_c.min(axis=1)))
    return ClearanceResult(
        mode=mode, object_clearance_m=obj_c, object_nearest=obj_i, cable_clearance_m=cab_c,
        cable_nearest=cab_i, end_clearance_m=end_c, end_nearest=end_i,
        collides=min_c < 0.0, min_clearance_m=min_c,
    )


def dynamic_obstacle_set(dynamic_obstacles, times_s,
                         static_obstacles: Optional[Union[ObstacleSet, Sequence[Shape]]] = None) -> ObstacleSet:
    """Batched obstacle set at times (T,): static obstacles first (indices 0..n_s−1), then the moving
    ones at their positions (spec §3.4).  Each moving obstacle needs ``.shape`` and
    ``.position_at(t) -> (T, 3)`` (see config.DynamicObstacle)."""
    dyn = ObstacleSet.from_dynamic(dynamic_obstacles, times_s)
    if static_obstacles is None:
        return dyn
    if not isinstance(static_obstacles, ObstacleSet):
        static_obstacles = ObstacleSet.from_shapes(static_obstacles)
    if static_obstacles.is_batched:
        raise ValueError("static_obstacles: expected an unbatched ObstacleSet")
    return ObstacleSet.concatenate([static_obstacles, dyn])


def dynamic_clearances(times_s, object_positions, ends, attachments, dynamic_obstacles, geometry: SystemGeometry,
                       mode: str = "exact", *, static_obstacles=None, cuboid_divisor: float = 2.0,
                       segment_tol_m: float = 1e-6, chunk_size: int = 1024) -> ClearanceResult:
    """Clearances of T time samples against moving obstacles at those times (and optional static ones).

    ``times_s`` (T,), ``object_positions`` (T, 3), ``ends``/``attachments`` (T, n, 3).  Nearest-obstacle
    indices refer to [static obstacles..., dynamic obstacles...].  One vectorised call (no loop over T).
    """
    times = np.asarray(times_s, dtype=float)
    if times.ndim != 1:
        raise ValueError(f"times_s: expected a 1-D array, got shape {times.shape}")
    h = np.asarray(object_positions, dtype=float)
    if h.ndim != 2 or h.shape[0] != times.size:
        raise ValueError(f"object_positions: expected shape ({times.size}, 3), got {h.shape}")
    obs = dynamic_obstacle_set(dynamic_obstacles, times, static_obstacles)
    return system_clearances(h, ends, attachments, obs, geometry, mode, cuboid_divisor=cuboid_divisor,
                             segment_tol_m=segment_tol_m, chunk_size=chunk_size)


# ---------------------------------------------------------------------------------------------------
# Robot-end separation (Eq. 21)
# ---------------------------------------------------------------------------------------------------

def _pairwise(ends) -> np.ndarray:
    p = validation.array(ends, "ends", (None, None, 3))
    n = p.shape[1]
    k, l = np.triu_indices(n, 1)
    diff = p[:, k, :] - p[:, l, :]
    return np.sqrt(np.sum(diff * diff, axis=-1))  # (N, n(n-1)/2)


def robot_separation(ends) -> np.ndarray:
    """Minimum pairwise robot-end distance per configuration (N,); +inf for fewer than two robots."""
    d = _pairwise(ends)
    if d.shape[1] == 0:
        return np.full(d.shape[0], np.inf)
    return d.min(axis=1)


def spatial_coordination_hinge(ends, d_safe_m: float) -> np.ndarray:
    """Per-sample term of Eq. 21: Σ_{k<l} max(0, d_safe − ‖P_k − P_l‖), shape (N,).

    Eq. 21 (spec §8.4, linear hinge [RECONSTRUCTED, medium]): C_S is the sum of this over the
    time-synchronous samples u, see :func:`spatial_coordination_cost`.
    """
    d_safe = validation.non_negative(d_safe_m, "d_safe_m")
    return np.sum(np.maximum(0.0, d_safe - _pairwise(ends)), axis=1)


def spatial_coordination_cost(ends, d_safe_m: float) -> float:
    """C_S of Eq. 21 for one set of robot-end trajectories sampled at the same times, ends (n_s, n, 3)."""
    return float(np.sum(spatial_coordination_hinge(ends, d_safe_m)))
