"""`mcss plan` results carry robot-end, joint and tension trajectories at the samples of the motion the
payload is planned to do (the motion law's shaped motion, 0.1 s; `--quasi-static`: the planner's own
trajectory), and they are physically consistent: tensions from equilibrium at the reported ends with the
motion's acceleration and attachment point, exact cable length, FK of the reported joints = the reported
ends (issues: force–position coordination, 17)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.kinematics import forward_kinematics
from mcss_core.statics import tensions
from mcss_core.trajectory import Trajectory


def plan_lab(tmp_path_factory, *extra):
    out = tmp_path_factory.mktemp("plan") / "lab.json"
    proc = subprocess.run([sys.executable, "-m", "mcss_control.cli", "plan", "lab", "--algorithm", "sdbo-idwa",
                           "--iterations", "30", "--seed", "2", "--output", str(out), *extra],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 1), proc.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def lab_result(tmp_path_factory):
    return plan_lab(tmp_path_factory)


@pytest.fixture(scope="module")
def lab_quasi_static(tmp_path_factory):
    return plan_lab(tmp_path_factory, "--quasi-static")


def samples_of(result):
    """The robots part's samples: the shaped motion's, or the planner's trajectory in a quasi-static plan."""
    return result["motion"] if "motion" in result else result["object"]


@pytest.mark.parametrize("which", ["lab_result", "lab_quasi_static"])
def test_robot_data_share_the_motions_samples(which, request):
    result = request.getfixturevalue(which)
    assert ("motion" in result) == (which == "lab_result")
    n_t = len(samples_of(result)["t_s"])
    assert len(result["robots"]) == 3
    for rob in result["robots"]:
        assert np.asarray(rob["end_m"]).shape == (n_t, 3)
        assert np.asarray(rob["joints_rad"]).shape == (n_t, 3)
    assert np.asarray(result["tensions_n"]).shape == (n_t, 3)


def test_the_shaped_motion_runs_the_planners_path_from_rest_to_rest(lab_result):
    """The motion law's motion starts at the planner's start and ends at its last point, at rest there
    (its first and last speeds and accelerations ~0), stays within its reported deviation of the
    planner's path, and is smooth: no acceleration beyond the planner's own bound."""
    m = lab_result["motion"]
    H = np.asarray(m["position_m"])
    obj = np.asarray(lab_result["object"]["position_m"])
    v, a = np.asarray(m["velocity_mps"]), np.asarray(m["acceleration_mps2"])
    assert np.linalg.norm(H[0] - obj[0]) < 1e-6 and np.linalg.norm(H[-1] - obj[-1]) < 1e-6
    for arr in (v, a):
        assert np.linalg.norm(arr[0]) < 1e-9 and np.linalg.norm(arr[-1]) < 1e-9
    assert np.allclose(np.diff(m["t_s"]), 0.1)
    law = m["law"]
    assert law["shaper"] == "zv" and law["lead"] and law["centred"]
    assert 0.0 <= law["deviation_max_m"] < 0.05
    assert law["acceleration_max_mps2"] <= lab_result["parameters"]["a_max_mps2"] + 1e-9


@pytest.mark.parametrize("which", ["lab_result", "lab_quasi_static"])
def test_reported_configuration_is_physically_consistent(which, request):
    lab_result = request.getfixturevalue(which)
    sc = load_scenario("lab")
    rig = sc.rig
    part = samples_of(lab_result)
    t = np.asarray(part["t_s"])
    H = np.asarray(part["position_m"])
    ends = np.stack([np.asarray(r["end_m"]) for r in lab_result["robots"]], axis=1)
    joints = np.stack([np.asarray(r["joints_rad"]) for r in lab_result["robots"]], axis=1)
    T = np.asarray(lab_result["tensions_n"])
    if "motion" in lab_result:  # the attachment ahead of the centre, the motion's own acceleration
        A = np.asarray(part["attachment_m"])
        acc = np.asarray(part["acceleration_mps2"])
        d = np.linalg.norm(A - H, axis=1)
        assert np.allclose(d, np.linalg.norm(rig.attachment_offsets_m[0]), atol=2e-6)
    else:
        A = H + rig.attachment_offsets_m[0]
        acc = Trajectory(t, H).accelerations_mps2()
    L = np.linalg.norm(ends - A[:, None, :], axis=2)
    assert np.abs(L - rig.cable.length_m).max() < 1e-3  # rounding of the JSON to 1e-6 m included
    fk = forward_kinematics(joints, rig.bases_m, rig.links_m)
    assert np.abs(fk - ends).max() < 1e-5
    again = tensions(ends, A[:, None, :], rig.object.mass_kg, rig.tension_limits_n, accel_mps2=acc,
                     gravity_mps2=rig.gravity_mps2)
    assert np.abs(again.tensions_n - T).max() < 1e-3
    co = lab_result["coordination"]
    if co["feasible"]:
        tmin, tmax = rig.tension_limits_n
        assert T.min() >= tmin - 1e-6 and T.max() <= tmax + 1e-6
    assert lab_result["success"] == (co["feasible"] and not co["collision_events"]
                                     and lab_result["evaluation"]["reached_goal"]
                                     and not lab_result["evaluation"]["collision_events"])


def test_robot_ends_move_continuously(lab_result):
    """No robot end jumps between consecutive 0.1 s samples (a first sample on another member of the
    equal-tension family once gave a 1.4 m jump on the paper rig)."""
    ends = np.stack([np.asarray(r["end_m"]) for r in lab_result["robots"]], axis=1)
    H = np.asarray(samples_of(lab_result)["position_m"])
    end_step = np.linalg.norm(np.diff(ends, axis=0), axis=2).max()
    obj_step = np.linalg.norm(np.diff(H, axis=0), axis=1).max()
    assert end_step <= 20.0 * obj_step + 0.02, (end_step, obj_step)
