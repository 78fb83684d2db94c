"""Joint targets between coordinated setpoints at the command rate: the straight line from the previous
target to the new one over the control period (:class:`CommandInterpolator`), or a C² spline through
time-stamped setpoints with the servo's feed-forward (:class:`SplineCommandLaw`, issue 17). Pure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from mcss_core import validation as val

__all__ = ["CommandInterpolator", "ServoModel", "SplineCommandLaw", "SPLINE_LOOKAHEAD"]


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


@dataclass(frozen=True)
class ServoModel:
    """The motion cards' joint servo as the controller models it: second order, q̈ = ω_n²(q* − q) −
    2ζω_n q̇ (the rig file's ``servo``). :meth:`feedforward` is the command q* that makes the joint follow
    a motion q(t) exactly: q* = q + (2ζ/ω_n) q̇ + q̈/ω_n² (issue 17, point 3)."""

    natural_frequency_radps: float
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        val.positive(self.natural_frequency_radps, "natural_frequency_radps")
        val.positive(self.damping_ratio, "damping_ratio")

    def feedforward(self, q, qd, qdd) -> np.ndarray:
        w, z = self.natural_frequency_radps, self.damping_ratio
        return np.asarray(q, dtype=float) + (2.0 * z / w) * np.asarray(qd, dtype=float) + np.asarray(qdd) / (w * w)


#: setpoints a :class:`SplineCommandLaw` needs beyond the one being executed: the segment after setpoint
#: i uses setpoints i − 2 … i + 3 (the cubic B-spline's four control points, each prefiltered from three)
SPLINE_LOOKAHEAD = 3


class SplineCommandLaw:
    """Joint commands between time-stamped setpoints that carry the motion's smoothness to the cards
    (issue 17, point 4: no straight lines between 0.1 s targets) and compensate the servo (point 3).

    The setpoints q_i at t_i = t_0 + i Δt (one period; :meth:`push` in time order) become a uniform cubic
    B-spline whose control points are prefiltered, p_i = q_i − (q_{i−1} − 2q_i + q_{i+1})/6, so that the
    curve passes through every setpoint up to O(Δt⁴ q⁗) and reproduces a cubic polynomial exactly
    (tests). It is C² in time: positions, speeds and accelerations continuous. Before the first and after
    the last setpoint the setpoints are held (a motion starts and ends at rest). The segment after t_i
    needs q up to q_{i+3} (:data:`SPLINE_LOOKAHEAD`): setpoints reach the law that far ahead of their time.

    :meth:`command` is the servo's feed-forward of the curve (:class:`ServoModel`) evaluated ``lead_s``
    ahead, clipped to the joint limits: a command is held by the card until the next one, on average half
    a command period late, which ``lead_s`` (default: half the command period) takes back."""

    def __init__(self, period_s: float, servo: Optional[ServoModel] = None, lead_s: float = 0.0):
        self.period_s = val.positive(period_s, "period_s")
        if servo is not None and not isinstance(servo, ServoModel):
            raise ValueError(f"servo: expected ServoModel, got {type(servo).__name__}")
        self.servo = servo
        self.lead_s = val.non_negative(lead_s, "lead_s")
        self._t0: Optional[float] = None
        self._q: list = []

    @property
    def last_time_s(self) -> Optional[float]:
        return None if self._t0 is None else self._t0 + (len(self._q) - 1) * self.period_s

    def push(self, t_s: float, q) -> None:
        """Add the setpoint for time ``t_s``: the first, or exactly one period after the last."""
        q = val.array(q, "q")
        t = float(t_s)
        if self._t0 is None:
            self._t0 = t
        else:
            expected = self.last_time_s + self.period_s
            if abs(t - expected) > 1e-6 * max(1.0, self.period_s):
                raise ValueError(f"t_s: setpoints are one period ({self.period_s:g} s) apart; expected "
                                 f"{expected:.6f}, got {t:.6f}")
            if q.shape != self._q[0].shape:
                raise ValueError(f"q: expected shape {self._q[0].shape}, got {q.shape}")
        self._q.append(q)

    def _setpoint(self, i: int) -> np.ndarray:
        return self._q[min(max(i, 0), len(self._q) - 1)]

    def _control(self, i: int) -> np.ndarray:
        a, b, c = self._setpoint(i - 1), self._setpoint(i), self._setpoint(i + 1)
        return b - (a - 2.0 * b + c) / 6.0

    def evaluate(self, t_s: float):
        """(q, q̇, q̈) of the curve at ``t_s``; ValueError before any setpoint."""
        if self._t0 is None:
            raise ValueError("no setpoint yet")
        x = (float(t_s) - self._t0) / self.period_s
        i = int(np.floor(x))
        u = x - i
        p0, p1, p2, p3 = (self._control(i + j) for j in (-1, 0, 1, 2))
        u2, u3 = u * u, u * u * u
        q = ((1 - u) ** 3 * p0 + (3 * u3 - 6 * u2 + 4) * p1 + (-3 * u3 + 3 * u2 + 3 * u + 1) * p2 + u3 * p3) / 6.0
        h = self.period_s
        qd = (-(1 - u) ** 2 * p0 + (3 * u2 - 4 * u) * p1 + (-3 * u2 + 2 * u + 1) * p2 + u2 * p3) / (2.0 * h)
        qdd = ((1 - u) * p0 + (3 * u - 2) * p1 + (1 - 3 * u) * p2 + u * p3) / (h * h)
        return q, qd, qdd

    def command(self, t_s: float, joint_limits_rad=None) -> np.ndarray:
        """The command to send at ``t_s`` (module docstring of the class), within ``joint_limits_rad``
        (…, 2) when given."""
        q, qd, qdd = self.evaluate(float(t_s) + self.lead_s)
        cmd = q if self.servo is None else self.servo.feedforward(q, qd, qdd)
        if joint_limits_rad is not None:
            lim = np.asarray(joint_limits_rad, dtype=float)
            cmd = np.clip(cmd, lim[..., 0], lim[..., 1])
        return cmd
