"""Tests for mcss_core.config (spec §1.1–§1.3, §3.1, §3.4, §10.6 Fig. 20)."""
import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_core.config import (CableConfig, ConfigError, DynamicObstacle, data_dir, ObjectConfig, RigConfig, RobotConfig,
                              Scenario, Workspace, list_rigs, list_scenarios, load_rig, load_scenario,
                              rig_from_dict, rig_to_dict, save_scenario, scenario_from_dict, scenario_to_dict)
from mcss_core.geometry import Cuboid, Cylinder, Sphere

SQ3 = math.sqrt(3.0)


# ------------------------------------------------------------------------------------------------ rigs

def test_shipped_names():
    assert list_rigs() == ["lab_rig", "paper_sim"]
    assert set(list_scenarios()) == {"scenario1", "scenario2", "scenario3", "scenario4", "scenario5",
                                     "scenario6", "env_8x8x9", "env_10x10x9", "lab"}


def test_paper_sim_values():
    rig = load_rig("paper_sim")
    assert rig.name == "paper_sim" and rig.n_robots == 3
    np.testing.assert_allclose(rig.bases_m, [[0, 5, 0], [-2.5 * SQ3, -2.5, 0], [2.5 * SQ3, -2.5, 0]], atol=1e-12)
    np.testing.assert_allclose(rig.links_m, [[4, 3, 2]] * 3)
    np.testing.assert_allclose(rig.shoulders_m[:, 2], [4, 4, 4])
    assert rig.joint_limits_rad.shape == (3, 3, 2)
    np.testing.assert_allclose(rig.joint_limits_rad[0], [[-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, 0]])
    assert rig.cable == CableConfig(5.0, 0.01)
    assert rig.object.shape == "cylinder" and rig.object.attachment == "lumped"
    assert rig.object.mass_kg == 10.0
    assert rig.object.bounding_radius_m == pytest.approx(0.2121, abs=1e-4)  # spec §13
    assert rig.object_clearance_m == pytest.approx(0.2121 + 0.05, abs=1e-4)
    assert rig.tension_limits_n == (5.0, 100.0)
    assert (rig.robot_end_radius_m, rig.safety_margin_m, rig.min_robot_separation_m) == (0.1, 0.05, 1.0)
    np.testing.assert_allclose(rig.gravity_vector_mps2, [0, 0, -9.81])
    np.testing.assert_allclose(rig.attachment_offsets_m, [[0, 0, 0.15]] * 3)
    np.testing.assert_allclose(rig.base_centroid_m, 0, atol=1e-12)
    assert rig.base_circumradius_m == pytest.approx(5.0)


def test_lab_rig_values():
    rig = load_rig("lab_rig")
    np.testing.assert_allclose(rig.bases_m, [[0, -2 * SQ3 / 3, 0], [-1, SQ3 / 3, 0], [1, SQ3 / 3, 0]], atol=1e-12)
    np.testing.assert_allclose(rig.links_m, [[0.92, 0.69, 0.46]] * 3)
    assert rig.cable == CableConfig(1.25, 0.005)
    assert (rig.object.shape, rig.object.mass_kg, rig.object.radius_m) == ("sphere", 2.0, 0.07)
    assert rig.object.height_m == pytest.approx(0.14)
    assert rig.object.bounding_radius_m == 0.07
    assert rig.object_clearance_m == pytest.approx(0.08)
    assert rig.tension_limits_n == (0.5, 20.0)
    assert (rig.robot_end_radius_m, rig.safety_margin_m, rig.min_robot_separation_m) == (0.03, 0.01, 0.2)
    np.testing.assert_allclose(rig.attachment_offsets_m, [[0, 0, 0.07]] * 3)
    assert rig.base_circumradius_m == pytest.approx(2 * SQ3 / 3)


def test_shipped_yaml_values_are_commented():
    """Every value line of the shipped rig files carries a unit/source comment or belongs to a block that does."""
    for name in list_rigs():
        text = (data_dir() / "rigs" / f"{name}.yaml").read_text()
        assert "PAPER" in text and "DESIGN CHOICE" in text
        for line in text.splitlines():
            s = line.strip()
            if s and not s.startswith("#") and ":" in s and not s.endswith(":") and not s.startswith("- ["):
                assert "#" in s or s.startswith("name:"), f"{name}: uncommented value line {s!r}"


@pytest.mark.parametrize("name", ["paper_sim", "lab_rig"])
@pytest.mark.parametrize("ext", [".yaml", ".json"])
def test_rig_round_trip(tmp_path, name, ext):
    rig = load_rig(name)
    d = rig_to_dict(rig)
    assert rig_from_dict(d, "x") == rig
    p = tmp_path / f"r{ext}"
    p.write_text(yaml.safe_dump(d) if ext == ".yaml" else json.dumps(d))
    assert load_rig(p) == rig
    assert load_rig(str(p)) == rig


def test_with_robot_count_reproduces_paper_sim_and_spacing():
    rig = load_rig("paper_sim")
    r3 = rig.with_robot_count(3)
    np.testing.assert_allclose(r3.bases_m, rig.bases_m, atol=1e-12)
    for n in (2, 3, 4, 5):
        rn = rig.with_robot_count(n)
        assert rn.n_robots == n
        b = rn.bases_m
        np.testing.assert_allclose(np.linalg.norm(b[:, :2], axis=1), 5.0)
        np.testing.assert_allclose(b[0], [0.0, 5.0, 0.0], atol=1e-12)       # azimuth 90°
        az = np.arctan2(b[:, 1], b[:, 0])
        np.testing.assert_allclose(np.mod(np.diff(az), 2 * np.pi), 2 * np.pi / n)   # equally spaced, CCW
        np.testing.assert_allclose(rn.links_m, [[4, 3, 2]] * n)
        assert rn.cable == rig.cable and rn.object == rig.object
    for bad in (1, 6, 2.5, True):
        with pytest.raises(ValueError):
            rig.with_robot_count(bad)


def test_attachment_offsets():
    cyl = ObjectConfig(10.0, "cylinder", 0.15, 0.3, "distinct")
    off = cyl.attachment_offsets_m(3)
    np.testing.assert_allclose(off[:, 2], 0.15)
    np.testing.assert_allclose(np.linalg.norm(off[:, :2], axis=1), 0.15)
    np.testing.assert_allclose(off[0], [0.0, 0.15, 0.15], atol=1e-12)   # default: equal spacing from 90°
    sph = ObjectConfig(2.0, "sphere", 0.07, None, "distinct")
    off = sph.attachment_offsets_m(4, [0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi])
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), 0.07)
    np.testing.assert_allclose(off[:, 2], 0.07 * math.sqrt(0.5))         # 45° latitude
    np.testing.assert_allclose(off[0], [0.07 * math.sqrt(0.5), 0, 0.07 * math.sqrt(0.5)], atol=1e-12)
    # rig-level distinct points follow the real base azimuths (lab bases: 270°, 150°, 30°)
    lab = load_rig("lab_rig")
    lab_d = RigConfig(lab.name, lab.gravity_mps2, lab.robots, lab.cable,
                      ObjectConfig(2.0, "sphere", 0.07, 0.14, "distinct"), lab.tension_limits_n,
                      lab.robot_end_radius_m, lab.safety_margin_m, lab.min_robot_separation_m)
    off = lab_d.attachment_offsets_m
    np.testing.assert_allclose(np.arctan2(off[:, 1], off[:, 0]), np.deg2rad([-90, 150, 30]), atol=1e-12)
    with pytest.raises(ValueError):
        sph.attachment_offsets_m(3, [0.0, 1.0])


def test_object_config_rules():
    assert ObjectConfig(1.0, "sphere", 0.1).height_m == pytest.approx(0.2)
    assert ObjectConfig(1.0, "cylinder", 0.15, 0.3).bounding_radius_m == pytest.approx(math.sqrt(0.0225 + 0.0225))
    with pytest.raises(ConfigError, match="height_m: required for a cylinder"):
        ObjectConfig(1.0, "cylinder", 0.15)
    with pytest.raises(ConfigError, match="height_m: for a sphere must equal 2"):
        ObjectConfig(1.0, "sphere", 0.1, 0.3)
    with pytest.raises(ConfigError, match="ObjectConfig: attachment: must be one of"):
        ObjectConfig(1.0, "sphere", 0.1, None, "glued")
    np.testing.assert_allclose(ObjectConfig(10.0, "cylinder", 0.15, 0.3).inertia_kgm2,
                               [10 * (3 * 0.0225 + 0.09) / 12] * 2 + [0.5 * 10 * 0.0225])


def test_dataclass_direct_validation_messages():
    with pytest.raises(ConfigError, match=r"^RobotConfig: links_m\[2\]: must be > 0"):
        RobotConfig((0, 0, 0), (1, 1, -1), ((-1, 1), (-1, 1), (-1, 1)))
    with pytest.raises(ConfigError, match=r"^RobotConfig: joint_limits_rad\[1\]: lower limit must be < upper"):
        RobotConfig((0, 0, 0), (1, 1, 1), ((-1, 1), (1, 1), (-1, 1)))
    with pytest.raises(ConfigError, match=r"^CableConfig: length_m: must be finite"):
        CableConfig(float("nan"), 0.01)
    with pytest.raises(ConfigError, match=r"^Workspace: min_m\[2\]: must be < max"):
        Workspace((0, 0, 1), (1, 1, 1))
    rig = load_rig("paper_sim")
    with pytest.raises(ConfigError, match=r"^RigConfig: robots: expected 2 to 5 robots"):
        RigConfig("x", 9.81, rig.robots[:1], rig.cable, rig.object, (5, 100), 0.1, 0.05, 1.0)
    with pytest.raises(ConfigError, match=r"^RigConfig: tension_limits_n: Tmin must be < Tmax"):
        RigConfig("x", 9.81, rig.robots, rig.cable, rig.object, (5, 5), 0.1, 0.05, 1.0)


def _rig_dict():
    return rig_to_dict(load_rig("paper_sim"))


def _set(d, path, value):
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value


def _del(d, path):
    for k in path[:-1]:
        d = d[k]
    del d[path[-1]]


def _mut_set(path, value):
    return lambda d: _set(d, path, value)


def _mut_del(path):
    return lambda d: _del(d, path)


def _three_robots_to(n):
    def f(d):
        d["robots"] = [copy.deepcopy(d["robots"][0]) for _ in range(n)]
        for i, r in enumerate(d["robots"]):
            r["base_m"] = [float(i), 0.0, 0.0]
    return f


RIG_CASES = [
    ("missing name", _mut_del(("name",)), "name", "missing required key"),
    ("unknown top key", _mut_set(("gravity",), 9.81), "gravity", "unknown key"),
    ("name not string", _mut_set(("name",), 3), "name", "expected a string"),
    ("gravity zero", _mut_set(("gravity_mps2",), 0.0), "gravity_mps2", "must be > 0"),
    ("gravity string", _mut_set(("gravity_mps2",), "9.81"), "gravity_mps2", "expected a number"),
    ("gravity bool", _mut_set(("gravity_mps2",), True), "gravity_mps2", "expected a number"),
    ("one robot", lambda d: d.__setitem__("robots", d["robots"][:1]), "robots", "expected 2 to 5"),
    ("six robots", _three_robots_to(6), "robots", "expected 2 to 5"),
    ("robots not list", _mut_set(("robots",), {"a": 1}), "robots", "expected a list"),
    ("robot unknown key", _mut_set(("robots", 1, "yaw"), 0.0), "robots[1].yaw", "unknown key"),
    ("robot missing links", _mut_del(("robots", 2, "links_m")), "robots[2].links_m", "missing required key"),
    ("negative link", _mut_set(("robots", 1, "links_m", 2), -1.0), "robots[1].links_m[2]", "must be > 0"),
    ("zero link", _mut_set(("robots", 0, "links_m", 0), 0), "robots[0].links_m[0]", "must be > 0"),
    ("links wrong length", _mut_set(("robots", 0, "links_m"), [4.0, 3.0]), "robots[0].links_m", "expected 3"),
    ("base nan", _mut_set(("robots", 2, "base_m", 1), float("nan")), "robots[2].base_m[1]", "finite"),
    ("base inf", _mut_set(("robots", 0, "base_m", 0), float("inf")), "robots[0].base_m[0]", "finite"),
    ("coincident bases", _mut_set(("robots", 1, "base_m"), [0.0, 5.0, 0.0]), "robots[1].base_m", "coincides"),
    ("joint lo>=hi", _mut_set(("robots", 1, "joint_limits_rad", 2), [0.5, -0.5]), "robots[1].joint_limits_rad[2]",
     "lower limit must be < upper"),
    ("joint lo==hi", _mut_set(("robots", 0, "joint_limits_rad", 0), [1.0, 1.0]), "robots[0].joint_limits_rad[0]",
     "lower limit"),
    ("joint pair length", _mut_set(("robots", 0, "joint_limits_rad", 1), [0.0]), "robots[0].joint_limits_rad[1]",
     "expected 2"),
    ("joint limits count", _mut_set(("robots", 0, "joint_limits_rad"), [[0, 1]] * 2), "robots[0].joint_limits_rad",
     "expected 3"),
    ("cable missing", _mut_del(("cable",)), "cable", "missing required key"),
    ("cable length zero", _mut_set(("cable", "length_m"), 0.0), "cable.length_m", "must be > 0"),
    ("cable radius negative", _mut_set(("cable", "radius_m"), -0.01), "cable.radius_m", "must be > 0"),
    ("cable unknown key", _mut_set(("cable", "stiffness"), 1.0), "cable.stiffness", "unknown key"),
    ("mass zero", _mut_set(("object", "mass_kg"), 0.0), "object.mass_kg", "must be > 0"),
    ("bad shape", _mut_set(("object", "shape"), "cube"), "object.shape", "must be one of"),
    ("cylinder no height", _mut_del(("object", "height_m")), "object.height_m", "required for a cylinder"),
    ("sphere wrong height", lambda d: d["object"].update(shape="sphere", height_m=0.5), "object.height_m",
     "must equal 2*radius_m"),
    ("bad attachment", _mut_set(("object", "attachment"), "hook"), "object.attachment", "must be one of"),
    ("object radius string", _mut_set(("object", "radius_m"), "0.15"), "object.radius_m", "expected a number"),
    ("tmin negative", _mut_set(("tension_limits_n",), [-1.0, 100.0]), "tension_limits_n[0]", "must be >= 0"),
    ("tmin >= tmax", _mut_set(("tension_limits_n",), [100.0, 5.0]), "tension_limits_n", "Tmin must be < Tmax"),
    ("tension length", _mut_set(("tension_limits_n",), [5.0]), "tension_limits_n", "expected 2"),
    ("end radius zero", _mut_set(("robot_end_radius_m",), 0.0), "robot_end_radius_m", "must be > 0"),
    ("margin negative", _mut_set(("safety_margin_m",), -0.05), "safety_margin_m", "must be >= 0"),
    ("separation zero", _mut_set(("min_robot_separation_m",), 0), "min_robot_separation_m", "must be > 0"),
    ("separation missing", _mut_del(("min_robot_separation_m",)), "min_robot_separation_m", "missing"),
    ("target over band", _mut_set(("tension_target_n",), 95.0), "tension_target_n", "outside the band [14.5, 90.5]"),
    ("target below m g / n", lambda d: d.update(tension_target_n=30.0, tension_band_margin=0.0), "tension_target_n",
     "not above m g / n = 32.7 N"),
    ("target string", _mut_set(("tension_target_n",), "40"), "tension_target_n", "expected a number"),
    ("band margin half", _mut_set(("tension_band_margin",), 0.5), "tension_band_margin", "below 0.5"),
    ("band margin negative", _mut_set(("tension_band_margin",), -0.1), "tension_band_margin", "must be >= 0"),
]


def test_tension_target_and_band():
    """The shipped rigs' levels at rest (spec §15.1), the band with its margin, the default when a rig file
    has none (cables 30° from vertical), and the target scaled with the robot count (same cable angle)."""
    sim, lab = load_rig("paper_sim"), load_rig("lab_rig")
    assert (sim.tension_target_n, lab.tension_target_n) == (40.0, 8.0)
    assert sim.tension_band_n == pytest.approx((14.5, 90.5)) and lab.tension_band_n == pytest.approx((2.45, 18.05))
    d = _rig_dict()
    del d["tension_target_n"], d["tension_band_margin"]
    r = rig_from_dict(d)
    assert r.tension_target_n == pytest.approx(10.0 * 9.81 / 3 / np.cos(np.radians(30.0)))
    assert r.tension_band_margin == 0.1
    assert rig_from_dict(rig_to_dict(sim)) == sim
    assert sim.with_robot_count(4).tension_target_n == pytest.approx(30.0)


@pytest.mark.parametrize("ext", [".yaml", ".json"])
@pytest.mark.parametrize("case", RIG_CASES, ids=[c[0] for c in RIG_CASES])
def test_malformed_rig_field(tmp_path, case, ext):
    _, mutate, field, problem = case
    d = _rig_dict()
    mutate(d)
    p = tmp_path / f"bad_rig{ext}"
    if ext == ".json":
        text = json.dumps(d)  # NaN/Infinity are written as JSON extensions, which the loader rejects
        if "NaN" in text or "Infinity" in text:
            text = yaml.safe_dump(d)
            p = tmp_path / "bad_rig.yaml"
    else:
        text = yaml.safe_dump(d)
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_rig(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: {field}: "), msg
    assert problem in msg, msg


def test_rig_file_level_errors(tmp_path):
    p = tmp_path / "dup.yaml"
    p.write_text("name: a\nname: b\n")
    with pytest.raises(ConfigError, match=r"dup\.yaml: <root>: invalid YAML: .*duplicate key 'name'"):
        load_rig(p)
    p = tmp_path / "dup.json"
    p.write_text('{"name": "a", "name": "b"}')
    with pytest.raises(ConfigError, match=r"dup\.json: <root>: invalid JSON: duplicate key 'name'"):
        load_rig(p)
    p = tmp_path / "nan.json"
    d = _rig_dict()
    d["gravity_mps2"] = float("nan")
    p.write_text(json.dumps(d))
    with pytest.raises(ConfigError, match=r"nan\.json: <root>: invalid JSON: non-finite"):
        load_rig(p)
    p = tmp_path / "syntax.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match=r"syntax\.yaml: <root>: invalid YAML"):
        load_rig(p)
    p = tmp_path / "list.yaml"
    p.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=r"list\.yaml: <root>: expected a mapping"):
        load_rig(p)
    with pytest.raises(ConfigError, match="unsupported file extension"):
        load_rig(tmp_path / "rig.txt")
    with pytest.raises(ConfigError, match="file not found"):
        load_rig(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="unknown shipped rig"):
        load_rig("no_such_rig")


# ------------------------------------------------------------------------------------------- workspace

def test_workspace_contains():
    ws = Workspace((-3, -3, 0), (3, 3, 9))
    assert ws.contains([0, 0, 0]) and ws.contains([3, 3, 9]) and not ws.contains([0, 0, -1e-9])
    pts = np.array([[[0, 0, 1], [4, 0, 1]], [[0, -3.1, 1], [2.9, 2.9, 8.9]]])
    np.testing.assert_array_equal(ws.contains(pts), [[True, False], [False, True]])
    np.testing.assert_allclose(ws.size_m, [6, 6, 9])
    with pytest.raises(ValueError):
        ws.contains(np.zeros((4, 2)))


# ------------------------------------------------------------------------------------- dynamic obstacles

def _s1():
    return DynamicObstacle("S1", Sphere((1.3, 0.0, 2.5), 0.25), (1.3, 0.0, 2.5), (-1.0, 0.0, 3.0), 0.1)


def test_dynamic_obstacle_motion():
    s1 = _s1()
    d = math.hypot(2.3, 0.5)
    assert s1.travel_distance_m == pytest.approx(d)
    assert s1.arrival_time_s == pytest.approx(d / 0.1)                    # 23.5 s (spec §3.4)
    np.testing.assert_allclose(s1.position_at(0.0), [1.3, 0.0, 2.5])
    np.testing.assert_allclose(s1.position_at(s1.arrival_time_s), [-1.0, 0.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(s1.position_at(1000.0), [-1.0, 0.0, 3.0], atol=1e-12)   # stops at `to`
    np.testing.assert_allclose(s1.position_at(-5.0), [1.3, 0.0, 2.5])                  # before start
    mid = s1.position_at(0.5 * s1.arrival_time_s)
    np.testing.assert_allclose(mid, [0.15, 0.0, 2.75], atol=1e-12)
    t = np.linspace(-1.0, 40.0, 57)
    vec = s1.position_at(t)
    assert vec.shape == (57, 3)
    np.testing.assert_allclose(vec, np.array([s1.position_at(float(x)) for x in t]))
    assert s1.position_at(np.zeros((2, 4))).shape == (2, 4, 3)
    np.testing.assert_allclose(s1.velocity_at(1.0), 0.1 * np.array([-2.3, 0.0, 0.5]) / d)
    np.testing.assert_allclose(s1.velocity_at(100.0), 0.0)
    assert s1.velocity_at(t).shape == (57, 3)
    sh = s1.shape_at(10.0)
    assert isinstance(sh, Sphere) and sh.radius_m == 0.25
    np.testing.assert_allclose(sh.center_m, s1.position_at(10.0))
    with pytest.raises(ValueError):
        s1.shape_at(np.array([1.0, 2.0]))
    with pytest.raises(ValueError):
        s1.position_at([0.0, np.nan])


def test_dynamic_obstacle_static_pingpong_and_cylinder():
    still = DynamicObstacle("X", Cuboid((0, 0, 1), (0.1, 0.1, 0.2)), (0, 0, 1), (1, 1, 1), 0.0)
    np.testing.assert_allclose(still.position_at(np.array([0.0, 5.0, 1e6])), [[0, 0, 1]] * 3)
    assert still.arrival_time_s == math.inf
    pp = DynamicObstacle("P", Sphere((0, 0, 1), 0.1), (0, 0, 1), (1, 0, 1), 0.5, motion="ping_pong")
    np.testing.assert_allclose(pp.position_at([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])[:, 0], [0, 0.5, 1, 0.5, 0, 0.5])
    np.testing.assert_allclose(pp.velocity_at(3.0), [-0.5, 0, 0])
    c1 = DynamicObstacle("C1", Cylinder((-1, -0.5, 1.5), 0.2, 0.6), (-1, -0.5, 1.5), (1, 0, 1.5), 0.1)
    sh = c1.shape_at(c1.arrival_time_s + 1.0)
    np.testing.assert_allclose(sh.base_center_m, [1, 0, 1.5], atol=1e-12)     # bottom-centre reference
    np.testing.assert_allclose(sh.geometric_center_m, [1, 0, 1.8], atol=1e-12)
    with pytest.raises(ConfigError, match="shape: must be placed at from_m"):
        DynamicObstacle("Z", Sphere((0, 0, 0), 0.1), (1, 0, 0), (2, 0, 0), 0.1)
    with pytest.raises(ConfigError, match="speed_mps: must be >= 0"):
        DynamicObstacle("Z", Sphere((0, 0, 0), 0.1), (0, 0, 0), (2, 0, 0), -0.1)


@settings(max_examples=60, deadline=None)
@given(t=st.floats(-10, 100), speed=st.floats(0, 2),
       a=st.tuples(*[st.floats(-5, 5)] * 3), b=st.tuples(*[st.floats(-5, 5)] * 3))
def test_dynamic_position_property(t, speed, a, b):
    d = DynamicObstacle("D", Sphere(a, 0.2), a, b, speed)
    p = d.position_at(t)
    a_, b_ = np.array(a), np.array(b)
    L = np.linalg.norm(b_ - a_)
    travelled = np.linalg.norm(p - a_)
    assert travelled == pytest.approx(min(speed * max(t, 0.0), L), abs=1e-9)
    assert np.linalg.norm(p - a_) + np.linalg.norm(b_ - p) == pytest.approx(L, abs=1e-9)  # on the segment


# -------------------------------------------------------------------------------------------- scenarios

def test_shipped_scenarios_load():
    for name in list_scenarios():
        s = load_scenario(name)
        assert s.name == name
        assert s.seed is not None and s.description and s.generator["seed"] == s.seed
        assert s.workspace.contains(np.array(s.start_m)) and s.workspace.contains(np.array(s.goal_m))
        if name == "lab":
            assert s.rig.name == "lab_rig" and len(s.static_obstacles) == 4
            (b1,) = s.dynamic_obstacles
            assert b1.id == "B1" and isinstance(b1.shape, Cuboid) and b1.shape.size_m == (0.1, 0.1, 0.2)
            assert (b1.from_m, b1.to_m, b1.speed_mps) == ((-0.25, 0.48, 0.2), (0.35, -0.25, 0.2), 0.1)
        else:
            assert s.rig.name == "paper_sim"
            s1, c1 = s.dynamic_obstacles
            assert (s1.id, s1.from_m, s1.to_m, s1.speed_mps) == ("S1", (1.3, 0, 2.5), (-1, 0, 3), 0.1)
            assert s1.shape.radius_m == 0.25
            assert (c1.id, c1.from_m, c1.to_m) == ("C1", (-1, -0.5, 1.5), (1, 0, 1.5))
            assert (c1.shape.radius_m, c1.shape.height_m) == (0.2, 0.6)
    s1 = load_scenario("scenario1")
    assert (s1.start_m, s1.goal_m) == ((0, 2, 1), (0, -2, 3))
    assert s1.workspace == Workspace((-3, -3, 0), (3, 3, 9)) and len(s1.static_obstacles) == 12
    assert (load_scenario("scenario2").start_m, load_scenario("scenario2").goal_m) == ((-2, 2, 2), (2, -2, 4))
    assert load_scenario("env_10x10x9").workspace == Workspace((-5, -5, 0), (5, 5, 9))


@pytest.mark.parametrize("name", ["scenario1", "lab"])
@pytest.mark.parametrize("ext", [".json", ".yaml", ".yml"])
def test_scenario_round_trip(tmp_path, name, ext):
    s = load_scenario(name)
    assert scenario_from_dict(scenario_to_dict(s)) == s
    p = save_scenario(s, tmp_path / f"copy{ext}")
    back = load_scenario(p)
    assert back == s
    assert scenario_to_dict(back) == scenario_to_dict(s)


def test_scenario_round_trip_rig_path(tmp_path):
    """A rig given by path is resolved relative to the scenario file and survives a save elsewhere."""
    (tmp_path / "rigs").mkdir()
    rig = load_rig("lab_rig")
    d = rig_to_dict(rig)
    d["name"] = "my_rig"
    (tmp_path / "rigs" / "my_rig.yaml").write_text(yaml.safe_dump(d))
    sd = scenario_to_dict(load_scenario("lab"))
    sd["rig"] = "rigs/my_rig.yaml"
    sd["dynamic_obstacles"][0].pop("id")      # optional id gets a default
    sd["dynamic_obstacles"][0].pop("motion")  # optional motion defaults to stop
    sd.pop("seed")
    sd.pop("description")
    sd.pop("generator")
    (tmp_path / "scen").mkdir()
    p = tmp_path / "scen" / "s.json"
    p.write_text(json.dumps(sd))
    with pytest.raises(ConfigError, match=r"s\.json: rig: cannot load rig 'rigs/my_rig\.yaml'.*file not found"):
        load_scenario(p)
    p2 = tmp_path / "s.json"
    p2.write_text(json.dumps(sd))
    s = load_scenario(p2)
    assert s.rig.name == "my_rig" and Path(s.rig_ref).is_absolute()
    assert s.seed is None and s.description == "" and s.generator is None
    assert s.dynamic_obstacles[0].id == "D1" and s.dynamic_obstacles[0].motion == "stop"
    (tmp_path / "scen" / "deeper").mkdir()
    out = save_scenario(s, tmp_path / "scen" / "deeper" / "copy.yaml")
    assert yaml.safe_load(out.read_text())["rig"] == "../../rigs/my_rig.yaml"
    assert load_scenario(out) == s


def test_start_inside_obstacle_is_not_a_config_error():
    sd = scenario_to_dict(load_scenario("scenario5"))
    sd["static_obstacles"].append({"type": "sphere", "center": list(sd["start"]), "radius": 0.5})
    s = scenario_from_dict(sd)
    assert len(s.static_obstacles) == 7


def _scen_dict():
    return scenario_to_dict(load_scenario("scenario5"))


SCENARIO_CASES = [
    ("missing name", _mut_del(("name",)), "name", "missing required key"),
    ("unknown key", _mut_set(("obstacles",), []), "obstacles", "unknown key"),
    ("missing rig", _mut_del(("rig",)), "rig", "missing required key"),
    ("unknown rig", _mut_set(("rig",), "paper_simm"), "rig", "unknown shipped rig"),
    ("rig not string", _mut_set(("rig",), 5), "rig", "expected a string"),
    ("workspace unknown key", _mut_set(("workspace", "mid"), [0, 0, 0]), "workspace.mid", "unknown key"),
    ("workspace min>=max", _mut_set(("workspace", "min", 2), 9.0), "workspace.min[2]", "must be < max"),
    ("workspace short", _mut_set(("workspace", "max"), [3.0, 3.0]), "workspace.max", "expected 3"),
    ("start outside", _mut_set(("start",), [0.0, 2.0, -0.5]), "start", "outside the workspace"),
    ("goal outside", _mut_set(("goal",), [4.0, 0.0, 1.0]), "goal", "outside the workspace"),
    ("goal nan", _mut_set(("goal", 1), float("nan")), "goal[1]", "finite"),
    ("seed negative", _mut_set(("seed",), -1), "seed", "must be >= 0"),
    ("seed float", _mut_set(("seed",), 1.5), "seed", "expected an integer"),
    ("description not str", _mut_set(("description",), 7), "description", "expected a string"),
    ("static not list", _mut_set(("static_obstacles",), {}), "static_obstacles", "expected a list"),
    ("static bad type", _mut_set(("static_obstacles", 2, "type"), "cone"), "static_obstacles[2].type",
     "must be one of"),
    ("static missing type", _mut_del(("static_obstacles", 0, "type")), "static_obstacles[0].type", "missing"),
    ("sphere radius zero", lambda d: d["static_obstacles"].__setitem__(
        0, {"type": "sphere", "center": [0, 0, 1], "radius": 0.0}), "static_obstacles[0].radius", "must be > 0"),
    ("cylinder height negative", lambda d: d["static_obstacles"].__setitem__(
        1, {"type": "cylinder", "base_center": [0, 0, 1], "radius": 0.2, "height": -0.1}),
     "static_obstacles[1].height", "must be > 0"),
    ("cylinder uses center", lambda d: d["static_obstacles"].__setitem__(
        1, {"type": "cylinder", "center": [0, 0, 1], "radius": 0.2, "height": 0.5}),
     "static_obstacles[1].center", "unknown key"),
    ("cuboid size zero", lambda d: d["static_obstacles"].__setitem__(
        3, {"type": "cuboid", "center": [0, 0, 1], "size": [0.3, 0.0, 0.3]}), "static_obstacles[3].size[1]",
     "must be > 0"),
    ("cuboid missing size", lambda d: d["static_obstacles"].__setitem__(
        3, {"type": "cuboid", "center": [0, 0, 1]}), "static_obstacles[3].size", "missing required key"),
    ("dynamic negative speed", _mut_set(("dynamic_obstacles", 0, "speed"), -0.1), "dynamic_obstacles[0].speed",
     "must be >= 0"),
    ("dynamic inf speed", _mut_set(("dynamic_obstacles", 1, "speed"), float("inf")), "dynamic_obstacles[1].speed",
     "finite"),
    ("dynamic has position", _mut_set(("dynamic_obstacles", 0, "center"), [0, 0, 0]), "dynamic_obstacles[0].center",
     "unknown key"),
    ("dynamic missing to", _mut_del(("dynamic_obstacles", 1, "to")), "dynamic_obstacles[1].to", "missing"),
    ("dynamic bad motion", _mut_set(("dynamic_obstacles", 1, "motion"), "loop"), "dynamic_obstacles[1].motion",
     "must be one of"),
    ("dynamic duplicate id", _mut_set(("dynamic_obstacles", 1, "id"), "S1"), "dynamic_obstacles[1].id",
     "duplicate id"),
    ("dynamic radius string", _mut_set(("dynamic_obstacles", 0, "radius"), "big"), "dynamic_obstacles[0].radius",
     "expected a number"),
    ("generator not mapping", _mut_set(("generator",), [1, 2]), "generator", "expected a mapping"),
]


@pytest.mark.parametrize("case", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_malformed_scenario_field(tmp_path, case):
    _, mutate, field, problem = case
    d = _scen_dict()
    mutate(d)
    p = tmp_path / "bad_scenario.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: {field}: "), msg
    assert problem in msg, msg


def test_scenario_direct_construction_checks():
    s = load_scenario("scenario5")
    with pytest.raises(ConfigError, match=r"^Scenario: start_m: .* outside the workspace"):
        Scenario(s.name, s.rig, s.rig_ref, s.workspace, (0, 0, 10), s.goal_m, s.static_obstacles,
                 s.dynamic_obstacles)
    with pytest.raises(ConfigError, match=r"^Scenario: static_obstacles\[0\]\.radius_m: must be > 0"):
        Scenario(s.name, s.rig, s.rig_ref, s.workspace, s.start_m, s.goal_m, (Sphere((0, 0, 1), -1.0),), ())
    with pytest.raises(ConfigError, match=r"duplicate id 'S1'"):
        Scenario(s.name, s.rig, s.rig_ref, s.workspace, s.start_m, s.goal_m, (),
                 (s.dynamic_obstacles[0], s.dynamic_obstacles[0]))
    shapes = s.dynamic_shapes_at(5.0)
    np.testing.assert_allclose(shapes[0].center_m, s.dynamic_obstacles[0].position_at(5.0))


# issue 16 point 7: a rig the physics plant cannot run is refused at load, naming the field
@pytest.mark.parametrize("edit,field", [
    (lambda d: d["cable"].update(stiffness_n_per_m=0.0), "cable.stiffness_n_per_m"),
    (lambda d: d["cable"].update(stiffness_n_per_m=-1.0), "cable.stiffness_n_per_m"),
    (lambda d: d["cable"].update(damping_ns_per_m=0.0), "cable.damping_ns_per_m"),
    (lambda d: d["object"].update(mass_kg=0.0), "object.mass_kg"),
    (lambda d: d["object"].update(inertia_kgm2=[0.1, 0.0, 0.1]), "object.inertia_kgm2"),
    (lambda d: d["object"].update(inertia_kgm2=[0.1, 0.1, 0.5]), "object.inertia_kgm2"),  # no rigid body
    (lambda d: d.update(tension_limits_n=[1.0, 30.0], tension_target_n=None), "tension_limits_n"),  # < m g / 3
])
def test_a_rig_the_plant_cannot_run_is_refused_naming_the_field(edit, field):
    d = _rig_dict()
    edit(d)
    if d.get("tension_target_n") is None:
        d.pop("tension_target_n", None)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        rig_from_dict(d, "bad_rig.yaml")


def test_the_cable_and_inertia_fields_have_defaults_and_round_trip():
    d = _rig_dict()
    d["cable"].pop("stiffness_n_per_m")
    d["cable"].pop("damping_ns_per_m")
    rig = rig_from_dict(d)
    assert rig.cable.stiffness_n_per_m > 0.0 and rig.cable.damping_ns_per_m > 0.0
    np.testing.assert_allclose(rig.object.inertia_kgm2, [0.25 * 10 * 0.15 ** 2 + 10 * 0.3 ** 2 / 12] * 2
                               + [0.5 * 10 * 0.15 ** 2])  # the solid cylinder of spec §15.2
    d["object"]["inertia_kgm2"] = [0.2, 0.2, 0.1]
    rig = rig_from_dict(d)
    np.testing.assert_allclose(rig.object.inertia_kgm2, [0.2, 0.2, 0.1])
    assert rig_from_dict(rig_to_dict(rig)) == rig


def test_the_servo_block():
    """The rig file's servo (issue 17): the model the command feed-forward compensates; defaults, round
    trip, bad values named by field."""
    from mcss_core.config import load_rig, rig_from_dict, rig_to_dict

    rig = load_rig("lab_rig")
    assert (rig.servo_natural_frequency_radps, rig.servo_damping_ratio, rig.servo_max_accel_radps2) == (4.0, 1.0, 1.0)
    raw = rig_to_dict(rig)
    assert rig_from_dict(raw) == rig
    del raw["servo"]
    assert rig_from_dict(raw).servo_natural_frequency_radps == 4.0
    bad = copy.deepcopy(rig_to_dict(rig))
    bad["servo"]["natural_frequency_radps"] = 0
    with pytest.raises(ValueError, match=r"servo\.natural_frequency_radps"):
        rig_from_dict(bad, "lab.yaml")
    bad = copy.deepcopy(rig_to_dict(rig))
    bad["servo"]["omega"] = 4
    with pytest.raises(ValueError, match=r"servo\.omega.*unknown key"):
        rig_from_dict(bad, "lab.yaml")
