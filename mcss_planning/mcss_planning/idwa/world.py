"""The local world IDWA knows a priori (spec §7 step 1): static obstacles, workspace Ω, payload body.

Clearances use the payload's true shape (:func:`mcss_core.geometry.body_distances`, exact mode by
default, or the §3.2 'paper' bounding spheres) minus the rig's safety margin s_th: clearance < 0 ⇔ Eq. 7
violated. Only the payload is checked here; cables and robot ends are §8's job.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcss_core.collision import SystemGeometry
from mcss_core.config import Workspace
from mcss_core.geometry import ObstacleSet, Shape, bounding_radius, body_distances
from mcss_core.validation import non_negative, one_of, positive

from mcss_planning.tracking import PredictedObstacles

from .clearance import KernelObstacles, body_parameters

__all__ = ["LocalWorld"]

_MODES = ("exact", "paper")


@dataclass(frozen=True, eq=False)
class LocalWorld:
    """What IDWA knows a priori (spec §7 step 1): static obstacles, workspace Ω, payload body, collision
    model ('exact' default or 'paper', §3.2) and the safety margin s_th.

    Moving obstacles are not part of the world: IDWA sees them only through the tracker's
    :class:`~mcss_planning.tracking.PredictedObstacles`.
    """

    static: ObstacleSet
    workspace: Workspace
    body: Shape
    safety_margin_m: float
    collision_mode: str = "exact"
    cuboid_divisor: float = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.static, ObstacleSet) or self.static.is_batched:
            raise ValueError("static: expected an unbatched ObstacleSet")
        if not isinstance(self.workspace, Workspace):
            raise ValueError(f"workspace: expected a Workspace, got {type(self.workspace).__name__}")
        one_of(self.collision_mode, "collision_mode", _MODES)
        object.__setattr__(self, "safety_margin_m", non_negative(self.safety_margin_m, "safety_margin_m"))
        object.__setattr__(self, "cuboid_divisor", positive(self.cuboid_divisor, "cuboid_divisor"))
        bp = body_parameters(self.body)
        object.__setattr__(self, "_body_params", bp)
        object.__setattr__(self, "_body_radius", bounding_radius(self.body, self.cuboid_divisor))
        object.__setattr__(self, "_static_kernel", self.kernel_obstacles(self.static))
        object.__setattr__(self, "_ws_lo", np.asarray(self.workspace.min_m, dtype=float))
        object.__setattr__(self, "_ws_hi", np.asarray(self.workspace.max_m, dtype=float))

    @classmethod
    def from_scenario(cls, scenario, collision_mode: str = "exact", cuboid_divisor: float = 2.0) -> "LocalWorld":
        """World of a :class:`mcss_core.config.Scenario`: its static obstacles, workspace and rig payload."""
        geom = SystemGeometry.from_rig(scenario.rig)
        return cls(ObstacleSet.from_shapes(scenario.static_obstacles), scenario.workspace, geom.object_body,
                   scenario.rig.safety_margin_m, collision_mode, cuboid_divisor)

    @property
    def static_kernel(self) -> KernelObstacles:
        """Kernel arrays of the static obstacles (computed once)."""
        return self._static_kernel

    @property
    def workspace_lo_m(self) -> np.ndarray:
        return self._ws_lo

    @property
    def workspace_hi_m(self) -> np.ndarray:
        return self._ws_hi

    def kernel_obstacles(self, obstacles: ObstacleSet) -> KernelObstacles:
        bhx, bhy, br, bhz, bs = self._body_params
        o = obstacles
        return KernelObstacles(o.half_xy_m[:, 0] + bhx, o.half_xy_m[:, 1] + bhy, o.radius_xy_m + br,
                               o.half_z_m + bhz, o.rounding_m + bs,
                               o.bounding_radii(self.cuboid_divisor) + self._body_radius)

    def clearances(self, points, obstacles: ObstacleSet) -> np.ndarray:
        """Eq. 7 clearance of the payload centred at ``points`` (..., 3) to every obstacle (..., n):
        payload–obstacle distance (true shape, or bounding spheres in paper mode) − s_th."""
        return body_distances(points, self.body, obstacles, self.collision_mode, self.cuboid_divisor) \
            - self.safety_margin_m

    def static_clearance(self, points) -> np.ndarray:
        """Minimum Eq. 7 clearance to the static obstacles (...,); +inf without obstacles."""
        pts = np.asarray(points, dtype=float)
        if self.static.n_obstacles == 0:
            return np.full(pts.shape[:-1], np.inf)
        return self.clearances(pts, self.static).min(axis=-1)

    def dynamic_clearance(self, points, times_s, predicted: PredictedObstacles) -> np.ndarray:
        """Minimum clearance of points (K, 3) to the predicted moving obstacles at times (K,) -> (K,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        t = np.asarray(times_s, dtype=float).reshape(-1)
        if t.size != pts.shape[0]:
            raise ValueError(f"times_s: expected {pts.shape[0]} times, got {t.size}")
        if predicted.n_obstacles == 0:
            return np.full(pts.shape[0], np.inf)
        return self.clearances(pts, predicted.at_times(t)).min(axis=-1)

    def in_workspace(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        return np.all((pts >= self._ws_lo) & (pts <= self._ws_hi), axis=-1)
