"""Emulated motion card of one robot: joint servo, joint limits, JOINT_STATE stream, checked commands.
Architecture §3 (``fake_rig``). Pure: numpy, scipy and mcss_core only; randomness only from the
injected Generator.

A joint servo per joint toward the commanded angle, second order by default (critically damped,
natural frequency ω_n: q̈ = ω_n²(q* − q) − 2ζω_n q̇) or first order (q̇ = ω_n (q* − q)), with the joint
speed limited to min(commanded max speed, card max speed) and the joint acceleration to the card's
limit a_max, braking in time (|q̇| ≤ sqrt(2 a_max |q* − q|) toward the target), so a step command does
not throw the payload. The limits and the brake act only outside the servo's linear range: a sub-step
whose exact linear step keeps the speed and the acceleration within the limits is that step (braking
there made every lagging joint that caught up with a moving target brake at up to a_max in one step:
a one-step payload acceleration of 1.4 m/s² on paper_sim). Sub-steps of at most ``max_substep_s``: unlimited ones are exact (the
exponential / the state-transition matrix exp(A h) of the linear servo), limited ones move with
constant acceleration. Joint limits are enforced on the card: a command outside them is counted
(``out_of_limit_commands``) and its target clipped to the limits, and the integrated joint is stopped
at a limit, so the emulated joints never leave their limits. The LIMIT status bit is set within
``limit_tolerance_rad`` of a limit or after an out-of-limit command. Encoders are exact.
"""
from __future__ import annotations

import math
from collections import Counter
from typing import Dict, List, Optional

import numpy as np
from scipy.linalg import expm

from mcss_core import validation as val

from ..protocol import (
    Heartbeat,
    JointCommand,
    JointState,
    JointStatus,
    MsgType,
    ProtocolError,
    SequenceTracker,
    check_key,
    decode_frame,
)
from .device import StreamingDevice
from .faults import FaultSwitches, check_servo_order, checked_faults

__all__ = ["FakeMotionCard"]


class FakeMotionCard(StreamingDevice):
    """Emulated motion card of robot ``robot_index`` (joint servo, limits, JOINT_STATE stream).

    ``handle(data)`` consumes a JOINT_COMMAND or HEARTBEAT frame (checked: codec, HMAC when ``key`` is
    set, device id, sequence number) and returns the immediate replies (a HEARTBEAT answers a
    HEARTBEAT); ``step(dt)`` integrates the servo; ``outgoing(t)`` returns the JOINT_STATE frames due.
    Rejected frames are counted by reason in ``rejected``.
    """

    def __init__(self, robot_index: int, joint_limits_rad, initial_joints_rad, rng: np.random.Generator, *,
                 servo_order: int = 2, natural_frequency_radps: float = 8.0, damping_ratio: float = 1.0,
                 max_speed_radps=1.0, max_accel_radps2: Optional[float] = 1.0, max_substep_s: float = 1e-3,
                 limit_tolerance_rad: float = 1e-4, state_rate_hz: float = 100.0,
                 key: Optional[bytes] = None, faults: Optional[FaultSwitches] = None, epoch_ns: int = 0,
                 late_queue_capacity: int = 1024):
        self.robot_index = val.integer(robot_index, "robot_index", ge=0, le=255)
        lim = val.array(joint_limits_rad, "joint_limits_rad", (3, 2))
        if np.any(lim[:, 0] >= lim[:, 1]):
            raise ValueError("joint_limits_rad: lower limit must be < upper limit")
        self._lo, self._hi = lim[:, 0].copy(), lim[:, 1].copy()
        q0 = val.array(initial_joints_rad, "initial_joints_rad", (3,))
        bad = (q0 < self._lo) | (q0 > self._hi)
        if np.any(bad):
            raise ValueError(f"initial_joints_rad: joint {int(np.argmax(bad)) + 1} = {q0[np.argmax(bad)]!r} "
                             f"outside its limits")
        self.servo_order = check_servo_order(servo_order, "servo_order")
        self.natural_frequency_radps = val.positive(natural_frequency_radps, "natural_frequency_radps")
        self.damping_ratio = val.positive(damping_ratio, "damping_ratio")
        vmax = np.broadcast_to(np.asarray(max_speed_radps, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(vmax)) or np.any(vmax <= 0.0):
            raise ValueError(f"max_speed_radps: must be positive and finite, got {max_speed_radps!r}")
        self.card_max_speed_radps = vmax
        self.max_accel_radps2 = math.inf if max_accel_radps2 is None else val.positive(max_accel_radps2,
                                                                                      "max_accel_radps2")
        self.limit_tolerance_rad = val.non_negative(limit_tolerance_rad, "limit_tolerance_rad")
        self.max_substep_s = min(val.positive(max_substep_s, "max_substep_s"), 0.1 / self.natural_frequency_radps)
        self._q = q0.copy()
        self._v = np.zeros(3)
        self._phi, self._phi_h = np.eye(2), None
        self._target = q0.copy()
        self._speed = vmax.copy()
        self._fixed_point_h: Optional[float] = None  # sub-step length verified to leave the state unchanged
        self._limit_commanded = False
        self._key = None if key is None else check_key(key)
        super().__init__(self.robot_index, state_rate_hz, rng, key=self._key, faults=faults, epoch_ns=epoch_ns,
                         late_queue_capacity=late_queue_capacity)
        self._sequences = SequenceTracker()
        self.time_s = 0.0
        self.out_of_limit_commands = 0
        self.commands_accepted = 0
        self._rejected: Counter = Counter()
        self.stats: Counter = Counter()

    # -- state --
    @property
    def joints_rad(self) -> np.ndarray:
        return self._q.copy()

    @property
    def velocities_radps(self) -> np.ndarray:
        return self._v.copy()

    @property
    def target_rad(self) -> np.ndarray:
        """The target the servo tracks (the last accepted command, clipped to the joint limits)."""
        return self._target.copy()

    @property
    def speed_limits_radps(self) -> np.ndarray:
        """min(commanded max speed, card max speed) per joint."""
        return self._speed.copy()

    @property
    def joint_limits_rad(self) -> np.ndarray:
        return np.stack([self._lo, self._hi], axis=1)

    @property
    def rejected(self) -> Dict[str, int]:
        """Rejected incoming frames by reason (protocol reasons, 'wrong_device', sequence reasons,
        'unexpected_type')."""
        return dict(self._rejected)

    def set_faults(self, faults: FaultSwitches) -> None:
        self.faults = checked_faults(faults).for_robot(self.robot_index)

    def status(self) -> JointStatus:
        s = JointStatus.ENABLED
        tol = self.limit_tolerance_rad
        if self._limit_commanded or np.any(self._q <= self._lo + tol) or np.any(self._q >= self._hi - tol):
            s |= JointStatus.LIMIT
        return s

    def state_message(self) -> JointState:
        return JointState(tuple(self._q), tuple(self._v), self.status())

    # -- commands --
    def apply_command(self, command: JointCommand) -> None:
        """Take a (decoded) command: clip its target to the joint limits (counting an out-of-limit
        command) and set the joint speed limits."""
        if not isinstance(command, JointCommand):
            raise ValueError(f"command: expected JointCommand, got {type(command).__name__}")
        q = np.asarray(command.angles_rad, dtype=float)
        outside = (q < self._lo) | (q > self._hi)
        self._limit_commanded = bool(np.any(outside))
        if self._limit_commanded:
            self.out_of_limit_commands += 1
        self._target = np.clip(q, self._lo, self._hi)
        self._speed = np.minimum(np.asarray(command.max_speeds_radps, dtype=float), self.card_max_speed_radps)
        self._fixed_point_h = None  # a new target: the rest verified for the old one no longer holds
        self.commands_accepted += 1

    def handle(self, data: bytes, t_s: Optional[float] = None) -> List[bytes]:
        """Consume one received datagram; returns the frames to send back now."""
        t = self.time_s if t_s is None else float(t_s)
        f = self.faults
        if f.motion_silent:
            self.stats["ignored_silent"] += 1
            return []
        if f.motion_drop_fraction > 0.0 and self._rng.random() < f.motion_drop_fraction:
            self.stats["dropped_in"] += 1
            return []
        try:
            frame = decode_frame(data, key=self._key)
        except ProtocolError as exc:
            self._rejected[exc.reason] += 1
            return []
        if frame.device_id != self.robot_index:
            self._rejected["wrong_device"] += 1
            return []
        reason = self._sequences.check("driver", frame.sequence)
        if reason is not None:
            self._rejected[reason] += 1
            return []
        if frame.msg_type == MsgType.JOINT_COMMAND:
            self._sequences.accept("driver", frame.sequence)
            self.apply_command(frame.message)
            return []
        if frame.msg_type == MsgType.HEARTBEAT:
            self._sequences.accept("driver", frame.sequence)
            return self._sender.send(Heartbeat(), t, drop_fraction=f.motion_drop_fraction, late_s=f.motion_late_s)
        self._rejected["unexpected_type"] += 1
        return []

    # -- dynamics --
    def step(self, dt_s: float) -> None:
        """Advance the servo by ``dt_s`` (sub-steps of at most ``max_substep_s``).

        At rest (every joint on its target, at zero speed) a sub-step maps the state to itself; once one
        sub-step of length h has been verified to leave every joint's (q, q̇) bit for bit unchanged, the
        steps of that h are skipped until a command or a new h arrives (the step is a deterministic
        function of (q, q̇, target, speed limit, h), so skipping it is exact, not an approximation). An
        idle rig then costs no servo arithmetic: the sub-step loop was 12 % of a physics step."""
        dt = val.positive(dt_s, "dt_s")
        n = max(1, int(math.ceil(dt / self.max_substep_s - 1e-9)))
        h = dt / n
        if self._fixed_point_h == h:
            self.time_s += dt
            return
        coeffs = self._substep_coefficients(h)
        q_out, v_out = [], []
        for j in range(3):  # three scalar joints: plain floats beat tiny numpy arrays here
            q, v = self._advance_joint(j, float(self._q[j]), float(self._v[j]), n, h, coeffs)
            q_out.append(q)
            v_out.append(v)
        self._q, self._v = np.array(q_out), np.array(v_out)
        self.time_s += dt
        if all(q == t for q, t in zip(q_out, self._target.tolist())) and not any(v_out):
            # on the target at rest: is one sub-step the identity (bit for bit, signed zeros included)?
            again = [self._advance_joint(j, q_out[j], v_out[j], 1, h, coeffs) for j in range(3)]
            if np.array(again).tobytes() == np.stack([self._q, self._v], axis=1).tobytes():
                self._fixed_point_h = h

    def follow(self, joints_rad, velocities_radps, dt_s: float) -> None:
        """The joints after ``dt_s`` as a plant that runs this card's servo gives them (the MuJoCo
        plant's position actuators): the card reports them instead of integrating its own servo."""
        q, v = np.array(joints_rad, dtype=float), np.array(velocities_radps, dtype=float)
        if q.shape != (3,) or v.shape != (3,):
            raise ValueError(f"joints_rad, velocities_radps: expected shape (3,), got {q.shape}, {v.shape}")
        self._q, self._v = q, v
        self.time_s += float(dt_s)

    def _substep_coefficients(self, h: float):
        if self.servo_order == 1:
            return math.exp(-self.natural_frequency_radps * h)
        return self._transition(h)

    def _advance_joint(self, j: int, q: float, v: float, n: int, h: float, coeffs):
        """Joint ``j`` from (q, v) after ``n`` sub-steps of ``h`` (the servo law of the module docstring)."""
        first = self.servo_order == 1
        if first:
            keep = coeffs
        else:
            (p00, p01), (p10, p11) = coeffs
        dv_max = self.max_accel_radps2 * h
        tgt, vmax = float(self._target[j]), float(self._speed[j])
        lo, hi = float(self._lo[j]), float(self._hi[j])
        for _ in range(n):
            e = q - tgt
            if first:  # exact exponential step; v = the sub-step's mean speed
                q_new = tgt + e * keep
                v_new = (q_new - q) / h
            else:  # exact step of the linear servo (state-transition matrix)
                q_new, v_new = tgt + p00 * e + p01 * v, p10 * e + p11 * v
            if -vmax <= v_new <= vmax and -dv_max <= v_new - v <= dv_max:
                pass  # the linear range: the servo's own step, no limit acts (the brake neither)
            else:
                q_new, v_new = self._limited(q, v, v_new, e, vmax, dv_max, h)
            q, v = q_new, v_new
            if q < lo or q > hi:  # hard stop at the joint limit
                q = lo if q < lo else hi
                v = 0.0
        return q, v

    def _limited(self, q: float, v: float, v_new: float, e: float, vmax: float, dv_max: float, h: float):
        """One sub-step outside the linear range: the speed limit, the brake toward the target, the
        acceleration limit, then constant acceleration over the sub-step."""
        v_des = v_new
        if v_des > vmax or v_des < -vmax:  # speed limit
            v_des = vmax if v_des > vmax else -vmax
        if v_des * e < 0.0:  # toward the target: brake in time, |v| ≤ sqrt(2 a_max |e|)
            v_brake = math.sqrt(2.0 * self.max_accel_radps2 * abs(e))
            if abs(v_des) > v_brake:
                v_des = math.copysign(v_brake, v_des)
        dv = v_des - v
        if dv > dv_max or dv < -dv_max:  # acceleration limit
            v_des = v + (dv_max if dv > 0.0 else -dv_max)
        return q + 0.5 * (v + v_des) * h, v_des

    def _transition(self, h: float) -> np.ndarray:
        """exp(A h) of the servo error dynamics [ė; v̇] = [[0, 1], [−ω², −2ζω]] [e; v] (cached per h)."""
        if self._phi_h != h:
            w, z = self.natural_frequency_radps, self.damping_ratio
            self._phi = expm(np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]]) * h)
            self._phi_h = h
        return self._phi

    def outgoing(self, t_s: float) -> List[bytes]:
        """JOINT_STATE frames due at ``t_s`` (and late frames whose delivery time has come)."""
        f = self.faults
        return self._sender.stream(t_s, self.state_message, silent=f.motion_silent,
                                   drop_fraction=f.motion_drop_fraction, late_s=f.motion_late_s)
