"""Tests for mcss_core.collision (spec §3.2–§3.4, §8.4 P_cab/P_end/C_S)."""
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mcss_core.collision import (
    ClearanceResult,
    SystemGeometry,
    dynamic_clearances,
    dynamic_obstacle_set,
    robot_separation,
    spatial_coordination_cost,
    spatial_coordination_hinge,
    system_clearances,
)
from mcss_core.geometry import (
    Cuboid,
    Cylinder,
    ObstacleSet,
    Sphere,
    body_distances,
    point_distances,
    segment_distances,
)

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

SHOULDERS = np.array([[0.0, 5.0, 4.0], [-2.5 * np.sqrt(3.0), -2.5, 4.0], [2.5 * np.sqrt(3.0), -2.5, 4.0]])
CABLE_M = 5.0


def paper_rig(shape="cylinder"):
    """Duck-typed RigConfig with the attributes SystemGeometry.from_rig reads (spec §1.2)."""
    obj = (SimpleNamespace(shape="cylinder", radius_m=0.15, height_m=0.30) if shape == "cylinder"
           else SimpleNamespace(shape="sphere", radius_m=0.07, height_m=None))
    return SimpleNamespace(object=obj, cable=SimpleNamespace(length_m=5.0, radius_m=0.01),
                           robot_end_radius_m=0.10, safety_margin_m=0.05)


def configurations(rng, n, geometry, jitter=0.05):
    """Payload centres, attachments (lumped at the top centre) and robot ends 5 m up the cables."""
    h = rng.uniform([-2.0, -2.0, 0.5], [2.0, 2.0, 3.0], size=(n, 3))
    b = np.repeat((h + [0.0, 0.0, 0.5 * geometry.object_height_m])[:, None, :], 3, axis=1)
    u = SHOULDERS[None] - b
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    u += rng.normal(scale=jitter, size=u.shape)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    return h, b + CABLE_M * u, b


def random_obstacles(rng, n_each=3):
    shapes = []
    for _ in range(n_each):
        shapes.append(Sphere(tuple(rng.uniform([-2.5, -2.5, 0.5], [2.5, 2.5, 6.0])), float(rng.uniform(0.2, 0.5))))
        shapes.append(Cylinder(tuple(rng.uniform([-2.5, -2.5, 0.0], [2.5, 2.5, 5.0])), float(rng.uniform(0.2, 0.4)),
                               float(rng.uniform(0.4, 1.0))))
        shapes.append(Cuboid(tuple(rng.uniform([-2.5, -2.5, 0.5], [2.5, 2.5, 6.0])), tuple(rng.uniform(0.3, 0.8, 3))))
    return shapes


# ---------------------------------------------------------------------------------------------------
# SystemGeometry
# ---------------------------------------------------------------------------------------------------

def test_system_geometry_from_rig_and_sizes():
    g = SystemGeometry.from_rig(paper_rig())
    assert g == SystemGeometry()          # the defaults are the spec §1.2 values
    assert g.object_bounding_radius_m == pytest.approx(0.212132, abs=1e-6)
    sizes = g.element_sizes_m("paper")
    assert sizes["object"] == pytest.approx(0.212132 + 0.05, abs=1e-6)
    assert sizes["cable"] == pytest.approx(0.06)
    assert sizes["end"] == pytest.approx(0.15)
    assert g.element_sizes_m("exact")["object"] == pytest.approx(0.05)
    lab = SystemGeometry.from_rig(paper_rig("sphere"))
    assert lab.object_shape == "sphere" and lab.object_bounding_radius_m == pytest.approx(0.07)
    assert isinstance(lab.object_body, Sphere)


@pytest.mark.parametrize("kwargs, field", [
    ({"object_shape": "cube"}, "object_shape"),
    ({"object_radius_m": 0.0}, "object_radius_m"),
    ({"object_height_m": -1.0}, "object_height_m"),
    ({"cable_radius_m": -0.01}, "cable_radius_m"),
    ({"safety_margin_m": float("nan")}, "safety_margin_m"),
])
def test_system_geometry_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SystemGeometry(**kwargs)


# ---------------------------------------------------------------------------------------------------
# Eq. 7 per element
# ---------------------------------------------------------------------------------------------------

def _one_config():
    g = SystemGeometry()
    h = np.array([[0.0, 0.0, 1.0]])
    b = np.repeat((h + [0, 0, 0.15])[:, None, :], 3, axis=1)
    u = SHOULDERS[None] - b
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    return g, h, b + CABLE_M * u, b


def test_paper_mode_payload_value():
    g, h, p, b = _one_config()
    obs = ObstacleSet.from_shapes([Sphere((1.0, 0.0, 1.0), 0.5)])
    res = system_clearances(h, p, b, obs, g, mode="paper")
    # D_CG − D_C − D_G with D_C = 0.2121 + s_th, D_G = 0.5
    assert res.object_clearance_m[0] == pytest.approx(1.0 - (0.212132 + 0.05) - 0.5, abs=1e-6)
    # printed /4 option for cuboids
    cube = ObstacleSet.from_shapes([Cuboid((1.5, 0.0, 1.0), (1.0, 1.0, 1.0))])
    r2 = system_clearances(h, p, b, cube, g, mode="paper")
    r4 = system_clearances(h, p, b, cube, g, mode="paper", cuboid_divisor=4.0)
    assert r2.object_clearance_m[0] == pytest.approx(1.5 - 0.262132 - 0.866025, abs=1e-6)
    assert r4.object_clearance_m[0] == pytest.approx(1.5 - 0.262132 - 0.433013, abs=1e-6)


def test_exact_mode_payload_value():
    g, h, p, b = _one_config()
    obs = ObstacleSet.from_shapes([Cuboid((1.0, 0.0, 1.0), (0.4, 0.4, 0.4))])
    res = system_clearances(h, p, b, obs, g)
    # face gap 1.0 − 0.2 − 0.15, minus s_th
    assert res.object_clearance_m[0] == pytest.approx(0.65 - 0.05)
    assert res.object_nearest[0] == 0


@pytest.mark.parametrize("mode", ["exact", "paper"])
def test_collision_flagged_for_each_element(mode):
    g, h, p, b = _one_config()
    far = Sphere((-2.5, 2.5, 8.0), 0.2)
    mid = 0.5 * (b[0, 1] + p[0, 1])                     # middle of cable 1
    cases = {
        "cable": ([far, Cuboid(tuple(mid + [0.0, 0.0, 0.0]), (0.3, 0.3, 0.3))], (slice(None), 1)),
        "end": ([far, Sphere(tuple(p[0, 2] + [0.12, 0.0, 0.0]), 0.05)], (slice(None), 2)),
        "object": ([far, Cylinder((0.3, 0.0, 0.7), 0.2, 0.6)], None),
    }
    for element, (shapes, where) in cases.items():
        res = system_clearances(h, p, b, ObstacleSet.from_shapes(shapes), g, mode=mode)
        assert isinstance(res, ClearanceResult)
        assert bool(res.collides[0]), element
        assert res.min_clearance_m[0] < 0.0
        if element == "object":
            assert res.object_clearance_m[0] < 0.0 and res.object_nearest[0] == 1
            assert res.object_penetration_m[0] > 0.0
        else:
            arr = res.cable_clearance_m if element == "cable" else res.end_clearance_m
            near = res.cable_nearest if element == "cable" else res.end_nearest
            k = where[1]
            assert arr[0, k] < 0.0 and near[0, k] == 1
            others = [j for j in range(3) if j != k]
            assert np.all(arr[0, others] > 0.0)
            pen = res.cable_penetration_m if element == "cable" else res.end_penetration_m
            assert pen[0, k] == pytest.approx(-arr[0, k])
    # and nothing collides with only the far obstacle
    res = system_clearances(h, p, b, ObstacleSet.from_shapes([far]), g, mode=mode)
    assert not res.collides[0]


def test_clearance_values_match_element_distances():
    rng = np.random.default_rng(11)
    g = SystemGeometry()
    obs = ObstacleSet.from_shapes(random_obstacles(rng, 4))
    h, p, b = configurations(rng, 300, g)
    res = system_clearances(h, p, b, obs, g)
    seg = segment_distances(b, p, obs)                                          # (N, 3, n_obs), all pairs
    np.testing.assert_allclose(res.cable_clearance_m, seg.min(-1) - 0.06, atol=2e-6)
    np.testing.assert_allclose(res.end_clearance_m, point_distances(p, obs).min(-1) - 0.15, atol=1e-12)
    np.testing.assert_allclose(res.object_clearance_m, body_distances(h, g.object_body, obs).min(-1) - 0.05,
                               atol=1e-12)
    expect_min = np.minimum(res.object_clearance_m, np.minimum(res.cable_clearance_m.min(1), res.end_clearance_m.min(1)))
    np.testing.assert_array_equal(res.min_clearance_m, expect_min)
    np.testing.assert_array_equal(res.collides, expect_min < 0.0)
    assert res.collides.any() and not res.collides.all()       # the test data exercise both outcomes
    # chunking is a performance knob only
    res7 = system_clearances(h, p, b, obs, g, chunk_size=7)
    np.testing.assert_allclose(res7.cable_clearance_m, res.cable_clearance_m, atol=2e-6)
    np.testing.assert_array_equal(res7.end_clearance_m, res.end_clearance_m)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1))
def test_paper_mode_never_less_conservative_than_exact(seed):
    rng = np.random.default_rng(seed)
    g = SystemGeometry()
    obs = ObstacleSet.from_shapes(random_obstacles(rng, 2))
    h, p, b = configurations(rng, 40, g)
    ex = system_clearances(h, p, b, obs, g, "exact")
    pa = system_clearances(h, p, b, obs, g, "paper")
    assert np.all(pa.object_clearance_m <= ex.object_clearance_m + 1e-12)
    assert np.all(pa.cable_clearance_m <= ex.cable_clearance_m + 1e-12)
    assert np.all(pa.end_clearance_m <= ex.end_clearance_m + 1e-12)
    assert np.all(pa.collides >= ex.collides)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1),
       shift=st.tuples(st.floats(-50.0, 50.0, allow_nan=False), st.floats(-50.0, 50.0, allow_nan=False)),
       mode=st.sampled_from(["exact", "paper"]))
def test_horizontal_translation_invariance(seed, shift, mode):
    rng = np.random.default_rng(seed)
    g = SystemGeometry()
    shapes = random_obstacles(rng, 2)
    h, p, b = configurations(rng, 30, g, jitter=0.3)
    off = np.array([shift[0], shift[1], 0.0])
    moved = [s.moved_to(s.reference_point_m + off) for s in shapes]
    r0 = system_clearances(h, p, b, ObstacleSet.from_shapes(shapes), g, mode)
    r1 = system_clearances(h + off, p + off, b + off, ObstacleSet.from_shapes(moved), g, mode)
    tol = 1e-9 * (1.0 + np.abs(off).max()) + (2e-6 if mode == "exact" else 0.0)
    np.testing.assert_allclose(r1.object_clearance_m, r0.object_clearance_m, atol=tol)
    np.testing.assert_allclose(r1.cable_clearance_m, r0.cable_clearance_m, atol=tol)
    np.testing.assert_allclose(r1.end_clearance_m, r0.end_clearance_m, atol=tol)
    clear = np.abs(r0.min_clearance_m) > 1e-5
    np.testing.assert_array_equal(r1.collides[clear], r0.collides[clear])


def test_empty_obstacles_and_input_validation():
    g, h, p, b = _one_config()
    res = system_clearances(h, p, b, ObstacleSet.empty(), g)
    assert np.isinf(res.min_clearance_m[0]) and not res.collides[0]
    assert res.object_nearest[0] == -1 and np.all(res.cable_nearest == -1) and np.all(res.end_nearest == -1)
    obs = ObstacleSet.from_shapes([Sphere((0, 0, 0), 1.0)])
    with pytest.raises(ValueError, match="ends"):
        system_clearances(h, p[:, :, :2], b, obs, g)
    with pytest.raises(ValueError, match="attachments"):
        system_clearances(h, p, b[:, :2], obs, g)
    with pytest.raises(ValueError, match="object_positions"):
        system_clearances(h[0], p, b, obs, g)
    with pytest.raises(ValueError, match="obstacles"):
        system_clearances(h, p, b, obs.at_positions(np.zeros((4, 1, 3))), g)
    with pytest.raises(ValueError, match="mode"):
        system_clearances(h, p, b, obs, g, mode="approx")
    with pytest.raises(ValueError, match="geometry"):
        system_clearances(h, p, b, obs, None)


# ---------------------------------------------------------------------------------------------------
# moving obstacles
# ---------------------------------------------------------------------------------------------------

class _Mover:
    """Stand-in for config.DynamicObstacle: constant speed from `from` to `to`, then stops."""

    def __init__(self, shape, to_m, speed_mps):
        self.shape = shape
        self.from_m = shape.reference_point_m
        self.to_m = np.asarray(to_m, float)
        self.speed_mps = float(speed_mps)

    def position_at(self, t):
        t = np.asarray(t, float)
        d = self.to_m - self.from_m
        L = np.linalg.norm(d)
        s = np.minimum(self.speed_mps * t, L)
        return self.from_m + (s / L)[..., None] * d


@pytest.mark.parametrize("mode", ["exact", "paper"])
def test_batched_moving_obstacles_equal_per_time_loop(mode):
    rng = np.random.default_rng(21)
    g = SystemGeometry()
    movers = [_Mover(Sphere((1.3, 0.0, 2.5), 0.25), (-1.0, 0.0, 3.0), 0.1),
              _Mover(Cylinder((-1.0, -0.5, 1.5), 0.2, 0.6), (1.0, 0.0, 1.5), 0.1),
              _Mover(Cuboid((0.0, 1.5, 2.0), (0.4, 0.4, 0.6)), (0.0, -1.5, 2.0), 0.2)]
    static = [Cuboid((0.0, 2.0, 1.0), (0.5, 0.5, 0.5)), Sphere((-1.0, 1.0, 4.0), 0.4)]
    times = np.linspace(0.0, 25.0, 60)
    # a payload path through the moving obstacles' sweep
    h = np.column_stack([np.linspace(-1.0, 1.0, 60), np.linspace(1.5, -1.5, 60), np.linspace(1.5, 2.8, 60)])
    _, p, b = configurations(rng, 60, g)
    b = np.repeat((h + [0, 0, 0.15])[:, None, :], 3, axis=1)
    u = SHOULDERS[None] - b
    p = b + CABLE_M * u / np.linalg.norm(u, axis=-1, keepdims=True)
    res = dynamic_clearances(times, h, p, b, movers, g, mode, static_obstacles=static)
    for k, t in enumerate(times):
        shapes_t = static + [m.shape.moved_to(m.position_at(t)) for m in movers]
        one = system_clearances(h[k:k + 1], p[k:k + 1], b[k:k + 1], ObstacleSet.from_shapes(shapes_t), g, mode)
        np.testing.assert_allclose(res.object_clearance_m[k], one.object_clearance_m[0], atol=1e-12)
        np.testing.assert_allclose(res.cable_clearance_m[k], one.cable_clearance_m[0], atol=2e-6)
        np.testing.assert_allclose(res.end_clearance_m[k], one.end_clearance_m[0], atol=1e-12)
        assert res.object_nearest[k] == one.object_nearest[0]
        np.testing.assert_array_equal(res.end_nearest[k], one.end_nearest[0])
    assert res.collides.any()        # the path does meet a moving obstacle
    obs = dynamic_obstacle_set(movers, times, static)
    assert obs.batch_shape == (60,) and obs.n_obstacles == 5
    with pytest.raises(ValueError, match="object_positions"):
        dynamic_clearances(times[:-1], h, p, b, movers, g)


# ---------------------------------------------------------------------------------------------------
# robot-end separation (Eq. 21)
# ---------------------------------------------------------------------------------------------------

def test_robot_separation_and_eq21_hinge():
    side = 2.0
    tri = np.array([[0.0, 0.0, 3.0], [side, 0.0, 3.0], [side / 2, side * np.sqrt(3) / 2, 3.0]])
    ends = np.stack([tri, tri * [0.25, 0.25, 1.0]])                      # side 2 m and side 0.5 m
    np.testing.assert_allclose(robot_separation(ends), [2.0, 0.5])
    np.testing.assert_allclose(spatial_coordination_hinge(ends, 1.0), [0.0, 3 * 0.5])
    np.testing.assert_allclose(spatial_coordination_hinge(ends, 3.0), [3 * 1.0, 3 * 2.5])
    assert spatial_coordination_cost(ends, 3.0) == pytest.approx(3.0 + 7.5)
    assert np.isinf(robot_separation(ends[:, :1]))[0]
    with pytest.raises(ValueError, match="d_safe_m"):
        spatial_coordination_hinge(ends, -1.0)
    with pytest.raises(ValueError, match="ends"):
        robot_separation(tri)


def test_from_rig_with_shipped_rigs():
    config = pytest.importorskip("mcss_core.config")
    assert SystemGeometry.from_rig(config.load_rig("paper_sim")) == SystemGeometry()
    lab = SystemGeometry.from_rig(config.load_rig("lab_rig"))
    assert lab.object_shape == "sphere" and lab.object_bounding_radius_m == pytest.approx(0.07)
