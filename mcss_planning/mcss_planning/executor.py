"""Simulated-time execution of a global path with IDWA (spec §6.5, §7 step 3) and its baselines.

:func:`execute_path` runs the payload from q_s along the global path Γ in steps of Δt while the scenario's
moving obstacles move (their true motion, :meth:`mcss_core.config.DynamicObstacle.position_at`).
Moving obstacles are seen only through the tracker (:mod:`mcss_planning.tracking`, within R_sense).

Modes:

* ``'idwa'`` — the §6.5 procedure. Every cycle E: observe/predict the moving obstacles; predict the payload
  along Γ over [t, t + 2E] (``IdwaParams.prediction_cycles`` = 2) with the TRACK time law; if Eq. 7 is
  violated anywhere → AVOID with P_lg from Eqs. 18–19; elif AVOID/REJOIN and the deviation from Γ > ε_join → REJOIN with P_lg = P_gg; else TRACK.
  Every Δt: TRACK follows Γ with the trapezoidal law (v_nom, a_max) continuing from the current arc
  length and speed; AVOID/REJOIN take v* = argmax G (Eqs. 16–17), p ← p + v·Δt; REJOIN within ε_join of
  Γ switches to TRACK from the projection. Plus the stuck escape (see below).
* ``'track_only'`` — TRACK only (open loop along Γ, no perception).
* ``'dwa'`` — the plain DWA baseline (:mod:`mcss_planning.dwa`) toward q_e; Γ only sets t_max.

Termination (§6.5): success when ‖p − q_e‖ <= ε_goal; failure 'collision' when Eq. 7 is violated at an
executed sample against the static obstacles or the moving obstacles at their TRUE positions; 'timeout'
when t > t_max = 3·L_path/v_nom; 'stuck' when the cost-to-go has not dropped by ``stuck_progress_m`` over
``stuck_fail_cycles`` cycles outside TRACK (idwa) or the distance to the goal over as many cycles (dwa).

[DESIGN CHOICE]s made here:

* TRACK time law after a mode switch: a trapezoid along the remaining arc length that starts from the
  current tangential speed (:meth:`mcss_core.timelaw.TrapezoidalProfile.from_state`), so the speed is
  continuous; from rest it is the §4.3 trapezoid of :func:`mcss_core.trajectory.time_parametrise`.
* REJOIN → TRACK: the spec "projects onto Γ". A jump of up to ε_join in one Δt would be a 0.5 m/s
  velocity spike, so the residual offset o₀ = p − Γ(s*) and the normal velocity are blended out by a
  cubic Hermite offset o(τ) (o(0) = o₀, o'(0) = v_normal, o(T) = o'(T) = 0) with T the smallest duration
  >= E for which the offset's acceleration stays within a_max. Position and velocity stay continuous.
* Stuck escape (outside TRACK, at cycle boundaries): if the cost-to-go (L − s*) + ‖p − Γ(s*)‖ dropped by
  less than ``stuck_progress_m`` over the last ``stuck_cycles`` cycles and the selected velocity approaches
  P_lg slower than ``stuck_speed_mps`` (which includes "no admissible candidate moves toward the target"),
  the local target becomes :func:`mcss_planning.idwa.escape_target` (window point maximising
  clearance-weighted progress, or a back-off point) for ``escape_hold_cycles`` cycles, in AVOID.
* The arc length s_min of the "unpassed part" (§6.4) is the largest projection reached so far.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import List, Optional, Tuple

import numpy as np

from mcss_core.geometry import ObstacleSet
from mcss_core.timelaw import TrapezoidalProfile
from mcss_core.trajectory import Trajectory
from mcss_core.validation import non_negative, one_of
from mcss_core.validation import rng as check_rng

from mcss_planning.dwa import DwaParams, dwa_decide
from mcss_planning.idwa import (MODE_AVOID, MODE_REJOIN, MODE_TRACK, Decision, GlobalPath, IdwaParams,
                                IdwaPlanner, LocalWorld, lookahead_point)
from mcss_planning.tracking import ObstacleTracker, PredictedObstacles, TrackerParams

__all__ = ["MODE_DWA", "EXECUTOR_MODES", "REASONS", "StepRecord", "ExecutionResult", "execute_path",
           "with_dynamic_speeds", "execute_with_dynamic_speeds", "PathFollower", "schedule_scale"]

MODE_DWA = "DWA"
EXECUTOR_MODES = ("idwa", "track_only", "dwa")
REASONS = ("reached", "collision", "timeout", "stuck")


# ---------------------------------------------------------------------------------------------------
# REJOIN → TRACK offset blend
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Offset:
    """Cubic Hermite offset o(τ) from (o0, o0') to (0, 0) over T (REJOIN → TRACK blend)."""

    o0: np.ndarray
    do0: np.ndarray
    duration_s: float

    @staticmethod
    def zero() -> "_Offset":
        return _Offset(np.zeros(3), np.zeros(3), 0.0)

    @staticmethod
    def blend(o0: np.ndarray, do0: np.ndarray, a_max: float, min_duration_s: float) -> "_Offset":
        n0, n1 = float(np.linalg.norm(o0)), float(np.linalg.norm(do0))
        # |o''| <= (6|o0| + 4T|o0'|)/T² <= a_max  ⇔  a T² − 4|o0'| T − 6|o0| >= 0
        t_min = (4 * n1 + math.sqrt(16 * n1 * n1 + 24 * a_max * n0)) / (2 * a_max)
        return _Offset(np.asarray(o0, dtype=float), np.asarray(do0, dtype=float), max(min_duration_s, t_min))

    def at(self, tau_s) -> np.ndarray:
        tau = np.asarray(tau_s, dtype=float)
        if self.duration_s <= 0.0:
            return np.zeros(tau.shape + (3,))
        u = np.clip(tau / self.duration_s, 0.0, 1.0)[..., None]
        h00 = 2 * u ** 3 - 3 * u ** 2 + 1
        h10 = u ** 3 - 2 * u ** 2 + u
        return h00 * self.o0 + h10 * self.duration_s * self.do0


# ---------------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class StepRecord:
    """One Δt step from ``t_s`` to ``t_s + Δt``.

    ``mode`` TRACK / AVOID / REJOIN (idwa, track_only) or DWA; ``velocity_mps`` the velocity held over the
    step; ``cycle`` True when a cycle E started at this step, with ``collision_predicted`` its §6.5 result;
    ``local_target_m``/``target_source`` the active P_lg (None/'' in TRACK; q_e/'goal' for DWA); ``n_candidates`` /
    ``n_admissible`` / ``feasible`` / ``score`` of the IDWA/DWA decision (0/0/True/nan in TRACK);
    ``n_tracked`` detected moving obstacles; ``decision`` the full :class:`Decision` when
    ``record_decisions=True``.
    """

    t_s: float
    mode: str
    velocity_mps: np.ndarray
    cycle: bool
    collision_predicted: bool
    local_target_m: Optional[np.ndarray]
    target_source: str
    escape: bool
    n_candidates: int
    n_admissible: int
    feasible: bool
    score: float
    n_tracked: int
    decision: Optional[Decision] = None


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """Executed time-stamped trajectory and per-step records (spec §6.5, §7).

    ``trajectory`` (t_s, positions_m) with ``velocities_mps`` (N, 3) the state velocity at each sample (the
    velocity held over the step that ends there; 0 at t = 0). ``static_clearance_m`` / ``dynamic_clearance_m``
    (N,) Eq. 7 clearances of the payload at each executed sample against the static obstacles and the moving
    obstacles at their TRUE positions (+inf without obstacles); ``min_*`` their minima. ``modes`` the mode of
    each of the N − 1 steps; ``n_avoid_cycles`` cycles E that ended in AVOID; ``runtime_s`` wall-clock time
    of the execution loop.
    """

    trajectory: Trajectory
    velocities_mps: np.ndarray
    success: bool
    reason: str
    modes: Tuple[str, ...]
    n_avoid_cycles: int
    n_escapes: int
    static_clearance_m: np.ndarray
    dynamic_clearance_m: np.ndarray
    runtime_s: float
    steps: Tuple[StepRecord, ...]
    executor_mode: str
    path_length_m: float
    t_max_s: float

    @property
    def t_s(self) -> np.ndarray:
        return self.trajectory.t_s

    @property
    def positions_m(self) -> np.ndarray:
        return self.trajectory.positions_m

    @property
    def min_static_clearance_m(self) -> float:
        return float(np.min(self.static_clearance_m))

    @property
    def min_dynamic_clearance_m(self) -> float:
        return float(np.min(self.dynamic_clearance_m))

    @property
    def collided(self) -> bool:
        return self.min_static_clearance_m < 0.0 or self.min_dynamic_clearance_m < 0.0

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s

    @property
    def length_m(self) -> float:
        return self.trajectory.length_m


# ---------------------------------------------------------------------------------------------------
# Scenario helpers (Fig. 13 speed sweep)
# ---------------------------------------------------------------------------------------------------

def with_dynamic_speeds(scenario, *, speed_mps: Optional[float] = None, scale: Optional[float] = None):
    """The scenario with every moving obstacle's speed overridden (``speed_mps``) or multiplied
    (``scale``) (spec §10.4 Fig. 13 sweep). Exactly one of the two must be given."""
    if (speed_mps is None) == (scale is None):
        raise ValueError("with_dynamic_speeds: give exactly one of speed_mps or scale")
    value = non_negative(speed_mps, "speed_mps") if speed_mps is not None else non_negative(scale, "scale")
    dyn = tuple(replace(d, speed_mps=value if speed_mps is not None else d.speed_mps * value)
                for d in scenario.dynamic_obstacles)
    return replace(scenario, dynamic_obstacles=dyn)


def execute_with_dynamic_speeds(scenario, global_path_points, params: Optional[IdwaParams] = None,
                                rng: Optional[np.random.Generator] = None, *, speed_mps: Optional[float] = None,
                                scale: Optional[float] = None, **kwargs) -> ExecutionResult:
    """:func:`execute_path` on :func:`with_dynamic_speeds` (scenario, speed_mps=..., or scale=...)."""
    return execute_path(with_dynamic_speeds(scenario, speed_mps=speed_mps, scale=scale), global_path_points,
                        params, rng, **kwargs)


# ---------------------------------------------------------------------------------------------------
# The executor
# ---------------------------------------------------------------------------------------------------

class _TrueObstacles:
    """Eq. 7 clearance of the payload against the static and the TRUE moving obstacles at time t."""

    def __init__(self, world: LocalWorld, dynamic_obstacles):
        self.world = world
        self.dyn = tuple(dynamic_obstacles)
        self.base = ObstacleSet.from_shapes([d.shape for d in self.dyn]) if self.dyn else None

    def static(self, p: np.ndarray) -> float:
        return float(self.world.static_clearance(p))

    def dynamic(self, p: np.ndarray, t: float) -> float:
        if not self.dyn:
            return math.inf
        refs = np.stack([np.asarray(d.position_at(t), dtype=float) for d in self.dyn])
        return float(self.world.clearances(p, self.base.at_positions(refs)).min())


def _start_track(path: GlobalPath, p: np.ndarray, v: np.ndarray, s: float, pr: IdwaParams):
    """TRACK from arc length s with the current state (p, v): the law takes the forward tangential speed,
    the offset blend takes the rest of the position and velocity mismatch (module docstring)."""
    tan = path.tangent_at(s)
    vt = max(0.0, float(v @ tan))
    law = TrapezoidalProfile.from_state(s, vt, path.length_m, pr.v_nom_mps, pr.a_max_mps2)
    return law, _Offset.blend(p - path.point_at(s), v - vt * tan, pr.a_max_mps2, pr.cycle_s)


def schedule_scale(length_m: float, stamped_duration_s: float, params: IdwaParams) -> float:
    """How much slower than its own time law (params' v_nom, a_max over ``length_m``) the follower must run
    a path whose samples are stamped over ``stamped_duration_s``: min(1, law duration / stamped duration).
    A path is never run faster than its stamps; one stamped with the same law gives 1 (or a few per cent
    less: the stamps are of the planner's polyline, whose corners the samples cut)."""
    length = non_negative(length_m, "length_m")
    stamped = non_negative(stamped_duration_s, "stamped_duration_s")
    if length == 0.0 or stamped == 0.0:
        return 1.0
    law = float(TrapezoidalProfile(length, params.v_nom_mps, params.a_max_mps2).duration_s)
    return min(1.0, law / stamped)


def _check_endpoint(name: str, given: np.ndarray, expected, tol: float) -> None:
    e = np.asarray(expected, dtype=float)
    if float(np.linalg.norm(given - e)) > tol:
        raise ValueError(f"global_path_points: the {name} {given.tolist()} is not within ε_goal = {tol} of the "
                         f"scenario {name} {e.tolist()}")


class PathFollower:
    """The §6.5 procedure as an online stepper: one call of :meth:`step` = one Δt (spec §6.1).

    State: time ``t_s`` since the start, the payload reference ``position_m`` / ``velocity_mps``, the mode
    (``state``: TRACK / AVOID / REJOIN, or DWA), and the §6.5 bookkeeping (s_min, local target, stuck
    progress). Perception is the caller's: every step gets the current :class:`PredictedObstacles`
    (times in this follower's clock). :func:`execute_path` drives it in simulated time with the
    simulated tracker; the ``local_planner`` node drives it at the control rate with the obstacle
    tracker's messages. Modes and design choices: see the module docstring.

    ``start_m``/``start_velocity_mps`` default to the path start at rest; ``goal_m`` (default the path
    end) is where ``finished_reason`` reports 'reached' (within ε_goal).
    """

    def __init__(self, world: LocalWorld, path: GlobalPath, params: IdwaParams, *, mode: str = "idwa",
                 dwa_params: Optional[DwaParams] = None, goal_m=None):
        one_of(mode, "mode", EXECUTOR_MODES)
        if not isinstance(params, IdwaParams):
            raise ValueError(f"params: expected IdwaParams, got {type(params).__name__}")
        self.world, self.path, self.params, self.mode = world, path, params, mode
        self.dwa_params = DwaParams.from_idwa(params) if dwa_params is None else dwa_params
        self.planner = IdwaPlanner(world, params)
        self.goal_m = path.end_m.copy() if goal_m is None else np.asarray(goal_m, dtype=float).reshape(3)
        L = path.length_m
        self.t_max_s = params.time_limit_factor * L / params.v_nom_mps
        self.position_m = path.start_m.copy()
        self.velocity_mps = np.zeros(3)
        self.k = 0
        self.state = MODE_DWA if mode == "dwa" else MODE_TRACK
        self._law = TrapezoidalProfile(L, params.v_nom_mps, params.a_max_mps2)
        self._offset = _Offset.zero()
        self._tau = 0.0
        self.s_min_m = 0.0
        self._target: Optional[np.ndarray] = None
        self._target_source = ""
        self._escape_left = 0
        self.n_avoid_cycles = 0
        self.n_escapes = 0
        self._progress: List[float] = []
        self._last_approach = math.inf
        self.reason = ""

    @property
    def t_s(self) -> float:
        return self.k * self.params.dt_s

    def finished_reason(self, eps: float = 1e-9) -> str:
        """'reached' within ε_goal of the goal, 'timeout' after t_max = factor·L/v_nom, 'stuck' once
        :meth:`step` found no progress, else ''."""
        if self.reason:
            return self.reason
        if float(np.linalg.norm(self.position_m - self.goal_m)) <= self.params.goal_tolerance_m:
            return "reached"
        if self.t_s > self.t_max_s + eps:
            return "timeout"
        return ""

    def step(self, predicted: PredictedObstacles, *, record_decision: bool = False) -> Optional[StepRecord]:
        """Advance one Δt; returns the step's record, or None when the run ends 'stuck' (``reason``)."""
        pr, path, planner = self.params, self.path, self.planner
        dt, a_max, v_nom, L = pr.dt_s, pr.a_max_mps2, pr.v_nom_mps, path.length_m
        p, v, t, k = self.position_m, self.velocity_mps, self.t_s, self.k
        mode, state = self.mode, self.state
        is_cycle = k % pr.cycle_steps == 0
        collision_predicted = False
        escape_now = False
        # ---- cycle E (§6.5)
        if mode == "idwa" and is_cycle:
            if state == MODE_TRACK:
                law_p, tau_p, off_p = self._law, self._tau, self._offset
            else:
                s_proj, _ = path.project(p, self.s_min_m)
                law_p = TrapezoidalProfile.from_state(s_proj, float(v @ path.tangent_at(s_proj)), L, v_nom, a_max)
                tau_p, off_p = 0.0, _Offset.zero()
            rel = dt * np.arange(pr.prediction_cycles * pr.cycle_steps + 1)
            pred_pos = path.point_at(law_p.arc_length_at(tau_p + rel)) + off_p.at(tau_p + rel)
            collision_predicted, _ = planner.path_collision_predicted(pred_pos, t + rel, predicted)
            s_star, dev = path.project(p, self.s_min_m)
            if self._escape_left > 0 and (collision_predicted or dev > pr.join_tolerance_m):
                state = MODE_AVOID
                self._escape_left -= 1
                self.n_avoid_cycles += 1
            elif collision_predicted:
                state = MODE_AVOID
                self.n_avoid_cycles += 1
                lt = planner.local_target(p, t, path, self.s_min_m, predicted)
                self._target, self._target_source = lt.point_m, lt.source
            elif state in (MODE_AVOID, MODE_REJOIN) and dev > pr.join_tolerance_m:
                state = MODE_REJOIN
                self._target, self._target_source = lookahead_point(path, p, self.s_min_m, pr)[0], "global"
                self._escape_left = 0
            else:
                if state != MODE_TRACK:
                    self._law, self._offset = _start_track(path, p, v, s_star, pr)
                    self._tau = 0.0
                state = MODE_TRACK
                self._target, self._target_source = None, ""
                self._escape_left = 0
            # stuck detection and escape (outside TRACK)
            if state == MODE_TRACK:
                self._progress.clear()
            else:
                ctg, _ = path.cost_to_go(p, self.s_min_m)
                self._progress.append(ctg)
                prog, kc = self._progress, pr.stuck_cycles
                if len(prog) > pr.stuck_fail_cycles and prog[-1 - pr.stuck_fail_cycles] - ctg < pr.stuck_progress_m:
                    self.state, self.reason = state, "stuck"
                    return None
                if self._escape_left == 0 and len(prog) > kc and prog[-1 - kc] - ctg < pr.stuck_progress_m \
                        and self._last_approach < pr.stuck_speed_mps:
                    lt = planner.escape_target(p, t, path, self.s_min_m, predicted)
                    self._target, self._target_source = lt.point_m, lt.source
                    if state != MODE_AVOID:
                        self.n_avoid_cycles += 1
                    state = MODE_AVOID
                    self._escape_left = pr.escape_hold_cycles
                    escape_now = True
                    self.n_escapes += 1
        elif mode == "dwa" and is_cycle:
            self._progress.append(float(np.linalg.norm(p - self.goal_m)))
            prog = self._progress
            if len(prog) > pr.stuck_fail_cycles and prog[-1 - pr.stuck_fail_cycles] - prog[-1] < pr.stuck_progress_m:
                self.reason = "stuck"
                return None

        # ---- one Δt step
        decision: Optional[Decision] = None
        if state == MODE_TRACK:
            self._tau += dt
            s = float(self._law.arc_length_at(self._tau))
            p_new = path.point_at(s) + self._offset.at(self._tau)
            v_new = (p_new - p) / dt
            self.s_min_m = max(self.s_min_m, s)
        else:
            if state == MODE_DWA:
                decision = dwa_decide(self.world, p, v, t, self.goal_m, predicted, self.dwa_params)
            else:
                decision = planner.decide(p, v, t, self._target, predicted)
                self._last_approach = decision.selected_approach_speed_mps
            v_new = decision.velocity_mps.copy()
            p_new = p + v_new * dt
            if state != MODE_DWA:
                s_proj, _ = path.project(p_new, self.s_min_m)
                self.s_min_m = max(self.s_min_m, s_proj)
        if state == MODE_DWA:
            rec_target, rec_source = self.goal_m.copy(), "goal"
        elif state == MODE_TRACK or self._target is None:
            rec_target, rec_source = None, ""
        else:
            rec_target, rec_source = self._target.copy(), self._target_source
        rec = StepRecord(
            t, state, v_new, is_cycle and mode == "idwa", collision_predicted, rec_target, rec_source, escape_now,
            0 if decision is None else decision.n_candidates, 0 if decision is None else decision.n_admissible,
            True if decision is None else decision.feasible,
            math.nan if decision is None else float(decision.total_score[decision.selected_index]),
            predicted.n_obstacles, decision if record_decision else None)
        self.k = k + 1
        self.position_m, self.velocity_mps = p_new, v_new
        # REJOIN within ε_join of Γ → TRACK from the projection (blended offset, see module docstring)
        if state == MODE_REJOIN:
            s_proj, dev = path.project(p_new, self.s_min_m)
            if dev <= pr.join_tolerance_m:
                self._law, self._offset = _start_track(path, p_new, v_new, s_proj, pr)
                self._tau = 0.0
                state = MODE_TRACK
                self._target, self._target_source = None, ""
                self._progress.clear()
        self.state = state
        return rec


def execute_path(scenario, global_path_points, params: Optional[IdwaParams] = None,
                 rng: Optional[np.random.Generator] = None, *, mode: str = "idwa",
                 tracker_params: Optional[TrackerParams] = None, collision_mode: str = "exact",
                 dwa_params: Optional[DwaParams] = None, record_decisions: bool = False) -> ExecutionResult:
    """Execute ``global_path_points`` (M, 3) from the scenario start in simulated time (spec §6.5, §7).

    Args:
        scenario: a :class:`mcss_core.config.Scenario` (static obstacles known; moving ones seen via the
            tracker only).
        global_path_points: Γ as a polyline; its ends must be within ε_goal of the scenario start/goal.
        params: IDWA parameters (default :class:`IdwaParams`).
        rng: generator for the tracker noise (required unless ``mode='track_only'``).
        mode: 'idwa' (default), 'track_only' or 'dwa'.
        tracker_params: default ``TrackerParams(rate_hz=1/E, sensing_radius_m=params.sensing_radius_m)``.
        collision_mode: 'exact' (default) or 'paper' (§3.2), for IDWA's clearances and the true check.
        dwa_params: for mode 'dwa' (default ``DwaParams.from_idwa(params)``).
        record_decisions: keep every full :class:`Decision` in the step records.
    """
    one_of(mode, "mode", EXECUTOR_MODES)
    pr = IdwaParams() if params is None else params
    if not isinstance(pr, IdwaParams):
        raise ValueError(f"params: expected IdwaParams, got {type(pr).__name__}")
    if rng is None and mode != "track_only":
        raise ValueError("rng: a numpy.random.Generator is required for the tracker noise")
    if rng is not None:
        check_rng(rng)
    path = GlobalPath(global_path_points)
    _check_endpoint("start", path.start_m, scenario.start_m, pr.goal_tolerance_m)
    _check_endpoint("goal", path.end_m, scenario.goal_m, pr.goal_tolerance_m)
    tp = TrackerParams(rate_hz=1.0 / pr.cycle_s, sensing_radius_m=pr.sensing_radius_m) \
        if tracker_params is None else tracker_params
    dp = DwaParams.from_idwa(pr) if dwa_params is None else dwa_params
    if mode == "dwa" and abs(dp.dt_s - pr.dt_s) > 1e-12:
        raise ValueError(f"dwa_params.dt_s: must equal params.dt_s = {pr.dt_s}, got {dp.dt_s}")

    world = LocalWorld.from_scenario(scenario, collision_mode)
    truth = _TrueObstacles(world, scenario.dynamic_obstacles)
    dyn = scenario.dynamic_obstacles
    follower = PathFollower(world, path, pr, mode=mode, dwa_params=dp, goal_m=scenario.goal_m)
    eps = 1e-9

    wall0 = time.perf_counter()
    p = follower.position_m
    times: List[float] = [0.0]
    positions: List[np.ndarray] = [p.copy()]
    velocities: List[np.ndarray] = [follower.velocity_mps.copy()]
    clear_s: List[float] = [truth.static(p)]
    clear_d: List[float] = [truth.dynamic(p, 0.0)]
    steps: List[StepRecord] = []
    tracker = ObstacleTracker(tp)
    predicted = PredictedObstacles.empty()

    def done_reason() -> str:
        if clear_s[-1] < 0.0 or clear_d[-1] < 0.0:
            return "collision"
        return follower.finished_reason(eps)

    reason = done_reason()
    while not reason:
        # ---- perception (tracker rate)
        t = follower.t_s
        if mode != "track_only" and tracker.due(t):
            tracker = tracker.observe(t, follower.position_m, dyn, rng)
            predicted = tracker.predict(dyn)
        rec = follower.step(predicted, record_decision=record_decisions)
        if rec is None:  # stuck
            reason = follower.reason
            break
        steps.append(rec)
        p = follower.position_m
        times.append(follower.t_s)
        positions.append(p.copy())
        velocities.append(follower.velocity_mps.copy())
        clear_s.append(truth.static(p))
        clear_d.append(truth.dynamic(p, follower.t_s))
        reason = done_reason()

    runtime = time.perf_counter() - wall0
    vel = np.asarray(velocities)
    vel.setflags(write=False)
    cs = np.asarray(clear_s)
    cd = np.asarray(clear_d)
    cs.setflags(write=False)
    cd.setflags(write=False)
    return ExecutionResult(
        trajectory=Trajectory(np.asarray(times), np.asarray(positions)), velocities_mps=vel,
        success=reason == "reached", reason=reason, modes=tuple(s.mode for s in steps),
        n_avoid_cycles=follower.n_avoid_cycles, n_escapes=follower.n_escapes, static_clearance_m=cs, dynamic_clearance_m=cd,
        runtime_s=runtime, steps=tuple(steps), executor_mode=mode, path_length_m=path.length_m,
        t_max_s=follower.t_max_s)
