"""Link quality of a device's frame stream: loss from sequence gaps and extra delay from the device's
stamps, measured on what arrives (no clock sync needed); the motion-card driver reports it for the
supervisor (architecture §3). Pure: numpy and mcss_core only.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Deque, Optional, Tuple

import numpy as np

from mcss_core import validation as val

from ..protocol import SEQUENCE_MODULUS

__all__ = ["LinkQuality", "LinkMonitor"]


@dataclass(frozen=True)
class LinkQuality:
    """What :class:`LinkMonitor` measured (see there); NaN where there is not enough data yet."""

    window_s: float
    loss_fraction: float
    frames_expected: int
    frames_received: int
    delay_s: float


class LinkMonitor:
    """Loss and extra delay of a device's frame stream, from what arrives (no clock sync needed).

    * Loss: the device numbers its frames, so the frames it sent in the last ``window_s`` are the span
      of the sequence numbers received in it (u32 wrap handled); loss = 1 − received / expected, NaN
      while fewer than ``min_expected`` are expected. A sequence that jumps back by more than a window
      (the device restarted) starts the count afresh.
    * Delay: offset = receive wall time − the device's stamp (any constant clock offset cancels); the
      extra delay is the median offset over the last ``recent_s`` minus the smallest over the last
      ``baseline_s`` (network jitter only ever adds, so the minimum is the undelayed path). A link that
      is late from the very first frame cannot be told from a clock offset: it reads 0.
    """

    def __init__(self, window_s: float = 2.0, baseline_s: float = 30.0, recent_s: float = 0.5,
                 min_expected: int = 10):
        self.window_s = val.positive(window_s, "window_s")
        self.baseline_s = val.positive(baseline_s, "baseline_s")
        self.recent_s = val.positive(recent_s, "recent_s")
        self.min_expected = int(min_expected)
        self._seqs: Deque[Tuple[float, int]] = deque()  # (t, unwrapped sequence)
        self._offsets: Deque[Tuple[float, float]] = deque()  # (t, offset s)
        self._last_raw: Optional[int] = None
        self._unwrapped = 0

    def observe(self, now_s: float, sequence: int, offset_s: Optional[float] = None) -> None:
        """An accepted frame with ``sequence`` at ``now_s`` (monotonic), with its clock offset if known."""
        t = float(now_s)
        seq = int(sequence) % SEQUENCE_MODULUS
        if self._last_raw is None:
            self._unwrapped = seq
        else:
            d = (seq - self._last_raw) % SEQUENCE_MODULUS
            if d >= SEQUENCE_MODULUS // 2:
                d -= SEQUENCE_MODULUS  # behind (a late frame) or a restart
            if d < -max(self.min_expected, len(self._seqs)) - 64:
                self._seqs.clear()  # restarted device: a new numbering
            self._unwrapped += d
        self._last_raw = seq
        self._seqs.append((t, self._unwrapped))
        if offset_s is not None and math.isfinite(offset_s):
            self._offsets.append((t, float(offset_s)))
        self._trim(t)

    def _trim(self, t: float) -> None:
        while self._seqs and self._seqs[0][0] < t - self.window_s:
            self._seqs.popleft()
        while self._offsets and self._offsets[0][0] < t - self.baseline_s:
            self._offsets.popleft()

    def quality(self, now_s: float) -> LinkQuality:
        t = float(now_s)
        self._trim(t)
        if self._seqs:
            s = np.array([q for _, q in self._seqs])
            expected = int(s.max() - s.min() + 1)
            received = int(np.unique(s).size)
        else:
            expected = received = 0
        loss = 1.0 - received / expected if expected >= self.min_expected else math.nan
        recent = [o for (ti, o) in self._offsets if ti >= t - self.recent_s]
        delay = float(np.median(recent)) - min(o for _, o in self._offsets) if recent else math.nan
        return LinkQuality(self.window_s, loss, expected, received, delay)
