#!/usr/bin/env python3
"""Speed goals of the planning issues, measured (not asserted): median wall-clock runtime per run on
scenario 1 of SDBO 30×100, of every baseline, and of a whole SDBO–IDWA run (plan + simulated execution).

Usage: python mcss_planning/benchmarks/bench_planning_speed.py [--runs 20]
Prints median / p90 per algorithm and the ratio to SDBO. Run it on a quiet machine: the figures are
wall-clock and every other process on the 2 cores shows up in them.
"""
import argparse
import os
import time

import numpy as np

from mcss_core.config import load_scenario
from mcss_core.stability import stability_map_for_rig
from mcss_planning.fused import plan_sdbo_idwa
from mcss_planning.planners import PlanRequest, plan_global


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--scenario", default="scenario1")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    t0 = time.perf_counter()
    smap = stability_map_for_rig(sc.rig, workspace=sc.workspace)
    print(f"stability map: {time.perf_counter() - t0:.2f} s to load (built in {smap.build_seconds:.1f} s)")
    print(f"load average at start: {os.getloadavg()[0]:.2f} (2 cores)")
    rows = {}
    for alg in ("sdbo", "dbo", "pso", "idbo", "sdbo-idwa"):
        rts, evals = [], []
        for r in range(args.runs):
            req = PlanRequest(algorithm="sdbo" if alg == "sdbo-idwa" else alg, seed=1000 + r)
            out = (plan_sdbo_idwa(sc, req, smap.evaluate) if alg == "sdbo-idwa"
                   else plan_global(sc, req, smap.evaluate))
            rts.append(out.runtime_s)
            if out.optim is not None:
                evals.append(out.optim.n_evaluations)
        rows[alg] = (np.median(rts), np.percentile(rts, 90), np.mean(evals) if evals else float("nan"))
    base = rows["sdbo"][0]
    print(f"{'algorithm':<10} {'median s':>9} {'p90 s':>7} {'x SDBO':>7} {'evaluations':>12}")
    for alg, (med, p90, ev) in rows.items():
        print(f"{alg:<10} {med:9.3f} {p90:7.3f} {med / base:7.2f} {ev:12.0f}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
