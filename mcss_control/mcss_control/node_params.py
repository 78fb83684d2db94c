"""The parameters of the control nodes (coordinator, supervisor, mission): one definition each.

A parameter that is a field of a pure settings dataclass (:class:`mcss_control.coordination.OnlineParams`,
:class:`mcss_control.supervision.SupervisorParams`, :class:`mcss_control.mission.MissionParams`) takes its
default from that field (:func:`mcss_core.params.field_spec`); the others are defined here. The nodes
declare exactly these and ``mcss_control/config/mcss.yaml`` is checked against them by a test. Pure.
"""
from __future__ import annotations

from typing import Tuple

from mcss_control.coordination.online import OnlineParams
from mcss_control.mission import MissionParams
from mcss_control.supervision import SupervisorParams
from mcss_core.freshness import STREAM_RATE_PARAMS
from mcss_core.params import WORLD_PARAMS, ParamSpec, field_spec
from mcss_drivers.driver_core.params import MAX_JOINT_SPEED
from mcss_planning.node_params import LOCAL_PLANNER_PARAMS

__all__ = ["ONLINE_PARAMS", "COORDINATOR_PARAMS", "SUPERVISOR_PARAMS", "MISSION_PARAMS"]

_O, _S, _M = OnlineParams, SupervisorParams, MissionParams

#: the online coordination's settings, in ``/**``: the coordinator runs them, the mission previews each
#: planned path with them (mcss_control.coordination.preview)
ONLINE_PARAMS: Tuple[ParamSpec, ...] = (
    field_spec(_O, "continuity_weight", "w_c between consecutive setpoints (spec §8.3)", 0.0, 100.0),
    field_spec(_O, "speed_margin", "commanded max joint speed = margin·|Δφ|/Δt (capped by the driver)", 1e-3, 100.0),
    field_spec(_O, "min_speed_radps", "rad/s; floor of the commanded joint speed (never brake a lagging joint)",
               0.0, 10.0),
    field_spec(_O, "placement_load", "end placement balances m·g (static) or m(a − g) (dynamic)"),
    field_spec(_O, "max_joint_step_rad", "rad; a placement moving a joint more than this per 0.1 s of reference "
               "is refused (branch flips, wraps)", 1e-4, 10.0),
    field_spec(_O, "joint_limit_margin_rad", "rad; the placement keeps every joint this far inside its limits",
               0.0, 1.0),
    field_spec(_O, "level_weight", "w_T of the tension level term: the formation holds the rig's "
               "tension_target_n (spec §15.1; 0 = off, the level drifts)", 0.0, 1e6),
)

COORDINATOR_PARAMS: Tuple[ParamSpec, ...] = WORLD_PARAMS + ONLINE_PARAMS + (
    ParamSpec("setpoint_timeout_s", "float", 0.5, "s; no setpoint for this long while moving -> hold at the "
              "measured joints", 0.01, 60.0),
    ParamSpec("command_rate_hz", "float", 50.0, "Hz; joint targets interpolated between setpoints", 1.0, 1000.0),
)

SUPERVISOR_PARAMS: Tuple[ParamSpec, ...] = WORLD_PARAMS + (
    field_spec(_S, "startup_grace_s", "s; STARTING: stream freshness judged only after this", 0.0, 600.0),
    field_spec(_S, "tension_debounce", "consecutive out-of-limit readings before a tension fault", 1, 1000),
    field_spec(_S, "check_clearance", "check the Eq. 7 clearances of the measured system"),
    field_spec(_S, "clearance_tolerance_m", "m; fault when an Eq. 7 clearance is below minus this", 0.0, 1.0),
    field_spec(_S, "stuck_window", "identical readings that make a tension sensor stuck", 2, 100000),
    field_spec(_S, "noise_window", "readings of the tension noise check", 3, 100000),
    field_spec(_S, "noise_limit_n", "N; std of reading-to-reading changes that is noisy", 1e-6, 1e6),
    field_spec(_S, "rest_joint_tolerance_rad", "rad; joints moving less than this count as at rest (noise check)",
               1e-6, 1.0),
    field_spec(_S, "max_link_loss", "fraction of lost motion-card frames that is a fault", 1e-6, 1.0),
    field_spec(_S, "max_link_delay_s", "s; extra delay of motion-card frames that is a fault", 1e-3, 60.0),
    field_spec(_S, "link_debounce", "consecutive LinkStatus reports above a limit", 1, 1000),
    field_spec(_S, "max_evaluation_gap_s", "s; two evaluations farther apart than this are the supervisor_late "
               "fault", 1e-3, 60.0),
    ParamSpec("rate_hz", "float", 20.0, "Hz; check rate", 0.1, 1000.0),
) + STREAM_RATE_PARAMS + tuple(s for s in LOCAL_PLANNER_PARAMS if s.name == "dt_s")  # the windows' rates

MISSION_PARAMS: Tuple[ParamSpec, ...] = WORLD_PARAMS + ONLINE_PARAMS + (
    field_spec(_M, "goal_tolerance_m", "m; success radius of the measured object", 1e-3, 1.0),
    field_spec(_M, "settle_speed_mps", "m/s; reached = within goal_tolerance_m and slower than this", 1e-4, 10.0),
    field_spec(_M, "settle_timeout_s", "s; after the reference reached the goal, time for the object to settle",
               0.0, 600.0),
    field_spec(_M, "timeout_factor", "abort with TIMEOUT after factor·planned duration + settle_timeout_s",
               1.0, 100.0),
    field_spec(_M, "supervisor_wait_s", "s; a goal waits this long for a supervisor that is absent or STARTING",
               0.0, 600.0),
    ParamSpec("feedback_rate_hz", "float", 5.0, "Hz; action feedback rate", 0.1, 100.0),
    ParamSpec("planner_seed", "int", 1, "seed of the global planner for every goal (-1 = from the OS)",
              -1, 2 ** 31 - 1),
    ParamSpec("plan_attempts", "int", 3, "plans tried per goal (seeds planner_seed, +1, ...) while the "
              "coordination preview refuses the path", 1, 100),
    MAX_JOINT_SPEED,
    *(s for s in LOCAL_PLANNER_PARAMS if s.name == "dt_s"),  # the setpoint period the preview resamples to
    ParamSpec("joint_speed_use", "float", 0.8, "share of max_joint_speed_radps the previewed joint speeds may use; "
              "a faster path's time law is slowed (the servos need the rest to catch up)", 0.01, 1.0),
)
