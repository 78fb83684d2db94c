"""supervisor: watches tensions, sensor freshness, robot separation and clearance; faults and hold.

Subscribes `tensions` (mcss_msgs/CableTensions), `robot_<k>/joint_states`, `robot_<k>/motion_link` (mcss_msgs/LinkStatus), `object_state`, `obstacles`,
`object_setpoint` (motion or not), `expected_tensions` (invalid = the coordinator could not solve). At rate_hz it runs :class:`mcss_control.supervision.Supervisor`
(checks and fault names in that module) and publishes `system_status` (mcss_msgs/SystemStatus,
transient local: state, active faults by name, message) and `/diagnostics`
(diagnostic_msgs/DiagnosticArray, one status per check). A fault or a `stop` puts the system in
FAULT / HOLDING: the local planner brakes and drops its motion, the mission aborts. Services `stop` and
`reset` (std_srvs/Trigger); reset succeeds only when every check passes.

Parameters (section supervisor): scenario, rig, stale_after_s, rate_hz, startup_grace_s,
tension_debounce, check_clearance, clearance_tolerance_m, stuck_window, noise_window, noise_limit_n,
rest_joint_tolerance_rad, max_link_loss, max_link_delay_s, link_debounce.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcss_msgs.msg import CableTensions, LinkStatus, ObjectSetpoint, ObjectState, ObstacleArray, SystemStatus
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from mcss_ros import conversions as cv
from mcss_control.supervision import STATES, Supervisor, SupervisorParams
from mcss_core.world import World
from mcss_core.graph import robot_ns
from mcss_control.node_params import SUPERVISOR_PARAMS
from mcss_core.params import dataclass_values
from mcss_ros.node import StartupError, declare_specs, guarded, help_text, load_world, run_node

_LEVEL = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR,
          "STALE": DiagnosticStatus.STALE}


class SupervisorNode(Node):
    def __init__(self, overrides=()):
        super().__init__("supervisor", parameter_overrides=list(overrides))
        v = declare_specs(self, SUPERVISOR_PARAMS)
        self.scenario = load_world(v)
        self.rig = self.scenario.rig
        try:
            params = SupervisorParams(**dataclass_values(SupervisorParams, v))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        rate = v["rate_hz"]
        static = World(self.scenario).static
        self.core = Supervisor(self.rig, static, params, start_s=self._now_s(),
                               watch_obstacles=bool(self.scenario.dynamic_obstacles))
        self.status_pub = self.create_publisher(SystemStatus, "system_status", cv.qos("system_status"))
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", cv.qos("/diagnostics"))
        self.create_subscription(CableTensions, "tensions", self._on_tensions, cv.qos("tensions"))
        for k in range(1, self.rig.n_robots + 1):
            ns = robot_ns(k)
            self.create_subscription(JointState, f"{ns}/joint_states", lambda m, i=k - 1: self._on_joints(i, m),
                                     cv.qos(f"{ns}/joint_states"))
            self.create_subscription(LinkStatus, f"{ns}/motion_link", lambda m, i=k - 1: self._on_link(i, m),
                                     cv.qos(f"{ns}/motion_link"))
        self.create_subscription(ObjectState, "object_state", self._on_object, cv.qos("object_state"))
        self.create_subscription(ObstacleArray, "obstacles", self._on_obstacles, cv.qos("obstacles"))
        self.create_subscription(ObjectSetpoint, "object_setpoint", self._on_setpoint, cv.qos("object_setpoint"))
        self.create_subscription(CableTensions, "expected_tensions", self._on_expected, cv.qos("expected_tensions"))
        self.create_service(Trigger, "stop", self._on_stop)
        self.create_service(Trigger, "reset", self._on_reset)
        self._last_state = None
        self._last_faults = None
        self._diag_every = max(1, int(round(rate)))  # /diagnostics at 1 Hz and on every change
        self._ticks = 0
        self.create_timer(1.0 / rate, self._tick)
        self.get_logger().info(f"ready: supervising {self.rig.n_robots} robots at {rate:g} Hz")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _guard(self, what: str, fn, *a) -> None:
        try:
            fn(*a)
        except ValueError as exc:
            self.get_logger().error(f"{what} rejected: {exc}", throttle_duration_sec=1.0)

    @guarded
    def _on_tensions(self, m: CableTensions) -> None:
        self._guard("tensions", self.core.update_tensions, self._now_s(), list(m.tensions_n), list(m.valid))

    @guarded
    def _on_joints(self, i: int, m: JointState) -> None:
        self._guard(f"robot_{i + 1}/joint_states", self.core.update_joints, i, self._now_s(), list(m.position))

    @guarded
    def _on_link(self, i: int, m: LinkStatus) -> None:
        self._guard(f"robot_{i + 1}/motion_link", self.core.update_link, i, self._now_s(), m.loss_fraction, m.delay_s)

    @guarded
    def _on_object(self, m: ObjectState) -> None:
        p = cv.xyz(m.position)
        self._guard("object_state", self.core.update_object, self._now_s(), p, bool(m.valid) and bool(np.all(np.isfinite(p))))

    @guarded
    def _on_obstacles(self, m: ObstacleArray) -> None:
        try:
            moving = cv.moving_set_from_msg(m)
        except ValueError as exc:
            self.get_logger().error(f"obstacles rejected: {exc}", throttle_duration_sec=1.0)
            return
        self.core.update_obstacles(self._now_s(), moving)

    @guarded
    def _on_expected(self, m: CableTensions) -> None:
        self.core.update_expected(self._now_s(), bool(m.valid) and all(m.valid))

    @guarded
    def _on_setpoint(self, m: ObjectSetpoint) -> None:
        self.core.set_motion(m.mode != ObjectSetpoint.MODE_HOLD, self._now_s())

    def _on_stop(self, _req, res):
        self.get_logger().warning("stop requested: holding")
        self.core.stop("stop requested")
        self._tick(force=True)
        res.success, res.message = True, "holding"
        return res

    def _on_reset(self, _req, res):
        res.success, res.message = self.core.reset(self._now_s())
        if res.success:
            self.get_logger().info(res.message)
        else:
            self.get_logger().warning(res.message)
        self._tick(force=True)
        return res

    @guarded
    def _tick(self, force: bool = False) -> None:
        a = self.core.evaluate(self._now_s())
        changed = a.state != self._last_state or a.active_faults != self._last_faults
        if a.new_faults:
            self.get_logger().error(a.message)
        elif self._last_state == "STARTING" and a.state != "STARTING":
            self.get_logger().info(f"startup grace over: freshness checks armed (state {a.state})")
        if changed or force or self._ticks % self._diag_every == 0:
            st = SystemStatus()
            st.header.stamp = self.get_clock().now().to_msg()
            st.state = STATES.index(a.state)
            st.state_name = a.state
            st.active_faults = list(a.active_faults)
            st.message = a.message
            self.status_pub.publish(st)
        if changed or self._ticks % self._diag_every == 0:
            arr = DiagnosticArray()
            arr.header.stamp = self.get_clock().now().to_msg()
            for c in a.checks:
                arr.status.append(DiagnosticStatus(level=_LEVEL[c.level], name=f"mcss/{c.name}", message=c.message,
                                                   hardware_id="mcss",
                                                   values=[KeyValue(key=k, value=v) for k, v in c.values]))
            self.diag_pub.publish(arr)
        self._last_state, self._last_faults = a.state, a.active_faults
        self._ticks += 1


def main(args=None) -> int:
    return run_node("supervisor", SupervisorNode, SUPERVISOR_PARAMS, help_text("supervisor", __doc__, SUPERVISOR_PARAMS), args)


if __name__ == "__main__":
    raise SystemExit(main())
