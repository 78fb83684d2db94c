"""Wire codec: round trips, precise errors, HMAC, fuzzing (only ProtocolError), sequence tracking."""
import math
import struct
import zlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mcss_core.geometry import Cuboid, Cylinder, Sphere
from mcss_drivers import protocol as p

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))

# ---------------------------------------------------------------------------------------------------
# strategies
f64 = st.floats(allow_nan=False, allow_infinity=False)
vec3 = st.tuples(f64, f64, f64)
nonneg = st.floats(min_value=0.0, allow_nan=False, allow_infinity=False)
pos32 = st.floats(min_value=0.0, exclude_min=True, width=32, allow_nan=False, allow_infinity=False)


@st.composite
def obstacle_records(draw):
    code = draw(st.sampled_from(list(p.ShapeCode)))
    used = {p.ShapeCode.SPHERE: 1, p.ShapeCode.CYLINDER: 2, p.ShapeCode.CUBOID: 3}[code]
    dims = tuple(draw(pos32) if i < used else 0.0 for i in range(3))
    return p.ObstacleRecord(draw(st.integers(0, 0xFFFF)), code, dims, draw(vec3), draw(vec3))


unit_quaternions = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(
    lambda q: sum(v * v for v in q) > 1e-3).map(lambda q: tuple(v / math.sqrt(sum(w * w for w in q)) for v in q))

messages = st.one_of(
    st.builds(p.JointCommand, vec3, st.tuples(nonneg, nonneg, nonneg)),
    st.builds(p.JointState, vec3, vec3, st.integers(0, 7)),
    st.builds(p.TensionReading, f64, st.integers(0, 7)),
    st.builds(p.ObjectPose, vec3, vec3, st.booleans(), unit_quaternions),
    st.builds(p.ObstacleList, st.lists(obstacle_records(), max_size=6).map(tuple)),
    st.just(p.Heartbeat()),
)
headers = st.fixed_dictionaries({"device_id": st.integers(0, 255), "sequence": st.integers(0, 2 ** 32 - 1),
                                 "timestamp_ns": st.integers(0, 2 ** 64 - 1)})


def raw_frame(msg_type, payload, *, device_id=0, sequence=0, timestamp_ns=0, flags=0, version=1, magic=b"MCSS",
              length=None, key=None):
    """A frame built by hand (valid CRC) so that every decoder branch can be reached."""
    body = struct.pack("<4sBBBBIQH", magic, version, int(msg_type), device_id, flags, sequence, timestamp_ns,
                       len(payload) if length is None else length) + payload
    out = body + struct.pack("<I", zlib.crc32(body))
    if key is not None:
        import hashlib
        import hmac
        out += hmac.new(key, body, hashlib.sha256).digest()
    return out


def fix_crc(frame: bytes) -> bytes:
    """Recompute the CRC of a (mutated) untagged frame after its header's payload length."""
    if len(frame) < p.HEADER_SIZE:
        return frame
    plen = struct.unpack_from("<H", frame, 20)[0]
    end = p.HEADER_SIZE + plen
    if len(frame) < end + 4:
        return frame
    return frame[:end] + struct.pack("<I", zlib.crc32(frame[:end])) + frame[end + 4:]


def decode_or_error(data, key=None):
    """Decode; the only acceptable failure is ProtocolError with a known reason."""
    try:
        return p.decode_frame(data, key=key)
    except p.ProtocolError as exc:
        assert exc.reason in p.REASONS
        assert isinstance(exc, ValueError)
        return exc


# ---------------------------------------------------------------------------------------------------
# round trips
@settings(max_examples=300, deadline=None)
@given(messages, headers)
def test_every_message_round_trips_exactly(message, hdr):
    data = p.encode_frame(message, **hdr)
    frame = p.decode_frame(data)
    assert frame.message == message
    assert type(frame.message) is type(message)
    assert (frame.device_id, frame.sequence, frame.timestamp_ns) == (hdr["device_id"], hdr["sequence"],
                                                                     hdr["timestamp_ns"])
    assert frame.msg_type == p._TYPE_OF[type(message)]
    assert not frame.authenticated
    assert len(data) == p.HEADER_SIZE + len(p.encode_payload(message)) + p.CRC_SIZE
    # the header says what it is
    assert p.peek_header(data).payload_length == len(p.encode_payload(message))


@settings(max_examples=100, deadline=None)
@given(messages, headers)
def test_authenticated_round_trip(message, hdr):
    data = p.encode_frame(message, key=KEY, **hdr)
    assert data[7] & p.FLAG_HMAC
    assert len(data) == p.HEADER_SIZE + len(p.encode_payload(message)) + p.CRC_SIZE + p.HMAC_SIZE
    frame = p.decode_frame(data, key=KEY)
    assert frame.message == message and frame.authenticated


def test_payload_sizes_match_the_documented_table():
    v = (0.0, 0.0, 0.0)
    assert len(p.encode_payload(p.JointCommand(v, v))) == 48
    assert len(p.encode_payload(p.JointState(v, v))) == 49
    assert len(p.encode_payload(p.TensionReading(1.0))) == 9
    assert len(p.encode_payload(p.ObjectPose(v, v))) == 81
    rec = p.ObstacleRecord(1, p.ShapeCode.SPHERE, (0.5, 0, 0), v, v)
    assert len(p.encode_payload(p.ObstacleList((rec, rec)))) == 2 + 2 * 63 == 2 + 2 * p.OBSTACLE_RECORD_SIZE
    assert p.encode_payload(p.Heartbeat()) == b""
    assert p.HEADER_SIZE == 22 and p.CRC_SIZE == 4 and p.HMAC_SIZE == 32
    # a full obstacle list still fits one datagram with the HMAC trailer
    full = p.ObstacleList((rec,) * p.MAX_OBSTACLES)
    assert len(p.encode_frame(full, device_id=0, sequence=0, timestamp_ns=0, key=KEY)) <= p.MAX_FRAME_BYTES


def test_field_order_on_the_wire():
    data = p.encode_frame(p.TensionReading(37.5, p.TensionStatus.OK), device_id=2, sequence=0x01020304,
                          timestamp_ns=0x1122334455667788)
    assert data[:4] == b"MCSS" and data[4] == 1 and data[5] == int(p.MsgType.TENSION_READING) and data[6] == 2
    assert data[7] == 0
    assert struct.unpack_from("<I", data, 8)[0] == 0x01020304
    assert struct.unpack_from("<Q", data, 12)[0] == 0x1122334455667788
    assert struct.unpack_from("<H", data, 20)[0] == 9
    assert struct.unpack_from("<dB", data, 22) == (37.5, 1)
    assert struct.unpack_from("<I", data, 31)[0] == zlib.crc32(data[:31])


def test_obstacle_record_from_and_to_shape():
    for shape in (Sphere((1.0, 2.0, 3.0), 0.25), Cylinder((0.0, -1.0, 0.5), 0.2, 0.6),
                  Cuboid((1.5, 0.0, 2.0), (0.4, 0.5, 0.6))):
        rec = p.ObstacleRecord.from_shape(7, shape, (0.1, 0.0, -0.1))
        back = p.decode_frame(p.encode_frame(p.ObstacleList((rec,)), device_id=1, sequence=0,
                                             timestamp_ns=0)).message.obstacles[0]
        out = back.to_shape()
        assert type(out) is type(shape)
        assert tuple(out.reference_point_m) == tuple(shape.reference_point_m)
        dims = {Sphere: lambda s: (s.radius_m,), Cylinder: lambda s: (s.radius_m, s.height_m),
                Cuboid: lambda s: tuple(s.size_m)}[type(shape)]
        assert dims(out) == pytest.approx(dims(shape), rel=1e-7)  # float32 on the wire
    with pytest.raises(ValueError, match="shape"):
        p.ObstacleRecord.from_shape(1, "not a shape")


# ---------------------------------------------------------------------------------------------------
# precise errors
def _reason(data, key=None):
    with pytest.raises(p.ProtocolError) as info:
        p.decode_frame(data, key=key)
    return info.value.reason


GOOD = p.encode_frame(p.JointState((0.1, 0.2, -0.3), (0.0, 0.0, 0.0)), device_id=1, sequence=5, timestamp_ns=99)


def test_header_errors_are_precise():
    assert _reason(b"") == "truncated"
    assert _reason(GOOD[:20]) == "truncated"
    assert _reason(b"XCSS" + GOOD[4:]) == "bad_magic"
    assert _reason(GOOD[:4] + bytes([2]) + GOOD[5:]) == "unknown_version"
    assert _reason(GOOD[:5] + bytes([0]) + GOOD[6:]) == "unknown_type"
    assert _reason(GOOD[:5] + bytes([99]) + GOOD[6:]) == "unknown_type"
    assert _reason(GOOD[:7] + bytes([0x02]) + GOOD[8:]) == "bad_flags"
    assert _reason(GOOD + b"\x00") == "length_mismatch"
    assert _reason(GOOD[:-1]) == "length_mismatch"
    flipped = bytearray(GOOD)
    flipped[30] ^= 0x10
    assert _reason(bytes(flipped)) == "checksum_mismatch"
    bad_crc = GOOD[:-4] + struct.pack("<I", (zlib.crc32(GOOD[:-4]) + 1) & 0xFFFFFFFF)
    assert _reason(bad_crc) == "checksum_mismatch"
    assert _reason("MCSS") == "not_bytes"
    assert _reason(None) == "not_bytes"
    # error messages say what is wrong
    with pytest.raises(p.ProtocolError, match="bad_magic: expected b'MCSS'"):
        p.decode_frame(b"XCSS" + GOOD[4:])


def test_payload_errors_are_precise():
    v = struct.pack("<3d", 0.0, 0.0, 0.0)
    assert _reason(raw_frame(p.MsgType.JOINT_STATE, v + v)) == "bad_payload_length"
    assert _reason(raw_frame(p.MsgType.HEARTBEAT, b"\x00")) == "bad_payload_length"
    assert _reason(raw_frame(p.MsgType.OBSTACLE_LIST, b"\x01")) == "bad_payload_length"
    assert _reason(raw_frame(p.MsgType.OBSTACLE_LIST, struct.pack("<H", 2) + b"\x00" * 63)) == "bad_payload_length"
    # reserved status bits, booleans, enum codes, negative speeds, shape dims
    assert _reason(raw_frame(p.MsgType.JOINT_STATE, v + v + bytes([8]))) == "bad_value"
    assert _reason(raw_frame(p.MsgType.TENSION_READING, struct.pack("<dB", 1.0, 0x80))) == "bad_value"
    q = struct.pack("<4d", 1.0, 0.0, 0.0, 0.0)
    assert _reason(raw_frame(p.MsgType.OBJECT_POSE, v + v + bytes([2]) + q)) == "bad_value"
    assert _reason(raw_frame(p.MsgType.OBJECT_POSE, v + v + bytes([1]) + struct.pack("<4d", 2, 0, 0, 0))) == "bad_value"
    assert _reason(raw_frame(p.MsgType.OBJECT_POSE, v + v + bytes([1]))) == "bad_payload_length"  # no orientation
    assert _reason(raw_frame(p.MsgType.JOINT_COMMAND, v + struct.pack("<3d", 1.0, -1.0, 1.0))) == "bad_value"
    rec = struct.pack("<HB3f3d3d", 1, 9, 0.5, 0, 0, 0, 0, 0, 0, 0, 0)
    assert _reason(raw_frame(p.MsgType.OBSTACLE_LIST, struct.pack("<H", 1) + rec)) == "bad_value"
    rec = struct.pack("<HB3f3d3d", 1, 1, -0.5, 0, 0, 0, 0, 0, 0, 0, 0)
    assert _reason(raw_frame(p.MsgType.OBSTACLE_LIST, struct.pack("<H", 1) + rec)) == "bad_value"
    rec = struct.pack("<HB3f3d3d", 1, 1, 0.5, 0.1, 0, 0, 0, 0, 0, 0, 0)  # unused sphere dim not zero
    assert _reason(raw_frame(p.MsgType.OBSTACLE_LIST, struct.pack("<H", 1) + rec)) == "bad_value"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_floats_are_rejected_in_every_float_field(bad):
    z = 0.0
    cases = [
        (p.MsgType.JOINT_COMMAND, struct.pack("<6d", z, bad, z, 1, 1, 1)),
        (p.MsgType.JOINT_COMMAND, struct.pack("<6d", z, z, z, 1, 1, bad)),
        (p.MsgType.JOINT_STATE, struct.pack("<6dB", bad, z, z, z, z, z, 1)),
        (p.MsgType.JOINT_STATE, struct.pack("<6dB", z, z, z, z, bad, z, 1)),
        (p.MsgType.TENSION_READING, struct.pack("<dB", bad, 1)),
        (p.MsgType.OBJECT_POSE, struct.pack("<6dB4d", z, z, bad, z, z, z, 1, 1, z, z, z)),
        (p.MsgType.OBJECT_POSE, struct.pack("<6dB4d", z, z, z, bad, z, z, 1, 1, z, z, z)),
        (p.MsgType.OBJECT_POSE, struct.pack("<6dB4d", z, z, z, z, z, z, 1, 1, z, bad, z)),
        (p.MsgType.OBSTACLE_LIST, struct.pack("<H", 1) + struct.pack("<HB3f3d3d", 1, 1, bad, 0, 0, z, z, z, z, z, z)),
        (p.MsgType.OBSTACLE_LIST, struct.pack("<H", 1) + struct.pack("<HB3f3d3d", 1, 1, 0.5, 0, 0, z, bad, z, z, z, z)),
        (p.MsgType.OBSTACLE_LIST, struct.pack("<H", 1) + struct.pack("<HB3f3d3d", 1, 1, 0.5, 0, 0, z, z, z, z, z, bad)),
    ]
    for mtype, payload in cases:
        assert _reason(raw_frame(mtype, payload)) == "non_finite", (mtype, payload)


def test_constructors_and_encoder_validate_with_field_names():
    with pytest.raises(ValueError, match=r"JointCommand.angles_rad\[1\]: must be finite"):
        p.JointCommand((0.0, math.nan, 0.0), (1, 1, 1))
    with pytest.raises(ValueError, match=r"JointCommand.max_speeds_radps\[2\]: must be >= 0"):
        p.JointCommand((0, 0, 0), (1, 1, -1))
    with pytest.raises(ValueError, match="JointState.angles_rad: expected 3 numbers"):
        p.JointState((0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="JointState.status: reserved bits"):
        p.JointState((0, 0, 0), (0, 0, 0), 16)
    with pytest.raises(ValueError, match="ObjectPose.valid"):
        p.ObjectPose((0, 0, 0), (0, 0, 0), 1)
    with pytest.raises(ValueError, match="ObjectPose.orientation_wxyz: must be a unit quaternion"):
        p.ObjectPose((0, 0, 0), (0, 0, 0), True, (0.5, 0, 0, 0))
    with pytest.raises(ValueError, match="does not fit a float32"):
        p.ObstacleRecord(1, p.ShapeCode.SPHERE, (1e300, 0, 0), (0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="obstacle_id"):
        p.ObstacleRecord(70000, p.ShapeCode.SPHERE, (1, 0, 0), (0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="at most"):
        rec = p.ObstacleRecord(1, p.ShapeCode.SPHERE, (1, 0, 0), (0, 0, 0), (0, 0, 0))
        p.ObstacleList((rec,) * (p.MAX_OBSTACLES + 1))
    hb = p.Heartbeat()
    with pytest.raises(ValueError, match="device_id"):
        p.encode_frame(hb, device_id=256, sequence=0, timestamp_ns=0)
    with pytest.raises(ValueError, match="sequence"):
        p.encode_frame(hb, device_id=0, sequence=2 ** 32, timestamp_ns=0)
    with pytest.raises(ValueError, match="timestamp_ns"):
        p.encode_frame(hb, device_id=0, sequence=0, timestamp_ns=-1)
    with pytest.raises(ValueError, match="key: must be at least 16 bytes"):
        p.encode_frame(hb, device_id=0, sequence=0, timestamp_ns=0, key=b"short")
    with pytest.raises(ValueError, match="message"):
        p.encode_frame("hello", device_id=0, sequence=0, timestamp_ns=0)
    # a bad *key* at decode time is the caller's error, not the frame's
    with pytest.raises(ValueError, match="key"):
        p.decode_frame(GOOD, key="text")


# ---------------------------------------------------------------------------------------------------
# HMAC
CMD = p.JointCommand((0.5, -0.2, -1.0), (0.3, 0.3, 0.3))


def test_hmac_required_verified_and_rejected():
    tagged = p.encode_frame(CMD, device_id=0, sequence=1, timestamp_ns=10, key=KEY)
    untagged = p.encode_frame(CMD, device_id=0, sequence=1, timestamp_ns=10)
    assert p.decode_frame(tagged, key=KEY).message == CMD
    # key configured: an untagged frame is not accepted
    assert _reason(untagged, key=KEY) == "missing_hmac"
    # no key: a tagged frame cannot be verified
    assert _reason(tagged) == "unexpected_hmac"
    # wrong key
    assert _reason(tagged, key=OTHER_KEY) == "bad_hmac"
    # forged tag (one bit) and a zero tag
    forged = bytearray(tagged)
    forged[-1] ^= 0x01
    assert _reason(bytes(forged), key=KEY) == "bad_hmac"
    assert _reason(tagged[:-32] + bytes(32), key=KEY) == "bad_hmac"
    # forged payload with a correct CRC: the CRC passes, the HMAC does not
    body = bytearray(tagged[:-36])
    body[22] ^= 0x40
    forged_payload = bytes(body) + struct.pack("<I", zlib.crc32(bytes(body))) + tagged[-32:]
    assert _reason(forged_payload, key=KEY) == "bad_hmac"
    # stripped tag: just cut off -> the header's flag says a tag is due
    assert _reason(tagged[:-32], key=KEY) == "length_mismatch"
    # stripped tag and cleared flag with a recomputed CRC (what an attacker can do): still refused
    stripped = bytearray(tagged[:-36])
    stripped[7] = 0
    stripped = bytes(stripped) + struct.pack("<I", zlib.crc32(bytes(stripped)))
    assert p.decode_frame(stripped).message == CMD  # a valid unauthenticated frame ...
    assert _reason(stripped, key=KEY) == "missing_hmac"  # ... which an authenticating receiver refuses
    # a tag made with the right key over other header fields (replayed to another device) fails
    other_dev = bytearray(tagged)
    other_dev[6] = 1
    other_dev = fix_crc(bytes(other_dev))
    assert _reason(other_dev, key=KEY) == "bad_hmac"


def test_hmac_uses_compare_digest(monkeypatch):
    calls = []
    real = p.hmac.compare_digest

    def spy(a, b):
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(p.hmac, "compare_digest", spy)
    p.decode_frame(p.encode_frame(CMD, device_id=0, sequence=1, timestamp_ns=0, key=KEY), key=KEY)
    assert len(calls) == 1


# ---------------------------------------------------------------------------------------------------
# fuzzing: any bytes give a Frame or a ProtocolError, nothing else
@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=400), st.booleans())
def test_random_bytes_only_raise_protocol_error(data, with_key):
    decode_or_error(data, KEY if with_key else None)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_behind_a_valid_header_only_raise_protocol_error(payload):
    for mtype in p.MsgType:
        out = decode_or_error(raw_frame(mtype, payload))
        if isinstance(out, p.Frame):  # a valid payload decodes to the right type and re-encodes the same
            assert p.encode_payload(out.message) == payload


mutations = st.lists(
    st.one_of(
        st.tuples(st.just("flip"), st.integers(0, 10_000), st.integers(1, 255)),
        st.tuples(st.just("set"), st.integers(0, 10_000), st.integers(0, 255)),
        st.tuples(st.just("cut"), st.integers(0, 10_000), st.just(0)),
        st.tuples(st.just("insert"), st.integers(0, 10_000), st.integers(0, 255)),
        st.tuples(st.just("delete"), st.integers(0, 10_000), st.just(0)),
    ), min_size=1, max_size=6)


def mutate(data: bytes, ops) -> bytes:
    b = bytearray(data)
    for op, pos, val in ops:
        i = pos % (len(b) + 1)
        if op == "flip" and i < len(b):
            b[i] ^= val
        elif op == "set" and i < len(b):
            b[i] = val
        elif op == "cut":
            del b[i:]
        elif op == "insert":
            b.insert(i, val)
        elif op == "delete" and i < len(b):
            del b[i]
    return bytes(b)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(messages, headers, mutations, st.booleans(), st.booleans())
def test_mutated_frames_only_raise_protocol_error(message, hdr, ops, recompute_crc, keyed):
    key = KEY if keyed else None
    data = p.encode_frame(message, key=key, **hdr)
    bad = mutate(data, ops)
    if recompute_crc:  # reach the payload decoder past the checksum
        bad = fix_crc(bad)
    out = decode_or_error(bad, key)
    if isinstance(out, p.Frame) and keyed:
        assert bad[:len(bad) - 36] == data[:len(data) - 36]  # an accepted keyed frame was not forged


payload_edits = st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from([0x00, 0x7F, 0x80, 0xF0, 0xFF]),
                                   st.booleans()), min_size=1, max_size=8)


@settings(max_examples=300, deadline=None)
@given(messages, headers, payload_edits)
def test_payload_mutations_behind_a_valid_crc_only_raise_protocol_error(message, hdr, edits):
    """Bytes set inside the payload (exponent bytes 0x7F/0xFF make NaN/inf, others bad codes), CRC fixed."""
    data = bytearray(p.encode_frame(message, **hdr))
    plen = len(data) - p.HEADER_SIZE - p.CRC_SIZE
    if plen == 0:
        return
    for pos, val, xor in edits:
        i = p.HEADER_SIZE + pos % plen
        data[i] = data[i] ^ val if xor else val
    out = decode_or_error(fix_crc(bytes(data)))
    if isinstance(out, p.Frame):
        assert p.encode_payload(out.message) == bytes(data[p.HEADER_SIZE:p.HEADER_SIZE + plen])


@settings(max_examples=200, deadline=None)
@given(messages, headers, st.integers(0, 10_000), st.integers(1, 255))
def test_single_byte_corruption_is_always_detected(message, hdr, pos, xor):
    data = p.encode_frame(message, **hdr)
    b = bytearray(data)
    b[pos % len(b)] ^= xor
    out = decode_or_error(bytes(b))
    assert isinstance(out, p.ProtocolError)  # CRC-32 detects every single-byte error


# ---------------------------------------------------------------------------------------------------
# sequence numbers
def test_sequence_tracker_rejects_replays_stale_and_out_of_order():
    t = p.SequenceTracker(window=8)
    assert t.accept(1, 10)
    assert not t.accept(1, 10)  # replay of the newest
    assert t.accept(1, 11) and t.accept(1, 14)
    assert not t.accept(1, 11)  # replay of an older accepted number
    assert not t.accept(1, 12)  # never seen, older than the newest: late / out of order
    assert not t.accept(1, 3)  # far behind the window
    assert t.accept(1, 15)
    assert t.rejections == {"replay": 2, "out_of_order": 1, "stale": 1, "too_many_senders": 0}
    assert t.accepted == 4 and t.rejected == 4 and t.highest(1) == 15
    # senders are independent
    assert t.accept(2, 0) and t.accept(2, 1)
    assert t.check(2, 1) == "replay" and t.check(1, 16) is None
    # check() records nothing
    assert t.accepted == 6
    # reset lets a restarted sender in again
    assert not t.accept(1, 0)
    t.reset(1)
    assert t.accept(1, 0)


def test_sequence_tracker_handles_wraparound_and_window_edges():
    t = p.SequenceTracker(window=4)
    top = 2 ** 32 - 1
    assert t.accept("card", top - 1) and t.accept("card", top)
    assert t.accept("card", 0)  # wrapped: newer
    assert t.check("card", top) == "replay"
    assert t.check("card", top - 1) == "replay"
    assert t.check("card", top - 2) == "out_of_order"
    assert t.check("card", top - 3) == "stale"
    # a jump of more than half the number space counts as old
    assert t.check("card", 2 ** 31 + 1) == "stale"
    # a big forward jump (within half the space) is accepted; the memory of old numbers then ends
    assert t.accept("card", 1000)
    assert t.check("card", 0) == "stale"
    assert t.accept_frame(p.Frame(p.MsgType.HEARTBEAT, 3, 7, 0, p.Heartbeat()))
    assert t.highest(3) == 7


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(0, 300), max_size=80), st.integers(1, 64))
def test_sequence_tracker_accepts_exactly_the_strictly_increasing_numbers(seqs, window):
    t = p.SequenceTracker(window=window)
    best = None
    for s in seqs:
        expect = best is None or s > best
        assert t.accept(0, s) == expect
        if expect:
            best = s
    assert t.accepted + t.rejected == len(seqs)


def test_sequence_tracker_is_bounded():
    t = p.SequenceTracker(window=4, max_senders=3)
    for s in range(3):
        assert t.accept(s, 0)
    assert not t.accept(99, 0)
    assert t.rejections["too_many_senders"] == 1
    with pytest.raises(ValueError, match="window"):
        p.SequenceTracker(window=0)
    with pytest.raises(ValueError, match="sequence"):
        t.accept(0, -1)
