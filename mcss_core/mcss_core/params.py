"""Node parameters as data: one :class:`ParamSpec` per parameter (name, type, default, description,
range), the single definition every node declares from and ``config/mcss.yaml`` is checked against.

Pure (no ROS import): the rclpy side (declaring a spec with its descriptor and range) lives with the
nodes; ``mcss bringup``, the launch file and the fake rig read the same specs. Errors are
:class:`ParameterError` naming the parameter and the problem.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Optional

__all__ = ["ParameterError", "ParamSpec", "PARAM_KINDS"]

#: the parameter types a spec may have (ROS parameter types of the same names)
PARAM_KINDS = ("string", "int", "float", "bool")


class ParameterError(ValueError):
    """A parameter (or the file it names) that a node cannot start with; the message names it."""


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: name, type (one of :data:`PARAM_KINDS`), default, description and an
    inclusive numeric range (``min_value``/``max_value``; None = unbounded)."""

    name: str
    kind: str
    default: Any
    description: str
    min_value: Optional[float] = None
    max_value: Optional[float] = None

    def __post_init__(self) -> None:
        if self.kind not in PARAM_KINDS:
            raise ValueError(f"ParamSpec.kind: expected one of {', '.join(PARAM_KINDS)}, got {self.kind!r}")
        self.check(self.default)

    def check(self, value: Any) -> Any:
        """``value`` as this parameter's type (an int is accepted for a float), or
        :class:`ParameterError` naming the parameter and the problem."""
        name = self.name
        if self.kind == "string":
            if not isinstance(value, str):
                raise ParameterError(f"parameter {name}: expected a string, got {type(value).__name__} {value!r}")
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f"parameter {name}: expected true or false, got {type(value).__name__} "
                                     f"{value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ParameterError(f"parameter {name}: expected {'an integer' if self.kind == 'int' else 'a number'}"
                                 f", got {type(value).__name__} {value!r}")
        if self.kind == "int":
            if not isinstance(value, numbers.Integral):
                raise ParameterError(f"parameter {name}: expected an integer, got {value!r}")
            v: Any = int(value)
        else:
            v = float(value)
            if not math.isfinite(v):
                raise ParameterError(f"parameter {name}: must be finite, got {v!r}")
        if (self.min_value is not None and v < self.min_value) or (self.max_value is not None and v > self.max_value):
            lo = "-inf" if self.min_value is None else f"{self.min_value:g}"
            hi = "inf" if self.max_value is None else f"{self.max_value:g}"
            raise ParameterError(f"parameter {name}: must be in [{lo}, {hi}], got {v!r}")
        return v

    def help_line(self) -> str:
        rng = ""
        if self.min_value is not None or self.max_value is not None:
            lo = "-inf" if self.min_value is None else f"{self.min_value:g}"
            hi = "inf" if self.max_value is None else f"{self.max_value:g}"
            rng = f", range [{lo}, {hi}]"
        return f"  {self.name} ({self.kind}, default {self.default!r}{rng}): {self.description}"
