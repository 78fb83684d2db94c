"""`mcss bench table3`: force–position coordination per algorithm beside the paper's Table 3 (spec §10.5),
with figures like the paper's Figs. 14–17, and the lab rig's tension range (spec §10.9). Pure: no ROS."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Dict, List

import numpy as np

from mcss_core.config import load_scenario
from mcss_core.stability import stability_map_for_rig
from mcss_planning.bench import figures
from mcss_planning.bench.paper_values import TABLE3
from mcss_planning.bench.runner import fmt, machine_line, seeds_for
from mcss_planning.fused import plan_sdbo_idwa
from mcss_planning.planners import PlanRequest, plan_global

from mcss_control.coordination import coordinate, table3_metrics
from mcss_control.robots_result import coordinate_plan

ALGS = ("pso", "dbo", "sdbo", "sdbo-idwa")
LABELS = {"pso": "PSO", "dbo": "DBO", "sdbo": "SDBO", "sdbo-idwa": "SDBO–IDWA"}


def _one(scenario, smap, alg: str, seed: int, quasi_static: bool = False) -> Dict:
    req = PlanRequest(algorithm="sdbo" if alg == "sdbo-idwa" else alg, seed=seed)
    out = plan_sdbo_idwa(scenario, req, smap) if alg == "sdbo-idwa" else plan_global(scenario, req, smap)
    rec = {"algorithm": alg, "seed": seed, "object_success": bool(out.success)}
    if out.trajectory is None:
        return rec
    opt = "sdbo" if alg == "sdbo-idwa" else alg
    if quasi_static:  # the spec's §8.3-§8.4 as the paper has it: 100 samples of the executed trajectory
        res = coordinate(scenario, out.trajectory, opt, np.random.default_rng([seed, 8]))
    else:  # what `mcss plan` does: along the motion law's shaped motion (issue 17)
        res, motion = coordinate_plan(scenario, out.trajectory, opt, seed)
        rec["time_to_goal_s"] = float(motion.duration_s)
    m = table3_metrics(res).as_dict()
    rec.update(m)
    rec.update({"feasible": bool(np.all(res.feasible)), "end_collisions": int(res.end_collisions),
                "runtime_s": res.runtime_s, "_res": res})
    return rec


def table3(runs: int = 100, out_dir: Path = Path("docs"), scenario: str = "scenario1",
           quasi_static: bool = False) -> Dict:
    name = ("table3" if scenario == "scenario1" else f"table3_{scenario}") + ("_quasi_static" if quasi_static else "")
    (out_dir / "data").mkdir(parents=True, exist_ok=True)
    sc = load_scenario(scenario)
    smap = stability_map_for_rig(sc.rig, workspace=sc.workspace).evaluate
    t0 = time.perf_counter()
    recs: List[Dict] = []
    for alg in ALGS:
        for seed in seeds_for(scenario, runs):
            recs.append(_one(sc, smap, alg, seed, quasi_static))
    lab = load_scenario("lab")
    lab_map = stability_map_for_rig(lab.rig, workspace=lab.workspace).evaluate
    lab_recs = [_one(lab, lab_map, "sdbo-idwa", seed, quasi_static) for seed in seeds_for("lab", max(3, runs // 5))]
    elapsed = time.perf_counter() - t0
    keys = ["total_length_m", "fitness", "average_curvature_radius_m"]
    lines = [f"# Table 3: force–position coordination ({scenario})", "",
             f"Command: `mcss bench table3 --scenario {scenario} --runs {runs}` ({elapsed:.0f} s). {machine_line()}.", "",
             "Each run: the algorithm plans the object path (SDBO–IDWA: executed with IDWA), then the same "
             "algorithm optimises the robot-end offsets (spec §8.4; SDBO for SDBO–IDWA) "
             + ("on 100 samples of the executed trajectory (the paper's quasi-static model). " if quasi_static else
                "along the motion law's shaped motion at its 0.1 s samples, as `mcss plan` does (issue 17: the "
                "dynamic placement at the leading attachment, continuity 10, offsets at rest at the ends, "
                "smoothed ends, the time warp where the joints ask too much; sums over more samples than the "
                "paper's 100, so F_rob and the lengths are not the quasi-static table's). ") +
             "'optimal' = the run with the lowest F_rob among runs whose robots are feasible and collision-free.",
             "", "| algorithm | runs feasible & collision-free | optimal Σ K_pk (m) | optimal F_rob | avg curvature radius (m) "
             "| tension min–max (N) | min robot separation (m) | runs with cable collisions | paper: length / F_rob / radius |",
             "|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    best_res = {}
    for alg in ALGS:
        rs = [r for r in recs if r["algorithm"] == alg and "fitness" in r]
        good = [r for r in rs if r["feasible"] and r["cable_collisions"] == 0 and r.get("end_collisions", 0) == 0]
        best = min(good, key=lambda r: r["fitness"]) if good else None
        if best:
            best_res[alg] = best["_res"]
        tmin = min((r["min_tension_n"] for r in rs), default=float("nan"))
        tmax = max((r["max_tension_n"] for r in rs), default=float("nan"))
        summary[alg] = {"runs": len(rs), "good": len(good),
                        **({k: best[k] for k in keys} if best else {}),
                        "tension_min_n": tmin, "tension_max_n": tmax,
                        "min_separation_m": min((r["min_separation_m"] for r in rs), default=float("nan")),
                        "cable_collision_runs": sum(1 for r in rs if r["cable_collisions"] > 0)}
        p = TABLE3[alg]
        lines.append(f"| {LABELS[alg]} | {len(good)}/{len(rs)} | {fmt(best['total_length_m']) if best else '–'} | "
                     f"{fmt(best['fitness']) if best else '–'} | {fmt(best['average_curvature_radius_m']) if best else '–'} | "
                     f"{fmt(tmin, 1)}–{fmt(tmax, 1)} | {fmt(summary[alg]['min_separation_m'], 2)} | "
                     f"{summary[alg]['cable_collision_runs']} | {p[0]} / {p[1]} / {p[2]} |")
    lt = [(r["min_tension_n"], r["max_tension_n"]) for r in lab_recs if "min_tension_n" in r]
    lines += ["", f"Lab rig (spec §10.9, SDBO–IDWA, {len(lab_recs)} runs): tensions "
                  f"{fmt(min(a for a, _ in lt), 2)}–{fmt(max(b for _, b in lt), 2)} N over all samples; "
                  f"runs feasible and collision-free: "
                  f"{sum(1 for r in lab_recs if r.get('feasible') and r.get('cable_collisions', 1) == 0)}/{len(lab_recs)}; "
                  "paper: at most 8.2 N, no slack cable.", ""]
    summary["lab"] = {"tension_min_n": min(a for a, _ in lt) if lt else None,
                      "tension_max_n": max(b for _, b in lt) if lt else None}
    if "sdbo-idwa" in best_res:
        _figures(best_res["sdbo-idwa"], out_dir, name)
        lines += [f"![tensions]({name}_fig15_tensions.png)", "", f"![robot ends]({name}_fig16_robot_ends.png)", "",
                  f"![robot 1]({name}_fig17_robot1.png)", ""]
    (out_dir / f"{name}.md").write_text("\n".join(lines) + "\n")
    slim = [{k: v for k, v in r.items() if not k.startswith("_")} for r in recs + lab_recs]
    (out_dir / "data" / f"{name}_runs.json").write_text(json.dumps(slim, indent=0) + "\n")
    (out_dir / "data" / f"{name}_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print("\n".join(lines))
    return summary


def _figures(res, out_dir: Path, name: str) -> None:
    plt = figures._plt()
    t, T = res.t_s, res.tensions_n
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for k in range(T.shape[1]):
        ax.plot(t, T[:, k], label=f"cable {k + 1}")
    ax.set_xlabel("t (s)"); ax.set_ylabel("tension (N)"); ax.grid(alpha=0.3); ax.legend()
    ax.set_title("Fig. 15: cable tensions along the SDBO–IDWA trajectory")
    fig.tight_layout(); fig.savefig(out_dir / f"{name}_fig15_tensions.png", dpi=110); plt.close(fig)
    fig = plt.figure(figsize=(12, 3.8))
    ax3 = fig.add_subplot(1, 4, 1, projection="3d")
    views = [fig.add_subplot(1, 4, i) for i in (2, 3, 4)]
    for k in range(res.ends_m.shape[1]):
        P = res.ends_m[:, k]
        ax3.plot(P[:, 0], P[:, 1], P[:, 2], label=f"robot {k + 1}")
        for v, (i, j, lab) in zip(views, ((0, 1, "XOY"), (0, 2, "XOZ"), (1, 2, "YOZ"))):
            v.plot(P[:, i], P[:, j]); v.set_title(lab); v.grid(alpha=0.3)
    H = res.object_positions_m
    ax3.plot(H[:, 0], H[:, 1], H[:, 2], "k--", label="object")
    ax3.legend(fontsize=7)
    fig.suptitle("Fig. 16: robot-end trajectories"); fig.tight_layout()
    fig.savefig(out_dir / f"{name}_fig16_robot_ends.png", dpi=110); plt.close(fig)
    from mcss_core.trajectory import Trajectory

    tr = Trajectory(t, res.ends_m[:, 0])
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.4))
    for a, (data, lab) in zip(axs, ((tr.positions_m, "position (m)"), (tr.velocities_mps(), "velocity (m/s)"),
                                    (tr.accelerations_mps2(), "acceleration (m/s²)"), (tr.jerks_mps3(), "jerk (m/s³)"))):
        for i, c in enumerate("XYZ"):
            a.plot(t, np.asarray(data)[:, i], label=c)
        a.set_xlabel("t (s)"); a.set_ylabel(lab); a.grid(alpha=0.3)
    axs[0].legend()
    fig.suptitle("Fig. 17: robot 1 end, position/velocity/acceleration/jerk"); fig.tight_layout()
    fig.savefig(out_dir / f"{name}_fig17_robot1.png", dpi=110); plt.close(fig)
