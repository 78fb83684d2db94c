"""Time laws along a path's arc length (spec §4.3): s(t), ṡ(t), s̈(t) and the time t(s) an arc length is
reached, for one path or a batch of paths.

One implementation serves every use of the §4.3 law: :func:`mcss_core.trajectory.time_parametrise` (a
path run from rest to rest), the executor's TRACK law after a mode switch (from the current arc length
and speed, :meth:`TrapezoidalProfile.from_state`, spec §6.5) and the fitness's space–time check (the
time each sample of every path of a population is reached, :func:`trapezoid_time_of_arc`, spec §4.2).

A profile kind is an object with ``duration_s`` and ``arc_length_at`` / ``speed_at`` / ``acceleration_at``
/ ``time_at_arc`` over arrays (the :class:`ArcLengthProfile` protocol); :class:`TrapezoidalProfile` is
the kind the spec's time law uses [DESIGN CHOICE §4.3]. Pure numpy.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, Union

import numpy as np

from .validation import array, positive

__all__ = ["ArcLengthProfile", "TrapezoidalProfile", "trapezoid_time_of_arc"]

FloatOrArray = Union[float, np.ndarray]


class ArcLengthProfile(Protocol):
    """What a time law along arc length offers: times and arc lengths are arrays that broadcast against
    the profile's batch shape (that of its lengths); times outside [0, duration] hold the end states."""

    @property
    def duration_s(self) -> FloatOrArray: ...

    def arc_length_at(self, t_s) -> np.ndarray: ...

    def speed_at(self, t_s) -> np.ndarray: ...

    def acceleration_at(self, t_s) -> np.ndarray: ...

    def time_at_arc(self, s_m) -> np.ndarray: ...


def _scalar_or_array(a: np.ndarray) -> FloatOrArray:
    return float(a) if a.ndim == 0 else a


@dataclass(frozen=True, eq=False)
class TrapezoidalProfile:
    """Trapezoidal speed profile along a path of length ``length_m`` from arc length ``s0_m`` at speed
    ``v0_mps`` (default: from rest at the start) to rest at the path end (spec §4.3).

    Phase 1 changes the speed from v0 to the peak v_p = min(v_nom, sqrt((2·a·L_rem + v0²)/2)) at ±a_max
    (v_p = v_nom if v0 > v_nom), phase 2 cruises at v_p, phase 3 decelerates to 0 at a_max; from rest
    this is accelerate – cruise – decelerate, triangular when the path is too short to reach v_nom. If
    even an immediate stop at a_max would overshoot (v0² > 2·a·L_rem), it decelerates at
    v0²/(2·L_rem) > a_max (``over_decelerates``) [DESIGN CHOICE]. A negative v0 counts as 0.

    ``length_m``, ``s0_m`` and ``v0_mps`` may be arrays (a batch of paths, broadcast together); the
    methods then broadcast times / arc lengths against that batch shape, and the scalar properties are
    arrays of it.
    """

    length_m: Any
    v_nom_mps: float
    a_max_mps2: float
    s0_m: Any = 0.0
    v0_mps: Any = 0.0

    def __post_init__(self) -> None:
        length = array(self.length_m, "length_m")
        if np.any(length < 0.0):
            raise ValueError(f"length_m: must be >= 0, got {self.length_m!r}")
        vn = positive(self.v_nom_mps, "v_nom_mps")
        a = positive(self.a_max_mps2, "a_max_mps2")
        length, s0, v0 = np.broadcast_arrays(length, array(self.s0_m, "s0_m"),
                                             np.maximum(array(self.v0_mps, "v0_mps"), 0.0))
        rem = np.maximum(length - s0, 0.0)
        moving = rem > 0.0
        over = moving & (v0 * v0 >= 2.0 * a * rem)
        regular = moving & ~over
        with np.errstate(divide="ignore", invalid="ignore"):
            vp = np.where(v0 > vn, vn, np.minimum(vn, np.sqrt((2.0 * a * rem + v0 * v0) / 2.0)))
            vp = np.where(regular, vp, np.where(over, v0, 0.0))
            a1 = np.where(regular, np.sign(vp - v0) * a, 0.0)              # phase 1: ±a_max (0 if v0 = v_p)
            t1 = np.where(regular, np.abs(vp - v0) / a, 0.0)
            a3 = np.where(over, v0 * v0 / (2.0 * rem), a)                  # phase 3 deceleration
            t3 = np.where(moving, vp / a3, 0.0)
            d13 = 0.5 * (v0 + vp) * t1 + 0.5 * vp * t3                    # distance of phases 1 and 3
            t2 = np.where(regular, (rem - d13) / vp, 0.0)                  # cruise (a rounding residue < 0 kept)
        phases = dict(_length=length, _s0=s0, _v0=v0, _lo=np.minimum(s0, length), _moving=moving, _vp=vp,
                      _a=np.asarray(a), _a1=a1, _a3=a3, _t1=t1, _t3=t3, _T=t1 + t3 + t2,
                      _s1=s0 + v0 * t1 + 0.5 * a1 * t1 * t1)                # arc length where phase 1 ends
        for name, arr in phases.items():
            arr = np.array(arr)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if length.ndim == 0:
            object.__setattr__(self, "v0_mps", float(v0))

    @classmethod
    def from_state(cls, s0_m, v0_mps, length_m, v_nom_mps: float, a_max_mps2: float) -> "TrapezoidalProfile":
        """The law from the current arc length ``s0_m`` and speed ``v0_mps`` to rest at ``length_m``
        (the executor's TRACK law after a mode switch, spec §6.5)."""
        return cls(length_m, v_nom_mps, a_max_mps2, s0_m, v0_mps)

    @property
    def peak_speed_mps(self) -> FloatOrArray:
        """v_p, the speed of the cruise phase (the largest speed unless v0 is larger)."""
        return _scalar_or_array(self._vp)

    @property
    def accel_time_s(self) -> FloatOrArray:
        """Duration of phase 1 (v0 → v_p)."""
        return _scalar_or_array(self._t1)

    @property
    def duration_s(self) -> FloatOrArray:
        return _scalar_or_array(self._T)

    @property
    def over_decelerates(self) -> Union[bool, np.ndarray]:
        """The stop needs more than a_max (v0² > 2·a_max·L_rem)."""
        over = self._a3 > self._a * (1 + 1e-12)
        return bool(over) if over.ndim == 0 else over

    def arc_length_at(self, t_s) -> np.ndarray:
        """s(t) for t >= 0 since the law started, held at its end values outside [0, duration]."""
        T = self._T
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, T)
        s_up = self._s0 + self._v0 * t + 0.5 * self._a1 * t * t
        s_cruise = self._s1 + self._vp * (t - self._t1)
        s_down = self._length - 0.5 * self._a3 * (T - t) ** 2
        s = np.where(t <= self._t1, s_up, np.where(t <= T - self._t3, s_cruise, s_down))
        return np.clip(s, self._lo, self._length)

    def speed_at(self, t_s) -> np.ndarray:
        """ṡ(t), 0 after the end."""
        T = self._T
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, T)
        v = np.where(t <= self._t1, self._v0 + self._a1 * t,
                     np.where(t <= T - self._t3, self._vp, self._a3 * (T - t)))
        return np.where(self._moving, np.maximum(v, 0.0), 0.0)

    def acceleration_at(self, t_s) -> np.ndarray:
        """s̈(t): ±a_max (or 0) in phase 1, 0 cruising, −a_3 braking, 0 outside [0, duration)."""
        t = np.asarray(t_s, dtype=float)
        T = self._T
        acc = np.where(t <= self._t1, self._a1, np.where(t <= T - self._t3, 0.0, -self._a3))
        return np.where(self._moving & (t >= 0.0) & (t < T), acc, 0.0)

    def time_at_arc(self, s_m) -> np.ndarray:
        """t(s), the time arc length s is reached (the inverse of :meth:`arc_length_at`; s is clipped to
        [s0, length])."""
        length, s0, v0, vp, a1, a3, t1, T, s1 = (self._length, self._s0, self._v0, self._vp, self._a1, self._a3,
                                                 self._t1, self._T, self._s1)
        s = np.clip(np.asarray(s_m, dtype=float), self._lo, length)
        d = np.maximum(s - s0, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.sqrt(np.maximum(v0 * v0 + 2.0 * a1 * d, 0.0))
            up = np.where(v0 > 0.0, 2.0 * d / (v0 + root), np.sqrt(2.0 * d / self._a))
            cruise = t1 + (s - s1) / vp
            down = T - np.sqrt(2.0 * np.maximum(length - s, 0.0) / a3)
        s2 = length - 0.5 * a3 * self._t3 * self._t3                      # where phase 3 starts
        tau = np.where(s <= s1, up, np.where(s <= s2, cruise, down))
        return np.where(self._moving, tau, 0.0)


def trapezoid_time_of_arc(s_m, length_m, v_nom_mps: float, a_max_mps2: float) -> np.ndarray:
    """Time at which arc length ``s_m`` is reached on a path of length ``length_m`` run from rest at the
    trapezoidal profile of :func:`mcss_core.trajectory.time_parametrise`, batched: ``length_m`` (e.g.
    (N, 1)) broadcasts against ``s_m`` (e.g. (N, S), N paths of S samples)."""
    return TrapezoidalProfile(length_m, v_nom_mps, a_max_mps2).time_at_arc(s_m)
