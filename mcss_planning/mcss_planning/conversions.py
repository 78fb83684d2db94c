"""Message conversion of mcss_planning's own types: ObstacleArray -> PredictedObstacles (constant-velocity
prediction, spec §3.4). Every other message codec is :mod:`mcss_ros.conversions` (one per message)."""
from __future__ import annotations

import numpy as np

from mcss_msgs.msg import ObstacleArray

from mcss_core.geometry import ObstacleSet
from mcss_planning.tracking import PredictedObstacles
from mcss_ros.conversions import msg_to_shape, stamp_s, xyz

__all__ = ["predicted_from_msg"]


def predicted_from_msg(msg: ObstacleArray, t0_s: float) -> PredictedObstacles:
    """Tracked moving obstacles with their velocities; t_ref = the entry's stamp − t0_s (the follower's
    clock starts at t0_s)."""
    moving = [o for o in msg.obstacles if not o.is_static]
    if not moving:
        return PredictedObstacles.empty()
    shapes = [msg_to_shape(o) for o in moving]
    vel = np.array([xyz(o.velocity) for o in moving])
    if not np.all(np.isfinite(vel)):
        raise ValueError("obstacles: velocity must be finite")
    t_ref = np.array([stamp_s(o.stamp) if (o.stamp.sec or o.stamp.nanosec) else stamp_s(msg.header.stamp)
                      for o in moving]) - t0_s
    base = ObstacleSet.from_shapes(shapes)
    return PredictedObstacles(tuple(o.id for o in moving), base, t_ref, vel)
