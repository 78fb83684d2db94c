"""Emulated position tracker of the object: the emulator's object centre and velocity + seeded noise,
OBJECT_POSE frames. Architecture §3 (``fake_rig``). Pure: numpy and mcss_core only; randomness only
from the injected Generator.
"""
from __future__ import annotations

from typing import List, Optional

import numpy as np

from mcss_core import validation as val

from ..protocol import ObjectPose
from .device import StreamingDevice
from .faults import FaultSwitches

__all__ = ["FakeObjectTracker"]


class FakeObjectTracker(StreamingDevice):
    """Emulated position tracker of the object: the emulator's object centre and velocity + seeded
    Gaussian noise, OBJECT_POSE at ``rate_hz`` (device id ``device_id``)."""

    def __init__(self, rng: np.random.Generator, *, position_noise_std_m: float = 0.001,
                 velocity_noise_std_mps: float = 0.005, rate_hz: float = 100.0, device_id: int = 0,
                 faults: Optional[FaultSwitches] = None, epoch_ns: int = 0, late_queue_capacity: int = 1024):
        self.position_noise_std_m = val.non_negative(position_noise_std_m, "position_noise_std_m")
        self.velocity_noise_std_mps = val.non_negative(velocity_noise_std_mps, "velocity_noise_std_mps")
        super().__init__(device_id, rate_hz, rng, faults=faults, epoch_ns=epoch_ns,
                         late_queue_capacity=late_queue_capacity)
        self._last_position = np.zeros(3)

    def measure(self, position_m, velocity_mps, valid: bool = True, orientation_wxyz=None) -> ObjectPose:
        """A noisy pose (the orientation exact: ``orientation_wxyz``, default upright); an invalid object
        state (no equilibrium) is reported with ``valid`` False at the last valid position."""
        if not valid:
            return ObjectPose(tuple(self._last_position), (0.0, 0.0, 0.0), False)
        quat = (1.0, 0.0, 0.0, 0.0) if orientation_wxyz is None else tuple(
            float(v) for v in np.asarray(orientation_wxyz, dtype=float) / np.linalg.norm(orientation_wxyz))
        p = val.array(position_m, "position_m", (3,))
        v = val.array(velocity_mps, "velocity_mps", (3,))
        self._last_position = p.copy()
        if self.position_noise_std_m > 0.0:
            p = p + self._rng.normal(0.0, self.position_noise_std_m, 3)
        if self.velocity_noise_std_mps > 0.0:
            v = v + self._rng.normal(0.0, self.velocity_noise_std_mps, 3)
        return ObjectPose(tuple(p), tuple(v), True, quat)

    def outgoing(self, t_s: float, position_m, velocity_mps, valid: bool = True, orientation_wxyz=None) -> List[bytes]:
        """OBJECT_POSE frames due at ``t_s`` (and late frames whose delivery time has come)."""
        return self._sender.stream(t_s, lambda: self.measure(position_m, velocity_mps, valid, orientation_wxyz),
                                   silent=self.faults.tracker_silent)
