"""Static obstacle shapes in the scenario file (spec §3.1, Table 1) and their checks: ``{type: sphere,
center, radius}``, ``{type: cylinder, base_center, radius, height}`` (vertical axis, bottom centre),
``{type: cuboid, center, size}`` (axis-aligned)."""
from __future__ import annotations

from typing import Any, Dict, Mapping

from ..geometry import Cuboid, Cylinder, Shape, Sphere, Vec3
from .fields import check_mapping, check_number, check_string, check_vec3, fail, field_key, type_name

__all__ = ["POSITION_KEY", "SIZE_KEYS", "shape_from_fields", "shape_kind", "static_shape_from_raw", "check_shape",
           "shape_to_dict"]

_SHAPE_TYPES = ("sphere", "cylinder", "cuboid")
# file keys per type: position key, size keys
POSITION_KEY = {"sphere": "center", "cylinder": "base_center", "cuboid": "center"}
SIZE_KEYS = {"sphere": ("radius",), "cylinder": ("radius", "height"), "cuboid": ("size",)}


def shape_from_fields(kind: str, raw: Mapping, position: Vec3, src: str, path: str) -> Shape:
    if kind == "sphere":
        return Sphere(position, check_number(raw["radius"], src, field_key(path, "radius"), gt=0))
    if kind == "cylinder":
        return Cylinder(position, check_number(raw["radius"], src, field_key(path, "radius"), gt=0),
                        check_number(raw["height"], src, field_key(path, "height"), gt=0))
    return Cuboid(position, check_vec3(raw["size"], src, field_key(path, "size"), gt=0))


def shape_kind(raw: Any, src: str, path: str) -> str:
    if not isinstance(raw, Mapping):
        raise fail(src, path, f"expected a mapping, got {type_name(raw)}")
    if "type" not in raw:
        raise fail(src, field_key(path, "type"), "missing required key")
    return check_string(raw["type"], src, field_key(path, "type"), _SHAPE_TYPES)


def static_shape_from_raw(raw: Any, src: str, path: str) -> Shape:
    kind = shape_kind(raw, src, path)
    pos_key = POSITION_KEY[kind]
    check_mapping(raw, src, path, ("type", pos_key) + SIZE_KEYS[kind])
    return shape_from_fields(kind, raw, check_vec3(raw[pos_key], src, field_key(path, pos_key)), src, path)


def check_shape(shape: Any, src: str, path: str) -> Shape:
    """Validate a Shape instance (types, finiteness, positive sizes)."""
    if isinstance(shape, Sphere):
        return Sphere(check_vec3(shape.center_m, src, field_key(path, "center_m")),
                      check_number(shape.radius_m, src, field_key(path, "radius_m"), gt=0))
    if isinstance(shape, Cylinder):
        return Cylinder(check_vec3(shape.base_center_m, src, field_key(path, "base_center_m")),
                        check_number(shape.radius_m, src, field_key(path, "radius_m"), gt=0),
                        check_number(shape.height_m, src, field_key(path, "height_m"), gt=0))
    if isinstance(shape, Cuboid):
        return Cuboid(check_vec3(shape.center_m, src, field_key(path, "center_m")),
                      check_vec3(shape.size_m, src, field_key(path, "size_m"), gt=0))
    raise fail(src, path, f"expected Sphere, Cylinder or Cuboid, got {type_name(shape)}")


def shape_to_dict(shape: Shape) -> Dict[str, Any]:
    """Scenario-file form of a static obstacle (inverse of the loader)."""
    if isinstance(shape, Sphere):
        return {"type": "sphere", "center": list(shape.center_m), "radius": shape.radius_m}
    if isinstance(shape, Cylinder):
        return {"type": "cylinder", "base_center": list(shape.base_center_m), "radius": shape.radius_m,
                "height": shape.height_m}
    if isinstance(shape, Cuboid):
        return {"type": "cuboid", "center": list(shape.center_m), "size": list(shape.size_m)}
    raise TypeError(f"shape: expected Sphere, Cylinder or Cuboid, got {type_name(shape)}")
