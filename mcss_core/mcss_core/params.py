"""Node parameters as data: one :class:`ParamSpec` per parameter (name, type, default, description,
range), the single definition every node declares from and ``config/mcss.yaml`` is checked against.

Pure (no ROS import): the rclpy side (declaring a spec with its descriptor and range) lives with the
nodes; ``mcss bringup``, the launch file and the fake rig read the same specs. Errors are
:class:`ParameterError` naming the parameter and the problem.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

__all__ = ["ParameterError", "ParamSpec", "PARAM_KINDS", "WORLD_PARAMS", "field_spec", "specs_by_name",
           "dataclass_values", "load_graph_scenario"]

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


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, numbers.Integral):
        return "int"
    if isinstance(value, numbers.Real):
        return "float"
    if isinstance(value, str):
        return "string"
    raise ValueError(f"no parameter kind for a default of type {type(value).__name__}")


def field_spec(cls: type, name: str, description: str, min_value: Optional[float] = None,
               max_value: Optional[float] = None, *, kind: Optional[str] = None) -> ParamSpec:
    """The spec of a parameter that is a field of the pure settings dataclass ``cls``: its default is the
    field's default, so the dataclass stays the one definition of the value (the node declares it, and
    mcss.yaml is checked against it)."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if name not in fields:
        raise ValueError(f"{cls.__name__} has no field {name!r}")
    default = fields[name].default
    if default is dataclasses.MISSING:
        raise ValueError(f"{cls.__name__}.{name} has no default")
    return ParamSpec(name, kind or _kind_of(default), default, description, min_value, max_value)


def specs_by_name(specs: Sequence[ParamSpec]) -> Dict[str, ParamSpec]:
    """{name: spec}; a name declared twice is an error (one definition per parameter)."""
    out: Dict[str, ParamSpec] = {}
    for s in specs:
        if s.name in out:
            raise ValueError(f"parameter {s.name} is declared twice")
        out[s.name] = s
    return out


def dataclass_values(cls: type, values: Mapping[str, Any]) -> Dict[str, Any]:
    """The entries of ``values`` that are fields of ``cls`` (to build the settings dataclass from the
    declared parameters)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in values.items() if k in names}


#: the parameters every node of the graph declares: which scenario and rig it runs on
WORLD_PARAMS: Tuple[ParamSpec, ...] = (
    ParamSpec("scenario", "string", "scenario1", "shipped scenario name or a scenario file path"),
    ParamSpec("rig", "string", "", "'' = the scenario's own rig; else a shipped rig name or a rig file path"),
)


def load_graph_scenario(scenario: str, rig: str = ""):
    """The scenario named by the ``scenario`` parameter, with the rig of the ``rig`` parameter when it is
    not empty (every node and the fake rig load their world this way). Raises :class:`ParameterError`
    naming the parameter."""
    from mcss_core.config import ConfigError, load_rig, load_scenario

    try:
        sc = load_scenario(scenario)
    except (ConfigError, OSError, ValueError) as exc:
        raise ParameterError(f"parameter scenario: cannot load {scenario!r}: {exc}") from None
    if rig:
        try:
            rig_cfg = load_rig(rig)
        except (ConfigError, OSError, ValueError) as exc:
            raise ParameterError(f"parameter rig: cannot load {rig!r}: {exc}") from None
        try:
            sc = dataclasses.replace(sc, rig=rig_cfg, rig_ref=rig)
        except (ConfigError, ValueError) as exc:
            raise ParameterError(f"parameter rig: {rig!r} does not fit scenario {sc.name!r}: {exc}") from None
    return sc
