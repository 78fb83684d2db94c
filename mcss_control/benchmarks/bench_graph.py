#!/usr/bin/env python3
"""Latency and rate of the running graph on the fake rig (issue: node graph).

Brings up the whole graph (scenario1, paper_sim, fake rig) on a private ROS domain and a free UDP
port plan, sends the paper's goal (0, −2, 3) and measures while the object moves:

* obstacle message → new object setpoint: for every setpoint that is the first to use a new
  `obstacles` message (the local planner's evaluation names the stamp of the message it used), the
  setpoint's stamp minus the obstacle message's stamp (the tracker driver stamps it on receipt of the
  UDP frame). p50 / p99 / max in ms.
* object setpoint → joint command (the coordinator's solve and publish): the first joint_command of
  robot 1 stamped after the setpoint, minus the setpoint's stamp. p50 / p99 in ms.
* control-loop rate achieved: setpoint inter-arrival times at a subscriber (p50, p1/p99 of the rate)
  and the local planner's own step time.
* CPU of every process over the motion (from /proc, % of one core).

Usage: python mcss_control/benchmarks/bench_graph.py [--goal X Y Z] [--runs N]
"""
from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from mcss_control.cli.bench_graph_cpu import children, cpu_ticks  # one /proc reader for both benchmarks


def pct(a, q):
    return float(np.percentile(np.asarray(a, dtype=float), q)) if len(a) else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--goal", type=float, nargs=3, default=(0.0, -2.0, 3.0))
    args = ap.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 200)))
    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    from mcss_msgs.msg import LocalPlannerDecision, ObjectSetpoint
    from sensor_msgs.msg import JointState

    from mcss_ros import conversions as cv

    work = Path(tempfile.mkdtemp(prefix="mcss-bench-graph-"))
    base = random.SystemRandom().randrange(20000, 40000, 10)
    bringup = subprocess.Popen([sys.executable, "-m", "mcss_control.cli", "bringup", "--udp-base-port", str(base),
                                "--log-dir", str(work / "logs")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, start_new_session=True)
    for line in bringup.stdout:
        if "processes ready" in line:
            break
        if bringup.poll() is not None:
            print("bench_graph: the graph did not start", file=sys.stderr)
            return 2
    rclpy.init()
    node = rclpy.create_node("bench_graph", namespace="/mcss")
    sp, ev, jc = [], [], []
    node.create_subscription(ObjectSetpoint, "object_setpoint",
                             lambda m: sp.append((time.time(), cv.stamp_s(m.header.stamp), m.mode)),
                             cv.qos("object_setpoint"))
    node.create_subscription(LocalPlannerDecision, "local_planner/decision", ev.append,
                             cv.qos("local_planner/decision"))
    node.create_subscription(JointState, "robot_1/joint_command", lambda m: jc.append(cv.stamp_s(m.header.stamp)),
                             cv.qos("robot_1/joint_command"))
    ex = MultiThreadedExecutor(num_threads=2)
    ex.add_node(node)
    threading.Thread(target=ex.spin, daemon=True).start()
    procs = children(bringup.pid)
    ticks0 = {p: cpu_ticks(p) or 0 for p in procs}
    t0 = time.time()
    goal = subprocess.run([sys.executable, "-m", "mcss_control.cli", "goal", *map(str, args.goal), "--json"],
                          capture_output=True, text=True)
    wall = time.time() - t0
    ticks1 = {p: cpu_ticks(p) or 0 for p in procs}
    os.killpg(bringup.pid, signal.SIGINT)
    bringup.wait(timeout=60)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    result = json.loads(goal.stdout.strip().splitlines()[-1]) if goal.stdout.strip() else {}
    steps = [e for e in ev if e.event == LocalPlannerDecision.EVENT_STEP]
    # setpoint stamps in arrival order; the i-th step document belongs to the i-th moving setpoint
    moving = [s for s in sp if s[2] != ObjectSetpoint.MODE_HOLD]
    lat_obs, seen = [], set()
    for s, e in zip(moving, steps):
        st = cv.stamp_s(e.obstacles_stamp) if (e.obstacles_stamp.sec or e.obstacles_stamp.nanosec) else None
        if st is not None and st not in seen:
            seen.add(st)
            lat_obs.append(1e3 * (s[1] - st))
    gaps = np.diff([s[0] for s in moving]) if len(moving) > 1 else np.array([])
    stamps = np.array([s[1] for s in moving])
    lat_cmd = []  # each moving setpoint to the first robot_1 joint command sent after it (the solve)
    cmds = np.sort(np.array(jc))
    for st in stamps:
        k = np.searchsorted(cmds, st)
        if k < cmds.size and cmds[k] - st < 0.2:
            lat_cmd.append(1e3 * (cmds[k] - st))
    hz = os.sysconf("SC_CLK_TCK")
    print(f"bench_graph: goal {tuple(args.goal)}: {result.get('error_name')} after {wall:.1f} s wall "
          f"({len(moving)} setpoints, {len(steps)} IDWA steps)")
    print(f"  obstacle message -> setpoint:  p50 {pct(lat_obs, 50):6.1f} ms   p99 {pct(lat_obs, 99):6.1f} ms   "
          f"max {max(lat_obs) if lat_obs else float('nan'):6.1f} ms  ({len(lat_obs)} obstacle messages used)")
    print(f"  setpoint -> joint command:     p50 {pct(lat_cmd, 50):6.1f} ms   p99 {pct(lat_cmd, 99):6.1f} ms")
    if gaps.size:
        print(f"  control loop (setpoints):      {1.0 / np.median(gaps):5.2f} Hz median (target "
              f"{1.0 / 0.1:.0f} Hz), period p99 {1e3 * pct(gaps, 99):.1f} ms, max {1e3 * gaps.max():.1f} ms")
    step_ms = [e.step_ms for e in steps]
    print(f"  local planner step:            p50 {pct(step_ms, 50):.2f} ms   p99 {pct(step_ms, 99):.2f} ms")
    print("  CPU over the motion (% of one core):")
    for p, name in sorted(procs.items(), key=lambda kv: kv[1]):
        print(f"    {name:34s} {100.0 * (ticks1.get(p, 0) - ticks0.get(p, 0)) / hz / wall:5.1f}")
    return 0 if result.get("error_code") == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
