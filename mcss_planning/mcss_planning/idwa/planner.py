"""IDWA: the improved dynamic window approach, Eqs. 16–19 (spec §6), as a trajectory generator plus
independent critics (the nav2 DWB pattern); one decision of the planner (§6.5).

Pipeline of one decision (every Δt), see :meth:`IdwaPlanner.decide`:

1. **Trajectory generator** (:func:`~mcss_planning.idwa.window.velocity_window`,
   :func:`~mcss_planning.idwa.rollout.rollout`). The payload is a holonomic point (§6.1); each candidate
   velocity is held over the horizon, p(t + jΔt) = p(t) + jΔt·v. The candidates are the n_v³ grid over
   V_s ∩ V_d (Eq. 16), with the proximity-scaled speed limit v_max,eff (§6.2 improvement). Each
   candidate's trajectory is checked against the static obstacles and the *predicted* moving obstacles at
   the same future times (time-indexed, §6.3 D(v)), which gives dist(v) for V_a.
2. **Critics** (:mod:`mcss_planning.idwa.critics`: heading, velocity, static and dynamic clearance):
   each returns a raw score per candidate; Υ normalises each over the admissible set (x̂ = x / Σ x);
   G = ι·Â + β·cos Δη·B̂ + τ·Ĉ + γ·D̂ (Eq. 17); v* = argmax G. Every critic's raw, scaled and weighted
   score is kept in the :class:`~mcss_planning.idwa.decision.Decision` (for the ROS ``~/evaluation`` topic).
3. **Local target** (:func:`~mcss_planning.idwa.target.select_local_target`, Eqs. 18–19) on the rolling
   window, refreshed every cycle E by the executor (§6.5, :mod:`mcss_planning.executor`), and the stuck
   escape (:func:`~mcss_planning.idwa.target.escape_target`).

Median ≈ 1.5 ms per decision for 343 candidates, 12 static + 2 moving obstacles
(``benchmarks/bench_idwa.py``).

Further [DESIGN CHOICE]s (all documented where they are made): v = 0 is a grid point (not a 344th
candidate); candidates whose horizon segment leaves Ω are discarded with the Eq. 7 violators; d_min of
v_max,eff is the clearance to the nearest static *or* detected moving obstacle; when no candidate is
admissible the least-bad one (largest minimum clearance over the horizon) is returned, flagged
``feasible=False``.

Pure numpy; no ROS imports. [DESIGN CHOICE]s are keyword options/fields with the spec defaults.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np

from mcss_core.validation import vector3

from mcss_planning.tracking import PredictedObstacles

from .clearance import point_clearances
from .critics import CriticContext, DynamicClearanceCritic, HeadingCritic, StaticClearanceCritic, VelocityCritic
from .decision import Decision, make_decision
from .global_path import GlobalPath
from .params import IdwaParams
from .rollout import rollout_core, rollout_parts
from .target import LocalTarget, escape_target, select_local_target
from .window import VelocityWindow, proximity_speed_limit, velocity_window, window_axes, window_from_axes
from .world import LocalWorld

__all__ = ["MODE_TRACK", "MODE_AVOID", "MODE_REJOIN", "IdwaPlanner", "decision_inputs"]

MODE_TRACK = "TRACK"
MODE_AVOID = "AVOID"
MODE_REJOIN = "REJOIN"


def decision_inputs(position_m, velocity_mps, target_m, predicted: Optional[PredictedObstacles], *,
                    target_field: str = "target_m"):
    """(p, v, target, predicted) of one window-planner decision: three finite 3-vectors (any shape of
    3 numbers) and the predicted obstacles (none when ``predicted`` is None)."""
    pred = PredictedObstacles.empty() if predicted is None else predicted
    return (vector3(np.reshape(position_m, 3), "position_m"), vector3(np.reshape(velocity_mps, 3), "velocity_mps"),
            vector3(np.reshape(target_m, 3), target_field), pred)


@dataclass(frozen=True, eq=False)
class IdwaPlanner:
    """IDWA on a :class:`LocalWorld` with :class:`IdwaParams` (spec §6). Stateless: the mode machine and
    the tracker live in the executor; :meth:`decide` is a pure function of its arguments."""

    world: LocalWorld
    params: IdwaParams = field(default_factory=IdwaParams)

    def critics(self, closing: bool) -> Tuple[Tuple[object, float], ...]:
        """The four critics with their Eq. 17 weights; while a detected obstacle is closing,
        γ ← w_dynamic_closing and ι loses the difference (§6.3 DESIGN CHOICE)."""
        pr = self.params
        w_h, w_d = pr.w_heading, pr.w_dynamic
        if closing and pr.closing_boost:
            w_h, w_d = pr.w_heading - (pr.w_dynamic_closing - pr.w_dynamic), pr.w_dynamic_closing
        return ((HeadingCritic(), w_h), (VelocityCritic(smoothness=pr.smoothness), pr.w_velocity),
                (StaticClearanceCritic(), pr.w_static), (DynamicClearanceCritic(), w_d))

    def nearest_clearance(self, position_m, t_s: float, predicted: PredictedObstacles) -> float:
        """d_min of §6.2: current clearance to the nearest static or detected moving obstacle."""
        w = self.world
        p = np.asarray(position_m, dtype=float).reshape(1, 3)
        d = math.inf
        if w.static.n_obstacles:
            d = float(point_clearances(p, w.static.centers_m[None], w.static_kernel, w.collision_mode,
                                       w.safety_margin_m).min())
        if predicted.n_obstacles:
            d = min(d, float(point_clearances(p, predicted.centers_at([t_s]), w.kernel_obstacles(predicted.obstacles),
                                              w.collision_mode, w.safety_margin_m).min()))
        return d

    def is_closing(self, position_m, velocity_mps, t_s: float, predicted: PredictedObstacles) -> bool:
        """A detected obstacle is closing: (p − p_obs)·(v − v_obs) < 0 (§6.3)."""
        if predicted.n_obstacles == 0:
            return False
        c = predicted.centers_at([t_s])[0]
        rel_p = np.asarray(position_m, dtype=float)[None] - c
        rel_v = np.asarray(velocity_mps, dtype=float)[None] - predicted.velocities_mps
        return bool(np.any(np.einsum("ij,ij->i", rel_p, rel_v) < 0.0))

    def speed_limit(self, d_min_m: float) -> float:
        """v_max,eff for the clearance d_min (§6.2; v_max when ``proximity_scaling`` is off)."""
        pr = self.params
        return (proximity_speed_limit(pr.v_max_mps, d_min_m, pr.d_cap_m, pr.proximity_floor)
                if pr.proximity_scaling else pr.v_max_mps)

    def window(self, velocity_mps, d_min_m: float = math.inf) -> VelocityWindow:
        pr = self.params
        v_eff = self.speed_limit(d_min_m)
        return velocity_window(velocity_mps, dt_w_s=pr.dt_s, a_max_mps2=pr.a_max_mps2, v_max_mps=pr.v_max_mps,
                               n_v=pr.n_v, v_max_eff_mps=v_eff)

    def decide(self, position_m, velocity_mps, t_s: float, target_m,
               predicted: Optional[PredictedObstacles] = None) -> Decision:
        """One IDWA velocity decision (Eqs. 16–17) toward the local target ``target_m``.

        Window box → one point-clearance call at p and along the window-centre path (gives d_min for
        v_max,eff and the pruning bounds) → norm mask → rollout kernel → critics → argmax G.
        """
        pr = self.params
        w = self.world
        p, v, target, pred = decision_inputs(position_m, velocity_mps, target_m, predicted)
        t = float(t_s)
        dv = pr.a_max_mps2 * pr.dt_s
        axes, ib = window_axes(v, dv, pr.v_max_mps, pr.n_v)
        steps, scene, clear, rho = rollout_parts(w, p, t, axes, pred, pr.dt_s, pr.n_stop, with_start=True)
        d_min = float(clear[0].min()) if clear.shape[1] else math.inf                # clear: (J_s + 1, n)
        win = window_from_axes(axes, ib, v, dv, pr.v_max_mps, self.speed_limit(d_min))
        ro = rollout_core(w, p, t, win, scene, clear[1:], rho, steps, pr.n_horizon, pr.d_cap_m)
        closing = self.is_closing(p, v, t, pred)
        ctx = CriticContext(p, v, target, win, ro, pr.horizon_s, pr.d_cap_m, pr.a_max_mps2)
        return make_decision(self.critics(closing), ctx, t, closing=closing, d_min_m=d_min)

    def local_target(self, position_m, t_s: float, path: GlobalPath, s_min_m: float,
                     predicted: Optional[PredictedObstacles] = None) -> LocalTarget:
        pred = PredictedObstacles.empty() if predicted is None else predicted
        return select_local_target(self.world, position_m, t_s, path, s_min_m, pred, self.params)

    def escape_target(self, position_m, t_s: float, path: GlobalPath, s_min_m: float,
                      predicted: Optional[PredictedObstacles] = None) -> LocalTarget:
        pred = PredictedObstacles.empty() if predicted is None else predicted
        return escape_target(self.world, position_m, t_s, path, s_min_m, pred, self.params)

    def path_collision_predicted(self, positions_m, times_s, predicted: PredictedObstacles) -> Tuple[bool, float]:
        """Eq. 7 check of predicted payload positions (K, 3) at times (K,) against the predicted moving
        obstacles (§6.5 collision prediction): (violated anywhere, min clearance)."""
        if predicted.n_obstacles == 0:
            return False, math.inf
        c = self.world.dynamic_clearance(positions_m, times_s, predicted)
        m = float(np.min(c))
        return m < 0.0, m
