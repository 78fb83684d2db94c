"""`mcss bench speed | obstacles | robots | dwa`: the paper's dynamic-obstacle experiments (spec §10.4,
§10.6 Figs. 19–20) and DWA against IDWA, all with SDBO–IDWA executed in simulated time."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Dict, Sequence

import numpy as np

from . import figures
from .runner import fmt, machine_line, run_tasks, seeds_for, summarise
from .tables import _group, _header, _prepare, _write

SPEEDS = (0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.0, 1.2, 1.5, 2.0)


def _sweep(name: str, title: str, cmd: str, param: str, values: Sequence, runs: int, jobs: int, out_dir: Path,
           scenario: str = "scenario1", modes: Sequence[str] = ("idwa",), xlabel: str = "", paper: str = "") -> Dict:
    _prepare(out_dir)
    tasks = []
    for v in values:
        for m in modes:
            for seed in seeds_for(scenario, runs):
                tasks.append(dict(scenario=scenario, algorithm="sdbo-idwa", kind="executor", seed=seed,
                                  scenario_overrides={param: v}, executor={"mode": m},
                                  label=f"{m}:{v}", record_extra={"label": f"{m}:{v}", "value": v, "mode": m}))
    t0 = time.perf_counter()
    recs = run_tasks(tasks, jobs)
    elapsed = time.perf_counter() - t0
    groups = _group(recs, key=("label",))
    lines = _header(title, runs, f"{cmd} --runs {runs}", elapsed)
    lines += [f"| {xlabel} | executor | success | runs with collisions | mean runtime (s) | median runtime (s) | "
              "mean length (m) |", "|---|---|---|---|---|---|---|"]
    summary = {}
    for m in modes:
        for v in values:
            sm = summarise(groups.get((f"{m}:{v}",), []))
            summary[f"{m}:{v}"] = sm
            lines.append(f"| {v} | {m.upper()} | {sm['success_rate'] * 100:.0f} % | {sm['collision_runs']} | "
                         f"{fmt(sm['runtime_mean'], 3)} | {fmt(sm['runtime_median'], 3)} | {fmt(sm['length_mean'])} |")
    if paper:
        lines += ["", f"Paper: {paper}"]
    plt = figures._plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for m in modes:
        a1.plot(values, [summary[f"{m}:{v}"]["runtime_mean"] for v in values], "o-", label=m.upper())
        a2.plot(values, [100 * summary[f"{m}:{v}"]["success_rate"] for v in values], "o-", label=m.upper())
    a1.set_xlabel(xlabel); a1.set_ylabel("mean runtime per run (s)"); a1.grid(alpha=0.3); a1.legend()
    a2.set_xlabel(xlabel); a2.set_ylabel("success (%)"); a2.set_ylim(0, 105); a2.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_dir / f"{name}.png", dpi=110)
    plt.close(fig)
    lines += ["", f"![{name}]({name}.png)", ""]
    _write(out_dir, name, lines, recs, summary)
    return summary


def speed(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs")) -> Dict:
    return _sweep("fig13_speed", "Fig. 13: moving-obstacle speed against runtime and success (scenario 1)",
                  "mcss bench speed", "dynamic_speed_mps", SPEEDS, runs, jobs, out_dir,
                  xlabel="obstacle speed (m/s)",
                  paper="success > 95 % below 1 m/s; runtime grows by 8.49 s (low speeds) to 15.99 s (high).")


def obstacles(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs")) -> Dict:
    return _sweep("fig19_obstacles", "Fig. 19: number of static obstacles (nested sets of scenario 1's layout)",
                  "mcss bench obstacles", "n_static", (3, 6, 9, 12), runs, jobs, out_dir,
                  xlabel="static obstacles",
                  paper="runtime rises slightly with more obstacles; 100 % success and no collision at 6 and 12.")


def robots(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs")) -> Dict:
    return _sweep("fig20_robots", "Fig. 20: number of robots (bases on the 5 m circle from azimuth 90°)",
                  "mcss bench robots", "rig_robots", (2, 3, 4, 5), runs, jobs, out_dir, xlabel="robots",
                  paper="runtime rises significantly with team size; 100 % success for 2–3 robots, 97 % for 4–5.")


def dwa(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs")) -> Dict:
    """DWA (no global guidance), SDBO tracked without replanning, and SDBO–IDWA, on the moving-obstacle
    scenes at the paper's 0.1 m/s and at 0.3 m/s."""
    return _sweep("dwa_vs_idwa", "DWA, SDBO tracked blindly, and SDBO–IDWA (scenario 1, moving obstacles)",
                  "mcss bench dwa", "dynamic_speed_mps", (0.1, 0.3), runs, jobs, out_dir,
                  modes=("dwa", "track_only", "idwa"), xlabel="obstacle speed (m/s)")
