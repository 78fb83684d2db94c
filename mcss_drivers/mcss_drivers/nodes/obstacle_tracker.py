"""obstacle_tracker: the moving-obstacle tracker and the scenario's static obstacles on the ROS graph
(namespace /mcss).

OBSTACLE_LIST frames on 127.0.0.1:UdpPorts.obstacle_tracker() -> ``obstacles`` (mcss_msgs/ObstacleArray:
id = the scenario's dynamic obstacle id of wire id i, is_static false, stamp = receive time, velocity
from the frame). The scenario's static obstacles -> ``static_obstacles`` (transient local) once at start
and every ``static_period_s`` (ids ``static_<i>``, is_static true). Checks and id mapping in
:class:`mcss_drivers.driver_core.ObstacleTrackerCore`.
"""
from __future__ import annotations

import sys

from rclpy.node import Node

from mcss_ros.conversions import obstacle_array, qos
from mcss_drivers.driver_core import ObstacleTrackerCore, static_obstacle_entries
from mcss_drivers.nodes.common import DriverNodeBase, run_driver
from mcss_msgs.msg import ObstacleArray

NODE_NAME = "obstacle_tracker"
_ZERO = (0.0, 0.0, 0.0)


class ObstacleTrackerNode(DriverNodeBase, Node):
    NODE_NAME = NODE_NAME

    def __init__(self, overrides=(), mux=None, **node_kwargs):
        Node.__init__(self, NODE_NAME, parameter_overrides=list(overrides), **node_kwargs)
        self.setup_common(mux)
        p = self.params
        self.core = ObstacleTrackerCore([d.id for d in self.scenario.dynamic_obstacles])
        self.statics = static_obstacle_entries(self.scenario)
        self.ep = self.bind(self.ports.obstacle_tracker())
        self.pub = self.create_publisher(ObstacleArray, "obstacles", qos("obstacles"))
        self.static_pub = self.create_publisher(ObstacleArray, "static_obstacles", qos("static_obstacles"))
        self._publish_statics()
        self.create_timer(p["static_period_s"], self._publish_statics)
        self.start_health_reports("the obstacle tracker", self.core, "obstacle_rate_hz")
        self.receive_on(self.ep, self._on_datagrams)
        self.announce(f"obstacle tracker on 127.0.0.1:{self.ports.obstacle_tracker()}; scenario "
                      f"{self.scenario.name}: {len(self.statics)} static, dynamic {list(self.core.dynamic_ids)}")

    def _publish_statics(self) -> None:
        self.static_pub.publish(obstacle_array(((i, s, _ZERO) for i, s in self.statics), True,
                                                   self.get_clock().now()))

    def _on_datagrams(self, datagrams, now: float) -> None:  # receive thread
        for dg in datagrams:
            with self.lock:
                tracked = self.core.receive(dg.data, now)
            if tracked is not None:
                self.pub.publish(obstacle_array(((t.obstacle_id, t.shape, t.velocity_mps) for t in tracked),
                                                    False, self.get_clock().now()))


def main(args=None) -> int:
    return run_driver(NODE_NAME, ObstacleTrackerNode, args)


if __name__ == "__main__":
    sys.exit(main())
