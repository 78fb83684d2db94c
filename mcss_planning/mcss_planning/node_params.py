"""The parameters of the planning nodes (global_planner, local_planner): one definition each.

A parameter that is a field of a pure settings dataclass (:class:`mcss_planning.idwa.IdwaParams`) takes
its default from that field (:func:`mcss_core.params.field_spec`); the others are defined here. The
nodes declare exactly these (name, type, default, description, range) and
``mcss_control/config/mcss.yaml`` is checked against them by a test. Pure: no ROS import.
"""
from __future__ import annotations

from typing import Tuple

from mcss_core.params import WORLD_PARAMS, ParamSpec, field_spec
from mcss_planning.idwa import IdwaParams
from mcss_planning.planners import GLOBAL_ALGORITHMS

__all__ = ["GLOBAL_PLANNER_PARAMS", "LOCAL_PLANNER_PARAMS", "LOCAL_PLANNER_MODES"]

#: values of the local planner's ``mode`` parameter
LOCAL_PLANNER_MODES = ("idwa", "track_only")

GLOBAL_PLANNER_PARAMS: Tuple[ParamSpec, ...] = WORLD_PARAMS + (
    ParamSpec("planner_id", "string", "sdbo", f"default planner when a goal leaves it empty: "
              f"{', '.join(GLOBAL_ALGORITHMS)}"),
    ParamSpec("iterations", "int", 100, "optimiser iterations when a goal says 0", 1, 100000),
    ParamSpec("population", "int", 30, "population when a goal says 0", 2, 100000),
    ParamSpec("n_waypoints", "int", 4, "path waypoints (spec §4.1)", 1, 50),
    ParamSpec("v_nom_mps", "float", 0.3, "m/s; nominal object speed of the time law (spec §4.3)", 1e-3, 10.0),
    ParamSpec("a_max_mps2", "float", 0.5, "m/s²; acceleration of the time law (spec §4.3)", 1e-3, 100.0),
    ParamSpec("see_dynamic", "bool", False, "plan against the scenario's moving obstacles too (the graph's global "
              "stage plans on the static ones; IDWA handles the moving ones)"),
    ParamSpec("parked_speed_mps", "float", 0.05, "m/s; a tracked moving obstacle slower than this is planned "
              "around as a static one (0 = never)", 0.0, 10.0),
    ParamSpec("cable_check", "bool", True, "also keep the cables and robot ends (least-variance anchors of the "
              "stability map) clear of the static obstacles"),
)

LOCAL_PLANNER_PARAMS: Tuple[ParamSpec, ...] = WORLD_PARAMS + (
    field_spec(IdwaParams, "dt_s", "s; control period Δt (spec §6.1); object_setpoint rate = 1/dt_s", 0.005, 1.0),
    field_spec(IdwaParams, "cycle_s", "s; IDWA cycle E (spec §6.5)", 0.01, 10.0),
    field_spec(IdwaParams, "v_max_mps", "m/s; IDWA speed limit (spec §6.1)", 1e-3, 10.0),
    field_spec(IdwaParams, "a_max_mps2", "m/s²; IDWA acceleration limit (spec §6.1)", 1e-3, 100.0),
    field_spec(IdwaParams, "v_nom_mps", "m/s; TRACK speed (spec §4.3)", 1e-3, 10.0),
    field_spec(IdwaParams, "sensing_radius_m", "m; R_sense (spec §6.1)", 0.0, 100.0),
    field_spec(IdwaParams, "goal_tolerance_m", "m; ε_goal (spec §6.5)", 1e-4, 1.0),
    ParamSpec("start_tolerance_m", "float", 0.1, "m; refuse a path whose start is farther than this from the "
              "object", 1e-3, 10.0),
    ParamSpec("mode", "string", "idwa", "idwa | track_only"),
    ParamSpec("moving_obstacle_margin_m", "float", 0.03, "m; tracked moving obstacles are grown by this for IDWA "
              "(the physical payload lags the reference)", 0.0, 1.0),
)
