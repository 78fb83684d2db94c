"""Moving obstacles (spec §3.4): constant-speed straight-line motion of a shape's reference point, and their
scenario-file form ``{type, <sizes>, from, to, speed, id (optional), motion: stop | ping_pong (optional)}``."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict

import numpy as np

from ..geometry import Shape, Vec3
from .fields import check_mapping, check_number, check_string, check_vec3, fail, field_key
from .shapes import POSITION_KEY, SIZE_KEYS, check_shape, shape_from_fields, shape_kind, shape_to_dict

__all__ = ["DynamicObstacle", "dynamic_from_raw", "dynamic_to_dict"]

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
        object.__setattr__(self, "id", check_string(self.id, src, "id"))
        shape = check_shape(self.shape, src, "shape")
        f = check_vec3(self.from_m, src, "from_m")
        object.__setattr__(self, "from_m", f)
        object.__setattr__(self, "to_m", check_vec3(self.to_m, src, "to_m"))
        object.__setattr__(self, "speed_mps", check_number(self.speed_mps, src, "speed_mps", ge=0))
        object.__setattr__(self, "motion", check_string(self.motion, src, "motion", _MOTIONS))
        if not np.allclose(shape.reference_point_m, f, rtol=0.0, atol=1e-9):
            raise fail(src, "shape", f"must be placed at from_m {f}, its reference point is "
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


def dynamic_from_raw(raw: Any, src: str, path: str, index: int) -> DynamicObstacle:
    kind = shape_kind(raw, src, path)
    check_mapping(raw, src, path, ("type",) + SIZE_KEYS[kind] + ("from", "to", "speed"), ("id", "motion"))
    f = check_vec3(raw["from"], src, field_key(path, "from"))
    to = check_vec3(raw["to"], src, field_key(path, "to"))
    speed = check_number(raw["speed"], src, field_key(path, "speed"), ge=0)
    ident = check_string(raw["id"], src, field_key(path, "id")) if "id" in raw else f"D{index + 1}"
    motion = check_string(raw["motion"], src, field_key(path, "motion"), _MOTIONS) if "motion" in raw else "stop"
    shape = shape_from_fields(kind, raw, f, src, path)
    return DynamicObstacle(ident, shape, f, to, speed, motion)


def dynamic_to_dict(d: DynamicObstacle) -> Dict[str, Any]:
    out: Dict[str, Any] = {"id": d.id}
    sd = shape_to_dict(d.shape)
    out["type"] = sd.pop("type")
    sd.pop(POSITION_KEY[out["type"]])
    out.update(sd)
    out["from"] = list(d.from_m)
    out["to"] = list(d.to_m)
    out["speed"] = d.speed_mps
    out["motion"] = d.motion
    return out
