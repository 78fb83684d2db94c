"""Checks of frozen parameter dataclasses with :mod:`mcss_core.validation` (IDWA, DWA, tracker).

:func:`check_fields` replaces named fields by their checked, converted values; :func:`check_whole_steps`
checks that a duration is a whole number of time steps. Errors are the validators' ValueErrors, which
name the field.
"""
from __future__ import annotations

from typing import Callable, Iterable

__all__ = ["check_fields", "check_whole_steps"]


def check_fields(obj, names: Iterable[str], check: Callable, **bounds) -> None:
    """Replace each named field of the frozen dataclass ``obj`` by ``check(value, name, **bounds)``
    (a :mod:`mcss_core.validation` function: the checked, converted value or a ValueError naming it)."""
    for name in names:
        object.__setattr__(obj, name, check(getattr(obj, name), name, **bounds))


def check_whole_steps(span_s: float, dt_s: float, field: str) -> None:
    """``span_s`` must be a whole number of ``dt_s`` steps (within 1e-6 of a step)."""
    steps = span_s / dt_s
    if abs(steps - round(steps)) > 1e-6:
        raise ValueError(f"{field}: must be a whole number of dt_s steps, got {span_s} / {dt_s}")
