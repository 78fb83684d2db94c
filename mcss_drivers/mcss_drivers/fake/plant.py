"""The physics interface of the emulator: a :class:`Plant` turns the robots' joint angles into the
object's pose and the cable tensions; :class:`FakeRig` calls only :meth:`Plant.advance` and reads the
:class:`PlantState` it returns. :class:`RigState` is the rig's snapshot (joints, plant, obstacles).
Pure: numpy only. The quasi-static plant is :class:`mcss_drivers.fake.quasi_static.QuasiStaticPlant`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Protocol

import numpy as np

__all__ = ["frozen_array", "CableTensions", "PlantState", "Plant", "RigState"]


def frozen_array(a, dtype=float) -> np.ndarray:
    """A read-only copy of ``a`` (the arrays of the snapshots cannot be changed by their readers)."""
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class CableTensions:
    """Physical cable tensions (N) at one instant (see :meth:`QuasiStaticPlant.tensions`).

    tensions_n (n,): equilibrium tensions of the taut cables, 0 for slack ones, unclamped; taut (n,);
    defined: False when no tension can be given (no equilibrium, a cable longer than L, or a singular
    cable geometry); reason: 'ok', 'no_equilibrium', 'overstretched', 'singular'.
    """

    tensions_n: np.ndarray
    taut: np.ndarray
    defined: bool
    reason: str


@dataclass(frozen=True)
class PlantState:
    """What a plant gives for one instant (read-only arrays).

    ends_m (n, 3) robot ends; attachment_m (3,) cable junction A; object_m (3,) object centre
    (``object_ok`` False: no pose exists, e.g. no equilibrium; A and the centre are then NaN);
    object_velocity_mps, object_accel_mps2 (3,); tensions the physical cable tensions;
    object_quat_wxyz (4,) the payload's orientation (None: upright, the quasi-static model); joints_rad,
    joint_velocities_radps (n, 3): the arms' state when the plant drives the joints (None otherwise).
    """

    ends_m: np.ndarray
    attachment_m: np.ndarray
    object_m: np.ndarray
    object_velocity_mps: np.ndarray
    object_accel_mps2: np.ndarray
    tensions: CableTensions
    object_ok: bool
    object_quat_wxyz: Optional[np.ndarray] = None
    joints_rad: Optional[np.ndarray] = None
    joint_velocities_radps: Optional[np.ndarray] = None


class Plant(Protocol):
    """The physics behind the emulated sensors, as :class:`FakeRig` uses it. ``name``: the plant's name
    in the truth log. A plant with ``drives_joints`` False is given the joints the cards integrate
    (:meth:`advance`); one with ``drives_joints`` True runs the servos itself
    (``advance_servos(targets_rad, speed_limits_radps, dt_s) -> PlantState``, the joints in the state)
    and may take ``set_cable_extensions`` and ``set_obstacle_positions``
    (:class:`mcss_drivers.fake.mujoco_plant.MujocoPlant`)."""

    name: str
    drives_joints: bool

    def advance(self, joints_rad: np.ndarray, dt_s: float) -> PlantState:
        """The plant ``dt_s`` s (> 0; 0 for the first state, at rest) after the previous call, the robot
        joints (n, 3) being at ``joints_rad`` at its end."""
        ...  # pragma: no cover


@dataclass(frozen=True)
class RigState:
    """Snapshot of the emulated physics (read-only arrays)."""

    time_s: float
    joints_rad: np.ndarray  # (n, 3)
    joint_velocities_radps: np.ndarray  # (n, 3)
    ends_m: np.ndarray  # (n, 3) robot ends, FK of the emulated joints
    attachment_m: np.ndarray  # (3,) cable junction A (NaN if no equilibrium)
    object_m: np.ndarray  # (3,) object centre A − B'
    object_velocity_mps: np.ndarray  # (3,)
    object_accel_mps2: np.ndarray  # (3,)
    taut: np.ndarray  # (n,) bool
    tensions_n: np.ndarray  # (n,) physical tensions
    physics_ok: bool  # an equilibrium exists and the tensions are defined
    obstacle_time_s: float  # the time the dynamic obstacles follow (obstacle clock, FakeRigOptions)
    obstacle_positions_m: np.ndarray  # (m, 3) true reference points of the dynamic obstacles (no noise)
    object_quat_wxyz: np.ndarray = field(default_factory=lambda: frozen_array((1.0, 0.0, 0.0, 0.0)))  # (4,)
