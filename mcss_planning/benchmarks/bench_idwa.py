#!/usr/bin/env python3
"""Time of one IDWA decision (spec §6: window Eq. 16 + rollout + four critics Eq. 17) and of the executor.

Setting: shipped scenario 1 (12 static obstacles, §10.2) with its two moving obstacles S1, C1 as tracked
obstacles (constant-velocity prediction), payload states sampled along a static-collision-free path through
the obstacles at the time TRACK would be there, with random current velocities inside V_s. 343 candidates,
15 horizon steps. Figures printed (milliseconds):

* ``decide``: :meth:`IdwaPlanner.decide` as used every Δt (lossless pruning of obstacles beyond d_cap on);
* ``decide, no pruning``: every obstacle evaluated for every candidate and step (d_cap = 100 m; the
  scores change, the work is the worst case: 14 obstacles × 343 × 15);
* ``local target``: Eqs. 18–19 (every cycle E while in AVOID);
* ``execute_path``: a full scenario-1 run with IDWA (wall time per run and per simulated second).

Medians and 95th percentiles over ``--n`` decisions; on a shared machine the median is the figure to
quote. Calibration: the cost of one small numpy ufunc call on this machine.

    cd /work/main && source ros2_ws/install/setup.bash && python mcss_planning/benchmarks/bench_idwa.py
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from mcss_core.config import load_scenario

from mcss_planning.executor import execute_path
from mcss_planning.idwa import GlobalPath, IdwaParams, IdwaPlanner, LocalWorld
from mcss_planning.tracking import PredictedObstacles

SCENARIO1_PATH = np.array([[0.0, 2.0, 1.0], [-0.2, -0.1, 1.2], [0.0, -2.0, 3.0]])


def states(n: int, rng: np.random.Generator, params: IdwaParams):
    path = GlobalPath(SCENARIO1_PATH)
    s = rng.uniform(0.0, path.length_m, n)
    p = path.point_at(s) + rng.normal(0.0, 0.05, (n, 3))
    v = rng.uniform(-1.0, 1.0, (n, 3))
    v *= (params.v_max_mps * rng.uniform(0.0, 1.0, n) / np.linalg.norm(v, axis=1))[:, None]
    t = s / params.v_nom_mps
    return p, v, t


def timed(fn, args_list):
    out = np.empty(len(args_list))
    for i, args in enumerate(args_list):
        t0 = time.perf_counter()
        fn(*args)
        out[i] = time.perf_counter() - t0
    return out


def report(name: str, seconds: np.ndarray) -> None:
    ms = seconds * 1e3
    print(f"  {name:<28s} median {np.median(ms):7.3f} ms   p95 {np.percentile(ms, 95):7.3f} ms   "
          f"min {ms.min():7.3f} ms   (n = {ms.size})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=2000, help="decisions timed (default 2000)")
    ap.add_argument("--runs", type=int, default=5, help="executor runs timed (default 5)")
    ap.add_argument("--mode", choices=("exact", "paper"), default="exact", help="collision model")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    sc = load_scenario("scenario1")
    params = IdwaParams()
    world = LocalWorld.from_scenario(sc, args.mode)
    planner = IdwaPlanner(world, params)
    rng = np.random.default_rng(args.seed)
    p, v, t = states(args.n, rng, params)
    preds = [PredictedObstacles.from_truth(sc.dynamic_obstacles, ti) for ti in t]
    goal = np.asarray(sc.goal_m)
    calls = [(p[i], v[i], t[i], goal, preds[i]) for i in range(args.n)]

    x = np.ones(64)
    calib = timed(lambda: np.add(x, x), [()] * 20000)
    d = planner.decide(*calls[0])
    print(f"IDWA decision benchmark — scenario1, collision mode '{args.mode}', "
          f"{world.static.n_obstacles} static + {len(sc.dynamic_obstacles)} moving obstacles, "
          f"{d.window.velocities_mps.shape[0]} candidates, {params.n_horizon} horizon steps")
    print(f"  calibration: one small numpy ufunc call = {np.median(calib) * 1e6:.2f} µs")
    for c in calls[:50]:                       # warm-up
        planner.decide(*c)
    report("decide", timed(planner.decide, calls))
    no_prune = IdwaPlanner(world, params.replace(d_cap_m=100.0))
    report("decide, no pruning", timed(no_prune.decide, calls[: max(200, args.n // 4)]))
    adm = [planner.decide(*c).n_admissible for c in calls[:200]]
    print(f"  admissible candidates per decision (first 200): median {int(np.median(adm))}, min {min(adm)}")

    path = GlobalPath(SCENARIO1_PATH)
    lt_calls = [(p[i], t[i], path, 0.0, preds[i]) for i in range(min(300, args.n))]
    report("local target (Eqs. 18-19)", timed(planner.local_target, lt_calls))

    walls, sims = [], []
    for r in range(args.runs):
        t0 = time.perf_counter()
        res = execute_path(sc, SCENARIO1_PATH, params, np.random.default_rng(1000 + r), collision_mode=args.mode)
        walls.append(time.perf_counter() - t0)
        sims.append(res.duration_s)
        print(f"  execute_path run {r}: {res.reason}, {res.duration_s:.1f} s simulated, "
              f"{res.modes.count('AVOID') + res.modes.count('REJOIN')} IDWA steps of {len(res.modes)}, "
              f"wall {walls[-1]:.3f} s")
    print(f"  execute_path: median wall {np.median(walls):.3f} s per run, "
          f"{np.median(np.asarray(walls) / np.asarray(sims)) * 1e3:.1f} ms per simulated second")


if __name__ == "__main__":
    main()
