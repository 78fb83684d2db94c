"""Subscriptions read when the node is ready for them, not one executor wake-up per message (issue 15).

On this machine an executor wake-up costs a node about 0.5-1 ms of CPU (most of it the wake itself, not
the Python of the callback: a ``take`` of a queued message costs 25 us, a ``spin_once`` 100 us, a process
wake-up on this VM about 100 us and a thread hand-off 230 us), so a node that only needs the newest
joint states at its own tick spent most of its budget being woken at the publishers' rates. An
:class:`Inbox` is an ordinary rclpy subscription (it is matched, appears in the graph, and DDS queues its
samples up to the QoS depth) in a callback group that the executor never runs: rclpy leaves such
subscriptions out of its wait set, so their messages wake nobody. The node takes them at its own tick
with :meth:`Inbox.take`, each with the time DDS received it (``received_timestamp`` of the sample, the
system clock, the same clock as an rclpy node's ``get_clock()`` without sim time). A node that wakes
late therefore still sees when each message really arrived: a late tick never makes a live stream
look stale, and a dead one is stale by its true age.
"""
from __future__ import annotations

from typing import Any, List, Optional, Tuple

from rclpy.callback_groups import CallbackGroup
from rclpy.qos import QoSProfile

__all__ = ["Inbox", "NeverExecuted"]


class NeverExecuted(CallbackGroup):
    """A callback group whose entities the executor never waits on or runs (``can_execute`` is False)."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def _never(_msg) -> None:  # pragma: no cover - the executor never calls it
    raise AssertionError("an Inbox subscription was executed")


class Inbox:
    """Messages of ``topic`` queued by DDS (KEEP_LAST ``depth``, default the topic's QoS depth) and taken
    by :meth:`take` / :meth:`latest`. Thread-safe like any rclpy subscription handle."""

    def __init__(self, node, msg_type, topic: str, qos: QoSProfile, depth: Optional[int] = None):
        if depth is not None:
            qos = QoSProfile(history=qos.history, depth=max(int(depth), 1), reliability=qos.reliability,
                             durability=qos.durability)
        self.topic = topic
        self.msg_type = msg_type
        self.taken = 0
        self.sub = node.create_subscription(msg_type, topic, _never, qos, callback_group=NeverExecuted())

    def take(self, limit: int = 10_000) -> List[Tuple[Any, float]]:
        """Every queued message, oldest first, as (message, DDS receive time in s since the epoch)."""
        out: List[Tuple[Any, float]] = []
        with self.sub.handle:
            while len(out) < limit:
                got = self.sub.handle.take_message(self.msg_type, False)
                if got is None:
                    break
                msg, info = got
                out.append((msg, info["received_timestamp"] * 1e-9))
        self.taken += len(out)
        return out

    def latest(self) -> Optional[Tuple[Any, float]]:
        """The newest queued message with its receive time (older ones are dropped), or None."""
        got = self.take()
        return got[-1] if got else None
