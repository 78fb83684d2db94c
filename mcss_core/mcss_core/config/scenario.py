"""Scenario configuration (spec §3.1 workspace, §10.2–§10.3 and §10.6–§10.7 scenarios): the workspace box,
the frozen :class:`Scenario`, the scenario-file mapping, its loader and writer.

Scenario file keys::

    name: str
    description: str                     # optional
    rig: <shipped rig name> | <path relative to the scenario file (.yaml/.yml/.json)>
    seed: int >= 0 | null                # optional
    workspace: {min: [x, y, z], max: [x, y, z]}      # min < max on every axis
    start: [x, y, z]                     # inside the workspace
    goal: [x, y, z]                      # inside the workspace
    static_obstacles:                    # list, may be empty
      - {type: sphere, center: [..], radius: r}
      - {type: cylinder, base_center: [..], radius: r, height: h}     # vertical axis, bottom centre (Table 1)
      - {type: cuboid, center: [..], size: [c1, c2, c3]}             # axis-aligned
    dynamic_obstacles:                   # list, may be empty
      - {type: sphere, radius: r, from: [..], to: [..], speed: v >= 0, id: str (optional),
         motion: stop | ping_pong (optional, default stop)}
        # cylinder: radius, height; cuboid: size.  from/to are the shape's reference point (§3.4):
        # the centre (sphere, cuboid) or the bottom centre (cylinder).
    generator: {...}                     # optional, free-form metadata written by mcss_core.generator
                                         # (seed, parameters, A* length). Informational; not interpreted.

A start or goal inside an obstacle is *not* a configuration error: planners report START_OCCUPIED /
GOAL_OCCUPIED. Obstacles are not required to lie inside the workspace.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import numpy as np
import yaml

from ..geometry import Shape, Vec3
from .documents import EXTENSIONS, pretty_json, read_document
from .fields import (ROOT, ConfigError, check_int, check_mapping, check_sequence, check_string, check_vec3, fail,
                     field_index, field_key, json_normal, type_name)
from .obstacles import DynamicObstacle, dynamic_from_raw, dynamic_to_dict
from .rig import RigConfig, load_rig
from .shapes import check_shape, shape_to_dict, static_shape_from_raw
from .shipped import is_bare_name, list_rigs, resolve_name_or_path, shipped_rig_path

__all__ = ["Workspace", "Scenario", "scenario_from_dict", "load_scenario", "scenario_to_dict", "dump_scenario_text",
           "save_scenario"]


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned workspace box Ω = [min, max] (§3.1; origin-centred in x, y per §1.2)."""

    min_m: Vec3
    max_m: Vec3

    def __post_init__(self) -> None:
        src = type(self).__name__
        lo = check_vec3(self.min_m, src, "min_m")
        hi = check_vec3(self.max_m, src, "max_m")
        _check_min_max(lo, hi, src, "")
        object.__setattr__(self, "min_m", lo)
        object.__setattr__(self, "max_m", hi)

    @property
    def size_m(self) -> np.ndarray:
        return np.asarray(self.max_m) - np.asarray(self.min_m)

    @property
    def center_m(self) -> np.ndarray:
        return 0.5 * (np.asarray(self.max_m) + np.asarray(self.min_m))

    def contains(self, points) -> np.ndarray:
        """Boolean array (...) — True where a point of shape (..., 3) lies in the closed box."""
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points: expected shape (..., 3), got {p.shape}")
        return np.all((p >= np.asarray(self.min_m)) & (p <= np.asarray(self.max_m)), axis=-1)


def _check_min_max(lo: Vec3, hi: Vec3, src: str, path: str) -> None:
    for i in range(3):
        if not lo[i] < hi[i]:
            raise fail(src, field_index(field_key(path, "min"), i) if path else f"min_m[{i}]",
                       f"must be < max ({hi[i]!r}), got {lo[i]!r}")


@dataclass(frozen=True)
class Scenario:
    """A planning scenario: rig, workspace Ω, start q_s, goal q_e, static and dynamic obstacles.

    ``rig_ref`` is how the scenario file names its rig: a shipped rig name, or (for a rig loaded from a
    path) the absolute path of that rig file. ``generator`` is free-form metadata recorded by
    :mod:`mcss_core.generator` (None if absent). A start/goal inside an obstacle is allowed (planners
    report START_OCCUPIED / GOAL_OCCUPIED); start and goal must be inside the workspace.
    """

    name: str
    rig: RigConfig
    rig_ref: str
    workspace: Workspace
    start_m: Vec3
    goal_m: Vec3
    static_obstacles: Tuple[Shape, ...]
    dynamic_obstacles: Tuple[DynamicObstacle, ...]
    seed: Optional[int] = None
    description: str = ""
    generator: Optional[Dict[str, Any]] = field(default=None, compare=True)

    def __post_init__(self) -> None:
        src = type(self).__name__
        object.__setattr__(self, "name", check_string(self.name, src, "name"))
        if not isinstance(self.rig, RigConfig):
            raise fail(src, "rig", f"expected RigConfig, got {type_name(self.rig)}")
        object.__setattr__(self, "rig_ref", check_string(self.rig_ref, src, "rig_ref"))
        if not isinstance(self.workspace, Workspace):
            raise fail(src, "workspace", f"expected Workspace, got {type_name(self.workspace)}")
        for key in ("start_m", "goal_m"):
            p = check_vec3(getattr(self, key), src, key)
            if not bool(self.workspace.contains(np.asarray(p))):
                raise fail(src, key, f"{p} lies outside the workspace {self.workspace.min_m}..{self.workspace.max_m}")
            object.__setattr__(self, key, p)
        statics = check_sequence(self.static_obstacles, src, "static_obstacles")
        object.__setattr__(self, "static_obstacles", tuple(check_shape(s, src, field_index("static_obstacles", i))
                                                           for i, s in enumerate(statics)))
        dyn = check_sequence(self.dynamic_obstacles, src, "dynamic_obstacles")
        seen: Dict[str, int] = {}
        for i, d in enumerate(dyn):
            if not isinstance(d, DynamicObstacle):
                raise fail(src, field_index("dynamic_obstacles", i), f"expected DynamicObstacle, got {type_name(d)}")
            if d.id in seen:
                raise fail(src, field_key(field_index("dynamic_obstacles", i), "id"),
                           f"duplicate id {d.id!r} (also dynamic_obstacles[{seen[d.id]}])")
            seen[d.id] = i
        object.__setattr__(self, "dynamic_obstacles", tuple(dyn))
        if self.seed is not None:
            object.__setattr__(self, "seed", check_int(self.seed, src, "seed", ge=0))
        if not isinstance(self.description, str):
            raise fail(src, "description", f"expected a string, got {type_name(self.description)}")
        if self.generator is not None:
            if not isinstance(self.generator, Mapping):
                raise fail(src, "generator", f"expected a mapping, got {type_name(self.generator)}")
            object.__setattr__(self, "generator", json_normal(self.generator, src, "generator"))

    @property
    def object_clearance_m(self) -> float:
        """Payload D_C of this scenario's rig (bounding radius + safety margin, §3.2)."""
        return self.rig.object_clearance_m

    def dynamic_shapes_at(self, t: float) -> Tuple[Shape, ...]:
        """Every dynamic obstacle placed at time t."""
        return tuple(d.shape_at(t) for d in self.dynamic_obstacles)


_SCENARIO_REQUIRED = ("name", "rig", "workspace", "start", "goal", "static_obstacles", "dynamic_obstacles")
_SCENARIO_OPTIONAL = ("description", "seed", "generator")


def scenario_from_dict(raw: Any, source: str = "<dict>", base_dir: Union[str, os.PathLike, None] = None) -> Scenario:
    """Build a :class:`Scenario` from the scenario-file mapping.

    A rig given as a path is resolved relative to ``base_dir`` (the scenario file's directory; default the
    current directory). ``source`` names the file in error messages.
    """
    src = source
    check_mapping(raw, src, "", _SCENARIO_REQUIRED, _SCENARIO_OPTIONAL)
    name = check_string(raw["name"], src, "name")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise fail(src, "description", f"expected a string, got {type_name(description)}")
    seed = raw.get("seed")
    if seed is not None:
        seed = check_int(seed, src, "seed", ge=0)
    ref = check_string(raw["rig"], src, "rig")
    if is_bare_name(ref):
        if ref not in list_rigs():
            raise fail(src, "rig", f"unknown shipped rig {ref!r} (shipped: {', '.join(list_rigs())}; "
                                   f"a path needs a {'/'.join(EXTENSIONS)} extension)")
        rig_path = shipped_rig_path(ref)
        rig_ref = ref
    else:
        p = Path(ref)
        if not p.is_absolute():
            p = Path(base_dir if base_dir is not None else os.getcwd()) / p
        rig_path = Path(os.path.abspath(p))
        rig_ref = str(rig_path)
    try:
        rig = load_rig(rig_path)
    except ConfigError as exc:
        raise fail(src, "rig", f"cannot load rig {ref!r}: {exc}") from None
    ws = check_mapping(raw["workspace"], src, "workspace", ("min", "max"))
    lo = check_vec3(ws["min"], src, "workspace.min")
    hi = check_vec3(ws["max"], src, "workspace.max")
    _check_min_max(lo, hi, src, "workspace")
    workspace = Workspace(lo, hi)
    points = {}
    for key in ("start", "goal"):
        p3 = check_vec3(raw[key], src, key)
        if not bool(workspace.contains(np.asarray(p3))):
            raise fail(src, key, f"{list(p3)} lies outside the workspace {list(lo)}..{list(hi)}")
        points[key] = p3
    statics = tuple(static_shape_from_raw(s, src, field_index("static_obstacles", i))
                    for i, s in enumerate(check_sequence(raw["static_obstacles"], src, "static_obstacles")))
    dyn_raw = check_sequence(raw["dynamic_obstacles"], src, "dynamic_obstacles")
    dyn = []
    seen: Dict[str, int] = {}
    for i, d in enumerate(dyn_raw):
        p = field_index("dynamic_obstacles", i)
        obst = dynamic_from_raw(d, src, p, i)
        if obst.id in seen:
            raise fail(src, field_key(p, "id"), f"duplicate id {obst.id!r} (also dynamic_obstacles[{seen[obst.id]}])")
        seen[obst.id] = i
        dyn.append(obst)
    generator = raw.get("generator")
    if generator is not None:
        if not isinstance(generator, Mapping):
            raise fail(src, "generator", f"expected a mapping, got {type_name(generator)}")
        generator = json_normal(generator, src, "generator")
    return Scenario(name, rig, rig_ref, workspace, points["start"], points["goal"], statics, tuple(dyn),
                    seed, description, generator)


def load_scenario(name_or_path: Union[str, os.PathLike]) -> Scenario:
    """Load a shipped scenario by name (scenario1..scenario6, env_8x8x9, env_10x10x9, lab) or a file."""
    path = resolve_name_or_path(name_or_path, "scenarios")
    raw, src = read_document(path)
    return scenario_from_dict(raw, src, path.resolve().parent)


def scenario_to_dict(scenario: Scenario, *, rig_ref: Optional[str] = None) -> Dict[str, Any]:
    """Scenario-file mapping (stable key order) that :func:`scenario_from_dict` turns back into an equal
    :class:`Scenario`. The rig is written by reference (``rig_ref`` overrides ``scenario.rig_ref``)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected Scenario, got {type_name(scenario)}")
    out: Dict[str, Any] = {
        "name": scenario.name,
        "description": scenario.description,
        "rig": scenario.rig_ref if rig_ref is None else rig_ref,
        "seed": scenario.seed,
        "workspace": {"min": list(scenario.workspace.min_m), "max": list(scenario.workspace.max_m)},
        "start": list(scenario.start_m),
        "goal": list(scenario.goal_m),
        "static_obstacles": [shape_to_dict(s) for s in scenario.static_obstacles],
        "dynamic_obstacles": [dynamic_to_dict(d) for d in scenario.dynamic_obstacles],
    }
    if scenario.generator is not None:
        out["generator"] = json.loads(json.dumps(scenario.generator))
    return out


def dump_scenario_text(scenario: Scenario, fmt: str = "json", *, rig_ref: Optional[str] = None) -> str:
    """Serialise a scenario as pretty JSON (2-space indent, stable key order, trailing newline) or YAML."""
    d = scenario_to_dict(scenario, rig_ref=rig_ref)
    if fmt == "json":
        return pretty_json(d) + "\n"
    if fmt == "yaml":
        return yaml.safe_dump(d, sort_keys=False, default_flow_style=None, allow_unicode=True, width=110)
    raise ValueError(f"fmt: expected 'json' or 'yaml', got {fmt!r}")


def save_scenario(scenario: Scenario, path: Union[str, os.PathLike]) -> Path:
    """Write ``scenario`` to ``path`` (JSON or YAML by extension); :func:`load_scenario` reads it back equal.

    A rig referenced by path is written relative to the output file's directory.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in EXTENSIONS:
        raise ConfigError(f"{p}: {ROOT}: unsupported file extension {p.suffix!r} (use {', '.join(EXTENSIONS)})")
    ref = scenario.rig_ref
    if not is_bare_name(ref):
        out_dir = Path(os.path.abspath(p)).parent
        try:
            ref = os.path.relpath(ref, out_dir)
        except ValueError:  # different drive (Windows)
            ref = os.path.abspath(ref)
        if is_bare_name(ref):  # a rig file in the same directory must still read as a path
            ref = "./" + ref
    text = dump_scenario_text(scenario, "json" if ext == ".json" else "yaml", rig_ref=ref)
    p.write_text(text, encoding="utf-8")
    return p
