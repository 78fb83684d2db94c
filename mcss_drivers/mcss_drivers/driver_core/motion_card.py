"""The driver side of one robot's motion card (architecture §3): limit enforcement and checked frames.

:meth:`MotionCardDriverCore.command` checks a joint command (length, finiteness, the rig's joint
limits; speeds capped to the driver's ``max_joint_speed_radps``) and encodes it only when it passes: a
target outside the joint limits is never encoded, so the card keeps its last target.
:meth:`~MotionCardDriverCore.receive` decodes the card's frames (protocol errors, wrong device id and
sequence replay / reordering are counted by reason, never raised) and feeds the link monitor;
:meth:`~MotionCardDriverCore.heartbeat` emits a HEARTBEAT every period. Pure: numpy and mcss_core only.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from collections import Counter
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np

from mcss_core import validation as val

from ..protocol import SEQUENCE_MODULUS, Heartbeat, JointCommand, JointState, MsgType, encode_frame
from .frames import DeviceStreamCore, device_id_of_robot
from .link import LinkMonitor

__all__ = ["COMMAND_REJECT_REASONS", "CommandOutcome", "JointStateSample", "MotionCardDriverCore"]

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
    """(list of floats, None) or (None, (reason, field, problem)) for a sequence of numbers: a
    classification into command reject reasons, not a raising check."""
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


class MotionCardDriverCore(DeviceStreamCore):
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
        lim = val.array(joint_limits_rad, "joint_limits_rad", (3, 2))
        if np.any(lim[:, 0] >= lim[:, 1]):
            raise ValueError(f"joint_limits_rad: expected [lo, hi] with lo < hi, got {lim.tolist()}")
        self.joint_limits_rad = lim
        self.max_joint_speed_radps = val.positive(max_joint_speed_radps, "max_joint_speed_radps")
        self.heartbeat_period_s = val.positive(heartbeat_period_s, "heartbeat_period_s")
        self._sequence = val.integer(initial_sequence, "initial_sequence") % SEQUENCE_MODULUS
        self._key = key
        self._next_heartbeat_s: Optional[float] = None
        super().__init__(self.device_id, (MsgType.JOINT_STATE, MsgType.HEARTBEAT), key=key)
        self.link = LinkMonitor()
        self.rejected_commands: Counter = Counter()
        self.commands_sent = 0
        self.speeds_capped = 0
        self.heartbeats_sent = 0
        self.heartbeats_received = 0
        self.last_state: Optional[JointStateSample] = None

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

    @property
    def next_heartbeat_s(self) -> Optional[float]:
        """When the next HEARTBEAT is due (monotonic s; None before the first)."""
        return self._next_heartbeat_s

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
        frame = self.accept_frame(data, now_s)
        if frame is None:
            return None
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

    def stats(self) -> Dict[str, Any]:
        return {"commands_sent": self.commands_sent, "speeds_capped": self.speeds_capped,
                "rejected_commands": dict(self.rejected_commands), "rejected_frames": dict(self.frames.rejected),
                "frames_accepted": self.frames.accepted, "sequence_resyncs": self.frames.resyncs,
                "heartbeats_sent": self.heartbeats_sent, "heartbeats_received": self.heartbeats_received}
