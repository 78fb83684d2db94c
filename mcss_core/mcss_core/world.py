"""The world of one scenario, built once: its rig, the static obstacles as one :class:`ObstacleSet`, the
moving obstacles (spec §3.4) and the collision geometry of the rig (spec §3.2), with the obstacle sets at
given times that planners, coordination and the nodes otherwise rebuild on every call.

Obstacle order is always [static..., extra..., moving...] (the order of
:func:`mcss_core.collision.dynamic_obstacle_set`), so nearest-obstacle indices of a clearance result
refer to ``static`` first. A set "at times" (T,) is batched with batch shape (T,); at a scalar time it is
unbatched. The numbers are those of building the sets by hand (``ObstacleSet.from_shapes``,
``ObstacleSet.from_dynamic``, ``dynamic_obstacle_set``): the same arithmetic, done from sets built once.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np

from . import validation
from .collision import ClearanceResult, SystemGeometry, system_clearances
from .config import DynamicObstacle, RigConfig, Scenario
from .geometry import ObstacleSet, Shape

__all__ = ["World"]


@dataclass(frozen=True)
class World:
    """A scenario with everything derived from it built once (immutable).

    ``World(scenario)`` uses the scenario's rig; ``World(scenario, rig)`` another one (e.g. a node's rig
    parameter, or ``rig.with_robot_count(n)``): obstacles come from the scenario, ``geometry`` and ``body``
    from ``rig``. Two worlds are equal when their scenario and rig are.

    Fields: ``scenario``; ``rig`` (the rig in use, never None after construction); ``static`` the static
    obstacles as one unbatched ObstacleSet (empty when there are none); ``dynamic`` the moving obstacles
    (``scenario.dynamic_obstacles``); ``dynamic_template`` the moving obstacles as one unbatched set placed
    at their start (``from_m``) positions, whose :meth:`ObstacleSet.at_positions` places them anywhere
    (the template of :func:`mcss_core.geometry.moving_body_penetration_sums`); ``geometry`` the rig's
    :class:`~mcss_core.collision.SystemGeometry`; ``body`` the payload shape centred at the origin.
    """

    scenario: Scenario
    rig: Optional[RigConfig] = None
    static: ObstacleSet = field(init=False, repr=False, compare=False)
    dynamic: Tuple[DynamicObstacle, ...] = field(init=False, repr=False, compare=False)
    dynamic_template: ObstacleSet = field(init=False, repr=False, compare=False)
    geometry: SystemGeometry = field(init=False, repr=False, compare=False)
    body: Shape = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, Scenario):
            raise ValueError(f"scenario: expected a mcss_core.config.Scenario, got {type(self.scenario).__name__}")
        rig = self.scenario.rig if self.rig is None else self.rig
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected a mcss_core.config.RigConfig, got {type(rig).__name__}")
        dynamic = tuple(self.scenario.dynamic_obstacles)
        geometry = SystemGeometry.from_rig(rig)
        for name, value in (("rig", rig), ("static", ObstacleSet.from_shapes(self.scenario.static_obstacles)),
                            ("dynamic", dynamic),
                            ("dynamic_template", ObstacleSet.from_shapes([d.shape for d in dynamic])),
                            ("geometry", geometry), ("body", geometry.object_body)):
            object.__setattr__(self, name, value)

    # -- sizes ------------------------------------------------------------------------------------------
    @property
    def n_static(self) -> int:
        return self.static.n_obstacles

    @property
    def n_dynamic(self) -> int:
        return len(self.dynamic)

    @property
    def has_dynamic(self) -> bool:
        """True when the scenario has moving obstacles."""
        return bool(self.dynamic)

    @property
    def dynamic_ids(self) -> Tuple[str, ...]:
        return tuple(d.id for d in self.dynamic)

    # -- moving obstacles at times ------------------------------------------------------------------------
    def dynamic_reference_points(self, times_s) -> np.ndarray:
        """Reference points of the moving obstacles at ``times_s`` (true motion,
        :meth:`DynamicObstacle.position_at`): shape ``times_s.shape + (n_dynamic, 3)``, i.e. (n_d, 3) at a
        scalar time and (T, n_d, 3) at times (T,)."""
        t = validation.array(times_s, "times_s")
        if not self.dynamic:
            return np.zeros(t.shape + (0, 3))
        return np.stack([d.position_at(t) for d in self.dynamic], axis=-2)

    def dynamic_at(self, times_s) -> ObstacleSet:
        """The moving obstacles at ``times_s``: unbatched at a scalar time, batched (T,) at times (T,)
        (empty when there are none). The same set as ``ObstacleSet.from_dynamic(dynamic, times_s)``."""
        return self.dynamic_template.at_positions(self.dynamic_reference_points(times_s))

    def obstacles_at(self, times_s, extra: Optional[ObstacleSet] = None) -> ObstacleSet:
        """Every obstacle at ``times_s``: static, then ``extra`` (if given), then the moving ones at their
        positions. Without moving obstacles this is the (unbatched) static set (+ ``extra``) whatever the
        times, as :func:`mcss_core.collision.dynamic_obstacle_set` callers build it by hand; with them it is
        batched (T,) at times (T,) and unbatched at a scalar time."""
        fixed = self.static_with(extra)
        if not self.dynamic:
            return fixed
        return ObstacleSet.concatenate([fixed, self.dynamic_at(times_s)])

    def static_with(self, extra: Optional[ObstacleSet] = None) -> ObstacleSet:
        """The static obstacles followed by ``extra`` (e.g. the moving obstacles a node tracks); the static
        set itself when ``extra`` is None or empty."""
        if extra is None:
            return self.static
        if not isinstance(extra, ObstacleSet):
            raise ValueError(f"extra: expected an ObstacleSet, got {type(extra).__name__}")
        if extra.n_obstacles == 0:
            return self.static
        return ObstacleSet.concatenate([self.static, extra])

    # -- clearances ----------------------------------------------------------------------------------------
    def clearances(self, times_s, object_positions, ends, attachments, mode: str = "exact",
                   **options) -> ClearanceResult:
        """Eq. 7 clearances (spec §3.2, §8.4) of N configurations at times (N,) — payload centres (N, 3),
        robot ends and cable attachments (N, n, 3) — against :meth:`obstacles_at` those times, with this
        world's geometry; ``options`` go to :func:`mcss_core.collision.system_clearances`. Equal to
        ``dynamic_clearances(..., static_obstacles=static)`` with moving obstacles and to
        ``system_clearances(..., static, ...)`` without."""
        t = validation.array(times_s, "times_s")
        n_cfg = np.shape(object_positions)[0] if np.ndim(object_positions) else 0
        if t.shape != (n_cfg,):
            raise ValueError(f"times_s: expected one time per configuration, shape ({n_cfg},), got {t.shape}")
        return system_clearances(object_positions, ends, attachments, self.obstacles_at(t), self.geometry, mode,
                                 **options)
