"""The mission's decisions, pure: goal acceptance, progress, completion and faults of a MoveObject goal.

The ``mission`` node (:mod:`mcss_control.nodes.mission`) only converts messages into the calls below
and carries out what they answer (service calls, the plan request, the action's result); every rule
lives here and is unit-tested without ROS. Times are seconds of one monotonic clock the caller passes in.

A goal, step by step (the node's order):

1. :meth:`MissionMonitor.begin` — one goal at a time (BUSY otherwise), the goal's own fields
   (:func:`mcss_control.coordination.check_goal_fields`: finite coordinates, known planner id, speed).
2. :meth:`MissionMonitor.supervisor_gate` — while no system status has come or the supervisor is
   STARTING (its freshness checks are not armed yet) the goal waits, at most ``supervisor_wait_s``; a
   supervisor in FAULT refuses the goal (HARDWARE_FAULT, "call reset first").
3. :meth:`MissionMonitor.check_start` — the measured object is the start: it must be valid; then
   :func:`mcss_control.coordination.check_move_goal` (workspace, static obstacles, a feasible
   configuration at the goal). :attr:`MissionMonitor.needs_reset` tells whether a HOLDING left by an
   earlier stop or cancel must be reset first (the mission resets it itself).
4. Planning (the node asks the global planner); then :meth:`MissionMonitor.start_execution` with the
   planned duration opens the run record and the deadline.
5. :meth:`MissionMonitor.poll`, every feedback period: a refused path, a cancel, a supervisor fault, the
   local planner's end of motion (timeout, stuck, held) or the mission deadline end the goal; after the
   local planner reports *reached*, success needs the measured object within ``goal_tolerance_m`` of
   the goal and slower than ``settle_speed_mps`` (the arms lag the reference: a success declared while
   the object still crept in was 5.3 cm off by the ground truth a moment later), within
   ``settle_timeout_s``.
6. :meth:`MissionMonitor.result_fields` — executed length (measured object), duration, smallest Eq. 7
   clearance, min/max measured tension; :meth:`MissionMonitor.end` frees the mission for the next goal.

The run record (:meth:`MissionMonitor.sample`, 20 Hz): length of the measured object's path and the
smallest clearance of payload, cables and robot ends against the static and the tracked moving
obstacles (exact Eq. 7, the measured joints).
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

from mcss_control.coordination import check_goal_fields, check_move_goal
from mcss_core import collision as col
from mcss_core import kinematics as kin
from mcss_core import validation as val
from mcss_core.config import Scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_core.geometry import ObstacleSet
from mcss_core.world import World

__all__ = ["MissionParams", "Outcome", "MissionMonitor", "DECISION_EVENTS", "FINISH_REASONS"]

#: local planner decision events the monitor reacts to (mcss_msgs/LocalPlannerDecision EVENT_*)
DECISION_EVENTS = ("step", "started", "finished", "path_refused")
#: reasons of a finished motion (the local planner's)
FINISH_REASONS = ("reached", "timeout", "stuck", "held")


@dataclass(frozen=True)
class MissionParams:
    """The mission's settings (node section ``mission``; see the module docstring)."""

    goal_tolerance_m: float = 0.05
    settle_speed_mps: float = 0.02
    settle_timeout_s: float = 10.0
    timeout_factor: float = 3.0
    supervisor_wait_s: float = 30.0

    def __post_init__(self) -> None:
        for name in ("goal_tolerance_m", "settle_speed_mps", "timeout_factor"):
            object.__setattr__(self, name, val.positive(getattr(self, name), f"MissionParams.{name}"))
        for name in ("settle_timeout_s", "supervisor_wait_s"):
            object.__setattr__(self, name, val.non_negative(getattr(self, name), f"MissionParams.{name}"))


@dataclass(frozen=True)
class Outcome:
    """How a goal ends: the error code (NONE = success) and message; ``how`` is the action's terminal
    state ('succeed' | 'abort' | 'canceled'); ``stop_first``: the node must command a stop and wait for
    the local planner to confirm the hold before it answers."""

    code: ErrorCode
    message: str
    how: str = "abort"
    stop_first: bool = False

    @property
    def success(self) -> bool:
        return self.code == ErrorCode.NONE


class _Run:
    """What one execution records."""

    def __init__(self, t0: float, deadline: float):
        self.t0 = t0
        self.deadline = deadline
        self.min_clearance = math.inf
        self.t_min, self.t_max = math.inf, -math.inf
        self.length = 0.0
        self.last_p: Optional[np.ndarray] = None
        self.finished: Optional[str] = None
        self.reached_at: Optional[float] = None
        self.refused: Optional[str] = None
        self.n_finished = 0  # finished events seen (a hold after a stop is confirmed by a new one)


class MissionMonitor:
    """State and rules of the mission (module docstring). Thread-safe: inputs may come from several
    executor threads while the goal's coroutine polls."""

    def __init__(self, scenario: Scenario, params: Optional[MissionParams] = None,
                 planners: Sequence[str] = ()):
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
        self.scenario = scenario
        self.rig = scenario.rig
        self.params = MissionParams() if params is None else params
        self.planners = tuple(planners)
        self.n = self.rig.n_robots
        self.world = World(scenario)
        self.static = self.world.static
        self.geometry = self.world.geometry
        self._lock = threading.Lock()
        self.busy = False
        self.status_state: Optional[str] = None  # supervision.STATES name; None = no status yet
        self.status_faults: Tuple[str, ...] = ()
        self.object_p: Optional[np.ndarray] = None
        self.object_valid = False
        self.object_speed = math.inf
        self.tensions: Tuple[float, ...] = ()
        self.q = np.full((self.n, 3), np.nan)
        self.dynamic = ObstacleSet.empty()
        self.goal: Optional[np.ndarray] = None
        self.run: Optional[_Run] = None
        self._wait_deadline: Optional[float] = None

    # -- inputs ------------------------------------------------------------------------------------
    def update_status(self, state_name: str, active_faults: Sequence[str]) -> None:
        with self._lock:
            self.status_state = str(state_name)
            self.status_faults = tuple(str(f) for f in active_faults)

    def update_object(self, position_m, velocity_mps, valid: bool) -> None:
        p = np.asarray(position_m, dtype=float)
        with self._lock:
            self.object_valid = bool(valid) and p.shape == (3,) and bool(np.all(np.isfinite(p)))
            if self.object_valid:
                self.object_p = p.copy()
                v = np.asarray(velocity_mps, dtype=float)
                self.object_speed = float(np.linalg.norm(v)) if np.all(np.isfinite(v)) else math.inf

    def update_tensions(self, tensions_n: Sequence[float], valid: Sequence[bool]) -> None:
        with self._lock:
            self.tensions = tuple(float(t) for t in tensions_n)
            if self.run is not None:
                for t, ok in zip(tensions_n, valid):
                    if ok and math.isfinite(t):
                        self.run.t_min, self.run.t_max = min(self.run.t_min, t), max(self.run.t_max, t)

    def update_joints(self, robot_index: int, joints_rad) -> None:
        q = np.asarray(joints_rad, dtype=float)
        if q.shape == (3,):
            with self._lock:
                self.q[robot_index] = q

    def measured_joints(self):
        """The newest joints of every robot (n,3), or None while some robot has sent none."""
        with self._lock:
            q = self.q.copy()
        return q if np.all(np.isfinite(q)) else None

    def update_obstacles(self, moving: ObstacleSet) -> None:
        with self._lock:
            self.dynamic = moving

    def on_decision(self, event: str, reason: str = "") -> None:
        """A local-planner decision (only the events of a running execution count)."""
        val.one_of(event, "event", DECISION_EVENTS)
        with self._lock:
            run = self.run
            if run is None or event == "step":
                return
            if event == "path_refused":
                run.refused = reason
            elif event == "finished":
                run.finished = reason
                run.n_finished += 1

    def sample(self) -> None:
        """Record the run's measured length and clearance (the node calls it at 20 Hz)."""
        with self._lock:
            run, H, q, dyn = self.run, self.object_p, self.q.copy(), self.dynamic
        if run is None or H is None:
            return
        if run.last_p is not None:
            run.length += float(np.linalg.norm(H - run.last_p))
        run.last_p = H.copy()
        if np.all(np.isfinite(q)):
            obs = self.world.static_with(dyn)
            if obs.n_obstacles:
                P = kin.forward_kinematics_rig(self.rig, q)
                A = H + self.rig.attachment_offsets_m
                c = col.system_clearances(H[None], P[None], A[None], obs, self.geometry, "exact")
                run.min_clearance = min(run.min_clearance, float(c.min_clearance_m[0]))

    # -- a goal --------------------------------------------------------------------------------------
    def begin(self, goal_m, planner_id: str = "", speed_limit_mps: float = 0.0) -> Optional[Outcome]:
        """Take a new goal: None when it may go on (the mission is then busy until :meth:`end`), else
        its outcome (BUSY, or the field's error)."""
        with self._lock:
            if self.busy:
                return Outcome(ErrorCode.BUSY, "another move_object goal is running")
            self.busy = True
            self._wait_deadline = None
        try:
            self.goal = check_goal_fields(goal_m, planner_id, speed_limit_mps, self.planners)
        except McssError as exc:
            return Outcome(exc.code, exc.message)
        return None

    def end(self) -> None:
        with self._lock:
            self.busy = False
            self.run = None
            self.goal = None

    def supervisor_gate(self, now_s: float) -> Optional[Outcome]:
        """None: go on. Outcome WAIT (code NONE, how 'wait'): wait and call again. Else the refusal."""
        with self._lock:
            state = self.status_state
            if self._wait_deadline is None:
                self._wait_deadline = float(now_s) + self.params.supervisor_wait_s
            deadline = self._wait_deadline
            faults = self.status_faults
        if state is None or state == "STARTING":
            if now_s > deadline:
                what = "no system_status from the supervisor" if state is None else \
                    "the supervisor is still starting (its startup grace has not ended)"
                return Outcome(ErrorCode.HARDWARE_FAULT,
                               f"{what} after {self.params.supervisor_wait_s:.0f} s (supervisor_wait_s)")
            return Outcome(ErrorCode.NONE, "waiting_for_supervisor", how="wait")
        if state == "FAULT":
            return Outcome(ErrorCode.HARDWARE_FAULT, f"the supervisor reports faults ({', '.join(faults)}); "
                           "call reset first")
        return None

    def check_start(self):
        """(start, goal) for the planner: the measured object and the checked goal; raises McssError."""
        with self._lock:
            start = None if self.object_p is None else self.object_p.copy()
            ok = self.object_valid
        if start is None or not ok:
            raise McssError(ErrorCode.HARDWARE_FAULT, "no valid object_state from the object tracker")
        check_move_goal(self.scenario, start, self.goal, "", 0.0, self.planners)
        return start, self.goal.copy()

    @property
    def needs_reset(self) -> bool:
        """The supervisor holds after a stop or cancel: the mission resets it before it plans."""
        with self._lock:
            return self.status_state == "HOLDING"

    def start_execution(self, planned_duration_s: float, now_s: float) -> None:
        """The plan is made and published: open the run record and the mission deadline (timeout_factor
        times the planned duration, plus the settle time, plus 5 s)."""
        d = val.non_negative(planned_duration_s, "planned_duration_s")
        p = self.params
        with self._lock:
            self.run = _Run(float(now_s), float(now_s) + p.timeout_factor * d + p.settle_timeout_s + 5.0)

    @property
    def phase(self) -> str:
        with self._lock:
            run = self.run
        return "executing" if run is None or run.finished is None else "settling"

    def fault_code(self) -> ErrorCode:
        """The error code of the supervisor's active faults: COLLISION, TENSION_INFEASIBLE (the
        coordinator found no placement) or HARDWARE_FAULT."""
        faults = self.status_faults
        if any(f.startswith("collision") for f in faults):
            return ErrorCode.COLLISION
        if "coordination_infeasible" in faults:
            return ErrorCode.TENSION_INFEASIBLE
        return ErrorCode.HARDWARE_FAULT

    def poll(self, now_s: float, cancel_requested: bool = False) -> Optional[Outcome]:
        """One check of a running execution: None while it goes on, else how it ends."""
        with self._lock:
            run = self.run
            p = None if self.object_p is None else self.object_p.copy()
            speed = self.object_speed
            state, faults = self.status_state, self.status_faults
        if run is None:
            raise RuntimeError("poll: no execution was started (start_execution)")
        if run.refused is not None:
            return Outcome(ErrorCode.UNKNOWN, f"local planner refused the path: {run.refused}")
        if cancel_requested:
            return Outcome(ErrorCode.CANCELED, "canceled: holding", "canceled", stop_first=True)
        if state == "FAULT":
            return Outcome(self.fault_code(), f"supervisor fault: {', '.join(faults)}", stop_first=True)
        if run.finished is not None:
            reason = run.finished
            if reason == "timeout":
                return Outcome(ErrorCode.TIMEOUT, "local planner: time limit exceeded")
            if reason == "stuck":
                return Outcome(ErrorCode.NO_VALID_PATH, "local planner: no progress (stuck)")
            if reason == "held":
                return Outcome(ErrorCode.HARDWARE_FAULT, "the motion was held")
            if run.reached_at is None:
                run.reached_at = float(now_s)
            tol = self.params.goal_tolerance_m
            if p is not None and float(np.linalg.norm(p - self.goal)) <= tol and speed <= self.params.settle_speed_mps:
                return Outcome(ErrorCode.NONE, f"reached: object {np.round(p, 3).tolist()} within {tol} m of the "
                               f"goal, settled ({speed:.3f} m/s)", "succeed")
            if now_s - run.reached_at > self.params.settle_timeout_s:
                d = float("nan") if p is None else float(np.linalg.norm(p - self.goal))
                return Outcome(ErrorCode.TIMEOUT, f"the object did not settle within {tol} m of the goal "
                               f"({d:.3f} m after {self.params.settle_timeout_s} s)")
        if now_s > run.deadline:
            return Outcome(ErrorCode.TIMEOUT, "mission time limit exceeded", stop_first=True)
        return None

    def result_fields(self, now_s: float) -> dict:
        """What the action's result reports about the run (empty before an execution started)."""
        with self._lock:
            run = self.run
        if run is None:
            return {}
        return {"executed_length_m": float(run.length), "duration_s": float(now_s - run.t0),
                "min_clearance_m": float(run.min_clearance) if math.isfinite(run.min_clearance) else float("inf"),
                "min_tension_n": float(run.t_min) if math.isfinite(run.t_min) else float("nan"),
                "max_tension_n": float(run.t_max) if math.isfinite(run.t_max) else float("nan")}

    def feedback_fields(self) -> dict:
        """Position (None when unknown), smallest clearance so far and the latest tensions."""
        with self._lock:
            run = self.run
            return {"position_m": None if self.object_p is None else self.object_p.copy(),
                    "min_clearance_m": float(run.min_clearance) if run is not None and
                    math.isfinite(run.min_clearance) else float("inf"),
                    "tensions_n": list(self.tensions)}

    def finished_events(self) -> int:
        """How many times the local planner reported the end of a motion during this run."""
        with self._lock:
            return 0 if self.run is None else self.run.n_finished

    def held_confirmed(self, finished_before: int) -> bool:
        """After a stop: has the local planner reported the reference at rest (a finished event newer
        than the ``finished_before`` count taken when the stop was asked)?"""
        return self.finished_events() > finished_before
