"""Fault switches and device parameters of the emulated rig (architecture §3: a fake backend that
mirrors commands and injects faults). Pure: numpy and mcss_core only.

Faults (:class:`FaultSwitches`, settable at any time with ``set_faults``): tension sensor silent /
stuck (frozen at the last value it reported) / noisy (extra noise) / out_of_range (reports a value
beyond full scale); motion card drop_fraction (each datagram in or out lost with that probability) /
late_s (outgoing frames delivered that much later, timestamps unchanged) / silent (sends and accepts
nothing; the servo keeps tracking its last target); object tracker silent; obstacle tracker silent.
Motion-card and tension faults apply to the robots listed in ``robots`` (None = all).

Obstacle clock (``FakeRigOptions.obstacle_clock``): the time t the dynamic obstacles follow.
``"boot"``: t = the emulator time. ``"motion"``: the obstacles stay at their t = 0 positions until
the emulated object has first moved more than ``motion_threshold_m`` from its initial position;
from that instant t_m on, t = emulator time − t_m (so the scenario's t = 0 is the start of the
motion, as in the paper's simulations). ``RigState.obstacle_time_s`` and
``RigState.obstacle_positions_m`` (the true reference points, without tracker noise) expose it.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Optional, Tuple

from mcss_core import validation as val
from mcss_core.freshness import STREAM_RATE_PARAMS

__all__ = ["FaultSwitches", "FakeRigOptions", "OBSTACLE_CLOCKS", "checked_faults", "check_servo_order",
           "fault_switches_from_json"]

#: values of FakeRigOptions.obstacle_clock
OBSTACLE_CLOCKS = ("boot", "motion")


def check_servo_order(value, field: str) -> int:
    """A servo order: the integer 1 (first order) or 2 (second order)."""
    return int(val.one_of(val.integer(value, field), field, (1, 2)))


_RATES = {s.name: s for s in STREAM_RATE_PARAMS}  # the device stream rates: one definition

@dataclass(frozen=True)
class FaultSwitches:
    """Fault injection of the emulated devices (architecture §3). All off by default.

    Tension sensor: ``tension_silent`` (no readings), ``tension_stuck`` (frozen at the last value it
    reported), ``tension_noisy`` (extra Gaussian noise of ``tension_noisy_std_n``),
    ``tension_out_of_range`` (reports ``tension_out_of_range_n``; None = 1.5 × the sensor full scale).
    Cable: ``cable_slack_m`` lengthens the cable by this much (m, >= 0; the MuJoCo plant only): it goes
    slack and the payload settles on the others.
    Motion card: ``motion_drop_fraction`` (probability that a datagram, in or out, is lost),
    ``motion_late_s`` (outgoing frames delivered this much late), ``motion_silent``. Trackers:
    ``tracker_silent`` (object tracker), ``obstacle_tracker_silent``. The motion and tension switches
    apply to the robot indices in ``robots`` (None = every robot).
    """

    tension_silent: bool = False
    tension_stuck: bool = False
    tension_noisy: bool = False
    tension_noisy_std_n: float = 5.0
    tension_out_of_range: bool = False
    tension_out_of_range_n: Optional[float] = None
    cable_slack_m: float = 0.0
    motion_drop_fraction: float = 0.0
    motion_late_s: float = 0.0
    motion_silent: bool = False
    tracker_silent: bool = False
    obstacle_tracker_silent: bool = False
    robots: Optional[Tuple[int, ...]] = None

    def __post_init__(self) -> None:
        def put(name: str, check, *args) -> None:
            object.__setattr__(self, name, check(getattr(self, name), f"FaultSwitches.{name}", *args))

        for name in ("tension_silent", "tension_stuck", "tension_noisy", "tension_out_of_range",
                     "motion_silent", "tracker_silent", "obstacle_tracker_silent"):
            put(name, val.boolean)
        put("tension_noisy_std_n", val.non_negative)
        put("cable_slack_m", val.non_negative)
        if self.tension_out_of_range_n is not None:
            put("tension_out_of_range_n", val.number)
        put("motion_drop_fraction", val.fraction)
        put("motion_late_s", val.non_negative)
        if self.robots is not None:
            try:
                robots = tuple(self.robots)
            except TypeError:
                raise ValueError(f"FaultSwitches.robots: expected a sequence of robot indices, got "
                                 f"{self.robots!r}") from None
            object.__setattr__(self, "robots", tuple(val.integer(k, f"FaultSwitches.robots[{i}]", ge=0)
                                                     for i, k in enumerate(robots)))

    def applies_to(self, robot_index: int) -> bool:
        return self.robots is None or robot_index in self.robots

    def for_robot(self, robot_index: int) -> "FaultSwitches":
        """These switches as seen by robot ``robot_index``'s devices (robot faults cleared if it is not
        listed in ``robots``)."""
        if self.applies_to(robot_index):
            return self
        return dataclasses.replace(self, tension_silent=False, tension_stuck=False, tension_noisy=False,
                                   tension_out_of_range=False, cable_slack_m=0.0, motion_drop_fraction=0.0,
                                   motion_late_s=0.0,
                                   motion_silent=False)


def checked_faults(faults) -> FaultSwitches:
    """``faults`` if it is a :class:`FaultSwitches` (the argument of every ``set_faults``)."""
    if not isinstance(faults, FaultSwitches):
        raise ValueError(f"faults: expected FaultSwitches, got {type(faults).__name__}")
    return faults


def fault_switches_from_json(data: bytes) -> FaultSwitches:
    """``{"faults": {...}}`` → FaultSwitches; ValueError naming the field for anything else."""
    try:
        doc = json.loads(bytes(data).decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"fault control: not JSON ({exc})") from None
    if not isinstance(doc, dict) or set(doc) != {"faults"} or not isinstance(doc["faults"], dict):
        raise ValueError('fault control: expected {"faults": {field: value, ...}}')
    known = {f.name for f in dataclasses.fields(FaultSwitches)}
    for name in doc["faults"]:
        if name not in known:
            raise ValueError(f"fault control: faults.{name}: unknown switch (known: {', '.join(sorted(known))})")
    kw = dict(doc["faults"])
    if isinstance(kw.get("robots"), list):
        kw["robots"] = tuple(kw["robots"])
    return FaultSwitches(**kw)


@dataclass(frozen=True)
class FakeRigOptions:
    """Device parameters of the emulator [DESIGN CHOICE values: plausible for the paper_sim arms].

    servo_order 2 (critically damped, ``servo_damping_ratio`` 1) or 1; ``servo_natural_frequency_radps``
    ω_n; ``card_max_speed_radps`` / ``card_max_accel_radps2`` the card's own joint speed and
    acceleration limits (None: no acceleration limit); rates in Hz; noise standard
    deviations; ``tension_full_scale_n`` (None = 2 × T_max of the rig); tracker device ids;
    ``late_queue_capacity`` bounds each device's queue of late frames; ``epoch_ns`` is added to the
    emulator time in frame timestamps. ``obstacle_clock`` ``"boot"`` | ``"motion"`` and
    ``motion_threshold_m``: the time the dynamic obstacles follow (see the module docstring).
    """

    servo_order: int = 2
    servo_natural_frequency_radps: float = 4.0
    servo_damping_ratio: float = 1.0
    card_max_speed_radps: float = 1.0
    card_max_accel_radps2: Optional[float] = 1.0
    max_substep_s: float = 1e-3
    joint_state_rate_hz: float = _RATES["joint_state_rate_hz"].default
    tension_rate_hz: float = _RATES["tension_rate_hz"].default
    tension_noise_std_n: float = 0.2
    tension_full_scale_n: Optional[float] = None
    object_rate_hz: float = _RATES["object_rate_hz"].default
    object_position_noise_std_m: float = 0.001
    object_velocity_noise_std_mps: float = 0.005
    obstacle_rate_hz: float = _RATES["obstacle_rate_hz"].default
    obstacle_position_noise_std_m: float = 0.005
    obstacle_velocity_noise_std_mps: float = 0.01
    object_tracker_id: int = 0
    obstacle_tracker_id: int = 1
    late_queue_capacity: int = 1024
    epoch_ns: int = 0
    obstacle_clock: str = "motion"
    motion_threshold_m: float = 0.005

    def __post_init__(self) -> None:
        def put(name: str, check, *args, **kw) -> None:
            object.__setattr__(self, name, check(getattr(self, name), f"FakeRigOptions.{name}", *args, **kw))

        val.one_of(self.obstacle_clock, "FakeRigOptions.obstacle_clock", OBSTACLE_CLOCKS)
        put("motion_threshold_m", val.non_negative)
        check_servo_order(self.servo_order, "FakeRigOptions.servo_order")
        for name in ("servo_natural_frequency_radps", "servo_damping_ratio", "card_max_speed_radps",
                     "max_substep_s", "joint_state_rate_hz", "tension_rate_hz", "object_rate_hz",
                     "obstacle_rate_hz"):
            put(name, val.positive)
        for name in ("tension_noise_std_n", "object_position_noise_std_m", "object_velocity_noise_std_mps",
                     "obstacle_position_noise_std_m", "obstacle_velocity_noise_std_mps"):
            put(name, val.non_negative)
        for name in ("card_max_accel_radps2", "tension_full_scale_n"):
            if getattr(self, name) is not None:
                put(name, val.positive)
        for name, lo, hi in (("object_tracker_id", 0, 255), ("obstacle_tracker_id", 0, 255),
                             ("late_queue_capacity", 1, 1 << 20), ("epoch_ns", 0, 1 << 63)):
            val.integer(getattr(self, name), f"FakeRigOptions.{name}", ge=lo, le=hi)
