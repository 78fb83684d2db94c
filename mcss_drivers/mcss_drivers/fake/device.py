"""Device plumbing of the emulator: the frame stream of one emitting device (numbering, rate schedule,
network faults) and the base of the emulated devices that own one. Every frame is encoded with
:mod:`mcss_drivers.protocol`. Pure: numpy and mcss_core only; randomness only from the injected Generator.
"""
from __future__ import annotations

import math
from collections import Counter, deque
from typing import Callable, Deque, Dict, List, Optional, Tuple

import numpy as np

from mcss_core import validation as val

from ..protocol import SEQUENCE_MODULUS, Message, encode_frame
from .faults import FaultSwitches, checked_faults

__all__ = ["TIME_EPS_S", "FrameSender", "StreamingDevice"]

#: s; emulator times this close count as equal (emission slots, late deliveries, the rig's clock)
TIME_EPS_S = 1e-9


class FrameSender:
    """Frame numbering, rate schedule and network faults of one emitting device."""

    def __init__(self, device_id: int, rate_hz: float, rng: np.random.Generator, *, key: Optional[bytes] = None,
                 epoch_ns: int = 0, late_capacity: int = 1024):
        self.device_id = val.integer(device_id, "device_id", ge=0, le=255)
        self.period_s = 1.0 / val.positive(rate_hz, "rate_hz")
        self.rng = rng
        self.key = key
        self.epoch_ns = int(epoch_ns)
        self.sequence = 0
        self._slot = 0  # index of the next emission slot (slot k is due at k · period)
        self._late: Deque[Tuple[float, bytes]] = deque()
        self._late_capacity = int(late_capacity)
        self.stats: Counter = Counter()

    def due(self, t_s: float) -> bool:
        """True (once) when an emission slot has come; missed slots are skipped, not burst."""
        if t_s + TIME_EPS_S < self._slot * self.period_s:
            return False
        self._slot = int(math.floor(t_s / self.period_s + TIME_EPS_S)) + 1
        return True

    def encode(self, message: Message, t_s: float) -> bytes:
        ts = self.epoch_ns + int(round(max(t_s, 0.0) * 1e9))
        data = encode_frame(message, device_id=self.device_id, sequence=self.sequence, timestamp_ns=ts,
                            key=self.key)
        self.sequence = (self.sequence + 1) % SEQUENCE_MODULUS
        return data

    def send(self, message: Message, t_s: float, *, drop_fraction: float = 0.0, late_s: float = 0.0) -> List[bytes]:
        """Frames to deliver now for ``message`` (none when dropped or delayed)."""
        data = self.encode(message, t_s)
        self.stats["emitted"] += 1
        if drop_fraction > 0.0 and self.rng.random() < drop_fraction:
            self.stats["dropped"] += 1
            return []
        if late_s > 0.0:
            if len(self._late) >= self._late_capacity:
                self._late.popleft()
                self.stats["late_overflow"] += 1
            self._late.append((t_s + late_s, data))
            self.stats["delayed"] += 1
            return []
        self.stats["delivered"] += 1
        return [data]

    def release(self, t_s: float) -> List[bytes]:
        """Late frames whose delivery time has come (in emission order)."""
        out = []
        while self._late and self._late[0][0] <= t_s + TIME_EPS_S:
            out.append(self._late.popleft()[1])
        self.stats["delivered"] += len(out)
        return out

    def stream(self, t_s: float, message: Callable[[], Optional[Message]], *, silent: bool = False,
               drop_fraction: float = 0.0, late_s: float = 0.0) -> List[bytes]:
        """The frames of the stream at ``t_s``: late frames whose time has come, then, when an emission
        slot has come, the frame of ``message()`` (made only then; none, counted as ``silenced``, when
        ``silent`` or when ``message()`` is None)."""
        out = self.release(t_s)
        if self.due(t_s):
            m = None if silent else message()
            if m is None:
                self.stats["silenced"] += 1
            else:
                out += self.send(m, t_s, drop_fraction=drop_fraction, late_s=late_s)
        return out

    @property
    def pending_late(self) -> int:
        return len(self._late)


class StreamingDevice:
    """An emulated device with one outgoing frame stream (device id ``device_id`` at ``rate_hz``) and
    fault switches (``faults``, replaced by :meth:`set_faults`)."""

    def __init__(self, device_id: int, rate_hz: float, rng: np.random.Generator, *, key: Optional[bytes] = None,
                 faults: Optional[FaultSwitches] = None, epoch_ns: int = 0, late_queue_capacity: int = 1024):
        self._rng = val.rng(rng)
        self._sender = FrameSender(device_id, rate_hz, self._rng, key=key, epoch_ns=epoch_ns,
                                   late_capacity=late_queue_capacity)
        self.set_faults(FaultSwitches() if faults is None else faults)

    @property
    def sender_stats(self) -> Dict[str, int]:
        """Outgoing frame counters: emitted, delivered, dropped, delayed, silenced, late_overflow."""
        return dict(self._sender.stats)

    def set_faults(self, faults: FaultSwitches) -> None:
        self.faults = checked_faults(faults)

    def set_stamp_epoch(self, epoch_ns: int) -> None:
        """Frames are stamped ``epoch_ns`` + emulator time from now on (see ``FakeRig.set_stamp_epoch``)."""
        self._sender.epoch_ns = int(epoch_ns)
