"""MCSS device wire protocol: a pure codec between datagram bytes and typed, frozen messages.

One binary format is shared by every device the drivers talk to (motion cards, tension DAQ, object
tracker, obstacle tracker; architecture §3 "each speaks a small documented wire protocol (UDP
datagrams: sequence number, timestamp, payload, checksum)"). This module only turns bytes into values
and back; sockets live in :mod:`mcss_drivers.transport`, the emulated devices in
:mod:`mcss_drivers.fake`. Pure: struct, zlib, hmac, hashlib and mcss_core.validation; no ROS import.

Frame layout (all integers and floats little-endian; ``N`` = payload length)
-----------------------------------------------------------------------------

===========  =====  ================  ==========================================================
offset       bytes  type              field
===========  =====  ================  ==========================================================
0            4      bytes             magic ``b"MCSS"``
4            1      u8                protocol version (``1``)
5            1      u8                message type (table below)
6            1      u8                device id: robot index k (motion card, tension sensor) or
                                      tracker id
7            1      u8                flags: bit 0 = HMAC trailer present; bits 1–7 reserved (0)
8            4      u32               sequence number, monotonic per sender (wraps mod 2^32)
12           8      u64               timestamp, ns, sender's clock
20           2      u16               payload length N
22           N      payload           message payload (table below)
22+N         4      u32               CRC-32 (``zlib.crc32``) of bytes [0, 22+N): header + payload
26+N         32     bytes (optional)  HMAC-SHA256(key, bytes [0, 22+N)), only when flag bit 0 is set
===========  =====  ================  ==========================================================

Total frame size: 26 + N bytes, or 58 + N with the HMAC trailer; at most 65507 bytes (one IPv4
UDP datagram). The HMAC covers header and payload (so the flags, device id, sequence and timestamp
are authenticated) and is checked with :func:`hmac.compare_digest`. Authentication is optional here:
``encode_frame(..., key=k)`` sets flag bit 0 and appends the tag; ``decode_frame(..., key=k)``
requires a tag and verifies it; ``decode_frame(...)`` without a key rejects a tagged frame (it cannot
be verified). The CRC detects transmission damage, the HMAC detects forgery.

Payloads (f64 = IEEE-754 binary64, f32 = binary32; every float must be finite)
-----------------------------------------------------------------------------

==========  ===============  =====  ===============================================================
type        message          bytes  payload
==========  ===============  =====  ===============================================================
1           JOINT_COMMAND    48     target joint angles φ1..φ3 rad (3×f64); max joint speeds
                                    rad/s (3×f64, ≥ 0)
2           JOINT_STATE      49     joint angles rad (3×f64); joint velocities rad/s (3×f64);
                                    status u8: bit0 enabled, bit1 fault, bit2 at/over a joint limit
3           TENSION_READING  9      cable tension N (f64, signed, never clamped); status u8:
                                    bit0 ok, bit1 saturated (outside the sensor range), bit2 fault
4           OBJECT_POSE      81     object position m (3×f64); velocity m/s (3×f64); valid u8 (0/1);
                                    orientation: unit quaternion w, x, y, z (4×f64, body to world)
5           OBSTACLE_LIST    2+63c  count c (u16), then c records of 63 bytes: id (u16); shape (u8:
                                    1 sphere, 2 cylinder, 3 cuboid); dims m (3×f32: sphere (r,0,0),
                                    cylinder (r,h,0), cuboid (c1,c2,c3)); reference-point position m
                                    (3×f64: sphere/cuboid centre, cylinder bottom centre, spec §3.4);
                                    velocity m/s (3×f64)
6           HEARTBEAT        0      (empty: the header's device id, sequence and timestamp say it)
==========  ===============  =====  ===============================================================

Status bits not listed are reserved and must be 0. At most :data:`MAX_OBSTACLES` records fit a frame.

Errors
------
:func:`decode_frame` raises :class:`ProtocolError` (a ``ValueError``) for every malformed input and
never another exception type. ``ProtocolError.reason`` is one of :data:`REASONS` (checked in this
order): ``not_bytes``, ``truncated``, ``bad_magic``, ``unknown_version``, ``unknown_type``,
``bad_flags``, ``length_mismatch`` (header length vs. datagram size), ``checksum_mismatch``,
``unexpected_hmac`` (tagged frame, no key), ``missing_hmac`` (key given, frame untagged),
``bad_hmac``, ``bad_payload_length`` (payload size vs. message type), ``non_finite`` (NaN/inf in a
float field), ``bad_value`` (reserved status bits, unknown shape code, a valid byte other than 0/1,
a negative speed, bad obstacle dims).

Conventions: device id k = robot index for a motion card and its tension sensor; the fake rig's object
tracker is id 0 and its obstacle tracker id 1 (each device has its own UDP port, so ids only need to be
unique per port). A motion card answers a HEARTBEAT with a HEARTBEAT. :func:`peek_header` reads the
header without checking length, CRC or HMAC (for routing only).

Sequence numbers: :class:`SequenceTracker` accepts a frame only when its sequence number is newer
than every earlier accepted one from the same sender (serial-number arithmetic, RFC 1982, so the u32
wrap is handled) and counts rejections as ``replay``, ``out_of_order`` or ``stale``.
"""
from __future__ import annotations

import hashlib
import math
import hmac
import numbers
import struct
import zlib
from dataclasses import dataclass, field
from enum import IntEnum, IntFlag
from typing import Dict, Hashable, Optional, Tuple, Union

from mcss_core.validation import boolean, finite_array, integer, non_negative, number

__all__ = [
    "MAGIC", "VERSION", "FLAG_HMAC", "MIN_KEY_BYTES", "HEADER_SIZE", "CRC_SIZE", "HMAC_SIZE", "MAX_FRAME_BYTES",
    "MAX_OBSTACLES", "OBSTACLE_RECORD_SIZE", "REASONS", "ProtocolError", "MsgType", "JointStatus",
    "TensionStatus", "ShapeCode", "JointCommand", "JointState", "TensionReading", "ObjectPose",
    "ObstacleRecord", "ObstacleList", "Heartbeat", "Message", "Frame", "encode_frame", "decode_frame",
    "encode_payload", "decode_payload", "Header", "peek_header", "SequenceTracker", "SEQUENCE_MODULUS",
    "check_key",
]

MAGIC = b"MCSS"
VERSION = 1
FLAG_HMAC = 0x01
_KNOWN_FLAGS = FLAG_HMAC

_HEADER = struct.Struct("<4sBBBBIQH")
_CRC = struct.Struct("<I")
HEADER_SIZE = _HEADER.size  # 22
CRC_SIZE = _CRC.size  # 4
HMAC_SIZE = hashlib.sha256().digest_size  # 32
MAX_FRAME_BYTES = 65507  # largest IPv4 UDP payload
MIN_KEY_BYTES = 16
SEQUENCE_MODULUS = 1 << 32
_U64_MAX = (1 << 64) - 1

REASONS = ("not_bytes", "truncated", "bad_magic", "unknown_version", "unknown_type", "bad_flags",
           "length_mismatch", "checksum_mismatch", "unexpected_hmac", "missing_hmac", "bad_hmac",
           "bad_payload_length", "non_finite", "bad_value")


class ProtocolError(ValueError):
    """A frame that cannot be decoded; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, message: str):
        if reason not in REASONS:  # programming error inside this module
            raise AssertionError(f"unknown ProtocolError reason {reason!r}")
        super().__init__(f"{reason}: {message}")
        self.reason = reason


class MsgType(IntEnum):
    JOINT_COMMAND = 1
    JOINT_STATE = 2
    TENSION_READING = 3
    OBJECT_POSE = 4
    OBSTACLE_LIST = 5
    HEARTBEAT = 6


class JointStatus(IntFlag):
    """JOINT_STATE status bits."""

    NONE = 0
    ENABLED = 1
    FAULT = 2
    LIMIT = 4  # a joint is at a limit, or the last command asked for a target outside the limits


class TensionStatus(IntFlag):
    """TENSION_READING status bits."""

    NONE = 0
    OK = 1
    SATURATED = 2  # reading outside the sensor's rated range (the value itself is not clamped)
    FAULT = 4


class ShapeCode(IntEnum):
    SPHERE = 1
    CYLINDER = 2
    CUBOID = 3


_JOINT_MASK = int(JointStatus.ENABLED | JointStatus.FAULT | JointStatus.LIMIT)
_TENSION_MASK = int(TensionStatus.OK | TensionStatus.SATURATED | TensionStatus.FAULT)
_U16_MAX = 0xFFFF
_F32_MAX = 3.4028234663852886e38


# ---------------------------------------------------------------------------------------------------
# validation helpers (ValueError naming the field; the checks are mcss_core.validation's)
def _vec3(value, name: str) -> Tuple[float, float, float]:
    """Three finite numbers as a tuple of floats, each checked by ``validation.number`` (so a bool entry
    is refused; ``validation.vector3`` would give an array and take bools as numbers)."""
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{name}: expected 3 numbers, got {type(value).__name__} {value!r}") from None
    if len(items) != 3:
        raise ValueError(f"{name}: expected 3 numbers, got {len(items)}")
    return tuple(number(v, f"{name}[{i}]") for i, v in enumerate(items))  # type: ignore[return-value]


def _status(value, name: str, flags, mask: int):
    """A status byte as the ``flags`` type, refusing bits outside ``mask`` (reserved, must be 0)."""
    s = integer(int(value) if isinstance(value, IntFlag) else value, name, ge=0, le=0xFF)
    if s & ~mask:
        raise ValueError(f"{name}: reserved bits set in {s:#04x}")
    return flags(s)


def _f32(value: float, name: str) -> float:
    """Round a finite float to binary32 (exactly what the wire carries)."""
    if abs(value) > _F32_MAX:
        raise ValueError(f"{name}: {value!r} does not fit a float32")
    return struct.unpack("<f", struct.pack("<f", value))[0]


# ---------------------------------------------------------------------------------------------------
# messages
@dataclass(frozen=True)
class JointCommand:
    """Motion-card command: target joint angles (rad) and per-joint speed limits (rad/s, ≥ 0)."""

    angles_rad: Tuple[float, float, float]
    max_speeds_radps: Tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "angles_rad", _vec3(self.angles_rad, "JointCommand.angles_rad"))
        speeds = _vec3(self.max_speeds_radps, "JointCommand.max_speeds_radps")
        object.__setattr__(self, "max_speeds_radps", tuple(non_negative(v, f"JointCommand.max_speeds_radps[{i}]")
                                                           for i, v in enumerate(speeds)))


@dataclass(frozen=True)
class JointState:
    """Motion-card state: joint angles (rad), velocities (rad/s) and :class:`JointStatus` bits."""

    angles_rad: Tuple[float, float, float]
    velocities_radps: Tuple[float, float, float]
    status: JointStatus = JointStatus.ENABLED

    def __post_init__(self) -> None:
        object.__setattr__(self, "angles_rad", _vec3(self.angles_rad, "JointState.angles_rad"))
        object.__setattr__(self, "velocities_radps", _vec3(self.velocities_radps, "JointState.velocities_radps"))
        object.__setattr__(self, "status", _status(self.status, "JointState.status", JointStatus, _JOINT_MASK))

    @property
    def enabled(self) -> bool:
        return bool(self.status & JointStatus.ENABLED)

    @property
    def fault(self) -> bool:
        return bool(self.status & JointStatus.FAULT)

    @property
    def at_limit(self) -> bool:
        return bool(self.status & JointStatus.LIMIT)


@dataclass(frozen=True)
class TensionReading:
    """Tension-sensor reading: cable tension (N, as measured, never clamped) and :class:`TensionStatus`."""

    tension_n: float
    status: TensionStatus = TensionStatus.OK

    def __post_init__(self) -> None:
        object.__setattr__(self, "tension_n", number(self.tension_n, "TensionReading.tension_n"))
        object.__setattr__(self, "status", _status(self.status, "TensionReading.status", TensionStatus,
                                                   _TENSION_MASK))

    @property
    def ok(self) -> bool:
        return bool(self.status & TensionStatus.OK)

    @property
    def saturated(self) -> bool:
        return bool(self.status & TensionStatus.SATURATED)

    @property
    def fault(self) -> bool:
        return bool(self.status & TensionStatus.FAULT)


@dataclass(frozen=True)
class ObjectPose:
    """Object tracker output: position of the object's centre (m), velocity (m/s), valid flag and the
    object's orientation (unit quaternion w, x, y, z from the body frame to the world; default upright)."""

    position_m: Tuple[float, float, float]
    velocity_mps: Tuple[float, float, float]
    valid: bool = True
    orientation_wxyz: Tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_m", _vec3(self.position_m, "ObjectPose.position_m"))
        object.__setattr__(self, "velocity_mps", _vec3(self.velocity_mps, "ObjectPose.velocity_mps"))
        object.__setattr__(self, "valid", boolean(self.valid, "ObjectPose.valid"))
        object.__setattr__(self, "orientation_wxyz", _unit_quaternion(self.orientation_wxyz,
                                                                      "ObjectPose.orientation_wxyz"))


def _unit_quaternion(value, field: str) -> Tuple[float, float, float, float]:
    """Four finite floats of norm 1 (within 1e-6)."""
    try:
        q = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected 4 numbers, got {value!r}") from None
    if len(q) != 4 or not all(math.isfinite(v) for v in q):
        raise ValueError(f"{field}: expected 4 finite numbers, got {value!r}")
    if abs(math.sqrt(sum(v * v for v in q)) - 1.0) > 1e-6:
        raise ValueError(f"{field}: must be a unit quaternion, got norm {math.sqrt(sum(v * v for v in q))!r}")
    return q  # type: ignore[return-value]


@dataclass(frozen=True)
class ObstacleRecord:
    """One tracked obstacle. ``dims_m`` are carried as float32 and stored here already rounded to
    float32 (so a record round-trips exactly): sphere (r, 0, 0), cylinder (r, h, 0), cuboid (c1, c2, c3).
    ``position_m`` is the reference point (sphere/cuboid centre, cylinder bottom centre, spec §3.4)."""

    obstacle_id: int
    shape: ShapeCode
    dims_m: Tuple[float, float, float]
    position_m: Tuple[float, float, float]
    velocity_mps: Tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacle_id", integer(self.obstacle_id, "ObstacleRecord.obstacle_id", ge=0,
                                                        le=_U16_MAX))
        code = self.shape
        if isinstance(code, bool) or not isinstance(code, numbers.Integral) \
                or int(code) not in ShapeCode._value2member_map_:
            raise ValueError(f"ObstacleRecord.shape: expected a ShapeCode (1 sphere, 2 cylinder, 3 cuboid), "
                             f"got {code!r}")
        code = ShapeCode(int(code))
        object.__setattr__(self, "shape", code)
        dims = tuple(_f32(d, f"ObstacleRecord.dims_m[{i}]")
                     for i, d in enumerate(_vec3(self.dims_m, "ObstacleRecord.dims_m")))
        used = {ShapeCode.SPHERE: 1, ShapeCode.CYLINDER: 2, ShapeCode.CUBOID: 3}[code]
        for i, d in enumerate(dims):
            if i < used and not d > 0.0:
                raise ValueError(f"ObstacleRecord.dims_m[{i}]: must be > 0 for a {code.name.lower()}, got {d!r}")
            if i >= used and d != 0.0:
                raise ValueError(f"ObstacleRecord.dims_m[{i}]: unused for a {code.name.lower()}, must be 0, got {d!r}")
        object.__setattr__(self, "dims_m", dims)
        object.__setattr__(self, "position_m", _vec3(self.position_m, "ObstacleRecord.position_m"))
        object.__setattr__(self, "velocity_mps", _vec3(self.velocity_mps, "ObstacleRecord.velocity_mps"))

    @classmethod
    def from_shape(cls, obstacle_id: int, shape, velocity_mps=(0.0, 0.0, 0.0)) -> "ObstacleRecord":
        """Record of an :mod:`mcss_core.geometry` shape (Sphere, Cylinder, Cuboid) at its placement."""
        from mcss_core.geometry import Cuboid, Cylinder, Sphere

        if isinstance(shape, Sphere):
            return cls(obstacle_id, ShapeCode.SPHERE, (shape.radius_m, 0.0, 0.0), shape.center_m, velocity_mps)
        if isinstance(shape, Cylinder):
            return cls(obstacle_id, ShapeCode.CYLINDER, (shape.radius_m, shape.height_m, 0.0),
                       shape.base_center_m, velocity_mps)
        if isinstance(shape, Cuboid):
            return cls(obstacle_id, ShapeCode.CUBOID, tuple(shape.size_m), shape.center_m, velocity_mps)
        raise ValueError(f"shape: expected Sphere, Cylinder or Cuboid, got {type(shape).__name__}")

    def to_shape(self):
        """The :mod:`mcss_core.geometry` shape at ``position_m`` (dims as carried, float32-rounded)."""
        from mcss_core.geometry import Cuboid, Cylinder, Sphere

        if self.shape == ShapeCode.SPHERE:
            return Sphere(self.position_m, self.dims_m[0])
        if self.shape == ShapeCode.CYLINDER:
            return Cylinder(self.position_m, self.dims_m[0], self.dims_m[1])
        return Cuboid(self.position_m, self.dims_m)


OBSTACLE_RECORD_SIZE = 63
_OBST_REC = struct.Struct("<HB3f3d3d")
_OBST_COUNT = struct.Struct("<H")
MAX_OBSTACLES = (MAX_FRAME_BYTES - HEADER_SIZE - CRC_SIZE - HMAC_SIZE - _OBST_COUNT.size) // OBSTACLE_RECORD_SIZE


@dataclass(frozen=True)
class ObstacleList:
    """Obstacle tracker output: the tracked obstacles (at most :data:`MAX_OBSTACLES`)."""

    obstacles: Tuple[ObstacleRecord, ...] = ()

    def __post_init__(self) -> None:
        try:
            items = tuple(self.obstacles)
        except TypeError:
            raise ValueError(f"ObstacleList.obstacles: expected a sequence of ObstacleRecord, got "
                             f"{type(self.obstacles).__name__}") from None
        for i, r in enumerate(items):
            if not isinstance(r, ObstacleRecord):
                raise ValueError(f"ObstacleList.obstacles[{i}]: expected ObstacleRecord, got {type(r).__name__}")
        if len(items) > MAX_OBSTACLES:
            raise ValueError(f"ObstacleList.obstacles: at most {MAX_OBSTACLES} fit one frame, got {len(items)}")
        object.__setattr__(self, "obstacles", items)


@dataclass(frozen=True)
class Heartbeat:
    """Liveness message (empty payload)."""


Message = Union[JointCommand, JointState, TensionReading, ObjectPose, ObstacleList, Heartbeat]

_TYPE_OF = {JointCommand: MsgType.JOINT_COMMAND, JointState: MsgType.JOINT_STATE,
            TensionReading: MsgType.TENSION_READING, ObjectPose: MsgType.OBJECT_POSE,
            ObstacleList: MsgType.OBSTACLE_LIST, Heartbeat: MsgType.HEARTBEAT}

_S_CMD = struct.Struct("<6d")
_S_STATE = struct.Struct("<6dB")
_S_TENSION = struct.Struct("<dB")
_S_POSE = struct.Struct("<6dB4d")


@dataclass(frozen=True)
class Frame:
    """A decoded frame: header fields and the typed message."""

    msg_type: MsgType
    device_id: int
    sequence: int
    timestamp_ns: int
    message: Message
    authenticated: bool = False
    flags: int = field(default=0)


# ---------------------------------------------------------------------------------------------------
# payload codecs
def encode_payload(message: Message) -> bytes:
    """Payload bytes of a message (see the payload table)."""
    if isinstance(message, JointCommand):
        return _S_CMD.pack(*message.angles_rad, *message.max_speeds_radps)
    if isinstance(message, JointState):
        return _S_STATE.pack(*message.angles_rad, *message.velocities_radps, int(message.status))
    if isinstance(message, TensionReading):
        return _S_TENSION.pack(message.tension_n, int(message.status))
    if isinstance(message, ObjectPose):
        return _S_POSE.pack(*message.position_m, *message.velocity_mps, 1 if message.valid else 0,
                            *message.orientation_wxyz)
    if isinstance(message, ObstacleList):
        parts = [_OBST_COUNT.pack(len(message.obstacles))]
        parts += [_OBST_REC.pack(r.obstacle_id, int(r.shape), *r.dims_m, *r.position_m, *r.velocity_mps)
                  for r in message.obstacles]
        return b"".join(parts)
    if isinstance(message, Heartbeat):
        return b""
    raise ValueError(f"message: expected one of {', '.join(t.__name__ for t in _TYPE_OF)}, "
                     f"got {type(message).__name__}")


def _check_finite(values, what: str) -> None:
    try:
        finite_array(values, what)
    except ValueError as exc:
        raise ProtocolError("non_finite", str(exc)) from None


def _fixed(payload: bytes, s: struct.Struct, name: str) -> tuple:
    if len(payload) != s.size:
        raise ProtocolError("bad_payload_length", f"{name} payload must be {s.size} bytes, got {len(payload)}")
    return s.unpack(payload)


def _build(factory, *args):
    try:
        return factory(*args)
    except ProtocolError:
        raise
    except ValueError as exc:
        raise ProtocolError("bad_value", str(exc)) from None


def decode_payload(msg_type: MsgType, payload: bytes) -> Message:
    """Typed message from payload bytes; raises :class:`ProtocolError` (reasons ``bad_payload_length``,
    ``non_finite``, ``bad_value``)."""
    if msg_type == MsgType.JOINT_COMMAND:
        v = _fixed(payload, _S_CMD, "JOINT_COMMAND")
        _check_finite(v, "JOINT_COMMAND floats")
        return _build(JointCommand, v[:3], v[3:])
    if msg_type == MsgType.JOINT_STATE:
        v = _fixed(payload, _S_STATE, "JOINT_STATE")
        _check_finite(v[:6], "JOINT_STATE floats")
        return _build(JointState, v[:3], v[3:6], v[6])
    if msg_type == MsgType.TENSION_READING:
        v = _fixed(payload, _S_TENSION, "TENSION_READING")
        _check_finite(v[:1], "TENSION_READING tension_n")
        return _build(TensionReading, v[0], v[1])
    if msg_type == MsgType.OBJECT_POSE:
        v = _fixed(payload, _S_POSE, "OBJECT_POSE")
        _check_finite(v[:6] + v[7:], "OBJECT_POSE floats")
        if v[6] not in (0, 1):
            raise ProtocolError("bad_value", f"OBJECT_POSE valid byte must be 0 or 1, got {v[6]}")
        return _build(ObjectPose, v[:3], v[3:6], bool(v[6]), v[7:])
    if msg_type == MsgType.OBSTACLE_LIST:
        if len(payload) < _OBST_COUNT.size:
            raise ProtocolError("bad_payload_length", f"OBSTACLE_LIST payload needs a 2-byte count, got "
                                                      f"{len(payload)} bytes")
        (count,) = _OBST_COUNT.unpack_from(payload, 0)
        expected = _OBST_COUNT.size + count * OBSTACLE_RECORD_SIZE
        if len(payload) != expected:
            raise ProtocolError("bad_payload_length", f"OBSTACLE_LIST with {count} records must be {expected} "
                                                      f"bytes, got {len(payload)}")
        if count > MAX_OBSTACLES:
            raise ProtocolError("bad_value", f"OBSTACLE_LIST count {count} exceeds {MAX_OBSTACLES}")
        records = []
        for i in range(count):
            v = _OBST_REC.unpack_from(payload, _OBST_COUNT.size + i * OBSTACLE_RECORD_SIZE)
            _check_finite(v[2:], f"OBSTACLE_LIST record {i} floats")
            records.append(_build(ObstacleRecord, v[0], v[1], v[2:5], v[5:8], v[8:11]))
        return ObstacleList(tuple(records))
    if msg_type == MsgType.HEARTBEAT:
        if payload:
            raise ProtocolError("bad_payload_length", f"HEARTBEAT payload must be empty, got {len(payload)} bytes")
        return Heartbeat()
    raise ProtocolError("unknown_type", f"message type {int(msg_type)}")


# ---------------------------------------------------------------------------------------------------
# frames
def check_key(key) -> bytes:
    """``key`` as bytes if it can be an HMAC key (bytes of at least :data:`MIN_KEY_BYTES`)."""
    if not isinstance(key, (bytes, bytearray)):
        raise ValueError(f"key: expected bytes, got {type(key).__name__}")
    if len(key) < MIN_KEY_BYTES:
        raise ValueError(f"key: must be at least {MIN_KEY_BYTES} bytes, got {len(key)}")
    return bytes(key)


def _tag(key: bytes, data: bytes) -> bytes:
    return hmac.new(key, data, hashlib.sha256).digest()


def encode_frame(message: Message, *, device_id: int, sequence: int, timestamp_ns: int,
                 key: Optional[bytes] = None) -> bytes:
    """Frame bytes: header, payload, CRC-32, and with ``key`` (≥ 16 bytes) the HMAC-SHA256 trailer.

    device_id u8, sequence u32, timestamp_ns u64; bad values raise ``ValueError`` naming the field.
    """
    msg_type = _TYPE_OF.get(type(message))
    if msg_type is None:
        raise ValueError(f"message: expected one of {', '.join(t.__name__ for t in _TYPE_OF)}, "
                         f"got {type(message).__name__}")
    dev = integer(device_id, "device_id", ge=0, le=0xFF)
    seq = integer(sequence, "sequence", ge=0, le=SEQUENCE_MODULUS - 1)
    ts = integer(timestamp_ns, "timestamp_ns", ge=0, le=_U64_MAX)
    payload = encode_payload(message)
    flags = FLAG_HMAC if key is not None else 0
    k = check_key(key) if key is not None else None
    size = HEADER_SIZE + len(payload) + CRC_SIZE + (HMAC_SIZE if k else 0)
    if len(payload) > _U16_MAX or size > MAX_FRAME_BYTES:
        raise ValueError(f"message: frame of {size} bytes exceeds {MAX_FRAME_BYTES}")
    body = _HEADER.pack(MAGIC, VERSION, int(msg_type), dev, flags, seq, ts, len(payload)) + payload
    out = body + _CRC.pack(zlib.crc32(body))
    if k is not None:
        out += _tag(k, body)
    return out


@dataclass(frozen=True)
class Header:
    """The fixed header of a frame (see the layout table)."""

    msg_type: MsgType
    device_id: int
    flags: int
    sequence: int
    timestamp_ns: int
    payload_length: int


def _as_bytes(data) -> bytes:
    if isinstance(data, memoryview):
        return data.tobytes()
    if isinstance(data, bytearray):
        return bytes(data)
    if not isinstance(data, bytes):
        raise ProtocolError("not_bytes", f"expected bytes, got {type(data).__name__}")
    return data


def _header(data: bytes) -> Header:
    if len(data) < HEADER_SIZE + CRC_SIZE:
        raise ProtocolError("truncated", f"{len(data)} bytes, a frame has at least {HEADER_SIZE + CRC_SIZE}")
    magic, version, mtype, dev, flags, seq, ts, plen = _HEADER.unpack_from(data, 0)
    if magic != MAGIC:
        raise ProtocolError("bad_magic", f"expected {MAGIC!r}, got {magic!r}")
    if version != VERSION:
        raise ProtocolError("unknown_version", f"version {version}, this codec speaks {VERSION}")
    if mtype not in MsgType._value2member_map_:
        raise ProtocolError("unknown_type", f"message type {mtype}")
    if flags & ~_KNOWN_FLAGS:
        raise ProtocolError("bad_flags", f"reserved flag bits set in {flags:#04x}")
    return Header(MsgType(mtype), dev, flags, seq, ts, plen)


def peek_header(data) -> Header:
    """The header of a frame, for routing, WITHOUT checking its length, CRC or HMAC (use
    :func:`decode_frame` before trusting anything). Raises :class:`ProtocolError` (reasons up to
    ``bad_flags``)."""
    return _header(_as_bytes(data))


def decode_frame(data, key: Optional[bytes] = None) -> Frame:
    """Decode and check one frame; raises :class:`ProtocolError` (never another exception) for bad bytes.

    With ``key`` the frame must carry a valid HMAC trailer; without, a tagged frame is rejected.
    """
    if key is not None:
        key = check_key(key)  # a bad key is the caller's error (ValueError), not the frame's
    data = _as_bytes(data)
    hdr = _header(data)
    flags, plen = hdr.flags, hdr.payload_length
    tagged = bool(flags & FLAG_HMAC)
    expected = HEADER_SIZE + plen + CRC_SIZE + (HMAC_SIZE if tagged else 0)
    if len(data) != expected:
        raise ProtocolError("length_mismatch", f"header says payload {plen} bytes{' + HMAC' if tagged else ''}"
                                               f" = {expected}-byte frame, got {len(data)} bytes")
    end = HEADER_SIZE + plen
    body = data[:end]
    (crc,) = _CRC.unpack_from(data, end)
    actual = zlib.crc32(body)
    if crc != actual:
        raise ProtocolError("checksum_mismatch", f"CRC-32 {crc:#010x} in frame, computed {actual:#010x}")
    if tagged and key is None:
        raise ProtocolError("unexpected_hmac", "frame carries an HMAC tag but no key was given to verify it")
    if key is not None:
        if not tagged:
            raise ProtocolError("missing_hmac", "a key is configured and the frame carries no HMAC tag")
        tag = data[end + CRC_SIZE:]
        if not hmac.compare_digest(tag, _tag(key, body)):
            raise ProtocolError("bad_hmac", "HMAC-SHA256 tag does not verify")
    message = decode_payload(hdr.msg_type, data[HEADER_SIZE:end])
    return Frame(msg_type=hdr.msg_type, device_id=hdr.device_id, sequence=hdr.sequence,
                 timestamp_ns=hdr.timestamp_ns, message=message,
                 authenticated=key is not None, flags=flags)


# ---------------------------------------------------------------------------------------------------
# sequence numbers
SEQUENCE_REASONS = ("replay", "out_of_order", "stale", "too_many_senders")


class SequenceTracker:
    """Accept frames whose sequence number is newer than all earlier accepted ones, per sender.

    Comparison uses serial-number arithmetic modulo 2^32 (RFC 1982): ``s`` is newer than the highest
    accepted ``h`` when 0 < (s − h) mod 2^32 < 2^31. Older numbers are rejected and classified:

    * ``replay``       — equal to a number already accepted (the last ``window`` numbers are remembered);
    * ``out_of_order`` — older than the newest but within ``window`` and never accepted (a late frame);
    * ``stale``        — ``window`` or more behind the newest (cannot be told from a replay: rejected).

    A sender is any hashable (usually the device id); at most ``max_senders`` are tracked, frames of
    further senders are rejected (``too_many_senders``), so memory stays bounded. A device that restarts
    its counter is locked out until :meth:`reset` is called for it (e.g. by the driver on reconnect).
    """

    def __init__(self, window: int = 64, max_senders: int = 256):
        self._window = integer(window, "window", ge=1, le=1 << 16)
        self._max_senders = integer(max_senders, "max_senders", ge=1, le=1 << 20)
        self._state: Dict[Hashable, Tuple[int, int]] = {}  # sender -> (highest, bitmask of accepted)
        self._rejections: Dict[str, int] = {r: 0 for r in SEQUENCE_REASONS}
        self._accepted = 0

    @property
    def window(self) -> int:
        return self._window

    @property
    def accepted(self) -> int:
        """Number of accepted sequence numbers."""
        return self._accepted

    @property
    def rejections(self) -> Dict[str, int]:
        """Rejection counts by reason (a copy)."""
        return dict(self._rejections)

    @property
    def rejected(self) -> int:
        return sum(self._rejections.values())

    def highest(self, sender: Hashable) -> Optional[int]:
        st = self._state.get(sender)
        return None if st is None else st[0]

    def check(self, sender: Hashable, sequence: int) -> Optional[str]:
        """The rejection reason for ``sequence`` from ``sender``, or None if it would be accepted
        (nothing is recorded)."""
        seq = integer(sequence, "sequence", ge=0, le=SEQUENCE_MODULUS - 1)
        st = self._state.get(sender)
        if st is None:
            return "too_many_senders" if len(self._state) >= self._max_senders else None
        highest, mask = st
        diff = (seq - highest) % SEQUENCE_MODULUS
        if 0 < diff < SEQUENCE_MODULUS // 2:
            return None
        behind = (highest - seq) % SEQUENCE_MODULUS
        if behind >= self._window:
            return "stale"
        return "replay" if (mask >> behind) & 1 else "out_of_order"

    def accept(self, sender: Hashable, sequence: int) -> bool:
        """Record and accept ``sequence`` if it is new, else count the rejection and return False."""
        reason = self.check(sender, sequence)
        if reason is not None:
            self._rejections[reason] += 1
            return False
        st = self._state.get(sender)
        if st is None:
            self._state[sender] = (int(sequence), 1)
        else:
            highest, mask = st
            diff = (int(sequence) - highest) % SEQUENCE_MODULUS
            mask = ((mask << diff) | 1) & ((1 << self._window) - 1) if diff < self._window else 1
            self._state[sender] = (int(sequence), mask)
        self._accepted += 1
        return True

    def accept_frame(self, frame: Frame, sender: Optional[Hashable] = None) -> bool:
        """:meth:`accept` for a decoded frame; the sender defaults to the frame's device id (one device
        numbers all its frames in one sequence)."""
        return self.accept(frame.device_id if sender is None else sender, frame.sequence)

    def reset(self, sender: Optional[Hashable] = None) -> None:
        """Forget one sender (or all): its next frame is accepted whatever its number."""
        if sender is None:
            self._state.clear()
        else:
            self._state.pop(sender, None)
