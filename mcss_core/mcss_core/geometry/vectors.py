"""Small vector helpers of the per-step code (no validation: callers pass float arrays)."""
from __future__ import annotations

import numpy as np

__all__ = ["cross3"]


def cross3(a, b) -> np.ndarray:
    """a × b over the last axis (length 3), broadcast like ``np.cross`` but without its axis shuffling:
    on the few-vector arrays of the per-step code (the fake rig's statics at 100 Hz) np.cross cost
    about 0.18 ms a call, this a tenth of it."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)
