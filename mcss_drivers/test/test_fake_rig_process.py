"""fake_rig as a process: settings from the params file and flags, the UDP pump (in process, real loopback
sockets, driver cores on the other side), and the executable (ready line, SIGTERM statistics, exit 2)."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from mcss_core.config import load_rig, rig_to_dict
from mcss_core.graph import UdpPorts
from mcss_drivers import driver_core as dc
from mcss_drivers.fake import process as frp
from mcss_drivers.fake.mujoco_plant import LOAD_ERROR_RAD
from mcss_drivers.fake import DeviceKind, DeviceRef, initial_joints_for
from mcss_drivers.transport import UdpEndpoint

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / "mcss_control" / "config" / "mcss.yaml"


# ---------------------------------------------------------------------------------------------------
# settings
def test_settings_from_the_params_file_and_flags():
    from mcss_core.graph import load_params, node_params

    own = node_params(load_params(PARAMS), "fake_rig")
    s = frp.parse_args(["--params", str(PARAMS)])
    assert (s.scenario, s.rig, s.udp_base_port, s.seed) == ("scenario1", "", 47800, 1)
    assert (s.physics_rate_hz, s.servo_natural_frequency_radps) == (own["physics_rate_hz"],
                                                                     own["servo_natural_frequency_radps"])
    assert (s.obstacle_clock, s.motion_threshold_m) == ("motion", 0.005)
    s = frp.parse_args(["--params", str(PARAMS), "--scenario", "scenario2", "--udp-base-port", "30000", "--seed", "7",
                        "--obstacle-clock", "boot", "--log", "x.jsonl", "--ros-args", "-r", "__node:=fake_rig",
                        "--params-file", "whatever.yaml"])
    assert (s.scenario, s.udp_base_port, s.seed, s.obstacle_clock, s.log_path) == \
        ("scenario2", 30000, 7, "boot", "x.jsonl")
    assert frp.parse_args([]) == frp.FakeRigSettings()


def test_bad_settings_name_the_parameter(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    udp_base_port: 99\n")
    with pytest.raises(dc.DriverConfigError, match=r"parameter udp_base_port: must be in \[1024"):
        frp.parse_args(["--params", str(f)])
    f.write_text("fake_rig:\n  ros__parameters:\n    seeed: 3\n")
    with pytest.raises(dc.DriverConfigError, match="parameter seeed: unknown fake_rig parameter"):
        frp.parse_args(["--params", str(f)])
    f.write_text("/**/fake_rig:\n  ros__parameters:\n    obstacle_clock: wall\n")
    with pytest.raises(dc.DriverConfigError, match="parameter obstacle_clock: must be one of boot, motion"):
        frp.parse_args(["--params", str(f)])
    with pytest.raises(dc.DriverConfigError, match="--params: .*cannot read"):
        frp.parse_args(["--params", str(tmp_path / "missing.yaml")])
    with pytest.raises(dc.DriverConfigError, match="parameter scenario: cannot load 'nope'"):
        frp.FakeRigProcess(frp.FakeRigSettings(scenario="nope"))


def test_driver_ports_of_every_device():
    ports = UdpPorts(30000)
    assert frp.driver_port(ports, DeviceRef(DeviceKind.MOTION_CARD, 0)) == ports.motion_card_driver(1) == 30101
    assert frp.driver_port(ports, DeviceRef(DeviceKind.TENSION_SENSOR, 2)) == ports.tension_sensor_driver(3)
    assert frp.driver_port(ports, DeviceRef(DeviceKind.OBJECT_TRACKER)) == ports.object_tracker()
    assert frp.driver_port(ports, DeviceRef(DeviceKind.OBSTACLE_TRACKER)) == ports.obstacle_tracker()


# ---------------------------------------------------------------------------------------------------
# the pump, in process
def test_the_pump_serves_driver_cores_over_loopback_udp(udp_base, tmp_path):
    log = tmp_path / "truth.jsonl"
    proc = frp.FakeRigProcess(frp.FakeRigSettings(udp_base_port=udp_base, log_path=str(log)))
    ports = proc.ports
    sc = proc.scenario
    q0 = initial_joints_for(sc.rig, sc.start_m)
    card = UdpEndpoint(("127.0.0.1", ports.motion_card_driver(2)), ("127.0.0.1", ports.motion_card(2)))
    daq = UdpEndpoint(("127.0.0.1", ports.tension_sensor_driver(3)))
    drv = dc.MotionCardDriverCore(2, sc.rig.joint_limits_rad[1], 0.5, key=dc.motion_card_key("", os.environ))
    ten = dc.TensionDriverCore(3)
    stop = threading.Event()
    t = threading.Thread(target=proc.run, args=(stop.is_set,), daemon=True)
    t.start()
    try:
        target = q0[1] + np.array([0.01, 0.0, 0.0])  # a gentle turn: the emulated tensions stay in limits
        first = None
        deadline = time.monotonic() + 10.0
        while first is None and time.monotonic() < deadline:
            for dg in card.recv_many(64, timeout_s=0.05):
                first = drv.receive(dg.data, time.monotonic()) or first
        np.testing.assert_allclose(first.angles_rad, q0[1], atol=LOAD_ERROR_RAD)  # at rest where the rig started
        assert card.send(drv.heartbeat(0.0))
        assert card.send(drv.command(target, [0.2, 0.2, 0.2]).frame)
        assert drv.command(np.array([q0[1][0], q0[1][1], 0.5])).frame is None  # φ3 > 0, outside: never sent
        states, tensions = [], []
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            for dg in card.recv_many(64, timeout_s=0.02):
                s = drv.receive(dg.data, time.monotonic())
                if s is not None:
                    states.append(s)
            for dg in daq.recv_many(64):
                r = ten.receive(dg.data, time.monotonic())
                if r is not None:
                    tensions.append(r)
            if states and abs(states[-1].angles_rad[0] - target[0]) < 1e-4 and len(tensions) > 10:
                break
        assert drv.heartbeats_received == 1  # the card answered the heartbeat to its sender
        assert abs(states[-1].angles_rad[0] - target[0]) < 1e-4, states[-1]
        assert all(r.valid and 5.0 <= r.tension_n <= 100.0 for r in tensions)
        assert not drv.frames.rejected and not ten.frames.rejected
    finally:
        stop.set()
        t.join(timeout=5.0)
        card.close()
        daq.close()
    stats = proc.finish()
    assert [c["out_of_limit_commands"] for c in stats["cards"]] == [0, 0, 0]
    assert [c["commands_accepted"] for c in stats["cards"]] == [0, 1, 0]
    assert stats["replies_sent"] == 1 and stats["datagrams_received"] == 2
    assert stats["steps"] > 50 and stats["step_s"] == 0.01  # the default physics_rate_hz 100
    assert stats["frames_sent"]["motion_card"] > 0 and stats["frames_sent"]["obstacle_tracker"] > 0
    assert stats["tension_left_limits"] is False and 5.0 < stats["tension_min_n"] < stats["tension_max_n"] < 100.0
    recs = [json.loads(line) for line in log.read_text().splitlines()]
    assert recs[0]["kind"] == "header" and recs[0]["dynamic_obstacle_ids"] == ["S1", "C1"]
    assert len(recs[0]["static_obstacles"]) == 12 and recs[0]["tension_limits_n"] == [5.0, 100.0]
    assert recs[-1]["kind"] == "final" and recs[-1]["cards"] == stats["cards"]
    states = [r for r in recs if r["kind"] == "state"]
    dts = np.diff([r["t_s"] for r in states])
    assert np.all(dts > 0.0) and np.all(dts[:-1] < 0.1 + 0.006)  # 10 Hz of emulator time
    assert abs(states[-1]["joints_rad"][1][0] - target[0]) < 1e-4
    t_log = np.array([r["tensions_n"] for r in states])
    assert np.all((t_log >= 5.0) & (t_log <= 100.0))


def test_steps_are_fixed_and_a_backlog_is_dropped(udp_base):
    now = [0.0]
    proc = frp.FakeRigProcess(frp.FakeRigSettings(udp_base_port=udp_base, physics_rate_hz=100.0),
                              clock=lambda: now[0])
    try:
        now[0] = 0.035  # 3.5 periods: 3 steps of 10 ms
        proc.pump()
        assert proc.steps == 3 and proc.rig.time_s == pytest.approx(0.03)
        now[0] = 1.0  # the process was not scheduled for ~1 s: at most MAX_STEP_S (0.1 s) is caught up
        proc.pump()
        assert proc.steps == 13 and proc.max_catch_up_steps == 10
        assert proc.slipped_s == pytest.approx(0.87, abs=1e-9)
        assert proc.rig.time_s == pytest.approx(0.13)
    finally:
        proc.finish()


# ---------------------------------------------------------------------------------------------------
# the executable
def _run(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "mcss_drivers.fake.process", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ), **kw)


def _wait_ready(p, timeout=20.0):
    line = p.stdout.readline()
    assert line.startswith("fake_rig: ready"), (line, p.stderr.read() if p.poll() is not None else "")
    return line


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_the_executable_prints_ready_and_its_statistics_on_a_signal(udp_base, sig):
    p = _run(["--params", str(PARAMS), "--udp-base-port", str(udp_base), "--ros-args", "-r", "__node:=fake_rig"])
    try:
        line = _wait_ready(p)
        assert line.strip() == f"fake_rig: ready scenario=scenario1 robots=3 udp_base_port={udp_base}"
        time.sleep(0.5)
        p.send_signal(sig)
        out, err = p.communicate(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 0, err
    stats = json.loads(out.strip().splitlines()[-1])
    assert stats["event"] == "final" and stats["scenario"] == "scenario1"
    assert [c["robot"] for c in stats["cards"]] == [1, 2, 3]
    assert all(c["out_of_limit_commands"] == 0 for c in stats["cards"])
    assert stats["wall_s"] >= 0.5 and stats["rig_time_s"] > 0.0 and stats["steps"] > 0
    assert stats["tension_left_limits"] is False
    assert stats["tension_min_n"] == pytest.approx(40.0, abs=0.5)  # physical, the rig's level: no sensor noise


@pytest.mark.parametrize("args,words", [
    (["--scenario", "no_such_scenario"], "parameter scenario: cannot load 'no_such_scenario'"),
    (["--udp-base-port", "80"], "parameter udp_base_port: must be in [1024"),
    (["--params", "/no/such/file.yaml"], "--params:"),
])
def test_bad_parameters_end_the_executable_with_one_line_and_exit_2(args, words):
    p = _run(args)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 2
    assert err.count("\n") == 1 and err.startswith("fake_rig: ") and words in err, err
    assert "Traceback" not in err and out == ""


def test_a_start_outside_the_cables_reach_is_refused_before_anything_binds(udp_base, tmp_path):
    """Issue 16 point 7: a payload start the rig cannot hold at rest (here cables too short for the
    scenario's start) ends the fake rig at start-up with one line naming the field; nothing is bound."""
    d = rig_to_dict(load_rig("paper_sim"))
    d["cable"]["length_m"] = 0.5
    rig_file = tmp_path / "short_cables.yaml"
    rig_file.write_text(yaml.safe_dump(d))
    p = _run(["--rig", str(rig_file), "--udp-base-port", str(udp_base)])
    out, err = p.communicate(timeout=60)
    assert p.returncode == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert "start_m: the payload cannot rest there" in err and out == "", err
    with UdpEndpoint(("127.0.0.1", UdpPorts(udp_base).sensor_source())):
        pass  # the port was never taken


def test_a_port_in_use_is_reported(udp_base):
    with UdpEndpoint(("127.0.0.1", UdpPorts(udp_base).sensor_source())):
        p = _run(["--udp-base-port", str(udp_base)])
        out, err = p.communicate(timeout=30)
    assert p.returncode == 2 and "cannot bind" in err and err.count("\n") == 1, err


def test_fault_control_datagrams_are_checked():
    f = frp.fault_switches_from_json(b'{"faults": {"tension_silent": true, "robots": [1]}}')
    assert f.tension_silent and f.robots == (1,) and f.applies_to(1) and not f.applies_to(0)
    assert frp.fault_switches_from_json(b'{"faults": {}}') == frp.FaultSwitches()
    for bad, what in ((b"nope", "not JSON"), (b'{"x": 1}', "expected"), (b'{"faults": {"tension_loud": true}}',
                      "faults.tension_loud: unknown switch"),
                      (b'{"faults": {"motion_drop_fraction": 2}}', "motion_drop_fraction")):
        with pytest.raises(ValueError, match=what):
            frp.fault_switches_from_json(bad)
