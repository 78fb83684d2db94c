"""Reading and writing the rig and scenario documents: YAML (``.yaml``/``.yml``) or JSON (``.json``), chosen by
the extension. Reading is strict (duplicate keys and non-finite JSON constants are errors, reported as
:class:`~mcss_core.config.fields.ConfigError` ``"<file>: <root>: ..."``); JSON is written pretty with
coordinate lists on one line."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Tuple

import yaml

from .fields import ROOT, ConfigError

__all__ = ["EXTENSIONS", "read_document", "pretty_json"]

EXTENSIONS = (".yaml", ".yml", ".json")


class _StrictYamlLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys."""


def _construct_strict_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    out = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            dup = key in out
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, f"unhashable key {key!r}", key_node.start_mark)
        if dup:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        out[key] = loader.construct_object(value_node, deep=deep)
    return out


_StrictYamlLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_strict_mapping)


def _json_pairs(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def _reject_constant(name: str):
    raise ValueError(f"non-finite number {name} is not allowed")


def read_document(path: Path) -> Tuple[Any, str]:
    src = str(path)
    ext = path.suffix.lower()
    if ext not in EXTENSIONS:
        raise ConfigError(f"{src}: {ROOT}: unsupported file extension {path.suffix!r} "
                          f"(use {', '.join(EXTENSIONS)})")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{src}: {ROOT}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{src}: {ROOT}: cannot read file: {exc}") from None
    if ext == ".json":
        try:
            raw = json.loads(text, object_pairs_hook=_json_pairs, parse_constant=_reject_constant)
        except ValueError as exc:
            raise ConfigError(f"{src}: {ROOT}: invalid JSON: {exc}") from None
    else:
        try:
            raw = yaml.load(text, Loader=_StrictYamlLoader)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{src}: {ROOT}: invalid YAML: {' '.join(str(exc).split())}") from None
    return raw, src


def pretty_json(value: Any, level: int = 0) -> str:
    """JSON with 2-space indentation; lists of scalars (coordinates) stay on one line."""
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k, ensure_ascii=False)}: {pretty_json(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, (list, tuple)):
        if not value:
            return "[]"
        if all(not isinstance(v, (Mapping, list, tuple)) for v in value):
            return "[" + ", ".join(pretty_json(v, level + 1) for v in value) + "]"
        return "[\n" + ",\n".join(inner + pretty_json(v, level + 1) for v in value) + "\n" + pad + "]"
    return json.dumps(value, ensure_ascii=False, allow_nan=False)
