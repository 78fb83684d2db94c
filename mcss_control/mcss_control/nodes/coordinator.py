"""coordinator: object setpoint → per-robot joint commands and expected tensions (spec §8, §2.2, §2.4).

Subscribes `object_setpoint` (mcss_msgs/ObjectSetpoint) and `robot_<k>/joint_states`; for each
setpoint of a motion solves the robot ends with :class:`mcss_control.coordination.online.OnlineCoordinator` (least
tension variance with continuity, IK nearest the previous joints, tensions from equilibrium with the
setpoint's acceleration) and publishes `robot_<k>/joint_command` (sensor_msgs/JointState: position =
target angles, velocity = max joint speeds) and `expected_tensions` (mcss_msgs/CableTensions). An
setpoint's joint targets are sent as the straight-line interpolation from the previous targets over
the control period at command_rate_hz (:class:`mcss_control.coordination.interpolation.CommandInterpolator`). An
infeasible setpoint sends no command (the arms keep their last target) and publishes the expected
tensions invalid with the reason logged. A motion (first non-HOLD setpoint after a HOLD) starts from
the measured joints. Watchdog: no setpoint for setpoint_timeout_s while moving → every arm is
commanded to its measured joints (hold).

Service `solve_configuration` (mcss_msgs/SolveConfiguration), solved in a worker thread at nice
+10 (:class:`mcss_ros.node.BackgroundWorker`) while the executor keeps serving setpoints: the quasi-static configuration at a
point (:func:`mcss_control.coordination.solve_configuration` against the static obstacles): feasible
or not, the error code and reason, ends, joints, tensions.

Parameters (section coordinator): scenario, rig, setpoint_timeout_s, command_rate_hz; and the online
coordination's, in ``/**`` because the mission previews every planned path with them: continuity_weight,
speed_margin, min_speed_radps, placement_load, max_joint_step_rad, joint_limit_margin_rad, level_weight.
"""
from __future__ import annotations

import threading

import numpy as np
from rclpy.node import Node

from mcss_msgs.msg import CableTensions, ObjectSetpoint
from mcss_msgs.srv import SolveConfiguration
from sensor_msgs.msg import JointState

from mcss_ros import conversions as cv
from mcss_control.coordination import solve_configuration
from mcss_control.coordination.interpolation import CommandInterpolator
from mcss_control.coordination.online import OnlineCoordinator, OnlineParams
from mcss_core.errors import ErrorCode
from mcss_core.world import World
from mcss_core.graph import robot_ns
from mcss_control.node_params import COORDINATOR_PARAMS
from mcss_core.params import dataclass_values
from mcss_ros.inbox import Inbox
from mcss_ros.node import BackgroundWorker, StartupError, Ticker, declare_specs, guarded, help_text, load_world, run_node


class Coordinator(Node):
    def __init__(self, overrides=()):
        super().__init__("coordinator", parameter_overrides=list(overrides))
        v = declare_specs(self, COORDINATOR_PARAMS)
        self.scenario = load_world(v)
        self.rig = self.scenario.rig
        try:
            self.core = OnlineCoordinator(self.rig, OnlineParams(**dataclass_values(OnlineParams, v)))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.timeout = v["setpoint_timeout_s"]
        rate = v["command_rate_hz"]
        self.interp = CommandInterpolator()
        self.speeds = None
        self.n = self.rig.n_robots
        self.q_meas = np.full((self.n, 3), np.nan)
        self.static = World(self.scenario).static
        self.moving = False
        self.last_setpoint_s = None
        self.last_t_rel = None
        self.n_infeasible = 0
        self.cmd_pubs = []
        for k in range(1, self.n + 1):
            ns = robot_ns(k)
            self.cmd_pubs.append(self.create_publisher(JointState, f"{ns}/joint_command", cv.qos(f"{ns}/joint_command")))
        # the measured joints are read when needed (a motion starts, a hold): Inboxes, newest only
        self.joint_boxes = [Inbox(self, JointState, f"{robot_ns(k)}/joint_states",
                                  cv.qos(f"{robot_ns(k)}/joint_states"), depth=1) for k in range(1, self.n + 1)]
        self.exp_pub = self.create_publisher(CableTensions, "expected_tensions", cv.qos("expected_tensions"))
        self.create_subscription(ObjectSetpoint, "object_setpoint", self._on_setpoint, cv.qos("object_setpoint"))
        self.worker = BackgroundWorker(self, "coordinator-solve")  # the heavy configuration solves, at low priority
        self.create_service(SolveConfiguration, "solve_configuration", self._on_solve)
        self.lock = threading.Lock()
        # joint targets at command_rate_hz and the setpoint watchdog, only while a segment plays or a
        # motion is on (at rest the cards hold their last target: nothing to send)
        self.ticker = Ticker(1.0 / rate, self._command_tick, name="coordinator-command", on_error=self._tick_error,
                             paused=True).start()
        self.get_logger().info(f"ready: {self.n} robots, service solve_configuration")

    def close(self) -> None:
        self.ticker.stop()
        self.worker.stop()

    def _tick_error(self, exc: BaseException) -> None:
        self.get_logger().error(f"command: {type(exc).__name__}: {exc}", throttle_duration_sec=1.0)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _read_joints(self) -> None:
        """The newest joint states of every robot into q_meas."""
        for i, box in enumerate(self.joint_boxes):
            got = box.latest()
            if got is None:
                continue
            try:
                self.q_meas[i] = cv.joint_positions(got[0])
            except ValueError as exc:
                self.get_logger().error(f"robot_{i + 1}/joint_states rejected: {exc}", throttle_duration_sec=1.0)

    def _send(self, joints, speeds) -> None:
        stamp = self.get_clock().now().to_msg()
        for k in range(self.n):
            self.cmd_pubs[k].publish(cv.joint_command_msg(k + 1, joints[k], speeds[k], stamp))

    def _hold(self, why: str) -> None:
        self.interp.stop()
        self._read_joints()
        if np.all(np.isfinite(self.q_meas)):
            self._send(self.q_meas, np.zeros((self.n, 3)))
            self.core.seed_from_joints(self.q_meas)
        self.get_logger().warning(f"hold at the measured joints: {why}")

    @guarded
    def _on_setpoint(self, sp: ObjectSetpoint) -> None:
        with self.lock:
            self._setpoint(sp)
        if self.interp.active or self.moving:
            self.ticker.resume()

    def _setpoint(self, sp: ObjectSetpoint) -> None:
        hold = sp.mode == ObjectSetpoint.MODE_HOLD
        if hold and not self.moving:
            return  # repeated HOLD at rest: nothing to do
        if not self.moving:
            self._read_joints()
            if not np.all(np.isfinite(self.q_meas)):
                self.get_logger().error("setpoint ignored: no joint states from every robot yet")
                return
            self.core.seed_from_joints(self.q_meas)  # a motion starts where the arms are
            self.moving = True
            self.last_t_rel = None
        dt = 0.1 if self.last_t_rel is None else max(1e-3, sp.time_from_start_s - self.last_t_rel)
        self.last_t_rel = sp.time_from_start_s
        self.last_setpoint_s = self._now_s()
        q_prev = self.core.joints_rad.copy()
        sol = self.core.solve(cv.xyz(sp.position), cv.xyz(sp.acceleration), dt)
        stamp = self.get_clock().now().to_msg()
        self.exp_pub.publish(cv.cable_tensions_msg(sol.tensions_n, [sol.feasible] * self.n, self.rig.tension_limits_n, stamp))
        if sol.feasible:  # from the last target to this one over Δt, at the command rate
            self.speeds = sol.max_speeds_radps
            self.interp.start(q_prev, sol.joints_rad, self._now_s(), dt)
            self._command()
        else:
            self.n_infeasible += 1
            self.get_logger().error(f"setpoint infeasible ({sol.error_code.name}): {sol.reason}; arms keep "
                                    f"their last target", throttle_duration_sec=1.0)
        if hold and float(np.linalg.norm(cv.xyz(sp.velocity))) == 0.0:
            self.moving = False  # the reference is at rest: the motion ended (the last segment still plays)

    def _command(self) -> None:
        q = self.interp.target(self._now_s())
        if q is not None:
            self._send(q, self.speeds)

    def _command_tick(self) -> None:  # ticker thread
        with self.lock:
            now = self._now_s()
            if self.moving and self.last_setpoint_s is not None and now - self.last_setpoint_s > self.timeout:
                self.moving = False
                self._hold(f"no object_setpoint for {self.timeout} s while moving")
            self._command()
            if not self.moving and self.interp.finished(now):  # the last target is sent: rest
                self.interp.stop()
                self.ticker.pause()

    async def _on_solve(self, req: SolveConfiguration.Request, res: SolveConfiguration.Response):
        position, acceleration = cv.xyz(req.object_position), cv.xyz(req.object_acceleration)
        r = await self.worker.submit(lambda: solve_configuration(
            self.rig, position, acceleration, obstacles=self.static if self.static.n_obstacles else None))
        res.feasible = bool(r.feasible)
        res.error_code = int(r.error_code)
        res.reason = str(r.reason)
        ends = np.asarray(r.ends_m, dtype=float)
        res.robot_ends = [cv.point(p) for p in ends] if np.all(np.isfinite(ends)) else []
        res.joint_angles_rad = [float(v) for v in np.asarray(r.joints_rad, dtype=float).reshape(-1)]
        res.tensions_n = [float(v) for v in np.asarray(r.tensions_n, dtype=float)]
        return res


def main(args=None) -> int:
    return run_node("coordinator", Coordinator, COORDINATOR_PARAMS, help_text("coordinator", __doc__, COORDINATOR_PARAMS), args)


if __name__ == "__main__":
    raise SystemExit(main())
