"""mcss_core.world.World: the obstacle sets of a scenario built once equal the ones callers build by hand."""
import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs

from mcss_core import collision as col
from mcss_core.config import DynamicObstacle, load_rig, load_scenario
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Sphere
from mcss_core.world import World

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
BASE = load_scenario("scenario5")  # paper_sim rig, 6 static and 2 moving obstacles

coord = hs.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
size = hs.floats(0.1, 1.0, allow_nan=False, allow_infinity=False)
point = hs.tuples(coord, coord, hs.floats(0.0, 6.0, allow_nan=False, allow_infinity=False))


@hs.composite
def shapes(draw, at=None):
    p = draw(point) if at is None else at
    kind = draw(hs.sampled_from(("sphere", "cylinder", "cuboid")))
    if kind == "sphere":
        return Sphere(p, draw(size))
    if kind == "cylinder":
        return Cylinder(p, draw(size), draw(size))
    return Cuboid(p, (draw(size), draw(size), draw(size)))


@hs.composite
def movers(draw, index):
    start = draw(point)
    return DynamicObstacle(f"D{index}", draw(shapes(at=start)), start, draw(point),
                           draw(hs.floats(0.0, 1.5, allow_nan=False)), draw(hs.sampled_from(("stop", "ping_pong"))))


@hs.composite
def scenarios(draw):
    statics = draw(hs.lists(shapes(), max_size=5))
    n_dyn = draw(hs.integers(0, 3))
    dyn = tuple(draw(movers(i)) for i in range(n_dyn))
    return dataclasses.replace(BASE, static_obstacles=tuple(statics), dynamic_obstacles=dyn)


times = hs.lists(hs.floats(-1.0, 30.0, allow_nan=False, allow_infinity=False), min_size=1, max_size=6)


def assert_same_set(a: ObstacleSet, b: ObstacleSet):
    for name in ("kinds", "centers_m", "reference_offsets_m", "half_xy_m", "radius_xy_m", "half_z_m", "rounding_m",
                 "bounding_radii_m"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name)


@SETTINGS
@given(sc=scenarios(), t=times)
def test_obstacles_at_times_equal_the_hand_built_union(sc, t):
    world = World(sc)
    t = np.asarray(t)
    static = ObstacleSet.from_shapes(sc.static_obstacles)
    got = world.obstacles_at(t)
    if sc.dynamic_obstacles:
        # what coordination, the executor and the supervisor build on every call
        assert_same_set(got, col.dynamic_obstacle_set(sc.dynamic_obstacles, t, static))
        assert got.batch_shape == (t.size,)
        # and sample by sample: the static shapes, then every moving shape placed at that time
        for i, ti in enumerate(t):
            by_hand = ObstacleSet.from_shapes(tuple(sc.static_obstacles) + sc.dynamic_shapes_at(float(ti)))
            np.testing.assert_allclose(got.sample(i).centers_m, by_hand.centers_m, rtol=0, atol=1e-12)
            assert np.array_equal(got.kinds, by_hand.kinds)
    else:
        assert_same_set(got, static)
        assert not got.is_batched


@SETTINGS
@given(sc=scenarios(), t=times)
def test_dynamic_at_equals_from_dynamic_and_scalar_times_are_unbatched(sc, t):
    world = World(sc)
    t = np.asarray(t)
    assert_same_set(world.dynamic_at(t), ObstacleSet.from_dynamic(sc.dynamic_obstacles, t))
    refs = world.dynamic_reference_points(t)
    assert refs.shape == (t.size, len(sc.dynamic_obstacles), 3)
    t0 = float(t[0])
    one = world.dynamic_at(t0)
    assert not one.is_batched and one.n_obstacles == len(sc.dynamic_obstacles)
    assert_same_set(one, world.dynamic_at(t[:1]).sample(0))
    union = world.obstacles_at(t0)
    assert not union.is_batched and union.n_obstacles == len(sc.static_obstacles) + len(sc.dynamic_obstacles)


@SETTINGS
@given(sc=scenarios(), extra=hs.lists(shapes(), max_size=3), t=times)
def test_extra_obstacles_sit_between_static_and_moving(sc, extra, t):
    world = World(sc)
    t = np.asarray(t)
    extra_set = ObstacleSet.from_shapes(extra)
    static_extra = ObstacleSet.concatenate([ObstacleSet.from_shapes(sc.static_obstacles), extra_set])
    expected = col.dynamic_obstacle_set(sc.dynamic_obstacles, t, static_extra) if sc.dynamic_obstacles \
        else static_extra
    assert_same_set(world.obstacles_at(t, extra_set), expected)
    assert_same_set(world.static_with(extra_set), static_extra)
    assert world.static_with(ObstacleSet.empty()) is world.static
    assert world.static_with(None) is world.static


def test_fields_of_a_shipped_scenario():
    sc = load_scenario("scenario5")
    world = World(sc)
    assert world.rig == sc.rig and world.scenario is sc
    assert world.n_static == len(sc.static_obstacles) == 6 and world.n_dynamic == 2 and world.has_dynamic
    assert world.dynamic == sc.dynamic_obstacles
    assert world.dynamic_ids == tuple(d.id for d in sc.dynamic_obstacles)
    assert world.geometry == col.SystemGeometry.from_rig(sc.rig)
    assert world.body == world.geometry.object_body
    assert_same_set(world.static, ObstacleSet.from_shapes(sc.static_obstacles))
    assert_same_set(world.dynamic_template, ObstacleSet.from_shapes([d.shape for d in sc.dynamic_obstacles]))
    assert World(sc) == World(sc, sc.rig)
    with pytest.raises(dataclasses.FrozenInstanceError):
        world.static = ObstacleSet.empty()


def test_no_obstacles_gives_empty_sets():
    sc = dataclasses.replace(BASE, static_obstacles=(), dynamic_obstacles=())
    world = World(sc)
    assert world.static.n_obstacles == 0 and not world.static.is_batched
    assert not world.has_dynamic and world.dynamic_ids == ()
    assert world.obstacles_at(np.linspace(0, 1, 4)) is world.static
    assert world.dynamic_at(np.linspace(0, 1, 4)).batch_shape == (4,)
    assert world.dynamic_reference_points(0.5).shape == (0, 3)


def test_another_rig():
    sc = load_scenario("scenario5")
    lab = load_rig("lab_rig")
    world = World(sc, lab)
    assert world.rig is lab and world.scenario.rig == sc.rig
    assert world.geometry == col.SystemGeometry.from_rig(lab)
    assert world != World(sc)
    four = World(sc, sc.rig.with_robot_count(4))
    assert four.rig.n_robots == 4


def test_bad_input():
    with pytest.raises(ValueError, match="scenario"):
        World("scenario5")
    with pytest.raises(ValueError, match="rig"):
        World(BASE, "paper_sim")
    with pytest.raises(ValueError, match="times_s"):
        World(dataclasses.replace(BASE, dynamic_obstacles=())).dynamic_reference_points([0.0, np.nan])
    with pytest.raises(ValueError, match="extra"):
        World(BASE).static_with([Sphere((0, 0, 0), 1.0)])
    with pytest.raises(ValueError, match="times_s"):
        World(BASE).clearances(np.zeros((2, 2)), np.zeros((2, 3)), np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))


@pytest.mark.parametrize("name", ["scenario5", "lab"])
def test_clearances_equal_the_collision_calls(name):
    sc = load_scenario(name)
    world = World(sc)
    rng = np.random.default_rng(7)
    n_cfg, n = 12, sc.rig.n_robots
    t = np.linspace(0.0, 20.0, n_cfg)
    H = rng.uniform(sc.workspace.min_m, sc.workspace.max_m, (n_cfg, 3))
    A = H[:, None, :] + sc.rig.attachment_offsets_m[None]
    P = A + rng.normal(size=(n_cfg, n, 3)) + [0.0, 0.0, 3.0]
    got = world.clearances(t, H, P, A)
    static = ObstacleSet.from_shapes(sc.static_obstacles)
    want = col.dynamic_clearances(t, H, P, A, sc.dynamic_obstacles, world.geometry, "exact", static_obstacles=static)
    for f in dataclasses.fields(want):
        np.testing.assert_array_equal(getattr(got, f.name), getattr(want, f.name), err_msg=f.name)
    no_dyn = World(dataclasses.replace(sc, dynamic_obstacles=()))
    got = no_dyn.clearances(t, H, P, A, "paper")
    want = col.system_clearances(H, P, A, static, no_dyn.geometry, "paper")
    for f in dataclasses.fields(want):
        np.testing.assert_array_equal(getattr(got, f.name), getattr(want, f.name), err_msg=f.name)
