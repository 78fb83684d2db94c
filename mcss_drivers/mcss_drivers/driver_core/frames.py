"""Checked reception of device frames, the base of every driver core, and the wire conventions.

The rclpy nodes in :mod:`mcss_drivers.nodes` move datagrams between a
:class:`mcss_drivers.transport.UdpEndpoint` and the driver cores, and turn their typed results into
messages (:mod:`mcss_ros.conversions`); the cores work on bytes, numbers and :mod:`mcss_core`
shapes, no ROS import (architecture §3, §6).

Wire conventions (see :mod:`mcss_drivers.protocol`): robot k (1-based, ROS namespace ``robot_<k>``) is
device id k − 1 on its motion card and on its DAQ channel; the object tracker is device 0 and the
obstacle tracker device 1 on their own ports.
"""
from __future__ import annotations

from collections import Counter
from typing import Any, Dict, Optional, Sequence, Tuple

from mcss_core import validation as val

from ..protocol import Frame, MsgType, ProtocolError, SequenceTracker, decode_frame

__all__ = ["OBJECT_TRACKER_DEVICE_ID", "OBSTACLE_TRACKER_DEVICE_ID", "device_id_of_robot", "joint_names",
           "FrameChecker", "DeviceStreamCore"]

OBJECT_TRACKER_DEVICE_ID = 0
OBSTACLE_TRACKER_DEVICE_ID = 1


def device_id_of_robot(robot_index: int) -> int:
    """Wire device id of robot k (1-based): k − 1."""
    return val.integer(robot_index, "robot_index", ge=1, le=256) - 1


def joint_names(robot_index: int) -> Tuple[str, str, str]:
    """``robot_<k>/joint_1..3``."""
    return tuple(f"robot_{int(robot_index)}/joint_{j}" for j in (1, 2, 3))  # type: ignore[return-value]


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
        self.device_id = val.integer(device_id, "device_id", ge=0, le=255)
        self.accepted_types = frozenset(MsgType(t) for t in accepted_types)
        self._key = key
        self._resync_after = val.integer(resync_after, "resync_after", ge=1)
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


class DeviceStreamCore:
    """The frames of one device (``device_id``, of ``accepted_types``) through a :class:`FrameChecker`
    (``frames``), and when the device was last heard (``last_heard_s``, the receive clock)."""

    def __init__(self, device_id: int, accepted_types: Sequence[MsgType], *, key: Optional[bytes] = None):
        self.frames = FrameChecker(device_id, accepted_types, key=key)
        self.last_heard_s: Optional[float] = None

    def accept_frame(self, data, now_s: float) -> Optional[Frame]:
        """The checked frame of one datagram received at ``now_s`` (None if rejected, counted in
        ``frames.rejected``); an accepted frame makes ``now_s`` the time the device was last heard."""
        frame = self.frames.check(data)
        if frame is not None:
            self.last_heard_s = float(now_s)
        return frame

    def silent_for(self, now_s: float) -> Optional[float]:
        """Seconds since the device was last heard (None if never)."""
        return None if self.last_heard_s is None else float(now_s) - self.last_heard_s

    def frame_stats(self) -> Dict[str, Any]:
        return {"frames_accepted": self.frames.accepted, "rejected_frames": dict(self.frames.rejected)}
