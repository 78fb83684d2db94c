"""`mcss replay RESULT.json`: a plan result run open loop through the MuJoCo plant (issue 16, point 5).

The plan (``mcss.plan_result/1``, written by ``mcss plan``) carries the payload centre ``object.position_m``
at its time stamps ``object.t_s`` and, in its robots part, each robot's ``end_m`` and ``joints_rad`` and the
planned cable tensions ``tensions_n`` at the same samples (spec §8, :mod:`mcss_control.robots_result`).
:func:`load_plan_result` reads and checks it, :func:`check_rig` checks it against a rig, :func:`replay`
runs it through :class:`mcss_drivers.fake.mujoco_plant.MujocoPlant` (built with the fake rig's servo
model, :class:`~mcss_drivers.fake.faults.FakeRigOptions`) from the plan's first joints, the payload hanging
at rest there, and :func:`replay_figures` compares what the payload did with what was planned. No
feedback: nothing measured changes a command. Pure: no ROS import.

Modes
-----
* ``servo`` (default): the arms get the commands of the graph's command path and the plant's servos follow them
  at the device tick (``advance_servos`` every :attr:`CommandPath.device_tick_s`, the fake rig's
  ``physics_rate_hz``), so the servo lag counts. The command path, with the graph's own pieces:

  1. Setpoints: the plan's joints resampled every ``dt_s`` (the local planner's control period, 0.1 s)
     from the first sample, linear between samples and the last held
     (:func:`mcss_control.coordination.preview.resample_at_period`, as the mission's preview sees a path);
     setpoint k reaches the coordinator at t_k of plan time.
  2. The command law between setpoints (``CommandPath.command_law``):

     * ``spline`` (default; issue 17, points 3 and 4):
       :class:`~mcss_control.coordination.interpolation.SplineCommandLaw`, a C² spline through the
       time-stamped setpoints (which reach it at least ``SPLINE_LOOKAHEAD`` = 3 periods ahead of their
       time), commanded at ``command_rate_hz`` (50 Hz) as the servo's feed-forward
       q + (2ζ/ω_n) q̇ + q̈/ω_n² of the rig file's servo (``servo:``; ``CommandPath.servo_model`` or
       ``--plant-servo-scale`` set the plant's servo apart from that model), evaluated half a command
       period ahead (the card holds each command until the next) and clipped to the joint limits.
       The graph's coordinator node does not run this law yet (issue 17 is open): it still sends
     * ``linear``: at setpoint k the joint targets run on the straight line from the previous
       setpoint's joints to this one's over Δt
       (:class:`~mcss_control.coordination.interpolation.CommandInterpolator`), sent at once and then at
       ``command_rate_hz`` until the segment's end, so the commanded target trails the plan by one
       setpoint period, and the servo trails that by 2ζ/ω_n × the speed.

     The max joint speeds sent with every command of a segment are
     :func:`~mcss_control.coordination.online.max_joint_speeds` of the joint step (``speed_margin`` ·
     |Δφ|/Δt, at least ``min_speed_radps``).
  3. The motion-card driver (:class:`mcss_drivers.driver_core.motion_card.MotionCardDriverCore`): its
     checks, and every speed capped at ``max_joint_speed_radps`` (0.5 rad/s; with the default floor of
     0.5 rad/s every command carries exactly 0.5 rad/s); a command it refuses is not sent.
  4. The emulated card (:class:`mcss_drivers.fake.motion_card.FakeMotionCard`): its target clipped to the
     joint limits, its speed limit min(commanded, the card's own), handed to the plant as the fake rig
     does. A command takes effect at the device tick at or after its time.

  What differs from the graph, and why it cannot be reproduced offline: (a) the graph's joint targets
  are solved online per setpoint by :class:`~mcss_control.coordination.online.OnlineCoordinator`
  (least tension variance with continuity from the measured joints), not the plan's offline §8.4 ends;
  the replay sends the plan's joints, so it replays the plan, not a run of the graph; the speed rule is
  applied to the plan's joint steps. (b) The graph's setpoints come from the local planner's IDWA
  (its own time law along the global path, detours around moving obstacles, a braking HOLD at the end),
  and the mission slows a path whose previewed joint speeds exceed ``joint_speed_use`` of the cap; the
  replay keeps the plan's time law as written (:attr:`ReplayFigures.plan_joint_speed_max_radps` says
  how far it asks beyond the cap). (c) Timing: here the setpoints, the 50 Hz command ticks and the
  device ticks are aligned and lossless; on the graph the command ticker's phase is arbitrary, the
  setpoints jitter, and a command reaches the card a transport latency and up to one device tick late.
  (d) The graph starts from the fake rig's own initial formation (``initial_joints_for`` the
  scenario's start) and seeds the coordinator with the measured joints; the replay starts the plant at
  the plan's first joints. (e) At the end the local planner sends a HOLD setpoint that the coordinator
  solves once more (a last small adjustment of the formation); the replay holds the last target.
* ``ideal-ends``: the ends follow the plan exactly: the joints on a C2 cubic spline through the plan's
  samples (``scipy.interpolate.CubicSpline``, clamped: zero joint speed at the first and last sample,
  as every plan starts and ends at rest), its first and second derivatives as the joint velocities and
  accelerations, every 1 ms physics step (``MujocoPlant.advance_prescribed``, ten steps a device tick).
  What remains is the payload's own dynamics: its swing about the attachment and the cables. The base
  joints turn freely here: `mcss plan`'s IK angles wrap φ1 through ±π (a 2π jump between samples, the
  end itself moving smoothly), so φ1 is unwrapped (:func:`base_unwrapped`) and, where that takes it
  beyond ±π, the base joint's stop is lifted in the replay's plant.

Before anything runs, :func:`check_continuity` refuses a plan whose setpoints step a joint beyond the
coordinator's step guard (a branch flip; in servo mode also a wrap of φ1 through ±π, which the
emulated arms, their base joints stopped at ±π like the graph's, cannot follow).

After the plan's last sample the last command is held (``ideal-ends``: the last joints, at rest) for
``hold_s`` (5 s).

Figures (:class:`ReplayFigures`), time-aligned with the plan: the achieved state, recorded every device
tick, is interpolated linearly to the plan's sample times (cable forces, which the plant reports as
their mean over a tick, at the tick's midpoint), plan time t_s[0] being the replay's 0. MuJoCo's
positions after a physics step are those at its start, so a recorded pose stands for one 1 ms step
before its tick's end (:attr:`ReplayTrace.pose_t_s`; at 0.3 m/s a 1 ms slip is 0.3 mm of "lag").

* Fitting degree per axis (the paper's, spec §10): R² = 1 − SS_res / SS_tot with SS_res = Σ_k (c_k − H_k)²
  and SS_tot = Σ_k (H_k − mean H)² over the plan's samples, H the planned and c the achieved centre
  coordinate, in %; None for an axis along which the planned centre spans less than
  :data:`MIN_AXIS_SPAN_M` (no motion to fit: R² would divide by ~0).
* Centre error ‖c_k − H_k‖: max and RMS over the samples (mm); ``lag_max_mm``: the largest component of
  (c_k − H_k) − (c_0 − H_0) against the planned direction of motion (behind the plan along the path,
  the start offset taken out: the lag the motion makes; samples where the plan moves slower than
  :data:`LAG_MIN_SPEED_MPS` are left out). With ideal ends it is the payload's lag behind its
  attachment, d·sin θ under an acceleration a with θ = atan(a/g) (spec §15.2).
* ``tilt_max_deg``: the largest angle between the payload's axis and the vertical
  (``mcss_core.geometry.tilt_rad`` of its orientation) over the whole replay, the hold included.
* ``residual_swing_mm``: over the ``hold_s`` after the plan's last sample, the largest distance of the
  centre from its mean over that window (a max deviation, not a peak-to-peak: about half of it).
* Tension error: 100 |T_achieved − T_planned| / T_planned per cable and sample where a planned tension
  exists (finite and > 0): max and median (%); None without planned tensions.
* ``slack_s``: time (device ticks) during which some cable's force, its mean over the tick, is exactly
  0 (slack the whole tick; the plant's cables never push); ``below_tmin_s``: some cable below the rig's
  T_min. Both over the whole replay.
* Also: the start offset (the settled payload's centre vs the plan's first), the largest robot-end and
  attachment-point errors vs the plan, and the achieved tension range.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from mcss_core import kinematics as kin
from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.geometry import tilt_rad
from mcss_planning.results import SCHEMA as PLAN_SCHEMA

__all__ = ["PlanMotion", "CommandPath", "ReplayTrace", "ReplayFigures", "MODES", "COMMAND_LAWS", "CRITERIA",
           "HOLD_S", "MIN_AXIS_SPAN_M",
           "LAG_MIN_SPEED_MPS", "GEOMETRY_TOLERANCE_M", "plan_motion_from_document", "load_plan_result",
           "check_rig", "check_continuity", "base_unwrapped", "replay", "replay_figures", "plot_replay"]

MODES = ("servo", "ideal-ends")
#: issue 17's figures for a replay (:meth:`ReplayFigures.failed_criteria`): centre error at every plan
#: sample, R² on every axis the planned centre spans more than ``motion_axis_span_m``, the residual swing
#: (tilt in the hold), the window-averaged cable forces within ``tension_tolerance_pct`` of the plan or
#: ``tension_tolerance_weight_pct`` of the weight, whichever is larger, no slack at any physics step
CRITERIA = {"centre_error_max_mm": 5.0, "fitting_degree_min_pct": 99.5, "motion_axis_span_m": 0.05,
            "residual_swing_max_deg": 0.5, "tension_tolerance_pct": 5.0, "tension_tolerance_weight_pct": 1.0}
#: the coordinator's command laws between setpoints: the C² spline with the servo's feed-forward
#: (:class:`~mcss_control.coordination.interpolation.SplineCommandLaw`, issue 17) or the straight line
COMMAND_LAWS = ("spline", "linear")
HOLD_S = 5.0  # s; the last command held after the plan's end (the residual swing's window)
MIN_AXIS_SPAN_M = 1e-3  # m; an axis the planned centre spans less than this has no fitting degree
LAG_MIN_SPEED_MPS = 1e-3  # m/s; the lag is measured where the plan moves at least this fast
GEOMETRY_TOLERANCE_M = 1e-3  # m; plan vs rig: FK of the joints vs the ends, cable lengths
JOINT_LIMIT_TOLERANCE_RAD = 1e-5  # the plan's joints are rounded to 1e-6 rad


# -- the plan --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PlanMotion:
    """The parts of a plan result the replay uses: sample times ``t_s`` (K,) s (strictly increasing), the
    planned centre ``object_m`` (K, 3), robot ends ``ends_m`` (K, n, 3), joints ``joints_rad`` (K, n, 3),
    planned tensions ``tensions_n`` (K, n) N (NaN where none was planned), the rig and scenario names
    and ``source`` (the file, for messages); ``attachment_m`` (K, 3) the planned attachment points of a
    plan made with the motion law (``motion.attachment_m``), None for a quasi-static plan."""

    t_s: np.ndarray
    object_m: np.ndarray
    ends_m: np.ndarray
    joints_rad: np.ndarray
    tensions_n: np.ndarray
    rig_name: str
    scenario: str
    source: str = "plan result"
    attachment_m: Optional[np.ndarray] = None

    def attachments_m(self, offset_m) -> np.ndarray:
        """The planned attachment point per sample (K, 3): the motion law's (the payload tilted ahead of
        its centre) where the plan has one, else the centre + the lumped offset ``offset_m``."""
        if self.attachment_m is not None:
            return self.attachment_m
        return self.object_m + np.asarray(offset_m, dtype=float)

    @property
    def n_robots(self) -> int:
        return int(self.joints_rad.shape[1])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def has_tensions(self) -> bool:
        return bool(np.any(np.isfinite(self.tensions_n) & (self.tensions_n > 0.0)))


def _field_array(value: Any, field_name: str, shape, *, finite: bool = True) -> np.ndarray:
    """``value`` as a float array of ``shape`` (None entries match any size); a ValueError naming the
    field, without the value (a plan's arrays are long)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field_name}: expected a numeric array of shape "
                         f"({', '.join('K' if s is None else str(s) for s in shape)})") from None
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        raise ValueError(f"{field_name}: expected shape ({', '.join('K' if s is None else str(s) for s in shape)}),"
                         f" got {a.shape}")
    if finite and not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{field_name}[{', '.join(str(int(i)) for i in bad)}]: must be finite")
    return a


def plan_motion_from_document(doc: Any, source: str = "plan result") -> PlanMotion:
    """The :class:`PlanMotion` of a parsed ``mcss.plan_result/1`` document; ValueError naming the problem
    (prefixed by ``source``): not a plan result, no payload path, no robots part, a malformed field."""
    if not isinstance(doc, dict) or "schema" not in doc:
        raise ValueError(f"{source}: not a plan result (no 'schema' key; `mcss plan` writes {PLAN_SCHEMA})")
    if doc["schema"] != PLAN_SCHEMA:
        raise ValueError(f"{source}: not a plan result (schema {doc['schema']!r}, expected {PLAN_SCHEMA!r})")
    # the robots part's samples: the motion law's shaped motion where the plan has one, else the planner's
    part = "motion" if isinstance(doc.get("motion"), dict) else "object"
    obj = doc.get(part)
    if not isinstance(obj, dict) or not obj.get("t_s"):
        raise ValueError(f"{source}: the plan result has no payload path ({part}.t_s empty: the planning failed)")
    robots = doc.get("robots")
    if not robots:
        raise ValueError(f"{source}: the plan result has no robots part (planned with --no-robots, or the "
                         f"coordination failed): no joint trajectories to replay")
    if not isinstance(robots, list) or not all(isinstance(r, dict) for r in robots):
        raise ValueError(f"{source}: robots: expected a list of {{end_m, joints_rad}} objects")
    try:
        t = _field_array(obj["t_s"], f"{part}.t_s", (None,))
        K = len(t)
        if K < 2:
            raise ValueError(f"{part}.t_s: a motion needs at least two samples")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError(f"{part}.t_s: must be strictly increasing")
        H = _field_array(obj.get("position_m"), f"{part}.position_m", (K, 3))
        ends, joints = [], []
        for k, r in enumerate(robots):
            for key in ("end_m", "joints_rad"):
                if key not in r:
                    raise ValueError(f"robots[{k}].{key}: missing")
            for key, out in (("end_m", ends), ("joints_rad", joints)):
                a = _field_array(r[key], f"robots[{k}].{key}", (K, 3), finite=False)
                if not np.all(np.isfinite(a)):
                    i = int(np.argmax(~np.all(np.isfinite(a), axis=1)))
                    raise ValueError(f"robots[{k}].{key}[{i}]: null (no joints for robot {k + 1} at t = "
                                     f"{t[i]:.2f} s: the coordination found no IK there): nothing to replay")
                out.append(a)
        n = len(robots)
        raw_t = doc.get("tensions_n")
        if raw_t is None:
            T = np.full((K, n), np.nan)
        else:
            T = _field_array(raw_t, "tensions_n", (K, n), finite=False)  # null where none was planned
        att = None
        if part == "motion":
            att = _field_array(obj.get("attachment_m"), "motion.attachment_m", (K, 3))
        rig_name = doc.get("rig")
        if not isinstance(rig_name, str) or not rig_name:
            raise ValueError("rig: expected the rig's name")
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return PlanMotion(t_s=t, object_m=H, ends_m=np.stack(ends, axis=1), joints_rad=np.stack(joints, axis=1),
                      tensions_n=T, rig_name=rig_name, scenario=str(doc.get("scenario", "")), source=source,
                      attachment_m=att)


def load_plan_result(path) -> PlanMotion:
    """Read and check the plan result at ``path`` (:func:`plan_motion_from_document`); a missing or
    unreadable file, or one that is not JSON, is a ValueError naming it."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: no such file" if not p.exists() else f"{p}: not a file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{p}: cannot read it ({exc})") from None
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{p}: not a plan result (not JSON: {exc})") from None
    return plan_motion_from_document(doc, str(p))


def check_rig(motion: PlanMotion, rig: RigConfig) -> None:
    """ValueError ('rig mismatch: ...') unless ``rig`` is the plan's: same name and number of robots, the
    plan's joints inside the rig's limits, their forward kinematics on the plan's ends and every cable
    (end → planned attachment, :meth:`PlanMotion.attachments_m`) of the rig's length, within :data:`GEOMETRY_TOLERANCE_M`."""
    if not isinstance(rig, RigConfig):
        raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
    where = f"{motion.source}: rig mismatch"
    if rig.name != motion.rig_name:
        raise ValueError(f"{where}: the plan is for rig {motion.rig_name!r}, the rig given is {rig.name!r}")
    if rig.n_robots != motion.n_robots:
        raise ValueError(f"{where}: the plan has {motion.n_robots} robots, rig {rig.name!r} has {rig.n_robots}")
    q = motion.joints_rad
    lim = np.asarray(rig.joint_limits_rad, dtype=float)  # (n, 3, 2)
    out = (q < lim[None, ..., 0] - JOINT_LIMIT_TOLERANCE_RAD) | (q > lim[None, ..., 1] + JOINT_LIMIT_TOLERANCE_RAD)
    if np.any(out):
        i, k, j = (int(x) for x in np.argwhere(out)[0])
        raise ValueError(f"{where}: robot {k + 1} joint {j + 1} = {q[i, k, j]:.4f} rad at t = {motion.t_s[i]:.2f} s "
                         f"is outside rig {rig.name!r}'s limits {lim[k, j].tolist()}")
    fk = kin.forward_kinematics_rig(rig, q)
    err = np.linalg.norm(fk - motion.ends_m, axis=-1)
    if float(err.max()) > GEOMETRY_TOLERANCE_M:
        i, k = (int(x) for x in np.unravel_index(int(np.argmax(err)), err.shape))
        raise ValueError(f"{where}: on rig {rig.name!r} the plan's joints put robot {k + 1}'s end "
                         f"{err[i, k] * 1e3:.1f} mm from the plan's end_m (t = {motion.t_s[i]:.2f} s): other arms")
    offs = np.asarray(rig.attachment_offsets_m, dtype=float)
    if not np.allclose(offs, offs[0]):
        raise ValueError(f"{where}: rig {rig.name!r} has distributed attachments; the replay (the plant) "
                         f"supports the lumped attachment only")
    lengths = np.linalg.norm(motion.ends_m - motion.attachments_m(offs[0])[:, None, :], axis=-1)
    dev = np.abs(lengths - rig.cable.length_m)
    if float(dev.max()) > GEOMETRY_TOLERANCE_M:
        i, k = (int(x) for x in np.unravel_index(int(np.argmax(dev)), dev.shape))
        raise ValueError(f"{where}: cable {k + 1} of the plan is {lengths[i, k]:.4f} m long at t = "
                         f"{motion.t_s[i]:.2f} s; the cables of rig {rig.name!r} are {rig.cable.length_m:g} m")


def base_unwrapped(joints_rad: np.ndarray) -> np.ndarray:
    """``joints_rad`` (K, n, 3) with every base joint φ1 unwrapped along the samples (``numpy.unwrap``:
    a step beyond π taken as a turn through ±π, not back the long way), the other joints unchanged."""
    q = np.array(joints_rad, dtype=float)
    q[..., 0] = np.unwrap(q[..., 0], axis=0)
    return q


def check_continuity(motion: PlanMotion, path: Optional["CommandPath"] = None, *, free_base: bool = False) -> None:
    """ValueError unless every joint step of the plan's setpoints (the joints every ``dt_s``, see the
    module docstring) is within the coordinator's step guard (``max_joint_step_rad`` per 0.1 s of
    reference, :mod:`mcss_control.coordination.step_guard`): a larger step is a branch flip or a wrap of
    the base joint through ±π, which no arm with the base's ±π stop follows in one setpoint and the graph
    refuses as 'discontinuous' (the offline coordination of `mcss plan` lets φ1 wrap: its IK angles are
    taken modulo 2π). ``free_base``: the base joints turn freely (ideal ends), their wraps are no steps."""
    from mcss_control.coordination import step_guard as guard
    from mcss_control.coordination.preview import resample_at_period

    path = CommandPath() if path is None else path
    q = base_unwrapped(motion.joints_rad) if free_base else motion.joints_rad
    sp_t, sp_q = resample_at_period(motion.t_s - motion.t_s[0], q, path.setpoint_period_s)
    if len(sp_t) < 2:
        return
    dt = np.diff(sp_t)
    steps = np.abs(np.diff(sp_q, axis=0))
    limit = np.array([guard.step_limit_rad(path.online.max_joint_step_rad, x) for x in dt])
    bad = steps > limit[:, None, None]
    if np.any(bad):
        i, k, j = (int(x) for x in np.argwhere(bad)[0])
        t0 = float(motion.t_s[0])
        wrap = ""
        if j == 0 and steps[i, k, j] > math.pi and not free_base:
            wrap = (" (a wrap of the base joint through ±π; --ideal-ends replays it with the base joints "
                    "turning freely)")
        raise ValueError(f"{motion.source}: robot {k + 1} joint {j + 1} steps {steps[i, k, j]:.3f} rad between "
                         f"t = {t0 + sp_t[i]:.2f} and {t0 + sp_t[i + 1]:.2f} s, more than the coordinator's step "
                         f"guard ({limit[i]:.3f} rad per setpoint): no arm follows that and the graph refuses it as "
                         f"discontinuous; {int(np.count_nonzero(bad))} such step(s), nothing replayed{wrap}")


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
    interp = CommandInterpolator()
    law = SplineCommandLaw(path.setpoint_period_s, path.servo_for(rig), lead_s=0.5 * cmd_period)
    if spline:  # every setpoint reaches the law SPLINE_LOOKAHEAD periods or more before its time
        for t_k, q_k in zip(sp_t, sp_q):
            law.push(float(t_k), q_k)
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
            interp.start(q_solution, q_new, float(sp_t[next_sp]), dt)
            q_solution = q_new
            if not spline:
                send(t)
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


# -- the figures ------------------------------------------------------------------------------------------
def _interp_rows(t: np.ndarray, ts: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (J, ...) at times ``ts`` (J,) linearly interpolated at ``t`` (K,)."""
    flat = values.reshape(len(ts), -1)
    out = np.stack([np.interp(t, ts, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((len(t),) + values.shape[1:])


def _opt(x: Optional[float], digits: int) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else round(float(x), digits)


@dataclass(frozen=True)
class ReplayFigures:
    """The replay's figures (module docstring for their definitions); lengths in mm, angles in degrees,
    ``None`` where a figure does not exist (an axis without planned motion, no planned tensions)."""

    mode: str
    rig: str
    scenario: str
    duration_s: float
    hold_s: float
    n_samples: int
    fitting_degree_pct: Dict[str, Optional[float]]
    centre_error_max_mm: float
    centre_error_rms_mm: float
    lag_max_mm: Optional[float]
    tilt_max_deg: float
    residual_swing_mm: float
    tension_error_max_pct: Optional[float]
    tension_error_median_pct: Optional[float]
    slack_s: float
    below_tmin_s: float
    tension_min_n: float
    tension_max_n: float
    tension_min_limit_n: float
    start_offset_mm: float
    end_error_max_mm: float
    attachment_error_max_mm: float
    plan_joint_speed_max_radps: float
    commands_sent: int
    commands_refused: int
    command_path: Optional[str]
    residual_swing_deg: float = float("nan")
    tension_window_error_max_pct: Optional[float] = None
    tension_tolerance_ratio_max: Optional[float] = None
    tension_step_min_n: float = float("nan")
    motion_axes: Tuple[str, ...] = ()

    def to_dict(self) -> Dict[str, Any]:
        return dataclasses.asdict(self)

    def describe(self) -> List[str]:
        """The figures as the lines `mcss replay` prints."""
        def num(x, fmt):
            return "n/a" if x is None else format(x, fmt)

        how = ("servo: the graph's commands through the plant's servos" if self.mode == "servo"
               else "ideal ends: the ends exactly on the plan")
        lines = [f"mcss replay: {self.scenario} on {self.rig}, {how}; {self.duration_s:.2f} s of plan "
                 f"({self.n_samples} samples) + {self.hold_s:g} s hold"]
        if self.command_path:
            lines.append(f"  command path: {self.command_path}; {self.commands_sent} commands sent, "
                         f"{self.commands_refused} refused by the drivers; the plan asks joint speeds up to "
                         f"{self.plan_joint_speed_max_radps:.2f} rad/s")
        fd = self.fitting_degree_pct
        lines += [
            "  fitting degree R²: " + ", ".join(f"{a} " + ("n/a (no planned motion)" if fd[a] is None else
                                                          f"{fd[a]:.2f} %") for a in "xyz"),
            f"  centre error: max {self.centre_error_max_mm:.1f} mm, RMS {self.centre_error_rms_mm:.1f} mm; lag "
            f"behind the plan along the path (start offset out): max {num(self.lag_max_mm, '.2f')} mm; start offset "
            f"{self.start_offset_mm:.2f} mm",
            f"  tilt: max {self.tilt_max_deg:.3f}°",
            f"  residual swing in the {self.hold_s:g} s after the end: {self.residual_swing_mm:.2f} mm (max "
            f"deviation of the centre from its mean)",
            f"  tensions vs planned: error max {num(self.tension_error_max_pct, '.1f')} %, median "
            f"{num(self.tension_error_median_pct, '.1f')} %; achieved {self.tension_min_n:.1f}.."
            f"{self.tension_max_n:.1f} N",
            f"  slack: {self.slack_s:.2f} s with a cable at 0 N, {self.below_tmin_s:.2f} s below T_min "
            f"{self.tension_min_limit_n:g} N",
            f"  robot ends: max {self.end_error_max_mm:.1f} mm off the plan; attachment point max "
            f"{self.attachment_error_max_mm:.2f} mm",
            f"  issue 17: residual swing {self.residual_swing_deg:.3f}° (tilt in the hold); cable forces averaged "
            f"over each plan sample: error max {num(self.tension_window_error_max_pct, '.2f')} %, "
            f"{num(self.tension_tolerance_ratio_max, '.2f')} of the tolerance (5 % or 1 % of the weight); least "
            f"force at any physics step {self.tension_step_min_n:.2f} N",
            "  issue 17 criteria: " + ("all met" if not self.failed_criteria() else
                                       "NOT met: " + "; ".join(self.failed_criteria())),
        ]
        return lines

    def failed_criteria(self) -> List[str]:
        """The issue-17 figures this replay misses (empty: all met; :data:`CRITERIA`)."""
        out = []
        if self.centre_error_max_mm > CRITERIA["centre_error_max_mm"]:
            out.append(f"centre error {self.centre_error_max_mm:.2f} > {CRITERIA['centre_error_max_mm']:g} mm")
        for a in self.motion_axes:
            r2 = self.fitting_degree_pct.get(a)
            if r2 is None or r2 < CRITERIA["fitting_degree_min_pct"]:
                out.append(f"R² {a} {r2} < {CRITERIA['fitting_degree_min_pct']:g} %")
        if not self.residual_swing_deg <= CRITERIA["residual_swing_max_deg"]:
            out.append(f"residual swing {self.residual_swing_deg:.3f} > {CRITERIA['residual_swing_max_deg']:g}°")
        if self.tension_tolerance_ratio_max is None or self.tension_tolerance_ratio_max > 1.0:
            out.append(f"cable forces {self.tension_tolerance_ratio_max} of the tolerance")
        if not self.tension_step_min_n > 0.0:
            out.append(f"slack: a cable at {self.tension_step_min_n:.3f} N at some physics step")
        return out


def replay_figures(motion: PlanMotion, rig: RigConfig, trace: ReplayTrace) -> ReplayFigures:
    """The figures of ``trace`` against ``motion`` (module docstring)."""
    if not isinstance(trace, ReplayTrace):
        raise ValueError(f"trace: expected ReplayTrace, got {type(trace).__name__}")
    t = motion.t_s - motion.t_s[0]
    H = motion.object_m
    c = _interp_rows(t, trace.pose_t_s, trace.object_m)
    err = c - H
    # fitting degree per axis
    fd: Dict[str, Optional[float]] = {}
    for j, axis in enumerate("xyz"):
        span = float(np.ptp(H[:, j]))
        ss_tot = float(np.sum((H[:, j] - H[:, j].mean()) ** 2))
        fd[axis] = None if span < MIN_AXIS_SPAN_M else \
            round(100.0 * (1.0 - float(np.sum(err[:, j] ** 2)) / ss_tot), 3)
    dist = np.linalg.norm(err, axis=1)
    # the lag along the planned direction of motion
    v = np.gradient(H, t, axis=0)
    speed = np.linalg.norm(v, axis=1)
    moving = speed >= LAG_MIN_SPEED_MPS
    lag = None
    if np.any(moving):
        dyn = err[moving] - err[0]  # the motion's part: the start offset (the cables' static sag) taken out
        lag = float(np.max(-np.einsum("ij,ij->i", dyn, v[moving] / speed[moving, None]))) * 1e3
    # the residual swing over the hold
    after = trace.pose_t_s > t[-1] + 1e-9
    tail = trace.object_m[after]
    swing = float(np.linalg.norm(tail - tail.mean(axis=0), axis=1).max()) * 1e3 if len(tail) else float("nan")
    # tensions
    T_ach = _interp_rows(t, trace.tension_t_s, trace.tensions_n)
    T_plan = motion.tensions_n
    ok = np.isfinite(T_plan) & (T_plan > 0.0)
    e_max = e_med = None
    if np.any(ok):
        rel = 100.0 * np.abs(T_ach[ok] - T_plan[ok]) / T_plan[ok]
        e_max, e_med = float(rel.max()), float(np.median(rel))
    forces = trace.tensions_n[1:]
    tmin = float(rig.tension_limits_n[0])
    slack = float(np.count_nonzero(np.any(forces <= 0.0, axis=1))) * trace.tick_s
    below = float(np.count_nonzero(np.any(forces < tmin, axis=1))) * trace.tick_s
    # issue 17: the cable forces averaged over each plan sample's window (the tick means whose midpoints
    # fall within half a sample period of it) against the plan, with the tolerance
    dt_plan = float(np.median(np.diff(t))) if len(t) > 1 else trace.tick_s
    tt = trace.tension_t_s[1:]
    lo_i = np.searchsorted(tt, t - 0.5 * dt_plan, side="left")
    hi_i = np.searchsorted(tt, t + 0.5 * dt_plan, side="right")
    csum = np.concatenate([np.zeros((1, forces.shape[1])), np.cumsum(forces, axis=0)])
    cnt = np.maximum(hi_i - lo_i, 1)[:, None]
    T_win = (csum[hi_i] - csum[lo_i]) / cnt
    w_err = w_ratio = None
    if np.any(ok):
        weight = rig.object.mass_kg * rig.gravity_mps2
        dT = np.abs(T_win[ok] - T_plan[ok])
        w_err = float(np.max(100.0 * dT / T_plan[ok]))
        tol = np.maximum(CRITERIA["tension_tolerance_pct"] / 100.0 * T_plan[ok],
                         CRITERIA["tension_tolerance_weight_pct"] / 100.0 * weight)
        w_ratio = float(np.max(dT / tol))
    step_min = float(np.min(trace.tensions_step_min_n[1:])) if trace.tensions_step_min_n is not None \
        else float("nan")
    swing_deg = math.degrees(float(trace.tilt_rad[after].max())) if np.any(after) else float("nan")
    axes = tuple(a for j, a in enumerate("xyz") if float(np.ptp(H[:, j])) > CRITERIA["motion_axis_span_m"])
    ends = _interp_rows(t, trace.pose_t_s, trace.ends_m)
    att = _interp_rows(t, trace.pose_t_s, trace.attachment_m)
    offs = np.asarray(rig.attachment_offsets_m, dtype=float)[0]
    sp_dt = np.diff(trace.setpoint_t_s)  # the joint speeds the plan asks for, setpoint to setpoint
    plan_speed = float(np.max(np.abs(np.diff(trace.setpoint_joints_rad, axis=0)) / sp_dt[:, None, None]))
    return ReplayFigures(
        mode=trace.mode, rig=rig.name, scenario=motion.scenario, duration_s=round(motion.duration_s, 4),
        hold_s=trace.hold_s, n_samples=len(t), fitting_degree_pct=fd,
        centre_error_max_mm=round(float(dist.max()) * 1e3, 4),
        centre_error_rms_mm=round(float(np.sqrt(np.mean(dist ** 2))) * 1e3, 4),
        lag_max_mm=_opt(lag, 4), tilt_max_deg=round(math.degrees(float(trace.tilt_rad.max())), 4),
        residual_swing_mm=round(swing, 4), tension_error_max_pct=_opt(e_max, 3),
        tension_error_median_pct=_opt(e_med, 3), slack_s=round(slack, 3), below_tmin_s=round(below, 3),
        tension_min_n=round(float(forces.min()), 3), tension_max_n=round(float(forces.max()), 3),
        tension_min_limit_n=tmin, start_offset_mm=round(float(np.linalg.norm(trace.object_m[0] - H[0])) * 1e3, 4),
        end_error_max_mm=round(float(np.linalg.norm(ends - motion.ends_m, axis=-1).max()) * 1e3, 4),
        attachment_error_max_mm=round(float(np.linalg.norm(att - motion.attachments_m(offs), axis=1).max()) * 1e3, 4),
        plan_joint_speed_max_radps=round(plan_speed, 4), commands_sent=trace.commands_sent,
        commands_refused=trace.commands_refused,
        command_path=trace.path.describe(rig) if trace.path is not None else None,
        residual_swing_deg=round(swing_deg, 4), tension_window_error_max_pct=_opt(w_err, 3),
        tension_tolerance_ratio_max=_opt(w_ratio, 4), tension_step_min_n=round(step_min, 4), motion_axes=axes)


# -- the plot ---------------------------------------------------------------------------------------------
def plot_replay(motion: PlanMotion, trace: ReplayTrace, figures: ReplayFigures, out_path) -> Path:
    """Planned vs achieved: the path seen from above, the centre's coordinates, the cable tensions and
    the tilt over time (matplotlib, Agg backend); written to ``out_path`` (PNG), returned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_path)
    t = motion.t_s - motion.t_s[0]
    H = motion.object_m
    fig, ax = plt.subplots(2, 2, figsize=(13, 8.5))
    a = ax[0, 0]
    a.plot(H[:, 0], H[:, 1], "k--", lw=1.2, label="planned centre")
    a.plot(trace.object_m[:, 0], trace.object_m[:, 1], "C3", lw=1.0, label="achieved centre")
    a.plot(H[0, 0], H[0, 1], "ko", ms=4)
    a.set_xlabel("x (m)")
    a.set_ylabel("y (m)")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("path, from above")
    a.legend(fontsize=8)
    a = ax[0, 1]
    for j, axis in enumerate("xyz"):
        a.plot(t, H[:, j], f"C{j}--", lw=1.2, label=f"{axis} planned")
        a.plot(trace.pose_t_s, trace.object_m[:, j], f"C{j}", lw=0.9, label=f"{axis} achieved")
    a.axvline(t[-1], color="grey", lw=0.8, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("centre (m)")
    fd = figures.fitting_degree_pct
    a.set_title("centre; R² " + ", ".join(f"{k} {'n/a' if v is None else f'{v:.2f} %'}" for k, v in fd.items()))
    a.legend(fontsize=7, ncol=3)
    a = ax[1, 0]
    for k in range(motion.n_robots):
        a.plot(t, motion.tensions_n[:, k], f"C{k}--", lw=1.2, label=f"cable {k + 1} planned")
        a.plot(trace.tension_t_s, trace.tensions_n[:, k], f"C{k}", lw=0.7, label=f"cable {k + 1} achieved")
    a.axhline(figures.tension_min_limit_n, color="grey", lw=0.8, ls=":")
    a.axvline(t[-1], color="grey", lw=0.8, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("tension (N)")
    a.set_title(f"tensions; error max {figures.tension_error_max_pct} %, median {figures.tension_error_median_pct} %")
    a.legend(fontsize=7, ncol=2)
    a = ax[1, 1]
    a.plot(trace.pose_t_s, np.degrees(trace.tilt_rad), "C4", lw=0.9, label="tilt (deg)")
    err = np.linalg.norm(_interp_rows(t, trace.pose_t_s, trace.object_m) - H, axis=1) * 1e3
    b = a.twinx()
    b.plot(t, err, "C1", lw=0.9, label="centre error (mm)")
    a.axvline(t[-1], color="grey", lw=0.8, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("tilt (deg)", color="C4")
    b.set_ylabel("centre error (mm)", color="C1")
    a.set_title(f"tilt max {figures.tilt_max_deg:.2f}°, centre error max {figures.centre_error_max_mm:.1f} mm")
    fig.suptitle(f"mcss replay ({figures.mode}): {figures.scenario} on {figures.rig}")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
