"""object_tracker: the object's position tracker on the ROS graph (namespace /mcss).

OBJECT_POSE frames on 127.0.0.1:UdpPorts.object_tracker() -> ``object_state`` (mcss_msgs/ObjectState,
frame world, stamp = receive time, valid and orientation as the tracker says). Checks in
:class:`mcss_drivers.driver_core.ObjectTrackerCore`.
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from mcss_ros.conversions import object_state_msg, qos
from mcss_drivers.driver_core import ObjectTrackerCore
from mcss_drivers.nodes.common import DriverNodeBase, run_driver
from mcss_msgs.msg import ObjectState

NODE_NAME = "object_tracker"


class ObjectTrackerNode(DriverNodeBase, Node):
    NODE_NAME = NODE_NAME

    def __init__(self, overrides=(), mux=None, **node_kwargs):
        Node.__init__(self, NODE_NAME, parameter_overrides=list(overrides), **node_kwargs)
        self.setup_common(mux)
        self.core = ObjectTrackerCore()
        self.ep = self.bind(self.ports.object_tracker())
        self.pub = self.create_publisher(ObjectState, "object_state", qos("object_state"))
        self.start_health_reports("the object tracker", self.core, "object_rate_hz")
        self.receive_on(self.ep, self._on_datagrams)
        self.announce(f"object tracker on 127.0.0.1:{self.ports.object_tracker()}")

    def _on_datagrams(self, datagrams, now: float) -> None:  # receive thread
        for dg in datagrams:
            with self.lock:
                s = self.core.receive(dg.data, now)
            if s is not None:
                self.pub.publish(object_state_msg(s.position_m, s.velocity_mps, s.valid, self.get_clock().now(),
                                                  s.orientation_wxyz))


def main(args=None) -> int:
    return run_driver(NODE_NAME, ObjectTrackerNode, args)


if __name__ == "__main__":
    sys.exit(main())
