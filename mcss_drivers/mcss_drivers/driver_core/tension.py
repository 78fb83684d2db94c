"""The tension-sensor side of the drivers: one DAQ channel's TENSION_READING frames to
:class:`TensionSample` (value as measured, never clamped; valid = status OK, not saturated, no fault),
and :class:`TensionAggregator`, every cable's latest tension and its freshness (the ``tensions``
topic). Architecture §3. Pure: numpy and mcss_core only.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Any, Dict, Optional

import numpy as np

from mcss_core import validation as val

from ..protocol import MsgType, TensionReading, TensionStatus
from .frames import DeviceStreamCore, device_id_of_robot

__all__ = ["TensionSample", "TensionDriverCore", "AggregateTensions", "TensionAggregator"]


@dataclass(frozen=True)
class TensionSample:
    """A TENSION_READING accepted from a DAQ channel: value as measured (never clamped), valid = status
    OK and neither SATURATED nor FAULT."""

    tension_n: float
    valid: bool
    status: TensionStatus
    sequence: int
    timestamp_ns: int


class TensionDriverCore(DeviceStreamCore):
    """One DAQ channel (robot ``robot_index``, 1-based; device id k − 1)."""

    def __init__(self, robot_index: int, *, key: Optional[bytes] = None):
        self.robot_index = int(robot_index)
        self.device_id = device_id_of_robot(robot_index)
        super().__init__(self.device_id, (MsgType.TENSION_READING,), key=key)
        self.invalid_readings = 0

    def receive(self, data, now_s: float) -> Optional[TensionSample]:
        frame = self.accept_frame(data, now_s)
        if frame is None:
            return None
        m: TensionReading = frame.message  # type: ignore[assignment]
        valid = m.ok and not m.saturated and not m.fault
        if not valid:
            self.invalid_readings += 1
        return TensionSample(m.tension_n, valid, m.status, frame.sequence, frame.timestamp_ns)

    def stats(self) -> Dict[str, Any]:
        return {**self.frame_stats(), "invalid_readings": self.invalid_readings,
                "sequence_resyncs": self.frames.resyncs}


@dataclass(frozen=True)
class AggregateTensions:
    """Every cable at one instant: tensions_n (n,) latest value (NaN if none yet); valid (n,) a valid
    reading received at most ``stale_after_s`` ago; age_s (n,) time since the latest reading (inf if
    none)."""

    tensions_n: np.ndarray
    valid: np.ndarray
    age_s: np.ndarray


class TensionAggregator:
    """Latest tension of each of ``n_robots`` cables and its freshness (the ``tensions`` topic).

    ``update(k, value, valid, received_s)`` records robot k's (1-based) reading with the time it was
    received (one clock for updates and snapshots); ``snapshot(now_s)``: valid[j] = the latest reading
    of cable j is valid and ``now_s − received_s <= stale_after_s``. Values are kept as measured; a
    stale one is reported as NaN (mcss_msgs/CableTensions: "NaN when that sensor has no fresh reading"),
    so a silent sensor reads as silent, not as a bad value.
    """

    def __init__(self, n_robots: int, stale_after_s: float):
        self.n_robots = val.integer(n_robots, "n_robots", ge=1)
        self.stale_after_s = val.positive(stale_after_s, "stale_after_s")
        self._value = np.full(self.n_robots, np.nan)
        self._valid = np.zeros(self.n_robots, dtype=bool)
        self._time = np.full(self.n_robots, -np.inf)
        self.updates = 0
        self.rejected: Counter = Counter()

    def update(self, robot_index: int, tension_n: float, valid: bool, received_s: float) -> bool:
        """Record a reading; False (counted in ``rejected``) for a robot index outside 1..n or a
        non-finite time."""
        try:
            j = val.integer(robot_index, "robot_index", ge=1, le=self.n_robots) - 1
        except ValueError:
            self.rejected["unknown_robot"] += 1
            return False
        t = float(received_s)
        if not math.isfinite(t):
            self.rejected["bad_time"] += 1
            return False
        v = float(tension_n)
        self._value[j] = v
        self._valid[j] = bool(valid) and math.isfinite(v)
        self._time[j] = t
        self.updates += 1
        return True

    def snapshot(self, now_s: float) -> AggregateTensions:
        age = float(now_s) - self._time
        fresh = age <= self.stale_after_s
        return AggregateTensions(np.where(fresh, self._value, np.nan), self._valid & fresh, age)
