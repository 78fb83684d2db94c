"""Emulated tracker of the scenario's dynamic obstacles: OBSTACLE_LIST frames with each obstacle at
time t + seeded noise. Architecture §3 (``fake_rig``), spec §3.4. Pure: numpy and mcss_core only;
randomness only from the injected Generator.

The obstacles are the scenario's dynamic obstacles at time t (``DynamicObstacle.position_at`` /
``velocity_at``, spec §3.4) + seeded noise, at the tracker's own rate. Wire obstacle id = index in
``scenario.dynamic_obstacles`` (names in ``obstacle_ids``). The time t is the rig's obstacle clock
(``FakeRigOptions.obstacle_clock``).
"""
from __future__ import annotations

from typing import List, Optional, Sequence

import numpy as np

from mcss_core import validation as val
from mcss_core.config import DynamicObstacle

from ..protocol import ObstacleList, ObstacleRecord
from .device import StreamingDevice
from .faults import FaultSwitches

__all__ = ["FakeObstacleTracker"]


class FakeObstacleTracker(StreamingDevice):
    """Emulated tracker of the scenario's dynamic obstacles (spec §3.4): OBSTACLE_LIST at ``rate_hz``
    with each obstacle's reference point and velocity at time t + seeded Gaussian noise. Wire id i is
    ``dynamic_obstacles[i]`` (its name: ``obstacle_ids[i]``)."""

    def __init__(self, dynamic_obstacles: Sequence[DynamicObstacle], rng: np.random.Generator, *,
                 position_noise_std_m: float = 0.005, velocity_noise_std_mps: float = 0.01, rate_hz: float = 20.0,
                 device_id: int = 1, faults: Optional[FaultSwitches] = None, epoch_ns: int = 0,
                 late_queue_capacity: int = 1024):
        obst = tuple(dynamic_obstacles)
        for i, d in enumerate(obst):
            if not isinstance(d, DynamicObstacle):
                raise ValueError(f"dynamic_obstacles[{i}]: expected DynamicObstacle, got {type(d).__name__}")
        if len(obst) > 0xFFFF + 1:
            raise ValueError(f"dynamic_obstacles: at most 65536 obstacles, got {len(obst)}")
        self.obstacles = obst
        self.obstacle_ids = tuple(d.id for d in obst)
        self.position_noise_std_m = val.non_negative(position_noise_std_m, "position_noise_std_m")
        self.velocity_noise_std_mps = val.non_negative(velocity_noise_std_mps, "velocity_noise_std_mps")
        super().__init__(device_id, rate_hz, rng, faults=faults, epoch_ns=epoch_ns,
                         late_queue_capacity=late_queue_capacity)

    def measure(self, t_s: float, moving: bool = True) -> ObstacleList:
        """The obstacles at time ``t_s`` (true shapes, noisy reference points and velocities); with
        ``moving`` False (an obstacle clock that has not started) the true velocities are zero."""
        t = float(t_s)
        n = len(self.obstacles)
        if n == 0:
            return ObstacleList(())
        pos = np.array([d.position_at(t) for d in self.obstacles])
        vel = np.array([d.velocity_at(t) for d in self.obstacles]) if moving else np.zeros((n, 3))
        if self.position_noise_std_m > 0.0:
            pos = pos + self._rng.normal(0.0, self.position_noise_std_m, (n, 3))
        if self.velocity_noise_std_mps > 0.0:
            vel = vel + self._rng.normal(0.0, self.velocity_noise_std_mps, (n, 3))
        recs = tuple(ObstacleRecord.from_shape(i, d.shape.moved_to(pos[i]), tuple(vel[i]))
                     for i, d in enumerate(self.obstacles))
        return ObstacleList(recs)

    def true_positions(self, t_s: float) -> np.ndarray:
        """(m, 3) true reference points of the obstacles at obstacle time ``t_s`` (no noise)."""
        if not self.obstacles:
            return np.zeros((0, 3))
        return np.array([d.position_at(float(t_s)) for d in self.obstacles])

    def outgoing(self, t_s: float, obstacle_time_s: Optional[float] = None, moving: bool = True) -> List[bytes]:
        """OBSTACLE_LIST frames due at ``t_s`` (the device's schedule and frame timestamps); the obstacles
        are placed at ``obstacle_time_s`` (default ``t_s``: see the obstacle clock of :class:`FakeRig`),
        at rest unless ``moving``."""
        t_obs = t_s if obstacle_time_s is None else obstacle_time_s
        return self._sender.stream(t_s, lambda: self.measure(t_obs, moving),
                                   silent=self.faults.obstacle_tracker_silent)
