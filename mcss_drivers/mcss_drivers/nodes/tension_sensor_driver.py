"""tension_sensor_driver: one cable's tension sensor on the ROS graph (namespace /mcss/robot_<k>).

Receives TENSION_READING frames of DAQ channel k on 127.0.0.1:UdpPorts.tension_sensor_driver(k) and
publishes ``cable_tension`` (mcss_msgs/CableTensions, one element: the value as measured, never
clamped; valid = status OK and neither saturated nor a fault; min_n/max_n = the rig's tension limits).
The driver of robot 1 also aggregates: it takes every ``<parent ns>/robot_<j>/cable_tension`` (its own
readings directly, the other robots' from an :class:`mcss_ros.inbox.Inbox`, with their DDS receive
times) and publishes ``<parent ns>/tensions`` (latest value or NaN if none; valid = a valid reading
received within the tension stream's window, :func:`mcss_core.freshness.stale_after_s` of
``tension_rate_hz``), see :class:`mcss_drivers.driver_core.TensionAggregator`. It publishes right after
each of its own readings (at most ``aggregate_rate_hz``), in the wake-up that reading caused, and on its
own every 1.5 periods when its own sensor is silent, so the other cables stay watched (issue 15: a
subscription callback per peer reading and a timer of its own cost this driver 12-18 % of a core).
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from mcss_core.freshness import stale_after_s
from mcss_ros.conversions import cable_tensions_msg, qos
from mcss_ros.inbox import Inbox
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

    def __init__(self, overrides=(), mux=None, **node_kwargs):
        Node.__init__(self, NODE_NAME, parameter_overrides=list(overrides), **node_kwargs)
        self.setup_common(mux)
        p = self.params
        k = self.setup_robot()
        self.limits_n = tuple(self.rig.tension_limits_n)
        self.core = TensionDriverCore(k)
        self.ep = self.bind(self.ports.tension_sensor_driver(k))
        self.pub = self.create_publisher(CableTensions, "cable_tension", qos(f"robot_{k}/cable_tension"))
        self.aggregator = None
        self.bad_messages = 0
        agg = ""
        housekeeping = None
        if k == 1:
            parent = parent_namespace(self.get_namespace())
            n = self.rig.n_robots
            self.aggregator = TensionAggregator(n, stale_after_s(p["tension_rate_hz"], "tension_rate_hz"))
            self.peers = [(j, Inbox(self, CableTensions, _join(parent, f"robot_{j}/cable_tension"),
                                    qos(f"robot_{j}/cable_tension"), depth=16)) for j in range(2, n + 1)]
            self.agg_pub = self.create_publisher(CableTensions, _join(parent, "tensions"), qos("tensions"))
            self.agg_period_s = 1.0 / p["aggregate_rate_hz"]
            self._next_aggregate_s = 0.0
            housekeeping = self._aggregate_if_silent
            agg = f"; aggregating {n} cables into {_join(parent, 'tensions')} at up to {p['aggregate_rate_hz']} Hz"
        self.start_health_reports(f"the tension sensor of robot_{k}", self.core, "tension_rate_hz")
        self.receive_on(self.ep, self._on_datagrams, housekeeping)
        self.announce(f"robot_{k}: DAQ channel on 127.0.0.1:{self.ports.tension_sensor_driver(k)}; "
                      f"limits {self.limits_n} N{agg}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_datagrams(self, datagrams, now: float) -> None:  # receive thread
        own = False
        for dg in datagrams:
            with self.lock:
                s = self.core.receive(dg.data, now)
                if s is not None and self.aggregator is not None:
                    self.aggregator.update(self.robot_index, s.tension_n, s.valid, self._now_s())
            if s is not None:
                own = True
                self.pub.publish(cable_tensions_msg([s.tension_n], [s.valid], self.limits_n, self.get_clock().now()))
        if own and self.aggregator is not None and now >= self._next_aggregate_s - 0.5 * self.agg_period_s:
            self._publish_aggregate(now)

    def _aggregate_if_silent(self, now: float) -> float:  # receive thread, housekeeping
        if now >= self._next_aggregate_s + 0.5 * self.agg_period_s:
            self._publish_aggregate(now)
        return self._next_aggregate_s + 0.5 * self.agg_period_s

    def _take_peers(self) -> None:
        for j, box in self.peers:
            for msg, t in box.take():
                if len(msg.tensions_n) != 1 or len(msg.valid) != 1:
                    self.bad_messages += 1
                    self.get_logger().warning(
                        f"robot_{j}/cable_tension: expected one tension and one valid flag, got "
                        f"{len(msg.tensions_n)} and {len(msg.valid)} (ignored; {self.bad_messages} so far)",
                        throttle_duration_sec=2.0)
                    continue
                self.aggregator.update(j, float(msg.tensions_n[0]), bool(msg.valid[0]), t)

    def _publish_aggregate(self, now: float) -> None:  # receive thread
        self._next_aggregate_s = now + self.agg_period_s
        with self.lock:
            self._take_peers()
            snap = self.aggregator.snapshot(self._now_s())
        self.agg_pub.publish(cable_tensions_msg(snap.tensions_n, snap.valid, self.limits_n, self.get_clock().now()))


def main(args=None) -> int:
    return run_driver(NODE_NAME, TensionSensorDriverNode, args)


if __name__ == "__main__":
    sys.exit(main())
