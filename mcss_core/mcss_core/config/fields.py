"""The ConfigError and field-path machinery of the rig and scenario loaders.

Every error is a :class:`ConfigError` whose message reads ``"<file>: <field.path>: <problem>"``, e.g.
``"rig.yaml: robots[1].links_m[2]: must be > 0, got -1.0"``. When a dataclass is constructed directly (not
from a file) the ``<file>`` part is the class name. ``src`` is the file (or class) name, ``path`` the dotted
field path. Loading is strict: missing keys, unknown keys (typos), wrong types, booleans where numbers are
expected, non-finite numbers and values out of range are all errors; the number checks themselves are
:mod:`mcss_core.validation`'s, prefixed with the file and field path.
"""
from __future__ import annotations

import math
import numbers
from typing import Any, List, Mapping, Optional, Sequence

import numpy as np

from .. import validation
from ..geometry import Vec3

__all__ = ["ConfigError", "ROOT", "fail", "field_key", "field_index", "type_name", "check_mapping", "check_number",
           "check_sequence", "check_vec3", "check_string", "check_int", "json_normal"]

ROOT = "<root>"


class ConfigError(ValueError):
    """Invalid configuration. Message: ``"<file>: <field.path>: <problem>"``."""


def fail(src: str, path: str, problem: str) -> ConfigError:
    """The ConfigError ``"<src>: <path>: <problem>"`` (``<root>`` for an empty path)."""
    return ConfigError(f"{src}: {path or ROOT}: {problem}")


def field_key(path: str, key: str) -> str:
    """The path of mapping key ``key`` below ``path``."""
    return key if not path else f"{path}.{key}"


def field_index(path: str, i: int) -> str:
    """The path of list element ``i`` of ``path``."""
    return f"{path}[{i}]"


def type_name(value: Any) -> str:
    return type(value).__name__


def _checked(check, value: Any, src: str, path: str, *args, **kw):
    """``check(value, "<src>: <path>", ...)`` from :mod:`mcss_core.validation`, its ValueError as ConfigError."""
    try:
        return check(value, f"{src}: {path or ROOT}", *args, **kw)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def check_mapping(value: Any, src: str, path: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    """``value`` if it is a mapping with string keys, all ``required`` keys and no keys beyond ``optional``."""
    if not isinstance(value, Mapping):
        raise fail(src, path, f"expected a mapping, got {type_name(value)}")
    allowed = list(required) + list(optional)
    for k in value:
        if not isinstance(k, str):
            raise fail(src, path, f"keys must be strings, got {k!r}")
        if k not in allowed:
            raise fail(src, field_key(path, k), f"unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in value:
            raise fail(src, field_key(path, k), "missing required key")
    return value


def check_number(value: Any, src: str, path: str, *, gt: Optional[float] = None, ge: Optional[float] = None) -> float:
    """A real number (not a bool, not a string) as a finite float within the bounds."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise fail(src, path, f"expected a number, got {type_name(value)} {value!r}")
    return _checked(validation.number, value, src, path, gt=gt, ge=ge)


def check_sequence(value: Any, src: str, path: str, length: Optional[int] = None) -> List[Any]:
    """``value`` as a list (a list, tuple or numpy array; not a string), of ``length`` elements if given."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise fail(src, path, f"expected a list, got {type_name(value)}")
    if length is not None and len(value) != length:
        raise fail(src, path, f"expected {length} elements, got {len(value)}")
    return list(value)


def check_vec3(value: Any, src: str, path: str, *, gt: Optional[float] = None) -> Vec3:
    """Three numbers (each checked by :func:`check_number`) as a tuple of floats."""
    items = check_sequence(value, src, path, 3)
    out = tuple(check_number(v, src, field_index(path, i), gt=gt) for i, v in enumerate(items))
    return out  # type: ignore[return-value]


def check_string(value: Any, src: str, path: str, choices: Optional[Sequence[str]] = None) -> str:
    """A string: one of ``choices`` if given, else non-empty."""
    if not isinstance(value, str):
        raise fail(src, path, f"expected a string, got {type_name(value)} {value!r}")
    if choices is not None:
        return _checked(validation.one_of, value, src, path, choices)
    if not value.strip():
        raise fail(src, path, "must be a non-empty string")
    return value


def check_int(value: Any, src: str, path: str, *, ge: Optional[int] = None) -> int:
    """An integer (not a bool) >= ``ge`` if given."""
    return _checked(validation.integer, value, src, path, ge=ge)


def json_normal(value: Any, src: str, path: str) -> Any:
    """Deep copy of JSON-compatible metadata (tuples -> lists); rejects other types and non-finite floats."""
    if value is None or isinstance(value, (str, bool)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        x = float(value)
        if not math.isfinite(x):
            raise fail(src, path, f"must be finite, got {x!r}")
        return x
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise fail(src, path, f"keys must be strings, got {k!r}")
            out[k] = json_normal(v, src, field_key(path, k))
        return out
    if isinstance(value, (list, tuple)):
        return [json_normal(v, src, field_index(path, i)) for i, v in enumerate(value)]
    raise fail(src, path, f"unsupported metadata type {type_name(value)}")
