"""supervisor: watches tensions, sensor freshness, robot separation and clearance; faults and hold.

Subscribes `tensions` (mcss_msgs/CableTensions), `robot_<k>/joint_states`, `robot_<k>/motion_link` (mcss_msgs/LinkStatus), `object_state`, `obstacles`,
`object_setpoint` (motion or not), `expected_tensions` (invalid = the coordinator could not solve), all
as :class:`mcss_ros.inbox.Inbox` es: at rate_hz a tick thread takes every queued message (in arrival
order, with its DDS receive time) and runs :class:`mcss_control.supervision.Supervisor`
(checks and fault names in that module) and publishes `system_status` (mcss_msgs/SystemStatus,
transient local: state, active faults by name, message) and `/diagnostics`
(diagnostic_msgs/DiagnosticArray, one status per check). A fault or a `stop` puts the system in
FAULT / HOLDING: the local planner brakes and drops its motion, the mission aborts. Services `stop` and
`reset` (std_srvs/Trigger); reset succeeds only when every check passes.

Stream windows: :class:`mcss_core.freshness.StreamWindows` from the device stream rates (``/**``) and
the local planner's dt_s. Parameters (section supervisor): scenario, rig, rate_hz, startup_grace_s, max_evaluation_gap_s,
tension_debounce, check_clearance, clearance_tolerance_m, stuck_window, noise_window, noise_limit_n,
rest_joint_tolerance_rad, max_link_loss, max_link_delay_s, link_debounce.
"""
from __future__ import annotations

import functools
import math
import threading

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
from mcss_core.freshness import StreamWindows
from mcss_ros.inbox import Inbox
from mcss_ros.node import StartupError, Ticker, declare_specs, help_text, load_world, run_node

_LEVEL = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR,
          "STALE": DiagnosticStatus.STALE}


class SupervisorNode(Node):
    def __init__(self, overrides=()):
        super().__init__("supervisor", parameter_overrides=list(overrides))
        v = declare_specs(self, SUPERVISOR_PARAMS)
        self.scenario = load_world(v)
        self.rig = self.scenario.rig
        try:
            windows = StreamWindows.from_rates(v, v["dt_s"])
            params = SupervisorParams(windows=windows, **dataclass_values(SupervisorParams, v))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        rate = v["rate_hz"]
        static = World(self.scenario).static
        self.lock = threading.Lock()
        self.core = Supervisor(self.rig, static, params, start_s=self._now_s(),
                               watch_obstacles=bool(self.scenario.dynamic_obstacles), period_s=1.0 / rate)
        self.status_pub = self.create_publisher(SystemStatus, "system_status", cv.qos("system_status"))
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", cv.qos("/diagnostics"))
        # every input is an Inbox (mcss_ros.inbox): taken at the tick with its DDS receive time, so the
        # streams wake nobody and a late tick still sees when each message arrived; depth = 1 s of stream
        n = self.rig.n_robots
        self.inputs = [(Inbox(self, CableTensions, "tensions", cv.qos("tensions"), depth=64), self._on_tensions)]
        for k in range(1, n + 1):
            ns = robot_ns(k)
            self.inputs.append((Inbox(self, JointState, f"{ns}/joint_states", cv.qos(f"{ns}/joint_states"), depth=32),
                                functools.partial(self._on_joints, k - 1)))
            self.inputs.append((Inbox(self, LinkStatus, f"{ns}/motion_link", cv.qos(f"{ns}/motion_link"), depth=8),
                                functools.partial(self._on_link, k - 1)))
        self.inputs += [(Inbox(self, ObjectState, "object_state", cv.qos("object_state"), depth=32), self._on_object),
                        (Inbox(self, ObstacleArray, "obstacles", cv.qos("obstacles"), depth=8), self._on_obstacles),
                        (Inbox(self, ObjectSetpoint, "object_setpoint", cv.qos("object_setpoint"), depth=32),
                         self._on_setpoint),
                        (Inbox(self, CableTensions, "expected_tensions", cv.qos("expected_tensions"), depth=64),
                         self._on_expected)]
        self.create_service(Trigger, "stop", self._on_stop)
        self.create_service(Trigger, "reset", self._on_reset)
        self._last_state = None
        self._last_faults = None
        self._diag_every = max(1, int(round(rate)))  # /diagnostics at 1 Hz and on every change
        self._ticks = 0
        self.ticker = Ticker(1.0 / rate, self._tick, name="supervisor-tick", on_error=self._tick_error).start()
        self.get_logger().info(f"ready: supervising {self.rig.n_robots} robots at {rate:g} Hz; windows "
                               + ", ".join(f"{k} {w:.2f} s" for k, w in windows.as_dict().items()))

    def close(self) -> None:
        self.ticker.stop()

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _tick_error(self, exc: BaseException) -> None:
        self.get_logger().error(f"tick: {type(exc).__name__}: {exc}", throttle_duration_sec=1.0)

    def _take_inputs(self) -> None:
        """Every queued message of every input, applied in the order they arrived."""
        got = []
        for box, handler in self.inputs:
            got += [(t, i, handler, m) for i, (m, t) in enumerate(box.take())]
        got.sort(key=lambda e: (e[0], e[1]))
        for t, _i, handler, m in got:
            try:
                handler(m, t)
            except ValueError as exc:
                self.get_logger().error(f"{handler.__name__ if hasattr(handler, '__name__') else 'input'} "
                                        f"rejected: {exc}", throttle_duration_sec=1.0)

    def _on_tensions(self, m: CableTensions, t: float) -> None:
        self.core.update_tensions(t, list(m.tensions_n), list(m.valid))

    def _on_joints(self, i: int, m: JointState, t: float) -> None:
        self.core.update_joints(i, t, list(m.position))

    def _on_link(self, i: int, m: LinkStatus, t: float) -> None:
        self.core.update_link(i, t, m.loss_fraction, m.delay_s)

    def _on_object(self, m: ObjectState, t: float) -> None:
        p = cv.xyz(m.position)
        o = m.orientation
        q = (o.w, o.x, o.y, o.z)
        if not (all(math.isfinite(v) for v in q) and abs(math.sqrt(sum(v * v for v in q)) - 1.0) < 1e-3):
            q = None  # no usable orientation (an all-zero default from an old publisher): upright
        self.core.update_object(t, p, bool(m.valid) and bool(np.all(np.isfinite(p))), q)

    def _on_obstacles(self, m: ObstacleArray, t: float) -> None:
        self.core.update_obstacles(t, cv.moving_set_from_msg(m))

    def _on_expected(self, m: CableTensions, t: float) -> None:
        self.core.update_expected(t, bool(m.valid) and all(m.valid))

    def _on_setpoint(self, m: ObjectSetpoint, t: float) -> None:
        self.core.set_motion(m.mode != ObjectSetpoint.MODE_HOLD, t)

    def _on_stop(self, _req, res):
        self.get_logger().warning("stop requested: holding")
        with self.lock:
            self.core.stop("stop requested")
        self._tick(force=True)
        res.success, res.message = True, "holding"
        return res

    def _on_reset(self, _req, res):
        with self.lock:
            self._take_inputs()
            res.success, res.message = self.core.reset(self._now_s())
        if res.success:
            self.get_logger().info(res.message)
        else:
            self.get_logger().warning(res.message)
        self._tick(force=True)
        return res

    def _tick(self, force: bool = False) -> None:
        with self.lock:  # the tick thread and the services
            self._tick_locked(force)

    def _tick_locked(self, force: bool) -> None:
        self._take_inputs()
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
