"""`mcss bench graph-cpu`: the graph's CPU budget on the fake rig, measured (issue 15).

Brings the graph up with ``mcss bringup`` (its own ROS domain if none is set, localhost discovery, a
free UDP port plan), waits ``--settle`` seconds after every process reported ready, then samples every
process's CPU time from /proc once a second: ``--idle`` seconds with nothing to do, then a fixed list of
goals sent one after the other with ``mcss goal`` (the rig's start and goal of the scenario, twice, unless
``--goal`` is given; after a goal that failed, ``mcss reset``, so a fault of the motion does not refuse the
rest). Prints per process the CPU in % of one core (idle mean; goals mean and worst 1-s
window), the totals of the nodes a lab runs (everything but the fake rig; ``bringup`` itself counted) and
of the fake rig, the whole graph's mean and worst 1-s window during the goals, the fake rig's slip behind
real time (its final statistics), the plant's real-time factor over every 10 s window of wall time
(smallest window >= 0.99, issue 16) with the distribution of one emulator step's wall time (the devices
and 10 ms of physics), and the budget of issues 15 and 16 with PASS/FAIL per line. The ``mcss goal``
clients are the user's, not the graph's, and are not counted.

Exit 0 whatever the figures (a benchmark reports; it does not judge), 2 when the graph did not start.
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

# issue 15's budget, % of one core
BUDGET = {"lab_idle": 20.0, "fake_idle": 15.0, "graph_goals_mean": 100.0, "graph_goals_window": 150.0}
MIN_RTF = 0.99  # issue 16: the smallest 10 s window's real-time factor of the plant
RIG_SCENARIO = {"paper_sim": "scenario1", "lab_rig": "lab"}
CLK_TCK = os.sysconf("SC_CLK_TCK")


def add_run_arguments(q: argparse.ArgumentParser, goal_help: str) -> None:
    """The options of a benchmark on a running graph (``GraphRun``): rig, scenario, goals, goal timeout,
    bringup parameters, JSON output, log folder."""
    q.add_argument("--rig", default="paper_sim", choices=sorted(RIG_SCENARIO),
                   help="paper_sim (scenario1) or lab_rig (the lab scenario)")
    q.add_argument("--scenario", default=None, help="scenario (default: the rig's: scenario1 / lab)")
    q.add_argument("--goal", type=float, nargs=3, action="append", default=None, metavar=("X", "Y", "Z"),
                   help=f"a goal (repeatable; default: {goal_help})")
    q.add_argument("--goal-timeout", type=float, default=240.0, help="seconds per goal before giving up")
    q.add_argument("--param", "-p", action="append", default=[], metavar="NAME:=VALUE",
                   help="passed to mcss bringup (repeatable)")
    q.add_argument("--json", type=Path, default=None, help="also write the figures as JSON to this file")
    q.add_argument("--keep", type=Path, default=None, help="keep the logs in this folder (default: a temp folder)")


def register(b: argparse._SubParsersAction) -> None:
    q = b.add_parser("graph-cpu", help="the graph's CPU per process on the fake rig, idle and over goals",
                     description=__doc__.split("\n\n")[0])
    add_run_arguments(q, "the scenario's goal, start, goal, start")
    q.add_argument("--settle", type=float, default=15.0, help="seconds after ready before measuring (default 15)")
    q.add_argument("--idle", type=float, default=30.0, help="seconds of idle measurement (default 30)")
    q.add_argument("--no-goals", action="store_true", help="measure idle only")
    q.add_argument("--bringup-arg", action="append", default=[], help="extra argument for mcss bringup (repeatable)")


# --------------------------------------------------------------------------------------------------
# /proc
def cpu_ticks(pid: int) -> Optional[int]:
    """utime + stime of ``pid`` and its waited-for children (clock ticks), None if it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except (OSError, IndexError, ValueError):
        return None


def children(pid: int) -> Dict[int, str]:
    """Direct children of ``pid``: pid -> a readable name (module and robot namespace)."""
    out = {}
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
            if int(stat.rsplit(")", 1)[1].split()[1]) != pid:
                continue
            cmd = [c.decode() for c in (p / "cmdline").read_bytes().split(b"\0") if c]
        except (OSError, IndexError, ValueError):
            continue
        mod = next((c for c in cmd if c.startswith("mcss_")), cmd[0] if cmd else "?")
        name = mod.split(".")[-1]
        if name == "process" and "fake" in mod:
            name = "fake_rig"
        if name == "container":
            name = "drivers"
        if name == "cli" and "record" in cmd:
            name = "record"
        ns = next((c.split(":=", 1)[1] for c in cmd if c.startswith("__ns:=")), "")
        robot = ns.rsplit("/", 1)[-1] if "robot_" in ns else ""
        out[int(p.name)] = f"{robot}/{name}" if robot else name
    return out


@dataclass
class Sampler:
    """Samples the CPU of a set of processes once a second in a thread; ``windows`` holds, per sample,
    (monotonic end time, phase, {name: % of one core over the window})."""

    pids: Dict[int, str]
    period_s: float = 1.0
    phase: str = "settle"
    windows: List[Tuple[float, str, Dict[str, float]]] = field(default_factory=list)

    def __post_init__(self):
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="cpu-sampler")

    def start(self) -> "Sampler":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        last_t = time.monotonic()
        last = {pid: cpu_ticks(pid) for pid in self.pids}
        while not self._stop.wait(self.period_s - ((time.monotonic() - last_t) % self.period_s)):
            now = time.monotonic()
            ticks = {pid: cpu_ticks(pid) for pid in self.pids}
            dt = now - last_t
            row = {}
            for pid, name in self.pids.items():
                if ticks[pid] is not None and last[pid] is not None:
                    row[name] = 100.0 * (ticks[pid] - last[pid]) / CLK_TCK / dt
            self.windows.append((now, self.phase, row))
            last, last_t = ticks, now


# --------------------------------------------------------------------------------------------------
def summarise(windows: Sequence[Tuple[float, str, Dict[str, float]]]) -> Dict[str, object]:
    """Per process and total figures of the idle and goals phases (pure; tested without ROS)."""
    names = sorted({n for _, _, row in windows for n in row})
    out: Dict[str, object] = {"processes": {}}
    totals = {}
    for phase in ("idle", "goals"):
        rows = [row for _, ph, row in windows if ph == phase]
        per = {n: [r.get(n, 0.0) for r in rows] for n in names}
        lab = [sum(v for n, v in r.items() if n != "fake_rig") for r in rows]
        fake = [r.get("fake_rig", 0.0) for r in rows]
        graph = [sum(r.values()) for r in rows]
        mean = (lambda xs: sum(xs) / len(xs) if xs else float("nan"))
        totals[phase] = {"windows": len(rows), "lab_mean": mean(lab), "fake_mean": mean(fake),
                         "graph_mean": mean(graph), "graph_max_window": max(graph) if graph else float("nan"),
                         "lab_max_window": max(lab) if lab else float("nan")}
        for n in names:
            out["processes"].setdefault(n, {})[phase] = {"mean": mean(per[n]),
                                                         "max_window": max(per[n]) if per[n] else float("nan")}
    out["totals"] = totals
    return out


def budget_lines(s: Dict[str, object]) -> List[Tuple[str, float, float, bool]]:
    t = s["totals"]
    checks = [("lab nodes idle (mean)", t["idle"]["lab_mean"], BUDGET["lab_idle"]),
              ("fake rig idle (mean)", t["idle"]["fake_mean"], BUDGET["fake_idle"]),
              ("whole graph during goals (mean)", t["goals"]["graph_mean"], BUDGET["graph_goals_mean"]),
              ("whole graph during goals (worst 1-s window)", t["goals"]["graph_max_window"],
               BUDGET["graph_goals_window"])]
    return [(label, value, limit, value <= limit) for label, value, limit in checks]


class GraphRun:
    """The graph brought up with ``mcss bringup`` for a benchmark: its own ROS domain if none is set,
    localhost discovery, a free UDP port plan, a truth log; goals sent with ``mcss goal`` (and ``mcss
    reset`` after a failed one, so the motion's fault does not refuse the rest); stopped with SIGINT.
    Shared by ``graph-cpu`` and ``goals``."""

    def __init__(self, tag: str, scenario: str, rig: str, params: Sequence[str] = (), extra: Sequence[str] = (),
                 keep: Optional[Path] = None):
        from mcss_core.graph import free_udp_base

        self.tag, self.scenario, self.rig = tag, scenario, rig
        self.env = dict(os.environ)
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.env.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(100, 200)))
        self.work = keep or Path(tempfile.mkdtemp(prefix=f"mcss-{tag}-"))
        self.work.mkdir(parents=True, exist_ok=True)
        self.truth = self.work / "truth.jsonl"
        self.cmd = [sys.executable, "-m", "mcss_control.cli", "bringup", "--scenario", scenario, "--rig", rig,
                    "--udp-base-port", str(free_udp_base()), "--log-dir", str(self.work / "logs"),
                    "--truth-log", str(self.truth)]
        for p in params:
            self.cmd += ["--param", p]
        self.cmd += list(extra)
        self.out_path = self.work / "bringup.out"
        self.proc: Optional[subprocess.Popen] = None
        self.ready_s = float("nan")

    def start(self, timeout_s: float = 180.0) -> bool:
        """Start and wait for every process to be ready; False (and the output printed) if it did not."""
        with open(self.out_path, "w") as out:
            self.proc = subprocess.Popen(self.cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                         start_new_session=True)
        print(f"{self.tag}: rig {self.rig}, scenario {self.scenario}, ROS_DOMAIN_ID {self.env['ROS_DOMAIN_ID']}, "
              f"logs {self.work}", flush=True)
        t0 = time.monotonic()
        while "processes ready" not in self.out_path.read_text(errors="replace"):
            if self.proc.poll() is not None or time.monotonic() - t0 > timeout_s:
                print(f"{self.tag}: the graph did not start:\n{self.out_path.read_text(errors='replace')}",
                      file=sys.stderr)
                return False
            time.sleep(0.2)
        self.ready_s = time.monotonic() - t0
        return True

    def goal(self, g, timeout_s: float) -> dict:
        """Send one goal and wait for its result (a dict of the JSON result, exit, wall_s, reset)."""
        t = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "mcss_control.cli", "goal", *map(str, g), "--json",
                            "--timeout", str(timeout_s)], env=self.env, capture_output=True, text=True,
                           timeout=timeout_s + 30.0)
        line = next((l for l in reversed(r.stdout.splitlines()) if l.startswith("{")), "")
        doc = json.loads(line) if line else {"error": (r.stderr or r.stdout).strip().splitlines()[-1:]}
        doc.update(goal=list(g), exit=r.returncode, wall_s=time.monotonic() - t)
        if r.returncode != 0:  # another fault latched (the motion's, not the load's): reset and go on
            rr = subprocess.run([sys.executable, "-m", "mcss_control.cli", "reset"], env=self.env,
                                capture_output=True, text=True, timeout=60.0)
            doc["reset"] = (rr.stdout or rr.stderr).strip()
        print(f"{self.tag}: goal {tuple(g)}: exit {r.returncode}, {doc.get('error_name', '')} "
              f"{doc.get('error_msg', '')} ({doc['wall_s']:.1f} s)", flush=True)
        return doc

    def truth_rows(self) -> List[dict]:
        if not self.truth.exists():
            return []
        rows = []
        for line in self.truth.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except ValueError:
                pass  # a line being written
        return rows

    def stop(self) -> dict:
        """Stop the graph; the fake rig's final statistics (empty if none)."""
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        final = [r for r in self.truth_rows() if r.get("event") == "final"]
        return final[-1] if final else {}


def run(args: argparse.Namespace) -> int:
    from mcss_core.config import load_scenario

    scenario = args.scenario or RIG_SCENARIO[args.rig]
    sc = load_scenario(scenario)
    goals = [tuple(g) for g in args.goal] if args.goal else [tuple(sc.goal_m), tuple(sc.start_m)] * 2
    if args.no_goals:
        goals = []
    run_ = GraphRun("graph-cpu", scenario, args.rig, args.param, args.bringup_arg, args.keep)
    sampler = None
    results = []
    try:
        if not run_.start():
            return 2
        pids = children(run_.proc.pid)
        pids[run_.proc.pid] = "bringup"
        sampler = Sampler(pids).start()
        print(f"graph-cpu: {len(pids) - 1} processes ready after {run_.ready_s:.1f} s; settling {args.settle:.0f} s, "
              f"then {args.idle:.0f} s idle, then {len(goals)} goals", flush=True)
        time.sleep(args.settle)
        sampler.phase = "idle"
        time.sleep(args.idle)
        sampler.phase = "goals"
        for g in goals:
            results.append(run_.goal(g, args.goal_timeout))
        sampler.phase = "done"
    finally:
        if sampler is not None:
            sampler.stop()
        final = run_.stop()
    s = summarise(sampler.windows)
    s.update(rig=args.rig, scenario=scenario, goals=results, ready_s=run_.ready_s,
             fake_rig={k: final.get(k) for k in ("wall_s", "rig_time_s", "slipped_s", "max_catch_up_steps", "plant",
                                                  "realtime")})
    _print(s)
    if args.json:
        args.json.write_text(json.dumps(s, indent=1, default=str))
    return 0


def _print(s: Dict[str, object]) -> None:
    procs = s["processes"]
    print(f"\nCPU in % of one core (rig {s['rig']}, scenario {s['scenario']}; "
          f"idle {s['totals']['idle']['windows']} s, goals {s['totals']['goals']['windows']} s)")
    print(f"{'process':34s} {'idle':>7s} {'goals':>7s} {'goals max 1 s':>14s}")
    for n in sorted(procs, key=lambda n: -procs[n].get("goals", {}).get("mean", 0.0)):
        i, g = procs[n].get("idle", {}), procs[n].get("goals", {})
        print(f"{n:34s} {i.get('mean', float('nan')):7.1f} {g.get('mean', float('nan')):7.1f} "
              f"{g.get('max_window', float('nan')):14.1f}")
    t = s["totals"]
    print(f"{'lab nodes (all but the fake rig)':34s} {t['idle']['lab_mean']:7.1f} {t['goals']['lab_mean']:7.1f} "
          f"{t['goals']['lab_max_window']:14.1f}")
    print(f"{'fake rig':34s} {t['idle']['fake_mean']:7.1f} {t['goals']['fake_mean']:7.1f}")
    print(f"{'whole graph':34s} {t['idle']['graph_mean']:7.1f} {t['goals']['graph_mean']:7.1f} "
          f"{t['goals']['graph_max_window']:14.1f}")
    fr = s["fake_rig"]
    if fr.get("wall_s"):
        print(f"fake rig slip: {fr['slipped_s']:.2f} s behind real time over {fr['wall_s']:.0f} s "
              f"(largest catch-up {fr['max_catch_up_steps']} steps)")
    rt = fr.get("realtime") or {}
    if rt.get("rtf_windows"):
        w = rt["rtf_windows"]
        st = rt["step_ms"]
        print(f"plant {fr.get('plant')}: real-time factor over {len(w)} windows of {rt['window_s']:.0f} s: min "
              f"{min(w):.4f}, mean {sum(w) / len(w):.4f}; one step (devices + 10 ms of physics): median "
              f"{st['p50']:.2f} ms, p90 {st['p90']:.2f}, p99 {st['p99']:.2f}, max {st['max']:.1f} ms "
              f"({st['n']} steps)")
    ok = sum(1 for g in s["goals"] if g.get("exit") == 0)
    print(f"goals reached: {ok} of {len(s['goals'])}: " +
          ", ".join(f"{g.get('error_name', g.get('error', '?'))}" for g in s["goals"]))
    print("budget (issue 15):")
    for label, value, limit, passed in budget_lines(s):
        print(f"  {'PASS' if passed else 'FAIL'}  {label}: {value:.1f} % (limit {limit:.0f} %)")
    rtf = (fr.get("realtime") or {}).get("rtf_min")
    if rtf is not None:
        print(f"  {'PASS' if rtf >= MIN_RTF else 'FAIL'}  plant real-time factor, smallest 10 s window (issue 16): "
              f"{rtf:.4f} (at least {MIN_RTF})")
