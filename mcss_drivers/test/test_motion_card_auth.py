"""Authenticated motion-card link: where the key comes from (never a default), and what the emulated
card and the driver core do with forged, replayed, stale and untagged frames (rejected, counted, the
arm's target unchanged). In process, real loopback sockets; the node's refusal to start without a key
runs the executable."""
import os
import struct
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

from mcss_drivers import driver_core as dc
from mcss_drivers.fake import process as frp
from mcss_drivers import protocol as p
from mcss_drivers.fake import initial_joints_for
from mcss_drivers.transport import UdpEndpoint

KEY = bytes(range(32))
CRC = struct.Struct("<I")  # the frame CRC-32 field (protocol table)
OTHER = bytes(range(1, 33))


def test_the_key_comes_from_one_source_and_never_from_a_default(tmp_path):
    env = {dc.MOTION_CARD_KEY_ENV: KEY.hex()}
    assert dc.motion_card_key("", env) == KEY
    f = tmp_path / "card.key"
    f.write_text(KEY.hex() + "\n")
    assert dc.motion_card_key(str(f), {}) == KEY
    with pytest.raises(dc.DriverConfigError, match="none given; set MCSS_MOTION_CARD_KEY.*no default key"):
        dc.motion_card_key("", {})
    with pytest.raises(dc.DriverConfigError, match="motion_card_key_file: given while MCSS_MOTION_CARD_KEY"):
        dc.motion_card_key(str(f), env)
    with pytest.raises(dc.DriverConfigError, match="MCSS_MOTION_CARD_KEY: the key has 8 bytes, at least 16"):
        dc.motion_card_key("", {dc.MOTION_CARD_KEY_ENV: "00" * 8})
    with pytest.raises(dc.DriverConfigError, match="MCSS_MOTION_CARD_KEY: the key is not hex"):
        dc.motion_card_key("", {dc.MOTION_CARD_KEY_ENV: "not a key at all, not hex"})
    with pytest.raises(dc.DriverConfigError, match=r"motion_card_key_file \(.*missing.key\): cannot read"):
        dc.motion_card_key(str(tmp_path / "missing.key"), {})
    with pytest.raises(dc.DriverConfigError, match="motion card key: none given"):
        frp.FakeRigProcess(frp.FakeRigSettings(), environ={})  # the emulator needs it too


def _pump_until(proc, cond, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        proc.pump()


def test_the_card_rejects_and_counts_forged_replayed_stale_and_untagged_commands(udp_base):
    proc = frp.FakeRigProcess(frp.FakeRigSettings(udp_base_port=udp_base), environ={dc.MOTION_CARD_KEY_ENV: KEY.hex()})
    sc = proc.scenario
    q0 = initial_joints_for(sc.rig, sc.start_m)[0]
    sock = UdpEndpoint(("127.0.0.1", proc.ports.motion_card_driver(1)), ("127.0.0.1", proc.ports.motion_card(1)))
    card = proc.rig.motion_cards[0]
    try:
        good_target = tuple(q0 + np.array([0.01, 0.0, 0.0]))
        cmd = p.JointCommand(good_target, (0.2, 0.2, 0.2))
        seq = 10_000
        good = p.encode_frame(cmd, device_id=0, sequence=seq, timestamp_ns=time.time_ns(), key=KEY)
        assert sock.send(good)
        _pump_until(proc, lambda: card.commands_accepted == 1)
        assert card.commands_accepted == 1
        np.testing.assert_allclose(card.target_rad, good_target)
        evil = p.JointCommand(tuple(q0 + np.array([0.5, 0.0, 0.0])), (0.5, 0.5, 0.5))
        frames = {
            "replay": good,  # the very same bytes again
            "bad_hmac": p.encode_frame(evil, device_id=0, sequence=seq + 1, timestamp_ns=time.time_ns(), key=OTHER),
            "missing_hmac": p.encode_frame(evil, device_id=0, sequence=seq + 2, timestamp_ns=time.time_ns()),
            "stale": p.encode_frame(evil, device_id=0, sequence=seq - 5000, timestamp_ns=time.time_ns(), key=KEY),
        }
        # a signed frame changed in flight (target bit flipped, CRC recomputed as an attacker would)
        tampered = bytearray(p.encode_frame(cmd, device_id=0, sequence=seq + 3, timestamp_ns=0, key=KEY))
        n_body = len(tampered) - p.CRC_SIZE - p.HMAC_SIZE
        tampered[p.HEADER_SIZE] ^= 0x01
        tampered[n_body:n_body + p.CRC_SIZE] = CRC.pack(zlib.crc32(bytes(tampered[:n_body])))
        frames["tampered"] = bytes(tampered)
        for data in frames.values():
            assert sock.send(data)
        _pump_until(proc, lambda: sum(card.rejected.values()) >= len(frames))
        expected = {"replay": 1, "bad_hmac": 2, "missing_hmac": 1, "stale": 1}  # forged + tampered: bad_hmac
        assert dict(card.rejected) == expected
        assert card.commands_accepted == 1
        np.testing.assert_allclose(card.target_rad, good_target)  # the arm never got the forged target
        assert proc.stats()["cards"][0]["rejected"] == dict(card.rejected)
    finally:
        sock.close()
        proc.finish()


def test_the_driver_core_signs_its_commands_and_rejects_forged_card_frames():
    limits = ((-3.0, 3.0), (-3.0, 3.0), (-3.0, 3.0))
    drv = dc.MotionCardDriverCore(1, limits, 0.5, key=KEY)
    out = drv.command([0.1, 0.2, 0.3])
    f = p.decode_frame(out.frame, key=KEY)  # tagged with the key: verifies
    assert f.msg_type == p.MsgType.JOINT_COMMAND
    with pytest.raises(p.ProtocolError):
        p.decode_frame(out.frame, key=OTHER)
    state = p.JointState((0.1, 0.2, 0.3), (0.0, 0.0, 0.0), 0)
    forged = p.encode_frame(state, device_id=0, sequence=1, timestamp_ns=0, key=OTHER)
    untagged = p.encode_frame(state, device_id=0, sequence=2, timestamp_ns=0)
    genuine = p.encode_frame(state, device_id=0, sequence=3, timestamp_ns=0, key=KEY)
    assert drv.receive(forged, 0.0) is None and drv.receive(untagged, 0.0) is None
    assert drv.receive(genuine, 0.0) is not None
    assert drv.receive(genuine, 0.1) is None  # replayed
    assert drv.frames.rejected == {"bad_hmac": 1, "missing_hmac": 1, "replay": 1}


def test_the_driver_refuses_to_start_without_a_key():
    env = {k: v for k, v in os.environ.items() if k != dc.MOTION_CARD_KEY_ENV}
    r = subprocess.run([sys.executable, "-m", "mcss_drivers.nodes.motion_card_driver", "--ros-args",
                        "-r", "__ns:=/mcss/robot_1", "-p", "robot_index:=1"], env=env, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "motion card key: none given; set MCSS_MOTION_CARD_KEY" in lines[0], r.stderr
