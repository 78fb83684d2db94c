"""Orientation of the payload: unit quaternions (w, x, y, z, body to world) and rotation matrices. Pure numpy."""
from __future__ import annotations

import numpy as np

from .. import validation

__all__ = ["rotation_from_quaternion", "tilt_rad"]


def rotation_from_quaternion(q_wxyz) -> np.ndarray:
    """The rotation matrix R (3, 3) of a unit quaternion (w, x, y, z): x_world = R x_body. A quaternion
    whose norm is not 1 within 1e-6 is refused (ValueError naming it)."""
    q = validation.array(q_wxyz, "q_wxyz", (4,))
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-6:
        raise ValueError(f"q_wxyz: must be a unit quaternion, got norm {norm!r}")
    w, x, y, z = q / norm
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def tilt_rad(q_wxyz) -> float:
    """The angle between the body's z axis and the world's vertical (0 upright)."""
    r = rotation_from_quaternion(q_wxyz)
    return float(np.arccos(np.clip(r[2, 2], -1.0, 1.0)))
