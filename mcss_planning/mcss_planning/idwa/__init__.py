"""IDWA, the improved dynamic window approach (spec §6, Eqs. 16–19): parameters, local world and global
path, velocity window and rollout (§6.2), critics and scoring (§6.3), local target (§6.4) and one planner
decision (§6.5). Pure numpy; the DWA baseline (:mod:`mcss_planning.dwa`) reuses these modules.
"""
from .clearance import KernelObstacles, body_parameters, grid_clearances, point_clearances
from .critics import (CriticContext, CriticScore, DynamicClearanceCritic, HeadingCritic, StaticClearanceCritic,
                      VelocityCritic, score_candidates)
from .decision import Decision, make_decision
from .global_path import GlobalPath
from .params import IdwaParams, WindowPlannerParams, horizon_steps, stop_steps
from .planner import MODE_AVOID, MODE_REJOIN, MODE_TRACK, IdwaPlanner, decision_inputs
from .rollout import Rollout, Scene, rollout, rollout_core, rollout_parts, scene_at, window_centre_path
from .target import LocalTarget, escape_target, fibonacci_sphere, lookahead_point, select_local_target
from .window import VelocityWindow, proximity_speed_limit, velocity_window, window_axes, window_from_axes
from .world import LocalWorld

__all__ = [
    "MODE_TRACK", "MODE_AVOID", "MODE_REJOIN", "IdwaParams", "GlobalPath", "LocalWorld", "VelocityWindow",
    "Rollout", "CriticContext", "CriticScore", "HeadingCritic", "VelocityCritic", "StaticClearanceCritic",
    "DynamicClearanceCritic", "Decision", "LocalTarget", "IdwaPlanner", "fibonacci_sphere",
    "velocity_window", "rollout", "score_candidates", "make_decision", "select_local_target",
    "escape_target", "proximity_speed_limit",
    # building blocks shared with the DWA baseline and the executor
    "WindowPlannerParams", "horizon_steps", "stop_steps", "decision_inputs", "lookahead_point",
    "window_axes", "window_from_axes", "Scene", "scene_at", "window_centre_path", "rollout_parts",
    "rollout_core", "KernelObstacles", "body_parameters", "grid_clearances", "point_clearances",
]
