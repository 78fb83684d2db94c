"""Tests for mcss_core.geometry (spec §3.1–§3.2): bounding sizes, exact/paper distances, batching.

Oracles: brute-force dense sampling of the solids' surfaces and of the segments, and python-fcl.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fcl

from mcss_core.geometry import (
    KIND_CUBOID,
    KIND_CYLINDER,
    KIND_SPHERE,
    Cuboid,
    Cylinder,
    ObstacleSet,
    Sphere,
    body_distances,
    bounding_radius,
    eq7_collision,
    eq7_penetration_depth,
    min_segment_distances,
    point_distances,
    segment_distances,
    shape_distance,
)

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# ---------------------------------------------------------------------------------------------------
# strategies and oracles
# ---------------------------------------------------------------------------------------------------

coord = st.floats(-1.5, 1.5, allow_nan=False, allow_infinity=False)
size = st.floats(0.1, 1.5, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(coord, coord, coord)
far_vec3 = st.tuples(*(st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False),) * 3)


@st.composite
def shapes(draw, kinds=("sphere", "cylinder", "cuboid")):
    kind = draw(st.sampled_from(kinds))
    c = draw(vec3)
    if kind == "sphere":
        return Sphere(c, draw(size) / 2)
    if kind == "cylinder":
        return Cylinder(c, draw(size) / 2, draw(size))
    return Cuboid(c, (draw(size), draw(size), draw(size)))


def fcl_object(shape):
    if isinstance(shape, Sphere):
        geom, centre = fcl.Sphere(shape.radius_m), np.asarray(shape.center_m)
    elif isinstance(shape, Cylinder):
        geom, centre = fcl.Cylinder(shape.radius_m, shape.height_m), shape.geometric_center_m
    else:
        geom, centre = fcl.Box(*shape.size_m), np.asarray(shape.center_m)
    return fcl.CollisionObject(geom, fcl.Transform(np.asarray(centre, dtype=float)))


def rotation_z_to(d):
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(z @ d)
    if np.linalg.norm(v) < 1e-12 or 1.0 + c < 1e-9:  # (anti)parallel: 1/(1 + c) would blow up
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def fcl_capsule(a, b, radius):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return fcl.CollisionObject(fcl.Capsule(radius, float(np.linalg.norm(b - a))),
                               fcl.Transform(rotation_z_to(b - a), 0.5 * (a + b)))


def fcl_distance(o1, o2, signed=False):
    req = fcl.DistanceRequest(enable_signed_distance=signed)
    return fcl.distance(o1, o2, req, fcl.DistanceResult())


def assert_close_to_fcl(d, d_fcl, rel=2e-3):
    """fcl's GJK returns the distance between witness points on the two shapes, so it can only
    over-estimate; it is typically good to 1e-7 but off by up to ~0.2 % in degenerate (coplanar,
    face-aligned) configurations, which hypothesis likes to generate.  The dense-sampling tests check
    our values to 1e-6."""
    assert d <= d_fcl + 1e-7
    assert d_fcl - d <= rel * (1.0 + d_fcl)


def surface_samples(shape, h):
    """Points on the surface with covering radius <= h (grid spacing h·sqrt(2)/... chosen below)."""
    if isinstance(shape, Sphere):
        r = shape.radius_m
        n_th = int(np.ceil(np.pi * r / h)) + 1
        pts = []
        for th in np.linspace(0.0, np.pi, n_th):
            n_ph = max(1, int(np.ceil(2 * np.pi * r * np.sin(th) / h)))
            ph = np.arange(n_ph) * 2 * np.pi / n_ph
            pts.append(np.stack([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph),
                                 np.full_like(ph, r * np.cos(th))], 1))
        return np.concatenate(pts) + np.asarray(shape.center_m)
    if isinstance(shape, Cylinder):
        r, H = shape.radius_m, shape.height_m
        n_ph = int(np.ceil(2 * np.pi * r / h))
        ph = np.arange(n_ph) * 2 * np.pi / n_ph
        zs = np.linspace(0.0, H, int(np.ceil(H / h)) + 1)
        side = np.stack([np.repeat(r * np.cos(ph)[None], zs.size, 0), np.repeat(r * np.sin(ph)[None], zs.size, 0),
                         np.repeat(zs[:, None], n_ph, 1)], -1).reshape(-1, 3)
        disc = [np.zeros((1, 2))]
        for rho in np.linspace(0.0, r, int(np.ceil(r / h)) + 1)[1:]:
            m = int(np.ceil(2 * np.pi * rho / h))
            a = np.arange(m) * 2 * np.pi / m
            disc.append(np.stack([rho * np.cos(a), rho * np.sin(a)], 1))
        disc = np.concatenate(disc)
        caps = [np.column_stack([disc, np.full(len(disc), z)]) for z in (0.0, H)]
        return np.concatenate([side] + caps) + np.asarray(shape.base_center_m)
    c = np.asarray(shape.center_m)
    half = np.asarray(shape.size_m) / 2
    pts = []
    for ax in range(3):
        u, v = [k for k in range(3) if k != ax]
        gu = np.linspace(-half[u], half[u], int(np.ceil(2 * half[u] / h)) + 1)
        gv = np.linspace(-half[v], half[v], int(np.ceil(2 * half[v] / h)) + 1)
        U, V = np.meshgrid(gu, gv, indexing="ij")
        for sgn in (-1.0, 1.0):
            p = np.zeros(U.shape + (3,))
            p[..., u], p[..., v], p[..., ax] = U, V, sgn * half[ax]
            pts.append(p.reshape(-1, 3))
    return np.concatenate(pts) + c


def inside(shape, p):
    """Membership test written independently of the implementation."""
    p = np.asarray(p, float)
    if isinstance(shape, Sphere):
        return np.linalg.norm(p - shape.center_m) < shape.radius_m
    if isinstance(shape, Cylinder):
        q = p - np.asarray(shape.base_center_m)
        return bool(np.hypot(q[0], q[1]) < shape.radius_m and 0.0 < q[2] < shape.height_m)
    return bool(np.all(np.abs(p - np.asarray(shape.center_m)) < np.asarray(shape.size_m) / 2))


# ---------------------------------------------------------------------------------------------------
# Table 1
# ---------------------------------------------------------------------------------------------------

def test_bounding_radius_table1_values():
    assert bounding_radius(Sphere((0, 0, 0), 0.3)) == pytest.approx(0.3)
    # payload cylinder of spec §1.2 / §13 key value
    assert bounding_radius(Cylinder((0, 0, 0), 0.15, 0.30)) == pytest.approx(0.212132, abs=1e-6)
    assert bounding_radius(Cuboid((0, 0, 0), (1, 1, 1))) == pytest.approx(0.866025, abs=1e-6)
    # the paper's printed /4, reproducible by the flag
    assert bounding_radius(Cuboid((0, 0, 0), (1, 1, 1)), cuboid_divisor=4.0) == pytest.approx(0.433013, abs=1e-6)
    assert bounding_radius(Cuboid((0, 0, 0), (1, 2, 2))) == pytest.approx(1.5)


@pytest.mark.parametrize("bad, field", [
    (Sphere((0, 0, 0), -1.0), "radius_m"),
    (Cylinder((0, 0, 0), 0.2, 0.0), "height_m"),
    (Cuboid((0, 0, 0), (1.0, -1.0, 1.0)), "size_m"),
    (Sphere((0, float("nan"), 0), 1.0), "center_m"),
])
def test_invalid_shapes_raise_value_error(bad, field):
    with pytest.raises(ValueError, match=field):
        ObstacleSet.from_shapes([bad])
    if field != "center_m":
        with pytest.raises(ValueError, match=field):
            bounding_radius(bad)


def test_bounding_radius_rejects_bad_divisor_and_type():
    with pytest.raises(ValueError, match="cuboid_divisor"):
        bounding_radius(Cuboid((0, 0, 0), (1, 1, 1)), cuboid_divisor=0.0)
    with pytest.raises(ValueError, match="shape"):
        bounding_radius("box")


# ---------------------------------------------------------------------------------------------------
# ObstacleSet
# ---------------------------------------------------------------------------------------------------

def test_obstacle_set_struct_of_arrays():
    shapes_ = [Sphere((1, 2, 3), 0.5), Cylinder((0, 0, 1), 0.3, 2.0), Cuboid((-1, 0, 2), (1, 2, 3))]
    obs = ObstacleSet.from_shapes(shapes_)
    assert obs.n_obstacles == len(obs) == 3
    assert list(obs.kinds) == [KIND_SPHERE, KIND_CYLINDER, KIND_CUBOID]
    np.testing.assert_allclose(obs.centers_m, [[1, 2, 3], [0, 0, 2], [-1, 0, 2]])   # cylinder: geometric centre
    np.testing.assert_allclose(obs.reference_points_m, [[1, 2, 3], [0, 0, 1], [-1, 0, 2]])
    np.testing.assert_allclose(obs.bounding_radii_m, [bounding_radius(s) for s in shapes_])
    np.testing.assert_allclose(obs.bounding_radii(4.0), [0.5, bounding_radius(shapes_[1]), np.sqrt(14) / 4])
    np.testing.assert_allclose(obs.center_depths_m, [0.5, 0.3, 0.5])
    assert obs.to_shapes() == tuple(shapes_)
    assert obs.batch_shape == () and not obs.is_batched
    with pytest.raises(ValueError):
        obs.centers_m[0, 0] = 5.0      # read-only


def test_empty_set():
    obs = ObstacleSet.empty()
    assert len(obs) == 0
    assert point_distances(np.zeros((4, 3)), obs).shape == (4, 0)
    d, i = min_segment_distances(np.zeros((4, 3)), np.ones((4, 3)), obs)
    assert np.all(np.isinf(d)) and np.all(i == -1)


def test_at_positions_matches_moved_shapes():
    shapes_ = [Sphere((1, 2, 3), 0.5), Cylinder((0, 0, 1), 0.3, 2.0), Cuboid((-1, 0, 2), (1, 2, 3))]
    obs = ObstacleSet.from_shapes(shapes_)
    rng = np.random.default_rng(3)
    refs = rng.uniform(-2, 2, size=(5, 3, 3))
    batched = obs.at_positions(refs)
    assert batched.batch_shape == (5,)
    pts = rng.uniform(-3, 3, size=(5, 7, 3))
    d = point_distances(pts, batched)                       # (5, 7, 3)
    for t in range(5):
        moved = ObstacleSet.from_shapes([s.moved_to(refs[t, j]) for j, s in enumerate(shapes_)])
        np.testing.assert_allclose(batched.sample(t).centers_m, moved.centers_m)
        np.testing.assert_allclose(d[t], point_distances(pts[t], moved), atol=1e-12)
    with pytest.raises(ValueError, match="reference_points_m"):
        obs.at_positions(np.zeros((5, 2, 3)))


class _LinearMover:
    """Minimal stand-in for config.DynamicObstacle: straight line from t=0, stops at `to`."""

    def __init__(self, shape, to_m, speed_mps):
        self.shape = shape
        self.from_m = shape.reference_point_m
        self.to_m = np.asarray(to_m, float)
        self.speed_mps = speed_mps

    def position_at(self, t):
        t = np.asarray(t, float)
        d = self.to_m - self.from_m
        L = np.linalg.norm(d)
        s = np.minimum(self.speed_mps * t, L)
        return self.from_m + (s / L)[..., None] * d


def test_from_dynamic_and_concatenate():
    movers = [_LinearMover(Cylinder((-1, -0.5, 1.5), 0.2, 0.6), (1, 0, 1.5), 0.1),
              _LinearMover(Sphere((1.3, 0, 2.5), 0.25), (-1, 0, 3), 0.1)]
    times = np.linspace(0.0, 30.0, 7)
    dyn = ObstacleSet.from_dynamic(movers, times)
    assert dyn.batch_shape == (7,)
    static = ObstacleSet.from_shapes([Cuboid((0, 2, 1), (0.5, 0.5, 0.5))])
    both = ObstacleSet.concatenate([static, dyn])
    assert both.batch_shape == (7,) and both.n_obstacles == 3
    for k, t in enumerate(times):
        expect = [Cuboid((0, 2, 1), (0.5, 0.5, 0.5))] + [m.shape.moved_to(m.position_at(t)) for m in movers]
        got = both.sample(k).to_shapes()
        for g, e in zip(got, expect):
            assert type(g) is type(e)
            np.testing.assert_allclose(g.reference_point_m, e.reference_point_m, atol=1e-12)


def test_broadcast_mismatch_raises():
    obs = ObstacleSet.from_shapes([Sphere((0, 0, 0), 1.0)]).at_positions(np.zeros((4, 1, 3)))
    with pytest.raises(ValueError, match="batch shape"):
        point_distances(np.zeros((5, 3)), obs)
    with pytest.raises(ValueError, match="points"):
        point_distances(np.zeros((5, 2)), obs)
    with pytest.raises(ValueError, match="mode"):
        point_distances(np.zeros((5, 3)), ObstacleSet.from_shapes([Sphere((0, 0, 0), 1.0)]), mode="fast")


# ---------------------------------------------------------------------------------------------------
# point distances
# ---------------------------------------------------------------------------------------------------

@SETTINGS
@given(shape=shapes(), p=far_vec3)
def test_point_distance_exact_matches_dense_surface_sampling(shape, p):
    h = 0.01
    d = point_distances(np.asarray(p), ObstacleSet.from_shapes([shape]))[0]
    samples = surface_samples(shape, h)
    brute = np.min(np.linalg.norm(samples - np.asarray(p), axis=1))
    # exact distance to the surface: never above a sampled surface distance, and within the
    # covering radius of the samples below it
    assert abs(d) <= brute + 1e-9
    assert brute - abs(d) <= h
    if abs(d) > 1e-6:
        assert (d < 0) == inside(shape, p)


@SETTINGS
@given(shape=shapes(), p=far_vec3)
def test_point_distance_exact_matches_fcl(shape, p):
    eps = 1e-4   # fcl has no point primitive: a tiny sphere
    d = point_distances(np.asarray(p), ObstacleSet.from_shapes([shape]))[0]
    probe = fcl.CollisionObject(fcl.Sphere(eps), fcl.Transform(np.asarray(p, float)))
    if d > 1e-3:
        assert_close_to_fcl(d - eps, fcl_distance(probe, fcl_object(shape)))
    elif d < -1e-3:
        if isinstance(shape, Sphere):   # fcl's signed sphere-sphere query hangs for concentric spheres
            assert d == pytest.approx(np.linalg.norm(np.asarray(p) - shape.center_m) - shape.radius_m)
        else:
            assert d - eps == pytest.approx(fcl_distance(probe, fcl_object(shape), signed=True), abs=2e-3)


def test_point_distance_known_values_and_paper_mode():
    obs = ObstacleSet.from_shapes([Sphere((0, 0, 0), 1.0), Cylinder((3, 0, 0), 0.5, 2.0), Cuboid((0, 3, 0), (1, 1, 1))])
    p = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 1.5], [0.0, 3.0, 0.0], [4.0, 0.0, 3.0]])
    d = point_distances(p, obs)
    assert d[0, 0] == pytest.approx(1.0)
    assert d[1, 1] == pytest.approx(-0.5)                 # inside the cylinder, 0.5 to the rim wall/caps
    assert d[2, 2] == pytest.approx(-0.5)                 # box centre
    assert d[3, 1] == pytest.approx(np.hypot(0.5, 1.0))   # off the top rim: sqrt(dr^2 + dz^2)
    dp = point_distances(p, obs, mode="paper")
    # paper: distance to the geometric centre minus D_G (cylinder centre at z = 1)
    assert dp[3, 1] == pytest.approx(np.linalg.norm([1.0, 0.0, 2.0]) - np.sqrt(1.0 + 0.25))
    assert dp[0, 2] == pytest.approx(np.linalg.norm([0.0, -3.0, 2.0]) - np.sqrt(3) / 2)
    dp4 = point_distances(p, obs, mode="paper", cuboid_divisor=4.0)
    assert dp4[0, 2] == pytest.approx(np.linalg.norm([0.0, -3.0, 2.0]) - np.sqrt(3) / 4)


@SETTINGS
@given(shape=shapes(), p=far_vec3)
def test_paper_mode_is_conservative(shape, p):
    obs = ObstacleSet.from_shapes([shape])
    assert point_distances(np.asarray(p), obs, "paper")[0] <= point_distances(np.asarray(p), obs)[0] + 1e-12


# ---------------------------------------------------------------------------------------------------
# segment distances
# ---------------------------------------------------------------------------------------------------

@SETTINGS
@given(shape=shapes(), a=far_vec3, b=far_vec3)
def test_segment_distance_matches_dense_sampling(shape, a, b):
    a, b = np.asarray(a), np.asarray(b)
    obs = ObstacleSet.from_shapes([shape])
    d = segment_distances(a, b, obs)[0]
    t = np.linspace(0.0, 1.0, 20001)
    dense = point_distances(a + t[:, None] * (b - a), obs)[:, 0]
    L = np.linalg.norm(b - a)
    assert d <= dense.min() + 1e-6                   # exact to tol_m = 1e-6
    assert dense.min() - d <= L / 20000 + 1e-12      # dense sampling can only over-estimate
    assert d >= dense.min() - L / 20000 - 1e-12


@SETTINGS
@given(shape=shapes(), a=far_vec3, b=far_vec3)
def test_segment_distance_matches_fcl_capsule(shape, a, b):
    a, b = np.asarray(a), np.asarray(b)
    if np.linalg.norm(b - a) < 1e-3:
        return
    r_c = 0.01
    d = segment_distances(a, b, ObstacleSet.from_shapes([shape]))[0] - r_c
    cap = fcl_capsule(a, b, r_c)
    if d > 1e-3:
        assert_close_to_fcl(d, fcl_distance(cap, fcl_object(shape)))
    elif d < -1e-3:
        # colliding in fcl as well (fcl's signed capsule queries can hang, so use collide)
        assert fcl.collide(cap, fcl_object(shape), fcl.CollisionRequest(), fcl.CollisionResult()) > 0


def test_segment_distance_known_values():
    obs = ObstacleSet.from_shapes([Sphere((0, 0, 0), 0.5), Cylinder((1.5, 1.5, -0.5), 0.5, 1.0),
                                   Cuboid((0, 0, 5), (2, 2, 2))])
    a = np.array([0.0, 0.0, 0.0])
    b = np.array([3.0, 1.0, 0.5])
    d = segment_distances(a, b, obs)
    assert d[0] == pytest.approx(-0.5)                                   # starts at the sphere centre
    assert d[1] == pytest.approx(np.linalg.norm([-0.3, 0.9]) - 0.5, abs=1e-9)  # beside the cylinder wall
    # vertical segment under the box: gap to the bottom face
    d2 = segment_distances(np.array([0.5, 0.5, 0.0]), np.array([0.5, 0.5, 3.5]), obs)
    assert d2[2] == pytest.approx(0.5, abs=1e-9)
    # through the box centre: depth of the deepest point = half edge
    d3 = segment_distances(np.array([-3.0, 0.0, 5.0]), np.array([3.0, 0.0, 5.0]), obs)
    assert d3[2] == pytest.approx(-1.0, abs=1e-6)
    # paper mode: segment distance to the geometric centre minus D_G
    dp = segment_distances(np.array([0.5, 0.5, 0.0]), np.array([0.5, 0.5, 3.5]), obs, mode="paper")
    assert dp[2] == pytest.approx(np.linalg.norm([0.5, 0.5, 1.5]) - np.sqrt(3.0))
    with pytest.raises(ValueError, match="method"):
        segment_distances(a, b, obs, method="magic")
    with pytest.raises(ValueError, match="b"):
        segment_distances(a, b[:2], obs)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_sampled_method_and_min_segment_consistency(seed):
    rng = np.random.default_rng(seed)
    shapes_ = []
    for _ in range(4):
        shapes_.append(Sphere(tuple(rng.uniform(-1, 1, 3)), rng.uniform(0.1, 0.6)))
        shapes_.append(Cylinder(tuple(rng.uniform(-1, 1, 3)), rng.uniform(0.1, 0.6), rng.uniform(0.1, 1.5)))
        shapes_.append(Cuboid(tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(0.1, 1.5, 3))))
    obs = ObstacleSet.from_shapes(shapes_)
    a = rng.uniform(-2.5, 2.5, (60, 3))
    b = rng.uniform(-2.5, 2.5, (60, 3))
    exact = segment_distances(a, b, obs)
    sampled = segment_distances(a, b, obs, method="sampled", sample_spacing_m=0.05)
    assert np.all(sampled >= exact - 1e-9)
    assert np.all(sampled - exact <= 0.025 + 1e-6)      # 1-Lipschitz, half the spacing
    dmin, imin = min_segment_distances(a, b, obs)
    np.testing.assert_allclose(dmin, exact.min(axis=1), atol=2e-6)
    chosen = exact[np.arange(len(a)), imin]
    np.testing.assert_allclose(chosen, exact.min(axis=1), atol=2e-6)
    # chunking does not change results beyond the tolerance
    d_chunk, _ = min_segment_distances(a, b, obs, chunk_size=7)
    np.testing.assert_allclose(d_chunk, dmin, atol=2e-6)
    np.testing.assert_allclose(segment_distances(a, b, obs, chunk_size=5), exact, atol=2e-6)


def test_segment_distances_batched_obstacles_broadcast():
    rng = np.random.default_rng(5)
    obs = ObstacleSet.from_shapes([Cylinder((0, 0, 0), 0.4, 1.0), Cuboid((1, 1, 1), (0.5, 0.7, 0.9))])
    refs = obs.reference_points_m + rng.normal(scale=0.5, size=(6, 2, 3))
    batched = obs.at_positions(refs)
    a = rng.uniform(-2, 2, (6, 3, 3))
    b = rng.uniform(-2, 2, (6, 3, 3))
    d = segment_distances(a, b, batched)
    assert d.shape == (6, 3, 2)
    for t in range(6):
        np.testing.assert_allclose(d[t], segment_distances(a[t], b[t], batched.sample(t)), atol=2e-6)


# ---------------------------------------------------------------------------------------------------
# body (payload) vs obstacle
# ---------------------------------------------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(body=shapes(kinds=("cylinder", "sphere", "cuboid")), obstacle=shapes())
def test_body_distance_matches_fcl(body, obstacle):
    d = shape_distance(body, obstacle)
    if isinstance(body, Cuboid) and isinstance(obstacle, Cuboid):
        # fcl's box-box distance is wrong for face-aligned boxes (e.g. 0.530 instead of 0.375), so use
        # the independent per-axis interval-gap formula for this pair
        gap = (np.abs(np.subtract(body.center_m, obstacle.center_m))
               - 0.5 * (np.asarray(body.size_m) + np.asarray(obstacle.size_m)))
        expect = np.linalg.norm(np.maximum(gap, 0.0)) + min(gap.max(), 0.0)
        assert d == pytest.approx(expect, abs=1e-12)
        return
    if d > 1e-3:
        assert_close_to_fcl(d, fcl_distance(fcl_object(body), fcl_object(obstacle)))
    elif d < -1e-3:
        # exact translational penetration depth for these Minkowski-closed primitives
        if isinstance(body, Sphere) and isinstance(obstacle, Sphere):   # fcl hangs on concentric spheres
            gap = np.linalg.norm(np.subtract(body.center_m, obstacle.center_m))
            assert d == pytest.approx(gap - body.radius_m - obstacle.radius_m)
        else:
            assert d == pytest.approx(fcl_distance(fcl_object(body), fcl_object(obstacle), signed=True), abs=2e-3)


def test_cylinder_box_product_formula():
    payload = Cylinder((0.0, 0.0, -0.15), 0.15, 0.30)          # centred at the origin
    box = Cuboid((1.0, 0.8, 1.0), (0.4, 0.4, 0.4))
    # d_xy: disc to square in the plane; d_z: interval gap
    d_xy = np.hypot(1.0 - 0.2, 0.8 - 0.2) - 0.15
    d_z = (1.0 - 0.2) - 0.15
    d = body_distances(np.zeros(3), payload, ObstacleSet.from_shapes([box]))[0]
    assert d == pytest.approx(np.hypot(d_xy, d_z))
    cyl = Cylinder((0.0, 1.0, 0.5), 0.2, 1.0)
    d2 = body_distances(np.zeros(3), payload, ObstacleSet.from_shapes([cyl]))[0]
    assert d2 == pytest.approx(np.hypot(1.0 - 0.35, 0.5 - 0.15))
    # paper mode: centre distance minus both bounding sizes
    dp = body_distances(np.zeros(3), payload, ObstacleSet.from_shapes([box]), mode="paper")[0]
    assert dp == pytest.approx(np.linalg.norm([1.0, 0.8, 1.0]) - np.sqrt(0.12) - 0.212132, abs=1e-6)


# ---------------------------------------------------------------------------------------------------
# Eq. 7
# ---------------------------------------------------------------------------------------------------

def test_eq7_helpers():
    # payload bounding size 0.2121 + s_th against a sphere of radius 0.5
    d_c = 0.212132 + 0.05
    assert bool(eq7_collision(0.7, d_c, 0.5))
    assert not bool(eq7_collision(0.8, d_c, 0.5))
    assert float(eq7_penetration_depth(0.7, d_c, 0.5)) == pytest.approx(0.062132)
    assert float(eq7_penetration_depth(0.9, d_c, 0.5)) == 0.0
    np.testing.assert_array_equal(eq7_collision(np.array([0.1, 0.3]), 0.2), [True, False])
