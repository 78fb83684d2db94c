"""IDWA: the improved dynamic window approach, Eqs. 16–19 (spec §6), as a trajectory generator plus
independent critics (the nav2 DWB pattern).

Pipeline of one decision (every Δt), see :meth:`IdwaPlanner.decide`:

1. **Trajectory generator** (:func:`velocity_window`, :func:`rollout`). The payload is a holonomic point
   (§6.1); each candidate velocity is held over the horizon, p(t + jΔt) = p(t) + jΔt·v. The candidates are
   the n_v³ grid over V_s ∩ V_d (Eq. 16), with the proximity-scaled speed limit v_max,eff (§6.2
   improvement). Each candidate's trajectory is checked against the static obstacles and the *predicted*
   moving obstacles at the same future times (time-indexed, §6.3 D(v)), which gives dist(v) for V_a.
2. **Critics** (:class:`HeadingCritic`, :class:`VelocityCritic`, :class:`StaticClearanceCritic`,
   :class:`DynamicClearanceCritic`): each returns a raw score per candidate; Υ normalises each over the
   admissible set (x̂ = x / Σ x); G = ι·Â + β·cos Δη·B̂ + τ·Ĉ + γ·D̂ (Eq. 17); v* = argmax G. Every critic's
   raw, scaled and weighted score is kept in the :class:`Decision` (for the ROS ``~/evaluation`` topic).
3. **Local target** (:func:`select_local_target`, Eqs. 18–19) on the rolling window, refreshed every cycle
   E by the executor (§6.5, :mod:`mcss_planning.executor`), and the stuck escape
   (:func:`escape_target`).

Clearances use the payload's true shape (:func:`mcss_core.geometry.body_distances`, exact mode by
default, or the §3.2 'paper' bounding spheres) minus the rig's safety margin s_th: clearance < 0 ⇔ Eq. 7
violated. Only the payload is checked here; cables and robot ends are §8's job.

Vectorisation: the window is a tensor-product grid (n_v values per axis), so every per-axis offset of a
candidate's trajectory to an obstacle depends on one axis index only. The exact signed distance of the
Minkowski-summed solid (see ``geometry.signed_distance_core``) splits into a 2-D part (x, y indices) and an
interval part (z index), so the (n_v, n_v, n_v, horizon, obstacle) array is formed by a handful of
broadcast operations (:func:`_grid_clearances`; a test checks it against ``geometry.body_distances``).
Obstacles whose Lipschitz lower bound (clearance along the window-centre trajectory minus the window's
radius at that step) exceeds d_cap at every step are skipped (lossless: C and D are capped at d_cap, and an
obstacle beyond d_cap cannot cause an Eq. 7 violation). Median ≈ 1.5 ms per decision for 343 candidates,
12 static + 2 moving obstacles (``benchmarks/bench_idwa.py``).

Further [DESIGN CHOICE]s (all documented where they are made): v = 0 is a grid point (not a 344th
candidate); candidates whose horizon segment leaves Ω are discarded with the Eq. 7 violators; d_min of
v_max,eff is the clearance to the nearest static *or* detected moving obstacle; when no candidate is
admissible the least-bad one (largest minimum clearance over the horizon) is returned, flagged
``feasible=False``.

Pure numpy; no ROS imports. [DESIGN CHOICE]s are keyword options/fields with the spec defaults.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from mcss_core.collision import SystemGeometry
from mcss_core.config import Workspace
from mcss_core.geometry import Cuboid, Cylinder, ObstacleSet, Shape, Sphere, bounding_radius, body_distances

from mcss_planning.tracking import PredictedObstacles

__all__ = [
    "MODE_TRACK", "MODE_AVOID", "MODE_REJOIN", "IdwaParams", "GlobalPath", "LocalWorld", "VelocityWindow",
    "Rollout", "CriticContext", "CriticScore", "HeadingCritic", "VelocityCritic", "StaticClearanceCritic",
    "DynamicClearanceCritic", "Decision", "LocalTarget", "IdwaPlanner", "fibonacci_sphere",
    "velocity_window", "rollout", "score_candidates", "make_decision", "select_local_target",
    "escape_target", "proximity_speed_limit",
]

MODE_TRACK = "TRACK"
MODE_AVOID = "AVOID"
MODE_REJOIN = "REJOIN"
_MODES = ("exact", "paper")


# ---------------------------------------------------------------------------------------------------
# Parameters (spec §6.1 table; §6.2–§6.5 design choices)
# ---------------------------------------------------------------------------------------------------

def _check_number(value, name: str, *, gt: Optional[float] = None, ge: Optional[float] = None,
                  le: Optional[float] = None) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if gt is not None and not v > gt:
        raise ValueError(f"{name}: must be > {gt:g}, got {v!r}")
    if ge is not None and not v >= ge:
        raise ValueError(f"{name}: must be >= {ge:g}, got {v!r}")
    if le is not None and not v <= le:
        raise ValueError(f"{name}: must be <= {le:g}, got {v!r}")
    return v


def _check_int(value, name: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < lo:
        raise ValueError(f"{name}: expected an integer >= {lo}, got {value!r}")
    return int(value)


def horizon_steps(horizon_s: float, dt_s: float) -> int:
    """Prediction steps J = T_p / Δt of a window planner."""
    return int(round(horizon_s / dt_s))


def stop_steps(horizon_s: float, dt_s: float, v_max_mps: float, a_max_mps2: float) -> int:
    """Steps checked for the stopping constraint V_a: max(J, ceil(v_max / (a_max·Δt)))."""
    return max(horizon_steps(horizon_s, dt_s), int(math.ceil(v_max_mps / (a_max_mps2 * dt_s) - 1e-9)))


@dataclass(frozen=True)
class IdwaParams:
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
        positive = ("dt_s", "cycle_s", "horizon_s", "v_max_mps", "a_max_mps2", "window_radius_m",
                    "sensing_radius_m", "d_cap_m", "goal_tolerance_m", "join_tolerance_m", "v_nom_mps",
                    "lookahead_ratio", "d_infl_m", "segment_spacing_m", "stuck_progress_m",
                    "stuck_speed_mps", "time_limit_factor")
        for name in positive:
            object.__setattr__(self, name, _check_number(getattr(self, name), name, gt=0.0))
        for name in ("w_heading", "w_velocity", "w_static", "w_dynamic", "w_dynamic_closing", "kappa_o"):
            object.__setattr__(self, name, _check_number(getattr(self, name), name, ge=0.0))
        object.__setattr__(self, "proximity_floor",
                           _check_number(self.proximity_floor, "proximity_floor", gt=0.0, le=1.0))
        object.__setattr__(self, "n_v", _check_int(self.n_v, "n_v", 2))
        object.__setattr__(self, "n_rho", _check_int(self.n_rho, "n_rho", 4))
        for name in ("stuck_cycles", "escape_hold_cycles", "stuck_fail_cycles", "prediction_cycles"):
            object.__setattr__(self, name, _check_int(getattr(self, name), name, 1))
        for name in ("proximity_scaling", "smoothness", "closing_boost"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name}: expected a bool, got {getattr(self, name)!r}")
        if self.w_heading + self.w_dynamic < self.w_dynamic_closing:
            raise ValueError("w_dynamic_closing: the boost takes its extra weight from w_heading, so it must be "
                             f"<= w_heading + w_dynamic = {self.w_heading + self.w_dynamic}, "
                             f"got {self.w_dynamic_closing}")
        steps = self.horizon_s / self.dt_s
        if abs(steps - round(steps)) > 1e-6:
            raise ValueError(f"horizon_s: must be a whole number of dt_s steps, got {self.horizon_s} / {self.dt_s}")
        cyc = self.cycle_s / self.dt_s
        if abs(cyc - round(cyc)) > 1e-6:
            raise ValueError(f"cycle_s: must be a whole number of dt_s steps, got {self.cycle_s} / {self.dt_s}")
        delta = self.cycle_s * self.v_max_mps
        if not delta < self.window_radius_m:
            raise ValueError(f"window_radius_m: spec §6.1 requires 0 < E·v_max = {delta:g} < R_W, "
                             f"got R_W = {self.window_radius_m}")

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

    def replace(self, **changes) -> "IdwaParams":
        return replace(self, **changes)

    @property
    def n_horizon(self) -> int:
        """Prediction steps J = T_p / Δt (15)."""
        return horizon_steps(self.horizon_s, self.dt_s)

    @property
    def n_stop(self) -> int:
        """Steps checked for V_a: max(J, ceil(v_max / (a_max·Δt))) — a stop from v_max fits in them."""
        return stop_steps(self.horizon_s, self.dt_s, self.v_max_mps, self.a_max_mps2)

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


# ---------------------------------------------------------------------------------------------------
# Global path (arc-length parametrised polyline)
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class GlobalPath:
    """The global path Γ as a polyline with arc-length parametrisation (spec §6.4, §6.5).

    Consecutive duplicate points are removed; at least two distinct points are required.
    """

    points_m: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.points_m, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise ValueError(f"global_path_points: expected shape (M >= 2, 3), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("global_path_points: contains non-finite values")
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-12])
        p = p[keep].copy()
        if p.shape[0] < 2:
            raise ValueError("global_path_points: the path has zero length")
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        for name, arr in (("points_m", p), ("_seg", seg), ("_arc", arc)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def length_m(self) -> float:
        return float(self._arc[-1])

    @property
    def arc_lengths_m(self) -> np.ndarray:
        return self._arc

    @property
    def start_m(self) -> np.ndarray:
        return self.points_m[0]

    @property
    def end_m(self) -> np.ndarray:
        return self.points_m[-1]

    def point_at(self, s_m) -> np.ndarray:
        """Path point(s) at arc length(s) s (clipped to [0, L]): scalar -> (3,), (K,) -> (K, 3)."""
        s = np.clip(np.asarray(s_m, dtype=float), 0.0, self.length_m)
        flat = s.reshape(-1)
        out = np.stack([np.interp(flat, self._arc, self.points_m[:, k]) for k in range(3)], axis=-1)
        return out.reshape(s.shape + (3,))

    def tangent_at(self, s_m: float) -> np.ndarray:
        """Unit tangent of the segment containing arc length s (3,)."""
        s = float(np.clip(s_m, 0.0, self.length_m))
        i = int(np.clip(np.searchsorted(self._arc, s, side="right") - 1, 0, self._seg.size - 1))
        return (self.points_m[i + 1] - self.points_m[i]) / self._seg[i]

    def project(self, point_m, s_min_m: float = 0.0) -> Tuple[float, float]:
        """Closest point of the unpassed part s >= s_min: (s*, distance) (spec §6.4)."""
        q = np.asarray(point_m, dtype=float).reshape(3)
        s_min = float(np.clip(s_min_m, 0.0, self.length_m))
        a = self.points_m[:-1]
        d = self.points_m[1:] - a
        u = np.einsum("ij,ij->i", q - a, d) / (self._seg ** 2)
        u_lo = np.clip((s_min - self._arc[:-1]) / self._seg, 0.0, 1.0)
        valid = self._arc[1:] >= s_min - 1e-12
        u = np.clip(u, u_lo, 1.0)
        foot = a + u[:, None] * d
        dist = np.linalg.norm(q - foot, axis=1)
        dist = np.where(valid, dist, np.inf)
        i = int(np.argmin(dist))
        return float(self._arc[i] + u[i] * self._seg[i]), float(dist[i])

    def cost_to_go(self, point_m, s_min_m: float = 0.0) -> Tuple[float, float]:
        """(cost-to-go (L − s*) + ‖p − Γ(s*)‖, s*): the progress measure of the stuck detector."""
        s, dist = self.project(point_m, s_min_m)
        return (self.length_m - s) + dist, s


def fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors (Fibonacci lattice, spec §6.4) (n, 3)."""
    n = _check_int(n, "n", 1)
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * np.arange(n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


# ---------------------------------------------------------------------------------------------------
# The local world: static obstacles, workspace, payload body, collision model
# ---------------------------------------------------------------------------------------------------

def _body_parameters(body: Shape) -> Tuple[float, float, float, float, float]:
    """Minkowski parameters (hx, hy, r, hz, s) of a body centred at its geometric centre (the same
    decomposition as ``geometry._shape_parameters``; re-derived here because that helper is private)."""
    if isinstance(body, Sphere):
        return 0.0, 0.0, 0.0, 0.0, float(body.radius_m)
    if isinstance(body, Cylinder):
        return 0.0, 0.0, float(body.radius_m), 0.5 * float(body.height_m), 0.0
    if isinstance(body, Cuboid):
        c = np.asarray(body.size_m, dtype=float)
        return 0.5 * c[0], 0.5 * c[1], 0.0, 0.5 * c[2], 0.0
    raise ValueError(f"body: expected Sphere, Cylinder or Cuboid, got {type(body).__name__}")


@dataclass(frozen=True, eq=False)
class _KernelObstacles:
    """Per-obstacle arrays of the Minkowski sum obstacle ⊕ (−payload) used by :func:`_grid_clearances`."""

    hx: np.ndarray
    hy: np.ndarray
    r: np.ndarray
    hz: np.ndarray
    s: np.ndarray
    paper_radius: np.ndarray     # D_G + D_body (paper mode)

    def take(self, idx: np.ndarray) -> "_KernelObstacles":
        return _KernelObstacles(self.hx[idx], self.hy[idx], self.r[idx], self.hz[idx], self.s[idx],
                                self.paper_radius[idx])


@dataclass(frozen=True, eq=False)
class LocalWorld:
    """What IDWA knows a priori (spec §7 step 1): static obstacles, workspace Ω, payload body, collision
    model ('exact' default or 'paper', §3.2) and the safety margin s_th.

    Moving obstacles are not part of the world: IDWA sees them only through the tracker's
    :class:`~mcss_planning.tracking.PredictedObstacles`.
    """

    static: ObstacleSet
    workspace: Workspace
    body: Shape
    safety_margin_m: float
    collision_mode: str = "exact"
    cuboid_divisor: float = 2.0

    def __post_init__(self) -> None:
        if not isinstance(self.static, ObstacleSet) or self.static.is_batched:
            raise ValueError("static: expected an unbatched ObstacleSet")
        if not isinstance(self.workspace, Workspace):
            raise ValueError(f"workspace: expected a Workspace, got {type(self.workspace).__name__}")
        if self.collision_mode not in _MODES:
            raise ValueError(f"collision_mode: expected one of {_MODES}, got {self.collision_mode!r}")
        object.__setattr__(self, "safety_margin_m", _check_number(self.safety_margin_m, "safety_margin_m", ge=0.0))
        object.__setattr__(self, "cuboid_divisor", _check_number(self.cuboid_divisor, "cuboid_divisor", gt=0.0))
        bp = _body_parameters(self.body)
        object.__setattr__(self, "_body_params", bp)
        object.__setattr__(self, "_body_radius", bounding_radius(self.body, self.cuboid_divisor))
        object.__setattr__(self, "_static_kernel", self.kernel_obstacles(self.static))
        object.__setattr__(self, "_ws_lo", np.asarray(self.workspace.min_m, dtype=float))
        object.__setattr__(self, "_ws_hi", np.asarray(self.workspace.max_m, dtype=float))

    @classmethod
    def from_scenario(cls, scenario, collision_mode: str = "exact", cuboid_divisor: float = 2.0) -> "LocalWorld":
        """World of a :class:`mcss_core.config.Scenario`: its static obstacles, workspace and rig payload."""
        geom = SystemGeometry.from_rig(scenario.rig)
        return cls(ObstacleSet.from_shapes(scenario.static_obstacles), scenario.workspace, geom.object_body,
                   scenario.rig.safety_margin_m, collision_mode, cuboid_divisor)

    def kernel_obstacles(self, obstacles: ObstacleSet) -> _KernelObstacles:
        bhx, bhy, br, bhz, bs = self._body_params
        o = obstacles
        return _KernelObstacles(o.half_xy_m[:, 0] + bhx, o.half_xy_m[:, 1] + bhy, o.radius_xy_m + br,
                                o.half_z_m + bhz, o.rounding_m + bs,
                                o.bounding_radii(self.cuboid_divisor) + self._body_radius)

    def clearances(self, points, obstacles: ObstacleSet) -> np.ndarray:
        """Eq. 7 clearance of the payload centred at ``points`` (..., 3) to every obstacle (..., n):
        payload–obstacle distance (true shape, or bounding spheres in paper mode) − s_th."""
        return body_distances(points, self.body, obstacles, self.collision_mode, self.cuboid_divisor) \
            - self.safety_margin_m

    def static_clearance(self, points) -> np.ndarray:
        """Minimum Eq. 7 clearance to the static obstacles (...,); +inf without obstacles."""
        pts = np.asarray(points, dtype=float)
        if self.static.n_obstacles == 0:
            return np.full(pts.shape[:-1], np.inf)
        return self.clearances(pts, self.static).min(axis=-1)

    def dynamic_clearance(self, points, times_s, predicted: PredictedObstacles) -> np.ndarray:
        """Minimum clearance of points (K, 3) to the predicted moving obstacles at times (K,) -> (K,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        t = np.asarray(times_s, dtype=float).reshape(-1)
        if t.size != pts.shape[0]:
            raise ValueError(f"times_s: expected {pts.shape[0]} times, got {t.size}")
        if predicted.n_obstacles == 0:
            return np.full(pts.shape[0], np.inf)
        return self.clearances(pts, predicted.at_times(t)).min(axis=-1)

    def in_workspace(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        return np.all((pts >= self._ws_lo) & (pts <= self._ws_hi), axis=-1)


# ---------------------------------------------------------------------------------------------------
# Trajectory generator: velocity window (Eq. 16) and rollout
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class VelocityWindow:
    """Candidate velocities: the n_v³ tensor grid over V_s ∩ V_d (Eq. 16), flattened in C order.

    ``axis_values_mps`` (3, n_v); ``velocities_mps`` (N, 3) with N = n_v³; ``in_window`` (N,) the grid points
    inside the norm limit; ``brake_index`` the candidate closest to v = 0 (v = 0 itself when it is
    reachable in one step; otherwise the maximal per-axis deceleration), always in the window.
    """

    axis_values_mps: np.ndarray
    velocities_mps: np.ndarray
    in_window: np.ndarray
    brake_index: int
    v_max_eff_mps: float
    norm_limit_mps: float

    @property
    def n_v(self) -> int:
        return int(self.axis_values_mps.shape[1])


def _window_axes(v: np.ndarray, dv: float, vmax: float, n_v: int) -> Tuple[np.ndarray, np.ndarray]:
    """Per-axis grid values (3, n_v) of V_d ∩ V_s-box and the index of the braking value on each axis."""
    lo = np.maximum(v - dv, -vmax)
    hi = np.minimum(v + dv, vmax)
    bad = lo > hi                               # |v_c| beyond v_max + a·Δt (not reachable by a valid state)
    if bad.any():
        lo = np.where(bad, np.where(v > 0, v - dv, v + dv), lo)
        hi = np.where(bad, lo, hi)
    axes = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, n_v)[None, :]
    brake = np.clip(0.0, lo, hi)
    brake = np.where(np.abs(brake) <= 1e-12, 0.0, brake)           # float residue of v(t): v = 0 reachable
    ib = np.argmin(np.abs(axes - brake[:, None]), axis=1)
    axes[(0, 1, 2), ib] = brake
    return axes, ib


def _window_from_axes(axes: np.ndarray, ib: np.ndarray, v: np.ndarray, dv: float, vmax: float,
                      veff: float) -> VelocityWindow:
    n_v = axes.shape[1]
    vel = np.empty((n_v, n_v, n_v, 3))
    vel[..., 0] = axes[0][:, None, None]
    vel[..., 1] = axes[1][None, :, None]
    vel[..., 2] = axes[2][None, None, :]
    sq = axes * axes
    norm2 = (sq[0][:, None, None] + sq[1][None, :, None] + sq[2][None, None, :]).reshape(-1)
    limit = min(vmax, max(veff, math.sqrt(float(v @ v)) - dv))
    in_win = norm2 <= (limit + 1e-12) ** 2
    brake_index = int((ib[0] * n_v + ib[1]) * n_v + ib[2])
    in_win[brake_index] = True
    vel = vel.reshape(-1, 3)
    for arr in (axes, vel, in_win):
        arr.setflags(write=False)
    return VelocityWindow(axes, vel, in_win, brake_index, veff, limit)


def velocity_window(v_now, *, dt_w_s: float, a_max_mps2: float, v_max_mps: float, n_v: int,
                    v_max_eff_mps: Optional[float] = None) -> VelocityWindow:
    """V_s ∩ V_d of Eq. 16 on an n_v³ grid (spec §6.2).

    Per axis the grid spans [v_c − a_max·Δt_w, v_c + a_max·Δt_w] ∩ [−v_max, v_max] (V_d ∩ the per-axis part of
    V_s) with n_v evenly spaced values; the value nearest to clip(0, lo, hi) is replaced by it, so the grid
    holds v = 0 whenever it is reachable ("plus v = 0", [DESIGN CHOICE]: included in the grid instead of an
    extra 344th candidate) and otherwise the maximal-braking corner. Norm part of V_s:
    ‖v‖ <= min(v_max, max(v_max,eff, ‖v(t)‖ − a_max·Δt_w)): the proximity limit v_max,eff (§6.2) never asks
    for more than one step's deceleration [DESIGN CHOICE]. The braking candidate is always kept.
    """
    v = np.asarray(v_now, dtype=float).reshape(3)
    if not np.all(np.isfinite(v)):
        raise ValueError("v_now: contains non-finite values")
    dv = float(a_max_mps2) * float(dt_w_s)
    vmax = float(v_max_mps)
    veff = vmax if v_max_eff_mps is None else min(vmax, float(v_max_eff_mps))
    axes, ib = _window_axes(v, dv, vmax, _check_int(n_v, "n_v", 2))
    return _window_from_axes(axes, ib, v, dv, vmax, veff)


def _grid_clearances(p: np.ndarray, axes: np.ndarray, steps_s: np.ndarray, centres: np.ndarray,
                     k: _KernelObstacles, mode: str, margin: float, reduce: bool = True) -> np.ndarray:
    """Min clearance over obstacles of every grid candidate at every step: (n_v, n_v, n_v, J)
    (``reduce=False``: per obstacle, (n, n_v, n_v, n_v, J)).

    Candidate (a, b, c) at step j is at p + steps_s[j]·(axes[0,a], axes[1,b], axes[2,c]); obstacle centres
    ``centres`` (J or 1, n, 3). Exact mode evaluates the signed distance of ``geometry.signed_distance_core``
    for the Minkowski sum obstacle ⊕ (−payload), split into its 2-D (x, y) part sa and interval (z) part sz:
    sd = ‖(max(sa,0), max(sz,0))‖ + max(min(sa,0), min(sz,0)) − s; paper mode the centre distance minus
    both bounding radii. Both minus the safety margin. The obstacle axis is the leading one so that the
    final reduction runs over contiguous blocks; the constants are folded into the small per-axis arrays.
    """
    # per-axis offsets (n, n_v, J): obstacle o, axis value a, step j
    cen = np.moveaxis(centres, 1, 0)                                    # (n, J|1, 3)
    off = [(p[i] - cen[:, None, :, i]) + axes[i][None, :, None] * steps_s[None, None, :] for i in range(3)]
    if mode == "paper":
        d = (off[0] * off[0])[:, :, None, None, :] + (off[1] * off[1])[:, None, :, None, :]
        d = d + (off[2] * off[2])[:, None, None, :, :]
        np.sqrt(d, out=d)
        d -= (k.paper_radius + margin)[:, None, None, None, None]
        return d.min(axis=0) if reduce else d
    col = (slice(None), None, None)
    qx = np.abs(off[0]) - k.hx[col]
    qy = np.abs(off[1]) - k.hy[col]
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    sa = (np.sqrt((ox * ox)[:, :, None, :] + (oy * oy)[:, None, :, :])
          + np.minimum(np.maximum(qx[:, :, None, :], qy[:, None, :, :]), 0.0) - k.r[:, None, None, None])
    sz = np.abs(off[2]) - k.hz[col]                                      # (n, n_v, J)
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    d = (oa * oa)[:, :, :, None, :] + (oz * oz)[:, None, None, :, :]   # (n, n_v, n_v, n_v, J)
    np.sqrt(d, out=d)                                                    # exterior distance (0 inside)
    # Inside term max(min(sa,0), min(sz,0)) is non-zero only where sa < 0 and sz < 0 at the same step:
    # evaluate it only for the obstacles where that can happen (rare: an Eq. 7 violation by far).
    inside = np.any(sa < 0.0, axis=(1, 2)) & np.any(sz < 0.0, axis=1)   # (n, J)
    rows = np.nonzero(inside.any(axis=1))[0]
    if rows.size:
        ia = np.minimum(sa[rows], 0.0)
        iz = np.minimum(sz[rows], 0.0)
        d[rows] += np.maximum(ia[:, :, :, None, :], iz[:, None, None, :, :])
    d -= (k.s + margin)[:, None, None, None, None]
    return d.min(axis=0) if reduce else d


def _point_clearances(points: np.ndarray, centres: np.ndarray, k: _KernelObstacles, mode: str,
                      margin: float) -> np.ndarray:
    """Clearance of payload centres ``points`` (K, 3) to obstacles at ``centres`` (K|1, n, 3) -> (K, n);
    the same formula as :func:`_grid_clearances` (= ``body_distances`` − s_th, without building ObstacleSets)."""
    d = points[:, None, :] - centres
    if mode == "paper":
        return np.sqrt(np.einsum("kni,kni->kn", d, d)) - k.paper_radius - margin
    qx = np.abs(d[..., 0]) - k.hx
    qy = np.abs(d[..., 1]) - k.hy
    ox = np.maximum(qx, 0.0)
    oy = np.maximum(qy, 0.0)
    sa = np.sqrt(ox * ox + oy * oy) + np.minimum(np.maximum(qx, qy), 0.0) - k.r
    sz = np.abs(d[..., 2]) - k.hz
    oa = np.maximum(sa, 0.0)
    oz = np.maximum(sz, 0.0)
    return np.sqrt(oa * oa + oz * oz) + np.minimum(np.maximum(sa, sz), 0.0) - k.s - margin


@dataclass(frozen=True, eq=False)
class Rollout:
    """Predicted straight trajectories of every candidate and their clearances (spec §6.1–§6.3).

    ``times_s`` (J_s,) absolute times t + jΔt, j = 1..J_s (J_s = ``IdwaParams.n_stop`` >= J = n_horizon);
    ``static_clearance_m`` / ``dynamic_clearance_m`` (N, J_s): min Eq. 7 clearance to the static / the
    predicted moving obstacles at those times — exact wherever <= d_cap; above d_cap it may ignore pruned
    obstacles (+inf when all are pruned), which is lossless for the capped critics and for Eq. 7; ``free_distance_m`` (N,) dist(v) of V_a: distance
    travelled to the last sample before the first Eq. 7 violation (+inf if none in J_s steps);
    ``in_workspace`` (N,) the horizon endpoint (hence the whole segment) inside Ω.
    """

    times_s: np.ndarray
    n_horizon: int
    t0_s: float
    static_clearance_m: np.ndarray
    dynamic_clearance_m: np.ndarray
    free_distance_m: np.ndarray
    in_workspace: np.ndarray

    def horizon_static(self) -> np.ndarray:
        return self.static_clearance_m[:, :self.n_horizon]

    def horizon_dynamic(self) -> np.ndarray:
        return self.dynamic_clearance_m[:, :self.n_horizon]

    def positions_m(self, p, window: VelocityWindow) -> np.ndarray:
        """Candidate positions (N, J_s, 3) (for inspection/plots; the hot path never forms them)."""
        steps = self.times_s - self.t0_s
        return np.asarray(p, dtype=float) + steps[None, :, None] * window.velocities_mps[:, None, :]


@dataclass(frozen=True, eq=False)
class _Scene:
    """Static + predicted moving obstacles stacked for one decision: centres (T, n, 3) at the times
    t + jΔt, j = 0..J_s (static ones repeated), their kernel arrays, and the number of static ones."""

    centres: np.ndarray
    kernel: _KernelObstacles
    n_static: int


def _scene(world: LocalWorld, predicted: PredictedObstacles, times_s: np.ndarray) -> _Scene:
    ns = world.static.n_obstacles
    if predicted.n_obstacles == 0:
        return _Scene(np.broadcast_to(world.static.centers_m, (times_s.size, ns, 3)), world._static_kernel, ns)
    dyn_c = predicted.centers_at(times_s)
    centres = np.concatenate([np.broadcast_to(world.static.centers_m, (times_s.size, ns, 3)), dyn_c], axis=1)
    ks, kd = world._static_kernel, world.kernel_obstacles(predicted.obstacles)
    cat = lambda a, b: np.concatenate([a, b])  # noqa: E731
    kernel = _KernelObstacles(cat(ks.hx, kd.hx), cat(ks.hy, kd.hy), cat(ks.r, kd.r), cat(ks.hz, kd.hz),
                              cat(ks.s, kd.s), cat(ks.paper_radius, kd.paper_radius))
    return _Scene(centres, kernel, ns)


def _window_centre_path(p: np.ndarray, axes: np.ndarray, steps: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Window-box centre trajectory (J_s, 3) and the radius ρ_j (J_s,) that contains every candidate."""
    lo, hi = axes.min(axis=1), axes.max(axis=1)
    return p + steps[:, None] * (0.5 * (lo + hi)), steps * math.sqrt(float(np.sum((0.5 * (hi - lo)) ** 2)))


def _rollout_core(world: LocalWorld, p: np.ndarray, t_s: float, window: VelocityWindow, scene: _Scene,
                  path_clearances: np.ndarray, rho: np.ndarray, steps: np.ndarray, n_horizon: int,
                  d_cap_m: float) -> Rollout:
    n_s = steps.size
    n_v = window.n_v
    axes = window.axis_values_mps
    # prune (lossless): lower bound of the clearance at every step above d_cap -> skipped
    keep = np.nonzero((path_clearances - rho[:, None]).min(axis=0) <= d_cap_m)[0]
    shape = (n_v ** 3, n_s)
    st = np.full(shape, np.inf)
    dy = np.full(shape, np.inf)
    if keep.size:
        d = _grid_clearances(p, axes, steps, scene.centres[1:, keep], scene.kernel.take(keep),
                             world.collision_mode, world.safety_margin_m, reduce=False)   # (k, nv,nv,nv, J)
        is_static = keep < scene.n_static
        if is_static.any():
            st = d[is_static].min(axis=0).reshape(shape)
        if not is_static.all():
            dy = d[~is_static].min(axis=0).reshape(shape)
    bad = (st < 0.0) | (dy < 0.0)
    any_bad = bad.any(axis=1)
    first = np.argmax(bad, axis=1)                                      # 0-based index of step j = first + 1
    v = window.velocities_mps
    speeds = np.sqrt(np.einsum("ij,ij->i", v, v))
    free = np.where(any_bad, first * (steps[0]) * speeds, np.inf)
    end = p[:, None] + steps[n_horizon - 1] * axes                      # (3, n_v) horizon endpoints per axis
    ok = (end >= world._ws_lo[:, None]) & (end <= world._ws_hi[:, None])
    in_ws = (ok[0][:, None, None] & ok[1][None, :, None] & ok[2][None, None, :]).reshape(-1)
    if not (np.all(p >= world._ws_lo) and np.all(p <= world._ws_hi)):
        in_ws = np.ones_like(in_ws)                                     # outside Ω already: do not freeze
    times = float(t_s) + steps
    for arr in (times, st, dy, free, in_ws):
        arr.setflags(write=False)
    return Rollout(times, int(n_horizon), float(t_s), st, dy, free, in_ws)


def rollout(world: LocalWorld, position_m, t_s: float, window: VelocityWindow, predicted: PredictedObstacles,
            *, dt_s: float, n_horizon: int, n_stop: int, d_cap_m: float) -> Rollout:
    """Clearances of every candidate's trajectory p + jΔt·v, j = 1..n_stop, against the static obstacles
    and the predicted moving obstacles at t + jΔt (time-indexed, §6.3 D(v)); dist(v) for V_a (§6.2).

    Pruning (lossless): every candidate lies within ρ_j = t_j·‖w‖ of the window-centre trajectory
    p + t_j·v_c (w = half the window box diagonal), and clearance is 1-Lipschitz in position, so an obstacle
    whose clearance along the centre trajectory exceeds d_cap + ρ_j at every step is skipped.
    """
    p = np.asarray(position_m, dtype=float).reshape(3)
    n_s = max(int(n_stop), int(n_horizon))
    steps = float(dt_s) * np.arange(1, n_s + 1)
    scene = _scene(world, predicted, float(t_s) + np.concatenate([[0.0], steps]))
    path, rho = _window_centre_path(p, window.axis_values_mps, steps)
    clear = _point_clearances(path, scene.centres[1:], scene.kernel, world.collision_mode, world.safety_margin_m)
    return _rollout_core(world, p, t_s, window, scene, clear, rho, steps, n_horizon, d_cap_m)


# ---------------------------------------------------------------------------------------------------
# Critics (Eq. 17) — each independent, each score kept
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class CriticContext:
    """Everything a critic may read (the trajectory generator's output and the local goal)."""

    position_m: np.ndarray
    velocity_mps: np.ndarray
    target_m: np.ndarray
    window: VelocityWindow
    rollout: Rollout
    horizon_s: float
    d_cap_m: float
    a_max_mps2: float

    @property
    def velocities_mps(self) -> np.ndarray:
        return self.window.velocities_mps


@dataclass(frozen=True, eq=False)
class CriticScore:
    """One critic's scores over the N candidates: raw x(v), Υ-normalised x̂ = x / Σ_{V_r} x, per-candidate
    factor (cos Δη for the velocity critic, else 1) and the weighted contribution w·factor·x̂ to G."""

    name: str
    weight: float
    raw: np.ndarray
    scaled: np.ndarray
    factor: np.ndarray
    weighted: np.ndarray


@dataclass(frozen=True)
class HeadingCritic:
    """A(v) = π − θ(v), θ = angle between v and (P_lg − p_end(v)), p_end = p + T_p·v (§6.3; Fox heading).

    θ := π/2 for v = 0 (no direction) and θ := 0 when p_end is exactly the target."""

    name: str = "heading"

    def score(self, ctx: CriticContext):
        v = ctx.velocities_mps
        d = ctx.target_m[None, :] - (ctx.position_m[None, :] + ctx.horizon_s * v)
        nv = np.sqrt(np.einsum("ij,ij->i", v, v))
        nd = np.sqrt(np.einsum("ij,ij->i", d, d))
        dot = np.einsum("ij,ij->i", v, d)
        den = nv * nd
        cos = np.divide(dot, den, out=np.ones_like(dot), where=den > 0.0)
        theta = np.where(nv > 0.0, np.arccos(np.clip(cos, -1.0, 1.0)), 0.5 * math.pi)
        return math.pi - theta, None


@dataclass(frozen=True)
class VelocityCritic:
    """B(v) = ‖v‖ with the smoothness factor cos Δη, Δη = angle between v and v(t) (0 if v(t) = 0) (§6.3)."""

    name: str = "velocity"
    smoothness: bool = True

    def score(self, ctx: CriticContext):
        v = ctx.velocities_mps
        nv = np.sqrt(np.einsum("ij,ij->i", v, v))
        if not self.smoothness:
            return nv, None
        v0 = ctx.velocity_mps
        n0 = float(np.linalg.norm(v0))
        den = nv * n0
        cos = np.divide(v @ v0, den, out=np.ones_like(nv), where=den > 0.0)
        return nv, np.clip(cos, -1.0, 1.0)


@dataclass(frozen=True)
class StaticClearanceCritic:
    """C(v) = min(d_cap, min over the horizon of the clearance to the static obstacles) (§6.3)."""

    name: str = "static_clearance"

    def score(self, ctx: CriticContext):
        return np.minimum(ctx.d_cap_m, ctx.rollout.horizon_static().min(axis=1)), None


@dataclass(frozen=True)
class DynamicClearanceCritic:
    """D(v) = min(d_cap, min_j clearance of p(t+jΔt) to each moving obstacle predicted at t+jΔt) (§6.3)."""

    name: str = "dynamic_clearance"

    def score(self, ctx: CriticContext):
        return np.minimum(ctx.d_cap_m, ctx.rollout.horizon_dynamic().min(axis=1)), None


def score_candidates(critics: Sequence[Tuple[object, float]], ctx: CriticContext,
                     admissible: np.ndarray) -> Tuple[Tuple[CriticScore, ...], np.ndarray]:
    """Υ-normalised weighted sum (Eq. 17): each critic's raw x over the admissible set V_r is scaled to
    x̂ = x / Σ_{v'∈V_r} x(v') (0 when the sum is 0), multiplied by its weight and factor, and summed.
    Inadmissible candidates get G = −inf (their raw scores are still recorded)."""
    n = ctx.velocities_mps.shape[0]
    total = np.zeros(n)
    out = []
    for critic, weight in critics:
        raw, factor = critic.score(ctx)
        raw = np.asarray(raw, dtype=float)
        factor = np.ones(n) if factor is None else np.asarray(factor, dtype=float)
        s = float(np.sum(raw[admissible]))
        scaled = np.where(admissible, raw / s, 0.0) if s > 0.0 else np.zeros(n)
        weighted = float(weight) * factor * scaled
        total += weighted
        for arr in (raw, scaled, factor, weighted):
            arr.setflags(write=False)
        out.append(CriticScore(critic.name, float(weight), raw, scaled, factor, weighted))
    total = np.where(admissible, total, -np.inf)
    total.setflags(write=False)
    return tuple(out), total


# ---------------------------------------------------------------------------------------------------
# Decision
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Decision:
    """One IDWA (or DWA) velocity decision with everything needed to explain it.

    Masks over the N candidates: ``in_window`` (V_s ∩ V_d), ``stop_ok`` (V_a), ``static_ok``/``dynamic_ok``
    (Eq. 7 over the horizon: C > 0, D > 0), ``in_workspace``; ``admissible`` = all of them (V_r minus the
    Eq. 7 violators). ``feasible`` is False when no candidate is admissible: then ``selected_index`` is
    the in-window candidate with the largest minimum clearance over the horizon (least-bad fallback).
    """

    t_s: float
    position_m: np.ndarray
    current_velocity_mps: np.ndarray
    target_m: np.ndarray
    window: VelocityWindow
    rollout: Rollout
    stop_ok: np.ndarray
    static_ok: np.ndarray
    dynamic_ok: np.ndarray
    admissible: np.ndarray
    critics: Tuple[CriticScore, ...]
    total_score: np.ndarray
    selected_index: int
    feasible: bool
    closing: bool = False
    d_min_m: float = math.inf
    weights: Dict[str, float] = field(default_factory=dict)

    @property
    def velocity_mps(self) -> np.ndarray:
        return self.window.velocities_mps[self.selected_index]

    @property
    def candidates_mps(self) -> np.ndarray:
        return self.window.velocities_mps

    @property
    def in_window(self) -> np.ndarray:
        return self.window.in_window

    @property
    def in_workspace(self) -> np.ndarray:
        return self.rollout.in_workspace

    @property
    def n_candidates(self) -> int:
        return int(np.count_nonzero(self.window.in_window))

    @property
    def n_admissible(self) -> int:
        return int(np.count_nonzero(self.admissible))

    @property
    def v_max_eff_mps(self) -> float:
        return self.window.v_max_eff_mps

    def critic(self, name: str) -> CriticScore:
        for c in self.critics:
            if c.name == name:
                return c
        raise KeyError(f"no critic named {name!r} (have {[c.name for c in self.critics]})")

    def approach_speeds_mps(self) -> np.ndarray:
        """v · unit(target − p) per candidate (N,)."""
        d = self.target_m - self.position_m
        n = float(np.linalg.norm(d))
        if n == 0.0:
            return np.zeros(self.window.velocities_mps.shape[0])
        return self.window.velocities_mps @ (d / n)

    @property
    def selected_approach_speed_mps(self) -> float:
        return float(self.approach_speeds_mps()[self.selected_index])

    def evaluation_table(self) -> Dict[str, object]:
        """Per-candidate scores for debugging / the ROS ``~/evaluation`` topic: candidates (N, 3), masks,
        and for each critic its raw, scaled and weighted score, plus the total G and the selection."""
        return {
            "t_s": self.t_s,
            "candidates_mps": self.window.velocities_mps,
            "in_window": self.window.in_window,
            "admissible": self.admissible,
            "critics": {c.name: {"weight": c.weight, "raw": c.raw, "scaled": c.scaled, "factor": c.factor,
                                 "weighted": c.weighted} for c in self.critics},
            "total": self.total_score,
            "selected_index": self.selected_index,
            "feasible": self.feasible,
        }


def make_decision(critics: Sequence[Tuple[object, float]], ctx: CriticContext, t_s: float, *,
                  closing: bool = False, d_min_m: float = math.inf) -> Decision:
    """Apply the admissibility masks (V_r and Eq. 7), score with ``critics`` and pick argmax G."""
    win, ro = ctx.window, ctx.rollout
    speeds = np.sqrt(np.einsum("ij,ij->i", win.velocities_mps, win.velocities_mps))
    stop_ok = speeds <= np.sqrt(2.0 * ctx.a_max_mps2 * ro.free_distance_m) + 1e-12
    static_ok = ro.horizon_static().min(axis=1) > 0.0
    dynamic_ok = ro.horizon_dynamic().min(axis=1) > 0.0
    admissible = win.in_window & stop_ok & static_ok & dynamic_ok & ro.in_workspace
    scores, total = score_candidates(critics, ctx, admissible)
    feasible = bool(np.any(admissible))
    if feasible:
        sel = int(np.argmax(total))
    else:
        least = np.minimum(ro.horizon_static().min(axis=1), ro.horizon_dynamic().min(axis=1))
        least = np.where(win.in_window, least, -np.inf)
        sel = int(np.argmax(least))
    for arr in (stop_ok, static_ok, dynamic_ok, admissible):
        arr.setflags(write=False)
    return Decision(float(t_s), ctx.position_m, ctx.velocity_mps, ctx.target_m, win, ro, stop_ok, static_ok,
                    dynamic_ok, admissible, scores, total, sel, feasible, closing, float(d_min_m),
                    {c.name: c.weight for c in scores})


def proximity_speed_limit(v_max_mps: float, d_min_m: float, d_cap_m: float, floor: float = 0.4) -> float:
    """v_max,eff = v_max·(floor + (1 − floor)·min(1, d_min/d_cap)) (spec §6.2 improvement, floor 0.4)."""
    ratio = min(1.0, max(0.0, float(d_min_m)) / float(d_cap_m)) if math.isfinite(d_min_m) else 1.0
    return float(v_max_mps) * (floor + (1.0 - floor) * ratio)


# ---------------------------------------------------------------------------------------------------
# Local target (Eqs. 18–19) and the stuck escape
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class LocalTarget:
    """The local target P_lg (spec §6.4) and how it was chosen.

    ``source``: 'global' (P_gg, Eq. 18 first case), 'window' (argmin f, Eq. 19), 'window_fallback' (no
    window point had a finite f: the valid point with the largest segment clearance), 'global_fallback'
    (no valid window point at all: P_gg), 'escape' / 'backoff' (stuck escape, :func:`escape_target`).
    ``window_points_m`` (N_ρ, 3), ``valid`` (N_ρ,) (inside Ω and not inside an inflated obstacle),
    ``cost`` (N_ρ,) f = g1 + g2 (+inf where invalid or the segment collides), ``segment_clearance_m``
    (N_ρ,) min clearance along [p, P_ρ].
    """

    point_m: np.ndarray
    source: str
    p_gg_m: np.ndarray
    s_star_m: float
    window_points_m: np.ndarray
    valid: np.ndarray
    cost: np.ndarray
    segment_clearance_m: np.ndarray


def _window_segments(world: LocalWorld, p: np.ndarray, t_s: float, predicted: PredictedObstacles,
                     params: IdwaParams):
    """Window points P_ρ = p + R_W·e_ρ and per-obstacle clearances along the segments [p, P_ρ].

    The segment is sampled every ``segment_spacing_m`` (excluding p itself); moving obstacles are taken at
    the sample's arrival time t + s/v_nom. Returns (points (N_ρ,3), per-obstacle segment clearance
    (N_ρ, n_obs), endpoint clearance (N_ρ,), in Ω (N_ρ,)).
    """
    rw = params.window_radius_m
    e = fibonacci_sphere(params.n_rho)
    pts = p + rw * e
    n_seg = max(1, int(math.ceil(rw / params.segment_spacing_m - 1e-9)))
    frac = np.arange(1, n_seg + 1) / n_seg
    samples = p + frac[None, :, None] * (rw * e)[:, None, :]                 # (N_ρ, n_seg, 3)
    parts = []
    if world.static.n_obstacles:
        parts.append(world.clearances(samples, world.static))               # (N_ρ, n_seg, n_s)
    if predicted.n_obstacles:
        times = t_s + frac * rw / params.v_nom_mps
        refs = predicted.reference_points_at(times)                          # (n_seg, n_d, 3)
        obs = predicted.obstacles.at_positions(refs[None])                   # batch (1, n_seg)
        parts.append(world.clearances(samples, obs))
    if parts:
        per = np.concatenate(parts, axis=-1)
        seg = per.min(axis=1)                                                # (N_ρ, n_obs)
        end = per[:, -1, :].min(axis=-1)
    else:
        seg = np.full((params.n_rho, 0), np.inf)
        end = np.full(params.n_rho, np.inf)
    return pts, seg, end, world.in_workspace(pts)


def _p_gg(path: GlobalPath, p: np.ndarray, s_min: float, params: IdwaParams) -> Tuple[np.ndarray, float]:
    s_star, _ = path.project(p, s_min)
    return path.point_at(min(path.length_m, s_star + params.lookahead_m)), s_star


def select_local_target(world: LocalWorld, position_m, t_s: float, path: GlobalPath, s_min_m: float,
                        predicted: PredictedObstacles, params: IdwaParams) -> LocalTarget:
    """Local target by Eqs. 18–19 (spec §6.4).

    P_gg = Γ(s* + ℓ_look), s* the closest arc length on the unpassed part (s >= s_min). P_lg = P_gg if
    ‖P_gg − p‖ <= R_W and P_gg is collision-free (Eq. 7, static and moving obstacles predicted at the
    arrival time t + ‖P_gg − p‖/v_nom [DESIGN CHOICE: arrival at v_nom]). Otherwise argmin over the
    Fibonacci window points of f = g1 + g2, g1 = ‖P_ρ − p‖ + κ_o·Σ_obs max(0, d_infl − clearance of
    [p, P_ρ]) (+inf if the segment collides), g2 = ‖P_gg − P_ρ‖; points outside Ω or with endpoint
    clearance < d_infl (inside an inflated obstacle) are dropped. Fallbacks: see :class:`LocalTarget`.
    """
    p = np.asarray(position_m, dtype=float).reshape(3)
    p_gg, s_star = _p_gg(path, p, s_min_m, params)
    dist = float(np.linalg.norm(p_gg - p))
    pts, seg, end, in_ws = _window_segments(world, p, t_s, predicted, params)
    seg_min = seg.min(axis=1) if seg.shape[1] else np.full(pts.shape[0], np.inf)
    valid = in_ws & (end >= params.d_infl_m)
    g1 = np.linalg.norm(pts - p, axis=1) + params.kappa_o * np.maximum(0.0, params.d_infl_m - seg).sum(axis=1)
    g1 = np.where(seg_min < 0.0, np.inf, g1)
    g2 = np.linalg.norm(p_gg - pts, axis=1)
    cost = np.where(valid, g1 + g2, np.inf)
    for arr in (pts, valid, cost, seg_min):
        arr.setflags(write=False)

    def result(point, source):
        return LocalTarget(np.asarray(point, dtype=float), source, p_gg, s_star, pts, valid, cost, seg_min)

    if dist <= params.window_radius_m:
        free = float(world.static_clearance(p_gg)) >= 0.0
        if free and predicted.n_obstacles:
            t_arr = t_s + dist / params.v_nom_mps
            free = float(world.dynamic_clearance(p_gg[None], [t_arr], predicted)[0]) >= 0.0
        if free:
            return result(p_gg, "global")
    if np.any(np.isfinite(cost)):
        return result(pts[int(np.argmin(cost))], "window")
    if np.any(valid):
        return result(pts[int(np.argmax(np.where(valid, seg_min, -np.inf)))], "window_fallback")
    return result(p_gg, "global_fallback")


def escape_target(world: LocalWorld, position_m, t_s: float, path: GlobalPath, s_min_m: float,
                  predicted: PredictedObstacles, params: IdwaParams) -> LocalTarget:
    """Temporary sub-goal for the stuck escape [DESIGN CHOICE, §6.5 extension].

    On the window sphere, among points inside Ω whose segment [p, P_ρ] does not violate Eq. 7, maximise the
    clearance-weighted progress  (‖P_gg − p‖ − ‖P_gg − P_ρ‖)·min(1, segment clearance / d_infl). If no point
    makes positive progress, back off: the valid point with the largest segment clearance ('backoff').
    With no valid point at all, P_gg is returned ('global_fallback').
    """
    p = np.asarray(position_m, dtype=float).reshape(3)
    p_gg, s_star = _p_gg(path, p, s_min_m, params)
    pts, seg, end, in_ws = _window_segments(world, p, t_s, predicted, params)
    seg_min = seg.min(axis=1) if seg.shape[1] else np.full(pts.shape[0], np.inf)
    valid = in_ws & (seg_min >= 0.0)
    progress = np.linalg.norm(p_gg - p) - np.linalg.norm(p_gg - pts, axis=1)
    weight = np.minimum(1.0, np.maximum(0.0, seg_min) / params.d_infl_m)
    score = np.where(valid, progress * weight, -np.inf)
    cost = -score
    for arr in (pts, valid, cost, seg_min):
        arr.setflags(write=False)

    def result(point, source):
        return LocalTarget(np.asarray(point, dtype=float), source, p_gg, s_star, pts, valid, cost, seg_min)

    if np.any(valid) and float(np.max(score)) > 0.0:
        return result(pts[int(np.argmax(score))], "escape")
    if np.any(valid):
        return result(pts[int(np.argmax(np.where(valid, seg_min, -np.inf)))], "backoff")
    return result(p_gg, "global_fallback")


# ---------------------------------------------------------------------------------------------------
# The planner
# ---------------------------------------------------------------------------------------------------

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
            d = float(_point_clearances(p, w.static.centers_m[None], w._static_kernel, w.collision_mode,
                                        w.safety_margin_m).min())
        if predicted.n_obstacles:
            d = min(d, float(_point_clearances(p, predicted.centers_at([t_s]), w.kernel_obstacles(predicted.obstacles),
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

    def window(self, velocity_mps, d_min_m: float = math.inf) -> VelocityWindow:
        pr = self.params
        v_eff = (proximity_speed_limit(pr.v_max_mps, d_min_m, pr.d_cap_m, pr.proximity_floor)
                 if pr.proximity_scaling else pr.v_max_mps)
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
        pred = PredictedObstacles.empty() if predicted is None else predicted
        p = np.asarray(position_m, dtype=float).reshape(3)
        v = np.asarray(velocity_mps, dtype=float).reshape(3)
        target = np.asarray(target_m, dtype=float).reshape(3)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.all(np.isfinite(target))):
            raise ValueError("decide: position_m, velocity_mps and target_m must be finite 3-vectors")
        t = float(t_s)
        dv = pr.a_max_mps2 * pr.dt_s
        axes, ib = _window_axes(v, dv, pr.v_max_mps, pr.n_v)
        steps = pr.dt_s * np.arange(1, pr.n_stop + 1)
        scene = _scene(w, pred, t + np.concatenate([[0.0], steps]))
        path, rho = _window_centre_path(p, axes, steps)
        clear = _point_clearances(np.vstack([p, path]), scene.centres, scene.kernel, w.collision_mode,
                                  w.safety_margin_m)                                 # (J_s + 1, n)
        d_min = float(clear[0].min()) if clear.shape[1] else math.inf
        v_eff = (proximity_speed_limit(pr.v_max_mps, d_min, pr.d_cap_m, pr.proximity_floor)
                 if pr.proximity_scaling else pr.v_max_mps)
        win = _window_from_axes(axes, ib, v, dv, pr.v_max_mps, v_eff)
        ro = _rollout_core(w, p, t, win, scene, clear[1:], rho, steps, pr.n_horizon, pr.d_cap_m)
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
