"""The node graph's contract as data: topic names, message types and QoS, UDP ports, the params file.

Architecture §3–§5. Pure (no ROS import): every package's ``conversions.py`` turns the QoS rows into
``rclpy.qos.QoSProfile``; ``mcss bringup``, the launch file and the fake rig read the same params file
through :func:`load_params`. Names are relative to the graph namespace (default ``/mcss``); per-robot
names use ``robot_<k>`` with k = 1..n (cable k is index k − 1 in every array).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Mapping, Tuple, Union

from . import validation

__all__ = ["QosSpec", "TOPICS", "topic_entry", "topic_qos", "robot_ns", "UdpPorts", "free_udp_base", "DEFAULT_NAMESPACE",
           "DEFAULT_UDP_BASE_PORT", "load_params", "node_params", "ParamsError", "JOINT_NAMES", "parse_override",
           "effective_params", "write_params"]

DEFAULT_NAMESPACE = "mcss"
DEFAULT_UDP_BASE_PORT = 47800
JOINT_NAMES = ("joint_1", "joint_2", "joint_3")


@dataclass(frozen=True)
class QosSpec:
    """reliability 'reliable' | 'best_effort'; durability 'volatile' | 'transient_local'; keep-last depth."""

    reliability: str
    durability: str
    depth: int


_CMD = QosSpec("reliable", "volatile", 10)
_SENSOR = QosSpec("reliable", "volatile", 10)
_LATCHED = QosSpec("reliable", "transient_local", 1)

#: topic (relative; '<k>' = robot index) -> (message type, QoS, what it carries)
TOPICS: Mapping[str, Tuple[str, QosSpec, str]] = {
    "static_obstacles": ("mcss_msgs/ObstacleArray", _LATCHED, "the scenario's known static obstacles"),
    "obstacles": ("mcss_msgs/ObstacleArray", _SENSOR, "moving obstacles seen by the obstacle tracker"),
    "object_state": ("mcss_msgs/ObjectState", _SENSOR, "object position and velocity (object tracker)"),
    "global_path": ("nav_msgs/Path", _LATCHED, "the last planned global path (time-law samples)"),
    "object_setpoint": ("mcss_msgs/ObjectSetpoint", _CMD, "object reference at the control rate"),
    # transient-local: a late joiner (`mcss status`, RViz) gets the last decisions, at rest the FINISHED one
    "local_planner/decision": ("mcss_msgs/LocalPlannerDecision", QosSpec("reliable", "transient_local", 10),
                               "what the local planner did: IDWA decision per step, motion events"),
    "robot_<k>/joint_command": ("sensor_msgs/JointState", _CMD,
                                "target joint angles (position, rad) and max joint speeds (velocity, rad/s)"),
    "robot_<k>/joint_states": ("sensor_msgs/JointState", _SENSOR, "measured joint angles and velocities"),
    "robot_<k>/motion_link": ("mcss_msgs/LinkStatus", _SENSOR, "motion-card link quality: frame loss, extra delay"),
    "robot_<k>/cable_tension": ("mcss_msgs/CableTensions", _SENSOR, "one cable's measured tension"),
    "tensions": ("mcss_msgs/CableTensions", _SENSOR, "every cable's latest tension with freshness"),
    "expected_tensions": ("mcss_msgs/CableTensions", _SENSOR, "tensions the coordinator expects"),
    "system_status": ("mcss_msgs/SystemStatus", QosSpec("reliable", "transient_local", 1),
                      "supervisor state and active faults"),
    "/diagnostics": ("diagnostic_msgs/DiagnosticArray", _SENSOR, "per-check diagnostics (absolute name)"),
    "markers": ("visualization_msgs/MarkerArray", _SENSOR, "RViz markers: obstacles, path, object, cables"),
}


def topic_entry(name: str) -> Tuple[str, QosSpec, str]:
    """The :data:`TOPICS` row of a topic (``robot_3/joint_states`` matches ``robot_<k>/joint_states``)."""
    key = "robot_<k>/" + name.split("/", 1)[1] if name.startswith("robot_") and "/" in name else name
    try:
        return TOPICS[key]
    except KeyError:
        raise KeyError(f"topic {name!r} is not in mcss_core.graph.TOPICS") from None


def topic_qos(name: str) -> QosSpec:
    """QoS of a topic of :data:`TOPICS` (see :func:`topic_entry`)."""
    return topic_entry(name)[1]


def robot_ns(k: int) -> str:
    """Relative namespace of robot k (1-based)."""
    return f"robot_{validation.integer(k, 'robot index', ge=1)}"


@dataclass(frozen=True)
class UdpPorts:
    """The loopback UDP port plan of one graph (fake rig or real devices at 127.0.0.1).

    Devices (bound by the fake rig, or the real device's port): motion card k at base + k.
    Drivers (bound by the driver processes): motion_card_driver k at base + 100 + k,
    tension_sensor_driver k at base + 200 + k, object_tracker at base + 300, obstacle_tracker at base + 301.
    The fake rig sends its sensor streams from base + 99 and takes fault switches (JSON, loopback only)
    on base + 98.
    """

    base: int = DEFAULT_UDP_BASE_PORT

    def __post_init__(self) -> None:
        object.__setattr__(self, "base", validation.integer(self.base, "udp_base_port", ge=1024, le=65535 - 400))

    def motion_card(self, k: int) -> int:
        return self.base + k

    def sensor_source(self) -> int:
        return self.base + 99

    def fault_control(self) -> int:
        return self.base + 98

    def motion_card_driver(self, k: int) -> int:
        return self.base + 100 + k

    def tension_sensor_driver(self, k: int) -> int:
        return self.base + 200 + k

    def object_tracker(self) -> int:
        return self.base + 300

    def obstacle_tracker(self) -> int:
        return self.base + 301


def free_udp_base(n_robots: int = 5, host: str = "127.0.0.1") -> int:
    """A base port whose whole :class:`UdpPorts` plan (for up to ``n_robots``) binds on ``host`` right now
    (tests and benchmarks run a graph beside others). Raises RuntimeError after 50 tries."""
    import random
    import socket

    rng = random.SystemRandom()
    for _ in range(50):
        base = rng.randrange(20000, 40000, 10)
        p = UdpPorts(base)
        ports = [f(k) for f in (p.motion_card, p.motion_card_driver, p.tension_sensor_driver)
                 for k in range(1, n_robots + 1)]
        ports += [p.object_tracker(), p.obstacle_tracker(), p.sensor_source(), p.fault_control()]
        socks = []
        try:
            for port in ports:
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(sock)
                sock.bind((host, port))
            return base
        except OSError:
            continue
        finally:
            for sock in socks:
                sock.close()
    raise RuntimeError(f"no free UDP port plan on {host}")


class ParamsError(ValueError):
    """A params file that cannot be used; the message names the file and the field."""


def load_params(path: Union[str, os.PathLike]) -> Dict[str, Dict[str, Any]]:
    """Read a ROS 2 params file (``node: {ros__parameters: {...}}``) into {node key: parameters}.

    Keys are as written (``/**`` for every node, ``fake_rig``, ``global_planner`` ...). Values must be
    YAML scalars or lists of scalars (what ROS parameters can hold)."""
    import yaml  # PyYAML: already a dependency for rig/scenario files

    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ParamsError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ParamsError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(doc, dict):
        raise ParamsError(f"{p}: expected a mapping of node names, got {type(doc).__name__}")
    out: Dict[str, Dict[str, Any]] = {}
    for key, body in doc.items():
        if not isinstance(body, dict) or set(body) != {"ros__parameters"} or not isinstance(body["ros__parameters"], dict):
            raise ParamsError(f"{p}: {key}: expected exactly one key 'ros__parameters' holding a mapping")
        params = body["ros__parameters"]
        for name, value in params.items():
            vals = value if isinstance(value, list) else [value]
            for v in vals:
                if not isinstance(v, (bool, int, float, str)):
                    raise ParamsError(f"{p}: {key}.{name}: expected a scalar or a list of scalars, got "
                                      f"{type(v).__name__}")
                if isinstance(v, float) and not math.isfinite(v):
                    raise ParamsError(f"{p}: {key}.{name}: must be finite, got {v!r}")
        out[str(key)] = dict(params)
    return out


def node_params(params: Mapping[str, Mapping[str, Any]], node: str) -> Dict[str, Any]:
    """The parameters a node sees: ``/**`` overlaid by its own section (key ``node`` or ``/<ns>/node``)."""
    merged: Dict[str, Any] = dict(params.get("/**", {}))
    for key, body in params.items():
        if key == node or key.rstrip("/").split("/")[-1] == node:
            merged.update(body)
    return merged



def parse_override(text: str) -> Tuple[str, Any]:
    """``name:=value`` → (name, value) with the value read as YAML (numbers, booleans, strings)."""
    import yaml

    if ":=" not in text:
        raise ParamsError(f"parameter override {text!r}: expected NAME:=VALUE")
    name, raw = text.split(":=", 1)
    if not name or not name.replace("_", "").isalnum():
        raise ParamsError(f"parameter override {text!r}: {name!r} is not a parameter name")
    try:
        value = yaml.safe_load(raw) if raw else ""
    except yaml.YAMLError:
        value = raw
    if not isinstance(value, (bool, int, float, str)):
        value = raw
    return name, value


def effective_params(params: Mapping[str, Mapping[str, Any]], overrides: Mapping[str, Any]) -> Dict[str, Dict[str, Any]]:
    """The params with every override applied to ``/**`` and to each section that sets the same name.

    rcl gives a node-specific section (``/**/node``) precedence over command-line ``-p`` values, so
    ``mcss bringup`` writes this merged file instead of passing overrides with ``-p``."""
    out = {k: dict(v) for k, v in params.items()}
    out.setdefault("/**", {})
    for name, value in overrides.items():
        out["/**"][name] = value
        for key, body in out.items():
            if key != "/**" and name in body:
                body[name] = value
    return out


def write_params(params: Mapping[str, Mapping[str, Any]], path: Union[str, os.PathLike]) -> Path:
    import yaml

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.safe_dump({k: {"ros__parameters": dict(v)} for k, v in params.items()}, sort_keys=False))
    return p
