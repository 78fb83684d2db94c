"""`mcss bench motion`: issue 17's figures of the motion law, per rig and scenario (a benchmark, not a test).

For every scenario: `mcss plan --algorithm sdbo-idwa` (the planner's trajectory, the motion law's shaped
motion, the coordinated robot ends: :func:`mcss_control.cli.plan.plan_document`), then `mcss replay` in
its default mode (the graph's command law through the MuJoCo plant's servos), with the plant's servo
exact and 10 % off the rig file's model. Scenarios: ten generated per rig with the shipped groups'
settings (spec §10.7: group A on paper_sim, the lab scaling on lab_rig; generator seeds 1-10, the planner
seeded alike) and the shipped ones of each rig. Prints a markdown table and writes it with every figure
(``--out``/motion.md and motion.json).

Columns: the time to goal (the shaped motion's duration), the largest centre error, the least fitting
degree over the axes the plan moves more than 5 cm along, the residual swing (tilt in the 5 s hold), the
window-averaged cable forces against the plan (largest error, and as a fraction of issue 17's tolerance:
5 % or 1 % of the weight), the least force at any physics step, the tension range against the rig's band
with its margin, planning + coordination wall time, whether every issue-17 criterion is met
(:data:`mcss_control.replay.CRITERIA`), and the centre error with the plant's servo at 0.9 and 1.1 × the
model's natural frequency.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Dict, List

GROUPS = {"paper_sim": "A", "lab_rig": "LAB"}
SHIPPED = {"paper_sim": ("scenario1", "scenario2", "scenario3", "scenario4", "scenario5", "scenario6",
                         "env_8x8x9", "env_10x10x9"), "lab_rig": ("lab",)}
MISMATCH = (0.9, 1.1)


def register(sub) -> None:
    q = sub.add_parser("motion", help="issue 17: the motion law through the MuJoCo plant, per rig and scenario",
                       description=__doc__.split("\n\n")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    q.add_argument("--seeds", default="1-10", help="generator seeds, e.g. 1-10 or 1,4,7 (default 1-10)")
    q.add_argument("--rigs", default="paper_sim,lab_rig", help="comma-separated rigs (default both)")
    q.add_argument("--no-shipped", action="store_true", help="the generated scenarios only")
    q.add_argument("--out", default="docs", help="output folder for motion.md / motion.json (default docs/)")


def _seeds(text: str) -> List[int]:
    out: List[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    if not out or min(out) < 0:
        raise ValueError(f"--seeds: expected non-negative seeds like 1-10 or 1,4,7, got {text!r}")
    return out


def _plan_args(seed: int) -> argparse.Namespace:
    return argparse.Namespace(algorithm="sdbo-idwa", seed=seed, iterations=100, population=30, collision="exact",
                              cable_check=False, weights=None, no_robots=False, quasi_static=False)


def measure(scenario, seed: int) -> Dict[str, Any]:
    """Plan ``scenario`` (planner seed ``seed``) and replay it (exact servo model, then the mismatches)."""
    from mcss_control import replay as rp
    from mcss_control.cli.plan import plan_document
    from mcss_planning.results import json_safe

    rig = scenario.rig
    row: Dict[str, Any] = {"scenario": scenario.name, "rig": rig.name, "seed": seed}
    t0 = time.perf_counter()
    doc, _ = plan_document(scenario, _plan_args(seed))
    row["plan_s"] = time.perf_counter() - t0
    row["planned"] = bool(doc.get("success"))
    row["plan_error"] = (doc.get("error") or {}).get("message")
    if "motion" not in doc or not doc.get("robots"):
        row["replayed"] = False
        return row
    try:
        motion = rp.plan_motion_from_document(json.loads(json.dumps(json_safe(doc))), scenario.name)
    except ValueError as exc:  # e.g. a sample without IK: nothing to replay, reported
        row.update(replayed=False, plan_error=f"{exc} (plan: {row['plan_error']})")
        return row
    band = rig.tension_band_n
    row.update(replayed=True, time_to_goal_s=motion.duration_s, band_n=list(band),
               law=doc["motion"]["law"], plan_tension_n=[doc["coordination"]["tension_min_n"],
                                                         doc["coordination"]["tension_max_n"]])
    for scale in (1.0,) + MISMATCH:
        path = rp.CommandPath.for_rig(rig, plant_servo_scale=scale)
        try:
            trace = rp.replay(motion, rig, "servo", path=path)
        except ValueError as exc:  # a plan the replay refuses (a step no arm follows): reported, not hidden
            row.update(replayed=False, plan_error=f"replay refused: {exc}")
            return row
        f = rp.replay_figures(motion, rig, trace)
        key = "exact" if scale == 1.0 else f"servo_x{scale:g}"
        row[key] = dict(f.to_dict(), failed=f.failed_criteria())
    return row


def _fmt(x, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def table(rows: List[Dict[str, Any]]) -> List[str]:
    head = ("| scenario | rig | to goal s | centre err max mm | R² min % | residual swing ° | force err max % | "
            "of tolerance | least force N | tensions N (band) | plan+coord s | issue-17 criteria | "
            "centre err mm, servo ×0.9 / ×1.1 |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        if not r.get("replayed"):
            out.append(f"| {r['scenario']} | {r['rig']} | not planned: {r.get('plan_error')} |" + " |" * 10)
            continue
        e = r["exact"]
        r2 = [e["fitting_degree_pct"][a] for a in e["motion_axes"]]
        r2min = min(r2) if r2 and all(v is not None for v in r2) else None
        lo, hi = r["band_n"]
        crit = "met" if not e["failed"] else "NOT met: " + "; ".join(e["failed"])
        if not r["planned"]:
            crit += f" (plan not successful: {r.get('plan_error')})"
        mm = " / ".join(_fmt(r[f"servo_x{s:g}"]["centre_error_max_mm"], ".1f") for s in MISMATCH)
        out.append(f"| {r['scenario']} | {r['rig']} | {r['time_to_goal_s']:.1f} | {e['centre_error_max_mm']:.2f} | "
                   f"{_fmt(r2min, '.3f')} | {e['residual_swing_deg']:.3f} | "
                   f"{_fmt(e['tension_window_error_max_pct'], '.2f')} | {_fmt(e['tension_tolerance_ratio_max'], '.2f')} | "
                   f"{e['tension_step_min_n']:.2f} | {e['tension_min_n']:.1f}..{e['tension_max_n']:.1f} "
                   f"({lo:g}..{hi:g}) | {r['plan_s']:.1f} | {crit} | {mm} |")
    return out


def run(args: argparse.Namespace) -> int:
    from mcss_core.config import load_rig, load_scenario
    from mcss_core.generator import generated_scenario

    rigs = [r.strip() for r in args.rigs.split(",") if r.strip()]
    for r in rigs:
        if r not in GROUPS:
            raise ValueError(f"--rigs: {r!r} is not one of {', '.join(GROUPS)}")
        load_rig(r)
    seeds = _seeds(args.seeds)
    jobs = []
    for r in rigs:
        jobs += [("gen", r, s) for s in seeds]
        if not args.no_shipped:
            jobs += [("shipped", r, name) for name in SHIPPED[r]]
    rows = []
    t0 = time.perf_counter()
    for kind, r, what in jobs:
        if kind == "gen":
            sc = generated_scenario(GROUPS[r], what)
            seed = what
        else:
            sc = load_scenario(what)
            seed = 1
        row = measure(sc, seed)
        rows.append(row)
        e = row.get("exact")
        print(f"bench motion: {sc.name} ({r}): " + (
            "not planned" if e is None else
            f"centre {e['centre_error_max_mm']:.2f} mm, swing {e['residual_swing_deg']:.3f}°, forces "
            f"{_fmt(e['tension_tolerance_ratio_max'], '.2f')} of tol., criteria "
            f"{'met' if not e['failed'] else 'NOT met'}") + f" [{time.perf_counter() - t0:.0f} s]",
            file=sys.stderr, flush=True)
    lines = table(rows)
    print("\n".join(lines))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    met = sum(1 for r in rows if r.get("replayed") and not r["exact"]["failed"])
    md = ["# Issue 17: the motion law through the MuJoCo plant", "",
          "`mcss bench motion` (mcss_control/cli/bench_motion.py): `mcss plan --algorithm sdbo-idwa` and "
          "`mcss replay` (default mode: the coordinator's C2 spline with the servo feed-forward, through the "
          "plant's servos) per scenario; generated scenarios: the shipped groups' settings with generator "
          f"seeds {args.seeds}, the planner seeded alike; shipped ones with planner seed 1. "
          f"Criteria met on {met} of {len(rows)} scenario(s). Wall time {time.perf_counter() - t0:.0f} s.", ""]
    (out / "motion.md").write_text("\n".join(md + lines) + "\n")
    (out / "motion.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    print(f"bench motion: {met}/{len(rows)} met every criterion; wrote {out / 'motion.md'}", file=sys.stderr)
    return 0
