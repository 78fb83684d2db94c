#!/usr/bin/env python3
"""Per-iteration overhead of each optimiser, excluding fitness time (N = 30, D = 12 by default).

The problem is a 12-D sphere in [−3, 3]^D with a synthetic stability factor (S_c = 0 where x_0 < 0,
else 1), so SDBO's Eq. 15 path runs. Time spent inside ``problem.evaluate`` (including building the
Evaluation) is measured and subtracted from the run time; what remains is the optimiser's own cost
(its update rules, the search-space mapping and the evaluator's checks), divided by the iterations.
Each configuration is run ``--repeats`` times with different seeds; the median and the minimum over
runs are printed (on a shared machine the minimum is the better estimate), with the calls and
evaluations of the last run, and a calibration figure: the cost of one small numpy ufunc call, which
bounds what a pure-numpy iteration of ~100–150 such calls can cost.

    PYTHONPATH=mcss_core:mcss_planning python mcss_planning/benchmarks/bench_optim_overhead.py
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from mcss_planning.optim import Evaluation, Problem, Termination, minimize

CONFIGS = (
    ("pso", {}),
    ("dbo", {}),
    ("idbo", {}),
    ("sdbo", {}),                                  # all five improvements on
    ("sdbo", {"stability": False, "acceleration": False}),
    ("sdbo", {"obl": False, "sca": False, "mutation": False, "stability": False, "acceleration": False}),
)


class TimedSphere:
    """Sphere + step stability; accumulates the time spent inside evaluate."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def __call__(self, x: np.ndarray) -> Evaluation:
        t0 = time.perf_counter()
        out = Evaluation(np.einsum("ij,ij->i", x, x), (x[:, 0] >= 0.0).astype(float))
        self.seconds += time.perf_counter() - t0
        return out


def measure(algorithm: str, options: dict, population: int, dimension: int, iterations: int,
            repeats: int) -> tuple:
    per_iter = []
    calls = evals = 0
    for seed in range(repeats):
        fit = TimedSphere()
        problem = Problem("sphere", -3.0 * np.ones(dimension), 3.0 * np.ones(dimension), fit)
        res = minimize(algorithm, problem, Termination(max_iterations=iterations),
                       np.random.default_rng(seed), population=population, **options)
        per_iter.append((res.runtime_s - fit.seconds) / res.iterations)
        calls, evals = res.n_calls, res.n_evaluations
    per_iter = np.asarray(per_iter) * 1e3
    return float(np.median(per_iter)), float(per_iter.min()), calls, evals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=30)
    ap.add_argument("--dimension", type=int, default=12)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=30)
    args = ap.parse_args()
    print(f"optimiser overhead per iteration, fitness excluded: N={args.population}, D={args.dimension}, "
          f"T={args.iterations}, {args.repeats} runs each (init amortised over the iterations)")
    a = np.random.default_rng(0).random((args.population, args.dimension))
    b = a[0].copy()
    reps = 20000
    t0 = time.perf_counter()
    for _ in range(reps):
        a + b
    per_call_us = (time.perf_counter() - t0) / reps * 1e6
    print(f"machine calibration: one small numpy ufunc call ((N, D) + (D,)) = {per_call_us:.2f} us")
    print(f"{'algorithm':<52} {'median ms':>10} {'min ms':>8} {'calls':>6} {'evals':>6}")
    for algorithm, options in CONFIGS:
        med, best, calls, evals = measure(algorithm, options, args.population, args.dimension,
                                          args.iterations, args.repeats)
        name = algorithm + (" " + ",".join(f"{k}={v}" for k, v in options.items()) if options else "")
        if algorithm == "sdbo" and not options:
            name += " (all on)"
        print(f"{name:<52} {med:10.3f} {best:8.3f} {calls:6d} {evals:6d}")


if __name__ == "__main__":
    main()
