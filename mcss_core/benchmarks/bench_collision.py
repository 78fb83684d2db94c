"""Benchmark: whole-system collision checks per second (spec §3.2, §8.4).

One "system check" = payload + 3 cables + 3 robot ends against 12 mixed obstacles (4 spheres,
4 vertical cylinders, 4 axis-aligned cuboids) in the paper_sim layout (spec §1.2).  Batched calls of
N configurations, exact and paper modes; python-fcl (one object pair at a time) for reference.

Run:  PYTHONPATH=mcss_core /tmp/probe/venv/bin/python mcss_core/benchmarks/bench_collision.py [--n 10000]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from mcss_core.collision import SystemGeometry, system_clearances
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Sphere

BASES_M = np.array([[0.0, 5.0, 0.0], [-2.5 * np.sqrt(3.0), -2.5, 0.0], [2.5 * np.sqrt(3.0), -2.5, 0.0]])
SHOULDERS_M = BASES_M + np.array([0.0, 0.0, 4.0])
CABLE_M = 5.0


def make_obstacles(rng: np.random.Generator):
    shapes = []
    for _ in range(4):
        shapes.append(Sphere(tuple(rng.uniform([-2.5, -2.5, 0.5], [2.5, 2.5, 6.0])), float(rng.uniform(0.2, 0.5))))
        shapes.append(Cylinder(tuple(rng.uniform([-2.5, -2.5, 0.0], [2.5, 2.5, 5.0])), float(rng.uniform(0.2, 0.4)),
                               float(rng.uniform(0.4, 1.0))))
        shapes.append(Cuboid(tuple(rng.uniform([-2.5, -2.5, 0.5], [2.5, 2.5, 6.0])),
                             tuple(rng.uniform(0.3, 0.8, size=3))))
    return shapes


def make_configurations(rng: np.random.Generator, n: int, geometry: SystemGeometry):
    h = rng.uniform([-2.5, -2.5, 0.5], [2.5, 2.5, 4.0], size=(n, 3))
    b = np.repeat((h + [0.0, 0.0, 0.5 * geometry.object_height_m])[:, None, :], 3, axis=1)
    u = SHOULDERS_M[None] - b
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    u += rng.normal(scale=0.05, size=u.shape)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    return h, b + CABLE_M * u, b


def time_call(fn, repeats: int) -> float:
    fn()  # warm-up
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def fcl_rate(shapes, h, p, b, geometry: SystemGeometry, n_cfg: int) -> float:
    import fcl

    def obj_of(shape):
        if isinstance(shape, Sphere):
            return fcl.CollisionObject(fcl.Sphere(shape.radius_m), fcl.Transform(np.asarray(shape.center_m)))
        if isinstance(shape, Cylinder):
            return fcl.CollisionObject(fcl.Cylinder(shape.radius_m, shape.height_m),
                                       fcl.Transform(shape.geometric_center_m))
        return fcl.CollisionObject(fcl.Box(*shape.size_m), fcl.Transform(np.asarray(shape.center_m)))

    def rot_z_to(d):
        d = d / np.linalg.norm(d)
        z = np.array([0.0, 0.0, 1.0])
        v = np.cross(z, d)
        c = float(z @ d)
        if np.linalg.norm(v) < 1e-12:
            return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        return np.eye(3) + vx + vx @ vx / (1.0 + c)

    obstacles = [obj_of(s) for s in shapes]
    req = fcl.DistanceRequest()
    t0 = time.perf_counter()
    for i in range(n_cfg):
        elements = [fcl.CollisionObject(fcl.Cylinder(geometry.object_radius_m, geometry.object_height_m),
                                        fcl.Transform(h[i]))]
        for k in range(3):
            d = p[i, k] - b[i, k]
            elements.append(fcl.CollisionObject(fcl.Capsule(geometry.cable_radius_m, float(np.linalg.norm(d))),
                                                fcl.Transform(rot_z_to(d), 0.5 * (p[i, k] + b[i, k]))))
            elements.append(fcl.CollisionObject(fcl.Sphere(geometry.robot_end_radius_m), fcl.Transform(p[i, k])))
        for e in elements:
            for o in obstacles:
                fcl.distance(e, o, req, fcl.DistanceResult())
    return n_cfg / (time.perf_counter() - t0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10_000, help="configurations per batched call")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fcl-n", type=int, default=200, help="configurations for the fcl reference (0: skip)")
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    geometry = SystemGeometry()
    shapes = make_obstacles(rng)
    obstacles = ObstacleSet.from_shapes(shapes)
    h, p, b = make_configurations(rng, args.n, geometry)
    print(f"system = payload + 3 cables + 3 robot ends vs {len(shapes)} obstacles; N = {args.n} per call; "
          f"best of {args.repeats}")
    results = {}
    for mode in ("exact", "paper"):
        dt = time_call(lambda: system_clearances(h, p, b, obstacles, geometry, mode), args.repeats)
        results[mode] = system_clearances(h, p, b, obstacles, geometry, mode)
        print(f"  {mode:5s}: {dt * 1e3:8.2f} ms/call  {args.n / dt:12.0f} system checks/s  "
              f"(collisions in {results[mode].collides.mean() * 100:.1f} % of configurations)")
    # per-configuration obstacle placement (as for moving obstacles at each sample's time)
    drift = rng.normal(scale=0.1, size=(args.n, len(shapes), 3))
    batched = obstacles.at_positions(obstacles.reference_points_m + drift)
    dt = time_call(lambda: system_clearances(h, p, b, batched, geometry, "exact"), args.repeats)
    print(f"  exact, per-sample obstacle batch (N, 12, 3): {dt * 1e3:8.2f} ms/call  {args.n / dt:12.0f} checks/s")
    for tol in (1e-4, 1e-8):
        dt = time_call(lambda: system_clearances(h, p, b, obstacles, geometry, "exact", segment_tol_m=tol),
                       args.repeats)
        print(f"  exact, segment_tol_m={tol:g}: {dt * 1e3:8.2f} ms/call  {args.n / dt:12.0f} checks/s")
    if args.fcl_n > 0:
        m = min(args.fcl_n, args.n)
        print(f"  python-fcl reference (per-pair fcl.distance loop, {m} configs): "
              f"{fcl_rate(shapes, h, p, b, geometry, m):12.0f} checks/s")


if __name__ == "__main__":
    main()
