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

Parts: :mod:`.plan` (reading and checking the plan), :mod:`.run` (the command path, the plant, the trace),
:mod:`.figures` (the figures, issue 17's criteria, the plot).
"""
from __future__ import annotations

from .figures import CRITERIA, LAG_MIN_SPEED_MPS, MIN_AXIS_SPAN_M, ReplayFigures, plot_replay, replay_figures
from .plan import (GEOMETRY_TOLERANCE_M, PlanMotion, base_unwrapped, check_continuity, check_rig, load_plan_result,
                   plan_motion_from_document)
from .run import COMMAND_LAWS, HOLD_S, MODES, CommandPath, ReplayTrace, replay

__all__ = ["PlanMotion", "CommandPath", "ReplayTrace", "ReplayFigures", "MODES", "COMMAND_LAWS", "CRITERIA",
           "HOLD_S", "MIN_AXIS_SPAN_M", "LAG_MIN_SPEED_MPS", "GEOMETRY_TOLERANCE_M", "plan_motion_from_document",
           "load_plan_result", "check_rig", "check_continuity", "base_unwrapped", "replay", "replay_figures",
           "plot_replay"]
