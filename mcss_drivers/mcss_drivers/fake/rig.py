"""The emulated rig: every device of one scenario and the plant behind them, stepped together, and the
routing of frames between them and a wrapper. Architecture §3 (``fake_rig``) and §6 (a fake backend
that mirrors commands and injects faults). Pure: numpy and mcss_core only, no ROS import; randomness
only from the injected Generator.

A process wrapper (:mod:`mcss_drivers.fake.process`) only pumps datagrams: ``FakeRig.step(dt)``
advances the devices and the physics, ``FakeRig.outgoing(t)`` returns the frames due,
``FakeRig.handle(bytes)`` consumes a received frame and returns the immediate replies. Every frame is
encoded with :mod:`mcss_drivers.protocol`. The physics is a :class:`~mcss_drivers.fake.plant.Plant`
(by default :class:`~mcss_drivers.fake.quasi_static.QuasiStaticPlant`; :func:`make_plant` builds either it
or the physics plant :class:`~mcss_drivers.fake.mujoco_plant.MujocoPlant`). A plant that drives the joints
runs the cards' servos itself: each step the cards' targets and speed limits go to the plant and the
cards report the joints it gives (:meth:`FakeMotionCard.follow`); otherwise the cards integrate their
servos and the plant is given the joints. The time the dynamic obstacles follow is the obstacle clock
(:mod:`mcss_drivers.fake.faults`, ``FakeRigOptions``).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from enum import Enum
from typing import Dict, List, Optional, Sequence

import numpy as np

from mcss_core import kinematics as kin
from mcss_core import statics
from mcss_core import validation as val
from mcss_core.config import DynamicObstacle, RigConfig, Scenario

from ..protocol import MsgType, ProtocolError, peek_header
from .device import TIME_EPS_S
from .faults import FakeRigOptions, FaultSwitches, checked_faults
from .motion_card import FakeMotionCard
from .object_tracker import FakeObjectTracker
from .obstacle_tracker import FakeObstacleTracker
from .plant import CableTensions, Plant, RigState, frozen_array
from .quasi_static import QuasiStaticPlant
from .tension_daq import FakeTensionDaq

__all__ = ["DeviceKind", "DeviceRef", "OutgoingFrame", "FakeRig", "initial_joints_for", "make_plant", "PLANTS"]

#: the plants :func:`make_plant` builds (the fake rig's ``plant`` parameter)
PLANTS = ("mujoco", "quasi-static")


class DeviceKind(str, Enum):
    MOTION_CARD = "motion_card"
    TENSION_SENSOR = "tension_sensor"
    OBJECT_TRACKER = "object_tracker"
    OBSTACLE_TRACKER = "obstacle_tracker"


@dataclass(frozen=True)
class DeviceRef:
    """Which emulated device a frame comes from or goes to (index = robot index; 0 for trackers)."""

    kind: DeviceKind
    index: int = 0

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", DeviceKind(self.kind))
        except ValueError:
            raise ValueError(f"DeviceRef.kind: expected one of {[k.value for k in DeviceKind]}, "
                             f"got {self.kind!r}") from None
        object.__setattr__(self, "index", val.integer(self.index, "DeviceRef.index", ge=0, le=255))


@dataclass(frozen=True)
class OutgoingFrame:
    """A frame the emulator sends: from ``device`` (the wrapper maps it to the driver's address)."""

    device: DeviceRef
    data: bytes


class FakeRig:
    """All emulated devices of one scenario, stepped together (see the module docstring).

    Use :meth:`from_scenario`. The frames a wrapper receives go to :meth:`handle` (routed by message
    type and device id — JOINT_COMMAND / HEARTBEAT to motion card ``device_id`` — or to ``device``);
    :meth:`outgoing` returns every frame due, tagged with its :class:`DeviceRef`. ``plant``: the physics
    (None = the quasi-static plant of ``rig``; see :func:`make_plant`).
    """

    def __init__(self, rig: RigConfig, dynamic_obstacles: Sequence[DynamicObstacle], rng: np.random.Generator,
                 initial_joints_rad, faults: Optional[FaultSwitches] = None, *,
                 options: Optional[FakeRigOptions] = None, motion_card_key: Optional[bytes] = None,
                 plant: Optional[Plant] = None):
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
        self.rig = rig
        self.options = FakeRigOptions() if options is None else options
        if not isinstance(self.options, FakeRigOptions):
            raise ValueError(f"options: expected FakeRigOptions, got {type(self.options).__name__}")
        o = self.options
        n = rig.n_robots
        q0 = val.array(initial_joints_rad, "initial_joints_rad", (n, 3))
        r_cards, r_daq, r_obj, r_obs = val.rng(rng).spawn(4)
        card_rngs = r_cards.spawn(n)
        lim = rig.joint_limits_rad
        self.motion_cards = tuple(
            FakeMotionCard(k, lim[k], q0[k], card_rngs[k], servo_order=o.servo_order,
                           natural_frequency_radps=o.servo_natural_frequency_radps,
                           damping_ratio=o.servo_damping_ratio, max_speed_radps=o.card_max_speed_radps,
                           max_accel_radps2=o.card_max_accel_radps2,
                           max_substep_s=o.max_substep_s, state_rate_hz=o.joint_state_rate_hz,
                           key=motion_card_key, epoch_ns=o.epoch_ns, late_queue_capacity=o.late_queue_capacity)
            for k in range(n))
        self.tension_daq = FakeTensionDaq(rig, r_daq, noise_std_n=o.tension_noise_std_n,
                                          full_scale_n=o.tension_full_scale_n, rate_hz=o.tension_rate_hz,
                                          epoch_ns=o.epoch_ns, late_queue_capacity=o.late_queue_capacity)
        self.object_tracker = FakeObjectTracker(r_obj, position_noise_std_m=o.object_position_noise_std_m,
                                                velocity_noise_std_mps=o.object_velocity_noise_std_mps,
                                                rate_hz=o.object_rate_hz, device_id=o.object_tracker_id,
                                                epoch_ns=o.epoch_ns, late_queue_capacity=o.late_queue_capacity)
        self.obstacle_tracker = FakeObstacleTracker(dynamic_obstacles, r_obs,
                                                    position_noise_std_m=o.obstacle_position_noise_std_m,
                                                    velocity_noise_std_mps=o.obstacle_velocity_noise_std_mps,
                                                    rate_hz=o.obstacle_rate_hz, device_id=o.obstacle_tracker_id,
                                                    epoch_ns=o.epoch_ns,
                                                    late_queue_capacity=o.late_queue_capacity)
        self._devices = (*self.motion_cards, self.tension_daq, self.object_tracker, self.obstacle_tracker)
        self.plant: Plant = QuasiStaticPlant(rig) if plant is None else plant
        self._drives = bool(getattr(self.plant, "drives_joints", False))
        self._plant_obstacle_time: Optional[float] = None
        self._rejected: Counter = Counter()
        self.time_s = 0.0
        self.set_faults(FaultSwitches() if faults is None else faults)
        self._initial_object_m: Optional[np.ndarray] = None
        self._motion_started_s: Optional[float] = None
        self._state: Optional[RigState] = None
        self._physics(0.0)
        if not self._tensions.defined:
            raise ValueError("initial_joints_rad: the robot ends admit no equilibrium of the object "
                             "(ends too far apart for the cables)")

    @classmethod
    def from_scenario(cls, scenario: Scenario, rng: np.random.Generator, faults: Optional[FaultSwitches] = None,
                      *, initial_joints_rad=None, options: Optional[FakeRigOptions] = None,
                      motion_card_key: Optional[bytes] = None, plant=None,
                      physics_step_s: Optional[float] = None) -> "FakeRig":
        """Emulator for ``scenario``: its rig and dynamic obstacles. Unless ``initial_joints_rad`` (n,3)
        is given, the arms start where the object rests at ``scenario.start_m``: robot ends from
        ``mcss_core.statics.place_anchors_rig`` (spec §2.5), joints by IK with the default branch rule
        (spec §2.2); an infeasible start raises ``ValueError``. ``plant``: a Plant, a name of
        :data:`PLANTS` (built by :func:`make_plant` with ``physics_step_s``) or None (quasi-static)."""
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario: expected Scenario, got {type(scenario).__name__}")
        rig = scenario.rig
        if initial_joints_rad is None:
            try:
                initial_joints_rad = initial_joints_for(rig, scenario.start_m)
            except ValueError as exc:
                raise ValueError(f"start_m: the payload cannot rest there ({exc})") from None
        if isinstance(plant, str):
            plant = make_plant(plant, scenario, initial_joints_rad, options, physics_step_s=physics_step_s)
        return cls(rig, scenario.dynamic_obstacles, rng, initial_joints_rad, faults, options=options,
                   motion_card_key=motion_card_key, plant=plant)

    # -- faults and state --
    def set_faults(self, faults: FaultSwitches) -> None:
        """Replace the active fault switches (a ``cable_slack_m`` needs a plant with cables that can be
        lengthened, the MuJoCo plant; ValueError naming the switch otherwise, and nothing changes)."""
        faults = checked_faults(faults)
        ext = np.array([faults.for_robot(k).cable_slack_m for k in range(self.rig.n_robots)])
        setter = getattr(self.plant, "set_cable_extensions", None)
        if setter is None and np.any(ext > 0.0):
            raise ValueError(f"FaultSwitches.cable_slack_m: the {getattr(self.plant, 'name', 'quasi-static')} "
                             f"plant has no cable to lengthen (use the mujoco plant)")
        if setter is not None:
            setter(ext)
        self.faults = faults
        for device in self._devices:
            device.set_faults(faults)

    @property
    def state(self) -> RigState:
        """The snapshot of the physics after the last step (made on first reading)."""
        if self._state is None:
            self._state = self._snapshot()
        return self._state

    @property
    def tensions(self) -> CableTensions:
        """The physical cable tensions of the current state (with the reason when undefined)."""
        return self._tensions

    @property
    def rejected(self) -> Dict[str, int]:
        """Frames :meth:`handle` could not route, by reason (the cards count their own rejections)."""
        return dict(self._rejected)

    # -- obstacle clock --
    @property
    def motion_started_s(self) -> Optional[float]:
        """Emulator time at which the object first moved more than ``motion_threshold_m`` from its
        initial position (None until then; tracked with either obstacle clock)."""
        return self._motion_started_s

    def obstacle_time_at(self, t_s: float) -> float:
        """The obstacle time at emulator time ``t_s`` (see the obstacle clock, :mod:`mcss_drivers.fake.faults`)."""
        t = float(t_s)
        if self.options.obstacle_clock == "boot":
            return max(t, 0.0)
        if self._motion_started_s is None:
            return 0.0
        return max(t - self._motion_started_s, 0.0)

    @property
    def obstacle_time_s(self) -> float:
        """The obstacle time now."""
        return self.obstacle_time_at(self.time_s)

    def obstacles_moving_at(self, t_s: float) -> bool:
        """False while the 'motion' obstacle clock holds the obstacles (their velocity is then zero)."""
        if self.options.obstacle_clock == "boot":
            return True
        return self._motion_started_s is not None and float(t_s) >= self._motion_started_s

    @property
    def obstacle_positions_m(self) -> np.ndarray:
        """(m, 3) true reference points of the scenario's dynamic obstacles now (no tracker noise)."""
        return frozen_array(self.obstacle_tracker.true_positions(self.obstacle_time_s))

    def _physics(self, dt: float) -> None:
        """Advance the plant by ``dt`` (0: the initial state). A plant that drives the joints gets the
        cards' targets and speed limits and the cards follow its joints; any other gets the joints the
        cards integrated. The :class:`RigState` snapshot is made from what this step computed only when it
        is read (:attr:`state`): the process reads the tensions every step but the whole snapshot only
        for the 10 Hz log, and making it (copies, the obstacles' true positions) was ~60 us of every step."""
        if self._drives:
            if dt > 0.0:
                setter = getattr(self.plant, "set_obstacle_positions", None)
                t_obs = self.obstacle_time_at(self.time_s - dt)
                if setter is not None and self.obstacle_tracker.obstacles and t_obs != self._plant_obstacle_time:
                    setter(self.obstacle_tracker.true_positions(t_obs))  # only when the obstacle clock moved
                    self._plant_obstacle_time = t_obs
                ps = self.plant.advance_servos(np.stack([c.target_rad for c in self.motion_cards]),
                                               np.stack([c.speed_limits_radps for c in self.motion_cards]), dt)
                for k, card in enumerate(self.motion_cards):
                    card.follow(ps.joints_rad[k], ps.joint_velocities_radps[k], dt)
            else:
                ps = self.plant.state
            q, qd = np.asarray(ps.joints_rad), np.asarray(ps.joint_velocities_radps)
            self._plant_state = ps
        else:
            q = np.stack([c.joints_rad for c in self.motion_cards])
            qd = np.stack([c.velocities_radps for c in self.motion_cards])
            ps = self._plant_state = self.plant.advance(q, dt)
        self._tensions = ps.tensions
        if ps.object_ok:
            if self._initial_object_m is None:
                self._initial_object_m = np.array(ps.object_m)
            elif self._motion_started_s is None and \
                    float(np.linalg.norm(ps.object_m - self._initial_object_m)) > self.options.motion_threshold_m:
                self._motion_started_s = self.time_s
        self._joints = (self.time_s, q, qd, self.obstacle_time_at(self.time_s))
        self._state = None

    def _snapshot(self) -> RigState:
        t, q, qd, t_obs = self._joints
        ps, ct = self._plant_state, self._tensions
        return RigState(time_s=t, joints_rad=frozen_array(q), joint_velocities_radps=frozen_array(qd),
                        ends_m=ps.ends_m, attachment_m=ps.attachment_m, object_m=ps.object_m,
                        object_velocity_mps=ps.object_velocity_mps, object_accel_mps2=ps.object_accel_mps2,
                        taut=frozen_array(ct.taut, bool), tensions_n=frozen_array(ct.tensions_n),
                        physics_ok=bool(ct.defined), obstacle_time_s=t_obs,
                        obstacle_positions_m=frozen_array(self.obstacle_tracker.true_positions(t_obs)),
                        object_quat_wxyz=frozen_array((1.0, 0.0, 0.0, 0.0) if ps.object_quat_wxyz is None
                                                      else ps.object_quat_wxyz))

    def step(self, dt_s: float) -> RigState:
        """Advance every device and the physics by ``dt_s`` > 0; returns the new state."""
        self.advance(dt_s)
        return self.state

    def advance(self, dt_s: float) -> None:
        """:meth:`step` without making the snapshot (the process's loop: it reads :attr:`tensions`)."""
        dt = val.positive(dt_s, "dt_s")
        if not self._drives:
            for card in self.motion_cards:
                card.step(dt)
        self.time_s += dt
        self._physics(dt)

    # -- frames --
    def handle(self, frame_bytes: bytes, device: Optional[DeviceRef] = None) -> List[OutgoingFrame]:
        """Consume one received frame; returns the immediate replies. Never raises for bad bytes."""
        if device is None:
            try:
                hdr = peek_header(frame_bytes)
            except ProtocolError as exc:
                self._rejected[exc.reason] += 1
                return []
            if hdr.msg_type not in (MsgType.JOINT_COMMAND, MsgType.HEARTBEAT):
                self._rejected["unroutable"] += 1
                return []
            device = DeviceRef(DeviceKind.MOTION_CARD, hdr.device_id)
        if not isinstance(device, DeviceRef):
            raise ValueError(f"device: expected DeviceRef, got {type(device).__name__}")
        if device.kind != DeviceKind.MOTION_CARD:
            self._rejected["ignored_by_sensor"] += 1  # sensors and trackers only stream
            return []
        if not 0 <= device.index < len(self.motion_cards):
            self._rejected["unknown_device"] += 1
            return []
        replies = self.motion_cards[device.index].handle(frame_bytes, self.time_s)
        return [OutgoingFrame(device, d) for d in replies]

    def set_stamp_epoch(self, epoch_ns: int) -> None:
        """Every device stamps its frames with ``epoch_ns`` + emulator time from now on. The process sets
        it to wall time − emulator time before each emission, so a frame's stamp is the wall time it was
        made (as a real device's clock): an emulator that falls behind the wall clock does not look
        like a late link, while a frame held back by the ``motion_late_s`` fault does."""
        e = int(epoch_ns)
        for device in self._devices:
            device.set_stamp_epoch(e)

    def outgoing(self, t_s: Optional[float] = None) -> List[OutgoingFrame]:
        """Every frame due at ``t_s`` (default: now); ``t_s`` may not be ahead of the physics."""
        t = self.time_s if t_s is None else float(t_s)
        if not math.isfinite(t) or t > self.time_s + TIME_EPS_S:
            raise ValueError(f"t_s: {t_s!r} is ahead of the emulator time {self.time_s!r}; step() first")
        ps = self._plant_state
        # the tracker ignores the position of an invalid state; a valid one is finite (no NaN to clear)
        obj_m = ps.object_m if ps.object_ok else np.nan_to_num(ps.object_m)
        out: List[OutgoingFrame] = []
        for k, card in enumerate(self.motion_cards):
            out += [OutgoingFrame(DeviceRef(DeviceKind.MOTION_CARD, k), d) for d in card.outgoing(t)]
        out += [OutgoingFrame(DeviceRef(DeviceKind.TENSION_SENSOR, k), d)
                for k, d in self.tension_daq.outgoing(t, self._tensions)]
        out += [OutgoingFrame(DeviceRef(DeviceKind.OBJECT_TRACKER), d)
                for d in self.object_tracker.outgoing(t, obj_m, ps.object_velocity_mps, self._tensions.defined,
                                                      ps.object_quat_wxyz)]
        out += [OutgoingFrame(DeviceRef(DeviceKind.OBSTACLE_TRACKER), d)
                for d in self.obstacle_tracker.outgoing(t, self.obstacle_time_at(t), self.obstacles_moving_at(t))]
        return out


def initial_joints_for(rig: RigConfig, object_m) -> np.ndarray:
    """Joints (n,3) holding the object at rest at ``object_m``: §2.5 anchor placement, then IK with the
    default branch rule (spec §2.2). Raises ``ValueError`` if either is infeasible."""
    H = val.array(object_m, "object_m", (3,))
    pl = statics.place_anchors_rig(rig, H)
    if not bool(pl.feasible):
        raise ValueError(f"object_m: no feasible robot-end placement at {H.tolist()} ({pl.reason})")
    choice = kin.joint_trajectory(np.asarray(pl.ends_m)[None], rig.bases_m, rig.links_m, rig.joint_limits_rad)
    if not np.all(choice.ok):
        raise ValueError(f"object_m: no IK branch within the joint limits for the ends at {H.tolist()}")
    return np.asarray(choice.joints_rad[0], dtype=float)


def make_plant(kind: str, scenario: Scenario, initial_joints_rad, options: Optional[FakeRigOptions] = None, *,
               physics_step_s: Optional[float] = None) -> Plant:
    """The plant ``kind`` (one of :data:`PLANTS`) for ``scenario`` with the arms at ``initial_joints_rad``:
    'quasi-static' (:class:`QuasiStaticPlant`) or 'mujoco' (:class:`~mcss_drivers.fake.mujoco_plant.MujocoPlant`
    with the cards' servo model of ``options``, the scenario's static and moving obstacles, and a physics
    step of ``physics_step_s``, default and at most 1 ms)."""
    val.one_of(kind, "plant", PLANTS)
    if kind == "quasi-static":
        return QuasiStaticPlant(scenario.rig)
    from .mujoco_plant import TIMESTEP_S, MujocoPlant  # mujoco is imported only when the plant is used
    o = FakeRigOptions() if options is None else options
    if o.servo_order != 2:
        raise ValueError("servo_order: the mujoco plant's servos are second order (position actuators); "
                         "servo_order 1 needs the quasi-static plant")
    step = TIMESTEP_S if physics_step_s is None else val.positive(physics_step_s, "physics_step_s")
    return MujocoPlant(scenario.rig, initial_joints_rad, natural_frequency_radps=o.servo_natural_frequency_radps,
                       damping_ratio=o.servo_damping_ratio, max_accel_radps2=o.card_max_accel_radps2,
                       timestep_s=step,
                       static_obstacles=scenario.static_obstacles,
                       dynamic_shapes=[d.shape for d in scenario.dynamic_obstacles])
