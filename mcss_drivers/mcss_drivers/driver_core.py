"""The logic of the hardware-side nodes, pure: limit enforcement, frame checking, freshness, parameters.

Architecture §3 (the drivers and trackers of the node graph) and §6 (a pure core, nodes that only
translate; transport apart from protocol). The rclpy nodes in :mod:`mcss_drivers.nodes` move datagrams
between a :class:`mcss_drivers.transport.UdpEndpoint` and these classes, and turn their typed results
into messages (:mod:`mcss_drivers.conversions`). Everything here works on bytes, numbers and
:mod:`mcss_core` shapes; no ROS import.

* :class:`MotionCardDriverCore` — one robot's motion card. :meth:`~MotionCardDriverCore.command` checks
  a joint command (length, finiteness, the rig's joint limits; speeds capped to the driver's
  ``max_joint_speed_radps``) and encodes it only when it passes: a target outside the joint limits is
  never encoded, so the card keeps its last target. :meth:`~MotionCardDriverCore.receive` decodes the
  card's frames (protocol errors, wrong device id and sequence replay / reordering are counted by
  reason, never raised); :meth:`~MotionCardDriverCore.heartbeat` emits a HEARTBEAT every period.
* :class:`TensionDriverCore` — one DAQ channel: TENSION_READING frames to :class:`TensionSample`
  (value as measured, never clamped; valid = status OK, not saturated, no fault).
* :class:`TensionAggregator` — every cable's latest tension and its freshness (the ``tensions`` topic).
* :class:`ObjectTrackerCore`, :class:`ObstacleTrackerCore` — the trackers' frames to poses and
  :mod:`mcss_core.geometry` shapes with the scenario's obstacle ids; :func:`static_obstacle_entries`.
* :func:`motion_card_key` — the motion cards' HMAC key: from the file named by the parameter
  ``motion_card_key_file`` or the environment variable ``MCSS_MOTION_CARD_KEY`` (hex, at least 16
  bytes). There is no default key and no unauthenticated mode: a driver or emulator without a key
  refuses to start (``mcss bringup --fake`` makes a fresh random key for each run; a lab keeps its key
  in a file on the rig computer, readable only by the account that runs the drivers).
* :class:`ParamSpec`, :data:`NODE_PARAMS`, :func:`format_help`, :func:`load_graph_scenario` — the
  parameters every node declares (mirrored one to one by ROS parameters with the same ranges), their
  checks, and the scenario/rig they name. Errors are :class:`DriverConfigError` naming the parameter.

Wire conventions (see :mod:`mcss_drivers.protocol`): robot k (1-based, ROS namespace ``robot_<k>``) is
device id k − 1 on its motion card and on its DAQ channel; the object tracker is device 0 and the
obstacle tracker device 1 on their own ports.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from collections import Counter, deque
from dataclasses import dataclass
from typing import Any, Deque, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from mcss_core.config import ConfigError, Scenario, load_rig, load_scenario
from mcss_core.params import ParameterError, ParamSpec
from mcss_core.geometry import Cuboid, Cylinder, Sphere

from .protocol import (
    MIN_KEY_BYTES,
    SEQUENCE_MODULUS,
    Frame,
    Heartbeat,
    JointCommand,
    JointState,
    MsgType,
    ObjectPose,
    ObstacleList,
    ProtocolError,
    SequenceTracker,
    TensionReading,
    TensionStatus,
    decode_frame,
    encode_frame,
)
from .transport import is_loopback

__all__ = [
    "LinkMonitor", "LinkQuality",
    "MOTION_CARD_KEY_ENV", "MOTION_CARD_KEY_FILE", "motion_card_key",
    "DriverConfigError", "ParamSpec", "COMMON_PARAMS", "NODE_PARAMS", "NODE_SUMMARIES", "format_help",
    "check_params", "load_graph_scenario", "check_robot_index", "device_id_of_robot", "joint_names",
    "OBJECT_TRACKER_DEVICE_ID", "OBSTACLE_TRACKER_DEVICE_ID", "COMMAND_REJECT_REASONS",
    "CommandOutcome", "JointStateSample", "MotionCardDriverCore", "TensionSample", "TensionDriverCore",
    "AggregateTensions", "TensionAggregator", "ObjectSample", "ObjectTrackerCore", "TrackedObstacle",
    "ObstacleTrackerCore", "static_obstacle_entries", "FrameChecker",
]

OBJECT_TRACKER_DEVICE_ID = 0
OBSTACLE_TRACKER_DEVICE_ID = 1


# ---------------------------------------------------------------------------------------------------
# parameters
#: the drivers' name for a parameter error (one type: mcss_core.params.ParameterError)
DriverConfigError = ParameterError


COMMON_PARAMS: Tuple[ParamSpec, ...] = (
    ParamSpec("scenario", "string", "scenario1", "shipped scenario name or a scenario file path"),
    ParamSpec("rig", "string", "", "'' = the scenario's own rig; else a shipped rig name or a rig file path"),
    ParamSpec("udp_base_port", "int", 47800, "loopback UDP port plan (mcss_core.graph.UdpPorts)", 1024, 65535 - 400),
    ParamSpec("device_host", "string", "127.0.0.1", "where the devices (fake rig or real cards) listen; loopback"),
    ParamSpec("stale_after_s", "float", 0.3, "s; a device stream older than this is stale", 0.001, 3600.0),
)

_ROBOT_INDEX = ParamSpec("robot_index", "int", 1, "robot k of this driver (namespace robot_<k>), 1..n_robots",
                         1, 255)


MOTION_CARD_KEY_ENV = "MCSS_MOTION_CARD_KEY"
MOTION_CARD_KEY_FILE = ParamSpec("motion_card_key_file", "string", "",
                                 f"file holding the motion cards' HMAC-SHA256 key as hex ('' = the environment "
                                 f"variable {MOTION_CARD_KEY_ENV}); required, there is no default key")


def motion_card_key(key_file: str, environ: Mapping[str, str]) -> bytes:
    """The motion cards' HMAC key from ``key_file`` (parameter motion_card_key_file) or, when that is
    empty, from ``environ[MCSS_MOTION_CARD_KEY]``; hex text, at least MIN_KEY_BYTES bytes. Exactly one
    source; :class:`DriverConfigError` naming the source and the problem otherwise (never a default)."""
    env_text = environ.get(MOTION_CARD_KEY_ENV, "")
    if key_file and env_text:
        raise DriverConfigError(f"parameter motion_card_key_file: given while {MOTION_CARD_KEY_ENV} is also set; "
                                f"use one key source")
    if key_file:
        where = f"parameter motion_card_key_file ({key_file})"
        try:
            with open(key_file, "r", encoding="ascii") as fh:
                text = fh.read().strip()
        except (OSError, UnicodeDecodeError) as exc:
            raise DriverConfigError(f"{where}: cannot read the key: {getattr(exc, 'strerror', None) or exc}") from None
    elif env_text:
        where, text = f"environment variable {MOTION_CARD_KEY_ENV}", env_text.strip()
    else:
        raise DriverConfigError(f"motion card key: none given; set {MOTION_CARD_KEY_ENV} (hex, at least "
                                f"{2 * MIN_KEY_BYTES} hex digits) or the parameter motion_card_key_file. Every "
                                f"motion-card command is authenticated and there is no default key")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise DriverConfigError(f"{where}: the key is not hex text") from None
    if len(key) < MIN_KEY_BYTES:
        raise DriverConfigError(f"{where}: the key has {len(key)} bytes, at least {MIN_KEY_BYTES} are needed")
    return key


NODE_PARAMS: Mapping[str, Tuple[ParamSpec, ...]] = {
    "motion_card_driver": COMMON_PARAMS + (
        _ROBOT_INDEX,
        ParamSpec("max_joint_speed_radps", "float", 0.5,
                  "rad/s; cap on every commanded joint speed (0 or missing speed = this cap)", 0.001, 100.0),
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


def load_graph_scenario(scenario: str, rig: str = "") -> Scenario:
    """The scenario named by the ``scenario`` parameter, with the rig of the ``rig`` parameter when it is
    not empty. Raises :class:`DriverConfigError` naming the parameter."""
    try:
        sc = load_scenario(scenario)
    except (ConfigError, OSError, ValueError) as exc:
        raise DriverConfigError(f"parameter scenario: cannot load {scenario!r}: {exc}") from None
    if rig:
        try:
            rig_cfg = load_rig(rig)
        except (ConfigError, OSError, ValueError) as exc:
            raise DriverConfigError(f"parameter rig: cannot load {rig!r}: {exc}") from None
        try:
            sc = dataclasses.replace(sc, rig=rig_cfg, rig_ref=rig)
        except (ConfigError, ValueError) as exc:
            raise DriverConfigError(f"parameter rig: {rig!r} does not fit scenario {sc.name!r}: {exc}") from None
    return sc


def check_robot_index(robot_index: int, n_robots: int) -> int:
    """``robot_index`` (1-based) checked against the rig's robot count."""
    if isinstance(robot_index, bool) or not isinstance(robot_index, numbers.Integral) \
            or not 1 <= int(robot_index) <= n_robots:
        raise DriverConfigError(f"parameter robot_index: must be in [1, {n_robots}] (the rig has {n_robots} "
                                f"robots), got {robot_index!r}")
    return int(robot_index)


def device_id_of_robot(robot_index: int) -> int:
    """Wire device id of robot k (1-based): k − 1."""
    if isinstance(robot_index, bool) or not isinstance(robot_index, numbers.Integral) \
            or not 1 <= int(robot_index) <= 256:
        raise ValueError(f"robot_index: expected an integer in [1, 256], got {robot_index!r}")
    return int(robot_index) - 1


def joint_names(robot_index: int) -> Tuple[str, str, str]:
    """``robot_<k>/joint_1..3``."""
    return tuple(f"robot_{int(robot_index)}/joint_{j}" for j in (1, 2, 3))  # type: ignore[return-value]


# ---------------------------------------------------------------------------------------------------
# checked reception of frames
class FrameChecker:
    """Decode frames from one device and reject what cannot be trusted, counting by reason.

    Reasons: the protocol's (:data:`mcss_drivers.protocol.REASONS`), ``wrong_device`` (header device id
    not ``device_id``), ``unexpected_type`` (a type not in ``accepted_types``), the sequence reasons of
    :class:`~mcss_drivers.protocol.SequenceTracker` (``replay``, ``out_of_order``, ``stale``). A device
    that restarts its counter would be locked out for ever; after ``resync_after`` consecutive sequence
    rejections of otherwise valid frames the tracker is reset (counted in ``resyncs``).
    """

    def __init__(self, device_id: int, accepted_types: Sequence[MsgType], *, key: Optional[bytes] = None,
                 resync_after: int = 100):
        if isinstance(device_id, bool) or not isinstance(device_id, numbers.Integral) or not 0 <= device_id <= 255:
            raise ValueError(f"device_id: expected an integer in [0, 255], got {device_id!r}")
        self.device_id = int(device_id)
        self.accepted_types = frozenset(MsgType(t) for t in accepted_types)
        self._key = key
        if isinstance(resync_after, bool) or not isinstance(resync_after, int) or resync_after < 1:
            raise ValueError(f"resync_after: expected a positive integer, got {resync_after!r}")
        self._resync_after = resync_after
        self._sequences = SequenceTracker()
        self._seq_run = 0
        self.rejected: Counter = Counter()
        self.accepted = 0
        self.resyncs = 0

    def check(self, data) -> Optional[Frame]:
        """The decoded frame if it is accepted, else None (the reason counted in ``rejected``)."""
        try:
            frame = decode_frame(data, key=self._key)
        except ProtocolError as exc:
            self.rejected[exc.reason] += 1
            return None
        if frame.device_id != self.device_id:
            self.rejected["wrong_device"] += 1
            return None
        if frame.msg_type not in self.accepted_types:
            self.rejected["unexpected_type"] += 1
            return None
        reason = self._sequences.check(self.device_id, frame.sequence)
        if reason is not None:
            self.rejected[reason] += 1
            self._seq_run += 1
            if self._seq_run >= self._resync_after:
                self._sequences.reset(self.device_id)
                self._seq_run = 0
                self.resyncs += 1
            return None
        self._sequences.accept(self.device_id, frame.sequence)
        self._seq_run = 0
        self.accepted += 1
        return frame


# ---------------------------------------------------------------------------------------------------
# motion card
COMMAND_REJECT_REASONS = ("wrong_length", "non_finite", "negative_speed", "outside_joint_limits")


@dataclass(frozen=True)
class CommandOutcome:
    """What :meth:`MotionCardDriverCore.command` did with one command.

    accepted: the command was encoded (``frame`` holds the JOINT_COMMAND bytes to send); else ``frame``
    is None and ``reason`` (one of :data:`COMMAND_REJECT_REASONS`), ``field`` (e.g. ``'position[1]'``)
    and ``problem`` say why. ``angles_rad``/``speeds_radps`` are what was encoded (None if rejected);
    ``capped`` (3,) which speeds were replaced by the cap (missing, 0 or above it).
    """

    accepted: bool
    frame: Optional[bytes]
    angles_rad: Optional[Tuple[float, float, float]] = None
    speeds_radps: Optional[Tuple[float, float, float]] = None
    capped: Tuple[bool, bool, bool] = (False, False, False)
    reason: Optional[str] = None
    field: Optional[str] = None
    problem: Optional[str] = None

    @property
    def message(self) -> str:
        if self.accepted:
            return "accepted"
        return f"{self.field}: {self.problem}"


@dataclass(frozen=True)
class JointStateSample:
    """A JOINT_STATE accepted from the card."""

    angles_rad: Tuple[float, float, float]
    velocities_radps: Tuple[float, float, float]
    enabled: bool
    fault: bool
    at_limit: bool
    sequence: int
    timestamp_ns: int


def _floats(values, name: str):
    """(list of floats, None) or (None, (reason, field, problem)) for a sequence of numbers."""
    if isinstance(values, (str, bytes)):
        return None, ("wrong_length", name, f"expected a sequence of numbers, got {type(values).__name__}")
    try:
        items = list(values)
    except TypeError:
        return None, ("wrong_length", name, f"expected a sequence of numbers, got {type(values).__name__}")
    out = []
    for i, v in enumerate(items):
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            return None, ("non_finite", f"{name}[{i}]", f"expected a number, got {type(v).__name__} {v!r}")
        out.append(float(v))
    return out, None


class MotionCardDriverCore:
    """The driver side of one robot's motion card (robot ``robot_index``, 1-based; device id k − 1).

    ``joint_limits_rad`` (3, 2) the rig's limits of this robot's joints: a commanded target outside
    them (strictly, ends included as inside) is rejected and never encoded. ``max_joint_speed_radps``
    caps every commanded speed; a speed of 0, or no speeds at all, means the cap. The frames this core
    emits carry consecutive sequence numbers from ``initial_sequence`` (a node starts from its wall
    clock in ms, so a restarted driver's numbers are newer than its predecessor's and the card accepts
    them) and the timestamps passed in.
    """

    def __init__(self, robot_index: int, joint_limits_rad, max_joint_speed_radps: float,
                 heartbeat_period_s: float = 0.5, *, initial_sequence: int = 0, key: Optional[bytes] = None):
        self.robot_index = int(robot_index)
        self.device_id = device_id_of_robot(robot_index)
        lim = np.array(joint_limits_rad, dtype=float)
        if lim.shape != (3, 2) or not np.all(np.isfinite(lim)) or np.any(lim[:, 0] >= lim[:, 1]):
            raise ValueError(f"joint_limits_rad: expected (3, 2) finite [lo, hi] with lo < hi, got {lim.tolist()}")
        self.joint_limits_rad = lim
        vmax = float(max_joint_speed_radps)
        if not math.isfinite(vmax) or vmax <= 0.0:
            raise ValueError(f"max_joint_speed_radps: must be a finite number > 0, got {max_joint_speed_radps!r}")
        self.max_joint_speed_radps = vmax
        hb = float(heartbeat_period_s)
        if not math.isfinite(hb) or hb <= 0.0:
            raise ValueError(f"heartbeat_period_s: must be a finite number > 0, got {heartbeat_period_s!r}")
        self.heartbeat_period_s = hb
        if isinstance(initial_sequence, bool) or not isinstance(initial_sequence, numbers.Integral):
            raise ValueError(f"initial_sequence: expected an integer, got {initial_sequence!r}")
        self._sequence = int(initial_sequence) % SEQUENCE_MODULUS
        self._key = key
        self._next_heartbeat_s: Optional[float] = None
        self.frames = FrameChecker(self.device_id, (MsgType.JOINT_STATE, MsgType.HEARTBEAT), key=key)
        self.link = LinkMonitor()
        self.rejected_commands: Counter = Counter()
        self.commands_sent = 0
        self.speeds_capped = 0
        self.heartbeats_sent = 0
        self.heartbeats_received = 0
        self.last_state: Optional[JointStateSample] = None
        self.last_heard_s: Optional[float] = None

    @property
    def next_sequence(self) -> int:
        return self._sequence

    def _encode(self, message, timestamp_ns: int) -> bytes:
        data = encode_frame(message, device_id=self.device_id, sequence=self._sequence,
                            timestamp_ns=int(timestamp_ns), key=self._key)
        self._sequence = (self._sequence + 1) % SEQUENCE_MODULUS
        return data

    def _reject(self, reason: str, field: str, problem: str) -> CommandOutcome:
        self.rejected_commands[reason] += 1
        return CommandOutcome(False, None, reason=reason, field=field, problem=problem)

    def check_command(self, positions, velocities=()) -> CommandOutcome:
        """Check a command without encoding it (``frame`` is None even when accepted); a rejection is
        counted in ``rejected_commands`` all the same."""
        q, err = _floats(positions, "position")
        if err is not None:
            return self._reject(*err)
        if len(q) != 3:
            return self._reject("wrong_length", "position", f"expected 3 target joint angles (rad), got {len(q)}")
        v, err = _floats(velocities, "velocity")
        if err is not None:
            return self._reject(*err)
        if len(v) not in (0, 3):
            return self._reject("wrong_length", "velocity",
                                f"expected 3 max joint speeds (rad/s) or none (= the cap), got {len(v)}")
        for i, x in enumerate(q):
            if not math.isfinite(x):
                return self._reject("non_finite", f"position[{i}]", f"must be finite, got {x!r}")
        for i, x in enumerate(v):
            if not math.isfinite(x):
                return self._reject("non_finite", f"velocity[{i}]", f"must be finite, got {x!r}")
            if x < 0.0:
                return self._reject("negative_speed", f"velocity[{i}]",
                                    f"a max joint speed must be >= 0 rad/s, got {x!r}")
        lo, hi = self.joint_limits_rad[:, 0].tolist(), self.joint_limits_rad[:, 1].tolist()
        for i, x in enumerate(q):
            if x < lo[i] or x > hi[i]:
                return self._reject("outside_joint_limits", f"position[{i}]",
                                    f"target {x!r} rad is outside the joint limits [{lo[i]!r}, {hi[i]!r}] of "
                                    f"robot_{self.robot_index} joint_{i + 1}; not sent (the card keeps its "
                                    f"last target)")
        cap = self.max_joint_speed_radps
        speeds = [cap] * 3 if not v else [cap if (x == 0.0 or x > cap) else x for x in v]
        capped = tuple(True for _ in range(3)) if not v else tuple(x == 0.0 or x > cap for x in v)
        return CommandOutcome(True, None, tuple(q), tuple(speeds), capped)  # type: ignore[arg-type]

    def command(self, positions, velocities=(), timestamp_ns: int = 0) -> CommandOutcome:
        """Check one command (``position`` 3 target angles rad, ``velocity`` 3 max speeds rad/s or empty)
        and, if it passes, encode the JOINT_COMMAND (``outcome.frame``) with speeds capped. Never raises
        for bad values: the outcome says what was wrong (field and problem) and it is counted."""
        out = self.check_command(positions, velocities)
        if not out.accepted:
            return out
        if any(out.capped):
            self.speeds_capped += 1
        frame = self._encode(JointCommand(out.angles_rad, out.speeds_radps), timestamp_ns)
        self.commands_sent += 1
        return dataclasses.replace(out, frame=frame)

    def heartbeat(self, now_s: float, timestamp_ns: int = 0) -> Optional[bytes]:
        """A HEARTBEAT frame when one is due at ``now_s`` (a monotonic clock; the first call emits one),
        else None. Missed periods are not burst."""
        if self._next_heartbeat_s is not None and now_s < self._next_heartbeat_s:
            return None
        self._next_heartbeat_s = now_s + self.heartbeat_period_s
        self.heartbeats_sent += 1
        return self._encode(Heartbeat(), timestamp_ns)

    def receive(self, data, now_s: float, wall_ns: Optional[int] = None) -> Optional[JointStateSample]:
        """One datagram from the card: the JOINT_STATE it carries (None for a HEARTBEAT reply or a
        rejected frame, counted in ``frames.rejected``). Every accepted frame feeds :attr:`link` (its
        delay too when ``wall_ns``, the receive wall time, is given)."""
        frame = self.frames.check(data)
        if frame is None:
            return None
        self.last_heard_s = float(now_s)
        offset = None if wall_ns is None else (int(wall_ns) - frame.timestamp_ns) * 1e-9
        self.link.observe(now_s, frame.sequence, offset)
        if frame.msg_type == MsgType.HEARTBEAT:
            self.heartbeats_received += 1
            return None
        m: JointState = frame.message  # type: ignore[assignment]
        sample = JointStateSample(m.angles_rad, m.velocities_radps, m.enabled, m.fault, m.at_limit,
                                  frame.sequence, frame.timestamp_ns)
        self.last_state = sample
        return sample

    def silent_for(self, now_s: float) -> Optional[float]:
        """Seconds since the card was last heard (None if never)."""
        return None if self.last_heard_s is None else float(now_s) - self.last_heard_s

    def stats(self) -> Dict[str, Any]:
        return {"commands_sent": self.commands_sent, "speeds_capped": self.speeds_capped,
                "rejected_commands": dict(self.rejected_commands), "rejected_frames": dict(self.frames.rejected),
                "frames_accepted": self.frames.accepted, "sequence_resyncs": self.frames.resyncs,
                "heartbeats_sent": self.heartbeats_sent, "heartbeats_received": self.heartbeats_received}


# ---------------------------------------------------------------------------------------------------
# link quality
@dataclass(frozen=True)
class LinkQuality:
    """What :class:`LinkMonitor` measured (see there); NaN where there is not enough data yet."""

    window_s: float
    loss_fraction: float
    frames_expected: int
    frames_received: int
    delay_s: float


class LinkMonitor:
    """Loss and extra delay of a device's frame stream, from what arrives (no clock sync needed).

    * Loss: the device numbers its frames, so the frames it sent in the last ``window_s`` are the span
      of the sequence numbers received in it (u32 wrap handled); loss = 1 − received / expected, NaN
      while fewer than ``min_expected`` are expected. A sequence that jumps back by more than a window
      (the device restarted) starts the count afresh.
    * Delay: offset = receive wall time − the device's stamp (any constant clock offset cancels); the
      extra delay is the median offset over the last ``recent_s`` minus the smallest over the last
      ``baseline_s`` (network jitter only ever adds, so the minimum is the undelayed path). A link that
      is late from the very first frame cannot be told from a clock offset: it reads 0.
    """

    def __init__(self, window_s: float = 2.0, baseline_s: float = 30.0, recent_s: float = 0.5,
                 min_expected: int = 10):
        for name, v in (("window_s", window_s), ("baseline_s", baseline_s), ("recent_s", recent_s)):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"{name}: expected a positive number, got {v!r}")
        self.window_s, self.baseline_s, self.recent_s = float(window_s), float(baseline_s), float(recent_s)
        self.min_expected = int(min_expected)
        self._seqs: Deque[Tuple[float, int]] = deque()  # (t, unwrapped sequence)
        self._offsets: Deque[Tuple[float, float]] = deque()  # (t, offset s)
        self._last_raw: Optional[int] = None
        self._unwrapped = 0

    def observe(self, now_s: float, sequence: int, offset_s: Optional[float] = None) -> None:
        """An accepted frame with ``sequence`` at ``now_s`` (monotonic), with its clock offset if known."""
        t = float(now_s)
        seq = int(sequence) % SEQUENCE_MODULUS
        if self._last_raw is None:
            self._unwrapped = seq
        else:
            d = (seq - self._last_raw) % SEQUENCE_MODULUS
            if d >= SEQUENCE_MODULUS // 2:
                d -= SEQUENCE_MODULUS  # behind (a late frame) or a restart
            if d < -max(self.min_expected, len(self._seqs)) - 64:
                self._seqs.clear()  # restarted device: a new numbering
            self._unwrapped += d
        self._last_raw = seq
        self._seqs.append((t, self._unwrapped))
        if offset_s is not None and math.isfinite(offset_s):
            self._offsets.append((t, float(offset_s)))
        self._trim(t)

    def _trim(self, t: float) -> None:
        while self._seqs and self._seqs[0][0] < t - self.window_s:
            self._seqs.popleft()
        while self._offsets and self._offsets[0][0] < t - self.baseline_s:
            self._offsets.popleft()

    def quality(self, now_s: float) -> LinkQuality:
        t = float(now_s)
        self._trim(t)
        if self._seqs:
            s = np.array([q for _, q in self._seqs])
            expected = int(s.max() - s.min() + 1)
            received = int(np.unique(s).size)
        else:
            expected = received = 0
        loss = 1.0 - received / expected if expected >= self.min_expected else math.nan
        recent = [o for (ti, o) in self._offsets if ti >= t - self.recent_s]
        delay = float(np.median(recent)) - min(o for _, o in self._offsets) if recent else math.nan
        return LinkQuality(self.window_s, loss, expected, received, delay)


# ---------------------------------------------------------------------------------------------------
# tension sensors
@dataclass(frozen=True)
class TensionSample:
    """A TENSION_READING accepted from a DAQ channel: value as measured (never clamped), valid = status
    OK and neither SATURATED nor FAULT."""

    tension_n: float
    valid: bool
    status: TensionStatus
    sequence: int
    timestamp_ns: int


class TensionDriverCore:
    """One DAQ channel (robot ``robot_index``, 1-based; device id k − 1)."""

    def __init__(self, robot_index: int, *, key: Optional[bytes] = None):
        self.robot_index = int(robot_index)
        self.device_id = device_id_of_robot(robot_index)
        self.frames = FrameChecker(self.device_id, (MsgType.TENSION_READING,), key=key)
        self.last_heard_s: Optional[float] = None
        self.invalid_readings = 0

    def receive(self, data, now_s: float) -> Optional[TensionSample]:
        frame = self.frames.check(data)
        if frame is None:
            return None
        self.last_heard_s = float(now_s)
        m: TensionReading = frame.message  # type: ignore[assignment]
        valid = m.ok and not m.saturated and not m.fault
        if not valid:
            self.invalid_readings += 1
        return TensionSample(m.tension_n, valid, m.status, frame.sequence, frame.timestamp_ns)

    def silent_for(self, now_s: float) -> Optional[float]:
        return None if self.last_heard_s is None else float(now_s) - self.last_heard_s

    def stats(self) -> Dict[str, Any]:
        return {"frames_accepted": self.frames.accepted, "rejected_frames": dict(self.frames.rejected),
                "invalid_readings": self.invalid_readings, "sequence_resyncs": self.frames.resyncs}


@dataclass(frozen=True)
class AggregateTensions:
    """Every cable at one instant: tensions_n (n,) latest value (NaN if none yet); valid (n,) a valid
    reading received at most ``stale_after_s`` ago; age_s (n,) time since the latest reading (inf if
    none)."""

    tensions_n: np.ndarray
    valid: np.ndarray
    age_s: np.ndarray


class TensionAggregator:
    """Latest tension of each of ``n_robots`` cables and its freshness (the ``tensions`` topic).

    ``update(k, value, valid, received_s)`` records robot k's (1-based) reading with the time it was
    received (one clock for updates and snapshots); ``snapshot(now_s)``: valid[j] = the latest reading
    of cable j is valid and ``now_s − received_s <= stale_after_s``. Values are kept as measured; a
    stale one is reported as NaN (mcss_msgs/CableTensions: "NaN when that sensor has no fresh reading"),
    so a silent sensor reads as silent, not as a bad value.
    """

    def __init__(self, n_robots: int, stale_after_s: float):
        if isinstance(n_robots, bool) or not isinstance(n_robots, numbers.Integral) or n_robots < 1:
            raise ValueError(f"n_robots: expected an integer >= 1, got {n_robots!r}")
        s = float(stale_after_s)
        if not math.isfinite(s) or s <= 0.0:
            raise ValueError(f"stale_after_s: must be a finite number > 0, got {stale_after_s!r}")
        self.n_robots = int(n_robots)
        self.stale_after_s = s
        self._value = np.full(self.n_robots, np.nan)
        self._valid = np.zeros(self.n_robots, dtype=bool)
        self._time = np.full(self.n_robots, -np.inf)
        self.updates = 0
        self.rejected: Counter = Counter()

    def update(self, robot_index: int, tension_n: float, valid: bool, received_s: float) -> bool:
        """Record a reading; False (counted in ``rejected``) for a robot index outside 1..n or a
        non-finite time."""
        if isinstance(robot_index, bool) or not isinstance(robot_index, numbers.Integral) \
                or not 1 <= robot_index <= self.n_robots:
            self.rejected["unknown_robot"] += 1
            return False
        t = float(received_s)
        if not math.isfinite(t):
            self.rejected["bad_time"] += 1
            return False
        j = int(robot_index) - 1
        v = float(tension_n)
        self._value[j] = v
        self._valid[j] = bool(valid) and math.isfinite(v)
        self._time[j] = t
        self.updates += 1
        return True

    def snapshot(self, now_s: float) -> AggregateTensions:
        age = float(now_s) - self._time
        fresh = age <= self.stale_after_s
        return AggregateTensions(np.where(fresh, self._value, np.nan), self._valid & fresh, age)


# ---------------------------------------------------------------------------------------------------
# trackers
@dataclass(frozen=True)
class ObjectSample:
    position_m: Tuple[float, float, float]
    velocity_mps: Tuple[float, float, float]
    valid: bool
    sequence: int
    timestamp_ns: int


class ObjectTrackerCore:
    """OBJECT_POSE frames of the object tracker (device ``device_id``, default 0)."""

    def __init__(self, device_id: int = OBJECT_TRACKER_DEVICE_ID, *, key: Optional[bytes] = None):
        self.frames = FrameChecker(device_id, (MsgType.OBJECT_POSE,), key=key)
        self.last_heard_s: Optional[float] = None

    def receive(self, data, now_s: float) -> Optional[ObjectSample]:
        frame = self.frames.check(data)
        if frame is None:
            return None
        self.last_heard_s = float(now_s)
        m: ObjectPose = frame.message  # type: ignore[assignment]
        return ObjectSample(m.position_m, m.velocity_mps, m.valid, frame.sequence, frame.timestamp_ns)

    def silent_for(self, now_s: float) -> Optional[float]:
        return None if self.last_heard_s is None else float(now_s) - self.last_heard_s

    def stats(self) -> Dict[str, Any]:
        return {"frames_accepted": self.frames.accepted, "rejected_frames": dict(self.frames.rejected)}


@dataclass(frozen=True)
class TrackedObstacle:
    """One obstacle of an OBSTACLE_LIST: ``obstacle_id`` the scenario's id of wire id ``wire_id`` (or
    ``'tracked_<i>'`` for a wire id the scenario does not list); ``shape`` placed at the measured
    reference point; velocity of the reference point."""

    obstacle_id: str
    wire_id: int
    shape: Any
    velocity_mps: Tuple[float, float, float]


class ObstacleTrackerCore:
    """OBSTACLE_LIST frames of the obstacle tracker (device ``device_id``, default 1); wire id i is
    ``dynamic_ids[i]`` (the scenario's ``dynamic_obstacles[i].id``). Obstacles with an unknown wire id
    are kept (an obstacle is never dropped) as ``tracked_<i>`` and counted in ``unknown_ids``."""

    def __init__(self, dynamic_ids: Sequence[str], device_id: int = OBSTACLE_TRACKER_DEVICE_ID, *,
                 key: Optional[bytes] = None):
        self.dynamic_ids = tuple(str(i) for i in dynamic_ids)
        self.frames = FrameChecker(device_id, (MsgType.OBSTACLE_LIST,), key=key)
        self.last_heard_s: Optional[float] = None
        self.unknown_ids = 0

    def receive(self, data, now_s: float) -> Optional[List[TrackedObstacle]]:
        frame = self.frames.check(data)
        if frame is None:
            return None
        self.last_heard_s = float(now_s)
        m: ObstacleList = frame.message  # type: ignore[assignment]
        out = []
        for r in m.obstacles:
            if r.obstacle_id < len(self.dynamic_ids):
                name = self.dynamic_ids[r.obstacle_id]
            else:
                name = f"tracked_{r.obstacle_id}"
                self.unknown_ids += 1
            out.append(TrackedObstacle(name, r.obstacle_id, r.to_shape(), r.velocity_mps))
        return out

    def silent_for(self, now_s: float) -> Optional[float]:
        return None if self.last_heard_s is None else float(now_s) - self.last_heard_s

    def stats(self) -> Dict[str, Any]:
        return {"frames_accepted": self.frames.accepted, "rejected_frames": dict(self.frames.rejected),
                "unknown_ids": self.unknown_ids}


def static_obstacle_entries(scenario: Scenario) -> List[Tuple[str, Any]]:
    """(``'static_<i>'``, shape) for every static obstacle of the scenario, in file order."""
    out = []
    for i, s in enumerate(scenario.static_obstacles):
        if not isinstance(s, (Sphere, Cylinder, Cuboid)):
            raise ValueError(f"static_obstacles[{i}]: unsupported shape {type(s).__name__}")
        out.append((f"static_{i}", s))
    return out
