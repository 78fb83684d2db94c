"""IDWA parameters (spec §6.1 table; §6.2–§6.5 design choices) and the step counts of a window planner.

:class:`IdwaParams` holds every number of the IDWA pipeline with the paper-simulation defaults
(:meth:`IdwaParams.lab` for the laboratory rig, §1.3). :func:`horizon_steps` / :func:`stop_steps` and
the :class:`WindowPlannerParams` base (replace, n_horizon, n_stop) are shared with the DWA baseline
(:mod:`mcss_planning.dwa`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from mcss_core.validation import boolean, integer, non_negative, number, positive

from mcss_planning.param_checks import check_fields, check_whole_steps

__all__ = ["IdwaParams", "WindowPlannerParams", "horizon_steps", "stop_steps"]


def horizon_steps(horizon_s: float, dt_s: float) -> int:
    """Prediction steps J = T_p / Δt of a window planner."""
    return int(round(horizon_s / dt_s))


def stop_steps(horizon_s: float, dt_s: float, v_max_mps: float, a_max_mps2: float) -> int:
    """Steps checked for the stopping constraint V_a: max(J, ceil(v_max / (a_max·Δt)))."""
    return max(horizon_steps(horizon_s, dt_s), int(math.ceil(v_max_mps / (a_max_mps2 * dt_s) - 1e-9)))


class WindowPlannerParams:
    """What the parameter sets of the window planners (IDWA, DWA) derive from their fields ``dt_s``,
    ``horizon_s``, ``v_max_mps`` and ``a_max_mps2`` (a base of frozen dataclasses)."""

    def replace(self, **changes):
        return replace(self, **changes)

    @property
    def n_horizon(self) -> int:
        """Prediction steps J = T_p / Δt (15)."""
        return horizon_steps(self.horizon_s, self.dt_s)

    @property
    def n_stop(self) -> int:
        """Steps checked for V_a: max(J, ceil(v_max / (a_max·Δt))) — a stop from v_max fits in them."""
        return stop_steps(self.horizon_s, self.dt_s, self.v_max_mps, self.a_max_mps2)


@dataclass(frozen=True)
class IdwaParams(WindowPlannerParams):
    """IDWA parameters (spec §6.1 table, defaults of the paper simulation; :meth:`lab` for §1.3).

    Spec §6.1: ``dt_s`` Δt, ``cycle_s`` E, ``horizon_s`` T_p, ``v_max_mps``, ``a_max_mps2``, ``n_v``,
    ``window_radius_m`` R_W (PAPER constraint 0 < E·v_max < R_W, checked), ``n_rho`` N_ρ,
    ``sensing_radius_m`` R_sense (used for the tracker when the executor builds it), ``d_cap_m``,
    weights ``w_heading`` ι, ``w_velocity`` β, ``w_static`` τ, ``w_dynamic`` γ, ``goal_tolerance_m`` ε_goal.
    §4.3: ``v_nom_mps``. §6.3: ``w_dynamic_closing`` (γ while a detected obstacle is closing, the extra
    weight taken from ι) [DESIGN CHOICE 0.35]. §6.4: ``lookahead_ratio`` (ℓ_look = 0.8·R_W),
    ``kappa_o`` κ_o, ``d_infl_m``. §6.5: ``join_tolerance_m`` ε_join.

    Other [DESIGN CHOICE]s:

    * ``proximity_floor`` 0.4: v_max,eff = v_max·(floor + (1 − floor)·min(1, d_min/d_cap)) (§6.2);
      ``proximity_scaling`` switches it off.
    * ``smoothness`` (cos Δη factor on B), ``closing_boost`` (γ boost) switches.
    * ``segment_spacing_m`` 0.05: sample spacing of the window-segment clearance in g1 (§3.2 sampling).
    * stuck escape (§6.5 extension, see :func:`escape_target`): ``stuck_cycles`` k = 6 cycles without
      ``stuck_progress_m`` = 0.05 m of progress in cost-to-go while the selected velocity approaches the
      target slower than ``stuck_speed_mps`` = 0.02 m/s triggers an escape sub-goal held for
      ``escape_hold_cycles`` = 2 cycles; ``stuck_fail_cycles`` = 40 cycles (20 s) without progress ends
      the run with reason 'stuck'.
    * ``time_limit_factor`` 3: t_max = 3·L_path/v_nom (§6.5).
    * ``prediction_cycles`` 2: the §6.5 collision prediction along Γ covers [E_0, E_0 + prediction_cycles·E]
      (spec: 2E); longer look-aheads give IDWA more time against fast obstacles (option).
    """

    dt_s: float = 0.1
    cycle_s: float = 0.5
    horizon_s: float = 1.5
    v_max_mps: float = 0.5
    a_max_mps2: float = 0.5
    n_v: int = 7
    window_radius_m: float = 1.0
    n_rho: int = 64
    sensing_radius_m: float = 2.0
    d_cap_m: float = 1.0
    w_heading: float = 0.4
    w_velocity: float = 0.2
    w_static: float = 0.2
    w_dynamic: float = 0.2
    w_dynamic_closing: float = 0.35
    goal_tolerance_m: float = 0.05
    join_tolerance_m: float = 0.05
    v_nom_mps: float = 0.3
    lookahead_ratio: float = 0.8
    kappa_o: float = 10.0
    d_infl_m: float = 0.3
    proximity_floor: float = 0.4
    proximity_scaling: bool = True
    smoothness: bool = True
    closing_boost: bool = True
    segment_spacing_m: float = 0.05
    stuck_cycles: int = 6
    stuck_progress_m: float = 0.05
    stuck_speed_mps: float = 0.02
    escape_hold_cycles: int = 2
    stuck_fail_cycles: int = 40
    time_limit_factor: float = 3.0
    prediction_cycles: int = 2

    def __post_init__(self) -> None:
        check_fields(self, ("dt_s", "cycle_s", "horizon_s", "v_max_mps", "a_max_mps2", "window_radius_m",
                            "sensing_radius_m", "d_cap_m", "goal_tolerance_m", "join_tolerance_m", "v_nom_mps",
                            "lookahead_ratio", "d_infl_m", "segment_spacing_m", "stuck_progress_m",
                            "stuck_speed_mps", "time_limit_factor"), positive)
        check_fields(self, ("w_heading", "w_velocity", "w_static", "w_dynamic", "w_dynamic_closing", "kappa_o"),
                     non_negative)
        check_fields(self, ("proximity_floor",), number, gt=0.0, le=1.0)
        check_fields(self, ("n_v",), integer, ge=2)
        check_fields(self, ("n_rho",), integer, ge=4)
        check_fields(self, ("stuck_cycles", "escape_hold_cycles", "stuck_fail_cycles", "prediction_cycles"),
                     integer, ge=1)
        check_fields(self, ("proximity_scaling", "smoothness", "closing_boost"), boolean)
        if self.w_heading + self.w_dynamic < self.w_dynamic_closing:
            raise ValueError("w_dynamic_closing: the boost takes its extra weight from w_heading, so it must be "
                             f"<= w_heading + w_dynamic = {self.w_heading + self.w_dynamic}, "
                             f"got {self.w_dynamic_closing}")
        check_whole_steps(self.horizon_s, self.dt_s, "horizon_s")
        check_whole_steps(self.cycle_s, self.dt_s, "cycle_s")
        delta = self.cycle_s * self.v_max_mps
        if not delta < self.window_radius_m:
            raise ValueError(f"window_radius_m: spec §6.1 requires 0 < E·v_max = {delta:g} < R_W, "
                             f"got R_W = {self.window_radius_m}")

    def slowed(self, scale: float) -> "IdwaParams":
        """The same planner with its time law run at ``scale`` (0 < scale ≤ 1) times the speed: the speeds
        (v_max, v_nom, the stuck detector's speed and progress per window) × scale, a_max × scale²
        (a path whose times are divided by scale). Used for a path the arms cannot follow faster."""
        s = number(scale, "scale", gt=0.0, le=1.0)
        if s == 1.0:
            return self
        return replace(self, v_max_mps=self.v_max_mps * s, v_nom_mps=self.v_nom_mps * s,
                       a_max_mps2=self.a_max_mps2 * s * s, stuck_speed_mps=self.stuck_speed_mps * s,
                       stuck_progress_m=self.stuck_progress_m * s)

    @classmethod
    def lab(cls, **overrides) -> "IdwaParams":
        """Laboratory rig defaults (spec §1.3/§6.1): v_max 0.15 m/s, a_max 0.2 m/s², R_W 0.25 m, R_sense
        0.5 m, ε_goal 0.005 m, v_nom 0.08 m/s. Lengths the spec gives no lab value for (d_cap, d_infl,
        ε_join, segment spacing, stuck thresholds) are scaled by R_W,lab / R_W = 0.25 [DESIGN CHOICE]."""
        k = 0.25
        kw = dict(v_max_mps=0.15, a_max_mps2=0.2, window_radius_m=0.25, sensing_radius_m=0.5,
                  goal_tolerance_m=0.005, v_nom_mps=0.08, d_cap_m=1.0 * k, d_infl_m=0.3 * k,
                  join_tolerance_m=0.05 * k, segment_spacing_m=0.05 * k, stuck_progress_m=0.05 * k,
                  stuck_speed_mps=0.02 * k)
        kw.update(overrides)
        return cls(**kw)

    @property
    def cycle_steps(self) -> int:
        return int(round(self.cycle_s / self.dt_s))

    @property
    def lookahead_m(self) -> float:
        """ℓ_look = 0.8·R_W (§6.4)."""
        return self.lookahead_ratio * self.window_radius_m

    @property
    def n_candidates(self) -> int:
        return self.n_v ** 3
