"""Datagram transports for the device drivers: they only move bytes (architecture §6, "transport apart
from protocol"); framing, checksums and authentication are :mod:`mcss_drivers.protocol`'s job.

* :class:`UdpEndpoint` — one non-blocking UDP socket with a receive timeout. It binds to 127.0.0.1 by
  default and refuses a non-loopback bind or peer address unless ``allow_non_loopback=True`` is passed
  explicitly (tests and the fake rig never leave loopback). With a peer set, datagrams from any other
  source are dropped and counted (``peer_only``).
* :class:`LoopbackPair` — two connected in-memory endpoints with the same interface, for unit tests;
  bounded inboxes that drop the newest datagram when full (as a full socket buffer does) and count it.

Both implement the :class:`Transport` interface: ``send(data, peer=None) -> bool`` (False = dropped,
never blocks), ``recv(timeout_s=None) -> Optional[Datagram]``, ``recv_many(max_count, timeout_s=0.0)``,
``close()``. Nothing here queues without bound. Pure: socket, select, threading and
mcss_core.validation; no ROS import.
"""
from __future__ import annotations

import ipaddress
import select
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable, Deque, Dict, List, Optional, Protocol, Tuple

from mcss_core import validation as val

__all__ = ["Address", "Datagram", "TransportError", "Transport", "UdpEndpoint", "LoopbackEndpoint",
           "LoopbackPair", "is_loopback", "MAX_DATAGRAM_BYTES", "DEFAULT_RECV_TIMEOUT_S"]

Address = Tuple[str, int]
MAX_DATAGRAM_BYTES = 65507  # largest IPv4 UDP payload
DEFAULT_RECV_TIMEOUT_S = 0.1
_MAX_TIMEOUT_S = 3600.0


class TransportError(ValueError):
    """Refused or invalid transport use (non-loopback address, bad argument, closed endpoint)."""


@dataclass(frozen=True)
class Datagram:
    """One received datagram and its source address."""

    data: bytes
    source: Address


class Transport(Protocol):
    """What a driver needs from a transport."""

    def send(self, data: bytes, peer: Optional[Address] = None) -> bool: ...

    def recv(self, timeout_s: Optional[float] = None) -> Optional[Datagram]: ...

    def recv_many(self, max_count: int, timeout_s: float = 0.0) -> List[Datagram]: ...

    def close(self) -> None: ...


def _checked(check, value, name: str, **bounds):
    """``check(value, name, **bounds)`` of :mod:`mcss_core.validation`, its ValueError as a TransportError."""
    try:
        return check(value, name, **bounds)
    except ValueError as exc:
        raise TransportError(str(exc)) from None


def _timeout(value, name: str) -> float:
    return _checked(val.number, value, name, ge=0.0, le=_MAX_TIMEOUT_S)


def _count(value, name: str) -> int:
    return _checked(val.integer, value, name, ge=1)


def _recv_batch(recv: Callable[[float], Optional[Datagram]], poll: Callable[[], Optional[Datagram]],
                max_count: int, timeout_s: float) -> List[Datagram]:
    """``recv_many`` of an endpoint: up to ``max_count`` datagrams, waiting at most ``timeout_s`` for the
    first (``recv``), then taking what is already waiting (``poll``)."""
    n = _count(max_count, "max_count")
    first = recv(timeout_s)
    if first is None:
        return []
    out = [first]
    while len(out) < n:
        got = poll()
        if got is None:
            break
        out.append(got)
    return out


def _payload(data, max_bytes: int) -> bytes:
    if isinstance(data, (bytearray, memoryview)):
        data = bytes(data)
    if not isinstance(data, bytes):
        raise TransportError(f"data: expected bytes, got {type(data).__name__}")
    if len(data) > max_bytes:
        raise TransportError(f"data: {len(data)} bytes exceed the datagram limit of {max_bytes}")
    return data


def is_loopback(host: str) -> bool:
    """True for a loopback IP literal (127.0.0.0/8, ::1) or ``'localhost'``; no DNS lookup is made."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _address(value, name: str, allow_non_loopback: bool, allow_port_zero: bool) -> Address:
    try:
        host, port = value
    except (TypeError, ValueError):
        raise TransportError(f"{name}: expected (host, port), got {value!r}") from None
    if not isinstance(host, str) or not host:
        raise TransportError(f"{name}: host must be a non-empty string, got {host!r}")
    if isinstance(port, bool) or not isinstance(port, int) or not (0 if allow_port_zero else 1) <= port <= 65535:
        raise TransportError(f"{name}: port must be an integer in [{0 if allow_port_zero else 1}, 65535], "
                             f"got {port!r}")
    if not allow_non_loopback and not is_loopback(host):
        raise TransportError(f"{name}: {host!r} is not a loopback address; refusing it (pass "
                             f"allow_non_loopback=True to use a real network)")
    return ("127.0.0.1" if host == "localhost" else host), port


def _family(host: str) -> int:
    try:
        return socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    except ValueError:
        return socket.AF_INET  # a host name (only with allow_non_loopback)


class UdpEndpoint:
    """A non-blocking UDP socket bound to ``bind`` (default 127.0.0.1, ephemeral port).

    ``peer``: default destination of :meth:`send`; with ``peer_only`` (default True when a peer is set)
    datagrams from other sources are dropped and counted in ``stats['foreign_dropped']``.
    ``recv_timeout_s``: default wait of :meth:`recv`. ``max_datagram_bytes`` bounds what is sent and
    accepted (larger received datagrams are dropped, ``stats['oversize_dropped']``).
    ``receive_buffer_bytes``: optional SO_RCVBUF (the kernel's bounded queue).
    Non-loopback ``bind``/``peer`` addresses raise :class:`TransportError` unless ``allow_non_loopback``.
    """

    def __init__(self, bind: Address = ("127.0.0.1", 0), peer: Optional[Address] = None, *,
                 recv_timeout_s: float = DEFAULT_RECV_TIMEOUT_S, allow_non_loopback: bool = False,
                 peer_only: Optional[bool] = None, max_datagram_bytes: int = MAX_DATAGRAM_BYTES,
                 receive_buffer_bytes: Optional[int] = None):
        self._allow = bool(allow_non_loopback)
        host, port = _address(bind, "bind", self._allow, allow_port_zero=True)
        self._peer = None if peer is None else _address(peer, "peer", self._allow, allow_port_zero=False)
        self._timeout = _timeout(recv_timeout_s, "recv_timeout_s")
        self._max = _count(max_datagram_bytes, "max_datagram_bytes")
        if self._max > MAX_DATAGRAM_BYTES:
            raise TransportError(f"max_datagram_bytes: at most {MAX_DATAGRAM_BYTES}, got {self._max}")
        self._peer_only = (self._peer is not None) if peer_only is None else bool(peer_only)
        if self._peer_only and self._peer is None:
            raise TransportError("peer_only: needs a peer address")
        if self._peer is not None and _family(self._peer[0]) != _family(host):
            raise TransportError(f"peer: {self._peer[0]!r} is not of the bind address family ({host!r})")
        self.stats: Dict[str, int] = {"sent": 0, "send_dropped": 0, "received": 0, "foreign_dropped": 0,
                                      "oversize_dropped": 0}
        sock = socket.socket(_family(host), socket.SOCK_DGRAM)
        try:
            if receive_buffer_bytes is not None:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _count(receive_buffer_bytes,
                                                                             "receive_buffer_bytes"))
            sock.bind((host, port))
            sock.setblocking(False)
        except BaseException:
            sock.close()
            raise
        self._sock: Optional[socket.socket] = sock
        self._resolved_peer = None if self._peer is None else self._normalise(self._peer)

    @staticmethod
    def _normalise(addr) -> Address:
        return (str(addr[0]), int(addr[1]))

    def _socket(self) -> socket.socket:
        if self._sock is None:
            raise TransportError("endpoint is closed")
        return self._sock

    @property
    def address(self) -> Address:
        """The bound (host, port) — the port is the real one when 0 was asked for."""
        return self._normalise(self._socket().getsockname()[:2])

    @property
    def peer(self) -> Optional[Address]:
        return self._peer

    @property
    def closed(self) -> bool:
        return self._sock is None

    def fileno(self) -> int:
        return self._socket().fileno()

    def send(self, data: bytes, peer: Optional[Address] = None) -> bool:
        """Send one datagram without blocking; False (and ``stats['send_dropped']``) if the socket buffer
        is full or the destination refused it."""
        sock = self._socket()
        data = _payload(data, self._max)
        dest = self._peer if peer is None else _address(peer, "peer", self._allow, allow_port_zero=False)
        if dest is None:
            raise TransportError("send: no peer given and none configured")
        try:
            sock.sendto(data, dest)
        except (BlockingIOError, InterruptedError, ConnectionRefusedError):
            self.stats["send_dropped"] += 1
            return False
        self.stats["sent"] += 1
        return True

    def _recv_now(self) -> Optional[Datagram]:
        """One waiting datagram from an accepted source, or None if none is waiting."""
        sock = self._socket()
        while True:
            try:
                data, src = sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return None
            except ConnectionRefusedError:  # ICMP error of an earlier send: not a datagram
                continue
            src = self._normalise(src[:2])
            if self._peer_only and src != self._resolved_peer:
                self.stats["foreign_dropped"] += 1
                continue
            if len(data) > self._max:
                self.stats["oversize_dropped"] += 1
                continue
            self.stats["received"] += 1
            return Datagram(data, src)

    def recv(self, timeout_s: Optional[float] = None) -> Optional[Datagram]:
        """Next datagram, waiting at most ``timeout_s`` (default ``recv_timeout_s``; 0 = poll); None on
        timeout."""
        wait = self._timeout if timeout_s is None else _timeout(timeout_s, "timeout_s")
        deadline = time.monotonic() + wait
        while True:
            got = self._recv_now()
            if got is not None:
                return got
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return None
            select.select([self._socket()], [], [], remaining)

    def recv_many(self, max_count: int, timeout_s: float = 0.0) -> List[Datagram]:
        """Up to ``max_count`` datagrams: waits at most ``timeout_s`` for the first, then takes what is
        already waiting."""
        return _recv_batch(self.recv, self._recv_now, max_count, timeout_s)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> "UdpEndpoint":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - safety net only
        sock = getattr(self, "_sock", None)
        if sock is not None:
            sock.close()


class LoopbackEndpoint:
    """One end of a :class:`LoopbackPair` (in memory, thread-safe)."""

    def __init__(self, name: str, capacity: int, max_datagram_bytes: int, lock: threading.Condition):
        self._name = name
        self._capacity = capacity
        self._max = max_datagram_bytes
        self._cond = lock
        self._inbox: Deque[Datagram] = deque()
        self._other: Optional["LoopbackEndpoint"] = None
        self._closed = False
        self.stats: Dict[str, int] = {"sent": 0, "send_dropped": 0, "received": 0, "inbox_dropped": 0}

    @property
    def address(self) -> Address:
        return (f"loopback-{self._name}", 0)

    @property
    def peer(self) -> Optional[Address]:
        return None if self._other is None else self._other.address

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def pending(self) -> int:
        """Datagrams waiting in this end's inbox (at most the pair's capacity)."""
        with self._cond:
            return len(self._inbox)

    def send(self, data: bytes, peer: Optional[Address] = None) -> bool:
        """Deliver to the other end; False if the other end's inbox is full or it is closed."""
        data = _payload(data, self._max)
        with self._cond:
            if self._closed:
                raise TransportError(f"loopback-{self._name}: endpoint is closed")
            if peer is not None and peer != self.peer:
                raise TransportError(f"peer: {peer!r} is not this pair's other end {self.peer!r}")
            other = self._other
            if other is None or other._closed or len(other._inbox) >= other._capacity:
                self.stats["send_dropped"] += 1
                if other is not None and not other._closed:
                    other.stats["inbox_dropped"] += 1
                return False
            other._inbox.append(Datagram(data, self.address))
            self.stats["sent"] += 1
            self._cond.notify_all()
            return True

    def recv(self, timeout_s: Optional[float] = None) -> Optional[Datagram]:
        """Next datagram, waiting at most ``timeout_s`` (default 0: poll); None on timeout."""
        wait = 0.0 if timeout_s is None else _timeout(timeout_s, "timeout_s")
        deadline = time.monotonic() + wait
        with self._cond:
            while True:
                if self._closed:
                    raise TransportError(f"loopback-{self._name}: endpoint is closed")
                if self._inbox:
                    self.stats["received"] += 1
                    return self._inbox.popleft()
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    return None
                self._cond.wait(remaining)

    def recv_many(self, max_count: int, timeout_s: float = 0.0) -> List[Datagram]:
        return _recv_batch(self.recv, lambda: self.recv(0.0), max_count, timeout_s)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._inbox.clear()
            self._cond.notify_all()


class LoopbackPair:
    """Two in-memory endpoints ``a`` and ``b``; what one sends the other receives, in order.

    Each inbox holds at most ``capacity`` datagrams; a send to a full inbox is dropped (newest first,
    like a full UDP socket buffer) and counted.
    """

    def __init__(self, capacity: int = 64, max_datagram_bytes: int = MAX_DATAGRAM_BYTES):
        cap = _count(capacity, "capacity")
        mx = _count(max_datagram_bytes, "max_datagram_bytes")
        cond = threading.Condition()
        self.a = LoopbackEndpoint("a", cap, mx, cond)
        self.b = LoopbackEndpoint("b", cap, mx, cond)
        self.a._other = self.b
        self.b._other = self.a

    def close(self) -> None:
        self.a.close()
        self.b.close()

    def __enter__(self) -> "LoopbackPair":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
