"""`make demo` / `mcss demo`: the graph on the fake rig with the paper's reference scenario (spec §10.2).

Brings up the whole graph (`mcss bringup`: scenario1 on paper_sim, S1 and C1 moving, every topic
recorded to MCAP, the fake rig's ground truth logged), sends the paper's goal (0, −2, 3) with
`mcss goal`, prints the outcome (reached or not, executed length, duration, minimum clearance, tension
range, collisions: all from the fake rig's ground truth beside the mission's own result), writes the
recording and two PNG figures (3D path with obstacles; tensions over time) under results/demo-<time>/,
and stops the graph. Exit 0 when the object reached the goal without collision with every tension in
[T_min, T_max]; 1 otherwise; 2 when the graph could not start.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

GOAL = (0.0, -2.0, 3.0)  # spec §10.2 q_e


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="`make demo`: the graph on the fake rig to the paper's goal")
    p.set_defaults(handler=run)


def _figures(summary, scenario, out_dir: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from mcss_planning.bench.figures import best_paths

    paths = [out_dir / "path_3d.png"]
    best_paths(scenario, {"object (fake-rig ground truth)": summary.object_m}, paths[0],
               "MCSS graph on the fake rig: scenario 1, S1 and C1 moving (3D and top view)")
    fig, ax = plt.subplots(figsize=(8, 4))
    t = summary.t_s - summary.t_s[0]
    for k in range(summary.tensions_n.shape[1]):
        ax.plot(t, summary.tensions_n[:, k], label=f"cable {k + 1}")
    lo, hi = scenario.rig.tension_limits_n
    ax.axhline(lo, color="k", ls="--", lw=0.8)
    ax.axhline(hi, color="k", ls="--", lw=0.8, label="[T_min, T_max]")
    ax.set_xlabel("fake-rig time [s]"), ax.set_ylabel("tension [N]")
    ax.set_ylim(0, max(hi * 1.05, float(np.nanmax(summary.tensions_n)) * 1.05))
    ax.legend(fontsize=8)
    ax.set_title("Cable tensions (physical, from the emulator's statics)")
    p = out_dir / "tensions.png"
    fig.savefig(p, dpi=110, bbox_inches="tight")
    plt.close(fig)
    paths.append(p)
    return paths


def run(args: argparse.Namespace) -> int:
    from mcss_control.run_analysis import analyse_truth, read_truth
    from mcss_core.config import load_scenario

    out_dir = Path("results") / time.strftime("demo-%Y%m%d-%H%M%S")
    out_dir.mkdir(parents=True, exist_ok=True)
    truth, mcap = out_dir / "truth.jsonl", out_dir / "run.mcap"
    scenario = load_scenario("scenario1")
    cmd = [sys.executable, "-m", "mcss_control.cli", "bringup", "--scenario", "scenario1", "--fake",
           "--log-dir", str(out_dir / "logs"), "--truth-log", str(truth), "--record", str(mcap)]
    print(f"mcss demo: bringing up the graph (logs, recording and figures in {out_dir})", flush=True)
    bringup = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env=dict(os.environ), start_new_session=True)
    try:
        ready = False
        for line in bringup.stdout:
            print("  " + line.rstrip(), flush=True)
            if "processes ready" in line:
                ready = True
                break
        if not ready:
            print("mcss demo: the graph did not start (see above)", file=sys.stderr)
            return 2
        print(f"mcss demo: mcss goal {GOAL[0]:g} {GOAL[1]:g} {GOAL[2]:g} --planner sdbo", flush=True)
        goal = subprocess.run([sys.executable, "-m", "mcss_control.cli", "goal", *map(str, GOAL), "--planner", "sdbo",
                               "--timeout", "300"], env=dict(os.environ), text=True, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT)
        lines = goal.stdout.splitlines()
        for line in lines[:3] + (["  ..."] if len(lines) > 8 else []) + lines[max(3, len(lines) - 5):]:
            print("  " + line, flush=True)
        time.sleep(1.0)
    finally:
        if bringup.poll() is None:
            os.killpg(bringup.pid, signal.SIGINT)
            try:
                rest, _ = bringup.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(bringup.pid, signal.SIGKILL)
                rest, _ = bringup.communicate()
            for line in (rest or "").splitlines()[-2:]:
                print("  " + line, flush=True)
    rows = read_truth(truth)
    summary = analyse_truth(rows, scenario, goal_m=GOAL)
    figs = _figures(summary, scenario, out_dir)
    lo, hi = scenario.rig.tension_limits_n
    reached = goal.returncode == 0 and summary.final_distance_to_goal_m <= 0.05
    ok = reached and summary.collision_samples == 0 and summary.samples_outside_limits == 0
    doc = dict(summary.as_dict(), goal_m=list(GOAL), mission_exit_code=goal.returncode, reached=reached)
    (out_dir / "outcome.json").write_text(json.dumps(doc, indent=1) + "\n")
    print("\nmcss demo: outcome (fake-rig ground truth)")
    print(f"  reached the goal:      {'yes' if reached else 'NO'} (final distance {summary.final_distance_to_goal_m:.3f} m)")
    print(f"  executed length:       {summary.executed_length_m:.2f} m in {summary.motion_duration_s:.1f} s of motion")
    print(f"  min clearance:         {summary.min_clearance_margin_m:+.3f} m with the safety margin, "
          f"{summary.min_clearance_contact_m:+.3f} m bare (moving obstacles {summary.min_dynamic_clearance_contact_m:+.3f} m)")
    print(f"  tensions:              {summary.tension_min_n:.1f} .. {summary.tension_max_n:.1f} N "
          f"(limits [{lo:g}, {hi:g}] N; {summary.samples_outside_limits} sample(s) outside)")
    print(f"  collisions:            {summary.collision_samples} sample(s)"
          + (f" ({', '.join(summary.collision_elements)})" if summary.collision_elements else ""))
    print(f"  files:                 {mcap}, {figs[0]}, {figs[1]}, {out_dir / 'outcome.json'}")
    return 0 if ok else 1
