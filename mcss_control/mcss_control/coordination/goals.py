"""The checks of a MoveObject goal before anything moves (the mission node's, pure): the goal's own fields,
then start and goal in the workspace and free, and a feasible configuration at the goal."""
from __future__ import annotations

from typing import Tuple

import numpy as np

from mcss_core import validation as val
from mcss_core.config import Scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_planning.planners import check_endpoints

from .configuration import solve_configuration
from .results import ConfigurationResult

__all__ = ["check_goal_fields", "check_move_goal"]


def check_goal_fields(goal_m, planner_id: str = "", speed_limit_mps: float = 0.0,
                      planners: Tuple[str, ...] = ()) -> np.ndarray:
    """The checks of a MoveObject goal that need nothing but the goal: 3 finite coordinates, a known
    planner id ('' = the default), speed_limit_mps finite, >= 0 and 0 (a per-goal cap is not supported).
    Returns the goal; raises :class:`McssError` naming the field."""
    try:
        goal = val.vector3(val.array(goal_m, "goal", finite=False).reshape(-1), "goal")
    except ValueError as exc:
        raise McssError(ErrorCode.INVALID_GOAL, str(exc)) from None
    if not isinstance(planner_id, str):
        raise McssError(ErrorCode.UNKNOWN_PLANNER, f"planner_id: expected a string, got {planner_id!r}")
    if planner_id and planner_id not in planners:
        raise McssError(ErrorCode.UNKNOWN_PLANNER, f"planner_id: {planner_id!r} is not one of {', '.join(planners)}")
    try:
        v = val.non_negative(speed_limit_mps, "speed_limit_mps")
    except ValueError as exc:
        raise McssError(ErrorCode.INVALID_GOAL, str(exc)) from None
    if v > 0:
        raise McssError(ErrorCode.INVALID_GOAL, "speed_limit_mps: a per-goal speed cap is not supported yet; "
                                                "send 0 (the configured v_nom/v_max apply)")
    return goal


def check_move_goal(scenario: Scenario, start_m, goal_m, planner_id: str = "", speed_limit_mps: float = 0.0,
                    planners: Tuple[str, ...] = ()) -> ConfigurationResult:
    """The checks of a MoveObject goal before anything moves (the mission's, pure):
    :func:`check_goal_fields`, then start and goal inside the workspace and clear of static obstacles
    (exact Eq. 7), and a feasible configuration at the goal (reach, joint limits, tensions in [T_min,
    T_max]). Returns the goal's configuration; raises :class:`McssError` with the error code and a
    message naming the field, and nothing else for any input (fuzzed in the tests)."""
    goal = check_goal_fields(goal_m, planner_id, speed_limit_mps, planners)
    check_endpoints(scenario, start_m, goal)
    conf = solve_configuration(scenario.rig, goal)
    if not conf.feasible:
        raise McssError(conf.error_code, f"goal {goal.tolist()}: {conf.reason}")
    return conf
