"""The replay itself (:mod:`mcss_control.replay`): the command path's settings, the MuJoCo plant driven in
servo or ideal-ends mode, and the trace it records. Pure: no ROS import."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.geometry import tilt_rad

from .plan import PlanMotion, base_unwrapped, check_continuity, check_rig

__all__ = ["CommandPath", "ReplayTrace", "MODES", "COMMAND_LAWS", "HOLD_S", "replay"]

MODES = ("servo", "ideal-ends")
#: the coordinator's command laws between setpoints: the C² spline with the servo's feed-forward
#: (:class:`~mcss_control.coordination.interpolation.SplineCommandLaw`, issue 17) or the straight line
COMMAND_LAWS = ("spline", "linear")
HOLD_S = 5.0  # s; the last command held after the plan's end (the residual swing's window)


# -- the command path -------------------------------------------------------------------------------------
def _graph_defaults() -> Dict[str, Any]:
    """The graph's own defaults (one definition each): the local planner's dt_s, the coordinator's
    command_rate_hz, the drivers' max_joint_speed_radps, the fake rig's physics_rate_hz."""
    from mcss_control.node_params import COORDINATOR_PARAMS
    from mcss_drivers.driver_core.params import MAX_JOINT_SPEED
    from mcss_drivers.fake.process import FAKE_RIG_PARAMS
    from mcss_planning.node_params import LOCAL_PLANNER_PARAMS

    def default(specs, name):
        return next(s.default for s in specs if s.name == name)

    return {"setpoint_period_s": float(default(LOCAL_PLANNER_PARAMS, "dt_s")),
            "command_rate_hz": float(default(COORDINATOR_PARAMS, "command_rate_hz")),
            "max_joint_speed_radps": float(MAX_JOINT_SPEED.default),
            "device_tick_s": 1.0 / float(default(FAKE_RIG_PARAMS, "physics_rate_hz"))}


@dataclass(frozen=True)
class CommandPath:
    """The graph's command path settings (module docstring, servo mode); None fields take the graph's
    defaults (:meth:`graph`): ``setpoint_period_s`` the local planner's dt_s, ``command_rate_hz`` the
    coordinator's, ``max_joint_speed_radps`` the drivers' cap, ``device_tick_s`` the fake rig's step
    (1/physics_rate_hz, a whole number of 1 ms physics steps), ``online`` the speed rule's
    :class:`~mcss_control.coordination.online.OnlineParams`, ``card`` the emulated cards' and servos'
    :class:`~mcss_drivers.fake.faults.FakeRigOptions`."""

    setpoint_period_s: Optional[float] = None
    command_rate_hz: Optional[float] = None
    max_joint_speed_radps: Optional[float] = None
    device_tick_s: Optional[float] = None
    online: Any = None
    card: Any = None
    command_law: str = "spline"
    servo_model: Any = None

    @classmethod
    def for_rig(cls, rig: RigConfig, *, command_law: str = "spline", plant_servo_scale: float = 1.0,
                **kw) -> "CommandPath":
        """The graph's command path for ``rig``: the emulated cards' servos are the rig file's servo
        (``servo``), its natural frequency times ``plant_servo_scale`` (1: the controller's model is
        exact; 0.9 / 1.1: the plant's servo 10 % off the model the feed-forward compensates)."""
        from mcss_drivers.fake.faults import FakeRigOptions

        scale = val.positive(plant_servo_scale, "plant_servo_scale")
        card = FakeRigOptions(servo_natural_frequency_radps=scale * rig.servo_natural_frequency_radps,
                              servo_damping_ratio=rig.servo_damping_ratio)
        return cls(command_law=command_law, card=card, **kw)

    def servo_for(self, rig: RigConfig):
        """The servo model the commands compensate: ``servo_model``, or the rig file's servo."""
        from mcss_control.coordination.interpolation import ServoModel

        if self.servo_model is not None:
            return self.servo_model
        return ServoModel(rig.servo_natural_frequency_radps, rig.servo_damping_ratio)

    def __post_init__(self) -> None:
        from mcss_control.coordination.online import OnlineParams
        from mcss_drivers.fake.faults import FakeRigOptions

        defaults = None
        for name in ("setpoint_period_s", "command_rate_hz", "max_joint_speed_radps", "device_tick_s"):
            if getattr(self, name) is None:
                defaults = defaults or _graph_defaults()
                object.__setattr__(self, name, defaults[name])
            object.__setattr__(self, name, val.positive(getattr(self, name), f"CommandPath.{name}"))
        steps = self.device_tick_s / 1e-3
        if abs(steps - round(steps)) > 1e-6:
            raise ValueError(f"CommandPath.device_tick_s: must be a whole number of 1 ms physics steps, got "
                             f"{self.device_tick_s!r}")
        if self.online is None:
            object.__setattr__(self, "online", OnlineParams())
        if not isinstance(self.online, OnlineParams):
            raise ValueError(f"CommandPath.online: expected OnlineParams, got {type(self.online).__name__}")
        if self.card is None:
            object.__setattr__(self, "card", FakeRigOptions())
        if not isinstance(self.card, FakeRigOptions):
            raise ValueError(f"CommandPath.card: expected FakeRigOptions, got {type(self.card).__name__}")
        if self.card.servo_order != 2:
            raise ValueError("CommandPath.card.servo_order: the MuJoCo plant's servos are second order")
        val.one_of(self.command_law, "CommandPath.command_law", COMMAND_LAWS)
        if self.servo_model is not None:
            from mcss_control.coordination.interpolation import ServoModel

            if not isinstance(self.servo_model, ServoModel):
                raise ValueError(f"CommandPath.servo_model: expected ServoModel, got {type(self.servo_model).__name__}")

    def describe(self, rig: Optional[RigConfig] = None) -> str:
        law = "straight lines" if self.command_law == "linear" else "C2 spline"
        if self.command_law == "spline" and (self.servo_model is not None or rig is not None):
            m = self.servo_for(rig)
            law += f" + feed-forward of a servo at ω_n {m.natural_frequency_radps:g} rad/s, ζ {m.damping_ratio:g}"
        return (f"setpoints every {self.setpoint_period_s:g} s, commands at {self.command_rate_hz:g} Hz ({law}), "
                f"speed cap {self.max_joint_speed_radps:g} rad/s, device tick {self.device_tick_s * 1e3:g} ms, "
                f"plant servo ω_n {self.card.servo_natural_frequency_radps:g} rad/s")


# -- the replay -------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ReplayTrace:
    """What the plant did, every device tick: ``t_s`` (J,) replay time (plan time − t_s[0]; 0 = the
    settled start), ``object_m`` / ``attachment_m`` (J, 3), ``ends_m`` (J, n, 3), ``quat_wxyz`` (J, 4),
    ``tilt_rad`` (J,), ``tensions_n`` (J, n) (row j > 0: the mean over the tick ending at t_s[j]; row 0 the
    start's), ``tensions_step_min_n`` (J, n) the least force of each cable at any physics step of the
    tick, the ``mode``, the ``path`` (servo mode), ``commands_sent`` and ``commands_refused`` (by the
    driver's checks), ``hold_s``."""

    mode: str
    t_s: np.ndarray
    object_m: np.ndarray
    attachment_m: np.ndarray
    ends_m: np.ndarray
    quat_wxyz: np.ndarray
    tilt_rad: np.ndarray
    tensions_n: np.ndarray
    hold_s: float
    tick_s: float
    physics_step_s: float
    path: Optional[CommandPath] = None
    commands_sent: int = 0
    commands_refused: int = 0
    setpoint_t_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tensions_step_min_n: Optional[np.ndarray] = None
    setpoint_joints_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))

    @property
    def pose_t_s(self) -> np.ndarray:
        """The times the recorded positions and orientations stand for: MuJoCo's positions after a
        physics step are those at its start (``mj_step`` integrates after computing them), so row j > 0
        is one physics step before its tick's end."""
        t = self.t_s - self.physics_step_s
        t[0] = 0.0
        return t

    @property
    def tension_t_s(self) -> np.ndarray:
        """The times the recorded forces stand for: the start, then each tick's midpoint (the forces,
        like the positions, at the start of each physics step)."""
        t = self.t_s - 0.5 * self.tick_s - 0.5 * self.physics_step_s
        t[0] = 0.0
        return t


class _Recorder:
    def __init__(self, n_ticks: int, n: int, plant):
        self.plant = plant
        self.obj = np.empty((n_ticks + 1, 3))
        self.att = np.empty((n_ticks + 1, 3))
        self.ends = np.empty((n_ticks + 1, n, 3))
        self.quat = np.empty((n_ticks + 1, 4))
        self.tens = np.empty((n_ticks + 1, n))
        self.tens_min = np.empty((n_ticks + 1, n))
        self.j = 0

    def add(self, ps) -> None:
        j = self.j
        self.obj[j], self.att[j], self.ends[j] = ps.object_m, ps.attachment_m, ps.ends_m
        self.quat[j], self.tens[j] = ps.object_quat_wxyz, ps.tensions.tensions_n
        self.tens_min[j] = self.plant.force_min_n
        self.j += 1


def _make_plant(rig: RigConfig, q0: np.ndarray, card) -> Any:
    from mcss_drivers.fake.mujoco_plant import MujocoPlant

    return MujocoPlant(rig, q0, natural_frequency_radps=card.servo_natural_frequency_radps,
                       damping_ratio=card.servo_damping_ratio, max_accel_radps2=card.card_max_accel_radps2)


def _run_servo(plant, rig: RigConfig, sp_t: np.ndarray, sp_q: np.ndarray, path: CommandPath, n_ticks: int,
               rec: _Recorder) -> Tuple[int, int]:
    """The servo mode's loop (module docstring): setpoints, the coordinator's interpolated commands and
    speeds, the driver's checks and cap, the cards, the plant at the device tick."""
    from mcss_control.coordination.interpolation import SPLINE_LOOKAHEAD, CommandInterpolator, SplineCommandLaw
    from mcss_control.coordination.online import max_joint_speeds
    from mcss_drivers.driver_core.motion_card import MotionCardDriverCore
    from mcss_drivers.fake.motion_card import FakeMotionCard
    from mcss_drivers.protocol import JointCommand

    n = rig.n_robots
    lim = np.asarray(rig.joint_limits_rad, dtype=float)
    card_opt = path.card
    rng = np.random.default_rng(0)  # the cards draw only for injected faults (none here)
    cards = [FakeMotionCard(k, lim[k], sp_q[0][k], rng, servo_order=2,
                            natural_frequency_radps=card_opt.servo_natural_frequency_radps,
                            damping_ratio=card_opt.servo_damping_ratio, max_speed_radps=card_opt.card_max_speed_radps,
                            max_accel_radps2=card_opt.card_max_accel_radps2) for k in range(n)]
    drivers = [MotionCardDriverCore(k + 1, lim[k], path.max_joint_speed_radps) for k in range(n)]
    tick, cmd_period = path.device_tick_s, 1.0 / path.command_rate_hz
    spline = path.command_law == "spline"
    if spline:  # every setpoint reaches the law SPLINE_LOOKAHEAD periods or more before its time
        law = SplineCommandLaw(path.setpoint_period_s, path.servo_for(rig), lead_s=0.5 * cmd_period)
        for t_k, q_k in zip(sp_t, sp_q):
            law.push(float(t_k), q_k)
    else:
        interp = CommandInterpolator()
    q_solution = sp_q[0].copy()  # the coordinator's previous solution: seeded with the (start) joints
    speeds = np.zeros((n, 3))
    sent = refused = 0
    eps = 1e-9
    next_sp, next_cmd = 1, 0.0

    def send(t: float) -> None:
        nonlocal sent, refused
        q = law.command(t, lim) if spline else interp.target(t)
        for k in range(n):
            out = drivers[k].check_command(q[k], speeds[k])
            if out.accepted:
                cards[k].apply_command(JointCommand(out.angles_rad, out.speeds_radps))
                sent += 1
            else:
                refused += 1

    for i in range(n_ticks):
        t = i * tick
        while next_sp < len(sp_t) and sp_t[next_sp] <= t + eps:  # a setpoint: a new segment, sent at once
            dt = float(sp_t[next_sp] - sp_t[next_sp - 1])
            q_new = sp_q[next_sp]
            speeds = max_joint_speeds(q_new - q_solution, dt, path.online)
            if not spline:  # straight from the previous solution to this one over Δt, sent at once
                interp.start(q_solution, q_new, float(sp_t[next_sp]), dt)
                send(t)
            q_solution = q_new
            next_sp += 1
        if next_cmd <= t + eps:  # the 50 Hz command ticker, while a segment plays
            while next_cmd <= t + eps:
                next_cmd += cmd_period
            if spline:
                # the spline's commands until it has come to rest on the last setpoint
                if t <= sp_t[-1] + (SPLINE_LOOKAHEAD + 1) * path.setpoint_period_s:
                    send(t)
            elif interp.active:
                send(t)
                if next_sp >= len(sp_t) and interp.finished(t):
                    interp.stop()  # the last target is sent: the cards hold it
        ps = plant.advance_servos(np.stack([c.target_rad for c in cards]),
                                  np.stack([c.speed_limits_radps for c in cards]), tick)
        rec.add(ps)
    return sent, refused


def _run_ideal(plant, motion: PlanMotion, tick_s: float, n_ticks: int, rec: _Recorder) -> None:
    """The ideal-ends loop: the clamped C2 spline of the plan's joints (base joints unwrapped) every
    physics step, then held. A base joint the unwrapped plan turns beyond ±π has its stop lifted in
    this plant's model (only the ends are prescribed; the stop would push the arm off them)."""
    from scipy.interpolate import CubicSpline

    h = plant.timestep_s
    per_tick = int(round(tick_s / h))
    t_rel = motion.t_s - motion.t_s[0]
    K, n = motion.joints_rad.shape[:2]
    joints = base_unwrapped(motion.joints_rad)
    for k in np.nonzero(np.any(np.abs(joints[..., 0]) > math.pi, axis=0))[0]:
        plant.model.jnt_limited[plant.model.joint(f"r{k}_j1").id] = 0
    spline = CubicSpline(t_rel, joints.reshape(K, -1), bc_type="clamped")
    rows = np.arange(n_ticks * per_tick) * h
    inside = rows <= t_rel[-1]
    q = np.broadcast_to(joints[-1].reshape(1, -1), (len(rows), 3 * n)).copy()
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    q[inside], qd[inside], qdd[inside] = spline(rows[inside]), spline(rows[inside], 1), spline(rows[inside], 2)
    q, qd, qdd = (a.reshape(len(rows), n, 3) for a in (q, qd, qdd))
    for i in range(n_ticks):
        s = slice(i * per_tick, (i + 1) * per_tick)
        rec.add(plant.advance_prescribed(q[s], qd[s], qdd[s]))


def replay(motion: PlanMotion, rig: RigConfig, mode: str = "servo", *, hold_s: float = HOLD_S,
           path: Optional[CommandPath] = None) -> ReplayTrace:
    """Run ``motion`` (checked against ``rig`` by :func:`check_rig`) through the MuJoCo plant in ``mode``
    (one of :data:`MODES`, module docstring), holding the last command ``hold_s`` after the plan's end.
    ``path``: the command path's settings (servo mode; the tick for both; default the graph's)."""
    from mcss_control.coordination.preview import resample_at_period

    if not isinstance(motion, PlanMotion):
        raise ValueError(f"motion: expected PlanMotion, got {type(motion).__name__}")
    val.one_of(mode, "mode", MODES)
    hold = val.positive(hold_s, "hold_s")
    path = CommandPath() if path is None else path
    if not isinstance(path, CommandPath):
        raise ValueError(f"path: expected CommandPath, got {type(path).__name__}")
    check_rig(motion, rig)
    check_continuity(motion, path, free_base=mode == "ideal-ends")
    tick = path.device_tick_s
    n_ticks = int(math.ceil((motion.duration_s + hold) / tick - 1e-9))
    q0 = motion.joints_rad[0]
    plant = _make_plant(rig, q0, path.card)
    rec = _Recorder(n_ticks, rig.n_robots, plant)
    rec.add(plant.state)
    sent = refused = 0
    sp_t, sp_q = resample_at_period(motion.t_s - motion.t_s[0], motion.joints_rad, path.setpoint_period_s)
    if mode == "servo":
        sent, refused = _run_servo(plant, rig, sp_t, sp_q, path, n_ticks, rec)
    else:
        _run_ideal(plant, motion, tick, n_ticks, rec)
    tilt = np.array([tilt_rad(q) for q in rec.quat])
    return ReplayTrace(mode=mode, t_s=np.arange(n_ticks + 1) * tick, object_m=rec.obj, attachment_m=rec.att,
                       ends_m=rec.ends, quat_wxyz=rec.quat, tilt_rad=tilt, tensions_n=rec.tens,
                       tensions_step_min_n=rec.tens_min, hold_s=hold,
                       tick_s=tick, physics_step_s=plant.timestep_s, path=path if mode == "servo" else None,
                       commands_sent=sent, commands_refused=refused, setpoint_t_s=sp_t, setpoint_joints_rad=sp_q)
