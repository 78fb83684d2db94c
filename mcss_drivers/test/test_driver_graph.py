"""The hardware side of the graph across real processes: fake_rig + 3 motion-card drivers + 3 tension
drivers + object and obstacle trackers, each its own OS process, on loopback UDP and loopback DDS.

The test process is one more rclpy node (own context). Tests run in file order on one graph; the last
one stops the fake rig and reads its final statistics (ground truth: a command outside the joint
limits never reached a card). Everything is terminated in the fixture's finally block.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from mcss_drivers.fake.mujoco_plant import LOAD_ERROR_RAD
import pytest

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from mcss_core.config import load_scenario
from mcss_core.geometry import Cuboid, Cylinder, Sphere
from mcss_ros.conversions import msg_to_shape, qos
from mcss_drivers.fake import initial_joints_for
from mcss_msgs.msg import CableTensions, ObjectState, ObstacleArray

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / "mcss_control" / "config" / "mcss.yaml"
N = 3
START_TIMEOUT_S = 25.0
DQ = 0.01  # rad, the in-limit move of robot 1's joint 1


class Graph:
    def __init__(self, tmp: Path, base: int):
        self.tmp = tmp
        self.base = base
        self.procs = {}
        self.files = {}
        self.env = dict(os.environ)
        profile = REPO / "config" / "fastdds_profile.xml"
        if profile.is_file():
            self.env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(profile))
        self.log_path = tmp / "rig_log.jsonl"
        self.fake_stats = None

    def start(self, name, argv):
        out = open(self.tmp / f"{name}.out", "w")
        err = open(self.tmp / f"{name}.err", "w")
        self.files[name] = (out, err)
        self.procs[name] = subprocess.Popen([sys.executable, *argv], stdout=out, stderr=err, env=self.env,
                                            cwd=str(self.tmp))

    def text(self, name, stream="err"):
        return (self.tmp / f"{name}.{stream}").read_text()

    def start_all(self):
        self.start("fake_rig", ["-m", "mcss_drivers.fake.process", "--params", str(PARAMS),
                                "--udp-base-port", str(self.base), "--log", str(self.log_path),
                                "--ros-args", "-r", "__node:=fake_rig"])
        common = ["--params-file", str(PARAMS), "-p", f"udp_base_port:={self.base}"]
        for k in range(1, N + 1):
            for exe in ("motion_card_driver", "tension_sensor_driver"):
                self.start(f"{exe}_{k}", ["-m", f"mcss_drivers.nodes.{exe}", "--ros-args", "-r",
                                          f"__ns:=/mcss/robot_{k}", *common, "-p", f"robot_index:={k}"])
        for exe in ("object_tracker", "obstacle_tracker"):
            self.start(exe, ["-m", f"mcss_drivers.nodes.{exe}", "--ros-args", "-r", "__ns:=/mcss", *common])
        deadline = time.monotonic() + START_TIMEOUT_S
        while "fake_rig: ready" not in self.text("fake_rig", "out"):
            assert self.procs["fake_rig"].poll() is None, self.text("fake_rig")
            assert time.monotonic() < deadline, "fake_rig did not get ready"
            time.sleep(0.05)

    def stop(self, name, timeout=10.0, signal_sent=False):
        p = self.procs[name]
        if p.poll() is None:
            if not signal_sent:  # one SIGTERM: a second one means "exit now" to the nodes
                p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        for f in self.files[name]:
            f.close()
        return p.returncode

    def stop_all(self):
        sent = set()
        for name in list(self.procs):
            if self.procs[name].poll() is None:
                self.procs[name].send_signal(signal.SIGTERM)
                sent.add(name)
        for name in list(self.procs):
            self.stop(name, signal_sent=name in sent)


class Probe:
    """The test's own rclpy node: the latest message of every topic, and a joint_command publisher."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node("driver_graph_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.joint_states = {k: [] for k in range(1, N + 1)}
        self.cable = {k: [] for k in range(1, N + 1)}
        self.tensions, self.object, self.obstacles, self.statics = [], [], [], []
        sub = self.node.create_subscription
        for k in range(1, N + 1):
            sub(JointState, f"/mcss/robot_{k}/joint_states", lambda m, k=k: self.joint_states[k].append(m),
                qos(f"robot_{k}/joint_states"))
            sub(CableTensions, f"/mcss/robot_{k}/cable_tension", lambda m, k=k: self.cable[k].append(m),
                qos(f"robot_{k}/cable_tension"))
        sub(CableTensions, "/mcss/tensions", self.tensions.append, qos("tensions"))
        sub(ObjectState, "/mcss/object_state", self.object.append, qos("object_state"))
        sub(ObstacleArray, "/mcss/obstacles", self.obstacles.append, qos("obstacles"))
        sub(ObstacleArray, "/mcss/static_obstacles", self.statics.append, qos("static_obstacles"))
        self.cmd = self.node.create_publisher(JointState, "/mcss/robot_1/joint_command",
                                              qos("robot_1/joint_command"))

    def spin_until(self, cond, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if cond():
                return True
        return bool(cond())

    def spin_for(self, seconds):
        self.spin_until(lambda: False, seconds)

    def command(self, position, velocity=()):
        msg = JointState()
        msg.position = [float(x) for x in position]
        msg.velocity = [float(v) for v in velocity]
        self.cmd.publish(msg)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("scenario1")


@pytest.fixture(scope="module")
def q0(scenario):
    return initial_joints_for(scenario.rig, scenario.start_m)


@pytest.fixture(scope="module")
def graph(tmp_path_factory, module_udp_base):
    g = Graph(tmp_path_factory.mktemp("driver_graph"), module_udp_base)
    probe = None
    try:
        g.start_all()
        probe = Probe()
        g.probe = probe
        yield g
    finally:
        if probe is not None:
            probe.close()
        g.stop_all()


def test_joint_states_arrive_for_every_robot(graph, q0):
    p = graph.probe
    assert p.spin_until(lambda: all(len(p.joint_states[k]) >= 5 for k in range(1, N + 1)), START_TIMEOUT_S), \
        {k: len(v) for k, v in p.joint_states.items()}
    for k in range(1, N + 1):
        m = p.joint_states[k][-1]
        assert list(m.name) == [f"robot_{k}/joint_{j}" for j in (1, 2, 3)]
        # the arms rest where the rig started, up to their servo's deflection under the cables' load (the
        # mujoco plant: at most LOAD_ERROR_RAD at T_max)
        np.testing.assert_allclose(m.position, q0[k - 1], atol=LOAD_ERROR_RAD)
        np.testing.assert_allclose(m.velocity, 0.0, atol=1e-6)
        assert m.header.stamp.sec > 0


def test_tensions_aggregate_valid_within_limits_at_rest(graph):
    p = graph.probe
    assert p.spin_until(lambda: any(all(m.valid) and len(m.valid) == N for m in p.tensions), START_TIMEOUT_S), \
        [(list(m.tensions_n), list(m.valid)) for m in p.tensions[-3:]]
    m = [m for m in p.tensions if len(m.valid) == N and all(m.valid)][-1]
    assert (m.min_n, m.max_n) == (5.0, 100.0)
    t = np.array(m.tensions_n)
    assert np.all((t >= m.min_n) & (t <= m.max_n)), t
    np.testing.assert_allclose(t, 40.0, atol=1.5)  # paper_sim at its tension target 40 N (sensor noise 0.2 N)
    assert p.spin_until(lambda: all(p.cable[k] for k in range(1, N + 1)), START_TIMEOUT_S)  # discovery
    for k in range(1, N + 1):
        one = p.cable[k][-1]
        assert len(one.tensions_n) == 1 and len(one.valid) == 1 and one.valid[0]
        assert abs(one.tensions_n[0] - 40.0) < 1.5


def test_object_state_near_the_start(graph, scenario):
    p = graph.probe
    assert p.spin_until(lambda: len(p.object) >= 5, START_TIMEOUT_S)
    m = p.object[-1]
    assert m.valid and m.header.frame_id == "world"
    pos = np.array([m.position.x, m.position.y, m.position.z])
    assert np.linalg.norm(pos - np.array(scenario.start_m)) < 0.03, pos


def test_obstacles_lists_the_dynamic_obstacles(graph, scenario):
    p = graph.probe
    assert p.spin_until(lambda: len(p.obstacles) >= 3, START_TIMEOUT_S)
    m = p.obstacles[-1]
    assert m.header.frame_id == "world"
    assert [o.id for o in m.obstacles] == ["S1", "C1"]
    for o, d in zip(m.obstacles, scenario.dynamic_obstacles):
        assert not o.is_static
        assert o.stamp.sec > 0
        shape = msg_to_shape(o)
        assert type(shape) is type(d.shape)
        # the object has not moved yet: with the 'motion' obstacle clock they sit at their start (+ noise)
        np.testing.assert_allclose(shape.reference_point_m, d.from_m, atol=0.05)


def test_static_obstacles_are_latched_with_the_scenario_shapes(graph, scenario):
    p = graph.probe
    assert p.spin_until(lambda: len(p.statics) >= 1, START_TIMEOUT_S)
    m = p.statics[-1]
    assert [o.id for o in m.obstacles] == [f"static_{i}" for i in range(12)]
    for o, s in zip(m.obstacles, scenario.static_obstacles):
        assert o.is_static
        got = msg_to_shape(o)
        assert got == s, (got, s)
        assert isinstance(got, (Sphere, Cylinder, Cuboid))


def _latest_q(p, k):
    return np.array(p.joint_states[k][-1].position)


def test_joint_command_within_limits_moves_the_joints(graph, q0):
    p = graph.probe
    assert p.spin_until(lambda: p.cmd.get_subscription_count() >= 1, 10.0)
    # a small turn of robot 1's column: the emulated tensions stay within [Tmin, Tmax] (a 0.02 rad step at
    # the card's 1 rad/s^2 would swing cable 1 down to ~1 N in the emulator), the object moves ~2 cm
    target = q0[0] + np.array([DQ, 0.0, 0.0])
    def reached():  # at the target and at rest
        m = p.joint_states[1][-1]
        return abs(m.position[0] - target[0]) < 1e-4 and max(abs(v) for v in m.velocity) < 1e-3

    deadline = time.monotonic() + 10.0
    while not reached() and time.monotonic() < deadline:
        p.command(target, [0.3, 0.3, 0.3])
        p.spin_for(0.2)
    assert reached(), (_latest_q(p, 1), target)
    np.testing.assert_allclose(_latest_q(p, 1)[1:], q0[0][1:], atol=LOAD_ERROR_RAD)  # the other joints stayed
    np.testing.assert_allclose(_latest_q(p, 2), q0[1], atol=LOAD_ERROR_RAD)  # the other robots did not move


def test_command_outside_the_joint_limits_is_not_sent(graph, q0):
    p = graph.probe
    before = q0[0] + np.array([DQ, 0.0, 0.0])  # the last target sent (previous test)
    bad = before.copy()
    bad[1] = 2.0  # joint 2 of paper_sim is limited to [-pi/2, pi/2]
    for _ in range(5):
        p.command(bad, [0.3, 0.3, 0.3])
        p.spin_for(0.2)
    p.spin_for(0.5)
    np.testing.assert_allclose(_latest_q(p, 1), before, atol=1e-4)  # the card kept its last target


def test_fake_rig_statistics_and_ground_truth_after_sigterm(graph, q0):
    rc = graph.stop("fake_rig")
    assert rc == 0, graph.text("fake_rig")
    lines = graph.text("fake_rig", "out").splitlines()
    assert lines[0].startswith(f"fake_rig: ready scenario=scenario1 robots=3 udp_base_port={graph.base}")
    stats = json.loads(lines[-1])
    assert [c["out_of_limit_commands"] for c in stats["cards"]] == [0, 0, 0]
    assert stats["cards"][0]["commands_accepted"] >= 1  # the in-limit command did arrive
    assert stats["cards"][1]["commands_accepted"] == 0 and stats["cards"][2]["commands_accepted"] == 0
    assert all(not c["rejected"] for c in stats["cards"]), stats["cards"]
    assert stats["tension_left_limits"] is False
    assert 5.0 <= stats["tension_min_n"] <= stats["tension_max_n"] <= 100.0
    assert stats["frames_sent"]["tension_sensor"] > 0 and stats["frames_sent"]["obstacle_tracker"] > 0
    # the small move of robot 1 moved the object (and started the 'motion' obstacle clock) or not: both
    # are consistent with the log, which must show the joint at its commanded target at the end
    records = [json.loads(line) for line in graph.log_path.read_text().splitlines()]
    assert records[0]["kind"] == "header" and records[-1]["kind"] == "final"
    states = [r for r in records if r["kind"] == "state"]
    assert len(states) >= 10
    times = [r["t_s"] for r in states]
    assert times == sorted(times)
    assert abs(states[-1]["joints_rad"][0][0] - (q0[0][0] + DQ)) < 1e-4
    assert abs(states[-1]["joints_rad"][0][1] - q0[0][1]) < LOAD_ERROR_RAD
    assert records[0]["plant"] == "mujoco" and records[0]["physics_step_s"] <= 1e-3
    assert records[0]["plant_version"]
    assert all(len(r["object_quat_wxyz"]) == 4 and r["contacts"] == [] for r in states)
    assert all(r["physics_ok"] and all(5.0 <= t <= 100.0 for t in r["tensions_n"]) for r in states)
    assert set(states[-1]["obstacles_m"]) == {"S1", "C1"}
    # robot 1's 0.01 rad turn moved the object by more than 5 mm: the 'motion' obstacle clock started then
    assert stats["obstacle_clock"] == "motion" and stats["motion_started_s"] is not None
    moved = [r for r in states if r["obstacle_time_s"] > 0.0]
    still = [r for r in states if r["obstacle_time_s"] == 0.0]
    assert moved and still and still[-1]["t_s"] < moved[0]["t_s"]
    assert still[0]["obstacles_m"] == still[-1]["obstacles_m"]

    graph.stop_all()
    for name, proc in graph.procs.items():
        assert proc.returncode == 0, (name, proc.returncode, graph.text(name)[-2000:])
    for name in graph.procs:
        if name != "fake_rig":
            assert "ready: " in graph.text(name), name  # the start-up line `mcss bringup` waits for
    log = graph.text("motion_card_driver_1")
    assert "rejected joint_command (outside_joint_limits" in log and "position[1]" in log, log[-3000:]
    assert "rejected joint_command" not in graph.text("motion_card_driver_2")
