"""`mcss bench goals`: goal after goal on one graph, with the fake rig's physical tensions (issue 17).

Brings the graph up (``mcss bringup`` on the fake rig, see ``graph-cpu``'s GraphRun), sends the goals one
after the other with ``mcss goal`` (``mcss reset`` after a failed one) and prints per goal: the result,
the time to goal, the emulator's physical tensions at rest after it (the last truth record; its mean
against the rig's ``tension_target_n``: a level that creeps goal after goal shows here) and their range
in motion. Then the totals: goals reached, the worst level at rest against the target (the ±15 % of issue 17) and
the tensions' range over the run against the band [T_min, T_max] and the band with its margin.

Default goals: scenario 1 (paper_sim) ten goals between y = -2.5 and -1 m, beyond the two moving
obstacles' stops; the lab scenario (lab_rig) six goals with the paper's lab goal. Exit 0 whatever the
figures (a benchmark reports), 2 when the graph did not start.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Dict, List

import numpy as np

DEFAULT_GOALS = {
    "scenario1": [(0.0, -2.0, 3.0), (0.5, -1.0, 3.0), (0.0, -2.5, 3.0), (-0.5, -1.0, 3.0), (0.0, -1.5, 2.5),
                  (0.5, -2.0, 3.5), (0.0, -1.0, 3.5), (0.0, -2.0, 3.0), (0.5, -1.0, 3.0), (0.0, -2.0, 3.0)],
    "lab": [(0.17, -0.2, 0.31), (-0.2, -0.2, 0.3), (-0.15, 0.1, 0.3), (0.17, -0.2, 0.31), (0.1, 0.2, 0.35),
            (-0.2, -0.2, 0.3)],
}


def register(b: argparse._SubParsersAction) -> None:
    from mcss_control.cli.bench_graph_cpu import add_run_arguments

    q = b.add_parser("goals", help="goal after goal on one graph: tensions at rest and in motion (fake rig)",
                     description=__doc__.split("\n\n")[0])
    add_run_arguments(q, "the scenario's list, see the module docstring")
    q.add_argument("--settle", type=float, default=10.0, help="seconds after ready before the first goal")


def _states(rows: List[dict]) -> List[dict]:
    return [r for r in rows if r.get("kind") == "state" and r.get("physics_ok", True)]


def run(args: argparse.Namespace) -> int:
    import time

    from mcss_control.cli.bench_graph_cpu import RIG_SCENARIO, GraphRun
    from mcss_core.config import load_scenario

    scenario = args.scenario or RIG_SCENARIO[args.rig]
    sc = load_scenario(scenario)
    rig = sc.rig
    goals = [tuple(g) for g in args.goal] if args.goal else DEFAULT_GOALS.get(scenario, [tuple(sc.goal_m)])
    g = GraphRun("goals", scenario, args.rig, args.param, (), args.keep)
    per_goal: List[Dict[str, object]] = []
    try:
        if not g.start():
            return 2
        time.sleep(args.settle)
        for goal in goals:
            n0 = len(_states(g.truth_rows()))
            doc = g.goal(goal, args.goal_timeout)
            time.sleep(2.0)  # the arms settle on their last targets
            st = _states(g.truth_rows())
            moving = np.array([s["tensions_n"] for s in st[n0:]], dtype=float)
            rest = np.array(st[-1]["tensions_n"], dtype=float) if st else np.full(rig.n_robots, np.nan)
            doc.update(rest_n=rest.tolist(),
                       motion_min_n=float(moving.min()) if moving.size else float("nan"),
                       motion_max_n=float(moving.max()) if moving.size else float("nan"))
            per_goal.append(doc)
    finally:
        final = g.stop()
    _print(scenario, args.rig, rig, per_goal, final)
    if args.json:
        args.json.write_text(json.dumps({"scenario": scenario, "rig": args.rig, "goals": per_goal,
                                         "fake_rig": final}, indent=1, default=str))
    return 0


def _print(scenario, rig_name, rig, per_goal, final) -> None:
    target = rig.tension_target_n
    lo, hi = rig.tension_limits_n
    blo, bhi = rig.tension_band_n
    print(f"\ngoals on {scenario} / {rig_name}: tension target {target:g} N, limits [{lo:g}, {hi:g}] N, band with "
          f"margin [{blo:.4g}, {bhi:.4g}] N")
    print(f"{'#':>2s} {'goal':24s} {'result':16s} {'time s':>7s} {'at rest N':22s} {'level %':>8s} {'in motion N':>14s}")
    worst = 0.0
    for k, d in enumerate(per_goal, 1):
        rest = np.array(d["rest_n"], dtype=float)
        level = 100.0 * (float(np.mean(rest)) - target) / target
        spread = 100.0 * float(np.max(np.abs(rest - target))) / target
        worst = max(worst, spread)
        print(f"{k:2d} {str(tuple(d['goal'])):24s} {str(d.get('error_name', d.get('error', '?'))):16s} "
              f"{d.get('duration_s', float('nan')):7.1f} {str(np.round(rest, 1).tolist()):22s} {level:+8.1f} "
              f"{d['motion_min_n']:6.1f}..{d['motion_max_n']:<6.1f}")
    ok = sum(1 for d in per_goal if d.get("exit") == 0)
    mins = [d["motion_min_n"] for d in per_goal]
    maxs = [d["motion_max_n"] for d in per_goal]
    print(f"reached {ok} of {len(per_goal)}; worst tension at rest {worst:.1f} % off the target (issue 17: <= 15 %)")
    if per_goal:
        print(f"tensions in motion {np.nanmin(mins):.1f}..{np.nanmax(maxs):.1f} N: "
              f"{'inside' if np.nanmin(mins) >= lo and np.nanmax(maxs) <= hi else 'OUTSIDE'} the limits, "
              f"{'inside' if np.nanmin(mins) >= blo and np.nanmax(maxs) <= bhi else 'outside'} the band with margin")
    if final:
        print(f"fake rig over the run: {final.get('tension_min_n', float('nan')):.1f}..{final.get('tension_max_n', float('nan')):.1f} N, "
              f"left the limits: {final.get('tension_left_limits')}")
