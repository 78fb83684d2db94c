"""Global planning of the object path: problem set-up, optimiser run, time law and evaluation (spec §4,
§5, §7, §9, §10.1).

`plan_global` plans with one of the registered optimisers on F_obj, runs the path at the trapezoidal
time law and evaluates the executed samples the same way for every algorithm: F_obj with P_dyn on at
the actual time stamps (spec §7), and collisions and clearances with EXACT geometry whatever collision
model the planner optimised (so a planner tuned to the paper's bounding-size criterion is still judged
on the true shapes).

Offline baselines (and SDBO alone) see the moving obstacles' known motion: P_dyn with t = s/v_nom
(spec §7 DESIGN CHOICE). SDBO–IDWA plans on the static obstacles only and executes with IDWA.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Callable, Mapping, Optional, Tuple

import numpy as np

from mcss_core.config import Scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_core.trajectory import Trajectory, time_parametrise
from mcss_core.validation import integer, one_of, positive

from .fitness import FitnessTerms, FitnessWeights, PathFitness
from .optim import Termination, available_algorithms, minimize
from .optim.base import OptimResult
from .path import PathEncoding

GLOBAL_ALGORITHMS: Tuple[str, ...] = ("sdbo", "dbo", "pso", "idbo")
#: Planners that are a trained policy, not an optimiser of F_obj (run by their own function:
#: 'dqn' -> mcss_planning.dqn.policy.plan_dqn, spec §9.1). iterations/population do not apply to them.
POLICY_ALGORITHMS: Tuple[str, ...] = ("dqn",)


@dataclass(frozen=True)
class PlanRequest:
    """What to plan and how (defaults: spec §1.2, §4, §11)."""

    algorithm: str = "sdbo"
    seed: int = 0
    iterations: int = 100
    population: int = 30
    collision_mode: str = "exact"        # what the planner optimises: 'exact' shapes or 'paper' (Eq. 7)
    n_waypoints: int = 4
    n_samples: int = 100
    v_nom_mps: float = 0.3
    a_max_mps2: float = 0.5
    dt_s: float = 0.1
    see_dynamic: bool = True             # offline planners know the moving obstacles' motion (spec §7)
    cable_check: bool = False            # cables and robot ends in F_obj (spec: off in the global stage)
    algorithm_options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        known = tuple(available_algorithms()) + POLICY_ALGORITHMS
        if self.algorithm not in known:
            raise McssError(ErrorCode.UNKNOWN_PLANNER,
                            f"algorithm: {self.algorithm!r} is not one of {', '.join(known)}")
        one_of(self.collision_mode, "collision_mode", ("exact", "paper"))
        for name in ("iterations", "population", "n_waypoints", "n_samples"):   # checked, kept as given
            integer(getattr(self, name), name, ge=1)
        for name in ("v_nom_mps", "a_max_mps2", "dt_s"):
            positive(getattr(self, name), name)
        object.__setattr__(self, "algorithm_options", MappingProxyType(dict(self.algorithm_options)))


@dataclass(frozen=True)
class CollisionEvent:
    """A contiguous run of executed samples in which the payload violates Eq. 7 against one obstacle."""

    obstacle: str        # "static[3]" or the moving obstacle's id
    t_start_s: float
    t_end_s: float
    max_depth_m: float   # deepest violation of the clearance (s_th included), m


@dataclass(frozen=True)
class ExecutedEvaluation:
    """How an executed object trajectory scores (spec §10.1, §10.8)."""

    terms: FitnessTerms              # F_obj on the executed samples (planner's collision model)
    collisions: int                  # number of collision events (exact geometry, static + moving)
    events: Tuple[CollisionEvent, ...]
    min_clearance_m: float           # min over samples of the clearance to any obstacle (exact), m
    min_static_clearance_m: float
    min_dynamic_clearance_m: float   # +inf without moving obstacles
    reached_goal: bool

    @property
    def fitness(self) -> float:
        return float(self.terms.fitness[0])

    @property
    def length_m(self) -> float:
        return float(self.terms.length_m[0])


@dataclass(frozen=True)
class PlanOutcome:
    request: PlanRequest
    scenario: Scenario
    success: bool
    error_code: ErrorCode
    error_message: str
    runtime_s: float                 # planning start to trajectory ready, wall clock
    optim: Optional[OptimResult]
    path_points_m: Optional[np.ndarray]
    trajectory: Optional[Trajectory]
    evaluation: Optional[ExecutedEvaluation]
    algorithm_label: str = ""


def make_fitness(scenario: Scenario, request: PlanRequest, stability: Optional[Callable] = None,
                 include_dynamic: Optional[bool] = None,
                 weights: FitnessWeights = FitnessWeights(), anchors: Optional[Callable] = None) -> PathFitness:
    """F_obj for a request. With request.cable_check, `anchors` (object positions -> robot ends, e.g.
    StabilityMap.translated_ends) is required: no silent fallback to a payload-only check."""
    if request.cable_check and anchors is None:
        raise ValueError("cable_check: needs an anchors function (e.g. StabilityMap.translated_ends)")
    encoding = PathEncoding(scenario.start_m, scenario.goal_m, request.n_waypoints, request.n_samples)
    return PathFitness(scenario, encoding, collision_mode=request.collision_mode, stability=stability,
                       include_dynamic=request.see_dynamic if include_dynamic is None else include_dynamic,
                       v_nom_mps=request.v_nom_mps, a_max_mps2=request.a_max_mps2, weights=weights,
                       anchors=anchors if request.cable_check else None)


def check_endpoints(scenario: Scenario, start_m=None, goal_m=None) -> None:
    """Raise McssError for a non-finite, out-of-workspace or occupied start or goal (exact geometry)."""
    start = np.asarray(scenario.start_m if start_m is None else start_m, dtype=float)
    goal = np.asarray(scenario.goal_m if goal_m is None else goal_m, dtype=float)
    for name, p in (("start", start), ("goal", goal)):
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise McssError(ErrorCode.INVALID_GOAL, f"{name}: expected 3 finite coordinates, got {p.tolist()}")
        if not bool(scenario.workspace.contains(p)):
            raise McssError(ErrorCode.OUTSIDE_WORKSPACE,
                            f"{name} {p.tolist()} is outside the workspace "
                            f"{list(scenario.workspace.min_m)}..{list(scenario.workspace.max_m)}")
    probe = PathFitness(scenario, PathEncoding(start, goal), collision_mode="exact")
    for name, p, code in (("start", start, ErrorCode.START_OCCUPIED), ("goal", goal, ErrorCode.GOAL_OCCUPIED)):
        c = min(float(probe.static_clearance(p[None])[0]), float(p[2] - probe.floor_z_m))
        if c < 0.0:
            raise McssError(code, f"the object at the {name} {p.tolist()} is {-c:.3f} m inside the safety "
                                  f"margin of a static obstacle or of the floor")


def _events(times: np.ndarray, clearance: np.ndarray, names) -> Tuple[CollisionEvent, ...]:
    """Contiguous runs of clearance < 0 per obstacle column -> events, in time order."""
    out = []
    bad = clearance < 0.0
    for j in np.nonzero(bad.any(axis=0))[0]:
        col = bad[:, j].astype(np.int8)
        edges = np.diff(np.concatenate([[0], col, [0]]))
        for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]):
            out.append(CollisionEvent(names[j], float(times[a]), float(times[b - 1]),
                                      float(-clearance[a:b, j].min())))
    return tuple(sorted(out, key=lambda e: (e.t_start_s, e.obstacle)))


def evaluate_trajectory(scenario: Scenario, trajectory: Trajectory, fitness: PathFitness,
                        goal_tolerance_m: float = 0.05) -> ExecutedEvaluation:
    """Score an executed trajectory: F_obj with P_dyn on at its time stamps, exact collisions."""
    from mcss_core.geometry import body_distances

    H = trajectory.positions_m
    t = trajectory.t_s
    terms = fitness.terms_of_samples(H[None], t[None], with_dynamic=True)
    margin = scenario.rig.safety_margin_m
    body = fitness.body
    cols, names = [], []
    if scenario.static_obstacles:
        cols.append(body_distances(H, body, fitness.world.static, "exact") - margin)
        names += [f"static[{i}]" for i in range(len(scenario.static_obstacles))]
    cols.append((H[:, 2] - fitness.floor_z_m)[:, None])  # the floor is a physical surface
    names.append("floor")
    n_static = len(names)
    if scenario.dynamic_obstacles:
        moving = fitness.world.dynamic_at(t)
        cols.append(body_distances(H[:, None, :], body, moving, "exact")[:, 0, :] - margin)
        names += [d.id for d in scenario.dynamic_obstacles]
    clear = np.concatenate(cols, axis=1)
    events = _events(t, clear, names)
    min_static = float(clear[:, :n_static].min())
    min_dyn = float(clear[:, n_static:].min()) if clear.shape[1] > n_static else float("inf")
    reached = bool(np.linalg.norm(H[-1] - np.asarray(scenario.goal_m)) <= goal_tolerance_m)
    return ExecutedEvaluation(terms=terms, collisions=len(events), events=events,
                              min_clearance_m=min(min_static, min_dyn), min_static_clearance_m=min_static,
                              min_dynamic_clearance_m=min_dyn, reached_goal=reached)


def plan_global(scenario: Scenario, request: PlanRequest, stability: Optional[Callable] = None,
                callback: Optional[Callable[[int, float], Optional[bool]]] = None,
                anchors: Optional[Callable] = None) -> PlanOutcome:
    """Plan, time-parametrise and evaluate one global path. Endpoint problems are returned as a failed
    outcome with their error code (never raised), so batch runs keep going."""
    if request.algorithm in POLICY_ALGORITHMS:
        raise ValueError(f"algorithm: {request.algorithm!r} is a trained policy, not an optimiser: plan it with "
                         "mcss_planning.dqn.policy.plan_dqn")
    t0 = time.perf_counter()
    try:
        check_endpoints(scenario)
    except McssError as exc:
        return PlanOutcome(request, scenario, False, exc.code, exc.message, time.perf_counter() - t0,
                           None, None, None, None)
    fit = make_fitness(scenario, request, stability, anchors=anchors)
    if request.cable_check:
        ends_pen = fit.cable_and_end_penetration(np.stack([scenario.start_m, scenario.goal_m])[None].astype(float))[0]
        for name, pen, code in (("start", ends_pen[0], ErrorCode.START_OCCUPIED),
                                ("goal", ends_pen[1], ErrorCode.GOAL_OCCUPIED)):
            if pen > 0.0:
                return PlanOutcome(request, scenario, False, code,
                                   f"with the least-variance robot ends at the {name}, a cable or robot end is "
                                   f"{pen:.3f} m inside the safety margin of a static obstacle",
                                   time.perf_counter() - t0, None, None, None, None)
    rng = np.random.default_rng(request.seed)
    res = minimize(request.algorithm, fit.problem(), Termination(max_iterations=request.iterations), rng,
                   population=request.population, callback=callback, **dict(request.algorithm_options))
    samples = fit.encoding.sample(res.best_x[None])[0]
    traj = time_parametrise(samples, request.v_nom_mps, request.a_max_mps2, request.dt_s)
    runtime = time.perf_counter() - t0
    # the reported F_obj is the spec's (payload only) whatever the planner also checked
    eval_fit = make_fitness(scenario, replace(request, cable_check=False), stability) if request.cable_check else fit
    ev = evaluate_trajectory(scenario, traj, eval_fit)
    ok = ev.collisions == 0 and ev.reached_goal and float(ev.terms.bounds[0]) == 0.0
    code = ErrorCode.NONE if ok else ErrorCode.NO_VALID_PATH
    msg = "" if ok else _failure_message(ev)
    return PlanOutcome(request, scenario, ok, code, msg, runtime, res, samples, traj, ev, res.label)


def _failure_message(ev: ExecutedEvaluation) -> str:
    parts = []
    if ev.collisions:
        first = ev.events[0]
        parts.append(f"{ev.collisions} collision event(s), first with {first.obstacle} at "
                     f"t={first.t_start_s:.1f} s ({first.max_depth_m * 100:.1f} cm deep)")
    if float(ev.terms.bounds[0]) > 0:
        parts.append("the path leaves the workspace")
    if not ev.reached_goal:
        parts.append("the trajectory does not end at the goal")
    return "; ".join(parts) or "no valid path"
