"""The tracker side of the drivers: the object tracker's OBJECT_POSE frames to poses, the obstacle
tracker's OBSTACLE_LIST frames to :mod:`mcss_core.geometry` shapes with the scenario's obstacle ids
(spec §3.4), and the scenario's static obstacles (:func:`static_obstacle_entries`). Architecture §3.
Pure: mcss_core only.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

from mcss_core.config import Scenario
from mcss_core.geometry import Cuboid, Cylinder, Sphere

from ..protocol import MsgType, ObjectPose, ObstacleList
from .frames import OBJECT_TRACKER_DEVICE_ID, OBSTACLE_TRACKER_DEVICE_ID, DeviceStreamCore

__all__ = ["ObjectSample", "ObjectTrackerCore", "TrackedObstacle", "ObstacleTrackerCore",
           "static_obstacle_entries"]


@dataclass(frozen=True)
class ObjectSample:
    position_m: Tuple[float, float, float]
    velocity_mps: Tuple[float, float, float]
    valid: bool
    sequence: int
    timestamp_ns: int
    orientation_wxyz: Tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


class ObjectTrackerCore(DeviceStreamCore):
    """OBJECT_POSE frames of the object tracker (device ``device_id``, default 0)."""

    def __init__(self, device_id: int = OBJECT_TRACKER_DEVICE_ID, *, key: Optional[bytes] = None):
        super().__init__(device_id, (MsgType.OBJECT_POSE,), key=key)

    def receive(self, data, now_s: float) -> Optional[ObjectSample]:
        frame = self.accept_frame(data, now_s)
        if frame is None:
            return None
        m: ObjectPose = frame.message  # type: ignore[assignment]
        return ObjectSample(m.position_m, m.velocity_mps, m.valid, frame.sequence, frame.timestamp_ns,
                            m.orientation_wxyz)

    def stats(self) -> Dict[str, Any]:
        return self.frame_stats()


@dataclass(frozen=True)
class TrackedObstacle:
    """One obstacle of an OBSTACLE_LIST: ``obstacle_id`` the scenario's id of wire id ``wire_id`` (or
    ``'tracked_<i>'`` for a wire id the scenario does not list); ``shape`` placed at the measured
    reference point; velocity of the reference point."""

    obstacle_id: str
    wire_id: int
    shape: Any
    velocity_mps: Tuple[float, float, float]


class ObstacleTrackerCore(DeviceStreamCore):
    """OBSTACLE_LIST frames of the obstacle tracker (device ``device_id``, default 1); wire id i is
    ``dynamic_ids[i]`` (the scenario's ``dynamic_obstacles[i].id``). Obstacles with an unknown wire id
    are kept (an obstacle is never dropped) as ``tracked_<i>`` and counted in ``unknown_ids``."""

    def __init__(self, dynamic_ids: Sequence[str], device_id: int = OBSTACLE_TRACKER_DEVICE_ID, *,
                 key: Optional[bytes] = None):
        self.dynamic_ids = tuple(str(i) for i in dynamic_ids)
        super().__init__(device_id, (MsgType.OBSTACLE_LIST,), key=key)
        self.unknown_ids = 0

    def receive(self, data, now_s: float) -> Optional[List[TrackedObstacle]]:
        frame = self.accept_frame(data, now_s)
        if frame is None:
            return None
        m: ObstacleList = frame.message  # type: ignore[assignment]
        out = []
        for r in m.obstacles:
            if r.obstacle_id < len(self.dynamic_ids):
                name = self.dynamic_ids[r.obstacle_id]
            else:
                name = f"tracked_{r.obstacle_id}"
                self.unknown_ids += 1
            out.append(TrackedObstacle(name, r.obstacle_id, r.to_shape(), r.velocity_mps))
        return out

    def stats(self) -> Dict[str, Any]:
        return {**self.frame_stats(), "unknown_ids": self.unknown_ids}


def static_obstacle_entries(scenario: Scenario) -> List[Tuple[str, Any]]:
    """(``'static_<i>'``, shape) for every static obstacle of the scenario, in file order."""
    out = []
    for i, s in enumerate(scenario.static_obstacles):
        if not isinstance(s, (Sphere, Cylinder, Cuboid)):
            raise ValueError(f"static_obstacles[{i}]: unsupported shape {type(s).__name__}")
        out.append((f"static_{i}", s))
    return out
