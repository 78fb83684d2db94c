"""drivers: every driver node of the rig in one process (issue 15: the graph within its CPU budget).

``drivers [--namespace /mcss] --ros-args --params-file <mcss.yaml> [-p NAME:=VALUE ...]`` creates, as
separate ROS nodes with their own names, namespaces and parameters exactly as their own executables
would (``robot_<k>/motion_card_driver`` and ``robot_<k>/tension_sensor_driver`` for k = 1..n of the
scenario's rig, ``object_tracker``, ``obstacle_tracker``), and runs them on one executor with one
:class:`mcss_ros.node.UdpMux` thread for all their device sockets. What it saves, measured with ``mcss
bench graph-cpu`` (README): eight processes' base cost (a DDS participant each, its discovery traffic,
the executor's idle wake-ups) and most of the receive wake-ups, since the devices' frames that fall
due together arrive together and one ``select`` serves them all. The nodes stay separate on the graph
(``ros2 node list`` shows each); ``mcss bringup --separate-drivers`` starts one process per driver
instead, and each driver's own executable keeps working alone.

Parameters: those of each driver (``mcss_drivers.driver_core.NODE_PARAMS``, each node reading the params
file's ``/**`` and its own section); ``robot_index`` is set per node. A bad parameter ends the process at
start with one line on stderr naming it, exit 2.
"""
from __future__ import annotations

import sys
from typing import List, Optional

__all__ = ["main", "make_drivers"]

NODE_NAME = "drivers"


def _namespace(argv: List[str]) -> str:
    for i, tok in enumerate(argv):
        if tok == "--namespace" and i + 1 < len(argv):
            return "/" + argv[i + 1].strip("/")
        if tok.startswith("--namespace="):
            return "/" + tok.split("=", 1)[1].strip("/")
    return "/mcss"


def make_drivers(argv: List[str]):
    """The driver nodes of the rig named by the params (see the module docstring), sharing one UdpMux."""

    from mcss_drivers.driver_core import NODE_PARAMS
    from mcss_drivers.nodes.motion_card_driver import MotionCardDriverNode
    from mcss_drivers.nodes.object_tracker import ObjectTrackerNode
    from mcss_drivers.nodes.obstacle_tracker import ObstacleTrackerNode
    from mcss_drivers.nodes.tension_sensor_driver import TensionSensorDriverNode
    from mcss_ros.node import UdpMux, overrides_from, params_file_defaults

    ns = _namespace(argv)
    nodes = []

    def error(exc: BaseException) -> None:
        for n in nodes:
            n.get_logger().error(f"udp: {type(exc).__name__}: {exc}", throttle_duration_sec=2.0)
            break

    mux = UdpMux(name="drivers-udp", on_error=error)

    def make(cls, name: str, namespace: str, robot: Optional[int] = None):
        bare, cli, _ = params_file_defaults(argv, name)
        if robot is not None:
            cli = {**cli, "robot_index": robot}
        node = cls(overrides_from(NODE_PARAMS[name], bare, cli), mux=mux, namespace=namespace)
        nodes.append(node)
        return node

    first = make(ObjectTrackerNode, "object_tracker", ns)
    make(ObstacleTrackerNode, "obstacle_tracker", ns)
    for k in range(1, first.rig.n_robots + 1):
        make(MotionCardDriverNode, "motion_card_driver", f"{ns.rstrip('/')}/robot_{k}", k)
        make(TensionSensorDriverNode, "tension_sensor_driver", f"{ns.rstrip('/')}/robot_{k}", k)
    nodes[0].get_logger().info(f"ready: {len(nodes)} driver nodes in one process under {ns}")
    return nodes


def main(args: Optional[List[str]] = None) -> int:
    from mcss_drivers.driver_core import NODE_SUMMARIES
    from mcss_ros.node import run_node

    argv = list(sys.argv if args is None else [sys.argv[0]] + list(args))
    help_ = ("usage: drivers [--help] [--namespace /mcss] --ros-args --params-file <mcss.yaml> [-p NAME:=VALUE ...]\n\n"
             + (__doc__ or "") + "\nDrivers: " + "; ".join(NODE_SUMMARIES.values()))
    return run_node(NODE_NAME, lambda _overrides: make_drivers(argv), (), help_, args)


if __name__ == "__main__":
    sys.exit(main())
