"""The graph under CPU load: it never faults from its own lateness (issue 15), on both rigs.

Two extra processes spin at normal priority for the whole module, competing with the graph for the
machine's two cores (a lab PC also runs RViz, a browser, a recorder). On each rig the graph on the fake
rig runs goals back and forth between the scenario's start and goal until it has spent at least
MIN_MOTION_S in motion (EXECUTING in system_status). A fault of another kind (the motion problems of a
later issue: tension limits, clearance, coordination) is recorded, the supervisor is reset and the test
goes on; when the reset is refused because the fault's cause persists (a held cable against a moving
obstacle that stopped there), or three goals in a row failed, it goes on with a fresh graph (at most six),
counting the motion of every graph. A stale stream or a late supervisor fails it at once: those would be the graph faulting from
its own load. Then, under the same load and at rest, one tension sensor goes silent and the fault must
be named within the bound of test_system_faults.py (1.5 s). The largest inter-arrival gap of every
stream the supervisor saw (its /diagnostics) is printed: the jitter behind mcss_core.freshness.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode

sys.path.insert(0, str(Path(__file__).resolve().parent))  # --import-mode=importlib adds no test folder
from graph_harness import graph_and_client  # noqa: E402

MIN_MOTION_S = 60.0
RIGS = {"paper_sim": "scenario1", "lab_rig": "lab"}
OWN_LOAD = ("stale", "supervisor_late")


@pytest.fixture(scope="module")
def busy():
    """Two CPU-bound processes at normal priority, stopped at the end of the module."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield procs
    for p in procs:
        p.kill()
        p.wait()


def _motion_s(status_log) -> float:
    """Seconds spent EXECUTING in a status log of (arrival, state, faults)."""
    total, since = 0.0, None
    for t, state, _faults in status_log:
        if state == "EXECUTING" and since is None:
            since = t
        elif state != "EXECUTING" and since is not None:
            total, since = total + t - since, None
    if since is not None:
        total += time.monotonic() - since
    return total


def _own_load_faults(status_log):
    return sorted({f for _t, _s, faults in status_log for f in faults if any(k in f for k in OWN_LOAD)})


def _reset(client, tries: int = 4) -> str:
    """Reset the supervisor if it holds; "" when done (or nothing to do), else its last refusal. A fault
    whose cause persists (a held cable a moving obstacle stopped against, a tension out of its limits at
    the held configuration: the motion's faults of later issues) is refused every time."""
    why = ""
    for _ in range(tries):
        time.sleep(1.0)
        if client.status is None or client.status.state_name not in ("FAULT", "HOLDING"):
            return ""
        ok = client.trigger("reset")
        if ok.success:
            return ""
        why = ok.message
    return why


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_under_load_the_graph_never_faults_from_its_own_lateness(busy, rig, tmp_path):
    sc = load_scenario(RIGS[rig])
    args = ["--scenario", sc.name, "--rig", rig]
    targets = [tuple(sc.goal_m), tuple(sc.start_m)]
    other_faults, n_goals, reached, motion_s, bringups = [], 0, 0, 0.0, 0
    deadline = time.monotonic() + 900.0
    injected = False
    while not injected:
        bringups += 1
        assert bringups <= 6, f"six graphs stuck in faults of the motion: {other_faults}"
        workdir = tmp_path / f"graph{bringups}"
        workdir.mkdir()
        with graph_and_client(workdir, extra_args=args) as (g, client):
            stuck, failed_in_a_row = "", 0
            while not stuck and motion_s + _motion_s(client.status_log) < MIN_MOTION_S:
                assert time.monotonic() < deadline, f"only {motion_s + _motion_s(client.status_log):.0f} s of motion"
                # the mission's own time limit scales with the path's duration: a path the coordination
                # preview slows (CI: an 8.87 m path at s = 0.115, ~260 s) must be waited for, not cut off
                res, _ = client.move_object(targets[n_goals % 2], timeout_s=600)
                n_goals += 1
                own = _own_load_faults(client.status_log)
                assert not own, f"goal {n_goals}: the graph faulted from its own load: {own}; {res.error_msg}"
                if res.error_code == int(ErrorCode.NONE):
                    reached += 1
                    failed_in_a_row = 0
                    continue
                failed_in_a_row += 1
                other_faults.append(f"goal {n_goals}: {ErrorCode(res.error_code).name}: {res.error_msg}")
                stuck = _reset(client)  # the object is where the fault left it: go on from there
                if not stuck and failed_in_a_row >= 3:  # the rig is caught in a state the motion cannot
                    stuck = "three goals in a row failed"  # leave (tensions at a limit): a fresh graph
                if stuck:
                    other_faults.append(f"{stuck}: a new graph")
            motion_s += _motion_s(client.status_log)
            gaps = client.diag_values.get("mcss/supervisor", {})
            print(f"\n{rig} graph {bringups}: {n_goals} goals so far, {reached} reached, {motion_s:.0f} s in motion "
                  f"under load; supervisor {gaps.get('late_evaluations')} late evaluations, worst gap "
                  f"{gaps.get('worst_evaluation_gap_s')} s; largest stream gaps: "
                  + ", ".join(f"{k.split('/', 1)[1]} {v}" for k, v in gaps.items() if k.startswith("max_gap_s/")))
            if stuck or motion_s < MIN_MOTION_S or _reset(client):
                continue  # (a graph stuck after the last goal: the injection on a fresh one)
            # a silent tension sensor under the same load, at rest: named within the fault tests' bound.
            # A fresh graph (the motion already done on an earlier one) is first let out of STARTING: the
            # supervisor reports no fault during its start-up grace (a CI run injected there and waited).
            armed = time.monotonic() + 60.0
            while (client.status is None or client.status.state_name == "STARTING") and time.monotonic() < armed:
                time.sleep(0.2)
            assert client.status is not None and client.status.state_name != "STARTING", client.status_log[-3:]
            n_log = len(client.status_log)
            assert g.set_faults(tension_silent=True, robots=[1])["ok"]
            t_inject = time.monotonic()
            seen = None
            while seen is None and time.monotonic() < t_inject + 4.0:
                seen = next((t for t, state, faults in client.status_log[n_log:]
                             if state == "FAULT" and "tension_stale:robot_2" in faults), None)
                time.sleep(0.05)
            assert seen is not None, client.status_log[-3:]
            print(f"{rig}: tension_silent robot_2 under load: FAULT seen {(seen - t_inject) * 1e3:.0f} ms after "
                  f"the injection; other faults (reset): {other_faults or 'none'}")
            assert seen - t_inject < 1.5
            assert _own_load_faults(client.status_log[n_log:]) == ["tension_stale:robot_2"]
            # `mcss reset` from the command line: refused while the sensor is silent, done once it is back
            reset = [sys.executable, "-m", "mcss_control.cli", "reset"]
            r = subprocess.run(reset, capture_output=True, text=True, timeout=60)
            assert r.returncode == 1 and "tension_stale:robot_2" in r.stdout, r.stdout + r.stderr
            assert g.set_faults()["ok"]
            time.sleep(1.5)
            r = subprocess.run(reset, capture_output=True, text=True, timeout=60)
            assert r.returncode == 0 and r.stdout.startswith("reset: ok"), r.stdout + r.stderr
            injected = True
