"""`mcss plan` results carry robot-end, joint and tension trajectories at the object's 0.1 s samples,
and they are physically consistent: tensions from equilibrium at the reported ends, exact cable length,
FK of the reported joints = the reported ends (issue: force–position coordination)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from mcss_core.config import load_scenario
from mcss_core.kinematics import forward_kinematics
from mcss_core.statics import tensions
from mcss_core.trajectory import Trajectory


@pytest.fixture(scope="module")
def lab_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "lab.json"
    proc = subprocess.run([sys.executable, "-m", "mcss_control.cli", "plan", "lab", "--algorithm", "sdbo-idwa",
                           "--iterations", "30", "--seed", "2", "--output", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 1), proc.stderr
    return json.loads(out.read_text())


def test_robot_data_share_the_object_samples(lab_result):
    n_t = len(lab_result["object"]["t_s"])
    assert len(lab_result["robots"]) == 3
    for rob in lab_result["robots"]:
        assert np.asarray(rob["end_m"]).shape == (n_t, 3)
        assert np.asarray(rob["joints_rad"]).shape == (n_t, 3)
    assert np.asarray(lab_result["tensions_n"]).shape == (n_t, 3)


def test_reported_configuration_is_physically_consistent(lab_result):
    sc = load_scenario("lab")
    rig = sc.rig
    t = np.asarray(lab_result["object"]["t_s"])
    H = np.asarray(lab_result["object"]["position_m"])
    ends = np.stack([np.asarray(r["end_m"]) for r in lab_result["robots"]], axis=1)
    joints = np.stack([np.asarray(r["joints_rad"]) for r in lab_result["robots"]], axis=1)
    T = np.asarray(lab_result["tensions_n"])
    A = H + rig.attachment_offsets_m[0]
    L = np.linalg.norm(ends - A[:, None, :], axis=2)
    assert np.abs(L - rig.cable.length_m).max() < 1e-3  # rounding of the JSON to 1e-6 m included
    fk = forward_kinematics(joints, rig.bases_m, rig.links_m)
    assert np.abs(fk - ends).max() < 1e-5
    acc = Trajectory(t, H).accelerations_mps2()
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
    H = np.asarray(lab_result["object"]["position_m"])
    end_step = np.linalg.norm(np.diff(ends, axis=0), axis=2).max()
    obj_step = np.linalg.norm(np.diff(H, axis=0), axis=1).max()
    assert end_step <= 20.0 * obj_step + 0.02, (end_step, obj_step)
