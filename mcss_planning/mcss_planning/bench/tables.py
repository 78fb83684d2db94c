"""`mcss bench table2 | table4 | ablation | ompl`: the paper's static comparisons (spec §10.3, §10.6),
the SDBO ablation and OMPL side by side. Each writes docs/<name>.md, docs/data/<name>.json and PNGs."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from . import figures
from .paper_values import TABLE2, TABLE2_LABEL, TABLE4
from .runner import fmt, machine_line, run_tasks, save_records, seeds_for, summarise

GLOBAL = ("pso", "dbo", "idbo", "sdbo")
LABELS = {"pso": "PSO", "dbo": "DBO", "idbo": "IDBO (stand-in)", "sdbo": "SDBO", "sdbo-idwa": "SDBO–IDWA",
          "dqn": "DQN"}


def _prepare(out_dir: Path) -> None:
    (out_dir / "data").mkdir(parents=True, exist_ok=True)


# algorithms that are not run by plan_global: SDBO–IDWA by the executor, DQN by its greedy policy
_KINDS = {"sdbo-idwa": "executor", "dqn": "dqn"}


def _tasks(scenarios, algorithms, runs, kind="global", **extra):
    return [dict(scenario=s, algorithm=a, seed=seed, kind=_KINDS.get(a, kind), **extra)
            for s in scenarios for a in algorithms for seed in seeds_for(s, runs)]


def _dqn_notes(records) -> List[str]:
    """The DQN's training, reported apart from its runtime (spec §9: runtime excludes training)."""
    from mcss_planning.dqn.policy import cached_policy

    meta = cached_policy().meta
    kept = meta.get("kept_validation") or {}
    rt = [r["runtime_s"] for r in records]
    spread = f"{min(rt):.3f}–{max(rt):.3f} s" if rt else "–"
    return [f"DQN: runtime is the inference wall time of the greedy rollout (state features, network passes, time "
            f"law; the weights are loaded once per process, not timed). Training is not in it: "
            f"{meta.get('training_time_s', float('nan')) / 60:.0f} min for {meta.get('steps')} steps "
            f"(`{meta.get('command')}`, seed {meta.get('seed')}, torch {meta.get('torch_version')}; kept weights of "
            f"step {kept.get('step')}, greedy validation success {kept.get('success_rate', float('nan')) * 100:.0f} %). "
            f"The greedy policy is deterministic: every run of a scenario gives the same trajectory, only the "
            f"runtime varies ({spread} here).", ""]


def _group(records, key=("scenario", "label")):
    out: Dict[tuple, List[Dict]] = {}
    for r in records:
        out.setdefault(tuple(r[k] for k in key), []).append(r)
    return out


def _run_labelled(out_dir: Path, tasks, jobs: int):
    """Run the tasks (each record labelled by its algorithm): (records, elapsed s, groups)."""
    _prepare(out_dir)
    t0 = time.perf_counter()
    recs = run_tasks(tasks, jobs)
    for r in recs:
        r["label"] = r["algorithm"]
    return recs, time.perf_counter() - t0, _group(recs)


def _header(title: str, runs: int, cmd: str, elapsed: float) -> List[str]:
    return [f"# {title}", "", f"Command: `{cmd}` ({runs} runs per cell, {elapsed:.0f} s in all). {machine_line()}.",
            ""]


def table4(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs"), algorithms: Sequence[str] = GLOBAL,
           scenarios: Sequence[str] = tuple(f"scenario{i}" for i in range(1, 7)), name: str = "table4_static",
           cmd: str = "mcss bench table4 --static") -> Dict:
    """Table 4 of the paper: per scenario and algorithm, mean/std fitness of the executed trajectory
    (F_obj with P_dyn on), minimum length, mean runtime, runs with collisions, success rate."""
    recs, elapsed, groups = _run_labelled(out_dir, _tasks(scenarios, algorithms, runs), jobs)
    if tuple(algorithms) == GLOBAL:
        scope = " (global planners only)"
    elif set(algorithms) >= set(GLOBAL) | {"sdbo-idwa", "dqn"}:
        scope = ""
    else:
        scope = f" ({', '.join(LABELS.get(a, a) for a in algorithms)} only)"
    lines = _header("Table 4: six scenarios, 6×6×9 m" + scope, runs, f"{cmd} --runs {runs}", elapsed)
    lines += ["| scen. | algorithm | avg fitness | std | min length (m) | mean runtime (s) | median runtime (s) | "
              "runs with collisions | success | paper: avg fitness / std / length / runtime / collisions |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for s in scenarios:
        sid = int(s.replace("scenario", ""))
        for a in algorithms:
            sm = summarise(groups.get((s, a), []))
            summary[f"{s}/{a}"] = sm
            p = TABLE4.get(sid, {}).get(a)
            ptxt = " / ".join(fmt(v, 4 if i < 3 else 2) if i < 4 else str(v) for i, v in enumerate(p)) if p else "–"
            lines.append(f"| {sid} | {LABELS.get(a, a)} | {fmt(sm['fitness_mean'])} | {fmt(sm['fitness_std'])} | "
                         f"{fmt(sm['length_min'])} | {fmt(sm['runtime_mean'], 3)} | {fmt(sm['runtime_median'], 3)} | "
                         f"{sm['collision_runs']} | {sm['success_rate'] * 100:.0f} % | {ptxt} |")
    lines += ["", "Fitness is F_obj of the executed, time-stamped trajectory with the moving obstacles on (spec §7); "
              "min length is over runs that succeeded; a run succeeds when its executed trajectory is collision-free "
              "(exact geometry, payload against static and moving obstacles and the floor) and ends at the goal.",
              ""]
    if "dqn" in algorithms:
        lines += _dqn_notes([r for r in recs if r["algorithm"] == "dqn"])
    # figures for scenario 1
    s1 = {LABELS.get(a, a): groups.get(("scenario1", a), []) for a in algorithms}
    if any(s1.values()):
        conv = {k: v for k, v in s1.items() if v and v[0].get("convergence")}   # optimisers only (not DQN)
        if conv:
            figures.convergence(conv, out_dir / f"fig11_convergence_{name}.png", "Scenario 1: mean best-so-far fitness")
        figures.per_run_fitness(s1, out_dir / f"fig12_run_fitness_{name}.png", "Scenario 1: fitness of every run")
        from mcss_core.config import load_scenario

        best = {k: min(v, key=lambda r: r["fitness"])["path"] for k, v in s1.items() if v}
        figures.best_paths(load_scenario("scenario1"), best, out_dir / f"fig9_best_paths_{name}.png",
                           "Scenario 1: best executed path of each algorithm")
        lines += [(f"![convergence](fig11_convergence_{name}.png) " if conv else "")
                  + f"![per-run fitness](fig12_run_fitness_{name}.png)", "", f"![best paths](fig9_best_paths_{name}.png)", ""]
    _write(out_dir, name, lines, recs, summary)
    return summary


def table2(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs"),
           algorithms: Sequence[str] = ("pso", "dbo", "sdbo"), name: str = "table2",
           cmd: str = "mcss bench table2") -> Dict:
    """Table 2: environment size against runtime (and success)."""
    envs = ("scenario1", "env_8x8x9", "env_10x10x9")
    recs, elapsed, groups = _run_labelled(out_dir, _tasks(envs, algorithms, runs), jobs)
    lines = _header("Table 2: environment size against runtime", runs, f"{cmd} --runs {runs}", elapsed)
    lines += ["| environment | " + " | ".join(f"{LABELS.get(a, a)} mean / median runtime (s), success"
                                             for a in algorithms) + " | paper (MATLAB s) |",
              "|---" * (len(algorithms) + 2) + "|"]
    summary = {}
    for e in envs:
        cells = []
        for a in algorithms:
            sm = summarise(groups.get((e, a), []))
            summary[f"{e}/{a}"] = sm
            cells.append(f"{fmt(sm['runtime_mean'], 3)} / {fmt(sm['runtime_median'], 3)}, "
                         f"{sm['success_rate'] * 100:.0f} %")
        paper = ", ".join(f"{LABELS.get(a, a)} {v}" for a, v in TABLE2[e].items())
        lines.append(f"| {TABLE2_LABEL[e]} | " + " | ".join(cells) + f" | {paper} |")
    figures.bars([TABLE2_LABEL[e] for e in envs],
                 {LABELS.get(a, a): [summary[f"{e}/{a}"]["runtime_mean"] for e in envs] for a in algorithms},
                 out_dir / f"{name}_runtime.png", "mean runtime per run (s)", "Table 2: runtime against environment size")
    lines += ["", f"![runtime]({name}_runtime.png)", ""]
    _write(out_dir, name, lines, recs, summary)
    return summary


ABLATION = {
    "SDBO (all five)": {},
    "− OBL init": {"obl": False},
    "− sine–cosine": {"sca": False},
    "− best mutation": {"mutation": False},
    "− stability pull": {"stability": False},
    "− acceleration": {"acceleration": False},
    "none (= DBO)": {"obl": False, "sca": False, "mutation": False, "stability": False, "acceleration": False},
    "SDBO, centered space": {"space": "centered"},
    "DBO, centered space": "dbo-centered",
    "SDBO, pull to best stable": {"stability_target": "best_stable"},
}


def ablation(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs"),
             scenarios: Sequence[str] = ("scenario1", "scenario2"), name: str = "ablation",
             cmd: str = "mcss bench ablation") -> Dict:
    """SDBO with each improvement removed (and the search-space sensitivity of spec §12)."""
    tasks = []
    for s in scenarios:
        for label, opts in ABLATION.items():
            if opts == "dbo-centered":
                alg, o = "dbo", {"space": "centered"}
            else:
                alg, o = "sdbo", opts
            for seed in seeds_for(s, runs):
                tasks.append(dict(scenario=s, algorithm=alg, seed=seed, label=label,
                                  request={"algorithm_options": o}, record_extra={"label": label}))
    _prepare(out_dir)
    t0 = time.perf_counter()
    recs = run_tasks(tasks, jobs)
    elapsed = time.perf_counter() - t0
    groups = _group(recs)
    lines = _header("SDBO ablation: each improvement removed", runs, f"{cmd} --runs {runs}", elapsed)
    lines += ["| scenario | variant | avg fitness | std | min length (m) | median runtime (s) | runs with collisions | "
              "success |", "|---|---|---|---|---|---|---|---|"]
    summary = {}
    for s in scenarios:
        for label in ABLATION:
            sm = summarise(groups.get((s, label), []))
            summary[f"{s}/{label}"] = sm
            lines.append(f"| {s} | {label} | {fmt(sm['fitness_mean'])} | {fmt(sm['fitness_std'])} | "
                         f"{fmt(sm['length_min'])} | {fmt(sm['runtime_median'], 3)} | {sm['collision_runs']} | "
                         f"{sm['success_rate'] * 100:.0f} % |")
    s1 = {label: groups.get((scenarios[0], label), []) for label in ABLATION}
    figures.convergence(s1, out_dir / f"{name}_convergence.png", f"{scenarios[0]}: SDBO ablation")
    lines += ["", f"![ablation convergence]({name}_convergence.png)", ""]
    _write(out_dir, name, lines, recs, summary)
    return summary


def ompl(runs: int = 100, jobs: int = 1, out_dir: Path = Path("docs"),
         scenarios: Sequence[str] = tuple(f"scenario{i}" for i in range(1, 7)), name: str = "ompl",
         cmd: str = "mcss bench ompl", budget_runs: Optional[int] = None) -> Dict:
    """OMPL RRT*, Informed RRT*, BIT* beside SDBO, each OMPL planner with a time budget equal to SDBO's
    median runtime measured in the same run on the same scenario."""
    from mcss_planning.ompl_planner import OMPL_PLANNERS

    _prepare(out_dir)
    t0 = time.perf_counter()
    sdbo = run_tasks(_tasks(scenarios, ("sdbo",), runs), jobs)
    for r in sdbo:
        r["label"] = "sdbo"
    budgets = {s: float(np.median([r["runtime_s"] for r in sdbo if r["scenario"] == s])) for s in scenarios}
    tasks = [dict(scenario=s, algorithm=p, seed=seed, kind="ompl", time_budget_s=budgets[s])
             for s in scenarios for p in OMPL_PLANNERS for seed in seeds_for(s, runs)]
    orecs = run_tasks(tasks, jobs)
    for r in orecs:
        r["label"] = r["algorithm"]
    elapsed = time.perf_counter() - t0
    groups = _group(sdbo + orecs)
    lines = _header("OMPL beside SDBO (same scenarios, same collision model, SDBO's median runtime as budget)",
                    runs, f"{cmd} --runs {runs}", elapsed)
    lines += ["| scenario | planner | budget (s) | success (static only) | success (with moving obstacles) | "
              "min length (m) | mean length (m) | mean fitness |", "|---|---|---|---|---|---|---|---|"]
    summary = {}
    names = {"sdbo": "SDBO", **{k: f"OMPL {v}" for k, v in OMPL_PLANNERS.items()}}
    for s in scenarios:
        for p in ("sdbo",) + tuple(OMPL_PLANNERS):
            rs = groups.get((s, p), [])
            sm = summarise(rs)
            static_ok = sum(1 for r in rs if r["error"] in ("NONE", "NO_VALID_PATH") and r["static_collisions"] == 0
                            and np.isfinite(r["length_m"])) / max(len(rs), 1)
            sm["static_success_rate"] = static_ok
            lens = [r["length_m"] for r in rs if np.isfinite(r["length_m"]) and r["static_collisions"] == 0]
            sm["static_length_min"] = float(min(lens)) if lens else float("nan")
            sm["static_length_mean"] = float(np.mean(lens)) if lens else float("nan")
            summary[f"{s}/{p}"] = sm
            lines.append(f"| {s} | {names[p]} | {fmt(budgets[s], 3)} | {static_ok * 100:.0f} % | "
                         f"{sm['success_rate'] * 100:.0f} % | {fmt(sm['static_length_min'])} | "
                         f"{fmt(sm['static_length_mean'])} | {fmt(sm['fitness_mean'])} |")
    lines += ["", "OMPL plans in R³ without time, so it cannot see the moving obstacles S1 and C1; SDBO plans with "
              "their known motion (spec §7). 'Static only' counts runs whose path is free of static obstacles and "
              "the floor; lengths are over those runs.", ""]
    _write(out_dir, name, lines, sdbo + orecs, summary)
    return summary


def _write(out_dir: Path, name: str, lines: List[str], records: List[Dict], summary: Dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / f"{name}.md").write_text("\n".join(lines) + "\n")
    save_records(records, out_dir / "data" / f"{name}_runs.json")
    (out_dir / "data" / f"{name}_summary.json").write_text(json.dumps(summary, indent=1, allow_nan=True) + "\n")
    print("\n".join(lines))
