"""Obstacle primitives, obstacle sets and distances (spec §3.1–§3.2, §3.4 moving obstacles): shapes and
Table 1 bounding sizes, the struct-of-arrays ObstacleSet, the exact signed distance and Eq. 7, batched
point/body/segment distances and penetration sums. Pure numpy; no ROS imports."""
from .distances import (BodyPenetration, as_points, body_distances, body_penetration_sums,
                        moving_body_penetration_sums, point_distances, shape_distance)
from .obstacle_set import ObstacleSet
from .rotation import rotation_from_quaternion, tilt_rad
from .segments import min_segment_distances, segment_distances
from .shapes import (KIND_CUBOID, KIND_CYLINDER, KIND_NAMES, KIND_SPHERE, Cuboid, Cylinder, Shape, Sphere,
                     Vec3, as_vec3, bounding_radius, check_cuboid_divisor, inflated, shape_parameters)
from .signed_distance import MODES, check_mode, eq7_collision, eq7_penetration_depth, signed_distance_core
from .vectors import cross3

__all__ = [
    "Vec3", "Sphere", "Cylinder", "Cuboid", "Shape", "KIND_SPHERE", "KIND_CYLINDER", "KIND_CUBOID", "KIND_NAMES",
    "as_vec3", "inflated", "check_cuboid_divisor", "bounding_radius", "shape_parameters",
    "ObstacleSet",
    "MODES", "check_mode", "signed_distance_core", "eq7_collision", "eq7_penetration_depth",
    "as_points", "point_distances", "body_distances", "shape_distance", "body_penetration_sums",
    "BodyPenetration", "moving_body_penetration_sums",
    "segment_distances", "min_segment_distances",
    "cross3", "rotation_from_quaternion", "tilt_rad",
]
