"""Rig configuration (spec §1.1 frames and gravity, §1.2 simulation rig, §1.3 laboratory rig, §10.6 Fig. 20
robot-count layout): frozen dataclasses, the rig-file mapping and its loader.

Rig file keys (all required unless marked optional)::

    name: str
    gravity_mps2: float > 0              # gravity vector is [0, 0, -g] (§1.1)
    robots:                              # 2..5 entries
      - base_m: [x, y, z]
        links_m: [a1, a2, a3]            # a1 = vertical column (§2.1), all > 0
        joint_limits_rad: [[lo, hi], [lo, hi], [lo, hi]]   # lo < hi
    cable:
      length_m: > 0
      radius_m: > 0
      stiffness_n_per_m: > 0             # optional, default 1e5: axial stiffness of the whole cable, the
                                         # physics plant's tension-only spring (spec §15.4, issue 16)
      damping_ns_per_m: > 0              # optional, default 150: axial damping of the whole cable
    object:
      mass_kg: > 0
      shape: cylinder | sphere
      radius_m: > 0
      height_m: > 0                      # required for a cylinder; optional for a sphere (must be 2*radius)
      attachment: lumped | distinct      # optional, default lumped (§1.2 DESIGN CHOICE)
      inertia_kgm2: [Ix, Iy, Iz]         # optional, all > 0: principal inertia about the centre of mass
                                         # (default: the solid shape's, spec §15.2)
    tension_limits_n: [Tmin, Tmax]       # 0 <= Tmin < Tmax
    robot_end_radius_m: > 0
    safety_margin_m: >= 0
    min_robot_separation_m: > 0
    tension_target_n: float              # optional: the tension level at rest (spec §15.1); default
                                         # m g / (n cos 30°), cables 30° from vertical
    tension_band_margin: 0 <= x < 0.5    # optional, default 0.1: the motion band keeps this fraction of
                                         # T_max - T_min clear of each limit
    servo:                               # optional: the motion cards' joint servo as the controller models
      natural_frequency_radps: > 0       # it, q̈ = ω_n²(q* − q) − 2ζω_n q̇ (default 4, the fake rig's)
      damping_ratio: > 0                 # ζ (default 1: critically damped)
      max_accel_radps2: > 0              # the cards' joint acceleration limit (default 1, the fake rig's)
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

from .. import validation
from ..geometry import Vec3
from .documents import read_document
from .fields import (check_int, check_mapping, check_number, check_sequence, check_string, check_vec3, fail,
                     field_index, field_key, type_name)
from .shipped import resolve_name_or_path

__all__ = ["JointLimits", "RobotConfig", "CableConfig", "ObjectConfig", "RigConfig", "rig_from_dict", "rig_to_dict",
           "load_rig"]

JointLimits = Tuple[Tuple[float, float], Tuple[float, float], Tuple[float, float]]


def _norm_robot(base_m, links_m, joint_limits_rad, src: str, path: str) -> Dict[str, Any]:
    base = check_vec3(base_m, src, field_key(path, "base_m"))
    links = check_vec3(links_m, src, field_key(path, "links_m"), gt=0)
    jl_path = field_key(path, "joint_limits_rad")
    pairs = check_sequence(joint_limits_rad, src, jl_path, 3)
    limits = []
    for j, pair in enumerate(pairs):
        p = field_index(jl_path, j)
        lo_hi = check_sequence(pair, src, p, 2)
        lo = check_number(lo_hi[0], src, field_index(p, 0))
        hi = check_number(lo_hi[1], src, field_index(p, 1))
        if not lo < hi:
            raise fail(src, p, f"lower limit must be < upper limit, got [{lo!r}, {hi!r}]")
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


#: cable axial stiffness (N/m, whole cable) and damping (N s/m) when a rig file gives none [DESIGN CHOICE:
#: a 5 m, 10 mm synthetic rope is of the order of 1e5 N/m; 150 N s/m damps the cable's own axial mode
#: (tens of Hz) in a few periods and leaves the payload's pendulum (1-2 Hz) almost undamped]
DEFAULT_CABLE_STIFFNESS_N_PER_M = 3.0e4
DEFAULT_CABLE_DAMPING_NS_PER_M = 200.0


def _norm_cable(length_m, radius_m, src: str, path: str, stiffness_n_per_m=DEFAULT_CABLE_STIFFNESS_N_PER_M,
                damping_ns_per_m=DEFAULT_CABLE_DAMPING_NS_PER_M) -> Dict[str, Any]:
    return {
        "length_m": check_number(length_m, src, field_key(path, "length_m"), gt=0),
        "radius_m": check_number(radius_m, src, field_key(path, "radius_m"), gt=0),
        "stiffness_n_per_m": check_number(stiffness_n_per_m, src, field_key(path, "stiffness_n_per_m"), gt=0),
        "damping_ns_per_m": check_number(damping_ns_per_m, src, field_key(path, "damping_ns_per_m"), gt=0),
    }


@dataclass(frozen=True)
class CableConfig:
    """Fixed-length cable (§1.2: L = 5 m, r_c = 0.01 m DESIGN CHOICE); its axial stiffness and damping
    are the physics plant's (spec §15.4): a cable pulls only when stretched beyond L."""

    length_m: float
    radius_m: float
    stiffness_n_per_m: float = DEFAULT_CABLE_STIFFNESS_N_PER_M
    damping_ns_per_m: float = DEFAULT_CABLE_DAMPING_NS_PER_M

    def __post_init__(self) -> None:
        for k, v in _norm_cable(self.length_m, self.radius_m, type(self).__name__, "", self.stiffness_n_per_m,
                                self.damping_ns_per_m).items():
            object.__setattr__(self, k, v)


_OBJECT_SHAPES = ("cylinder", "sphere")
_ATTACHMENTS = ("lumped", "distinct")


def _norm_object(mass_kg, shape, radius_m, height_m, attachment, src: str, path: str,
                 inertia_kgm2=None) -> Dict[str, Any]:
    mass = check_number(mass_kg, src, field_key(path, "mass_kg"), gt=0)
    kind = check_string(shape, src, field_key(path, "shape"), _OBJECT_SHAPES)
    r = check_number(radius_m, src, field_key(path, "radius_m"), gt=0)
    hp = field_key(path, "height_m")
    if kind == "cylinder":
        if height_m is None:
            raise fail(src, hp, "required for a cylinder object")
        h = check_number(height_m, src, hp, gt=0)
    else:
        if height_m is None:
            h = 2.0 * r
        else:
            h = check_number(height_m, src, hp, gt=0)
            if not math.isclose(h, 2.0 * r, rel_tol=1e-9, abs_tol=1e-12):
                raise fail(src, hp, f"for a sphere must equal 2*radius_m = {2.0 * r!r}, got {h!r}")
            h = 2.0 * r
    att = check_string(attachment, src, field_key(path, "attachment"), _ATTACHMENTS)
    inertia = None
    if inertia_kgm2 is not None:
        inertia = check_vec3(inertia_kgm2, src, field_key(path, "inertia_kgm2"), gt=0)
        a, b, c = sorted(inertia)
        if not c <= a + b:
            raise fail(src, field_key(path, "inertia_kgm2"), f"principal moments {list(inertia)} violate the "
                       f"triangle inequality (no rigid body has them)")
    return {"mass_kg": mass, "shape": kind, "radius_m": r, "height_m": h, "attachment": att,
            "inertia_override_kgm2": inertia}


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
    inertia_override_kgm2: Optional[Vec3] = None  # rig file object.inertia_kgm2; None: the solid shape's

    def __post_init__(self) -> None:
        norm = _norm_object(self.mass_kg, self.shape, self.radius_m, self.height_m, self.attachment,
                            type(self).__name__, "", self.inertia_override_kgm2)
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
        """Principal inertia (I_x, I_y, I_z) about the centre of mass: the rig file's ``inertia_kgm2`` or the
        solid shape's (§1.2 / §15.2: solid cylinder m(3r² + h²)/12, m r²/2; solid sphere 2 m r²/5)."""
        if self.inertia_override_kgm2 is not None:
            return np.array(self.inertia_override_kgm2, dtype=float)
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
        n = check_int(n_robots, type(self).__name__, "n_robots", ge=1)
        if self.attachment == "lumped":
            return np.tile(self.top_center_m, (n, 1))
        if base_azimuths_rad is None:
            theta = _equal_azimuths(n)
        else:
            theta = validation.array(base_azimuths_rad, "base_azimuths_rad", (n,))
        r = self.radius_m
        if self.shape == "cylinder":
            return np.stack([r * np.cos(theta), r * np.sin(theta), np.full(n, 0.5 * self.height_m)], axis=1)
        c45 = math.sqrt(0.5)
        return np.stack([r * c45 * np.cos(theta), r * c45 * np.sin(theta), np.full(n, r * c45)], axis=1)


#: default level at rest when a rig file has no tension_target_n: every cable this far from vertical
#: (T = m g / (n cos θ); 37.8 N on paper_sim, 7.55 N on the lab rig) [DESIGN CHOICE]
DEFAULT_TARGET_CABLE_ANGLE_RAD = math.radians(30.0)
DEFAULT_TENSION_BAND_MARGIN = 0.1
#: the motion cards' servo when a rig file gives none: the fake rig's emulated card (mcss.yaml fake_rig
#: servo_natural_frequency_radps, critically damped) [DESIGN CHOICE]
DEFAULT_SERVO_NATURAL_FREQUENCY_RADPS = 4.0
DEFAULT_SERVO_DAMPING_RATIO = 1.0
DEFAULT_SERVO_MAX_ACCEL_RADPS2 = 1.0


def tension_band(tension_limits_n, margin: float) -> Tuple[float, float]:
    """[T_min, T_max] with ``margin`` of its width clear of each limit."""
    tmin, tmax = tension_limits_n
    m = margin * (tmax - tmin)
    return (tmin + m, tmax - m)


def _norm_rig(name, gravity_mps2, robots, cable, obj, tension_limits_n, robot_end_radius_m, safety_margin_m,
              min_robot_separation_m, src: str, path: str, tension_target_n=None,
              tension_band_margin=DEFAULT_TENSION_BAND_MARGIN,
              servo_natural_frequency_radps=DEFAULT_SERVO_NATURAL_FREQUENCY_RADPS,
              servo_damping_ratio=DEFAULT_SERVO_DAMPING_RATIO,
              servo_max_accel_radps2=DEFAULT_SERVO_MAX_ACCEL_RADPS2) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    sp = field_key(path, "servo")
    out["servo_natural_frequency_radps"] = check_number(servo_natural_frequency_radps, src,
                                                        field_key(sp, "natural_frequency_radps"), gt=0)
    out["servo_damping_ratio"] = check_number(servo_damping_ratio, src, field_key(sp, "damping_ratio"), gt=0)
    out["servo_max_accel_radps2"] = check_number(servo_max_accel_radps2, src, field_key(sp, "max_accel_radps2"),
                                                 gt=0)
    out["name"] = check_string(name, src, field_key(path, "name"))
    out["gravity_mps2"] = check_number(gravity_mps2, src, field_key(path, "gravity_mps2"), gt=0)
    rp = field_key(path, "robots")
    robots_l = check_sequence(robots, src, rp)
    if not 2 <= len(robots_l) <= 5:
        raise fail(src, rp, f"expected 2 to 5 robots, got {len(robots_l)}")
    for i, rb in enumerate(robots_l):
        if not isinstance(rb, RobotConfig):
            raise fail(src, field_index(rp, i), f"expected RobotConfig, got {type_name(rb)}")
    bases = np.array([rb.base_m for rb in robots_l])
    for i in range(len(robots_l)):
        for j in range(i):
            if np.linalg.norm(bases[i] - bases[j]) <= 1e-9:
                raise fail(src, field_key(field_index(rp, i), "base_m"), f"coincides with {field_index(rp, j)}.base_m")
    out["robots"] = tuple(robots_l)
    if not isinstance(cable, CableConfig):
        raise fail(src, field_key(path, "cable"), f"expected CableConfig, got {type_name(cable)}")
    out["cable"] = cable
    if not isinstance(obj, ObjectConfig):
        raise fail(src, field_key(path, "object"), f"expected ObjectConfig, got {type_name(obj)}")
    out["object"] = obj
    tp = field_key(path, "tension_limits_n")
    tl = check_sequence(tension_limits_n, src, tp, 2)
    tmin = check_number(tl[0], src, field_index(tp, 0), ge=0)
    tmax = check_number(tl[1], src, field_index(tp, 1))
    if not tmin < tmax:
        raise fail(src, tp, f"Tmin must be < Tmax, got [{tmin!r}, {tmax!r}]")
    out["tension_limits_n"] = (tmin, tmax)
    out["robot_end_radius_m"] = check_number(robot_end_radius_m, src, field_key(path, "robot_end_radius_m"), gt=0)
    out["safety_margin_m"] = check_number(safety_margin_m, src, field_key(path, "safety_margin_m"), ge=0)
    out["min_robot_separation_m"] = check_number(min_robot_separation_m, src,
                                                 field_key(path, "min_robot_separation_m"), gt=0)
    mp = field_key(path, "tension_band_margin")
    margin = check_number(tension_band_margin, src, mp, ge=0)
    if not margin < 0.5:
        raise fail(src, mp, f"expected a fraction of the band's width below 0.5, got {margin!r}")
    out["tension_band_margin"] = margin
    lo, hi = tension_band((tmin, tmax), margin)
    floor = obj.mass_kg * out["gravity_mps2"] / len(robots_l)  # vertical cables: the lowest level there is
    if not floor < tmax:
        raise fail(src, tp, f"T_max {tmax!r} N cannot hold the payload at rest: even vertical cables carry "
                   f"m g / n = {floor:.4g} N each")
    tt = field_key(path, "tension_target_n")
    if tension_target_n is None:
        target = floor / math.cos(DEFAULT_TARGET_CABLE_ANGLE_RAD)
    else:
        target = check_number(tension_target_n, src, tt, gt=0)
    if not lo <= target <= hi:
        raise fail(src, tt, f"{target!r} N is outside the band [{lo:.4g}, {hi:.4g}] N (tension_limits_n with "
                   f"tension_band_margin {margin:g} of its width clear of each limit)")
    if not target > floor:
        raise fail(src, tt, f"{target!r} N is not above m g / n = {floor:.4g} N: even vertical cables carry more")
    out["tension_target_n"] = target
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
    tension_target_n: Optional[float] = None
    tension_band_margin: float = DEFAULT_TENSION_BAND_MARGIN
    servo_natural_frequency_radps: float = DEFAULT_SERVO_NATURAL_FREQUENCY_RADPS
    servo_damping_ratio: float = DEFAULT_SERVO_DAMPING_RATIO
    servo_max_accel_radps2: float = DEFAULT_SERVO_MAX_ACCEL_RADPS2

    def __post_init__(self) -> None:
        norm = _norm_rig(self.name, self.gravity_mps2, self.robots, self.cable, self.object,
                         self.tension_limits_n, self.robot_end_radius_m, self.safety_margin_m,
                         self.min_robot_separation_m, type(self).__name__, "", self.tension_target_n,
                         self.tension_band_margin, self.servo_natural_frequency_radps, self.servo_damping_ratio,
                         self.servo_max_accel_radps2)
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
    def tension_band_n(self) -> Tuple[float, float]:
        """The band tensions keep in motion: [T_min, T_max] with ``tension_band_margin`` of its width clear
        of each limit (spec §15.1; issue 17)."""
        return tension_band(self.tension_limits_n, self.tension_band_margin)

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
        n = check_int(n, type(self).__name__, "n", ge=2)
        if n > 5:
            raise fail(type(self).__name__, "n", f"expected 2 to 5 robots, got {n}")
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
                         self.min_robot_separation_m, self.tension_target_n * self.n_robots / n,
                         self.tension_band_margin, self.servo_natural_frequency_radps, self.servo_damping_ratio,
                         self.servo_max_accel_radps2)


_RIG_KEYS = ("name", "gravity_mps2", "robots", "cable", "object", "tension_limits_n", "robot_end_radius_m",
             "safety_margin_m", "min_robot_separation_m")


def rig_from_dict(raw: Any, source: str = "<dict>") -> RigConfig:
    """Build a :class:`RigConfig` from the rig-file mapping; ``source`` names the file in errors."""
    src = source
    check_mapping(raw, src, "", _RIG_KEYS, ("tension_target_n", "tension_band_margin", "servo"))
    servo = check_mapping(raw.get("servo", {}), src, "servo", (),
                          ("natural_frequency_radps", "damping_ratio", "max_accel_radps2"))
    robots_raw = check_sequence(raw["robots"], src, "robots")
    if not 2 <= len(robots_raw) <= 5:
        raise fail(src, "robots", f"expected 2 to 5 robots, got {len(robots_raw)}")
    robots = []
    for i, r in enumerate(robots_raw):
        p = field_index("robots", i)
        check_mapping(r, src, p, ("base_m", "links_m", "joint_limits_rad"))
        robots.append(RobotConfig(**_norm_robot(r["base_m"], r["links_m"], r["joint_limits_rad"], src, p)))
    c = check_mapping(raw["cable"], src, "cable", ("length_m", "radius_m"), ("stiffness_n_per_m", "damping_ns_per_m"))
    cable = CableConfig(**_norm_cable(c["length_m"], c["radius_m"], src, "cable",
                                      c.get("stiffness_n_per_m", DEFAULT_CABLE_STIFFNESS_N_PER_M),
                                      c.get("damping_ns_per_m", DEFAULT_CABLE_DAMPING_NS_PER_M)))
    o = check_mapping(raw["object"], src, "object", ("mass_kg", "shape", "radius_m"),
                      ("height_m", "attachment", "inertia_kgm2"))
    obj = ObjectConfig(**_norm_object(o["mass_kg"], o["shape"], o["radius_m"], o.get("height_m"),
                                      o.get("attachment", "lumped"), src, "object", o.get("inertia_kgm2")))
    norm = _norm_rig(raw["name"], raw["gravity_mps2"], robots, cable, obj, raw["tension_limits_n"],
                     raw["robot_end_radius_m"], raw["safety_margin_m"], raw["min_robot_separation_m"], src, "",
                     raw.get("tension_target_n"), raw.get("tension_band_margin", DEFAULT_TENSION_BAND_MARGIN),
                     servo.get("natural_frequency_radps", DEFAULT_SERVO_NATURAL_FREQUENCY_RADPS),
                     servo.get("damping_ratio", DEFAULT_SERVO_DAMPING_RATIO),
                     servo.get("max_accel_radps2", DEFAULT_SERVO_MAX_ACCEL_RADPS2))
    return RigConfig(**norm)


def rig_to_dict(rig: RigConfig) -> Dict[str, Any]:
    """Rig-file mapping of a :class:`RigConfig` (round-trips through :func:`rig_from_dict`)."""
    obj: Dict[str, Any] = {"mass_kg": rig.object.mass_kg, "shape": rig.object.shape,
                           "radius_m": rig.object.radius_m}
    if rig.object.shape == "cylinder":
        obj["height_m"] = rig.object.height_m
    obj["attachment"] = rig.object.attachment
    if rig.object.inertia_override_kgm2 is not None:
        obj["inertia_kgm2"] = list(rig.object.inertia_override_kgm2)
    return {
        "name": rig.name,
        "gravity_mps2": rig.gravity_mps2,
        "robots": [{"base_m": list(r.base_m), "links_m": list(r.links_m),
                    "joint_limits_rad": [list(p) for p in r.joint_limits_rad]} for r in rig.robots],
        "cable": {"length_m": rig.cable.length_m, "radius_m": rig.cable.radius_m,
                  "stiffness_n_per_m": rig.cable.stiffness_n_per_m, "damping_ns_per_m": rig.cable.damping_ns_per_m},
        "object": obj,
        "tension_limits_n": list(rig.tension_limits_n),
        "robot_end_radius_m": rig.robot_end_radius_m,
        "safety_margin_m": rig.safety_margin_m,
        "min_robot_separation_m": rig.min_robot_separation_m,
        "tension_target_n": rig.tension_target_n,
        "tension_band_margin": rig.tension_band_margin,
        "servo": {"natural_frequency_radps": rig.servo_natural_frequency_radps,
                  "damping_ratio": rig.servo_damping_ratio, "max_accel_radps2": rig.servo_max_accel_radps2},
    }


def load_rig(name_or_path: Union[str, os.PathLike]) -> RigConfig:
    """Load a shipped rig by name (``'paper_sim'``, ``'lab_rig'``) or a rig file (.yaml/.yml/.json)."""
    path = resolve_name_or_path(name_or_path, "rigs")
    raw, src = read_document(path)
    return rig_from_dict(raw, src)
