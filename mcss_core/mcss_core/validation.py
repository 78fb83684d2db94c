"""Scalar input checks shared by the pure modules: errors name the field and the problem."""
from __future__ import annotations

import math


def positive(value, field: str) -> float:
    """`value` as a float that is finite and > 0, else ValueError naming `field`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a positive number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{field}: expected a positive finite number, got {value!r}")
    return v


def non_negative(value, field: str) -> float:
    """`value` as a float that is finite and >= 0, else ValueError naming `field`."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a non-negative number, got {value!r}") from None
    if not math.isfinite(v) or v < 0.0:
        raise ValueError(f"{field}: expected a non-negative finite number, got {value!r}")
    return v
