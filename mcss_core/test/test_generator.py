"""Tests for mcss_core.generator (spec §10.7 scenario generator and the shipped scenario set)."""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_core.config import Workspace, data_dir, list_scenarios, load_rig, load_scenario
from mcss_core.generator import (SHIPPED_NAMES, GenerationError, build_shipped_scenarios, corridor_blocking,
                                 generate_layout, generate_obstacles, main, point_solid_distances, voxel_astar)
from mcss_core.geometry import Cuboid, Cylinder, Sphere

WS = Workspace((-3.0, -3.0, 0.0), (3.0, 3.0, 9.0))
A = ((0.0, 2.0, 1.0), (0.0, -2.0, 3.0))
B = ((-2.0, 2.0, 2.0), (2.0, -2.0, 4.0))
DC = 0.15 * math.sqrt(2.0) + 0.05   # paper_sim payload: sqrt(0.3²/4 + 0.15²) + s_th


def _bound(s):
    """Table 1 bounding radius, computed independently of the module under test."""
    if isinstance(s, Sphere):
        return s.radius_m
    if isinstance(s, Cylinder):
        return math.sqrt(s.height_m ** 2 / 4 + s.radius_m ** 2)
    return math.sqrt(sum(c * c for c in s.size_m)) / 2


def _centre(s):
    if isinstance(s, Cylinder):
        return np.array(s.base_center_m) + [0, 0, s.height_m / 2]
    return np.array(s.center_m)


def _seg_dist(c, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0, 1)
    return np.linalg.norm(c - (a + t * (b - a)))


def _check_rules(obstacles, start, goal, ws, dc, gap=0.55, min_block=3, endpoint_extra=0.3):
    """All §10.7 rejection and validity rules, independently re-implemented."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    cs = [_centre(s) for s in obstacles]
    rs = [_bound(s) for s in obstacles]
    for c, r in zip(cs, rs):
        assert c[2] - r >= 0.0                                           # above ground
        assert np.all(c >= ws.min_m) and np.all(c <= ws.max_m)          # inside the box
        assert np.linalg.norm(c - start) >= r + dc + endpoint_extra - 1e-12
        assert np.linalg.norm(c - goal) >= r + dc + endpoint_extra - 1e-12
    for i in range(len(cs)):
        for j in range(i):
            assert np.linalg.norm(cs[i] - cs[j]) >= rs[i] + rs[j] + gap - 1e-12    # spacing rule
    blocking = sum(_seg_dist(c, start, goal) < r + dc for c, r in list(zip(cs, rs))[:6])
    assert blocking >= min_block                                          # min_block rule


def _assert_path_free(res, obstacles, start, goal, ws, dc, voxel):
    assert res.found
    p = res.path_m
    np.testing.assert_allclose(p[0], start)
    np.testing.assert_allclose(p[-1], goal)
    inner = p[1:-1]
    assert np.all(ws.contains(inner))
    steps = np.linalg.norm(np.diff(inner, axis=0), axis=1)
    assert np.all(steps <= math.sqrt(3) * voxel + 1e-9) and np.all(steps > 0)
    assert res.length_m == pytest.approx(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)), abs=1e-9)
    assert res.length_m >= np.linalg.norm(np.subtract(goal, start)) - 1e-12
    # Every lattice node of the path keeps the inflated clearance (independent exact distances).
    for s in obstacles:
        if isinstance(s, Sphere):
            d = np.linalg.norm(inner - s.center_m, axis=1) - s.radius_m
        elif isinstance(s, Cylinder):
            gc = _centre(s)
            dr = np.maximum(np.hypot(inner[:, 0] - gc[0], inner[:, 1] - gc[1]) - s.radius_m, 0)
            dz = np.maximum(np.abs(inner[:, 2] - gc[2]) - s.height_m / 2, 0)
            d = np.hypot(dr, dz)
        else:
            d = np.linalg.norm(np.maximum(np.abs(inner - s.center_m) - np.array(s.size_m) / 2, 0), axis=1)
        assert np.all(d >= dc)


# -------------------------------------------------------------------------------- shipped scenario set

def test_regenerating_shipped_set_is_byte_identical(tmp_path):
    paths = build_shipped_scenarios(tmp_path)
    assert set(paths) == set(SHIPPED_NAMES) == set(list_scenarios())
    committed = data_dir() / "scenarios"
    for name, p in paths.items():
        assert p.read_bytes() == (committed / f"{name}.json").read_bytes(), name


@pytest.mark.parametrize("name", SHIPPED_NAMES)
def test_shipped_scenario_properties(name):
    s = load_scenario(name)
    gen = s.generator
    scale = gen["length_scale"]
    dc = gen["object_clearance_m"]
    assert dc == pytest.approx(s.rig.object_clearance_m)
    assert gen["seed"] == s.seed and gen["count_used"] == len(s.static_obstacles)
    _check_rules(s.static_obstacles, s.start_m, s.goal_m, s.workspace, dc, gap=gen["gap_m"],
                 min_block=gen["min_block"], endpoint_extra=0.3 * scale)
    res = voxel_astar(s.static_obstacles, s.start_m, s.goal_m, s.workspace, dc, gen["voxel_m"])
    _assert_path_free(res, s.static_obstacles, s.start_m, s.goal_m, s.workspace, dc, gen["voxel_m"])
    assert round(res.length_m, 4) == gen["astar_path_length_m"]
    # every stored coordinate/size is rounded to 1e-4 m
    raw = json.loads((data_dir() / "scenarios" / f"{name}.json").read_text())
    for ob in raw["static_obstacles"]:
        for k, v in ob.items():
            for x in (v if isinstance(v, list) else [v] if isinstance(v, float) else []):
                assert abs(x * 1e4 - round(x * 1e4)) < 1e-6, (name, k, x)


def test_shipped_nested_sets_and_layouts():
    s1, s3, s5 = (load_scenario(n) for n in ("scenario1", "scenario3", "scenario5"))
    s2, s4, s6 = (load_scenario(n) for n in ("scenario2", "scenario4", "scenario6"))
    assert (len(s1.static_obstacles), len(s3.static_obstacles), len(s5.static_obstacles)) == (12, 9, 6)
    assert s3.static_obstacles == s1.static_obstacles[:9] and s5.static_obstacles == s1.static_obstacles[:6]
    assert s4.static_obstacles == s2.static_obstacles[:9] and s6.static_obstacles == s2.static_obstacles[:6]
    assert s1.static_obstacles[:6] != s2.static_obstacles[:6]
    assert (s1.seed, s2.seed, load_scenario("env_8x8x9").seed, load_scenario("env_10x10x9").seed,
            load_scenario("lab").seed) == (0, 1, 2, 3, 4)
    # the shipped seed-0 layout is what the generator returns for seed 0 (prefix property included)
    rig = load_rig("paper_sim")
    lay = generate_obstacles(0, 12, A[0], A[1], WS, rig.object_clearance_m, rig=rig)
    assert tuple(lay) == s1.static_obstacles


def test_shipped_scenarios_keep_the_endpoint_cables_clear():
    """With the least-variance robot ends at the start and goal, no cable or robot end of any shipped
    scenario comes within the safety margin of a static obstacle (exact geometry), so every motion can
    start and end collision-free. The spec's rules alone allowed a cable through an obstacle at (0,2,1)."""
    from mcss_core.collision import SystemGeometry, system_clearances
    from mcss_core.geometry import ObstacleSet
    from mcss_core.statics import place_anchors_rig

    for name in ("scenario1", "scenario2", "scenario3", "scenario4", "scenario5", "scenario6", "env_8x8x9",
                 "env_10x10x9", "lab"):
        sc = load_scenario(name)
        pts = np.stack([sc.start_m, sc.goal_m]).astype(float)
        pl = place_anchors_rig(sc.rig, pts)
        assert np.all(pl.feasible), name
        attach = np.repeat((pts + sc.rig.attachment_offsets_m[0])[:, None, :], sc.rig.n_robots, axis=1)
        c = system_clearances(pts, pl.ends_m, attach, ObstacleSet.from_shapes(sc.static_obstacles),
                              SystemGeometry.from_rig(sc.rig), "exact")
        assert c.cable_clearance_m.min() >= 0.0 and c.end_clearance_m.min() >= 0.0, name
    # and the rule is what makes the difference for seed 0: the payload-only layout fails it (with the
    # rule's own placement, the §2.5 one without the level term)
    rig = load_rig("paper_sim")
    plain = generate_obstacles(0, 12, A[0], A[1], WS, rig.object_clearance_m)
    pts = np.stack([A[0], A[1]]).astype(float)
    pl = place_anchors_rig(rig, pts, level_weight=0.0)
    attach = np.repeat((pts + rig.attachment_offsets_m[0])[:, None, :], 3, axis=1)
    c = system_clearances(pts, pl.ends_m, attach, ObstacleSet.from_shapes(plain), SystemGeometry.from_rig(rig))
    assert c.cable_clearance_m.min() < 0.0


# ------------------------------------------------------------------------------------ generator itself

@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(6, 12))
def test_generator_rules_hold(seed, n):
    lay = generate_layout(seed, n, B[0], B[1], WS, DC)
    assert len(lay.obstacles) == n and lay.attempts >= 1
    _check_rules(lay.obstacles, B[0], B[1], WS, DC)
    assert lay.n_blocking_first6 == int(np.count_nonzero(corridor_blocking(lay.obstacles[:6], B[0], B[1], DC)))
    res = voxel_astar(lay.obstacles, B[0], B[1], WS, DC)
    _assert_path_free(res, lay.obstacles, B[0], B[1], WS, DC, 0.1)
    assert res.length_m == pytest.approx(lay.astar_path_length_m)
    assert {type(s) for s in lay.obstacles} <= {Sphere, Cylinder, Cuboid}


def test_generator_deterministic_and_seed_dependent():
    a = generate_obstacles(7, 6, B[0], B[1], WS, DC)
    b = generate_obstacles(7, 6, B[0], B[1], WS, DC)
    c = generate_obstacles(8, 6, B[0], B[1], WS, DC)
    assert a == b and a != c


def test_generator_size_distributions_and_scaling():
    lay = generate_layout(11, 12, B[0], B[1], WS, DC, round_decimals=None)
    for s in lay.obstacles:
        if isinstance(s, Sphere):
            assert 0.20 <= s.radius_m <= 0.40
        elif isinstance(s, Cylinder):
            assert 0.15 <= s.radius_m <= 0.30 and 0.4 <= s.height_m <= 0.9
        else:
            assert all(0.3 <= c <= 0.7 for c in s.size_m)
    k = 0.231
    ws = Workspace((-0.8, -0.8, 0.0), (0.8, 0.8, 1.2))
    small = generate_layout(4, 4, (0.0, 0.5, 0.25), (0.17, -0.2, 0.31), ws, 0.08, gap_m=0.55 * k,
                            voxel_m=0.1 * k, length_scale=k)
    _check_rules(small.obstacles, (0.0, 0.5, 0.25), (0.17, -0.2, 0.31), ws, 0.08, gap=0.55 * k,
                 endpoint_extra=0.3 * k)
    for s in small.obstacles:
        assert _bound(s) <= k * math.sqrt(3 * 0.7 ** 2) / 2 + 1e-4


def test_voxel_astar_basics():
    free = voxel_astar([], A[0], A[1], WS, DC)
    assert free.length_m == pytest.approx(0.1 * (20 + 20 * math.sqrt(2)))   # 3-D octile lattice distance
    wall = Cuboid((0.0, 0.0, 4.5), (6.0, 0.2, 9.0))                          # splits the box in y
    blocked = voxel_astar([wall], A[0], A[1], WS, DC)
    assert not blocked.found and blocked.length_m == math.inf
    low_wall = Cuboid((0.0, 0.0, 1.5), (6.0, 0.2, 3.0))                      # go over it
    over = voxel_astar([low_wall], A[0], A[1], WS, DC)
    _assert_path_free(over, [low_wall], A[0], A[1], WS, DC, 0.1)
    assert over.path_m[:, 2].max() >= 3.0 + DC - 1e-9 and over.length_m > free.length_m
    inside = voxel_astar([Sphere(A[0], 0.5)], A[0], A[1], WS, DC)
    assert not inside.found and "start" in inside.reason
    # off-lattice start/goal connect through their nearest node
    off = voxel_astar([], (0.03, 1.96, 1.02), (0.01, -2.04, 2.97), WS, DC)
    assert off.found and off.path_m.shape[1] == 3


def test_point_solid_distances_signed_and_empty():
    pts = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [3.0, 0.0, 0.25]])
    d = point_solid_distances(pts, [Sphere((0, 0, 1), 0.5), Cylinder((3, 0, 0), 0.2, 0.5)])
    np.testing.assert_allclose(d, [0.5, -0.5, 0.5, -0.2], atol=1e-12)
    assert np.all(np.isinf(point_solid_distances(pts, [])))


def test_generator_bad_input():
    with pytest.raises(ValueError, match="min_block"):
        generate_obstacles(0, 4, A[0], A[1], WS, DC, min_block=5)
    with pytest.raises(ValueError, match="start"):
        generate_obstacles(0, 6, (0, 0, -1), A[1], WS, DC)
    with pytest.raises(ValueError, match="n: "):
        generate_obstacles(0, 0, A[0], A[1], WS, DC)
    with pytest.raises(ValueError, match="seed"):
        generate_obstacles(-1, 6, A[0], A[1], WS, DC)
    with pytest.raises(ValueError, match="voxel_m"):
        generate_obstacles(0, 6, A[0], A[1], WS, DC, voxel_m=0.0)
    with pytest.raises(GenerationError, match="no valid layout"):
        generate_obstacles(0, 12, A[0], A[1], WS, DC, gap_m=3.0, max_tries=2, max_candidates=200)


# ------------------------------------------------------------------------------------------------- CLI

def test_cli_single_scenario(tmp_path, capsys):
    out = tmp_path / "gen.yaml"
    rc = main(["--seed", "5", "--count", "6", "--start", "-2", "2", "2", "--goal", "2", "-2", "4",
               "--output", str(out)])
    assert rc == 0, capsys.readouterr().err
    s = load_scenario(out)
    assert s.seed == 5 and len(s.static_obstacles) == 6 and s.rig.name == "paper_sim" and s.name == "gen"
    assert list(s.static_obstacles) == generate_obstacles(5, 6, B[0], B[1], WS, DC, rig=load_rig("paper_sim"))
    assert s.generator["astar_path_length_m"] > 6.0


@pytest.mark.parametrize("argv, code, text", [
    (["--seed", "x"], 2, "invalid int value"),
    (["--seed", "1", "--start", "0", "2", "1"], 2, "missing --goal, --output"),
    (["--shipped", "d", "--seed", "1"], 2, "cannot be combined"),
    (["--seed", "1", "--start", "0", "2", "-1", "--goal", "0", "-2", "3", "--output", "o.json"], 1,
     "start: [0.0, 2.0, -1.0] lies outside the workspace"),
    (["--seed", "1", "--start", "0", "2", "1", "--goal", "0", "-2", "3", "--output", "o.txt"], 2,
     "unsupported extension"),
    (["--seed", "1", "--start", "0", "2", "1", "--goal", "0", "-2", "3", "--rig", "nope", "--output", "o.json"], 1,
     "unknown shipped rig"),
    (["--seed", "1", "--start", "0", "2", "1", "--goal", "0", "-2", "3", "--workspace", "0", "0", "0", "0", "1", "1",
      "--output", "o.json"], 1, "must be < max"),
])
def test_cli_errors(tmp_path, capsys, monkeypatch, argv, code, text):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == code
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err
