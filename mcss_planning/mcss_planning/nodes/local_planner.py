"""local_planner: follows the global path with IDWA among the tracked moving obstacles (spec §6.5).

Each new `global_path` (nav_msgs/Path, transient local; a path whose stamp is newer than the last one
run) starts a motion from the path's start. A path is never run faster than its stamps: when they span
longer than this node's time law (v_nom, a_max) along the path, the motion runs at that ratio s of the
speeds and s² of a_max (:func:`mcss_planning.executor.schedule_scale`, :meth:`IdwaParams.slowed`): the
mission stamps a path slower when the arms cannot follow it at full speed. A timer at the control rate 1/dt_s steps
:class:`mcss_planning.executor.PathFollower` once and publishes `object_setpoint`
(mcss_msgs/ObjectSetpoint: reference position, velocity, acceleration = Δv/Δt, time since the start,
mode TRACK / AVOID / REJOIN / HOLD) and `local_planner/decision` (mcss_msgs/LocalPlannerDecision: one per
step with the IDWA decision, the chosen candidate's critic scores, the tracked obstacles, the stamp of the
obstacle message used and the step time; one per event: motion started, finished with its reason, path
refused with why).

Perception: the latest `obstacles` message (mcss_msgs/ObstacleArray from the obstacle tracker), limited
to the obstacles whose surface is within R_sense of the reference (spec §3.4, §6.1), predicted at
constant velocity from their stamps. `system_status` HOLDING or FAULT brakes the reference to rest at
a_max (mode HOLD) and drops the motion. When the motion ends (reached / timeout / stuck / held) the
node publishes a HOLD setpoint at the final reference and the outcome in the evaluation (a reference
still moving when it comes within ε_goal is first braked to rest at a_max), then repeats
the HOLD setpoint at 1 Hz. `object_state` is used to refuse a path whose start is far from the object.
A path stamped before this node started (the latched path of an earlier run) is never run.

Parameters (section local_planner): dt_s, cycle_s, v_max_mps, a_max_mps2, v_nom_mps,
sensing_radius_m, goal_tolerance_m, start_tolerance_m, mode ("idwa" | "track_only"),
moving_obstacle_margin_m (default 0.03 m: the tracked moving obstacles are grown by it for IDWA, because
the physical payload lags the reference by up to ~0.1 m along the path and a few cm across it; one demo
run came 2 cm inside the 5 cm safety margin of S1 without it and the supervisor stopped it).
"""
from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node
from rclpy.time import Time

from mcss_msgs.msg import LocalPlannerDecision, ObjectSetpoint, ObjectState, ObstacleArray, SystemStatus
from nav_msgs.msg import Path

from mcss_core.geometry import ObstacleSet, inflated, point_distances
from mcss_ros import conversions as cv
from mcss_planning.conversions import predicted_from_msg
from mcss_planning.executor import PathFollower, schedule_scale
from mcss_planning.idwa import MODE_AVOID, MODE_REJOIN, MODE_TRACK, GlobalPath, IdwaParams, LocalWorld
from mcss_core.params import dataclass_values
from mcss_planning.node_params import LOCAL_PLANNER_MODES, LOCAL_PLANNER_PARAMS
from mcss_ros.inbox import Inbox
from mcss_ros.node import StartupError, declare_specs, guarded, help_text, load_world, run_node
from mcss_planning.tracking import PredictedObstacles

_MODE_CODE = {MODE_TRACK: ObjectSetpoint.MODE_TRACK, MODE_AVOID: ObjectSetpoint.MODE_AVOID,
              MODE_REJOIN: ObjectSetpoint.MODE_REJOIN}
_HOLD_STATES = (SystemStatus.STATE_HOLDING, SystemStatus.STATE_FAULT)


class LocalPlanner(Node):
    def __init__(self, overrides=()):
        super().__init__("local_planner", parameter_overrides=list(overrides))
        v = declare_specs(self, LOCAL_PLANNER_PARAMS)
        self.scenario = load_world(v)
        self.start_tolerance = v["start_tolerance_m"]
        self.mode = v["mode"]
        self.moving_margin = v["moving_obstacle_margin_m"]
        if self.mode not in LOCAL_PLANNER_MODES:
            raise StartupError(f"parameter mode: expected one of {', '.join(LOCAL_PLANNER_MODES)}, got {self.mode!r}")
        try:
            self.params = IdwaParams(**dataclass_values(IdwaParams, v))
        except ValueError as exc:
            raise StartupError(f"IDWA parameters: {exc}") from None
        self.world = LocalWorld.from_scenario(self.scenario)
        self.follower = None
        self.t0_s = 0.0
        self.last_path_stamp = self._now_s()  # a latched path from before this start is not run again
        self.last_obstacles: ObstacleArray = None
        self.object_position = None
        self.holding = False
        self.status_state = SystemStatus.STATE_IDLE
        self.hold_ref = None  # (position, velocity) while braking
        self.finishing = None  # why the braking reference ends the motion ('reached'; None = a hold)
        self.final_setpoint = None
        self._prev_v = np.zeros(3)
        self._last_tick = None
        self._idle_ticks = 0
        self.sp_pub = self.create_publisher(ObjectSetpoint, "object_setpoint", cv.qos("object_setpoint"))
        self.ev_pub = self.create_publisher(LocalPlannerDecision, "local_planner/decision",
                                            cv.qos("local_planner/decision"))
        self.create_subscription(Path, "global_path", self._on_path, cv.qos("global_path"))
        # the tracker streams are read at the tick (Inboxes: newest only, no wake-up per message)
        self.obstacle_box = Inbox(self, ObstacleArray, "obstacles", cv.qos("obstacles"), depth=1)
        self.object_box = Inbox(self, ObjectState, "object_state", cv.qos("object_state"), depth=1)
        self.create_subscription(SystemStatus, "system_status", self._on_status, cv.qos("system_status"))
        self.timer = self.create_timer(self.params.dt_s, self._tick)
        self.get_logger().info(f"ready: {self.mode} at {1.0 / self.params.dt_s:.1f} Hz on {self.scenario.name}")

    # -- inputs --
    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _take_inputs(self) -> None:
        """The newest obstacle list and object state, if new ones came."""
        got = self.obstacle_box.latest()
        if got is not None:
            self.last_obstacles = got[0]
        got = self.object_box.latest()
        if got is not None and got[0].valid:
            self.object_position = cv.xyz(got[0].position)

    @guarded
    def _on_status(self, msg: SystemStatus) -> None:
        self.status_state = msg.state
        if msg.state in _HOLD_STATES and self.follower is not None and (self.hold_ref is None or self.finishing):
            self.get_logger().warning(f"hold: system_status {msg.state_name} ({msg.message})")
            if self.hold_ref is None:
                self.hold_ref = (self.follower.position_m.copy(), self.follower.velocity_mps.copy())
            self.finishing = None  # a hold, whatever the reference was doing

    @guarded
    def _on_path(self, msg: Path) -> None:
        stamp = cv.stamp_s(msg.header.stamp)
        if stamp <= self.last_path_stamp:
            return
        self.last_path_stamp = stamp
        pts, times = cv.path_from_msg(msg)
        self._take_inputs()
        if self.status_state in _HOLD_STATES:
            self._refuse("system is holding or in fault; reset first")
            return
        if self.follower is not None:
            self._refuse("a motion is running")
            return
        try:
            path = GlobalPath(pts)
        except ValueError as exc:
            self._refuse(f"global_path: {exc}")
            return
        if self.object_position is not None and \
                float(np.linalg.norm(path.start_m - self.object_position)) > self.start_tolerance:
            self._refuse(f"global_path: start {path.start_m.tolist()} is farther than {self.start_tolerance} m "
                         f"from the object {self.object_position.tolist()}")
            return
        scale = schedule_scale(path.length_m, float(times[-1] - times[0]) if len(times) else 0.0, self.params)
        self.follower = PathFollower(self.world, path, self.params.slowed(scale), mode=self.mode)
        self.t0_s = self._now_s()
        self._prev_v = np.zeros(3)
        self.hold_ref = None
        self.final_setpoint = None
        self.get_logger().info(f"motion started: {path.length_m:.2f} m path, {len(pts)} points, time law at "
                               f"{scale:.3f} of v_nom / v_max (a_max x {scale * scale:.3g}) by the path's stamps")
        d = self._decision(LocalPlannerDecision.EVENT_STARTED)
        d.position = cv.point(path.start_m)
        d.path_length_m = float(path.length_m)
        self.ev_pub.publish(d)

    # -- outputs --
    def _decision(self, event: int, reason: str = "") -> LocalPlannerDecision:
        d = LocalPlannerDecision()
        d.header.stamp = self.get_clock().now().to_msg()
        d.header.frame_id = "world"
        d.event, d.reason = event, reason
        d.score = d.period_ms = float("nan")
        return d

    def _refuse(self, reason: str) -> None:
        self.ev_pub.publish(self._decision(LocalPlannerDecision.EVENT_PATH_REFUSED, reason))

    def _setpoint(self, p, v, a, t_rel: float, mode: int) -> ObjectSetpoint:
        sp = ObjectSetpoint()
        sp.header.stamp = self.get_clock().now().to_msg()
        sp.header.frame_id = "world"
        sp.position, sp.velocity, sp.acceleration = cv.point(p), cv.vector(v), cv.vector(a)
        sp.time_from_start_s = float(t_rel)
        sp.mode = mode
        return sp

    def _predicted(self) -> PredictedObstacles:
        if self.last_obstacles is None or self.mode == "track_only":
            return PredictedObstacles.empty()
        pred = predicted_from_msg(self.last_obstacles, self.t0_s)
        if pred.n_obstacles == 0:
            return pred
        if self.moving_margin > 0.0:
            pred = PredictedObstacles(pred.ids, ObstacleSet.from_shapes(
                [inflated(sh, self.moving_margin) for sh in pred.obstacles.to_shapes()]),
                pred.t_ref_s, pred.velocities_mps)
        t_rel = self.follower.t_s
        here = pred.at_times([t_rel])
        d = point_distances(self.follower.position_m, here, "exact").reshape(-1)
        keep = np.nonzero(d <= self.params.sensing_radius_m)[0]
        if keep.size == pred.n_obstacles:
            return pred
        if keep.size == 0:
            return PredictedObstacles.empty()
        all_shapes = pred.obstacles.to_shapes()
        shapes = [all_shapes[i] for i in keep]
        return PredictedObstacles(tuple(pred.ids[i] for i in keep), ObstacleSet.from_shapes(shapes),
                                  pred.t_ref_s[keep], pred.velocities_mps[keep])

    def _finish(self, reason: str) -> None:
        f = self.follower
        self.final_setpoint = self._setpoint(f.position_m, np.zeros(3), np.zeros(3), f.t_s, ObjectSetpoint.MODE_HOLD)
        self.sp_pub.publish(self.final_setpoint)
        d = self._decision(LocalPlannerDecision.EVENT_FINISHED, reason)
        d.t_s, d.position, d.mode = float(f.t_s), cv.point(f.position_m), ObjectSetpoint.MODE_HOLD
        d.avoid_cycles, d.escapes = int(f.n_avoid_cycles), int(f.n_escapes)
        self.ev_pub.publish(d)
        self.get_logger().info(f"motion finished: {reason} after {f.t_s:.1f} s")
        self.follower = None
        self.hold_ref = None
        self.finishing = None
        self._idle_ticks = 0

    @guarded
    def _tick(self) -> None:
        wall0 = time.perf_counter()
        now = self._now_s()
        period = None if self._last_tick is None else now - self._last_tick
        self._last_tick = now
        self._take_inputs()
        f = self.follower
        if f is None:
            self._idle_ticks += 1
            if self.final_setpoint is not None and self._idle_ticks % max(1, round(1.0 / self.params.dt_s)) == 0:
                self.final_setpoint.header.stamp = self.get_clock().now().to_msg()
                self.sp_pub.publish(self.final_setpoint)
            return
        dt = self.params.dt_s
        if self.hold_ref is not None:  # brake to rest at a_max, then drop the motion
            p, v = self.hold_ref
            speed = float(np.linalg.norm(v))
            dv = min(speed, self.params.a_max_mps2 * dt)
            v_new = v * (1.0 - dv / speed) if speed > 0 else v
            p_new = p + 0.5 * (v + v_new) * dt
            self.hold_ref = (p_new, v_new)
            f.position_m, f.velocity_mps = p_new, v_new
            self.sp_pub.publish(self._setpoint(p_new, v_new, (v_new - v) / dt, f.t_s, ObjectSetpoint.MODE_HOLD))
            if float(np.linalg.norm(v_new)) == 0.0:
                self._finish(self.finishing or "held")
            return
        try:
            pred = self._predicted()
        except ValueError as exc:
            self.get_logger().error(f"obstacles rejected: {exc}")
            pred = PredictedObstacles.empty()
        rec = f.step(pred, record_decision=True)
        if rec is None:
            self._finish(f.reason)
            return
        acc = (f.velocity_mps - self._prev_v) / dt
        self._prev_v = f.velocity_mps.copy()
        self.sp_pub.publish(self._setpoint(f.position_m, f.velocity_mps, acc, f.t_s, _MODE_CODE[f.state]))
        d = self._decision(LocalPlannerDecision.EVENT_STEP)
        d.t_s, d.position, d.mode = float(f.t_s), cv.point(f.position_m), _MODE_CODE[f.state]
        d.n_tracked, d.collision_predicted = int(rec.n_tracked), bool(rec.collision_predicted)
        d.n_candidates, d.n_admissible, d.feasible = int(rec.n_candidates), int(rec.n_admissible), bool(rec.feasible)
        d.score, d.target_source = float(rec.score), str(rec.target_source)
        if rec.decision is not None:
            d.critic_names = [c.name for c in rec.decision.critics]
            d.critic_scores = [float(c.weighted[rec.decision.selected_index]) for c in rec.decision.critics]
        if self.last_obstacles is not None:
            d.obstacles_stamp = self.last_obstacles.header.stamp
        d.step_ms = 1e3 * (time.perf_counter() - wall0)
        d.period_ms = float("nan") if period is None else 1e3 * period
        self.ev_pub.publish(d)
        done = f.finished_reason()
        if done == "reached" and float(np.linalg.norm(f.velocity_mps)) > 1e-9:
            # within ε_goal but still moving (the §6.5 test fires up to ε_goal before the path end): brake to
            # rest at a_max instead of stopping the reference dead, which would jerk the payload
            self.finishing = "reached"
            self.hold_ref = (f.position_m.copy(), f.velocity_mps.copy())
        elif done:
            self._finish(done)


def main(args=None) -> int:
    return run_node("local_planner", LocalPlanner, LOCAL_PLANNER_PARAMS, help_text("local_planner", __doc__, LOCAL_PLANNER_PARAMS), args)


if __name__ == "__main__":
    raise SystemExit(main())
