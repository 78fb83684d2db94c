"""Joint targets between two coordinated setpoints at the command rate: the straight line from the previous
target to the new one over the control period (the coordinator node's, see :class:`CommandInterpolator`).
Pure."""
from __future__ import annotations

from typing import Optional

import numpy as np

from mcss_core import validation as val

__all__ = ["CommandInterpolator"]


class CommandInterpolator:
    """Joint targets between two coordinated setpoints, at the command rate [DESIGN CHOICE].

    The motion cards are position servos; a target that jumps once per control period Δt (IDWA's
    0.1 s) makes the joints accelerate and brake every period, and the quasi-static payload follows:
    on paper_sim the emulated tensions then swing from below 0 N to 90 N on a plain 0.3 m/s motion.
    Sending the straight-line interpolation from the previous target to the new one over Δt at a
    higher rate (default 50 Hz) keeps the same path and the same one-period lag and brings the swing
    down to 28–47 N (closed-loop simulation of FakeRig + this coordinator, no ROS).
    """

    def __init__(self):
        self._from: Optional[np.ndarray] = None
        self._to: Optional[np.ndarray] = None
        self._t0 = 0.0
        self._duration = 0.0

    @property
    def active(self) -> bool:
        return self._to is not None

    def start(self, q_from, q_to, t_s: float, duration_s: float) -> None:
        a, b = val.array(q_from, "q_from"), val.array(q_to, "q_to")
        if a.shape != b.shape:
            raise ValueError(f"q_from/q_to: expected joint arrays of one shape, got {a.shape} and {b.shape}")
        self._from, self._to, self._t0 = a, b, float(t_s)
        self._duration = val.positive(duration_s, "duration_s")

    def stop(self) -> None:
        self._from = self._to = None

    def finished(self, t_s: float) -> bool:
        """Idle, or the segment's end reached at ``t_s`` (its target no longer changes)."""
        return self._to is None or float(t_s) >= self._t0 + self._duration

    def target(self, t_s: float) -> Optional[np.ndarray]:
        """The target at ``t_s`` (None when idle); the last one of a segment is exactly q_to."""
        if self._to is None:
            return None
        alpha = min(1.0, max(0.0, (float(t_s) - self._t0) / self._duration))
        return self._from + alpha * (self._to - self._from)
