#!/usr/bin/env python3
"""Benchmark of the force–position coordination (spec §8): prints figures, asserts nothing.

    python mcss_control/benchmarks/bench_coordination.py [--seeds 7] [--case path_a|spec_start|lab]
        [--algorithm sdbo] [--iterations 100] [--population 30] [--samples 100]

Each run is one call of ``coordination.coordinate`` on a 100-sample payload trajectory: nominal placement
(spec §8.3, ``statics.place_anchors_along_problem``, deterministic) + optimisation (SDBO 30×100 by
default, one seed per run) + final IK/tension/collision checks. Prints the per-run breakdown, then the
median and p90 over the seeds, plus the Table 3 columns (spec §10.5) and tension ranges.

Cases (scenario1 = spec §10.2 layout with the moving obstacles S1, C1):
* path_a: scenario1, payload path (0,2,4.5) → (0,−2,4.5) → (0,−2,3) above the obstacles, 0.3 m/s;
* spec_start: scenario1 from the spec start (0,2,1) up, across and down to the goal (the nominal cables
  cross an obstacle near the start, so the collision penalty is active in every evaluation);
* lab: lab scenario, straight line start → goal at 0.08 m/s (spec §10.9).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

_ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
for _pkg in ("mcss_control", "mcss_core", "mcss_planning"):
    sys.path.insert(0, os.path.join(_ROOT, _pkg))

from mcss_control import coordination as co  # noqa: E402
from mcss_core import trajectory as trj  # noqa: E402
from mcss_core.config import load_scenario  # noqa: E402

CASES = {
    "path_a": ("scenario1", [[0.0, 2.0, 4.5], [0.0, -2.0, 4.5], [0.0, -2.0, 3.0]], 0.3),
    "spec_start": ("scenario1", [[0.0, 2.0, 1.0], [0.0, 2.0, 4.5], [0.0, -2.0, 4.5], [0.0, -2.0, 3.0]], 0.3),
    "lab": ("lab", None, 0.08),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=sorted(CASES), default="path_a")
    ap.add_argument("--algorithm", default="sdbo", choices=co.ALGORITHMS)
    ap.add_argument("--seeds", type=int, default=7)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--population", type=int, default=30)
    ap.add_argument("--samples", type=int, default=100)
    args = ap.parse_args(argv)

    name, path, speed = CASES[args.case]
    scenario = load_scenario(name)
    if path is None:
        path = [scenario.start_m, scenario.goal_m]
    traj = trj.time_parametrise(np.asarray(path, float), speed, 0.5, 0.1)
    params = co.CoordinationParams(n_samples=args.samples)
    print(f"case {args.case}: scenario {name}, {traj.n_samples} executed samples over {traj.duration_s:.1f} s "
          f"-> n_s = {args.samples}; {args.algorithm} {args.population}x{args.iterations}; "
          f"{len(scenario.static_obstacles)} static + {len(scenario.dynamic_obstacles)} moving obstacles")
    co.coordinate(scenario, traj, "nominal", params=co.CoordinationParams(n_samples=10))  # warm-up (imports)

    rows = []
    for seed in range(args.seeds):
        t0 = time.perf_counter()
        r = co.coordinate(scenario, traj, args.algorithm, np.random.default_rng(seed), iterations=args.iterations,
                          population=args.population, params=params)
        wall = time.perf_counter() - t0
        evals = r.optim.n_evaluations if r.optim is not None else 0
        post = r.runtime_s - r.nominal_runtime_s - r.optimisation_runtime_s
        m = co.table3_metrics(r)
        rows.append((wall, r.nominal_runtime_s, r.optimisation_runtime_s, post, evals))
        print(f"seed {seed}: total {wall:6.3f} s = nominal {r.nominal_runtime_s:.3f} + optimisation "
              f"{r.optimisation_runtime_s:.3f} ({evals} evaluations, "
              f"{1e3 * r.optimisation_runtime_s / max(evals, 1):.3f} ms each) + checks {post:.3f} | "
              f"F_rob {r.fitness:.4f} (nominal {r.nominal_fitness:.4f}{', kept' if r.used_nominal else ''}) "
              f"length {m.total_length_m:.4f} m, curvature radius {m.average_curvature_radius_m:.4f} m, "
              f"T {m.min_tension_n:.2f}..{m.max_tension_n:.2f} N, min sep {m.min_separation_m:.2f} m, "
              f"cable collisions {m.cable_collisions} (nominal {r.nominal_cable_collisions}), "
              f"feasible {int(np.sum(r.feasible))}/{r.n_samples}")
    arr = np.array(rows)
    print("\nsummary over %d seeds (s):        median      p90" % len(rows))
    for j, label in enumerate(("total", "nominal placement", "optimisation", "final checks")):
        print(f"  {label:28s} {np.median(arr[:, j]):8.3f} {np.percentile(arr[:, j], 90):8.3f}")
    print(f"  evaluations per run          {np.median(arr[:, 4]):8.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
