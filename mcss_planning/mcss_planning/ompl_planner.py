"""Sampling-based baselines from OMPL (RRT*, Informed RRT*, BIT*) on the same scenarios (issue: global
planning, side-by-side comparison). Pure: no ROS.

The state space is the object's centre in the workspace box (the floor raised by the payload's half
height + s_th, as for the metaheuristics); a state is valid when the payload keeps the safety margin to
every static obstacle under the same collision model the metaheuristics optimise. The objective is path
length; each planner gets a wall-clock budget. OMPL plans in R³ without time, so it does not see the
moving obstacles: its executed path is evaluated against them like every other planner's, and the result
says so. The solution is run at the same trapezoidal time law and evaluated by planners.evaluate_trajectory.
"""
from __future__ import annotations

import time
from typing import Callable, Optional

import numpy as np

from mcss_core.config import Scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_core.trajectory import time_parametrise

from .planners import PlanOutcome, PlanRequest, check_endpoints, evaluate_trajectory, make_fitness

OMPL_PLANNERS = {"rrtstar": "RRTstar", "informed_rrtstar": "InformedRRTstar", "bitstar": "BITstar"}


def plan_ompl(scenario: Scenario, planner: str, time_budget_s: float, seed: int,
              request: PlanRequest = PlanRequest(), stability: Optional[Callable] = None,
              resolution_m: float = 0.02) -> PlanOutcome:
    """Plan with one OMPL planner for `time_budget_s` seconds; evaluate like plan_global."""
    try:
        import ompl.base as ob
        import ompl.geometric as og
        import ompl.util as ou
    except ImportError as exc:  # a declared dependency: its absence is an install error, not a skip
        raise McssError(ErrorCode.UNKNOWN_PLANNER, f"ompl is not importable: {exc}") from exc
    if planner not in OMPL_PLANNERS:
        raise McssError(ErrorCode.UNKNOWN_PLANNER,
                        f"planner {planner!r} is not one of {', '.join(OMPL_PLANNERS)}")
    if not time_budget_s > 0:
        raise ValueError(f"time_budget_s: expected > 0, got {time_budget_s}")
    t0 = time.perf_counter()
    label = f"OMPL {OMPL_PLANNERS[planner]}"
    try:
        check_endpoints(scenario)
    except McssError as exc:
        return PlanOutcome(request, scenario, False, exc.code, exc.message, time.perf_counter() - t0,
                           None, None, None, None, label)
    fit = make_fitness(scenario, request, stability, include_dynamic=False)
    ou.RNG.setSeed(int(seed) & 0x7FFFFFFF or 1)
    ou.setLogLevel(ou.LOG_NONE)
    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for i in range(3):
        bounds.setLow(i, float(fit.centre_lo[i]))
        bounds.setHigh(i, float(fit.hi[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    pen = fit.point_penetration_checker()

    def valid(state) -> bool:
        return pen(state[0], state[1], state[2]) <= 0.0

    ss.setStateValidityChecker(valid)
    extent = float(np.linalg.norm(fit.hi - fit.centre_lo))
    ss.getSpaceInformation().setStateValidityCheckingResolution(resolution_m / extent)
    start, goal = space.allocState(), space.allocState()
    for i in range(3):
        start[i] = float(scenario.start_m[i])
        goal[i] = float(scenario.goal_m[i])
    ss.setStartAndGoalStates(start, goal)
    si = ss.getSpaceInformation()
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, OMPL_PLANNERS[planner])(si))
    status = ss.solve(float(time_budget_s))
    exact = ss.haveExactSolutionPath()
    if not (status and exact):
        return PlanOutcome(request, scenario, False, ErrorCode.NO_VALID_PATH,
                           f"{label} found no exact solution in {time_budget_s:.2f} s",
                           time.perf_counter() - t0, None, None, None, None, label)
    path = ss.getSolutionPath()
    pts = np.array([[path.getState(i)[j] for j in range(3)] for i in range(path.getStateCount())])
    traj = time_parametrise(pts, request.v_nom_mps, request.a_max_mps2, request.dt_s)
    runtime = time.perf_counter() - t0
    ev = evaluate_trajectory(scenario, traj, fit)
    ok = ev.collisions == 0 and ev.reached_goal
    msg = "" if ok else f"{ev.collisions} collision event(s) (OMPL plans without the moving obstacles)"
    return PlanOutcome(request, scenario, ok, ErrorCode.NONE if ok else ErrorCode.NO_VALID_PATH, msg,
                       runtime, None, pts, traj, ev, label)
