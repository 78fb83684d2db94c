"""Freshness windows of the graph's streams, derived from their rates: one definition (issue 15).

A stream is stale when nothing arrived for

    stale_after_s = MISSED_PERIODS / rate_hz + JITTER_S

* ``rate_hz``: the stream's nominal rate. The device streams' rates are the parameters of
  :data:`STREAM_RATE_PARAMS` (``/**`` of mcss.yaml: the fake rig emulates exactly these, a real DAQ,
  card or tracker is configured to them); the object setpoints come at 1/``dt_s`` of the local planner.
* ``MISSED_PERIODS`` = 3: one or two lost or late messages are not a fault (UDP drops a datagram now
  and then); three periods in a row without one are [DESIGN CHOICE].
* ``JITTER_S``: the worst extra gap between consecutive messages seen at a consumer under load, i.e.
  beyond the nominal period: measured with test/test_system_stress.py (the graph on the fake rig with
  two busy processes competing for the two cores; the supervisor reports the largest gap of every
  stream in /diagnostics, counted from arming on), rounded up. See :data:`JITTER_S` for the figures.

A window can only be as sharp as its consumer's tick: the supervisor judges at 20 Hz, so a silence is
seen between ``stale_after_s`` and ``stale_after_s + 0.05 s`` after the last message (plus, for the
tension aggregate, the aggregator's own window, see ``mcss_drivers.driver_core.TensionAggregator``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Mapping, Tuple

from . import validation as val
from .params import ParamSpec

__all__ = ["MISSED_PERIODS", "JITTER_S", "STREAM_RATE_PARAMS", "StreamWindows", "stale_after_s"]

MISSED_PERIODS = 3
#: s; the largest extra inter-arrival gap seen at the supervisor, rounded up: 0.24 s with no extra load (a
#: 0.29 s gap of the tension aggregate during an SDBO plan, mcss bench graph-cpu) and 0.35 s under the two
#: busy processes of test/test_system_stress.py (largest gaps once armed over 8 runs of both rigs,
#: 2026-12-21: joint states 0.40 s, tensions 0.29 s, obstacles 0.27 s, object 0.25 s)
JITTER_S = 0.4

STREAM_RATE_PARAMS: Tuple[ParamSpec, ...] = (
    ParamSpec("joint_state_rate_hz", "float", 20.0, "Hz; JOINT_STATE stream of every motion card", 1.0, 1000.0),
    ParamSpec("tension_rate_hz", "float", 50.0, "Hz; TENSION_READING stream of every DAQ channel", 1.0, 1000.0),
    ParamSpec("object_rate_hz", "float", 20.0, "Hz; OBJECT_POSE stream of the object tracker", 1.0, 1000.0),
    ParamSpec("obstacle_rate_hz", "float", 20.0, "Hz; OBSTACLE_LIST stream of the obstacle tracker", 0.1, 1000.0),
)


def stale_after_s(rate_hz: float, field: str = "rate_hz") -> float:
    """The window of a stream of ``rate_hz`` (see the module docstring)."""
    return MISSED_PERIODS / val.positive(rate_hz, field) + JITTER_S


@dataclass(frozen=True)
class StreamWindows:
    """Stale windows in s per stream (tensions per cable, joint states per card, object, obstacles,
    object setpoints while moving)."""

    tensions_s: float = stale_after_s(50.0)
    joint_states_s: float = stale_after_s(20.0)
    object_state_s: float = stale_after_s(20.0)
    obstacles_s: float = stale_after_s(20.0)
    setpoints_s: float = stale_after_s(10.0)

    def __post_init__(self) -> None:
        for name in ("tensions_s", "joint_states_s", "object_state_s", "obstacles_s", "setpoints_s"):
            object.__setattr__(self, name, val.positive(getattr(self, name), name))

    @classmethod
    def from_rates(cls, rates: Mapping[str, float], dt_s: float) -> "StreamWindows":
        """From the values of :data:`STREAM_RATE_PARAMS` (by name) and the local planner's ``dt_s``."""
        return cls(tensions_s=stale_after_s(rates["tension_rate_hz"], "tension_rate_hz"),
                   joint_states_s=stale_after_s(rates["joint_state_rate_hz"], "joint_state_rate_hz"),
                   object_state_s=stale_after_s(rates["object_rate_hz"], "object_rate_hz"),
                   obstacles_s=stale_after_s(rates["obstacle_rate_hz"], "obstacle_rate_hz"),
                   setpoints_s=stale_after_s(1.0 / val.positive(dt_s, "dt_s"), "dt_s"))

    @classmethod
    def uniform(cls, window_s: float) -> "StreamWindows":
        return cls(window_s, window_s, window_s, window_s, window_s)

    def as_dict(self) -> Dict[str, float]:
        return {"tensions": self.tensions_s, "joint_states": self.joint_states_s,
                "object_state": self.object_state_s, "obstacles": self.obstacles_s,
                "object_setpoint": self.setpoints_s}
