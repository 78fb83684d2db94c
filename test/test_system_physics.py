"""The graph on the MuJoCo plant (issue 16), on both rigs: goals through rigid-body physics.

One graph per rig on the fake rig's default plant (MuJoCo: the arms on their servos, tension-only
cables, a free payload), two goals each (the scenario's goal, then back to its start). What must hold on
physics today: every goal is answered (no hang, no crash of a process), the plant keeps real time under
the whole graph (every 10 s window's real-time factor >= 0.99), a cable only ever pulls (no negative
plant force), the truth log carries the payload's orientation and the contacts. What the motion does not
yet achieve on physics is a strict xfail pointing to issue 17 ('Motions the physics can follow'): every
goal reached with no supervisor fault and the payload hanging still (peak to peak < 2 mm) in the 3 s after
each goal's answer.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode

sys.path.insert(0, str(Path(__file__).resolve().parent))  # --import-mode=importlib adds no test folder
from graph_harness import graph_and_client  # noqa: E402

RIGS = {"paper_sim": "scenario1", "lab_rig": "lab"}
AFTER_S = 3.0  # s watched after each goal's answer
STILL_PTP_M = 0.0005  # m: a payload at rest moves by micrometres
RUNS: dict = {}  # rig -> {"results": [...], "after": [rows after each goal], "final": stats}


@pytest.fixture(scope="module", params=sorted(RIGS))
def graph(request, tmp_path_factory):
    rig = request.param
    with graph_and_client(tmp_path_factory.mktemp(f"physics_{rig}"),
                          extra_args=["--scenario", RIGS[rig], "--rig", rig]) as gc:
        yield rig, gc


def _states(g):
    return [r for r in g.truth_rows() if r.get("kind") == "state"]


def test_goals_on_the_physics_plant_are_answered(graph):
    rig, (g, client) = graph
    sc = load_scenario(RIGS[rig])
    header = g.truth_rows()[0]
    assert header["plant"] == "mujoco" and header["physics_step_s"] <= 1e-3 and header["plant_version"]
    run = RUNS.setdefault(rig, {"results": [], "after": []})
    for goal in (sc.goal_m, sc.start_m):
        if client.status is not None and client.status.state_name in ("FAULT", "HOLDING"):
            client.trigger("reset")  # a motion fault of issue 17 must not refuse the next goal
            time.sleep(1.0)
        res, _ = client.move_object(goal, timeout_s=240)
        n = len(_states(g))
        time.sleep(AFTER_S + 0.3)
        run["results"].append((ErrorCode(res.error_code).name, res.error_msg, float(res.executed_length_m)))
        run["after"].append(_states(g)[n:])
    print(f"\n{rig} on the MuJoCo plant: " + "; ".join(f"{c} ({m}; {x:.2f} m)" for c, m, x in run["results"]))
    for rows in run["after"]:
        assert len(rows) >= 10 * AFTER_S - 2  # the truth log kept coming at 10 Hz
        for r in rows:
            q = np.array(r["object_quat_wxyz"])
            assert q.shape == (4,) and abs(np.linalg.norm(q) - 1.0) < 1e-6
            assert isinstance(r["contacts"], list)
    assert all(c != "NONE" or x > 0.5 for c, _m, x in run["results"])  # a success moved the payload


def test_the_plant_kept_real_time_and_the_cables_only_pulled(graph):
    rig, (g, client) = graph
    client.close()
    assert g.stop() == 0, g.output()
    final = [r for r in g.truth_rows() if r.get("event") == "final"]
    assert final, "the fake rig wrote no final statistics"
    stats = final[-1]
    RUNS.setdefault(rig, {}).update(final=stats)
    rt = stats["realtime"]
    print(f"\n{rig}: real-time factor min {rt['rtf_min']:.4f} over {len(rt['rtf_windows'])} windows; step median "
          f"{rt['step_ms']['p50']:.2f} ms, p99 {rt['step_ms']['p99']:.2f} ms; plant tensions "
          f"{stats['tension_min_n']:.2f}..{stats['tension_max_n']:.2f} N; slipped {stats['slipped_s']:.2f} s")
    assert rt["rtf_windows"] and rt["rtf_min"] >= 0.99
    assert stats["tension_min_n"] >= 0.0  # a cable only pulls
    for card in stats["cards"]:
        assert card["out_of_limit_commands"] == 0, card


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="issue 17 (Motions the physics can follow): on the MuJoCo plant goals end with the "
                          "payload swinging (several mm peak to peak 3 s after the answer, measured) and some "
                          "fail with a slack cable or a settle timeout; nothing shapes the motion or damps the swing")
def test_every_goal_reached_without_fault_and_the_payload_hangs_still(graph):
    rig, _ = graph
    run = RUNS.get(rig)
    if not run or not run.get("after"):
        pytest.fail("test_goals_on_the_physics_plant_are_answered did not run")
    swings = [float(np.max(np.ptp(np.array([r["object_m"] for r in rows]), axis=0))) for rows in run["after"]]
    print(f"\n{rig}: payload peak to peak in the {AFTER_S:.0f} s after each goal: "
          f"{[round(s * 1e3, 1) for s in swings]} mm")
    assert all(c == "NONE" for c, _m, _x in run["results"]), run["results"]
    assert max(swings) < STILL_PTP_M, swings
