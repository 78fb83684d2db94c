#!/usr/bin/env python3
"""Benchmark of the statics hot paths (spec §2.4–§2.5, §5.5): prints figures, asserts nothing.

    PYTHONPATH=mcss_core python mcss_core/benchmarks/bench_statics.py [--no-map] [--seed 0]

Figures: tension solves per second (batched and one call per state, n = 3 and n = 5), anchor placements
per second (batched, one call per point, and along a trajectory), and the time to precompute the 6×6×9 m
stability map at 0.25 m spacing for the paper_sim rig (spec §1.2).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from mcss_core import stability as sb  # noqa: E402
from mcss_core import statics as st  # noqa: E402

S3 = np.sqrt(3.0)
BASES = np.array([[0.0, 5.0, 0.0], [-2.5 * S3, -2.5, 0.0], [2.5 * S3, -2.5, 0.0]])
LINKS = np.tile([4.0, 3.0, 2.0], (3, 1))
LIMITS = np.tile([[-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, 0.0]], (3, 1, 1))
TLIM = (5.0, 100.0)
OFFSET = (0.0, 0.0, 0.15)


def rate(fn, count, repeat=3):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return count / best, best


def random_states(rng, N, n):
    A = rng.uniform([-2, -2, 1], [2, 2, 4], size=(N, 3))
    psi = np.pi / 2 + 2 * np.pi * np.arange(n) / n + rng.normal(0, 0.2, (N, n))
    beta = rng.uniform(0.6, 1.2, (N, n))
    u = np.stack([np.cos(beta) * np.cos(psi), np.cos(beta) * np.sin(psi), np.sin(beta)], -1)
    return A, A[:, None, :] + 5.0 * u


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--no-map", action="store_true", help="skip the stability-map precompute")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)

    print("tension solves (lumped model, spec §2.4)")
    for n, N in ((3, 100_000), (5, 20_000)):
        A, P = random_states(rng, N, n)
        r, _ = rate(lambda: st.tensions(P, A[:, None, :], 10.0, TLIM), N)
        res = st.tensions(P, A[:, None, :], 10.0, TLIM)
        print(f"  n={n} batched  {N:7d} states: {r:12,.0f} solves/s  (feasible {res.feasible.mean():.0%})")
        k = 1000
        r1, _ = rate(lambda: [st.tensions(P[i], A[i][None, :], 10.0, TLIM) for i in range(k)], k, repeat=2)
        print(f"  n={n} single   {k:7d} calls : {r1:12,.0f} solves/s")

    prob = st.make_anchor_problem(BASES, LINKS, LIMITS, 5.0, 10.0, TLIM, OFFSET)
    print("anchor placement (spec §2.5, paper_sim, joint limits enforced)")
    pts = rng.uniform([-3, -3, 0.5], [3, 3, 6.0], size=(1000, 3))
    r, dt = rate(lambda: st.place_anchors_problem(prob, pts), len(pts), repeat=1)
    pl = st.place_anchors_problem(prob, pts)
    print(f"  batched {len(pts)} points in Ω: {r:8.0f} placements/s ({1e3 * dt / len(pts):.2f} ms/point, "
          f"feasible {pl.feasible.mean():.0%})")
    single = pts[:40]
    r1, dt1 = rate(lambda: [st.place_anchors_problem(prob, p) for p in single], len(single), repeat=1)
    print(f"  single  {len(single)} calls        : {r1:8.0f} placements/s ({1e3 * dt1 / len(single):.1f} ms/point)")
    s = np.linspace(0, 1, 50)[:, None]
    path = (1 - s) * np.array([0.0, 2.0, 1.0]) + s * np.array([0.0, -2.0, 3.0])
    r2, dt2 = rate(lambda: st.place_anchors_along_problem(prob, path), len(path), repeat=1)
    print(f"  trajectory {len(path)} samples (w_c = 0.1): {r2:8.0f} samples/s ({1e3 * dt2 / len(path):.1f} ms/sample)")

    if not args.no_map:
        print("stability map (spec §2.5): Ω = [-3,3]×[-3,3]×[0,9], spacing 0.25 m")
        t = time.perf_counter()
        m = sb.build_stability_map(prob, (-3, -3, 0), (3, 3, 9), 0.25, use_cache=False)
        dt = time.perf_counter() - t
        print(f"  {np.prod(m.shape)} grid points {m.shape}: {dt:.1f} s "
              f"({1e3 * dt / np.prod(m.shape):.2f} ms/point), feasible {m.feasible.mean():.1%}")
        q = rng.uniform([-3, -3, 0], [3, 3, 9], size=(100_000, 3))
        r3, _ = rate(lambda: m.evaluate(q), len(q))
        print(f"  trilinear evaluation: {r3:,.0f} points/s")
        for p in ((0, 2, 1), (0, -2, 3), (2, -2, 4), (0, 0, 6), (3, -3, 5)):
            print(f"  S_c{p} = {float(m.evaluate(np.array(p, float))):.3f}")


if __name__ == "__main__":
    main()
