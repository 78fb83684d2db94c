"""Plain dynamic window approach baseline (Fox, Burgard & Thrun 1997), holonomic 3-D payload.

Spec §6 [RECONSTRUCTED base method]: G(v) = σ(α·heading(v) + β·dist(v) + γ·vel(v)), v* = argmax over the
dynamic window. The baseline has no global guidance beyond the goal q_e: no global path, no local target,
no TRACK/AVOID modes, no proximity-scaled window, no smoothness factor and no closing boost. It shares
IDWA's trajectory generator (:func:`mcss_planning.idwa.velocity_window` / rollout: V_s ∩ V_d ∩ V_a of
Eq. 16 with the same tracker-predicted moving obstacles and the same Eq. 7 discard), so that a comparison
isolates the evaluation and the global guidance.

Critics (each kept in the :class:`~mcss_planning.idwa.Decision` like IDWA's):

* heading (α): π − angle between v and (q_e − p_end(v)) (:class:`~mcss_planning.idwa.HeadingCritic`
  with the goal as target);
* clearance (β): min(d_cap, min over the horizon of the clearance to static and predicted moving
  obstacles) (:class:`ClearanceCritic`; Fox's "dist" term, as a clearance);
* velocity (γ): ‖v‖.

σ is the same sum normalisation over the admissible set as IDWA's Υ. [DESIGN CHOICE] weights
α : β : γ = 2 : 0.2 : 0.2 (the ratio Fox et al. report for their implementation).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from mcss_core.validation import integer, non_negative, positive

from mcss_planning.idwa import (CriticContext, Decision, HeadingCritic, IdwaParams, LocalWorld, VelocityCritic,
                                WindowPlannerParams, decision_inputs, make_decision, rollout, velocity_window)
from mcss_planning.param_checks import check_fields, check_whole_steps
from mcss_planning.tracking import PredictedObstacles

__all__ = ["DwaParams", "ClearanceCritic", "DwaPlanner", "dwa_decide"]


@dataclass(frozen=True)
class DwaParams(WindowPlannerParams):
    """DWA baseline parameters; dynamics and horizon as IDWA's §6.1 defaults (:meth:`from_idwa`)."""

    dt_s: float = 0.1
    horizon_s: float = 1.5
    v_max_mps: float = 0.5
    a_max_mps2: float = 0.5
    n_v: int = 7
    d_cap_m: float = 1.0
    w_heading: float = 2.0
    w_clearance: float = 0.2
    w_velocity: float = 0.2
    goal_tolerance_m: float = 0.05

    def __post_init__(self) -> None:
        check_fields(self, ("dt_s", "horizon_s", "v_max_mps", "a_max_mps2", "d_cap_m", "goal_tolerance_m"), positive)
        check_fields(self, ("w_heading", "w_clearance", "w_velocity"), non_negative)
        check_fields(self, ("n_v",), integer, ge=2)
        check_whole_steps(self.horizon_s, self.dt_s, "horizon_s")

    @classmethod
    def from_idwa(cls, params: IdwaParams, **overrides) -> "DwaParams":
        """Same Δt, T_p, v_max, a_max, n_v, d_cap and ε_goal as an IDWA parameter set."""
        kw = dict(dt_s=params.dt_s, horizon_s=params.horizon_s, v_max_mps=params.v_max_mps,
                  a_max_mps2=params.a_max_mps2, n_v=params.n_v, d_cap_m=params.d_cap_m,
                  goal_tolerance_m=params.goal_tolerance_m)
        kw.update(overrides)
        return cls(**kw)

    @classmethod
    def lab(cls, **overrides) -> "DwaParams":
        return cls.from_idwa(IdwaParams.lab(), **overrides)


@dataclass(frozen=True)
class ClearanceCritic:
    """Fox's dist term as a clearance: min(d_cap, min over the horizon of the clearance to the static and
    the predicted moving obstacles)."""

    name: str = "clearance"

    def score(self, ctx: CriticContext):
        ro = ctx.rollout
        c = np.minimum(ro.horizon_static().min(axis=1), ro.horizon_dynamic().min(axis=1))
        return np.minimum(ctx.d_cap_m, c), None


def dwa_decide(world: LocalWorld, position_m, velocity_mps, t_s: float, goal_m,
               predicted: Optional[PredictedObstacles], params: DwaParams) -> Decision:
    """One DWA decision toward the goal (no global path): IDWA's trajectory generator without the
    proximity limit (:func:`~mcss_planning.idwa.velocity_window` with v_max,eff = v_max, then
    :func:`~mcss_planning.idwa.rollout`)."""
    p, v, goal, pred = decision_inputs(position_m, velocity_mps, goal_m, predicted, target_field="goal_m")
    t = float(t_s)
    win = velocity_window(v, dt_w_s=params.dt_s, a_max_mps2=params.a_max_mps2, v_max_mps=params.v_max_mps,
                          n_v=params.n_v)
    ro = rollout(world, p, t, win, pred, dt_s=params.dt_s, n_horizon=params.n_horizon, n_stop=params.n_stop,
                 d_cap_m=params.d_cap_m)
    ctx = CriticContext(p, v, goal, win, ro, params.horizon_s, params.d_cap_m, params.a_max_mps2)
    critics = ((HeadingCritic(), params.w_heading), (ClearanceCritic(), params.w_clearance),
               (VelocityCritic(smoothness=False), params.w_velocity))
    return make_decision(critics, ctx, t)


@dataclass(frozen=True, eq=False)
class DwaPlanner:
    """Convenience wrapper: :func:`dwa_decide` on a fixed world and parameter set."""

    world: LocalWorld
    params: DwaParams = DwaParams()

    def decide(self, position_m, velocity_mps, t_s: float, goal_m,
               predicted: Optional[PredictedObstacles] = None) -> Decision:
        return dwa_decide(self.world, position_m, velocity_mps, t_s, goal_m, predicted, self.params)
