"""mission: the `move_object` action (mcss_msgs/MoveObject): check, plan, execute, report.

The rules (goal acceptance, waiting for the supervisor, the start checks, completion with settling,
faults, timeouts) are :class:`mcss_control.mission.MissionMonitor`'s; this node converts messages into
its inputs and carries out what it answers: the `reset` after an earlier stop, the `plan_path` goal to
the global planner (from the object's measured position), the coordination preview of the planned path
(:func:`mcss_control.coordination.preview.preview_path`: the online coordination run ahead from the
measured joints, in a low-priority worker thread; a path it refuses is planned again with the next seed,
up to plan_attempts plans, and when none passes the goal is refused before anything moves, with the
coordinator's error code); a path whose previewed joint speeds exceed joint_speed_use of the drivers'
max_joint_speed_radps is stamped slower (times / s, so speeds x s and accelerations x s²), then published
on `global_path` (the local planner runs it at its stamps with IDWA
and the coordinator drives the arms), a `stop` before a cancel, fault or
timeout is answered, the action's feedback (phase, object position, the smallest Eq. 7 clearance so far,
the latest tensions) at feedback_rate_hz and its result (error code and message, executed length,
duration, min clearance, min/max measured tension).

Subscribes `system_status`, `object_state`, `tensions`, `obstacles`, `global_path`,
`local_planner/decision` (mcss_msgs/LocalPlannerDecision: motion started / finished / path refused) and
`robot_<k>/joint_states`; publishes `markers` (visualization_msgs/MarkerArray: obstacles, global path,
object, cables) at 2 Hz. A new goal after a stop resets the supervisor's hold itself; after a fault the
user calls `reset`.

Parameters (section mission): scenario, rig, goal_tolerance_m, settle_speed_mps, settle_timeout_s, timeout_factor,
feedback_rate_hz, supervisor_wait_s, planner_seed (default 1: the same goal gives the same plan; -1 draws a seed),
plan_attempts, joint_speed_use, max_joint_speed_radps (``/**``, the drivers'); and the online coordination's (``/**``: continuity_weight, speed_margin, min_speed_radps,
placement_load, max_joint_step_rad, joint_limit_margin_rad, level_weight), which the preview runs with.
"""
from __future__ import annotations

import functools
import time

import numpy as np
from rclpy.action import ActionClient, ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.task import Future
from rclpy.node import Node

from mcss_msgs.action import MoveObject, PlanPath
from mcss_msgs.msg import CableTensions, LocalPlannerDecision, ObjectState, ObstacleArray, SystemStatus
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from mcss_ros import conversions as cv
from mcss_control.coordination.online import OnlineParams
from mcss_control.coordination.preview import preview_path
from mcss_control.mission import MissionMonitor, MissionParams, Outcome
from mcss_core import kinematics as kin
from mcss_core.errors import ErrorCode, McssError
from mcss_core.geometry import Cylinder, Sphere
from mcss_core.graph import robot_ns
from mcss_control.node_params import MISSION_PARAMS
from mcss_core.params import dataclass_values
from mcss_ros.inbox import Inbox
from mcss_ros.node import BackgroundWorker, StartupError, declare_specs, guarded, help_text, load_world, run_node
from mcss_planning.planners import GLOBAL_ALGORITHMS

#: LocalPlannerDecision EVENT_* -> the monitor's event names
_EVENTS = {LocalPlannerDecision.EVENT_STEP: "step", LocalPlannerDecision.EVENT_STARTED: "started",
           LocalPlannerDecision.EVENT_FINISHED: "finished", LocalPlannerDecision.EVENT_PATH_REFUSED: "path_refused"}


class Mission(Node):
    def __init__(self, overrides=()):
        super().__init__("mission", parameter_overrides=list(overrides))
        v = declare_specs(self, MISSION_PARAMS)
        self.scenario = load_world(v)
        self.rig = self.scenario.rig
        try:
            params = MissionParams(**dataclass_values(MissionParams, v))
            self.online = OnlineParams(**dataclass_values(OnlineParams, v))
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        self.plan_attempts = v["plan_attempts"]
        self.control_period = v["dt_s"]  # the local planner's setpoint period: the preview's
        self.joint_speed_cap, self.joint_speed_use = v["max_joint_speed_radps"], v["joint_speed_use"]
        rate = v["feedback_rate_hz"]
        self.seed = v["planner_seed"]
        self.period = 1.0 / rate
        self.n = self.rig.n_robots
        self.monitor = MissionMonitor(self.scenario, params, tuple(GLOBAL_ALGORITHMS))
        self.static_shapes = list(self.scenario.static_obstacles)
        self.dynamic_msgs = []
        self.path_pts = None
        group = ReentrantCallbackGroup()
        self.create_subscription(SystemStatus, "system_status", self._on_status, cv.qos("system_status"), callback_group=group)
        # the sensor streams are Inboxes (mcss_ros.inbox), taken at the 20 Hz sample of a running goal and
        # when a goal starts: at rest they wake nobody (issue 15); tensions keep 1 s so the run's min/max
        # see every reading
        self.inputs = [(Inbox(self, ObjectState, "object_state", cv.qos("object_state"), depth=1), self._on_object),
                       (Inbox(self, CableTensions, "tensions", cv.qos("tensions"), depth=64), self._on_tensions),
                       (Inbox(self, ObstacleArray, "obstacles", cv.qos("obstacles"), depth=1), self._on_obstacles)]
        self.create_subscription(Path, "global_path", self._on_path, cv.qos("global_path"), callback_group=group)
        self.create_subscription(LocalPlannerDecision, "local_planner/decision", self._on_decision,
                                 cv.qos("local_planner/decision"), callback_group=group)
        for k in range(1, self.n + 1):
            ns = robot_ns(k)
            self.inputs.append((Inbox(self, JointState, f"{ns}/joint_states", cv.qos(f"{ns}/joint_states"), depth=1),
                                functools.partial(self._on_joints, k - 1)))
        self.marker_pub = self.create_publisher(MarkerArray, "markers", cv.qos("markers"))
        self.path_pub = self.create_publisher(Path, "global_path", cv.qos("global_path"))
        self.worker = BackgroundWorker(self, "mission-preview")  # the coordination preview, at low priority
        self.plan_client = ActionClient(self, PlanPath, "plan_path", callback_group=group)
        self.stop_client = self.create_client(Trigger, "stop", callback_group=group)
        self.reset_client = self.create_client(Trigger, "reset", callback_group=group)
        self.server = ActionServer(self, MoveObject, "move_object", execute_callback=self._execute,
                                   goal_callback=lambda _g: GoalResponse.ACCEPT,
                                   cancel_callback=lambda _g: CancelResponse.ACCEPT, callback_group=group)
        self.sample_timer = self.create_timer(0.05, self._sample, callback_group=group)
        self.sample_timer.cancel()  # runs while a goal does
        self._marker_calls = 0
        self.create_timer(0.5, self._markers, callback_group=group)
        self.get_logger().info("ready: action move_object")

    def close(self) -> None:
        self.worker.stop()

    # -- inputs: messages to the monitor --
    @guarded
    def _on_status(self, m: SystemStatus) -> None:
        self.monitor.update_status(m.state_name, list(m.active_faults))

    @guarded
    def _on_object(self, m: ObjectState) -> None:
        self.monitor.update_object(cv.xyz(m.position), cv.xyz(m.velocity), bool(m.valid))

    @guarded
    def _on_tensions(self, m: CableTensions) -> None:
        self.monitor.update_tensions(list(m.tensions_n), list(m.valid))

    @guarded
    def _on_obstacles(self, m: ObstacleArray) -> None:
        try:
            moving = cv.moving_set_from_msg(m)
        except ValueError as exc:
            self.get_logger().error(f"obstacles rejected: {exc}", throttle_duration_sec=1.0)
            return
        self.dynamic_msgs = list(m.obstacles)
        self.monitor.update_obstacles(moving)

    @guarded
    def _on_joints(self, i: int, m: JointState) -> None:
        try:
            self.monitor.update_joints(i, cv.joint_positions(m))
        except ValueError:
            pass

    @guarded
    def _on_path(self, m: Path) -> None:
        pts, _ = cv.path_from_msg(m)
        self.path_pts = pts

    @guarded
    def _on_decision(self, m: LocalPlannerDecision) -> None:
        event = _EVENTS.get(m.event)
        if event is not None:
            self.monitor.on_decision(event, m.reason)

    def _take_inputs(self) -> None:
        for box, handler in self.inputs:
            for m, _t in box.take():
                handler(m)

    @guarded
    def _sample(self) -> None:
        self._take_inputs()
        self.monitor.sample()

    # -- helpers --
    async def _sleep(self, seconds: float) -> None:
        """Yield to the executor for ``seconds`` (a one-shot timer completes a future)."""
        fut = Future()

        def done():
            timer.cancel()
            if not fut.done():
                fut.set_result(None)

        timer = self.create_timer(seconds, done)
        await fut
        self.destroy_timer(timer)

    async def _wait(self, future, timeout_s: float):
        """The future's result, or None after timeout_s."""
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                return None
            await self._sleep(0.02)
        return future.result()

    async def _trigger(self, client, what: str) -> tuple:
        if not client.service_is_ready():
            return False, f"service {what} not available"
        res = await self._wait(client.call_async(Trigger.Request()), 5.0)
        if res is None:
            return False, f"service {what} timed out"
        return bool(res.success), str(res.message)

    def _result(self, goal_handle, outcome: Outcome) -> MoveObject.Result:
        res = MoveObject.Result()
        res.error_code, res.error_msg = int(outcome.code), outcome.message
        for name, value in self.monitor.result_fields(time.monotonic()).items():
            setattr(res, name, value)
        text = f"move_object: {outcome.code.name}: {outcome.message}"
        if outcome.how == "succeed":  # (rclpy refuses two severities from one call site)
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        if goal_handle.is_active:
            getattr(goal_handle, {"abort": "abort", "succeed": "succeed", "canceled": "canceled"}[outcome.how])()
        return res

    def _feedback(self, goal_handle, phase: str) -> None:
        fb = MoveObject.Feedback()
        fb.phase = phase
        f = self.monitor.feedback_fields()
        if f["position_m"] is not None:
            fb.position = cv.point(f["position_m"])
        fb.min_clearance_m = f["min_clearance_m"]
        fb.tensions_n = f["tensions_n"]
        goal_handle.publish_feedback(fb)

    # -- the action --
    async def _execute(self, goal_handle):
        g = goal_handle.request
        refused = self.monitor.begin(cv.xyz(g.goal), g.planner_id, g.speed_limit_mps)
        if refused is not None and refused.code == ErrorCode.BUSY:
            return self._result(goal_handle, refused)  # the running goal keeps the mission
        self._take_inputs()
        self.sample_timer.reset()
        try:
            if refused is not None:
                return self._result(goal_handle, refused)
            return await self._run(goal_handle)
        except Exception as exc:  # never let an exception escape the callback
            self.get_logger().error(f"move_object internal error: {type(exc).__name__}: {exc}")
            return self._result(goal_handle, Outcome(ErrorCode.UNKNOWN, f"internal error: {type(exc).__name__}: {exc}"))
        finally:
            self.sample_timer.cancel()
            self.monitor.end()

    async def _run(self, goal_handle):
        next_fb = 0.0
        while True:  # the supervisor gate (waits while it is absent or STARTING)
            gate = self.monitor.supervisor_gate(time.monotonic())
            if gate is None:
                break
            if gate.how != "wait":
                return self._result(goal_handle, gate)
            if goal_handle.is_cancel_requested:
                return self._result(goal_handle, Outcome(ErrorCode.CANCELED, "canceled while waiting for the "
                                                         "supervisor", "canceled"))
            if time.monotonic() >= next_fb:
                self._feedback(goal_handle, "waiting_for_supervisor")
                next_fb = time.monotonic() + 1.0
            await self._sleep(0.1)
        try:
            start, goal = self.monitor.check_start()  # the measured start, workspace, obstacles, configuration
        except McssError as exc:
            return self._result(goal_handle, Outcome(exc.code, exc.message))
        if self.monitor.needs_reset:
            ok, msg = await self._trigger(self.reset_client, "reset")
            if not ok:
                return self._result(goal_handle, Outcome(ErrorCode.HARDWARE_FAULT,
                                                         f"reset after the last stop failed: {msg}"))
        # ---- planning
        self._feedback(goal_handle, "planning")
        if not self.plan_client.server_is_ready():
            return self._result(goal_handle, Outcome(ErrorCode.UNKNOWN, "global planner (action plan_path) not "
                                                     "available"))
        refusals = []
        for attempt in range(self.plan_attempts):
            seed = self.seed + attempt if self.seed >= 0 else -1
            plan = await self._plan(goal_handle, start, goal, seed)
            if isinstance(plan, Outcome):
                return self._result(goal_handle, plan)
            self._feedback(goal_handle, "planning")
            q0 = self.monitor.measured_joints()
            if q0 is None:
                return self._result(goal_handle, Outcome(ErrorCode.HARDWARE_FAULT, "no joint states from every robot"))
            pts, ts = cv.path_from_msg(plan.path)
            preview = await self.worker.submit(functools.partial(preview_path, self.rig, self.online, q0, pts, ts,
                                                                 self.control_period))
            if goal_handle.is_cancel_requested:
                return self._result(goal_handle, Outcome(ErrorCode.CANCELED, "canceled while planning", "canceled"))
            if preview.feasible:
                self.get_logger().info(f"plan (seed {seed}) {preview.describe()} ({preview.solve_time_s:.2f} s)")
                break
            refusals.append(f"plan {attempt + 1} (seed {seed}): {preview.describe()}")
            self.get_logger().warning(f"path refused by the coordination preview: {refusals[-1]}")
        else:
            return self._result(goal_handle, Outcome(
                preview.error_code, f"refused before moving: no planned path can be coordinated "
                f"({self.plan_attempts} tried); " + "; ".join(refusals)))
        scale = preview.speed_scale(self.joint_speed_cap, self.joint_speed_use)
        if scale < 1.0:  # the arms cannot follow the planned time law: the same poses, later
            self.get_logger().info(f"time law slowed to {scale:.3f} of the plan's: joint speeds up to "
                                   f"{preview.max_joint_speed_radps:.2f} rad/s at full speed, cap "
                                   f"{self.joint_speed_cap} rad/s x use {self.joint_speed_use}")
            plan.path = cv.path_msg(pts, ts / scale, plan.path.header.stamp)
        self.path_pub.publish(plan.path)
        planned_duration = cv.stamp_s(plan.path.poses[-1].header.stamp) - cv.stamp_s(plan.path.header.stamp)
        # ---- executing
        self.monitor.start_execution(planned_duration, time.monotonic())
        while True:
            await self._sleep(self.period)
            self._feedback(goal_handle, self.monitor.phase)
            outcome = self.monitor.poll(time.monotonic(), goal_handle.is_cancel_requested)
            if outcome is None:
                continue
            if outcome.stop_first:
                return await self._stop_and_wait(goal_handle, outcome)
            return self._result(goal_handle, outcome)

    async def _plan(self, goal_handle, start, goal, seed: int):
        """The plan_path result for (start, goal) with ``seed`` (not executed: the mission publishes the
        path once the preview passed), or the Outcome that ends the goal (cancel, planner error)."""
        pg = PlanPath.Goal()
        pg.start, pg.goal, pg.planner_id, pg.seed, pg.execute = (cv.point(start), cv.point(goal),
                                                                 goal_handle.request.planner_id, seed, False)
        handle = await self._wait(self.plan_client.send_goal_async(pg), 10.0)
        if handle is None or not handle.accepted:
            return Outcome(ErrorCode.UNKNOWN, "plan_path goal not accepted")
        fut = handle.get_result_async()
        while not fut.done():
            if goal_handle.is_cancel_requested:
                handle.cancel_goal_async()
                await self._wait(fut, 10.0)
                return Outcome(ErrorCode.CANCELED, "canceled while planning", "canceled")
            await self._sleep(0.05)
        plan = fut.result().result
        if plan.error_code != int(ErrorCode.NONE):
            return Outcome(ErrorCode(plan.error_code), f"planning: {plan.error_msg}")
        return plan

    async def _stop_and_wait(self, goal_handle, outcome: Outcome):
        finished_before = self.monitor.finished_events()
        ok, why = await self._trigger(self.stop_client, "stop")
        msg = outcome.message if ok else f"{outcome.message} (stop failed: {why})"
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline:  # until the local planner reports the reference at rest
            self._feedback(goal_handle, "holding")
            if self.monitor.held_confirmed(finished_before):
                break
            await self._sleep(self.period)
        else:
            msg += " (the local planner did not confirm the hold)"
        return self._result(goal_handle, Outcome(outcome.code, msg, outcome.how))

    # -- RViz --
    @guarded
    def _markers(self) -> None:
        self._marker_calls += 1
        if not self.monitor.busy and self._marker_calls % 10:
            return  # at rest every 5 s (RViz keeps markers), 2 Hz during a goal
        if not self.monitor.busy:
            self._take_inputs()
        arr = MarkerArray()
        stamp = self.get_clock().now().to_msg()

        def marker(mid, ns, mtype, rgba):
            m = Marker()
            m.header.frame_id, m.header.stamp = "world", stamp
            m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
            m.pose.orientation.w = 1.0
            m.color.r, m.color.g, m.color.b, m.color.a = rgba
            return m

        def solid(mid, ns, shape, rgba):
            if isinstance(shape, Sphere):
                m = marker(mid, ns, Marker.SPHERE, rgba)
                m.pose.position = cv.point(shape.center_m)
                m.scale.x = m.scale.y = m.scale.z = 2.0 * shape.radius_m
            elif isinstance(shape, Cylinder):
                m = marker(mid, ns, Marker.CYLINDER, rgba)
                c = np.asarray(shape.base_center_m) + [0.0, 0.0, shape.height_m / 2.0]
                m.pose.position = cv.point(c)
                m.scale.x = m.scale.y = 2.0 * shape.radius_m
                m.scale.z = shape.height_m
            else:
                m = marker(mid, ns, Marker.CUBE, rgba)
                m.pose.position = cv.point(shape.center_m)
                m.scale.x, m.scale.y, m.scale.z = (float(s) for s in shape.size_m)
            return m

        for i, s in enumerate(self.static_shapes):
            arr.markers.append(solid(i, "static_obstacles", s, (0.5, 0.5, 0.5, 0.8)))
        dyn = list(self.dynamic_msgs)
        mon = self.monitor
        H, q, path = mon.feedback_fields()["position_m"], mon.q.copy(), self.path_pts
        for i, o in enumerate(dyn):
            try:
                arr.markers.append(solid(i, "moving_obstacles", cv.msg_to_shape(o), (0.9, 0.5, 0.1, 0.9)))
            except ValueError:
                pass
        if path is not None and len(path) > 1:
            m = marker(0, "global_path", Marker.LINE_STRIP, (0.1, 0.4, 1.0, 1.0))
            m.scale.x = 0.03
            m.points = [cv.point(p) for p in path]
            arr.markers.append(m)
        if H is not None:
            body = self.rig.object
            m = marker(0, "object", Marker.CYLINDER if body.shape == "cylinder" else Marker.SPHERE, (0.9, 0.1, 0.1, 1.0))
            m.pose.position = cv.point(H)
            m.scale.x = m.scale.y = 2.0 * body.radius_m
            m.scale.z = body.height_m if body.shape == "cylinder" else 2.0 * body.radius_m
            arr.markers.append(m)
            if np.all(np.isfinite(q)):
                P = kin.forward_kinematics_rig(self.rig, q)
                A = H + self.rig.attachment_offsets_m
                m = marker(0, "cables", Marker.LINE_LIST, (0.1, 0.1, 0.1, 1.0))
                m.scale.x = 2.0 * self.rig.cable.radius_m
                for k in range(self.n):
                    m.points += [cv.point(P[k]), cv.point(A[k])]
                arr.markers.append(m)
        self.marker_pub.publish(arr)


def main(args=None) -> int:
    return run_node("mission", Mission, MISSION_PARAMS, help_text("mission", __doc__, MISSION_PARAMS), args)


if __name__ == "__main__":
    raise SystemExit(main())
