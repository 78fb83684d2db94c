"""Transports: UDP on 127.0.0.1 only (a few datagrams, short timeouts) and the in-memory loopback pair."""
import threading
import time

import pytest

from mcss_drivers import protocol as p
from mcss_drivers import transport as tr

TIMEOUT_S = 2.0


def _frame(seq: int) -> bytes:
    return p.encode_frame(p.JointCommand((0.1 * seq, 0.0, -0.5), (0.5, 0.5, 0.5)), device_id=1, sequence=seq,
                          timestamp_ns=1000 * seq)


def test_udp_endpoints_exchange_frames_on_loopback():
    with tr.UdpEndpoint() as card:
        host, port = card.address
        assert host == "127.0.0.1" and port > 0
        with tr.UdpEndpoint(peer=card.address, recv_timeout_s=TIMEOUT_S) as driver:
            for seq in range(3):
                assert driver.send(_frame(seq))
            got = []
            while len(got) < 3:
                d = card.recv(timeout_s=TIMEOUT_S)
                assert d is not None, "datagram lost on loopback"
                got.append(d)
            frames = [p.decode_frame(d.data) for d in got]
            assert [f.sequence for f in frames] == [0, 1, 2]
            assert all(d.source == driver.address for d in got)
            # reply to the source address (what fake_rig does)
            reply = p.encode_frame(p.Heartbeat(), device_id=1, sequence=0, timestamp_ns=5)
            assert card.send(reply, got[0].source)
            back = driver.recv()
            assert back is not None and p.decode_frame(back.data).msg_type == p.MsgType.HEARTBEAT
            assert driver.stats["sent"] == 3 and driver.stats["received"] == 1 and card.stats["received"] == 3


def test_udp_receive_timeout_and_recv_many():
    with tr.UdpEndpoint(recv_timeout_s=0.05) as a, tr.UdpEndpoint(peer=a.address) as b:
        t0 = time.monotonic()
        assert a.recv() is None
        assert 0.04 <= time.monotonic() - t0 < TIMEOUT_S
        assert a.recv(timeout_s=0.0) is None
        assert a.recv_many(10, timeout_s=0.01) == []
        for seq in range(4):
            b.send(_frame(seq))
        deadline = time.monotonic() + TIMEOUT_S
        got = []
        while len(got) < 4 and time.monotonic() < deadline:
            batch = a.recv_many(3, timeout_s=0.2)
            assert len(batch) <= 3  # bounded by max_count
            got += batch
        assert len(got) == 4
        assert [p.decode_frame(d.data).sequence for d in got] == [0, 1, 2, 3]


def test_udp_peer_only_drops_foreign_datagrams():
    with tr.UdpEndpoint() as server, tr.UdpEndpoint() as stranger:
        with tr.UdpEndpoint(peer=server.address) as client:  # peer_only by default with a peer
            assert stranger.send(b"not from the peer", client.address)
            assert server.send(b"from the peer", client.address)
            d = client.recv(timeout_s=TIMEOUT_S)
            assert d is not None and d.data == b"from the peer"
            assert client.stats["foreign_dropped"] == 1
        with tr.UdpEndpoint(peer=server.address, peer_only=False) as open_client:
            assert stranger.send(b"anyone", open_client.address)
            d = open_client.recv(timeout_s=TIMEOUT_S)
            assert d is not None and d.source == stranger.address


def test_udp_refuses_non_loopback_addresses_before_opening_a_socket(monkeypatch):
    def no_socket(*a, **k):
        raise AssertionError("a socket was created for a refused address")

    monkeypatch.setattr(tr.socket, "socket", no_socket)
    for host in ("0.0.0.0", "192.168.1.10", "8.8.8.8", "10.0.0.1", "::", "example.com", ""):
        with pytest.raises(tr.TransportError):
            tr.UdpEndpoint(bind=(host, 0))
    with pytest.raises(tr.TransportError, match="not a loopback address"):
        tr.UdpEndpoint(bind=("0.0.0.0", 0))
    with pytest.raises(tr.TransportError, match="peer: '192.168.0.2' is not a loopback"):
        tr.UdpEndpoint(peer=("192.168.0.2", 9000))
    for bad in (("127.0.0.1", -1), ("127.0.0.1", 70000), ("127.0.0.1", "80"), "127.0.0.1:80", None):
        with pytest.raises(tr.TransportError):
            tr.UdpEndpoint(bind=bad)
    with pytest.raises(tr.TransportError, match="port"):
        tr.UdpEndpoint(peer=("127.0.0.1", 0))
    with pytest.raises(tr.TransportError, match="recv_timeout_s"):
        tr.UdpEndpoint(recv_timeout_s=-1)
    assert tr.is_loopback("127.0.0.1") and tr.is_loopback("127.8.9.10") and tr.is_loopback("::1")
    assert tr.is_loopback("localhost") and not tr.is_loopback("0.0.0.0") and not tr.is_loopback("myhost")


def test_udp_send_refusals_and_close():
    a = tr.UdpEndpoint()
    with pytest.raises(tr.TransportError, match="no peer"):
        a.send(b"x")
    with pytest.raises(tr.TransportError, match="not a loopback"):
        a.send(b"x", ("8.8.8.8", 53))
    with pytest.raises(tr.TransportError, match="exceed"):
        a.send(b"x" * (tr.MAX_DATAGRAM_BYTES + 1), a.address)
    with pytest.raises(tr.TransportError, match="bytes"):
        a.send("text", a.address)
    assert a.send(b"to myself", a.address)
    d = a.recv(timeout_s=TIMEOUT_S)
    assert d is not None and d.data == b"to myself"
    a.close()
    assert a.closed
    with pytest.raises(tr.TransportError, match="closed"):
        a.recv(timeout_s=0.0)
    a.close()  # idempotent


def test_udp_drops_oversize_datagrams_on_receive():
    with tr.UdpEndpoint(max_datagram_bytes=64) as small, tr.UdpEndpoint() as big:
        assert big.send(b"y" * 100, small.address)
        assert big.send(b"ok", small.address)
        d = small.recv(timeout_s=TIMEOUT_S)
        assert d is not None and d.data == b"ok"
        assert small.stats["oversize_dropped"] == 1


# ---------------------------------------------------------------------------------------------------
def test_loopback_pair_exchanges_in_order():
    pair = tr.LoopbackPair(capacity=8)
    for seq in range(3):
        assert pair.a.send(_frame(seq))
    assert pair.b.pending == 3
    got = pair.b.recv_many(10)
    assert [p.decode_frame(d.data).sequence for d in got] == [0, 1, 2]
    assert all(d.source == pair.a.address for d in got)
    assert pair.b.send(b"back") and pair.a.recv().data == b"back"
    assert pair.a.recv() is None and pair.a.recv(timeout_s=0.01) is None
    assert pair.a.peer == pair.b.address
    with pytest.raises(tr.TransportError, match="other end"):
        pair.a.send(b"x", ("127.0.0.1", 1))


def test_loopback_pair_is_bounded():
    pair = tr.LoopbackPair(capacity=4)
    sent = [pair.a.send(bytes([i])) for i in range(10)]
    assert sent == [True] * 4 + [False] * 6
    assert pair.b.pending == 4
    assert pair.a.stats["send_dropped"] == 6 and pair.b.stats["inbox_dropped"] == 6
    assert [d.data for d in pair.b.recv_many(100)] == [bytes([i]) for i in range(4)]  # oldest kept
    assert pair.a.send(b"again")


def test_loopback_recv_waits_for_a_sender_thread():
    pair = tr.LoopbackPair()
    t = threading.Timer(0.05, lambda: pair.a.send(b"late"))
    t.start()
    try:
        d = pair.b.recv(timeout_s=TIMEOUT_S)
    finally:
        t.join()
    assert d is not None and d.data == b"late"


def test_loopback_close():
    with tr.LoopbackPair() as pair:
        pair.b.close()
        assert not pair.a.send(b"x")  # the other end is gone: dropped
        with pytest.raises(tr.TransportError, match="closed"):
            pair.b.recv()
    with pytest.raises(tr.TransportError):
        tr.LoopbackPair(capacity=0)
