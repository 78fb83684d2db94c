"""Online force–position coordination: one object setpoint → robot ends, joint targets, expected tensions.

The ``coordinator`` node's core (architecture §3); it sends the joint targets between setpoints through
:class:`.interpolation.CommandInterpolator`. Offline, :func:`mcss_control.coordination.coordinate`
optimises the robot-end trajectories of a whole executed payload trajectory (spec §8.4). Online the
payload reference comes one setpoint at a time from IDWA, which can deviate from the global path at any
moment, so the ends are solved per setpoint:

* Robot ends: the §2.5 / §8.3 nominal placement (least tension variance) with continuity to the previous
  ends, w_c Σ‖P_k − P_k^prev‖²/L² (spec §8.3 default w_c = 0.1), warm-started from the previous ends
  (``statics.place_anchors_problem``; one start, then the solver's multi-start if that fails).
  [DESIGN CHOICE: the §8.4 smoothing offsets need the whole trajectory and are not applied online;
  continuity comes from w_c and the warm start.]
* ``placement_load`` [DESIGN CHOICE, default 'static']: the placement balances the static load m·g only;
  'dynamic' uses m(v̇ − g) as §8.3 does offline. Online the reference acceleration is IDWA's Δv/Δt,
  which changes step-wise; a least-variance formation that follows it re-orients the whole formation
  (a 0.3 m/s² step tilts the load 1.7° and moves the ends by 14 cm on paper_sim), the arms then
  accelerate the payload and the tensions swing. The tensions are computed with the acceleration
  either way.
* Joints: closed-form IK, the valid branch nearest the previous joints (spec §2.2,
  ``kinematics.choose_branches``).
* Tensions: recomputed from equilibrium at the solved ends with the setpoint's acceleration
  (``statics.tensions``), never clamped; the solution is infeasible if any is outside [T_min, T_max].
* The placement keeps every joint ``joint_limit_margin_rad`` (default 0.05 rad) inside its limits
  [DESIGN CHOICE]: a formation on a joint limit leaves the warm-started solver no room, and the
  multi-start then lands on a distant formation. This includes the base joint's ±π: IK wraps φ1, and
  a formation crossing ±π would ask the arm for a full turn in one setpoint (seen on the graph: a
  6.275 rad step of robot 1's base joint, refused as discontinuous).
* The joint-step guard (:mod:`.step_guard`): a solution whose joints move more than
  ``max_joint_step_rad`` (default 0.35 rad) in one setpoint of 0.1 s is solved again with the
  continuity weight 100× heavier, and refused ('discontinuous', UNREACHABLE) if that still jumps.
* Tension level (spec §15.1): Var(T)/T̄² is blind to the level, so with continuity alone the formation
  keeps whatever spread it has and drifts (closed loop FakeRig + this coordinator, no ROS, the paper's
  path and back twice, ``mcss_control/benchmarks/bench_closed_loop.py``: 40 N -> 59 N at rest, and on
  the graph later goals ran at 65-106 N, where servo transients crossed T_max). The placement problem
  carries the rig's ``tension_target_n`` with the level term w_T (T̄ − T_ref)²/T_ref²
  (``level_weight``, default ``statics.DEFAULT_LEVEL_WEIGHT`` = 1 [DESIGN CHOICE]), so the formation's
  drop h is held at the target's while continuity still shapes the layout. Same bench, level_weight
  0 / 0.1 / 1 / 10: physical tensions in motion 35-60 / 28-57 / 34-51 / 28-60 N, at rest 59 / 40 / 40 /
  40 N, largest joint step 0.15 / 0.05 / 0.08 / 0.05 rad. (It replaced ``nominal_pull``, a pull toward a from-scratch
  formation: the level held in pure placement, but the whole formation changed shape while the servos
  lagged and the physical tensions swung down to -5 N.)
* Max joint speeds for the motion cards: ``speed_margin`` · |Δφ| / Δt per joint, at least
  ``min_speed_radps`` [DESIGN CHOICE, default 0.5 rad/s = the drivers' cap]; the motion-card driver caps
  them at its limit. The floor matters: a joint lags its target (servo), and a speed cap that falls with
  the target increments (a joint arriving at a limit margin) brakes the lagging joint abruptly; on the
  graph that swung a cable tension from 45 N to −43 N in 0.1 s.

An infeasible setpoint leaves the previous solution in place (the caller holds) and reports the
ErrorCode and the reason. Pure: numpy and the MCSS core only.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from mcss_core import kinematics as kin
from mcss_core import statics as st
from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.errors import ErrorCode

from . import step_guard as guard
from .joint_limits import JOINT_LIMIT_MARGIN_RAD, rig_within_margin

__all__ = ["OnlineParams", "SetpointSolution", "OnlineCoordinator", "max_joint_speeds"]


@dataclass(frozen=True)
class OnlineParams:
    """Online coordination settings (see the module docstring)."""

    continuity_weight: float = 0.1
    speed_margin: float = 1.5
    min_speed_radps: float = 0.5
    placement_load: str = "static"
    joint_limit_margin_rad: float = JOINT_LIMIT_MARGIN_RAD
    max_joint_step_rad: float = 0.35
    level_weight: float = st.DEFAULT_LEVEL_WEIGHT

    def __post_init__(self) -> None:
        val.one_of(self.placement_load, "placement_load", ("static", "dynamic"))
        for name, check in (("continuity_weight", val.non_negative), ("speed_margin", val.positive),
                            ("min_speed_radps", val.non_negative), ("joint_limit_margin_rad", val.non_negative),
                            ("max_joint_step_rad", val.positive), ("level_weight", val.non_negative)):
            object.__setattr__(self, name, check(getattr(self, name), name))


def max_joint_speeds(joint_steps_rad, dt_s: float, params: OnlineParams) -> np.ndarray:
    """The max joint speeds sent with a setpoint's commands (module docstring): ``speed_margin`` ·
    |Δφ| / Δt per joint, at least ``min_speed_radps`` (the motion-card driver then caps them). One
    definition: the coordinator's solutions and ``mcss replay``'s command path use it."""
    return np.maximum(params.speed_margin * np.abs(np.asarray(joint_steps_rad, dtype=float)) / float(dt_s),
                      params.min_speed_radps)


@dataclass(frozen=True, eq=False)
class SetpointSolution:
    """Result of one setpoint: ends (n,3) m, joints (n,3) rad, tensions (n,) N from equilibrium,
    max joint speeds (n,3) rad/s, feasibility with the ErrorCode and reason, solver wall time."""

    ends_m: np.ndarray
    joints_rad: np.ndarray
    tensions_n: np.ndarray
    max_speeds_radps: np.ndarray
    feasible: bool
    error_code: ErrorCode
    reason: str
    solve_time_s: float


class OnlineCoordinator:
    """Per-setpoint coordination with memory of the previous ends and joints (module docstring).

    Seed it with the measured joints (:meth:`seed_from_joints`) before the first :meth:`solve`, so the
    first setpoint continues from where the arms are."""

    def __init__(self, rig: RigConfig, params: Optional[OnlineParams] = None):
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected RigConfig, got {type(rig).__name__}")
        if rig.object.attachment != "lumped":
            raise ValueError("rig.object.attachment: online coordination supports the lumped attachment only")
        self.rig = rig
        self.params = OnlineParams() if params is None else params
        self._prob = st.anchor_problem_from_rig(rig_within_margin(rig, self.params.joint_limit_margin_rad),
                                                level_weight=self.params.level_weight)
        self.ends_m: Optional[np.ndarray] = None
        self.joints_rad: Optional[np.ndarray] = None

    @property
    def seeded(self) -> bool:
        return self.ends_m is not None

    def seed_from_joints(self, joints_rad) -> None:
        """Take the arms' measured joints (n,3) as the previous solution."""
        q = val.array(joints_rad, "joints_rad", (self.rig.n_robots, 3))
        self.joints_rad = q
        self.ends_m = kin.forward_kinematics_rig(self.rig, q)

    def _infeasible(self, code: ErrorCode, reason: str, ends, joints, tens, t0: float) -> SetpointSolution:
        n = self.rig.n_robots
        return SetpointSolution(np.asarray(ends, float), np.asarray(joints, float), np.asarray(tens, float),
                                np.zeros((n, 3)), False, code, reason, time.perf_counter() - t0)

    def solve(self, position_m, acceleration_mps2=(0.0, 0.0, 0.0), dt_s: float = 0.1,
              attachment_m=None) -> SetpointSolution:
        """Ends, joints and tensions for the payload at ``position_m`` with ``acceleration_mps2``, its
        attachment at ``attachment_m`` (default: the centre + the lumped offset; the motion law's puts
        it ahead of the centre). On success the solution becomes the previous one; on failure nothing
        changes."""
        t0 = time.perf_counter()
        n = self.rig.n_robots
        nan3 = np.full((n, 3), np.nan)
        try:
            H = val.vector3(position_m, "position_m")
            acc = val.vector3(acceleration_mps2, "acceleration_mps2")
            val.positive(dt_s, "dt_s")
            A = H + self.rig.attachment_offsets_m[0] if attachment_m is None else val.vector3(attachment_m,
                                                                                             "attachment_m")
        except ValueError as exc:
            return self._infeasible(ErrorCode.INVALID_GOAL, str(exc), nan3, nan3, np.full(n, np.nan), t0)
        if not self.seeded:
            return self._infeasible(ErrorCode.UNKNOWN, "not seeded: no measured joints yet", nan3, nan3,
                                    np.full(n, np.nan), t0)
        w_c = self.params.continuity_weight
        max_step = guard.step_limit_rad(self.params.max_joint_step_rad, dt_s)
        first = self._place(H, acc, w_c, t0, A)
        if isinstance(first, SetpointSolution):
            return first
        P, q, T, dq = first
        if guard.jumps(dq, max_step):
            # the warm start slid to another formation of the flat least-variance family: once more with
            # continuity 100x heavier before refusing (the tensions are checked the same way)
            again = self._place(H, acc, guard.retry_continuity_weight(w_c), t0, A)
            if isinstance(again, SetpointSolution) or guard.jumps(again[3], max_step):
                return self._infeasible(ErrorCode.UNREACHABLE, guard.refusal_reason(H, dq, max_step), P, q, T, t0)
            P, q, T, dq = again
        speeds = max_joint_speeds(dq, dt_s, self.params)
        self.ends_m, self.joints_rad = P, q
        return SetpointSolution(P, q, T, speeds, True, ErrorCode.NONE, "", time.perf_counter() - t0)

    def _place(self, H: np.ndarray, acc: np.ndarray, w_c: float, t0: float, A: np.ndarray):
        """Placement with continuity weight ``w_c`` from the previous ends, IK nearest the previous joints,
        tensions from equilibrium: (ends, joints, tensions, |Δφ|), or the infeasible SetpointSolution."""
        n = self.rig.n_robots
        nan3 = np.full((n, 3), np.nan)
        prev_e, prev_q = self.ends_m, self.joints_rad
        load_acc = acc if self.params.placement_load == "dynamic" else None
        pl = st.place_anchors_problem(self._prob, H, load_acc, w_c, previous_ends_m=prev_e, initial_ends_m=prev_e,
                                      multistart=False, attachments_m=A)
        if not bool(pl.feasible):
            pl = st.place_anchors_problem(self._prob, H, load_acc, w_c, previous_ends_m=prev_e,
                                          initial_ends_m=prev_e, multistart=True, attachments_m=A)
        P = np.asarray(pl.ends_m, dtype=float)
        if not bool(pl.feasible) or not np.all(np.isfinite(P)):
            reason = str(pl.reason)
            code = ErrorCode.UNREACHABLE if reason in ("unreachable", "reach", "joint_limits", "separation") \
                else ErrorCode.TENSION_INFEASIBLE
            return self._infeasible(code, f"no robot-end placement at {np.round(H, 4).tolist()}: {reason}", P,
                                    nan3, np.full(n, np.nan), t0)
        ik = kin.inverse_kinematics_rig(self.rig, P)
        choice = kin.choose_branches(kin.IKResult(ik.joints_rad[None], ik.valid[None], ik.in_shell[None],
                                                  ik.on_axis[None]), self.rig.joint_limits_rad,
                                     initial_joints_rad=prev_q)
        q = np.asarray(choice.joints_rad[0], dtype=float)
        tr = st.tensions(P, A, self.rig.object.mass_kg, self.rig.tension_limits_n, acc, self.rig.gravity_mps2)
        T = np.asarray(tr.tensions_n, dtype=float)
        if not np.all(choice.ok):
            return self._infeasible(ErrorCode.UNREACHABLE, "no IK branch within the joint limits", P, q, T, t0)
        if not bool(tr.feasible):
            return self._infeasible(ErrorCode.TENSION_INFEASIBLE, f"tensions {np.round(T, 3).tolist()} N: "
                                    f"{tr.reason}", P, q, T, t0)
        return P, q, T, np.abs(q - prev_q)

