"""The lab rig (`lab_rig`, the lab scenario) on the graph, goal after goal: the rig this project is for.

One graph for the module on the fake rig (quasi-static plant, servo lag, the cards' speed and
acceleration limits), with the lab scenario's moving obstacle B1 active (it starts with the first motion,
crosses the first goal's straight line and parks at (0.35, −0.25) after 9.5 s). Four goals, the paper's lab
goal first; each must be reached with no supervisor fault, its level at rest within ±15 % of the rig's
tension_target_n (issue 17), and over the whole run the fake rig's own full-rate account must stay inside
the tension band with its margin (not only inside [T_min, T_max]), with no out-of-limit command at any
card. The short lab arms need joint speeds of 1-6 rad/s at the paper's 0.3 m/s; what makes this pass is
the mission's coordination preview and the time law it slows to the drivers' 0.5 rad/s cap.

The quasi-static plant is chosen here (``--plant quasi-static``) because on the MuJoCo plant these goals
fail on some runs for reasons issue 17 exists to fix: a cable went slack for 1.3 s on the way back to the
start (tension_out_of_range), the level at rest left the band's margin (1.1 N), the payload swung on past
the settle time (measured on this machine). test_system_physics.py runs the lab goals on the physics
plant and states what must hold there.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.errors import ErrorCode

sys.path.insert(0, str(Path(__file__).resolve().parent))  # --import-mode=importlib adds no test folder
from graph_harness import graph_and_client, stop_and_check_the_emulator  # noqa: E402

SC = load_scenario("lab")
RIG = SC.rig
GOALS = [(0.17, -0.2, 0.31), (-0.15, 0.1, 0.3), (0.1, 0.2, 0.35), (-0.2, -0.2, 0.3)]
results = []


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    with graph_and_client(tmp_path_factory.mktemp("lab"),
                          extra_args=["--scenario", "lab", "--rig", "lab_rig", "--plant", "quasi-static"]) as gc:
        yield gc


@pytest.mark.parametrize("goal", GOALS, ids=[f"goal{i + 1}" for i in range(len(GOALS))])
def test_each_goal_is_reached_with_no_fault_and_the_level_held(graph, goal):
    g, client = graph
    res, _ = client.move_object(goal, timeout_s=240)
    results.append(res)
    assert res.error_code == int(ErrorCode.NONE), f"{ErrorCode(res.error_code).name}: {res.error_msg}"
    faults = sorted({f for _t, _s, fs in client.status_log for f in fs})
    assert not faults, f"supervisor faults during the goals so far: {faults}"
    rest = [r for r in g.truth_rows() if r.get("kind") == "state"][-1]
    # the mission's criterion is the tracked object within 0.05 m and slower than 0.02 m/s; the truth may
    # differ by the tracker's noise (1 mm std) and the motion since the last 10 Hz truth row
    assert np.linalg.norm(np.array(rest["object_m"]) - goal) < 0.05 + 0.01
    level = np.mean(rest["tensions_n"])
    assert abs(level - RIG.tension_target_n) <= 0.15 * RIG.tension_target_n, rest["tensions_n"]


def test_the_run_stayed_inside_the_band_with_its_margin(graph):
    g, client = graph
    assert len(results) == len(GOALS), "the goal tests did not all run"
    stats = stop_and_check_the_emulator(g, client)
    lo, hi = RIG.tension_band_n
    print(f"band with margin {lo:.2f}..{hi:.2f} N")
    assert lo <= stats["tension_min_n"] and stats["tension_max_n"] <= hi, (stats["tension_min_n"], stats["tension_max_n"])
