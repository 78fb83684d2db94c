"""Rig and scenario configuration: frozen dataclasses, strict loaders, shipped data.

Spec sections: §1.1 (frames, gravity), §1.2 (simulation rig), §1.3 (laboratory rig), §3.1 (workspace and
obstacle primitives, Table 1), §3.4 (dynamic obstacles), §10.2–§10.3 and §10.6–§10.7 (scenarios), §10.6
Fig. 20 (robot-count layout).

Pure module: numpy + PyYAML only, no ROS imports.

Files
-----
A rig or scenario file is YAML (``.yaml``/``.yml``) or JSON (``.json``), chosen by the extension. Loading is
strict: missing keys, unknown keys (typos), duplicate keys, wrong types, booleans where numbers are expected,
non-finite numbers, non-positive lengths/masses/sizes and inconsistent values are all errors. Every error is
a :class:`ConfigError` whose message reads ``"<file>: <field.path>: <problem>"``, e.g.
``"rig.yaml: robots[1].links_m[2]: must be > 0, got -1.0"``. When a dataclass is constructed directly (not
from a file) the ``<file>`` part is the class name.

Rig file keys (all required unless marked optional)::

    name: str
    gravity_mps2: float > 0              # gravity vector is [0, 0, -g] (§1.1)
    robots:                              # 2..5 entries
      - base_m: [x, y, z]
        links_m: [a1, a2, a3]            # a1 = vertical column (§2.1), all > 0
        joint_limits_rad: [[lo, hi], [lo, hi], [lo, hi]]   # lo < hi
    cable: {length_m: > 0, radius_m: > 0}
    object:
      mass_kg: > 0
      shape: cylinder | sphere
      radius_m: > 0
      height_m: > 0                      # required for a cylinder; optional for a sphere (must be 2*radius)
      attachment: lumped | distinct      # optional, default lumped (§1.2 DESIGN CHOICE)
    tension_limits_n: [Tmin, Tmax]       # 0 <= Tmin < Tmax
    robot_end_radius_m: > 0
    safety_margin_m: >= 0
    min_robot_separation_m: > 0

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
import math
import numbers
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import yaml

from mcss_core.geometry import Cuboid, Cylinder, Shape, Sphere, Vec3

__all__ = [
    "ConfigError",
    "RobotConfig",
    "CableConfig",
    "ObjectConfig",
    "RigConfig",
    "Workspace",
    "DynamicObstacle",
    "Scenario",
    "data_dir",
    "list_rigs",
    "list_scenarios",
    "shipped_rig_path",
    "shipped_scenario_path",
    "load_rig",
    "rig_from_dict",
    "rig_to_dict",
    "load_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "save_scenario",
    "shape_to_dict",
]

JointLimits = Tuple[Tuple[float, float], Tuple[float, float], Tuple[float, float]]

_EXTENSIONS = (".yaml", ".yml", ".json")
_ROOT = "<root>"


class ConfigError(ValueError):
    """Invalid configuration. Message: ``"<file>: <field.path>: <problem>"``."""


# ---------------------------------------------------------------------------------------------------------
# Validation helpers (private). `src` is the file (or class) name, `path` the dotted field path.
# ---------------------------------------------------------------------------------------------------------

def _fail(src: str, path: str, problem: str) -> ConfigError:
    return ConfigError(f"{src}: {path or _ROOT}: {problem}")


def _key(path: str, key: str) -> str:
    return key if not path else f"{path}.{key}"


def _idx(path: str, i: int) -> str:
    return f"{path}[{i}]"


def _type_name(value: Any) -> str:
    return type(value).__name__


def _mapping(value: Any, src: str, path: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    if not isinstance(value, Mapping):
        raise _fail(src, path, f"expected a mapping, got {_type_name(value)}")
    allowed = list(required) + list(optional)
    for k in value:
        if not isinstance(k, str):
            raise _fail(src, path, f"keys must be strings, got {k!r}")
        if k not in allowed:
            raise _fail(src, _key(path, k), f"unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in value:
            raise _fail(src, _key(path, k), "missing required key")
    return value


def _number(value: Any, src: str, path: str, *, gt: Optional[float] = None, ge: Optional[float] = None) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise _fail(src, path, f"expected a number, got {_type_name(value)} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(src, path, f"must be finite, got {x!r}")
    if gt is not None and not x > gt:
        raise _fail(src, path, f"must be > {gt:g}, got {x!r}")
    if ge is not None and not x >= ge:
        raise _fail(src, path, f"must be >= {ge:g}, got {x!r}")
    return x


def _sequence(value: Any, src: str, path: str, length: Optional[int] = None) -> List[Any]:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise _fail(src, path, f"expected a list, got {_type_name(value)}")
    if length is not None and len(value) != length:
        raise _fail(src, path, f"expected {length} elements, got {len(value)}")
    return list(value)


def _vec3(value: Any, src: str, path: str, *, gt: Optional[float] = None) -> Vec3:
    items = _sequence(value, src, path, 3)
    out = tuple(_number(v, src, _idx(path, i), gt=gt) for i, v in enumerate(items))
    return out  # type: ignore[return-value]


def _string(value: Any, src: str, path: str, choices: Optional[Sequence[str]] = None) -> str:
    if not isinstance(value, str):
        raise _fail(src, path, f"expected a string, got {_type_name(value)} {value!r}")
    if choices is not None and value not in choices:
        raise _fail(src, path, f"must be one of {', '.join(choices)}; got {value!r}")
    if choices is None and not value.strip():
        raise _fail(src, path, "must be a non-empty string")
    return value


def _int(value: Any, src: str, path: str, *, ge: Optional[int] = None) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise _fail(src, path, f"expected an integer, got {_type_name(value)} {value!r}")
    i = int(value)
    if ge is not None and i < ge:
        raise _fail(src, path, f"must be >= {ge}, got {i}")
    return i


# ---------------------------------------------------------------------------------------------------------
# Rig dataclasses (§1.2, §1.3)
# ---------------------------------------------------------------------------------------------------------

def _norm_robot(base_m, links_m, joint_limits_rad, src: str, path: str) -> Dict[str, Any]:
    base = _vec3(base_m, src, _key(path, "base_m"))
    links = _vec3(links_m, src, _key(path, "links_m"), gt=0.0)
    jl_path = _key(path, "joint_limits_rad")
    pairs = _sequence(joint_limits_rad, src, jl_path, 3)
    limits = []
    for j, pair in enumerate(pairs):
        p = _idx(jl_path, j)
        lo_hi = _sequence(pair, src, p, 2)
        lo = _number(lo_hi[0], src, _idx(p, 0))
        hi = _number(lo_hi[1], src, _idx(p, 1))
        if not lo < hi:
            raise _fail(src, p, f"lower limit must be < upper limit, got [{lo!r}, {hi!r}]")
        limits.append((lo, hi))
    return {"base_m": base, "links_m": links, "joint_limits_rad": tuple(limits)}


@dataclass(frozen=True)
class RobotConfig:
    """One fixed-base 3-DOF arm (§2.1): base position O_k, links (a1 vertical column, a2, a3), joint limits.

    Base yaw is zero (§1.1 DESIGN CHOICE). Joint limits are [DESIGN CHOICE §2.2] and configurable.
    """

    base_m: Vec3
    links_m: Vec3
    joint_limits_rad: JointLimits

    def __post_init__(self) -> None:
        norm = _norm_robot(self.base_m, self.links_m, self.joint_limits_rad, type(self).__name__, "")
        for k, v in norm.items():
            object.__setattr__(self, k, v)

    @property
    def shoulder_m(self) -> np.ndarray:
        """Shoulder (joint-2 axis) position O_k + [0, 0, a1] (§2.1)."""
        return np.asarray(self.base_m, dtype=float) + np.array([0.0, 0.0, self.links_m[0]])


def _norm_cable(length_m, radius_m, src: str, path: str) -> Dict[str, Any]:
    return {
        "length_m": _number(length_m, src, _key(path, "length_m"), gt=0.0),
        "radius_m": _number(radius_m, src, _key(path, "radius_m"), gt=0.0),
    }


@dataclass(frozen=True)
class CableConfig:
    """Fixed-length cable (§1.2: L = 5 m, r_c = 0.01 m DESIGN CHOICE)."""

    length_m: float
    radius_m: float

    def __post_init__(self) -> None:
        for k, v in _norm_cable(self.length_m, self.radius_m, type(self).__name__, "").items():
            object.__setattr__(self, k, v)


_OBJECT_SHAPES = ("cylinder", "sphere")
_ATTACHMENTS = ("lumped", "distinct")


def _norm_object(mass_kg, shape, radius_m, height_m, attachment, src: str, path: str) -> Dict[str, Any]:
    mass = _number(mass_kg, src, _key(path, "mass_kg"), gt=0.0)
    kind = _string(shape, src, _key(path, "shape"), _OBJECT_SHAPES)
    r = _number(radius_m, src, _key(path, "radius_m"), gt=0.0)
    hp = _key(path, "height_m")
    if kind == "cylinder":
        if height_m is None:
            raise _fail(src, hp, "required for a cylinder object")
        h = _number(height_m, src, hp, gt=0.0)
    else:
        if height_m is None:
            h = 2.0 * r
        else:
            h = _number(height_m, src, hp, gt=0.0)
            if not math.isclose(h, 2.0 * r, rel_tol=1e-9, abs_tol=1e-12):
                raise _fail(src, hp, f"for a sphere must equal 2*radius_m = {2.0 * r!r}, got {h!r}")
            h = 2.0 * r
    att = _string(attachment, src, _key(path, "attachment"), _ATTACHMENTS)
    return {"mass_kg": mass, "shape": kind, "radius_m": r, "height_m": h, "attachment": att}


def _equal_azimuths(n: int) -> np.ndarray:
    """Azimuths of n equally spaced bases starting at 90° (§10.6 Fig. 20 DESIGN CHOICE)."""
    return 0.5 * np.pi + 2.0 * np.pi * np.arange(n) / n


@dataclass(frozen=True)
class ObjectConfig:
    """Suspended payload (§1.2 / §1.3): mass, shape (vertical cylinder or sphere), cable attachment model.

    For a sphere ``height_m`` is stored as ``2 * radius_m``. The centre of mass is the geometric centre.
    """

    mass_kg: float
    shape: str
    radius_m: float
    height_m: Optional[float] = None
    attachment: str = "lumped"

    def __post_init__(self) -> None:
        norm = _norm_object(self.mass_kg, self.shape, self.radius_m, self.height_m, self.attachment,
                            type(self).__name__, "")
        for k, v in norm.items():
            object.__setattr__(self, k, v)

    @property
    def bounding_radius_m(self) -> float:
        """Circumscribed-sphere radius (Table 1): cylinder sqrt(h²/4 + r²), sphere r (without s_th)."""
        if self.shape == "cylinder":
            return math.sqrt(0.25 * self.height_m ** 2 + self.radius_m ** 2)
        return self.radius_m

    @property
    def top_center_m(self) -> np.ndarray:
        """Top centre in the object frame: [0, 0, h/2] (cylinder) or [0, 0, r] (sphere)."""
        return np.array([0.0, 0.0, 0.5 * self.height_m])

    @property
    def inertia_kgm2(self) -> np.ndarray:
        """Principal inertia (I_x, I_y, I_z) about the centre of mass (§1.2: solid cylinder / solid sphere)."""
        m, r, h = self.mass_kg, self.radius_m, self.height_m
        if self.shape == "cylinder":
            ixy = m * (3.0 * r ** 2 + h ** 2) / 12.0
            return np.array([ixy, ixy, 0.5 * m * r ** 2])
        return np.full(3, 0.4 * m * r ** 2)

    def attachment_offsets_m(self, n_robots: int, base_azimuths_rad=None) -> np.ndarray:
        """Cable attachment points B'_k in the object frame, shape (n_robots, 3) (§2.3, §2.4).

        * ``lumped`` (default, §1.2 DESIGN CHOICE): every B'_k is the top centre, [0,0,h/2] for a cylinder,
          [0,0,r] for a sphere.
        * ``distinct`` (DESIGN CHOICE, optional rigid-body mode): B'_k lies on the top rim at the azimuth
          θ_k of robot k's base as seen from the rig centroid. Cylinder: r·(cos θ_k, sin θ_k, 0) + [0,0,h/2].
          Sphere: on the sphere at 45° latitude, r·(cos45°·cos θ_k, cos45°·sin θ_k, sin45°).
          ``base_azimuths_rad`` gives θ_k; if omitted, the bases are assumed equally spaced from 90°
          (the §10.6 layout). Prefer :attr:`RigConfig.attachment_offsets_m`, which passes the rig's real
          base azimuths.
        """
        n = _int(n_robots, type(self).__name__, "n_robots", ge=1)
        if self.attachment == "lumped":
            return np.tile(self.top_center_m, (n, 1))
        if base_azimuths_rad is None:
            theta = _equal_azimuths(n)
        else:
            theta = np.asarray(base_azimuths_rad, dtype=float)
            if theta.shape != (n,) or not np.all(np.isfinite(theta)):
                raise ValueError(f"base_azimuths_rad: expected {n} finite angles, got {base_azimuths_rad!r}")
        r = self.radius_m
        if self.shape == "cylinder":
            return np.stack([r * np.cos(theta), r * np.sin(theta), np.full(n, 0.5 * self.height_m)], axis=1)
        c45 = math.sqrt(0.5)
        return np.stack([r * c45 * np.cos(theta), r * c45 * np.sin(theta), np.full(n, r * c45)], axis=1)


def _norm_rig(name, gravity_mps2, robots, cable, obj, tension_limits_n, robot_end_radius_m, safety_margin_m,
              min_robot_separation_m, src: str, path: str) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    out["name"] = _string(name, src, _key(path, "name"))
    out["gravity_mps2"] = _number(gravity_mps2, src, _key(path, "gravity_mps2"), gt=0.0)
    rp = _key(path, "robots")
    robots_l = _sequence(robots, src, rp)
    if not 2 <= len(robots_l) <= 5:
        raise _fail(src, rp, f"expected 2 to 5 robots, got {len(robots_l)}")
    for i, rb in enumerate(robots_l):
        if not isinstance(rb, RobotConfig):
            raise _fail(src, _idx(rp, i), f"expected RobotConfig, got {_type_name(rb)}")
    bases = np.array([rb.base_m for rb in robots_l])
    for i in range(len(robots_l)):
        for j in range(i):
            if np.linalg.norm(bases[i] - bases[j]) <= 1e-9:
                raise _fail(src, _key(_idx(rp, i), "base_m"), f"coincides with {_idx(rp, j)}.base_m")
    out["robots"] = tuple(robots_l)
    if not isinstance(cable, CableConfig):
        raise _fail(src, _key(path, "cable"), f"expected CableConfig, got {_type_name(cable)}")
    out["cable"] = cable
    if not isinstance(obj, ObjectConfig):
        raise _fail(src, _key(path, "object"), f"expected ObjectConfig, got {_type_name(obj)}")
    out["object"] = obj
    tp = _key(path, "tension_limits_n")
    tl = _sequence(tension_limits_n, src, tp, 2)
    tmin = _number(tl[0], src, _idx(tp, 0), ge=0.0)
    tmax = _number(tl[1], src, _idx(tp, 1))
    if not tmin < tmax:
        raise _fail(src, tp, f"Tmin must be < Tmax, got [{tmin!r}, {tmax!r}]")
    out["tension_limits_n"] = (tmin, tmax)
    out["robot_end_radius_m"] = _number(robot_end_radius_m, src, _key(path, "robot_end_radius_m"), gt=0.0)
    out["safety_margin_m"] = _number(safety_margin_m, src, _key(path, "safety_margin_m"), ge=0.0)
    out["min_robot_separation_m"] = _number(min_robot_separation_m, src, _key(path, "min_robot_separation_m"),
                                            gt=0.0)
    return out


@dataclass(frozen=True)
class RigConfig:
    """A complete multi-robot cable-suspension rig (§1.2 simulation, §1.3 laboratory).

    ``gravity_mps2`` is the magnitude g; the gravity vector is [0, 0, -g] (§1.1).
    """

    name: str
    gravity_mps2: float
    robots: Tuple[RobotConfig, ...]
    cable: CableConfig
    object: ObjectConfig
    tension_limits_n: Tuple[float, float]
    robot_end_radius_m: float
    safety_margin_m: float
    min_robot_separation_m: float

    def __post_init__(self) -> None:
        norm = _norm_rig(self.name, self.gravity_mps2, self.robots, self.cable, self.object,
                         self.tension_limits_n, self.robot_end_radius_m, self.safety_margin_m,
                         self.min_robot_separation_m, type(self).__name__, "")
        for k, v in norm.items():
            object.__setattr__(self, k, v)

    # -- array views (fresh arrays; the dataclass itself stays immutable) --
    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def bases_m(self) -> np.ndarray:
        """(n, 3) base positions O_k."""
        return np.array([r.base_m for r in self.robots], dtype=float)

    @property
    def links_m(self) -> np.ndarray:
        """(n, 3) link lengths (a1, a2, a3)."""
        return np.array([r.links_m for r in self.robots], dtype=float)

    @property
    def joint_limits_rad(self) -> np.ndarray:
        """(n, 3, 2) joint limits [lo, hi]."""
        return np.array([r.joint_limits_rad for r in self.robots], dtype=float)

    @property
    def shoulders_m(self) -> np.ndarray:
        """(n, 3) shoulder positions O_k + [0, 0, a1]."""
        s = self.bases_m
        s[:, 2] += self.links_m[:, 0]
        return s

    @property
    def gravity_vector_mps2(self) -> np.ndarray:
        return np.array([0.0, 0.0, -self.gravity_mps2])

    @property
    def base_centroid_m(self) -> np.ndarray:
        return self.bases_m.mean(axis=0)

    @property
    def base_circumradius_m(self) -> float:
        """Mean horizontal distance of the bases from their centroid (= circumradius for a regular layout)."""
        d = self.bases_m[:, :2] - self.base_centroid_m[:2]
        return float(np.mean(np.linalg.norm(d, axis=1)))

    @property
    def base_azimuths_rad(self) -> np.ndarray:
        """(n,) azimuth of each base as seen from the base centroid, atan2(dy, dx)."""
        d = self.bases_m - self.base_centroid_m
        return np.arctan2(d[:, 1], d[:, 0])

    @property
    def attachment_offsets_m(self) -> np.ndarray:
        """(n, 3) B'_k in the object frame for this rig (distinct points use the real base azimuths)."""
        return self.object.attachment_offsets_m(self.n_robots, self.base_azimuths_rad)

    @property
    def object_clearance_m(self) -> float:
        """Payload size D_C = bounding radius + safety margin (§3.2), e.g. 0.2121 + 0.05 for paper_sim."""
        return self.object.bounding_radius_m + self.safety_margin_m

    def with_robot_count(self, n: int) -> "RigConfig":
        """The same rig with n robots (§10.6 Fig. 20 DESIGN CHOICE).

        Bases are equally spaced on the circle of radius :attr:`base_circumradius_m` about the bases'
        centroid (at the centroid's height), starting at azimuth 90° and going counter-clockwise; every
        robot gets robot 0's links and joint limits. For n = 3 on ``paper_sim`` this reproduces the shipped
        bases. The name becomes ``"<name>_n<n>"``.
        """
        n = _int(n, type(self).__name__, "n", ge=2)
        if n > 5:
            raise _fail(type(self).__name__, "n", f"expected 2 to 5 robots, got {n}")
        c = self.base_centroid_m
        radius = self.base_circumradius_m
        az = _equal_azimuths(n)
        r0 = self.robots[0]
        robots = tuple(
            RobotConfig((float(c[0] + radius * math.cos(a)), float(c[1] + radius * math.sin(a)), float(c[2])),
                        r0.links_m, r0.joint_limits_rad)
            for a in az)
        return RigConfig(f"{self.name}_n{n}", self.gravity_mps2, robots, self.cable, self.object,
                         self.tension_limits_n, self.robot_end_radius_m, self.safety_margin_m,
                         self.min_robot_separation_m)


# ---------------------------------------------------------------------------------------------------------
# Workspace, shapes and dynamic obstacles (§3.1, §3.4)
# ---------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Workspace:
    """Axis-aligned workspace box Ω = [min, max] (§3.1; origin-centred in x, y per §1.2)."""

    min_m: Vec3
    max_m: Vec3

    def __post_init__(self) -> None:
        src = type(self).__name__
        lo = _vec3(self.min_m, src, "min_m")
        hi = _vec3(self.max_m, src, "max_m")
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
            raise _fail(src, _idx(_key(path, "min"), i) if path else f"min_m[{i}]",
                        f"must be < max ({hi[i]!r}), got {lo[i]!r}")


_SHAPE_TYPES = ("sphere", "cylinder", "cuboid")
# file keys per type: position key, size keys
_POSITION_KEY = {"sphere": "center", "cylinder": "base_center", "cuboid": "center"}
_SIZE_KEYS = {"sphere": ("radius",), "cylinder": ("radius", "height"), "cuboid": ("size",)}


def _shape_from_fields(kind: str, raw: Mapping, position: Vec3, src: str, path: str) -> Shape:
    if kind == "sphere":
        return Sphere(position, _number(raw["radius"], src, _key(path, "radius"), gt=0.0))
    if kind == "cylinder":
        return Cylinder(position, _number(raw["radius"], src, _key(path, "radius"), gt=0.0),
                        _number(raw["height"], src, _key(path, "height"), gt=0.0))
    return Cuboid(position, _vec3(raw["size"], src, _key(path, "size"), gt=0.0))


def _shape_kind(raw: Any, src: str, path: str) -> str:
    if not isinstance(raw, Mapping):
        raise _fail(src, path, f"expected a mapping, got {_type_name(raw)}")
    if "type" not in raw:
        raise _fail(src, _key(path, "type"), "missing required key")
    return _string(raw["type"], src, _key(path, "type"), _SHAPE_TYPES)


def _static_shape_from_raw(raw: Any, src: str, path: str) -> Shape:
    kind = _shape_kind(raw, src, path)
    pos_key = _POSITION_KEY[kind]
    _mapping(raw, src, path, ("type", pos_key) + _SIZE_KEYS[kind])
    return _shape_from_fields(kind, raw, _vec3(raw[pos_key], src, _key(path, pos_key)), src, path)


def _check_shape(shape: Any, src: str, path: str) -> Shape:
    """Validate a Shape instance (types, finiteness, positive sizes)."""
    if isinstance(shape, Sphere):
        return Sphere(_vec3(shape.center_m, src, _key(path, "center_m")),
                      _number(shape.radius_m, src, _key(path, "radius_m"), gt=0.0))
    if isinstance(shape, Cylinder):
        return Cylinder(_vec3(shape.base_center_m, src, _key(path, "base_center_m")),
                        _number(shape.radius_m, src, _key(path, "radius_m"), gt=0.0),
                        _number(shape.height_m, src, _key(path, "height_m"), gt=0.0))
    if isinstance(shape, Cuboid):
        return Cuboid(_vec3(shape.center_m, src, _key(path, "center_m")),
                      _vec3(shape.size_m, src, _key(path, "size_m"), gt=0.0))
    raise _fail(src, path, f"expected Sphere, Cylinder or Cuboid, got {_type_name(shape)}")


def shape_to_dict(shape: Shape) -> Dict[str, Any]:
    """Scenario-file form of a static obstacle (inverse of the loader)."""
    if isinstance(shape, Sphere):
        return {"type": "sphere", "center": list(shape.center_m), "radius": shape.radius_m}
    if isinstance(shape, Cylinder):
        return {"type": "cylinder", "base_center": list(shape.base_center_m), "radius": shape.radius_m,
                "height": shape.height_m}
    if isinstance(shape, Cuboid):
        return {"type": "cuboid", "center": list(shape.center_m), "size": list(shape.size_m)}
    raise TypeError(f"shape: expected Sphere, Cylinder or Cuboid, got {_type_name(shape)}")


_MOTIONS = ("stop", "ping_pong")


@dataclass(frozen=True)
class DynamicObstacle:
    """A moving obstacle (§3.4): constant-speed straight-line motion of the shape's reference point.

    The reference point is the centre (sphere, cuboid) or the bottom centre (cylinder, Table 1). Motion
    starts at t = 0 from ``from_m``. ``motion="stop"`` (spec default, DESIGN CHOICE) holds the obstacle at
    ``to_m`` after arrival; ``"ping_pong"`` (spec option) goes back and forth. ``speed_mps = 0`` (or
    ``from_m == to_m``) means a static obstacle at ``from_m``. Times t < 0 are treated as t = 0.
    ``shape`` must be placed at ``from_m``.
    """

    id: str
    shape: Shape
    from_m: Vec3
    to_m: Vec3
    speed_mps: float
    motion: str = "stop"

    def __post_init__(self) -> None:
        src = type(self).__name__
        object.__setattr__(self, "id", _string(self.id, src, "id"))
        shape = _check_shape(self.shape, src, "shape")
        f = _vec3(self.from_m, src, "from_m")
        object.__setattr__(self, "from_m", f)
        object.__setattr__(self, "to_m", _vec3(self.to_m, src, "to_m"))
        object.__setattr__(self, "speed_mps", _number(self.speed_mps, src, "speed_mps", ge=0.0))
        object.__setattr__(self, "motion", _string(self.motion, src, "motion", _MOTIONS))
        if not np.allclose(shape.reference_point_m, f, rtol=0.0, atol=1e-9):
            raise _fail(src, "shape", f"must be placed at from_m {f}, its reference point is "
                                      f"{tuple(shape.reference_point_m.tolist())}")
        object.__setattr__(self, "shape", shape)

    @property
    def travel_distance_m(self) -> float:
        return float(np.linalg.norm(np.asarray(self.to_m) - np.asarray(self.from_m)))

    @property
    def arrival_time_s(self) -> float:
        """Time at which ``to_m`` is first reached (0 if from == to, inf if it never moves)."""
        d = self.travel_distance_m
        if d == 0.0:
            return 0.0
        return math.inf if self.speed_mps == 0.0 else d / self.speed_mps

    def _arc_length(self, t: np.ndarray) -> np.ndarray:
        """Distance along from→to at time(s) t (vectorised)."""
        d = self.travel_distance_m
        s = self.speed_mps * np.maximum(t, 0.0)
        if d == 0.0:
            return np.zeros_like(s)
        if self.motion == "stop":
            return np.minimum(s, d)
        phase = np.mod(s, 2.0 * d)
        return np.where(phase <= d, phase, 2.0 * d - phase)

    def position_at(self, t) -> np.ndarray:
        """Reference point at time t: scalar t -> (3,), array t of shape (T,) (or any shape S) -> (T, 3)."""
        ta = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(ta)):
            raise ValueError(f"t: times must be finite, got {t!r}")
        f = np.asarray(self.from_m)
        d = self.travel_distance_m
        if d == 0.0:
            return np.broadcast_to(f, ta.shape + (3,)).copy()
        u = (np.asarray(self.to_m) - f) / d
        return f + self._arc_length(ta)[..., None] * u

    def velocity_at(self, t) -> np.ndarray:
        """Velocity of the reference point at time t (same shapes as :meth:`position_at`)."""
        ta = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(ta)):
            raise ValueError(f"t: times must be finite, got {t!r}")
        d = self.travel_distance_m
        if d == 0.0 or self.speed_mps == 0.0:
            return np.zeros(ta.shape + (3,))
        u = (np.asarray(self.to_m) - np.asarray(self.from_m)) / d
        s = self.speed_mps * ta
        if self.motion == "stop":
            sign = np.where((ta >= 0.0) & (s < d), 1.0, 0.0)
        else:
            phase = np.mod(s, 2.0 * d)
            sign = np.where(ta < 0.0, 0.0, np.where(phase < d, 1.0, -1.0))
        return sign[..., None] * (self.speed_mps * u)

    def shape_at(self, t: float) -> Shape:
        """The obstacle shape placed at its position at time t (scalar)."""
        ta = np.asarray(t, dtype=float)
        if ta.ndim != 0:
            raise ValueError(f"t: expected a scalar time, got shape {ta.shape}")
        return self.shape.moved_to(self.position_at(float(ta)))


def _dynamic_from_raw(raw: Any, src: str, path: str, index: int) -> DynamicObstacle:
    kind = _shape_kind(raw, src, path)
    _mapping(raw, src, path, ("type",) + _SIZE_KEYS[kind] + ("from", "to", "speed"), ("id", "motion"))
    f = _vec3(raw["from"], src, _key(path, "from"))
    to = _vec3(raw["to"], src, _key(path, "to"))
    speed = _number(raw["speed"], src, _key(path, "speed"), ge=0.0)
    ident = _string(raw["id"], src, _key(path, "id")) if "id" in raw else f"D{index + 1}"
    motion = _string(raw["motion"], src, _key(path, "motion"), _MOTIONS) if "motion" in raw else "stop"
    shape = _shape_from_fields(kind, raw, f, src, path)
    return DynamicObstacle(ident, shape, f, to, speed, motion)


def _dynamic_to_dict(d: DynamicObstacle) -> Dict[str, Any]:
    out: Dict[str, Any] = {"id": d.id}
    sd = shape_to_dict(d.shape)
    out["type"] = sd.pop("type")
    sd.pop(_POSITION_KEY[out["type"]])
    out.update(sd)
    out["from"] = list(d.from_m)
    out["to"] = list(d.to_m)
    out["speed"] = d.speed_mps
    out["motion"] = d.motion
    return out


# ---------------------------------------------------------------------------------------------------------
# Scenario (§10.2, §10.3, §10.6, §10.7, §10.9)
# ---------------------------------------------------------------------------------------------------------

def _json_normal(value: Any, src: str, path: str) -> Any:
    """Deep copy of JSON-compatible metadata (tuples -> lists); rejects other types and non-finite floats."""
    if value is None or isinstance(value, (str, bool)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        x = float(value)
        if not math.isfinite(x):
            raise _fail(src, path, f"must be finite, got {x!r}")
        return x
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise _fail(src, path, f"keys must be strings, got {k!r}")
            out[k] = _json_normal(v, src, _key(path, k))
        return out
    if isinstance(value, (list, tuple)):
        return [_json_normal(v, src, _idx(path, i)) for i, v in enumerate(value)]
    raise _fail(src, path, f"unsupported metadata type {_type_name(value)}")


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
        object.__setattr__(self, "name", _string(self.name, src, "name"))
        if not isinstance(self.rig, RigConfig):
            raise _fail(src, "rig", f"expected RigConfig, got {_type_name(self.rig)}")
        object.__setattr__(self, "rig_ref", _string(self.rig_ref, src, "rig_ref"))
        if not isinstance(self.workspace, Workspace):
            raise _fail(src, "workspace", f"expected Workspace, got {_type_name(self.workspace)}")
        for key in ("start_m", "goal_m"):
            p = _vec3(getattr(self, key), src, key)
            if not bool(self.workspace.contains(np.asarray(p))):
                raise _fail(src, key, f"{p} lies outside the workspace {self.workspace.min_m}..{self.workspace.max_m}")
            object.__setattr__(self, key, p)
        statics = _sequence(self.static_obstacles, src, "static_obstacles")
        object.__setattr__(self, "static_obstacles",
                           tuple(_check_shape(s, src, _idx("static_obstacles", i)) for i, s in enumerate(statics)))
        dyn = _sequence(self.dynamic_obstacles, src, "dynamic_obstacles")
        seen: Dict[str, int] = {}
        for i, d in enumerate(dyn):
            if not isinstance(d, DynamicObstacle):
                raise _fail(src, _idx("dynamic_obstacles", i), f"expected DynamicObstacle, got {_type_name(d)}")
            if d.id in seen:
                raise _fail(src, _key(_idx("dynamic_obstacles", i), "id"),
                            f"duplicate id {d.id!r} (also dynamic_obstacles[{seen[d.id]}])")
            seen[d.id] = i
        object.__setattr__(self, "dynamic_obstacles", tuple(dyn))
        if self.seed is not None:
            object.__setattr__(self, "seed", _int(self.seed, src, "seed", ge=0))
        if not isinstance(self.description, str):
            raise _fail(src, "description", f"expected a string, got {_type_name(self.description)}")
        if self.generator is not None:
            if not isinstance(self.generator, Mapping):
                raise _fail(src, "generator", f"expected a mapping, got {_type_name(self.generator)}")
            object.__setattr__(self, "generator", _json_normal(self.generator, src, "generator"))

    @property
    def object_clearance_m(self) -> float:
        """Payload D_C of this scenario's rig (bounding radius + safety margin, §3.2)."""
        return self.rig.object_clearance_m

    def dynamic_shapes_at(self, t: float) -> Tuple[Shape, ...]:
        """Every dynamic obstacle placed at time t."""
        return tuple(d.shape_at(t) for d in self.dynamic_obstacles)


# ---------------------------------------------------------------------------------------------------------
# Shipped data and file I/O
# ---------------------------------------------------------------------------------------------------------

def data_dir() -> Path:
    """Directory of the shipped data (``mcss_core/data``), next to this module (source tree or install)."""
    return Path(__file__).resolve().parent / "data"


def _list_dir(sub: str) -> List[str]:
    d = data_dir() / sub
    if not d.is_dir():
        return []
    return sorted({p.stem for p in d.iterdir() if p.suffix in _EXTENSIONS and p.is_file()})


def list_rigs() -> List[str]:
    """Names of the shipped rigs (e.g. ``['lab_rig', 'paper_sim']``)."""
    return _list_dir("rigs")


def list_scenarios() -> List[str]:
    """Names of the shipped scenarios (scenario1..scenario6, env_8x8x9, env_10x10x9, lab)."""
    return _list_dir("scenarios")


def _shipped_path(sub: str, name: str) -> Optional[Path]:
    for ext in _EXTENSIONS:
        p = data_dir() / sub / f"{name}{ext}"
        if p.is_file():
            return p
    return None


def shipped_rig_path(name: str) -> Path:
    p = _shipped_path("rigs", name)
    if p is None:
        raise ConfigError(f"{name}: {_ROOT}: unknown shipped rig (shipped: {', '.join(list_rigs())})")
    return p


def shipped_scenario_path(name: str) -> Path:
    p = _shipped_path("scenarios", name)
    if p is None:
        raise ConfigError(f"{name}: {_ROOT}: unknown shipped scenario (shipped: {', '.join(list_scenarios())})")
    return p


def _is_bare_name(ref: str) -> bool:
    return ("/" not in ref and os.sep not in ref and Path(ref).suffix not in _EXTENSIONS
            and ref not in (".", ".."))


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


def _read_document(path: Path) -> Tuple[Any, str]:
    src = str(path)
    ext = path.suffix.lower()
    if ext not in _EXTENSIONS:
        raise ConfigError(f"{src}: {_ROOT}: unsupported file extension {path.suffix!r} "
                          f"(use {', '.join(_EXTENSIONS)})")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{src}: {_ROOT}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{src}: {_ROOT}: cannot read file: {exc}") from None
    if ext == ".json":
        try:
            raw = json.loads(text, object_pairs_hook=_json_pairs, parse_constant=_reject_constant)
        except ValueError as exc:
            raise ConfigError(f"{src}: {_ROOT}: invalid JSON: {exc}") from None
    else:
        try:
            raw = yaml.load(text, Loader=_StrictYamlLoader)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{src}: {_ROOT}: invalid YAML: {' '.join(str(exc).split())}") from None
    return raw, src


_RIG_KEYS = ("name", "gravity_mps2", "robots", "cable", "object", "tension_limits_n", "robot_end_radius_m",
             "safety_margin_m", "min_robot_separation_m")


def rig_from_dict(raw: Any, source: str = "<dict>") -> RigConfig:
    """Build a :class:`RigConfig` from the rig-file mapping; ``source`` names the file in errors."""
    src = source
    _mapping(raw, src, "", _RIG_KEYS)
    robots_raw = _sequence(raw["robots"], src, "robots")
    if not 2 <= len(robots_raw) <= 5:
        raise _fail(src, "robots", f"expected 2 to 5 robots, got {len(robots_raw)}")
    robots = []
    for i, r in enumerate(robots_raw):
        p = _idx("robots", i)
        _mapping(r, src, p, ("base_m", "links_m", "joint_limits_rad"))
        robots.append(RobotConfig(**_norm_robot(r["base_m"], r["links_m"], r["joint_limits_rad"], src, p)))
    c = _mapping(raw["cable"], src, "cable", ("length_m", "radius_m"))
    cable = CableConfig(**_norm_cable(c["length_m"], c["radius_m"], src, "cable"))
    o = _mapping(raw["object"], src, "object", ("mass_kg", "shape", "radius_m"), ("height_m", "attachment"))
    obj = ObjectConfig(**_norm_object(o["mass_kg"], o["shape"], o["radius_m"], o.get("height_m"),
                                      o.get("attachment", "lumped"), src, "object"))
    norm = _norm_rig(raw["name"], raw["gravity_mps2"], robots, cable, obj, raw["tension_limits_n"],
                     raw["robot_end_radius_m"], raw["safety_margin_m"], raw["min_robot_separation_m"], src, "")
    return RigConfig(**norm)


def rig_to_dict(rig: RigConfig) -> Dict[str, Any]:
    """Rig-file mapping of a :class:`RigConfig` (round-trips through :func:`rig_from_dict`)."""
    obj: Dict[str, Any] = {"mass_kg": rig.object.mass_kg, "shape": rig.object.shape,
                           "radius_m": rig.object.radius_m}
    if rig.object.shape == "cylinder":
        obj["height_m"] = rig.object.height_m
    obj["attachment"] = rig.object.attachment
    return {
        "name": rig.name,
        "gravity_mps2": rig.gravity_mps2,
        "robots": [{"base_m": list(r.base_m), "links_m": list(r.links_m),
                    "joint_limits_rad": [list(p) for p in r.joint_limits_rad]} for r in rig.robots],
        "cable": {"length_m": rig.cable.length_m, "radius_m": rig.cable.radius_m},
        "object": obj,
        "tension_limits_n": list(rig.tension_limits_n),
        "robot_end_radius_m": rig.robot_end_radius_m,
        "safety_margin_m": rig.safety_margin_m,
        "min_robot_separation_m": rig.min_robot_separation_m,
    }


def _resolve(name_or_path: Union[str, os.PathLike], kind: str) -> Path:
    if isinstance(name_or_path, str) and _is_bare_name(name_or_path):
        return shipped_rig_path(name_or_path) if kind == "rigs" else shipped_scenario_path(name_or_path)
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise ConfigError(f"{name_or_path!r}: {_ROOT}: expected a shipped name or a file path")
    return Path(name_or_path)


def load_rig(name_or_path: Union[str, os.PathLike]) -> RigConfig:
    """Load a shipped rig by name (``'paper_sim'``, ``'lab_rig'``) or a rig file (.yaml/.yml/.json)."""
    path = _resolve(name_or_path, "rigs")
    raw, src = _read_document(path)
    return rig_from_dict(raw, src)


_SCENARIO_REQUIRED = ("name", "rig", "workspace", "start", "goal", "static_obstacles", "dynamic_obstacles")
_SCENARIO_OPTIONAL = ("description", "seed", "generator")


def scenario_from_dict(raw: Any, source: str = "<dict>", base_dir: Union[str, os.PathLike, None] = None) -> Scenario:
    """Build a :class:`Scenario` from the scenario-file mapping.

    A rig given as a path is resolved relative to ``base_dir`` (the scenario file's directory; default the
    current directory). ``source`` names the file in error messages.
    """
    src = source
    _mapping(raw, src, "", _SCENARIO_REQUIRED, _SCENARIO_OPTIONAL)
    name = _string(raw["name"], src, "name")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise _fail(src, "description", f"expected a string, got {_type_name(description)}")
    seed = raw.get("seed")
    if seed is not None:
        seed = _int(seed, src, "seed", ge=0)
    ref = _string(raw["rig"], src, "rig")
    if _is_bare_name(ref):
        if ref not in list_rigs():
            raise _fail(src, "rig", f"unknown shipped rig {ref!r} (shipped: {', '.join(list_rigs())}; "
                                    f"a path needs a {'/'.join(_EXTENSIONS)} extension)")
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
        raise _fail(src, "rig", f"cannot load rig {ref!r}: {exc}") from None
    ws = _mapping(raw["workspace"], src, "workspace", ("min", "max"))
    lo = _vec3(ws["min"], src, "workspace.min")
    hi = _vec3(ws["max"], src, "workspace.max")
    _check_min_max(lo, hi, src, "workspace")
    workspace = Workspace(lo, hi)
    points = {}
    for key in ("start", "goal"):
        p3 = _vec3(raw[key], src, key)
        if not bool(workspace.contains(np.asarray(p3))):
            raise _fail(src, key, f"{list(p3)} lies outside the workspace {list(lo)}..{list(hi)}")
        points[key] = p3
    statics = tuple(_static_shape_from_raw(s, src, _idx("static_obstacles", i))
                    for i, s in enumerate(_sequence(raw["static_obstacles"], src, "static_obstacles")))
    dyn_raw = _sequence(raw["dynamic_obstacles"], src, "dynamic_obstacles")
    dyn = []
    seen: Dict[str, int] = {}
    for i, d in enumerate(dyn_raw):
        p = _idx("dynamic_obstacles", i)
        obst = _dynamic_from_raw(d, src, p, i)
        if obst.id in seen:
            raise _fail(src, _key(p, "id"), f"duplicate id {obst.id!r} (also dynamic_obstacles[{seen[obst.id]}])")
        seen[obst.id] = i
        dyn.append(obst)
    generator = raw.get("generator")
    if generator is not None:
        if not isinstance(generator, Mapping):
            raise _fail(src, "generator", f"expected a mapping, got {_type_name(generator)}")
        generator = _json_normal(generator, src, "generator")
    return Scenario(name, rig, rig_ref, workspace, points["start"], points["goal"], statics, tuple(dyn),
                    seed, description, generator)


def load_scenario(name_or_path: Union[str, os.PathLike]) -> Scenario:
    """Load a shipped scenario by name (scenario1..scenario6, env_8x8x9, env_10x10x9, lab) or a file."""
    path = _resolve(name_or_path, "scenarios")
    raw, src = _read_document(path)
    return scenario_from_dict(raw, src, path.resolve().parent)


def scenario_to_dict(scenario: Scenario, *, rig_ref: Optional[str] = None) -> Dict[str, Any]:
    """Scenario-file mapping (stable key order) that :func:`scenario_from_dict` turns back into an equal
    :class:`Scenario`. The rig is written by reference (``rig_ref`` overrides ``scenario.rig_ref``)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected Scenario, got {_type_name(scenario)}")
    out: Dict[str, Any] = {
        "name": scenario.name,
        "description": scenario.description,
        "rig": scenario.rig_ref if rig_ref is None else rig_ref,
        "seed": scenario.seed,
        "workspace": {"min": list(scenario.workspace.min_m), "max": list(scenario.workspace.max_m)},
        "start": list(scenario.start_m),
        "goal": list(scenario.goal_m),
        "static_obstacles": [shape_to_dict(s) for s in scenario.static_obstacles],
        "dynamic_obstacles": [_dynamic_to_dict(d) for d in scenario.dynamic_obstacles],
    }
    if scenario.generator is not None:
        out["generator"] = json.loads(json.dumps(scenario.generator))
    return out


def _pretty_json(value: Any, level: int = 0) -> str:
    """JSON with 2-space indentation; lists of scalars (coordinates) stay on one line."""
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k, ensure_ascii=False)}: {_pretty_json(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, (list, tuple)):
        if not value:
            return "[]"
        if all(not isinstance(v, (Mapping, list, tuple)) for v in value):
            return "[" + ", ".join(_pretty_json(v, level + 1) for v in value) + "]"
        return "[\n" + ",\n".join(inner + _pretty_json(v, level + 1) for v in value) + "\n" + pad + "]"
    return json.dumps(value, ensure_ascii=False, allow_nan=False)


def dump_scenario_text(scenario: Scenario, fmt: str = "json", *, rig_ref: Optional[str] = None) -> str:
    """Serialise a scenario as pretty JSON (2-space indent, stable key order, trailing newline) or YAML."""
    d = scenario_to_dict(scenario, rig_ref=rig_ref)
    if fmt == "json":
        return _pretty_json(d) + "\n"
    if fmt == "yaml":
        return yaml.safe_dump(d, sort_keys=False, default_flow_style=None, allow_unicode=True, width=110)
    raise ValueError(f"fmt: expected 'json' or 'yaml', got {fmt!r}")


def save_scenario(scenario: Scenario, path: Union[str, os.PathLike]) -> Path:
    """Write ``scenario`` to ``path`` (JSON or YAML by extension); :func:`load_scenario` reads it back equal.

    A rig referenced by path is written relative to the output file's directory.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in _EXTENSIONS:
        raise ConfigError(f"{p}: {_ROOT}: unsupported file extension {p.suffix!r} (use {', '.join(_EXTENSIONS)})")
    ref = scenario.rig_ref
    if not _is_bare_name(ref):
        out_dir = Path(os.path.abspath(p)).parent
        try:
            ref = os.path.relpath(ref, out_dir)
        except ValueError:  # different drive (Windows)
            ref = os.path.abspath(ref)
        if _is_bare_name(ref):  # a rig file in the same directory must still read as a path
            ref = "./" + ref
    text = dump_scenario_text(scenario, "json" if ext == ".json" else "yaml", rig_ref=ref)
    p.write_text(text, encoding="utf-8")
    return p
