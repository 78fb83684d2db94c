"""Message conversions of the whole graph: one codec per message (architecture §4).

* QoS: :func:`qos` — the rclpy ``QoSProfile`` of a topic of ``mcss_core.graph.TOPICS``.
* Geometry: :func:`point`, :func:`vector`, :func:`xyz`; time: :func:`stamp_s`, :func:`to_time_msg`.
* Obstacles: :func:`shape_to_msg` / :func:`msg_to_shape` — ``mcss_core.geometry`` Sphere, Cylinder
  (vertical) and Cuboid (axis-aligned) to ``mcss_msgs/Obstacle`` and back. Dimensions: sphere [r, 0, 0],
  cylinder [r, h, 0], cuboid [sx, sy, sz]; pose position = the reference point (centre of a sphere or
  cuboid, bottom centre of a cylinder, spec §3.1/§3.4), orientation identity. A malformed message
  (unknown shape code, non-finite or non-positive dimension, non-finite position, rotated pose) is
  refused with ``ValueError`` naming the field. :func:`obstacle_array`, :func:`static_set_from_msg`,
  :func:`moving_set_from_msg`.
* Joints: :func:`joint_state_msg` (a driver's measured joints), :func:`joint_command_msg` (targets and
  max speeds) and :func:`joint_command_fields`, :func:`joint_positions`.
* Tensions, link status, object state: :func:`cable_tensions_msg`, :func:`link_status_msg`,
  :func:`object_state_msg`.
* Paths: :func:`path_msg` / :func:`path_from_msg` (nav_msgs/Path stamped with the time law).
"""
from __future__ import annotations

import math
from typing import Iterable, List, Optional, Sequence, Tuple

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from mcss_core import graph
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Sphere
from mcss_msgs.msg import CableTensions, LinkStatus, ObjectState, Obstacle, ObstacleArray

__all__ = ["WORLD_FRAME", "qos", "point", "vector", "xyz", "stamp_s", "to_time_msg", "shape_to_msg",
           "msg_to_shape", "obstacle_array", "static_set_from_msg", "moving_set_from_msg", "joint_names",
           "joint_state_msg", "joint_command_msg", "joint_command_fields", "joint_positions",
           "cable_tensions_msg", "link_status_msg", "object_state_msg", "path_msg", "path_from_msg"]

WORLD_FRAME = "world"

_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}


def qos(topic: str) -> QoSProfile:
    """QoS of ``topic`` (relative name as in ``mcss_core.graph.TOPICS``; ``robot_2/joint_states`` matches
    ``robot_<k>/joint_states``). Raises ``KeyError`` for a topic not in the table."""
    spec = graph.topic_qos(topic)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=spec.depth,
                      reliability=_RELIABILITY[spec.reliability], durability=_DURABILITY[spec.durability])


# --------------------------------------------------------------------------------------------------
# geometry and time
def point(v) -> Point:
    x, y, z = (float(c) for c in v)
    return Point(x=x, y=y, z=z)


def vector(v) -> Vector3:
    x, y, z = (float(c) for c in v)
    return Vector3(x=x, y=y, z=z)


def xyz(msg) -> np.ndarray:
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def stamp_s(stamp: Time) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def to_time_msg(stamp) -> Time:
    """A ``builtin_interfaces/Time`` from an rclpy ``Time``, a ``Time`` message, or integer nanoseconds."""
    if isinstance(stamp, Time):
        return stamp
    if hasattr(stamp, "to_msg"):
        return stamp.to_msg()
    if isinstance(stamp, int) and not isinstance(stamp, bool) and stamp >= 0:
        return Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
    raise ValueError(f"stamp: expected an rclpy Time, a Time message or ns >= 0, got {stamp!r}")


def _vec3(values, name: str) -> Tuple[float, float, float]:
    try:
        items = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected 3 numbers, got {values!r}") from None
    if len(items) != 3:
        raise ValueError(f"{name}: expected 3 numbers, got {len(items)}")
    for i, v in enumerate(items):
        if not math.isfinite(v):
            raise ValueError(f"{name}[{i}]: must be finite, got {v!r}")
    return items[0], items[1], items[2]


# --------------------------------------------------------------------------------------------------
# obstacles
def shape_to_msg(shape, obstacle_id: str, velocity=(0.0, 0.0, 0.0), is_static: bool = True,
                 stamp=None) -> Obstacle:
    """``mcss_msgs/Obstacle`` of a Sphere / Cylinder / Cuboid at its placement (see the module docstring).
    ``velocity`` (m/s) of the reference point; ``stamp`` the observation time (rclpy Time, Time message or
    int ns; None = zero)."""
    msg = Obstacle()
    if not isinstance(obstacle_id, str):
        raise ValueError(f"id: expected a string, got {type(obstacle_id).__name__}")
    msg.id = obstacle_id
    if isinstance(shape, Sphere):
        msg.shape, dims, ref = Obstacle.SHAPE_SPHERE, (shape.radius_m, 0.0, 0.0), shape.center_m
    elif isinstance(shape, Cylinder):
        msg.shape, dims, ref = Obstacle.SHAPE_CYLINDER, (shape.radius_m, shape.height_m, 0.0), shape.base_center_m
    elif isinstance(shape, Cuboid):
        msg.shape, dims, ref = Obstacle.SHAPE_CUBOID, tuple(shape.size_m), shape.center_m
    else:
        raise ValueError(f"shape: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")
    msg.dimensions = [float(d) for d in dims]
    x, y, z = _vec3(ref, "shape reference point")
    msg.pose = Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
    vx, vy, vz = _vec3(velocity, "velocity")
    msg.velocity = Vector3(x=vx, y=vy, z=vz)
    msg.is_static = bool(is_static)
    if stamp is not None:
        msg.stamp = to_time_msg(stamp)
    return msg


def msg_to_shape(msg: Obstacle):
    """The shape an ``mcss_msgs/Obstacle`` describes; ``ValueError`` naming the field for a bad message
    (unknown shape code, non-finite or non-positive used dimension, non-finite position, a rotated
    pose: shapes are axis-aligned)."""
    dims = [float(d) for d in msg.dimensions]
    if len(dims) != 3:
        raise ValueError(f"obstacle {msg.id!r}: Obstacle.dimensions: expected 3 numbers, got {len(dims)}")
    p = msg.pose.position
    ref = _vec3((p.x, p.y, p.z), f"obstacle {msg.id!r}: Obstacle.pose.position")
    o = msg.pose.orientation
    quat = (o.x, o.y, o.z, o.w)
    if not all(math.isfinite(c) for c in quat) or max(abs(o.x), abs(o.y), abs(o.z)) > 1e-9 \
            or abs(abs(o.w) - 1.0) > 1e-9:
        raise ValueError(f"obstacle {msg.id!r}: Obstacle.pose.orientation: shapes are axis-aligned, expected "
                         f"identity, got {quat}")
    used = {Obstacle.SHAPE_SPHERE: 1, Obstacle.SHAPE_CYLINDER: 2, Obstacle.SHAPE_CUBOID: 3}.get(msg.shape)
    if used is None:
        raise ValueError(f"obstacle {msg.id!r}: Obstacle.shape: expected SHAPE_SPHERE (0), SHAPE_CYLINDER (1) or "
                         f"SHAPE_CUBOID (2), got {msg.shape}")
    for i in range(3):
        if not math.isfinite(dims[i]):
            raise ValueError(f"obstacle {msg.id!r}: Obstacle.dimensions[{i}]: must be finite, got {dims[i]!r}")
        if i < used and not dims[i] > 0.0:
            raise ValueError(f"obstacle {msg.id!r}: Obstacle.dimensions[{i}]: must be > 0, got {dims[i]!r}")
    if msg.shape == Obstacle.SHAPE_SPHERE:
        return Sphere(ref, dims[0])
    if msg.shape == Obstacle.SHAPE_CYLINDER:
        return Cylinder(ref, dims[0], dims[1])
    return Cuboid(ref, tuple(dims))


def obstacle_array(entries: Iterable[Tuple[str, object, Sequence[float]]], is_static: bool, stamp) -> ObstacleArray:
    """``ObstacleArray`` (frame world) of (id, shape, velocity) entries, every entry stamped ``stamp``."""
    t = to_time_msg(stamp)
    msg = ObstacleArray()
    msg.header.stamp = t
    msg.header.frame_id = WORLD_FRAME
    msg.obstacles = [shape_to_msg(shape, ident, vel, is_static, t) for ident, shape, vel in entries]
    return msg


def static_set_from_msg(msg: ObstacleArray) -> Tuple[list, ObstacleSet]:
    """(shapes, ObstacleSet) of every obstacle of the message; ValueError naming a malformed entry."""
    shapes = [msg_to_shape(o) for o in msg.obstacles]
    return shapes, (ObstacleSet.from_shapes(shapes) if shapes else ObstacleSet.empty())


def moving_set_from_msg(msg: ObstacleArray) -> ObstacleSet:
    """The moving (not is_static) obstacles of a message at their reported positions; ValueError naming
    the obstacle for a malformed entry."""
    shapes = [msg_to_shape(o) for o in msg.obstacles if not o.is_static]
    return ObstacleSet.from_shapes(shapes) if shapes else ObstacleSet.empty()


# --------------------------------------------------------------------------------------------------
# joints, tensions, links, the object
def joint_names(k: int) -> List[str]:
    """The joint names of robot k (1-based): robot_<k>/joint_1..3."""
    return [f"{graph.robot_ns(k)}/{j}" for j in graph.JOINT_NAMES]


def joint_state_msg(names: Sequence[str], angles_rad, velocities_radps, stamp) -> JointState:
    msg = JointState()
    msg.header.stamp = to_time_msg(stamp)
    msg.name = list(names)
    msg.position = [float(a) for a in angles_rad]
    msg.velocity = [float(v) for v in velocities_radps]
    return msg


def joint_command_msg(k: int, angles_rad, max_speeds_radps, stamp) -> JointState:
    """robot_<k>/joint_command: position = targets (rad), velocity = max joint speeds (rad/s)."""
    return joint_state_msg(joint_names(k), angles_rad, max_speeds_radps, stamp)


def joint_command_fields(msg: JointState) -> Tuple[list, list]:
    """(position, velocity) of a joint command (JointState: position = targets rad, velocity = max
    speeds rad/s, may be empty). Names and efforts are not used."""
    return list(msg.position), list(msg.velocity)


def joint_positions(msg: JointState) -> np.ndarray:
    """The 3 measured angles of a joint state; ValueError for another count."""
    q = np.asarray(msg.position, dtype=float)
    if q.shape != (3,):
        raise ValueError(f"joint_states.position: expected 3 angles, got {q.size}")
    return q


def cable_tensions_msg(tensions_n, valid, limits_n: Tuple[float, float], stamp,
                       frame_id: Optional[str] = None) -> CableTensions:
    msg = CableTensions()
    msg.header.stamp = to_time_msg(stamp)
    if frame_id:
        msg.header.frame_id = frame_id
    msg.tensions_n = [float(t) for t in tensions_n]
    msg.valid = [bool(v) for v in valid]
    msg.min_n, msg.max_n = float(limits_n[0]), float(limits_n[1])
    return msg


def link_status_msg(quality, frames_rejected: int, stamp) -> LinkStatus:
    """mcss_msgs/LinkStatus from a :class:`mcss_drivers.driver_core.LinkQuality`."""
    msg = LinkStatus()
    msg.header.stamp = to_time_msg(stamp)
    msg.window_s = float(quality.window_s)
    msg.loss_fraction = float(quality.loss_fraction)
    msg.frames_expected, msg.frames_received = int(quality.frames_expected), int(quality.frames_received)
    msg.delay_s = float(quality.delay_s)
    msg.frames_rejected = int(frames_rejected)
    return msg


def object_state_msg(position_m, velocity_mps, valid: bool, stamp,
                     orientation_wxyz=(1.0, 0.0, 0.0, 0.0)) -> ObjectState:
    msg = ObjectState()
    msg.header.stamp = to_time_msg(stamp)
    msg.header.frame_id = WORLD_FRAME
    x, y, z = _vec3(position_m, "position_m")
    msg.position = Point(x=x, y=y, z=z)
    vx, vy, vz = _vec3(velocity_mps, "velocity_mps")
    msg.velocity = Vector3(x=vx, y=vy, z=vz)
    msg.valid = bool(valid)
    w, qx, qy, qz = (float(v) for v in orientation_wxyz)
    msg.orientation = Quaternion(w=w, x=qx, y=qy, z=qz)
    return msg


# --------------------------------------------------------------------------------------------------
# paths
def path_msg(points_m, times_s: Iterable[float], stamp: Time) -> Path:
    """nav_msgs/Path: pose k at points_m[k], stamped stamp + times_s[k] (the time law)."""
    path = Path()
    path.header.stamp = stamp
    path.header.frame_id = WORLD_FRAME
    t0_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    for p, t in zip(np.asarray(points_m, dtype=float), times_s):
        ps = PoseStamped()
        ps.header.frame_id = WORLD_FRAME
        ps.header.stamp = to_time_msg(t0_ns + int(round(float(t) * 1e9)))
        ps.pose.position = point(p)
        ps.pose.orientation.w = 1.0
        path.poses.append(ps)
    return path


def path_from_msg(path: Path) -> Tuple[np.ndarray, np.ndarray]:
    """(points (M, 3), times since the path's stamp (M,))."""
    t0 = stamp_s(path.header.stamp)
    pts: List[np.ndarray] = [xyz(ps.pose.position) for ps in path.poses]
    ts = [stamp_s(ps.header.stamp) - t0 for ps in path.poses]
    return np.array(pts, dtype=float).reshape(-1, 3), np.array(ts, dtype=float)
