"""Emulated tension DAQ: one sensor channel per cable, TENSION_READING frames with noise and the
tension faults. Architecture §3 (``fake_rig``). Pure: numpy and mcss_core only; randomness only from
the injected Generator.

The physical tensions come from the plant (:meth:`~mcss_drivers.fake.quasi_static.QuasiStaticPlant.tensions`):
reported as the physics gives them, out-of-range included — never clamped; readings beyond the
sensor's full scale are flagged SATURATED. Seeded Gaussian noise.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple

import numpy as np

from mcss_core import validation as val
from mcss_core.config import RigConfig

from ..protocol import TensionReading, TensionStatus
from .device import FrameSender
from .faults import FaultSwitches, checked_faults
from .plant import CableTensions
from .quasi_static import QuasiStaticPlant

__all__ = ["FakeTensionDaq"]


class FakeTensionDaq:
    """Emulated tension sensors, one channel per robot (device id = robot index).

    :meth:`physical_tensions` is the physics (equilibrium on the taut cables at the actual ends, spec
    §2.4); :meth:`measure` adds sensor noise and the tension faults; :meth:`outgoing` emits
    TENSION_READING frames at ``rate_hz`` per channel. Status: OK when the reading is valid and within
    ±``full_scale_n``; SATURATED beyond it (the value itself is reported unclamped); FAULT when the
    physics gives no tension (no equilibrium, an overstretched cable, a singular cable geometry; value
    0). The quasi-static model holds for accelerations well below g: a violent motion can make a tension
    negative (a cable would go slack and the payload swing, which this model does not follow); such a
    value is reported as it is, for the supervisor to catch.
    """

    def __init__(self, rig: RigConfig, rng: np.random.Generator, *, noise_std_n: float = 0.2,
                 full_scale_n: Optional[float] = None, rate_hz: float = 100.0,
                 faults: Optional[FaultSwitches] = None, epoch_ns: int = 0, late_queue_capacity: int = 1024):
        self._statics = QuasiStaticPlant(rig)
        self.rig = rig
        self.n_channels = rig.n_robots
        self.offset_m = self._statics.offset_m
        self.noise_std_n = val.non_negative(noise_std_n, "noise_std_n")
        tmax = rig.tension_limits_n[1]
        self.full_scale_n = 2.0 * tmax if full_scale_n is None else val.positive(full_scale_n, "full_scale_n")
        rngs = val.rng(rng).spawn(self.n_channels)
        self._senders = [FrameSender(k, rate_hz, rngs[k], epoch_ns=epoch_ns, late_capacity=late_queue_capacity)
                         for k in range(self.n_channels)]
        self._rngs = rngs
        self._faults = [FaultSwitches()] * self.n_channels
        self.set_faults(FaultSwitches() if faults is None else faults)
        self._last: List[Optional[float]] = [None] * self.n_channels
        self._stuck: List[Optional[float]] = [None] * self.n_channels

    def set_faults(self, faults: FaultSwitches) -> None:
        faults = checked_faults(faults)
        self._faults = [faults.for_robot(k) for k in range(self.n_channels)]

    def set_stamp_epoch(self, epoch_ns: int) -> None:
        """Frames are stamped ``epoch_ns`` + emulator time from now on (see ``FakeRig.set_stamp_epoch``)."""
        for s in self._senders:
            s.epoch_ns = int(epoch_ns)

    @property
    def sender_stats(self) -> List[Dict[str, int]]:
        return [dict(s.stats) for s in self._senders]

    def physical_tensions(self, ends_m, object_m, accel_mps2=None) -> CableTensions:
        """Equilibrium tensions (N) at robot ends (n,3) and object centre (3,) with its acceleration:
        ``mcss_core.statics.tensions`` (U T = m(v̇ − g)) over the taut cables (length ≥ L(1 − 1e-7)),
        0 N in slack ones; one taut cable carries u·f. Never clamped (the quasi-static plant's
        :meth:`~mcss_drivers.fake.quasi_static.QuasiStaticPlant.tensions`)."""
        return self._statics.tensions(ends_m, object_m, accel_mps2)

    def _reading(self, k: int, tension_n: float, defined: bool) -> Optional[TensionReading]:
        f = self._faults[k]
        if f.tension_silent:
            return None
        if not f.tension_stuck:
            self._stuck[k] = None
        if f.tension_stuck and (self._stuck[k] is not None or self._last[k] is not None):
            if self._stuck[k] is None:
                self._stuck[k] = self._last[k]
            value = self._stuck[k]
        elif f.tension_out_of_range:
            value = 1.5 * self.full_scale_n if f.tension_out_of_range_n is None else f.tension_out_of_range_n
        elif not defined:
            return TensionReading(0.0, TensionStatus.FAULT)
        else:
            std = math.hypot(self.noise_std_n, f.tension_noisy_std_n if f.tension_noisy else 0.0)
            value = float(tension_n) + (float(self._rngs[k].normal(0.0, std)) if std > 0.0 else 0.0)
        if f.tension_stuck and self._stuck[k] is None:
            self._stuck[k] = value
        self._last[k] = value
        status = TensionStatus.OK if abs(value) <= self.full_scale_n else TensionStatus.SATURATED
        return TensionReading(value, status)

    def measure(self, ends_m, object_m, accel_mps2=None) -> Tuple[Optional[TensionReading], ...]:
        """One reading per channel (None for a silent sensor)."""
        return self.readings_from(self.physical_tensions(ends_m, object_m, accel_mps2))

    def readings_from(self, tensions: CableTensions) -> Tuple[Optional[TensionReading], ...]:
        """Readings (noise and faults applied) of already computed physical tensions."""
        return tuple(self._reading(k, tensions.tensions_n[k], tensions.defined) for k in range(self.n_channels))

    def outgoing(self, t_s: float, tensions: CableTensions) -> List[Tuple[int, bytes]]:
        """(channel, frame) pairs due at ``t_s`` for the given physical tensions."""
        out: List[Tuple[int, bytes]] = []
        for k, s in enumerate(self._senders):
            out += [(k, d) for d in s.stream(t_s, lambda k=k: self._reading(k, tensions.tensions_n[k],
                                                                            tensions.defined))]
        return out
