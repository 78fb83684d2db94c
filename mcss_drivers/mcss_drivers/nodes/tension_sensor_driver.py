"""tension_sensor_driver: one cable's tension sensor on the ROS graph (namespace /mcss/robot_<k>).

Receives TENSION_READING frames of DAQ channel k on 127.0.0.1:UdpPorts.tension_sensor_driver(k) and
publishes ``cable_tension`` (mcss_msgs/CableTensions, one element: the value as measured, never
clamped; valid = status OK and neither saturated nor a fault; min_n/max_n = the rig's tension limits).
The driver of robot 1 also aggregates: it takes every ``<parent ns>/robot_<j>/cable_tension`` (its own
readings directly, the other robots' by subscription) and publishes ``<parent ns>/tensions`` at
``aggregate_rate_hz`` (latest value or NaN if none; valid = a valid reading received at most
``stale_after_s`` ago), see :class:`mcss_drivers.driver_core.TensionAggregator`.
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from mcss_ros.conversions import cable_tensions_msg, qos
from mcss_drivers.driver_core import TensionAggregator, TensionDriverCore
from mcss_drivers.nodes.common import DriverNodeBase, run_driver
from mcss_msgs.msg import CableTensions

NODE_NAME = "tension_sensor_driver"


def parent_namespace(namespace: str) -> str:
    """``/mcss/robot_1`` -> ``/mcss``; ``/robot_1`` -> ``/``."""
    parent = namespace.rstrip("/").rsplit("/", 1)[0]
    return parent or "/"


def _join(ns: str, name: str) -> str:
    return ns.rstrip("/") + "/" + name


class TensionSensorDriverNode(DriverNodeBase, Node):
    NODE_NAME = NODE_NAME

    def __init__(self, overrides=()):
        Node.__init__(self, NODE_NAME, parameter_overrides=list(overrides))
        self.setup_common()
        p = self.params
        k = self.setup_robot()
        self.limits_n = tuple(self.rig.tension_limits_n)
        self.core = TensionDriverCore(k)
        self.ep = self.bind(self.ports.tension_sensor_driver(k))
        self.pub = self.create_publisher(CableTensions, "cable_tension", qos(f"robot_{k}/cable_tension"))
        self.aggregator = None
        self.bad_messages = 0
        agg = ""
        if k == 1:
            parent = parent_namespace(self.get_namespace())
            n = self.rig.n_robots
            self.aggregator = TensionAggregator(n, p["stale_after_s"])
            for j in range(2, n + 1):
                self.create_subscription(CableTensions, _join(parent, f"robot_{j}/cable_tension"),
                                         lambda msg, j=j: self._on_cable(j, msg),
                                         qos(f"robot_{j}/cable_tension"))
            self.agg_pub = self.create_publisher(CableTensions, _join(parent, "tensions"), qos("tensions"))
            self.every(1.0 / p["aggregate_rate_hz"], self._publish_aggregate)
            agg = f"; aggregating {n} cables into {_join(parent, 'tensions')} at {p['aggregate_rate_hz']} Hz"
        self.start_health_reports(f"the tension sensor of robot_{k}", self.core)
        self.receive_on(self.ep, self._on_datagrams)
        self.announce(f"robot_{k}: DAQ channel on 127.0.0.1:{self.ports.tension_sensor_driver(k)}; "
                      f"limits {self.limits_n} N{agg}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_datagrams(self, datagrams, now: float) -> None:  # receive thread
        for dg in datagrams:
            with self.lock:
                s = self.core.receive(dg.data, now)
                if s is not None and self.aggregator is not None:
                    self.aggregator.update(self.robot_index, s.tension_n, s.valid, self._now_s())
            if s is not None:
                self.pub.publish(cable_tensions_msg([s.tension_n], [s.valid], self.limits_n, self.get_clock().now()))

    def _on_cable(self, j: int, msg: CableTensions) -> None:  # executor
        if len(msg.tensions_n) != 1 or len(msg.valid) != 1:
            self.bad_messages += 1
            self.get_logger().warning(
                f"robot_{j}/cable_tension: expected one tension and one valid flag, got {len(msg.tensions_n)} and "
                f"{len(msg.valid)} (ignored; {self.bad_messages} so far)", throttle_duration_sec=2.0)
            return
        with self.lock:
            self.aggregator.update(j, float(msg.tensions_n[0]), bool(msg.valid[0]), self._now_s())

    def _publish_aggregate(self) -> None:  # ticker thread
        with self.lock:
            snap = self.aggregator.snapshot(self._now_s())
        self.agg_pub.publish(cable_tensions_msg(snap.tensions_n, snap.valid, self.limits_n, self.get_clock().now()))


def main(args=None) -> int:
    return run_driver(NODE_NAME, TensionSensorDriverNode, args)


if __name__ == "__main__":
    sys.exit(main())
