"""The driver executables at start: --help without ROS, a bad parameter or file ends the process with one
line on stderr and exit 2, and the params file is read the way mcss_core.graph.node_params reads it."""
import os
import subprocess
import sys
from pathlib import Path

from mcss_drivers.driver_core import NODE_PARAMS

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / "mcss_control" / "config" / "mcss.yaml"
NODES = ["motion_card_driver", "tension_sensor_driver", "object_tracker", "obstacle_tracker"]


def _popen(node, args):
    return subprocess.Popen([sys.executable, "-m", f"mcss_drivers.nodes.{node}", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ))


def _collect(procs, timeout=60):
    out = []
    for p in procs:
        try:
            o, e = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            o, e = p.communicate()
        out.append((p.returncode, o, e))
    return out


def test_help_lists_the_parameters_and_needs_no_ros():
    results = _collect([_popen(n, ["--help"]) for n in NODES])
    for node, (rc, out, err) in zip(NODES, results):
        assert rc == 0, err
        assert out.startswith(f"usage: {node}")
        for spec in NODE_PARAMS[node]:
            assert f"  {spec.name} (" in out


def _robot(k, *extra):
    return ["--ros-args", "-r", f"__ns:=/mcss/robot_{k}", "--params-file", str(PARAMS), "-p", f"robot_index:={k}",
            *extra]


BAD = [
    ("motion_card_driver", _robot(4, "-r", "__ns:=/mcss/robot_4"), "parameter robot_index: must be in [1, 3]"),
    ("motion_card_driver", _robot(1, "-p", "robot_index:=0"), "parameter robot_index:"),
    ("motion_card_driver", _robot(1, "-p", "robot_index:=2"),
     "robot_index: 2 does not match the namespace /mcss/robot_1"),
    ("motion_card_driver", _robot(1, "-p", "max_joint_speed_radps:=fast"), "parameter max_joint_speed_radps:"),
    ("motion_card_driver", _robot(1, "-p", "max_joint_speed_radps:=500.0"), "parameter max_joint_speed_radps:"),
    ("tension_sensor_driver", _robot(2, "-p", "scenario:=no_such_scenario"),
     "parameter scenario: cannot load 'no_such_scenario'"),
    ("tension_sensor_driver", _robot(2, "-p", "rig:=no_such_rig"), "parameter rig: cannot load 'no_such_rig'"),
    ("object_tracker", ["--ros-args", "-r", "__ns:=/mcss", "--params-file", "/no/such/params.yaml"], "--params-file:"),
    ("object_tracker", ["--ros-args", "-r", "__ns:=/mcss", "-p", "udp_base_port:=80"], "parameter udp_base_port:"),
    ("obstacle_tracker", ["--ros-args", "-r", "__ns:=/mcss", "-p", "device_host:=192.0.2.7"],
     "parameter device_host: '192.0.2.7' is not a loopback address"),
    ("obstacle_tracker", ["--ros-args", "-r", "__ns:=/mcss", "-p", "static_period_s:=0.0"],
     "parameter static_period_s:"),
]


def test_bad_parameters_end_the_node_with_one_line_and_exit_2():
    results = _collect([_popen(node, args) for node, args, _ in BAD])
    for (node, args, words), (rc, out, err) in zip(BAD, results):
        assert rc == 2, (node, args, rc, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (node, args, err)
        assert lines[0].startswith(f"{node}: ") and words in lines[0], (words, lines[0])
        assert "Traceback" not in err


def test_parameter_precedence(tmp_path, udp_base):
    """A bare `motion_card_driver:` section reaches a namespaced node (rcl alone would ignore it) and beats
    `/**`; `-p` beats every file section (rcl alone would let a `/**/motion_card_driver` section win)."""
    import rclpy

    from mcss_ros.node import overrides_from, params_file_defaults
    from mcss_drivers.nodes.motion_card_driver import MotionCardDriverNode

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    tension_rate_hz: 40.0\n    heartbeat_period_s: 2.0\n"
                 "motion_card_driver:\n  ros__parameters:\n    max_joint_speed_radps: 0.25\n"
                 "    heartbeat_period_s: 1.5\n    tension_rate_hz: 60.0\n")
    g = tmp_path / "q.yaml"
    g.write_text("/**/motion_card_driver:\n  ros__parameters:\n    robot_index: 3\n    device_host: localhost\n")
    argv = ["motion_card_driver", "--ros-args", "-r", "__ns:=/mcss/robot_2", "--params-file", str(f),
            "--params-file", str(g), "-p", "robot_index:=2", "-p", f"udp_base_port:={udp_base}",
            "-p", "tension_rate_hz:=90.0"]
    bare, cli, files = params_file_defaults(argv, "motion_card_driver")
    assert bare == {"max_joint_speed_radps": 0.25, "heartbeat_period_s": 1.5, "tension_rate_hz": 60.0}
    assert cli == {"robot_index": 2, "udp_base_port": udp_base, "tension_rate_hz": 90.0} and files == [str(f), str(g)]
    rclpy.init(args=argv)
    node = None
    try:
        node = MotionCardDriverNode(overrides_from(NODE_PARAMS["motion_card_driver"], bare, cli))
        assert node.params["max_joint_speed_radps"] == 0.25  # bare section
        assert node.params["heartbeat_period_s"] == 1.5  # bare section beats /**
        assert node.params["tension_rate_hz"] == 90.0  # -p beats both
        assert node.params["robot_index"] == 2  # -p beats the /**/motion_card_driver section
        assert node.params["device_host"] == "localhost"  # that section applied by rcl
        assert node.core.device_id == 1 and node.core.max_joint_speed_radps == 0.25
        assert node.get_parameter("max_joint_speed_radps").value == 0.25
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


def test_a_bad_value_in_a_params_file_section_applied_by_rcl(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**/obstacle_tracker:\n  ros__parameters:\n    static_period_s: -1.0\n")
    g = tmp_path / "q.yaml"
    g.write_text("/**:\n  ros__parameters:\n    udp_base_port: 47800.5\n")
    (rc1, _, err1), (rc2, _, err2) = _collect([
        _popen("obstacle_tracker", ["--ros-args", "-r", "__ns:=/mcss", "--params-file", str(f)]),
        _popen("object_tracker", ["--ros-args", "-r", "__ns:=/mcss", "--params-file", str(g)])])
    assert rc1 == 2 and len(err1.strip().splitlines()) == 1, err1
    assert err1.startswith("obstacle_tracker: parameter static_period_s: ") and "out of range" in err1
    assert rc2 == 2 and len(err2.strip().splitlines()) == 1, err2
    assert err2.startswith("object_tracker: parameter udp_base_port: ") and "INTEGER" in err2
