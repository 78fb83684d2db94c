"""Input checks shared by every MCSS module: each returns the checked value or raises ``ValueError``
whose message starts with the field's name and says what is wrong (``"links_m[2]: must be > 0, got -1"``).

One place for "finite, positive, in range, of this shape": modules do not keep private copies. A module
that needs another exception type (``ConfigError``, ``DriverConfigError``) catches ``ValueError`` and
re-raises with its own prefix. Pure: the standard library and numpy.
"""
from __future__ import annotations

import math
from typing import Any, Iterable, Optional, Sequence, Tuple

import numpy as np

__all__ = ["number", "positive", "non_negative", "integer", "boolean", "one_of", "array", "vector3",
           "finite_array", "fraction", "rng"]


def _bound_text(gt, ge, lt, le) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt}")
    if ge is not None:
        parts.append(f">= {ge}")
    if lt is not None:
        parts.append(f"< {lt}")
    if le is not None:
        parts.append(f"<= {le}")
    return " and ".join(parts)


def number(value: Any, field: str, *, gt: Optional[float] = None, ge: Optional[float] = None,
           lt: Optional[float] = None, le: Optional[float] = None) -> float:
    """``value`` as a finite float within the given bounds (a bool is not a number)."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{field}: expected a number, got bool {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{field}: must be finite, got {value!r}")
    if (gt is not None and not v > gt) or (ge is not None and not v >= ge) or \
            (lt is not None and not v < lt) or (le is not None and not v <= le):
        raise ValueError(f"{field}: must be {_bound_text(gt, ge, lt, le)}, got {value!r}")
    return v


def positive(value: Any, field: str) -> float:
    """A finite float > 0."""
    return number(value, field, gt=0.0)


def non_negative(value: Any, field: str) -> float:
    """A finite float >= 0."""
    return number(value, field, ge=0.0)


def fraction(value: Any, field: str) -> float:
    """A finite float in [0, 1]."""
    return number(value, field, ge=0.0, le=1.0)


def integer(value: Any, field: str, *, ge: Optional[int] = None, le: Optional[int] = None) -> int:
    """An int (numpy integers accepted, bools and floats refused) within the given bounds."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{field}: expected an integer, got {type(value).__name__} {value!r}")
    v = int(value)
    if (ge is not None and v < ge) or (le is not None and v > le):
        raise ValueError(f"{field}: must be {_bound_text(None, ge, None, le)}, got {v!r}")
    return v


def boolean(value: Any, field: str) -> bool:
    """A bool (or numpy bool); anything else is refused, 0 and 1 included."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{field}: expected a bool, got {type(value).__name__} {value!r}")
    return bool(value)


def one_of(value: Any, field: str, choices: Iterable[Any]) -> Any:
    """``value`` if it is one of ``choices``."""
    options = tuple(choices)
    if value not in options:
        raise ValueError(f"{field}: must be one of {', '.join(map(str, options))}, got {value!r}")
    return value


def array(value: Any, field: str, shape: Optional[Sequence[Optional[int]]] = None, *,
          finite: bool = True) -> np.ndarray:
    """``value`` as a new float array; ``shape`` entries of None match any size. Non-finite entries are
    refused unless ``finite`` is False."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        want = "" if shape is None else f" of shape {_shape_text(shape)}"
        raise ValueError(f"{field}: expected a numeric array{want}, got {value!r}") from None
    if shape is not None and (a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape))):
        raise ValueError(f"{field}: expected shape {_shape_text(shape)}, got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        where = "" if a.ndim == 0 else "[" + ", ".join(str(int(i)) for i in bad) + "]"
        raise ValueError(f"{field}{where}: must be finite")
    return a


def finite_array(value: Any, field: str, shape: Optional[Sequence[Optional[int]]] = None) -> np.ndarray:
    """Alias of :func:`array` with finite entries (the default), for readability at call sites."""
    return array(value, field, shape)


def vector3(value: Any, field: str) -> np.ndarray:
    """Three finite numbers as a new float array of shape (3,)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected 3 numbers, got {value!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{field}: expected 3 numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{field}[{int(np.argmax(~np.isfinite(a)))}]: must be finite, got {a.tolist()}")
    return a


def rng(value: Any, field: str = "rng") -> np.random.Generator:
    """A ``numpy.random.Generator`` (the only source of randomness the modules accept)."""
    if not isinstance(value, np.random.Generator):
        raise ValueError(f"{field}: expected a numpy.random.Generator, got {type(value).__name__}")
    return value


def _shape_text(shape: Sequence[Optional[int]]) -> str:
    dims: Tuple[str, ...] = tuple("n" if s is None else str(s) for s in shape)
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"
