"""The parameters every driver node declares, their checks and help text, and the scenario/rig they
name (architecture §3, §6). Mirrored one to one by ROS parameters with the same ranges; the specs
themselves are :class:`mcss_core.params.ParamSpec`. Errors are :class:`DriverConfigError` (=
:class:`mcss_core.params.ParameterError`) naming the parameter. Pure: no ROS import.
"""
from __future__ import annotations

from typing import Any, Dict, Mapping, Tuple

from mcss_core import validation as val
from mcss_core.freshness import STREAM_RATE_PARAMS
from mcss_core.params import WORLD_PARAMS, ParameterError, ParamSpec, load_graph_scenario

from ..transport import is_loopback
from .key import MOTION_CARD_KEY_FILE

__all__ = ["DriverConfigError", "ParamSpec", "COMMON_PARAMS", "MAX_JOINT_SPEED", "NODE_PARAMS", "NODE_SUMMARIES", "format_help",
           "check_params", "load_graph_scenario", "check_robot_index"]

#: the drivers' name for a parameter error (one type: mcss_core.params.ParameterError)
DriverConfigError = ParameterError


COMMON_PARAMS: Tuple[ParamSpec, ...] = WORLD_PARAMS + (
    ParamSpec("udp_base_port", "int", 47800, "loopback UDP port plan (mcss_core.graph.UdpPorts)", 1024, 65535 - 400),
    ParamSpec("device_host", "string", "127.0.0.1", "where the devices (fake rig or real cards) listen; loopback"),
) + STREAM_RATE_PARAMS  # the devices' stream rates: the freshness windows (mcss_core.freshness)

#: the drivers' cap on every commanded joint speed; in ``/**``: the mission slows a planned path's time law
#: so that the coordination preview's joint speeds stay within joint_speed_use of it
MAX_JOINT_SPEED = ParamSpec("max_joint_speed_radps", "float", 0.5,
                            "rad/s; cap on every commanded joint speed (0 or missing speed = this cap)", 0.001, 100.0)

_ROBOT_INDEX = ParamSpec("robot_index", "int", 1, "robot k of this driver (namespace robot_<k>), 1..n_robots",
                         1, 255)


NODE_PARAMS: Mapping[str, Tuple[ParamSpec, ...]] = {
    "motion_card_driver": COMMON_PARAMS + (
        _ROBOT_INDEX,
        MAX_JOINT_SPEED,
        ParamSpec("heartbeat_period_s", "float", 0.5, "s; HEARTBEAT to the card this often", 0.01, 60.0),
        MOTION_CARD_KEY_FILE,
    ),
    "tension_sensor_driver": COMMON_PARAMS + (
        _ROBOT_INDEX,
        ParamSpec("aggregate_rate_hz", "float", 50.0,
                  "Hz; the aggregate `tensions` topic (published by robot 1's driver only)", 0.1, 1000.0),
    ),
    "object_tracker": COMMON_PARAMS,
    "obstacle_tracker": COMMON_PARAMS + (
        ParamSpec("static_period_s", "float", 5.0, "s; static_obstacles (latched) is republished this often",
                  0.1, 86400.0),
    ),
}

NODE_SUMMARIES: Mapping[str, str] = {
    "motion_card_driver": "Motion-card driver of robot k: joint_command -> JOINT_COMMAND frames (joint limits "
                          "and speed cap enforced), JOINT_STATE frames -> joint_states, HEARTBEAT.",
    "tension_sensor_driver": "Tension-sensor driver of robot k: TENSION_READING frames -> cable_tension; the "
                             "driver of robot 1 also publishes the aggregate <parent ns>/tensions.",
    "object_tracker": "Object tracker input: OBJECT_POSE frames -> object_state.",
    "obstacle_tracker": "Obstacle tracker input: OBSTACLE_LIST frames -> obstacles; the scenario's static "
                        "obstacles -> static_obstacles (latched).",
}

_NS_EXAMPLE = {"motion_card_driver": "/mcss/robot_<k>", "tension_sensor_driver": "/mcss/robot_<k>",
               "object_tracker": "/mcss", "obstacle_tracker": "/mcss"}


def format_help(node: str) -> str:
    """The ``--help`` text of a node executable (usage and every parameter)."""
    specs = NODE_PARAMS[node]
    extra = " [-p robot_index:=<k>]" if any(s.name == "robot_index" for s in specs) else ""
    lines = [f"usage: {node} [--help] --ros-args -r __ns:={_NS_EXAMPLE[node]} --params-file <mcss.yaml>{extra}",
             "", NODE_SUMMARIES[node], "",
             "parameters (ROS parameters; the params file's /** and its section, then -p overrides):"]
    lines += [s.help_line() for s in specs]
    lines += ["", "A bad parameter or file ends the process at start with one line on stderr and exit code 2."]
    return "\n".join(lines)


def check_params(node: str, values: Mapping[str, Any]) -> Dict[str, Any]:
    """Every parameter of ``node`` checked (missing ones take their defaults); unknown names are ignored
    (the ``/**`` section carries parameters of other nodes). Raises :class:`DriverConfigError`."""
    out: Dict[str, Any] = {}
    for spec in NODE_PARAMS[node]:
        out[spec.name] = spec.check(values[spec.name]) if spec.name in values else spec.default
    if not is_loopback(out["device_host"]):
        raise DriverConfigError(f"parameter device_host: {out['device_host']!r} is not a loopback address "
                                f"(the drivers only speak to devices on 127.0.0.1)")
    return out


def check_robot_index(robot_index: int, n_robots: int) -> int:
    """``robot_index`` (1-based) checked against the rig's robot count."""
    try:
        return val.integer(robot_index, "robot_index", ge=1, le=n_robots)
    except ValueError:
        raise DriverConfigError(f"parameter robot_index: must be in [1, {n_robots}] (the rig has {n_robots} "
                                f"robots), got {robot_index!r}") from None
