"""motion_card_driver: one robot's motion card on the ROS graph (namespace /mcss/robot_<k>).

Subscribes ``joint_command`` (sensor_msgs/JointState: position = 3 target angles rad, velocity = 3 max
joint speeds rad/s or empty = the cap), publishes ``joint_states`` (names robot_<k>/joint_1..3, stamp =
receive time) from the card's JOINT_STATE frames, and sends a HEARTBEAT every ``heartbeat_period_s``.
Every frame both ways carries an HMAC-SHA256 tag with the key of :func:`driver_core.motion_card_key`
(parameter motion_card_key_file or MCSS_MOTION_CARD_KEY; no key, no start) and a monotonic sequence
number; forged, replayed and stale frames from the card are rejected and counted. The HEARTBEAT and
``motion_link`` are the receive thread's housekeeping (:class:`mcss_ros.node.UdpReceiver`: done in the
wake-ups the card's frames cause, on their own only when the card is silent). Publishes
``motion_link`` (mcss_msgs/LinkStatus, 4 Hz): the card frames' loss over 2 s and their extra delay
(:class:`mcss_drivers.driver_core.LinkMonitor`), for the supervisor.
Every check (joint limits of the rig, speed cap, bad values, frame and sequence rejections) is
:class:`mcss_drivers.driver_core.MotionCardDriverCore`; this node only moves datagrams and messages.
UDP: binds 127.0.0.1:UdpPorts.motion_card_driver(k), sends to (device_host, UdpPorts.motion_card(k)).
"""
from __future__ import annotations

import os
import sys
import time

from rclpy.node import Node
from sensor_msgs.msg import JointState

from mcss_ros.conversions import joint_command_fields, joint_state_msg, link_status_msg, qos
from mcss_msgs.msg import LinkStatus
from mcss_drivers.driver_core import MotionCardDriverCore, joint_names, motion_card_key
from mcss_drivers.nodes.common import DriverNodeBase, run_driver

NODE_NAME = "motion_card_driver"
LINK_PERIOD_S = 0.25  # motion_link at 4 Hz


class MotionCardDriverNode(DriverNodeBase, Node):
    NODE_NAME = NODE_NAME

    def __init__(self, overrides=(), mux=None, **node_kwargs):
        Node.__init__(self, NODE_NAME, parameter_overrides=list(overrides), **node_kwargs)
        self.setup_common(mux)
        p = self.params
        k = self.setup_robot()
        key = motion_card_key(p["motion_card_key_file"], os.environ)  # required: no default key
        # sequence numbers start at the wall clock in ms, so a restarted driver is ahead of every frame
        # the card accepted before (a replay of an old command stays a replay)
        self.core = MotionCardDriverCore(k, self.rig.joint_limits_rad[k - 1], p["max_joint_speed_radps"],
                                         p["heartbeat_period_s"], initial_sequence=time.time_ns() // 1_000_000,
                                         key=key)
        self.names = joint_names(k)
        self.ep = self.bind(self.ports.motion_card_driver(k), peer=(p["device_host"], self.ports.motion_card(k)))
        self.pub = self.create_publisher(JointState, "joint_states", qos(f"robot_{k}/joint_states"))
        self.create_subscription(JointState, "joint_command", self._on_command,
                                 qos(f"robot_{k}/joint_command"))
        self._last_reject_log = {}
        self._suppressed = {}
        self.link_pub = self.create_publisher(LinkStatus, "motion_link", qos(f"robot_{k}/motion_link"))
        self._next_link_s = 0.0
        self.start_health_reports(f"the motion card of robot_{k}", self.core, "joint_state_rate_hz")
        self.receive_on(self.ep, self._on_datagrams, self._housekeeping)
        self.announce(
            f"robot_{k}: card at {p['device_host']}:{self.ports.motion_card(k)}, listening on "
            f"127.0.0.1:{self.ports.motion_card_driver(k)}; rig {self.rig.name}, speed cap "
            f"{p['max_joint_speed_radps']} rad/s; commands HMAC-SHA256 authenticated")

    # -- commands (executor thread) --
    def _on_command(self, msg: JointState) -> None:
        position, velocity = joint_command_fields(msg)
        with self.lock:
            out = self.core.command(position, velocity, time.time_ns())
            total = self.core.rejected_commands[out.reason] if not out.accepted else 0
        if out.accepted:
            if not self.ep.send(out.frame):
                self.get_logger().warning("joint_command: the datagram to the card was dropped (socket full)",
                                          throttle_duration_sec=1.0)
            return
        now = time.monotonic()
        last = self._last_reject_log.get(out.reason)
        if last is None or now - last >= 1.0:
            extra = self._suppressed.pop(out.reason, 0)
            more = f" (+{extra} more since the last report)" if extra else ""
            self.get_logger().warning(f"rejected joint_command ({out.reason}, total {total}){more}: {out.message}")
            self._last_reject_log[out.reason] = now
        else:
            self._suppressed[out.reason] = self._suppressed.get(out.reason, 0) + 1

    def _housekeeping(self, now: float) -> float:  # receive thread: the HEARTBEAT when due, LinkStatus at 4 Hz
        with self.lock:
            hb = self.core.heartbeat(now, time.time_ns())
            next_hb = self.core.next_heartbeat_s
            link = None
            if now >= self._next_link_s:
                self._next_link_s = now + LINK_PERIOD_S
                link = (self.core.link.quality(now), sum(self.core.frames.rejected.values()))
        if hb is not None:
            self.ep.send(hb)
        if link is not None:
            self.link_pub.publish(link_status_msg(link[0], link[1], self.get_clock().now()))
        return min(next_hb, self._next_link_s)

    # -- card (receive thread) --
    def _on_datagrams(self, datagrams, now: float) -> None:
        for dg in datagrams:
            with self.lock:
                s = self.core.receive(dg.data, now, time.time_ns())
            if s is not None:
                self.pub.publish(joint_state_msg(self.names, s.angles_rad, s.velocities_radps,
                                                 self.get_clock().now()))
                if s.fault:
                    self.get_logger().error(f"robot_{self.robot_index}: the motion card reports a FAULT",
                                            throttle_duration_sec=2.0)


def main(args=None) -> int:
    return run_driver(NODE_NAME, MotionCardDriverNode, args)


if __name__ == "__main__":
    sys.exit(main())
