"""SDBO–IDWA (spec §7): SDBO on the static obstacles, then execution with IDWA while the moving
obstacles move; and the plain-DWA comparison (no global guidance). Pure: no ROS.

The executed, time-stamped trajectory is the result. It is scored exactly like every other planner's
(planners.evaluate_trajectory: F_obj with P_dyn on at its time stamps, exact-geometry collisions), and the
runtime counts planning and the whole simulated execution loop (spec §10.1: "from planning start to goal
reached").
"""
from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable, Optional

import numpy as np

from mcss_core.config import Scenario
from mcss_core.errors import ErrorCode, McssError

from .executor import execute_path
from .idwa import IdwaParams
from .planners import PlanOutcome, PlanRequest, check_endpoints, evaluate_trajectory, make_fitness, plan_global
from .tracking import TrackerParams


def _lab_like(scenario: Scenario) -> bool:
    return scenario.rig.cable.length_m < 2.0


def default_idwa_params(scenario: Scenario) -> IdwaParams:
    """The spec §6.1 defaults, or their lab values for the small rig."""
    return IdwaParams.lab() if _lab_like(scenario) else IdwaParams()


def plan_sdbo_idwa(scenario: Scenario, request: PlanRequest, stability: Optional[Callable] = None,
                   mode: str = "idwa", idwa_params: Optional[IdwaParams] = None,
                   tracker_params: Optional[TrackerParams] = None,
                   anchors: Optional[Callable] = None) -> PlanOutcome:
    """Plan with request.algorithm (SDBO by default) on the static obstacles only, execute with IDWA
    (mode 'idwa'), or follow the path blindly ('track_only'), or ignore it and run the classic DWA
    toward the goal ('dwa')."""
    t0 = time.perf_counter()
    label = {"idwa": f"{request.algorithm.upper()}–IDWA", "track_only": f"{request.algorithm.upper()} tracked",
             "dwa": "DWA"}[mode]
    try:
        check_endpoints(scenario)
    except McssError as exc:
        return PlanOutcome(request, scenario, False, exc.code, exc.message, time.perf_counter() - t0,
                           None, None, None, None, label)
    static_req = replace(request, see_dynamic=False)
    if mode == "dwa":
        glob = None
        path = np.stack([np.asarray(scenario.start_m, float), np.asarray(scenario.goal_m, float)])
    else:
        glob = plan_global(scenario, static_req, stability, anchors=anchors)
        if glob.path_points_m is None:
            return replace(glob, algorithm_label=label, runtime_s=time.perf_counter() - t0)
        path = glob.path_points_m
    params = idwa_params or default_idwa_params(scenario)
    if tracker_params is None and _lab_like(scenario):
        tracker_params = TrackerParams.lab()
    rng = np.random.default_rng([request.seed, 7])  # tracker noise stream, apart from the optimiser's
    ex = execute_path(scenario, path, params, rng, mode=mode, tracker_params=tracker_params,
                      collision_mode=request.collision_mode)
    runtime = time.perf_counter() - t0
    fit = make_fitness(scenario, replace(request, cable_check=False), stability)
    ev = evaluate_trajectory(scenario, ex.trajectory, fit, goal_tolerance_m=params.goal_tolerance_m + 1e-9)
    ok = ev.collisions == 0 and ev.reached_goal and ex.success
    if ok:
        code, msg = ErrorCode.NONE, ""
    else:
        code = ErrorCode.TIMEOUT if ex.reason == "timeout" else (
            ErrorCode.COLLISION if ev.collisions else ErrorCode.NO_VALID_PATH)
        msg = f"execution ended with '{ex.reason}'" + (f"; {ev.collisions} collision event(s)" if ev.collisions else "")
    return PlanOutcome(request, scenario, ok, code, msg, runtime, glob.optim if glob else None, path,
                       ex.trajectory, ev, label)
