"""global_planner: plans the object path (SDBO or a baseline) on request (architecture §3).

Action `plan_path` (mcss_msgs/PlanPath): start, goal, planner_id ("sdbo" | "dbo" | "pso" | "idbo"; empty =
parameter planner_id), iterations, population, seed (negative = from the OS). Feedback: iteration and
best-so-far F_obj; cancel stops the optimiser at the next iteration. The result carries the path (poses
at the time-law samples, stamped with their times), F_obj, length, wall time, the convergence curve and
the error code. A successful plan of a goal with `execute` set (the mission's) is also published on
`global_path` (nav_msgs/Path, transient local), which starts the local planner's motion.

Subscribes `static_obstacles` (mcss_msgs/ObstacleArray): when it arrives it replaces the scenario
file's static obstacles; and `obstacles` (the tracker): moving obstacles now at rest (speed below
parked_speed_mps) are planned around as static ones, so the cable check keeps the cables off them too
(an :class:`mcss_ros.inbox.Inbox`: read when a plan starts, not woken at 20 Hz). The process runs at
nice +10 (:func:`mcss_ros.node.lower_priority`): planning never takes the CPU from the drivers, the
supervisor, the local planner or the fake rig. Parameters (config/mcss.yaml, section global_planner): scenario, rig,
planner_id, iterations, population, n_waypoints, v_nom_mps, a_max_mps2, see_dynamic, cable_check (default
true here: the graph has no offline §8.4 cable optimisation, so the global stage keeps the cables of the
least-variance formation clear of the static obstacles).
"""
from __future__ import annotations

import dataclasses
import sys
import threading
import time

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from mcss_msgs.action import PlanPath
from mcss_msgs.msg import ObstacleArray
from nav_msgs.msg import Path

from mcss_core.errors import ErrorCode, McssError
from mcss_core.stability import stability_map_for_rig
from mcss_ros import conversions as cv
from mcss_planning.node_params import GLOBAL_PLANNER_PARAMS
from mcss_ros.inbox import Inbox
from mcss_ros.node import StartupError, declare_specs, guarded, help_text, load_world, lower_priority, run_node, wants_help
from mcss_planning.planners import GLOBAL_ALGORITHMS, PlanRequest, plan_global


class GlobalPlanner(Node):
    def __init__(self, overrides=()):
        super().__init__("global_planner", parameter_overrides=list(overrides))
        v = declare_specs(self, GLOBAL_PLANNER_PARAMS)
        self.scenario = load_world(v)
        self.default_planner = v["planner_id"]
        if self.default_planner not in GLOBAL_ALGORITHMS:
            raise StartupError(f"parameter planner_id: {self.default_planner!r} is not one of "
                               f"{', '.join(GLOBAL_ALGORITHMS)}")
        self.iterations, self.population, self.n_waypoints = v["iterations"], v["population"], v["n_waypoints"]
        self.v_nom, self.a_max = v["v_nom_mps"], v["a_max_mps2"]
        self.see_dynamic, self.parked_speed, self.cable_check = v["see_dynamic"], v["parked_speed_mps"], v["cable_check"]
        self.get_logger().info(f"scenario {self.scenario.name} on rig {self.scenario.rig.name}: loading the "
                               f"stability map (built once, then cached)")
        self.smap = stability_map_for_rig(self.scenario.rig, workspace=self.scenario.workspace)
        self._lock = threading.Lock()
        self._static_sig = None
        group = ReentrantCallbackGroup()
        self.path_pub = self.create_publisher(Path, "global_path", cv.qos("global_path"))
        self.create_subscription(ObstacleArray, "static_obstacles", self._on_static, cv.qos("static_obstacles"),
                                 callback_group=group)
        self._tracked = None  # the newest tracked obstacles, read from the Inbox when a plan needs them
        self.tracked_box = Inbox(self, ObstacleArray, "obstacles", cv.qos("obstacles"), depth=1)
        self.server = ActionServer(self, PlanPath, "plan_path", execute_callback=self._execute,
                                   goal_callback=self._on_goal, cancel_callback=lambda _g: CancelResponse.ACCEPT,
                                   callback_group=group)
        self.get_logger().info("ready: action plan_path")

    @guarded
    def _on_static(self, msg: ObstacleArray) -> None:
        try:
            shapes, _ = cv.static_set_from_msg(msg)
        except (ValueError, TypeError) as exc:
            self.get_logger().error(f"static_obstacles rejected: {exc}")
            return
        sig = [(o.id, o.shape, tuple(o.dimensions), cv.xyz(o.pose.position).tolist()) for o in msg.obstacles]
        with self._lock:
            changed, self._static_sig = sig != self._static_sig, sig
            self.scenario = dataclasses.replace(self.scenario, static_obstacles=tuple(shapes))
        if changed:
            self.get_logger().info(f"static_obstacles: now {len(shapes)} obstacles (from the topic)")

    def tracked(self):
        """The newest ``obstacles`` message (None before the first)."""
        got = self.tracked_box.latest()
        if got is not None:
            self._tracked = got[0]
        return self._tracked

    def _parked(self) -> list:
        """Tracked moving obstacles now at rest (speed below parked_speed_mps), as static shapes: IDWA keeps
        the payload off them, but only the global stage's cable check keeps the cables off."""
        msg = self.tracked()
        if msg is None or self.parked_speed <= 0.0:
            return []
        out = []
        for o in msg.obstacles:
            if not o.is_static and float(np.linalg.norm(cv.xyz(o.velocity))) < self.parked_speed:
                try:
                    out.append(cv.msg_to_shape(o))
                except ValueError as exc:
                    self.get_logger().error(f"obstacles: {exc}")
        return out

    def _on_goal(self, goal) -> GoalResponse:
        return GoalResponse.ACCEPT  # validation happens in execute, so the client gets the error code

    def _fail(self, goal_handle, code: ErrorCode, msg: str) -> PlanPath.Result:
        res = PlanPath.Result()
        res.error_code, res.error_msg = int(code), msg
        self.get_logger().warning(f"plan_path failed: {code.name}: {msg}")
        goal_handle.abort()
        return res

    def _execute(self, goal_handle) -> PlanPath.Result:
        g = goal_handle.request
        start, goal = cv.xyz(g.start), cv.xyz(g.goal)
        algorithm = g.planner_id or self.default_planner
        if algorithm not in GLOBAL_ALGORITHMS:
            return self._fail(goal_handle, ErrorCode.UNKNOWN_PLANNER,
                              f"planner_id: {algorithm!r} is not one of {', '.join(GLOBAL_ALGORITHMS)}")
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
            return self._fail(goal_handle, ErrorCode.INVALID_GOAL, "start/goal: coordinates must be finite")
        seed = int(g.seed) if g.seed >= 0 else int(np.random.SeedSequence().entropy % (2 ** 63))
        with self._lock:
            scenario = dataclasses.replace(self.scenario, start_m=tuple(start), goal_m=tuple(goal))
        if not self.see_dynamic:  # spec §7: the global stage knows the static obstacles; IDWA meets the moving ones
            scenario = dataclasses.replace(scenario, dynamic_obstacles=())
        parked = self._parked()
        if parked:
            scenario = dataclasses.replace(scenario, static_obstacles=tuple(scenario.static_obstacles) + tuple(parked))
        try:
            req = PlanRequest(algorithm=algorithm, seed=seed, iterations=int(g.iterations or self.iterations),
                              population=int(g.population or self.population), n_waypoints=self.n_waypoints,
                              v_nom_mps=self.v_nom, a_max_mps2=self.a_max, see_dynamic=self.see_dynamic,
                              cable_check=self.cable_check)
        except McssError as exc:
            return self._fail(goal_handle, exc.code, exc.message)
        except ValueError as exc:
            return self._fail(goal_handle, ErrorCode.INVALID_GOAL, str(exc))

        def progress(iteration: int, best: float):
            fb = PlanPath.Feedback()
            fb.iteration, fb.best_fitness = int(iteration), float(best)
            goal_handle.publish_feedback(fb)
            return goal_handle.is_cancel_requested

        t0 = time.perf_counter()
        try:
            out = plan_global(scenario, req, stability=self.smap.evaluate, callback=progress,
                              anchors=self.smap.translated_ends)
        except Exception as exc:  # never let an exception escape the callback
            return self._fail(goal_handle, ErrorCode.UNKNOWN, f"internal error: {type(exc).__name__}: {exc}")
        res = PlanPath.Result()
        res.planning_time_s = time.perf_counter() - t0
        if goal_handle.is_cancel_requested:
            res.error_code, res.error_msg = int(ErrorCode.CANCELED), "canceled"
            goal_handle.canceled()
            return res
        res.error_code, res.error_msg = int(out.error_code), out.error_message
        if out.optim is not None:
            res.convergence = [float(v) for v in out.optim.convergence]
            res.fitness = float(out.evaluation.fitness) if out.evaluation is not None else float("nan")
        if out.trajectory is not None:
            res.path = cv.path_msg(out.trajectory.positions_m, out.trajectory.t_s, self.get_clock().now().to_msg())
            res.length_m = float(out.trajectory.length_m)
        if out.success:
            if g.execute:
                self.path_pub.publish(res.path)
            goal_handle.succeed()
            self.get_logger().info(f"plan_path {algorithm}: {res.length_m:.2f} m, F_obj {res.fitness:.3f}, "
                                   f"{res.planning_time_s:.2f} s")
        else:
            self.get_logger().warning(f"plan_path {algorithm}: {out.error_code.name}: {out.error_message}")
            goal_handle.abort()
        return res


def main(args=None) -> int:
    if not wants_help(sys.argv if args is None else [sys.argv[0]] + list(args)):
        lower_priority()  # planning runs below the drivers, the supervisor, the local planner, the fake rig
    return run_node("global_planner", GlobalPlanner, GLOBAL_PLANNER_PARAMS, help_text("global_planner", __doc__, GLOBAL_PLANNER_PARAMS), args, multithreaded=True)


if __name__ == "__main__":
    raise SystemExit(main())
