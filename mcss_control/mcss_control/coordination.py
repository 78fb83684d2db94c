"""Force–position cooperative optimisation of the robot ends (spec §8, Eqs. 20–25; Table 3 of §10.5).

Pure module: numpy/scipy and the MCSS core only, no ROS. The coordinator node serves
:func:`solve_configuration`; the mission pipeline calls :func:`coordinate` on an executed payload trajectory.

Pipeline of :func:`coordinate` (spec §8.3–§8.5):

1. The executed, time-stamped payload trajectory is resampled to ``n_s`` samples at equal time steps
   (default 100, spec §8.3); the payload accelerations come from ``trajectory.finite_derivative``
   (Savitzky–Golay smoothing, then finite differences, applied twice).
2. Nominal robot ends P_k^0(u): §2.5 least tension variance with continuity w_c = 0.1 and the dynamic load
   m·(v̇ − g) (``statics.place_anchors_along_problem``).
3. Smooth offsets (spec §8.4): P_k(u) = P_k^0(u) + Σ_m c_km φ_m(u), φ_m the M = 4 cubic B-spline bases that
   vanish at the first and last sample, c ∈ [−c_max, c_max]^(3·M·n); then the cable length is restored
   exactly by the radial projection P_k ← B_k + L (P_k − B_k)/‖P_k − B_k‖. The coefficients minimise

       F_rob = Σ_k K_pk + w_sm·Σ_k Σ_u ‖P_k(u+1) − 2P_k(u) + P_k(u−1)‖²/Δs̄ + w_T·C_T (Eq. 20)
               + w_S·C_S (Eq. 21) + w_F·C_F (Eq. 22)
               + w_pen·[P_ten + P_reach + P_joint + P_cab + P_end + P_sep]

   with the optimiser picked by name from ``mcss_planning.optim`` ('pso', 'dbo', 'idbo', 'sdbo'); with
   SDBO the problem also returns S_c = min_u S_c(H(u), P(u), T(u)) on the actual ends (spec §8.4, Eq. 13).
   One ``evaluate`` call works on the whole population in batched numpy: ends (N, n_s, n, 3), tensions with
   the payload acceleration, reach/joint-limit violations, clearances, costs.
4. Joints by closed-form IK with branch continuity (``kinematics.joint_trajectory``), tensions recomputed
   from equilibrium at the final ends with the payload acceleration (``statics.tensions``; never clamped),
   collisions re-checked exactly (``collision.system_clearances`` / ``dynamic_clearances``), feasibility
   per sample with the reason.

Design choices where the spec leaves one (all keyword options of :class:`CoordinationParams`):

* ``c_max_m`` [spec §8.4 gives 0.5 m (paper rig) and 0.1 m (lab)]: default ``c_max_per_length = 0.1`` of
  the cable length, i.e. 0.5 m for L = 5 m and 0.125 m for the 1.25 m lab cables (the spec's lab value is
  ``c_max_m=0.1``).
* Δs̄ in the smoothness term: the mean step length of the *nominal* robot-end trajectories (a constant of
  the problem, so the term cannot be lowered by lengthening the steps).
* B-spline bases: clamped cubic B-splines on s = (t − t_0)/(t_end − t_0) with M + 2 basis functions on
  uniform knots; the first and last ones (the only ones non-zero at the ends) are dropped.
* P_joint: joint-limit violation in rad of the IK branch nearest to its limits (min over the 4 branches of
  Σ_j the angular distance of φ_j outside [lo_j, hi_j]); zero exactly where ``kinematics`` finds a valid
  branch inside the shell (the spec asks for "IK exists"; a magnitude gives the optimiser a slope).
  Outside the reach shell P_joint is 0 (no IK exists; P_reach applies).
* P_sep: the §2.5 hard constraint ‖P_i − P_j‖ ≥ d_safe (same hinge as C_S, weighted by w_pen).
* ``constraint_margin`` (5e-5): the penalties use slightly tightened limits, so that a tiny residual
  penalty left by the optimiser still means feasible for the true limits.
* ``w_tension_balance`` (0 = spec): optional Σ_u Var(T)/T̄² term (the §2.5 objective) in F_rob.
* ``collision_mode='exact'`` for P_cab/P_end (spec §3.2 default is 'paper'); the reported collision
  counts are always exact geometry, static + moving obstacles at the sample times.
* The zero-offset (nominal) solution is evaluated with the same F_rob and kept when the optimiser's best
  is not better (``CoordinationResult.used_nominal``), so the final F_rob never exceeds the nominal's
  (``optim.minimize`` has no way to seed the initial population).
* The offsets vanish at the first and last sample (spec §8.4), so a collision of the nominal there cannot
  be repaired; it is reported (per-sample ``reason``).

Performance (not an API promise): the cost function uses private n = 3 fast paths for the tensions
(cofactor solve, = ``statics.tensions`` for n = 3), for S_c (= ``stability.stability_factor``) and a
trigonometry-free joint-limit filter, and an exact three-stage broad phase for the collision penalties
(see ``_RobotEndProblem._collision_penalties``): each actual end lies within the chord bound R(u) of its
nominal position (offset norm ≤ √3·c_max·Σ_m φ_m(u), radial projection on the cable sphere), so only
obstacles whose bounding sphere meets the nominal cable capsule / end ball grown by R(u) can be touched;
the exact distances come from ``mcss_core.geometry`` (the functions behind ``collision.system_clearances``)
and only for pairs whose bounding-sphere test fires (every other pair has zero penetration exactly).
Tests check every fast path against the reference functions.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Tuple

import numpy as np
from scipy.interpolate import BSpline

from mcss_core import collision as col
from mcss_core import geometry as geom
from mcss_core import kinematics as kin
from mcss_core import stability as sb
from mcss_core import statics as st
from mcss_core import trajectory as trj
from mcss_core.config import RigConfig, Scenario
from mcss_core.errors import ErrorCode, McssError
from mcss_core.geometry import ObstacleSet
from mcss_planning.optim import Evaluation, OptimResult, Problem, Termination, available_algorithms, minimize
from mcss_planning.planners import check_endpoints

__all__ = [
    "ALGORITHMS",
    "CoordinationParams",
    "CoordinationResult",
    "ConfigurationResult",
    "Table3Metrics",
    "coordinate",
    "solve_configuration",
    "check_goal_fields",
    "check_move_goal",
    "table3_metrics",
    "resample_object_trajectory",
    "nominal_placement",
    "offset_basis",
]

#: optimiser names accepted by :func:`coordinate`; 'nominal' skips the optimisation (zero offsets).
ALGORITHMS = tuple(available_algorithms()) + ("nominal",)

_TWO_PI = 2.0 * np.pi
_BROAD_EPS_M = 1e-6  # slack of the collision broad phase (rounding)
_TENSION_TOL_N = 1e-6  # the tolerance of stability.stability_factor on the tension bounds


# ---------------------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------------------
def _finite(value, name: str, *, ge: Optional[float] = None, gt: Optional[float] = None) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if ge is not None and v < ge:
        raise ValueError(f"{name}: must be >= {ge:g}, got {v!r}")
    if gt is not None and v <= gt:
        raise ValueError(f"{name}: must be > {gt:g}, got {v!r}")
    return v


def _count(value, name: str, minimum: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class CoordinationParams:
    """Options of :func:`coordinate` (spec §8.3–§8.4 defaults; [DESIGN CHOICE] marked).

    n_samples: n_s, samples at equal time steps (spec §8.3 default 100); None: the object trajectory's
        own time stamps (`mcss plan` uses this so robots and object share the 0.1 s samples).
    n_basis: M cubic B-spline offset bases per robot and axis (spec §8.4 default 4; at least 2).
    c_max_m: offset coefficient bound; None → ``c_max_per_length`` × cable length [DESIGN CHOICE, see the
        module docstring].
    w_sm, w_T, w_S, w_F, w_pen: weights of F_rob (spec §8.4 defaults 1, 1, 10, 0.1, 1000).
    continuity_weight: w_c of the nominal placement (spec §8.3 default 0.1).
    constraint_margin: m, [DESIGN CHOICE] tightening of the hard constraints inside the penalties only,
        so that a solution the optimiser leaves with a tiny residual penalty is still feasible for the
        true limits: tensions in [T_min + mΔT, T_max − mΔT], reach shell [|a2−a3|(1+m), (a2+a3)(1−m)],
        joint limits shrunk by m rad (joints with a full-turn range unchanged), separation ≥ d_safe(1+m),
        cable/end sizes + m·L. 0 gives the spec's penalties exactly. Default 5e-5: half the inner margin
        the §2.5 placement keeps on its scaled constraints (1e-4), so the nominal itself is not penalised.
    w_tension_balance: weight of an optional extra term Σ_u Var_k(T(u))/T̄(u)² (the §2.5 least-variance
        objective along the trajectory) [DESIGN CHOICE, not in spec Eq. 20–22; default 0 = spec F_rob].
    collision_mode: 'exact' (default, [DESIGN CHOICE]) or 'paper' for P_cab/P_end (spec §3.2).
    resample_method: 'linear' (default, [DESIGN CHOICE]: keeps the executed polyline) or 'cubic'.
    sg_window, sg_polyorder: Savitzky–Golay filter of the acceleration estimate (trajectory defaults).
    optimizer_options: keyword options passed to ``mcss_planning.optim.minimize`` (e.g. {'obl': False}).
    """

    n_samples: Optional[int] = 100
    n_basis: int = 4
    c_max_m: Optional[float] = None
    c_max_per_length: float = 0.1
    w_sm: float = 1.0
    w_T: float = 1.0
    w_S: float = 10.0
    w_F: float = 0.1
    w_pen: float = 1000.0
    continuity_weight: float = 0.1
    constraint_margin: float = 5e-5
    w_tension_balance: float = 0.0
    collision_mode: str = "exact"
    resample_method: str = "linear"
    sg_window: int = trj.DEFAULT_SG_WINDOW
    sg_polyorder: int = trj.DEFAULT_SG_POLYORDER
    optimizer_options: Optional[Mapping[str, Any]] = None

    def __post_init__(self) -> None:
        src = "CoordinationParams"
        if self.n_samples is not None:
            _count(self.n_samples, f"{src}.n_samples", 3)
        _count(self.n_basis, f"{src}.n_basis", 2)
        if self.c_max_m is not None:
            _finite(self.c_max_m, f"{src}.c_max_m", gt=0.0)
        _finite(self.c_max_per_length, f"{src}.c_max_per_length", gt=0.0)
        if self.c_max_per_length >= 0.5:
            raise ValueError(f"{src}.c_max_per_length: must be < 0.5 (offsets must stay well below the "
                             f"cable length), got {self.c_max_per_length!r}")
        for name in ("w_sm", "w_T", "w_S", "w_F", "w_pen", "continuity_weight", "w_tension_balance"):
            _finite(getattr(self, name), f"{src}.{name}", ge=0.0)
        _finite(self.constraint_margin, f"{src}.constraint_margin", ge=0.0)
        if self.constraint_margin >= 0.1:
            raise ValueError(f"{src}.constraint_margin: must be < 0.1, got {self.constraint_margin!r}")
        if self.collision_mode not in ("exact", "paper"):
            raise ValueError(f"{src}.collision_mode: expected 'exact' or 'paper', got {self.collision_mode!r}")
        if self.resample_method not in ("linear", "cubic"):
            raise ValueError(f"{src}.resample_method: expected 'linear' or 'cubic', got {self.resample_method!r}")
        _count(self.sg_window, f"{src}.sg_window", 1)
        _count(self.sg_polyorder, f"{src}.sg_polyorder", 0)
        if self.optimizer_options is not None and not isinstance(self.optimizer_options, Mapping):
            raise ValueError(f"{src}.optimizer_options: expected a mapping or None, "
                             f"got {type(self.optimizer_options).__name__}")

    def c_max_for(self, cable_length_m: float) -> float:
        """The coefficient bound used for a cable of this length."""
        return float(self.c_max_m) if self.c_max_m is not None else self.c_max_per_length * float(cable_length_m)


# ---------------------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CoordinationResult:
    """Outcome of :func:`coordinate` (spec §8.5). Arrays: n_s samples, n robots.

    t_s (n_s,); object_positions_m / object_accelerations_mps2 / attachments_m (n_s, 3);
    nominal_ends_m, ends_m (n_s, n, 3); offset_coefficients_m (n, M, 3) of the final ends (zeros when the
    nominal was kept); joints_rad (n_s, n, 3) (NaN where no IK branch), ik_ok (n_s, n), ik_branch (n_s, n)
    index into ``kinematics.BRANCH_NAMES`` (−1: none);
    tensions_n (n_s, n) equilibrium tensions at ends_m with the payload acceleration (never clamped);
    tension_feasible (n_s,), tension_reason (n_s,) ``statics.REASON_NAMES``;
    feasible (n_s,), reason (n_s,) one of 'ok', 'unreachable', a tension reason, 'cable_collision',
    'end_collision', 'object_collision', 'separation' (first failing check in that order);
    nominal_feasible / nominal_reason (n_s,) of the §8.3 placement (``statics.ANCHOR_REASONS``).
    Scalars: cable_length_error_max_m, fk_error_max_m (over samples with IK), min_robot_separation_m,
    cable_collisions / end_collisions / object_collisions = number of (sample, element) pairs in collision
    (exact geometry, static + moving obstacles), the same for the nominal ends, min clearances per element
    type, total_length_m = Σ_k K_pk, fitness (F_rob of ends_m) and nominal_fitness, fitness_terms (the
    F_rob terms of ends_m), stability (min_u S_c of ends_m), average_curvature_radius_m (spec §10.8,
    averaged over the robots), optim (None for 'nominal'), used_nominal, runtimes.
    """

    algorithm: str
    t_s: np.ndarray
    object_positions_m: np.ndarray
    object_accelerations_mps2: np.ndarray
    attachments_m: np.ndarray
    nominal_ends_m: np.ndarray
    ends_m: np.ndarray
    offset_coefficients_m: np.ndarray
    joints_rad: np.ndarray
    ik_ok: np.ndarray
    ik_branch: np.ndarray
    tensions_n: np.ndarray
    tension_feasible: np.ndarray
    tension_reason: Tuple[str, ...]
    feasible: np.ndarray
    reason: Tuple[str, ...]
    nominal_feasible: np.ndarray
    nominal_reason: Tuple[str, ...]
    cable_length_error_max_m: float
    fk_error_max_m: float
    min_robot_separation_m: float
    cable_collisions: int
    end_collisions: int
    object_collisions: int
    nominal_cable_collisions: int
    nominal_end_collisions: int
    min_object_clearance_m: float
    min_cable_clearance_m: float
    min_end_clearance_m: float
    total_length_m: float
    fitness: float
    nominal_fitness: float
    fitness_terms: Dict[str, float]
    stability: float
    average_curvature_radius_m: float
    c_max_m: float
    optim: Optional[OptimResult]
    used_nominal: bool
    runtime_s: float
    nominal_runtime_s: float
    optimisation_runtime_s: float

    @property
    def n_samples(self) -> int:
        return int(self.t_s.size)

    @property
    def all_feasible(self) -> bool:
        return bool(np.all(self.feasible))

    @property
    def tension_range_n(self) -> Tuple[float, float]:
        """(min, max) of the equilibrium tensions over all samples and cables."""
        return float(np.min(self.tensions_n)), float(np.max(self.tensions_n))


@dataclass(frozen=True)
class ConfigurationResult:
    """Outcome of :func:`solve_configuration` for one payload state (spec §2.5, §2.2, §2.4).

    ends_m (n, 3), joints_rad (n, 3), tensions_n (n,) — NaN where not available; feasible; error_code
    (``mcss_core.errors.ErrorCode``); reason: a readable explanation ('' when feasible).
    """

    ends_m: np.ndarray
    joints_rad: np.ndarray
    tensions_n: np.ndarray
    feasible: bool
    error_code: ErrorCode
    reason: str


@dataclass(frozen=True)
class Table3Metrics:
    """The Table 3 columns (spec §10.5) of one coordination run, plus the tension range and the minimum
    robot-end separation checked by the text (Figs. 15–16)."""

    total_length_m: float
    fitness: float
    average_curvature_radius_m: float
    min_tension_n: float
    max_tension_n: float
    min_separation_m: float
    cable_collisions: int

    def as_dict(self) -> Dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def table3_metrics(result: CoordinationResult) -> Table3Metrics:
    """Table 3 columns of a :class:`CoordinationResult` (spec §10.5, §10.8)."""
    if not isinstance(result, CoordinationResult):
        raise ValueError(f"result: expected a CoordinationResult, got {type(result).__name__}")
    tmin, tmax = result.tension_range_n
    return Table3Metrics(total_length_m=result.total_length_m, fitness=result.fitness,
                         average_curvature_radius_m=result.average_curvature_radius_m, min_tension_n=tmin,
                         max_tension_n=tmax, min_separation_m=result.min_robot_separation_m,
                         cable_collisions=result.cable_collisions)


# ---------------------------------------------------------------------------------------------------------
# Building blocks
# ---------------------------------------------------------------------------------------------------------
def offset_basis(n_samples: int, n_basis: int = 4) -> np.ndarray:
    """Φ (n_samples, M): M cubic B-spline bases over the samples that vanish at the first and last sample
    (spec §8.4). Clamped knot vector on s ∈ [0, 1] with M − 2 uniform interior knots gives M + 2 bases; the
    first and last (the only non-zero ones at s = 0 and s = 1) are dropped [DESIGN CHOICE]."""
    n_s = _count(n_samples, "n_samples", 3)
    M = _count(n_basis, "n_basis", 2)
    interior = np.linspace(0.0, 1.0, M)[1:-1]
    knots = np.concatenate([np.zeros(4), interior, np.ones(4)])
    s = np.linspace(0.0, 1.0, n_s)
    full = BSpline.design_matrix(s, knots, 3).toarray()  # (n_s, M + 2)
    phi = np.ascontiguousarray(full[:, 1:-1])
    phi[0] = 0.0
    phi[-1] = 0.0
    return phi


def resample_object_trajectory(object_trajectory: trj.Trajectory, n_samples: Optional[int] = 100,
                               method: str = "linear", sg_window: int = trj.DEFAULT_SG_WINDOW,
                               sg_polyorder: int = trj.DEFAULT_SG_POLYORDER):
    """(t_s (n_s,), positions (n_s, 3), accelerations (n_s, 3)) at n_s equal time steps over the
    trajectory's span (spec §8.3), or at the trajectory's own time stamps when n_samples is None;
    accelerations by Savitzky–Golay smoothed finite differences."""
    if not isinstance(object_trajectory, trj.Trajectory):
        raise ValueError(f"object_trajectory: expected a mcss_core.trajectory.Trajectory, "
                         f"got {type(object_trajectory).__name__}")
    if object_trajectory.n_samples < 3:
        raise ValueError("object_trajectory: needs at least 3 samples (a positive duration)")
    if n_samples is None:
        t = np.array(object_trajectory.t_s)
    else:
        n_s = _count(n_samples, "n_samples", 3)
        t = np.linspace(float(object_trajectory.t_s[0]), float(object_trajectory.t_s[-1]), n_s)
        t[-1] = float(object_trajectory.t_s[-1])
    res = object_trajectory.resample(times_s=t, method=method)
    acc = res.derivative(2, window=sg_window, polyorder=sg_polyorder)
    return np.array(res.t_s), np.array(res.positions_m), np.asarray(acc, dtype=float)


def nominal_placement(rig: RigConfig, positions_m, accelerations_mps2=None, continuity_weight: float = 0.1):
    """Nominal robot ends P_k^0(u) of spec §8.3: ``statics.place_anchors_along_problem`` with w_c and the
    dynamic load (lumped attachment only)."""
    prob = st.anchor_problem_from_rig(rig)
    return st.place_anchors_along_problem(prob, positions_m, accelerations_mps2, continuity_weight)


def _fill_nominal(ends: np.ndarray, attach: np.ndarray, L: float) -> np.ndarray:
    """Replace non-finite nominal rows by linear interpolation over the samples (per robot and axis),
    projected back onto the cable sphere; ValueError-free only if some row is finite (checked by caller)."""
    P = np.array(ends, dtype=float)
    good = np.all(np.isfinite(P), axis=(1, 2))
    if np.all(good):
        return P
    idx = np.arange(P.shape[0])
    for k in range(P.shape[1]):
        for c in range(3):
            P[:, k, c] = np.interp(idx, idx[good], P[good, k, c])
    d = P - attach[:, None, :]
    return attach[:, None, :] + L * d / np.linalg.norm(d, axis=-1, keepdims=True)


def _tensions3(ux, uy, uz, fx, fy, fz):
    """n = 3 lumped tensions by cofactors (the solve of ``statics.tensions`` for n = 3), batched, with the
    unit cable directions as components (..., 3 robots) and loads broadcastable to (...).

    Returns T (..., 3), the cofactors (u2×u3, u3×u1, u1×u2) as component triples and det U (...)."""
    x1, x2, x3 = ux[..., 0], ux[..., 1], ux[..., 2]
    y1, y2, y3 = uy[..., 0], uy[..., 1], uy[..., 2]
    z1, z2, z3 = uz[..., 0], uz[..., 1], uz[..., 2]
    c23 = (y2 * z3 - z2 * y3, z2 * x3 - x2 * z3, x2 * y3 - y2 * x3)
    c31 = (y3 * z1 - z3 * y1, z3 * x1 - x3 * z1, x3 * y1 - y3 * x1)
    c12 = (y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2)
    det = x1 * c23[0] + y1 * c23[1] + z1 * c23[2]
    inv = 1.0 / np.where(np.abs(det) < 1e-300, 1.0, det)
    T = np.empty(ux.shape)
    cof = (c23, c31, c12)
    for k, c in enumerate(cof):
        T[..., k] = (c[0] * fx + c[1] * fy + c[2] * fz) * inv
    return T, cof, det


def _stability3(hx, hy, px, py, cof, det, T, tension_limits, phi_ref=sb.DEFAULT_PHI_REF_RAD):
    """S_c (Eq. 13, spec §5.5) for n = 3 with the default weights μ = ν = (0.5, 0.5), batched; the same
    value as ``stability.stability_factor(H, P, T, limits, attachment)``. Inputs: payload xy (...), end
    xy (..., 3 robots), the cofactors and det of the unit cable directions from `_tensions3`, T (..., 3).

    λ_p: the anchor hull is the triangle; where the payload projection is inside (the only case with
    S_c ≠ 0) its signed hull distance is the smallest inward edge distance, and the centroid's is
    2·Area/(3·longest edge). λ_q: the face (i, j) of the cable cone has the inward unit normal
    sign(det U)·(u_i × u_j)/‖u_i × u_j‖ (the cofactors), and arcsin is increasing, so
    φ_m = asin(min over faces of the normals' z) (a face with |det|/‖u_i × u_j‖ ≤ 1e-12 counts
    −|n_z|)."""
    tmin, tmax = tension_limits
    x0, x1, x2 = px[..., 0], px[..., 1], px[..., 2]
    y0, y1, y2 = py[..., 0], py[..., 1], py[..., 2]
    edges = ((x0, y0, x1 - x0, y1 - y0), (x1, y1, x2 - x1, y2 - y1), (x2, y2, x0 - x2, y0 - y2))
    orient = edges[0][2] * edges[1][3] - edges[0][3] * edges[1][2]  # 2·signed area
    sgn = np.where(orient >= 0.0, 1.0, -1.0)
    d_h = emax = None
    for ax, ay, ex, ey in edges:
        elen = np.sqrt(ex * ex + ey * ey)
        lh = (ex * (hy - ay) - ey * (hx - ax)) * sgn / np.maximum(elen, 1e-300)
        d_h = lh if d_h is None else np.minimum(d_h, lh)
        emax = elen if emax is None else np.maximum(emax, elen)
    area2 = np.abs(orient)
    d_g = area2 / (3.0 * np.maximum(emax, 1e-300))
    ok = (area2 > 1e-12) & (d_g > 1e-12)
    lam_p = np.clip(d_h / np.where(ok, d_g, 1.0), 0.0, 1.0)
    if not ok.all():
        lam_p = np.where(ok, lam_p, 0.0)
    inside = (area2 > 1e-12) & (d_h > 0.0)
    sdet = np.where(det >= 0.0, 1.0, -1.0)
    adet = np.abs(det)
    vmin = None
    for cx, cy, cz in cof:
        norm = np.sqrt(cx * cx + cy * cy + cz * cz)
        inv = 1.0 / np.maximum(norm, 1e-300)
        v = sdet * cz * inv
        degenerate = adet * inv <= 1e-12
        if degenerate.any():
            v = np.where(degenerate, -np.abs(cz * inv), v)
        tiny = norm <= 1e-12
        if tiny.any():
            v = np.where(tiny, np.inf, v)
        vmin = v if vmin is None else np.minimum(vmin, v)
    lam_q = np.clip(np.arcsin(np.clip(vmin, -1.0, 1.0)) / phi_ref, 0.0, 1.0)
    if np.isinf(vmin).any():
        lam_q = np.where(np.isfinite(vmin), lam_q, 0.0)
    t0, t1, t2 = T[..., 0], T[..., 1], T[..., 2]
    tmn = np.minimum(np.minimum(t0, t1), t2)
    tmx = np.maximum(np.maximum(t0, t1), t2)
    tau_p = np.clip(np.minimum(tmn - tmin, tmax - tmx) / (0.5 * (tmax - tmin)), 0.0, 1.0)
    tau_q = np.where(tmn > 0.0, tmn / np.where(tmx > 0, tmx, 1.0), 0.0)
    sc = (0.5 * lam_p + 0.5 * lam_q) * (0.5 * tau_p + 0.5 * tau_q)
    feas = inside & (tmn >= tmin - _TENSION_TOL_N) & (tmx <= tmax + _TENSION_TOL_N)
    return np.where(feas, sc, 0.0)


def _limit_excess(q, lo, hi):
    """Angular distance (rad) of q outside [lo, hi] modulo 2π (0 inside, kinematics' 1e-9 tolerance)."""
    rep = lo + np.mod(q - lo, _TWO_PI)
    return np.where(rep <= hi + 1e-9, 0.0, np.minimum(rep - hi, lo + _TWO_PI - rep))


def _min_branch_violation(x, y, s, r, D, sq, links, lo, hi, full):
    """min over the 4 IK branches of Σ_j the excess of φ_j (spec §2.2): φ1 = atan2(y, x) (+π for the
    back branches), φ2 = atan2(s, ±r) ± γ with γ = atan2(a3√(1−D²), a2 + a3 D),
    φ3 = ∓atan2(√(1−D²), D) (elbow-up: −); the 2π wrap of the kinematics module does not change the
    excess. All arguments are flat arrays (h,), the constants gathered per element (links, lo, hi, full:
    (h, 3)). The branches are stacked in the order front-up, front-down, back-up, back-down."""
    v = np.zeros((4,) + x.shape)
    if not np.all(full[:, 0]):
        phi1 = np.arctan2(y, x)
        q = np.stack([phi1, phi1, phi1 + np.pi, phi1 + np.pi])
        v += np.where(full[:, 0], 0.0, _limit_excess(q, lo[:, 0], hi[:, 0]))
    if not np.all(full[:, 1]):
        a2, a3 = links[:, 1], links[:, 2]
        gamma = np.arctan2(a3 * sq, a2 + a3 * D)
        base_f = np.arctan2(s, r)
        base_b = np.where(s >= 0.0, np.pi, -np.pi) - base_f
        q = np.stack([base_f + gamma, base_f - gamma, base_b + gamma, base_b - gamma])
        v += np.where(full[:, 1], 0.0, _limit_excess(q, lo[:, 1], hi[:, 1]))
    if not np.all(full[:, 2]):
        p3 = np.arctan2(sq, D)
        e3 = np.where(full[:, 2], 0.0, _limit_excess(np.stack([-p3, p3]), lo[:, 2], hi[:, 2]))
        v += e3[[0, 1, 0, 1]]
    return v.min(axis=0)


class _JointLimits:
    """Joint-limit constants of `_joint_violation` (per robot, (n, 3)), computed once."""

    def __init__(self, limits):
        lim = np.asarray(limits, dtype=float)
        self.limits = lim
        self.lo, self.hi = lim[..., 0], lim[..., 1]
        self.full = (self.hi - self.lo) >= _TWO_PI - 1e-9
        self.any_limited = ~np.all(self.full, axis=0)  # (3,)
        mid, half = 0.5 * (self.lo + self.hi), 0.5 * (self.hi - self.lo)
        self.cos_mid, self.sin_mid = np.cos(mid), np.sin(mid)
        self.threshold = np.where(self.full, -np.inf, np.cos(half) + 1e-12)
        # the elbow-up φ3 = −atan2(√(1−D²), D) lies in [−π, 0]: nothing to test if the limits contain it
        self.up3_inside = bool(np.all(self.full[:, 2] | ((self.lo[:, 2] <= -np.pi) & (self.hi[:, 2] >= 0.0))))


def _strictly_inside(re, im, abs_z, jl: "_JointLimits", j: int):
    """True where the angle of re + i·im (modulus abs_z) lies strictly inside the limits of joint j
    (mod 2π), without atan2: Re(z·e^{−i·mid}) > (cos(half width) + 1e-12)·|z| (full turn: always)."""
    return re * jl.cos_mid[:, j] + im * jl.sin_mid[:, j] > jl.threshold[:, j] * abs_z


def _joint_violation(px, py, pz, bases, links, limits, return_rho: bool = False):
    """min over the 4 IK branches (spec §2.2, the branches of ``kinematics.inverse_kinematics``) of
    Σ_j the angular distance (rad) of φ_j outside [lo_j, hi_j], for end components (..., n); 0 exactly
    where ``kinematics`` finds a valid branch inside the shell; 0 outside the reach shell (no IK there:
    P_reach penalises it). ``limits``: (n, 3, 2) or a precomputed `_JointLimits`.

    The default branch (front, elbow-up) is tested everywhere without trigonometry (its joint angles as
    complex numbers: φ1 ∠(x + iy), φ2 ∠((r + is)(a2 + a3 D + i a3√(1−D²))),
    φ3 ∠(D − i√(1−D²)));
    wherever it is not strictly inside the limits, the exact excess of all four branches is computed and
    the minimum taken. With ``return_rho`` also returns the shoulder distances ‖P − S_k‖ (reach shell)."""
    jl = limits if isinstance(limits, _JointLimits) else _JointLimits(limits)
    n = px.shape[-1]
    x = px - bases[:, 0]
    y = py - bases[:, 1]
    s = pz - (bases[:, 2] + links[:, 0])
    r2 = x * x + y * y
    r = np.sqrt(r2)
    rho = np.sqrt(r2 + s * s)
    a2, a3 = links[:, 1], links[:, 2]
    D = np.clip((rho * rho - (a2 * a2 + a3 * a3)) / (2.0 * a2 * a3), -1.0, 1.0)
    sq = np.sqrt(1.0 - D * D)
    ok = None
    if jl.any_limited[0]:
        ok = _strictly_inside(x, y, r, jl, 0)
    if jl.any_limited[1]:
        gr, gi = a2 + a3 * D, a3 * sq
        # |z| = |r + is|·|a2 + a3 e^{iφ3}| = ρ·√(a2² + a3² + 2 a2 a3 D)
        o2 = _strictly_inside(r * gr - s * gi, r * gi + s * gr, rho * np.sqrt(gr * gr + gi * gi), jl, 1)
        ok = o2 if ok is None else ok & o2
    if not jl.up3_inside:
        o3 = _strictly_inside(D, -sq, 1.0, jl, 2)
        ok = o3 if ok is None else ok & o3
    v = np.zeros(px.shape)
    if ok is not None:
        bad = np.flatnonzero(~ok)
        if bad.size:
            k = bad % n
            args = [arr.reshape(-1)[bad] for arr in (x, y, s, r, D, sq)]
            vb = _min_branch_violation(*args, links[k], jl.lo[k], jl.hi[k], jl.full[k])
            # outside the reach shell (kinematics' tolerance) there is no IK: P_reach applies, not P_joint
            rb = rho.reshape(-1)[bad]
            rmin, rmax = np.abs(a2 - a3)[k], (a2 + a3)[k]
            in_shell = (rb >= rmin * (1 - 1e-9) - 1e-12) & (rb <= rmax * (1 + 1e-9) + 1e-12)
            v.reshape(-1)[bad] = np.where(in_shell, vb, 0.0)
    if return_rho:
        return v, rho
    return v


def _obstacles_at(scenario: Scenario, times: np.ndarray, extra: Optional[ObstacleSet] = None) -> ObstacleSet:
    """Static obstacles and moving ones at `times` (batched (n_s,) when any moves)."""
    static = ObstacleSet.from_shapes(scenario.static_obstacles)
    if extra is not None:
        static = ObstacleSet.concatenate([static, extra])
    if scenario.dynamic_obstacles:
        return col.dynamic_obstacle_set(scenario.dynamic_obstacles, times, static)
    return static


def _segment_point_distance(a, b, c):
    """Distance from points c to segments [a, b] (broadcast over leading axes, last axis 3)."""
    ab = b - a
    ac = c - a
    l2 = np.einsum("...i,...i->...", ab, ab)
    t = np.clip(np.einsum("...i,...i->...", ac, ab) / np.where(l2 > 0.0, l2, 1.0), 0.0, 1.0)
    e = ac - t[..., None] * ab
    return np.sqrt(np.einsum("...i,...i->...", e, e))


# ---------------------------------------------------------------------------------------------------------
# The §8.4 problem
# ---------------------------------------------------------------------------------------------------------
class _RobotEndProblem:
    """Precomputed data and the batched F_rob of spec §8.4 (internal)."""

    def __init__(self, rig: RigConfig, obstacles: ObstacleSet, t, H, acc, P0, params: CoordinationParams,
                 with_stability: bool):
        self.rig = rig
        self.params = params
        self.n = rig.n_robots
        self.n_s = H.shape[0]
        self.M = params.n_basis
        self.L = float(rig.cable.length_m)
        self.c_max = params.c_max_for(self.L)
        self.t = t
        self.H = H
        self.A = H + rig.attachment_offsets_m[0]
        self.P0 = P0
        self.f = np.ascontiguousarray(st.load_vector(rig.object.mass_kg, acc, rig.gravity_mps2, (self.n_s,)))
        self.tlim = tuple(float(v) for v in rig.tension_limits_n)
        self.bases = rig.bases_m
        self.links = rig.links_m
        self.limits = rig.joint_limits_rad
        m = params.constraint_margin
        self.margin = m
        lim = self.limits
        full = (lim[..., 1] - lim[..., 0]) >= _TWO_PI - 1e-9
        shrink = np.where(full, 0.0, np.minimum(m, 0.25 * (lim[..., 1] - lim[..., 0])))
        self.limits_pen = np.stack([lim[..., 0] + shrink, lim[..., 1] - shrink], axis=-1)
        self.joint_pen = _JointLimits(self.limits_pen)
        self.shoulders = rig.shoulders_m
        self.rmin = np.abs(self.links[:, 1] - self.links[:, 2])
        self.rmax = self.links[:, 1] + self.links[:, 2]
        self.d_safe = float(rig.min_robot_separation_m)
        self.rmin_pen = self.rmin * (1.0 + m)
        self.rmax_pen = self.rmax * (1.0 - m)
        self.d_safe_pen = self.d_safe * (1.0 + m)
        t_lo, t_hi = (float(v) for v in rig.tension_limits_n)
        self.tlim_pen = (t_lo + m * (t_hi - t_lo), t_hi - m * (t_hi - t_lo))
        self.pi, self.pj = np.triu_indices(self.n, 1)
        self.with_stability = with_stability
        self.phi = offset_basis(self.n_s, self.M)
        steps = np.linalg.norm(np.diff(P0, axis=0), axis=-1)
        self.ds_bar = max(float(np.mean(steps)), 1e-9 * self.L)
        self.P0c = tuple(np.ascontiguousarray(P0[..., c]) for c in range(3))
        self.ones_n = np.ones(self.n)
        self.Ac = tuple(np.ascontiguousarray(np.broadcast_to(self.A[:, c, None], (self.n_s, self.n)))
                        for c in range(3))
        self.d0 = tuple(np.ascontiguousarray(P0[..., c] - self.Ac[c]) for c in range(3))
        self.geometry = col.SystemGeometry.from_rig(rig)
        self.mode = params.collision_mode
        self.obstacles = obstacles
        self._broad_phase()

    # -- collision broad phase ------------------------------------------------------------------------
    def _broad_phase(self) -> None:
        o = self.obstacles
        n_obs = o.n_obstacles
        self.C = np.broadcast_to(o.centers_m, (self.n_s, n_obs, 3)) if n_obs else np.zeros((self.n_s, 0, 3))
        shapes = (o.sample(0) if o.is_batched else o).to_shapes() if n_obs else ()
        self.single = [ObstacleSet.from_shapes([sh]) for sh in shapes]
        self.ref_off = o.reference_offsets_m
        # obstacles whose Eq. 7 distance is (centre distance − D_G): spheres, or all in paper mode
        self.closed_form = (o.kinds == geom.KIND_SPHERE) | (self.mode == "paper") if n_obs else np.zeros(0, bool)
        self.DG = o.bounding_radii(2.0) if n_obs else np.zeros(0)  # Table 1 D_G (cuboid /2)
        geo = self.geometry
        grow_m = self.margin * self.L  # constraint tightening of the penalties (CoordinationParams)
        self.cab_size = geo.cable_radius_m + geo.safety_margin_m + grow_m
        self.end_size = geo.robot_end_radius_m + geo.safety_margin_m + grow_m
        # chord bound of the end displacement: offset norm ≤ √3·c_max·Σφ, projected on the cable sphere
        rho = np.sqrt(3.0) * self.c_max * self.phi.sum(axis=1) / self.L
        chord = 2.0 * self.L * np.sin(0.5 * np.arcsin(np.minimum(rho, 1.0)))
        self.R = np.where(rho < 1.0, chord, 2.0 * self.L) + _BROAD_EPS_M  # (n_s,)
        if n_obs == 0:
            self.cab = self.end = (np.zeros(0, int),) * 3
            self.cab_need = self.end_need = np.zeros(0)
            return
        a = self.A[:, None, None, :]
        b = self.P0[:, :, None, :]
        c = self.C[:, None, :, :]
        grow = self.R[:, None, None] + self.DG[None, None, :]
        dc = _segment_point_distance(a, b, c)  # (n_s, n, n_obs)
        de = np.linalg.norm(b - c, axis=-1)
        self.cab = np.nonzero(dc < grow + self.cab_size)
        self.end = np.nonzero(de < grow + self.end_size)
        # nominal gap of each kept triple: the actual cable/end can only reach the bounding sphere if its
        # end moved by more than this (stage 2 of `_collision_penalties`)
        self.cab_need = dc[self.cab] - self.DG[self.cab[2]] - self.cab_size
        self.end_need = de[self.end] - self.DG[self.end[2]] - self.end_size

    def _collision_penalties(self, px, py, pz):
        """(P_cab, P_end) per candidate: Σ over samples and cables/ends of the Eq. 7 penetration depth of
        the nearest obstacle (spec §3.2, §8.4).

        Exact, in three stages: (1) the precomputed (sample, robot, obstacle) triples whose bounding sphere
        the chord bound allows to reach; (2) per candidate, the actual end displacement d = ‖P − P⁰‖ must
        exceed the nominal gap (every point of the actual cable lies within d of the nominal cable point);
        (3) the bounding-sphere test on the actual cable/end, then the exact distance (closed form for
        spheres and in paper mode, else the geometry functions behind ``collision.system_clearances``, one
        call per obstacle involved). Penetration of a cable/end = the largest over its obstacles, i.e. that
        of the nearest one (one obstacle per cable, §3.3)."""
        N = px.shape[0]
        n, n_s = self.n, self.n_s
        out = [np.zeros(N), np.zeros(N)]
        if self.cab[0].size == 0 and self.end[0].size == 0:
            return out[0], out[1]
        ddx, ddy, ddz = px - self.P0c[0], py - self.P0c[1], pz - self.P0c[2]
        disp = np.sqrt(ddx * ddx + ddy * ddy + ddz * ddz)  # (N, n_s, n)
        dmax = disp.max(axis=0)
        for slot, kind in enumerate(("cable", "end")):
            uu, kk, jj = self.cab if kind == "cable" else self.end
            if uu.size == 0:
                continue
            need = self.cab_need if kind == "cable" else self.end_need
            live = np.flatnonzero(dmax[uu, kk] > need)
            if live.size == 0:
                continue
            uu, kk, jj, need = uu[live], kk[live], jj[live], need[live]
            rows, cols = np.nonzero(disp[:, uu, kk] > need)
            if rows.size == 0:
                continue
            u_h, k_h, j_h = uu[cols], kk[cols], jj[cols]
            bx, by, bz = px[rows, u_h, k_h], py[rows, u_h, k_h], pz[rows, u_h, k_h]
            cx, cy, cz = self.C[u_h, j_h, 0], self.C[u_h, j_h, 1], self.C[u_h, j_h, 2]
            if kind == "cable":
                ax, ay, az = self.A[u_h, 0], self.A[u_h, 1], self.A[u_h, 2]
                bx, by, bz = bx - ax, by - ay, bz - az
                ox, oy, oz = cx - ax, cy - ay, cz - az
                t = np.clip((ox * bx + oy * by + oz * bz) / (bx * bx + by * by + bz * bz), 0.0, 1.0)
                ex, ey, ez = ox - t * bx, oy - t * by, oz - t * bz
                size = self.cab_size
            else:
                ex, ey, ez = bx - cx, by - cy, bz - cz
                size = self.end_size
            dist = np.sqrt(ex * ex + ey * ey + ez * ez)
            hit = np.flatnonzero(dist < self.DG[j_h] + size)
            if hit.size == 0:
                continue
            rows, u_h, k_h, j_h, dist = rows[hit], u_h[hit], k_h[hit], j_h[hit], dist[hit]
            # closed form where the Eq. 7 distance is the centre distance − D_G (sphere obstacles in exact
            # mode, every obstacle in paper mode)
            pen = np.maximum(0.0, size - (dist - self.DG[j_h]))
            for j in np.unique(j_h[~self.closed_form[j_h]]):
                sel = np.flatnonzero(j_h == j)
                us = u_h[sel]
                obs = self.single[j].at_positions((self.C[us, j] - self.ref_off[j])[:, None, :])
                ends = np.stack([px[rows[sel], us, k_h[sel]], py[rows[sel], us, k_h[sel]],
                                 pz[rows[sel], us, k_h[sel]]], axis=-1)[:, None, :]
                if kind == "cable":
                    d = geom.segment_distances(self.A[us][:, None, :], ends, obs, self.mode)
                else:
                    d = geom.point_distances(ends, obs, self.mode)
                pen[sel] = np.maximum(0.0, size - d.reshape(-1))
            key = (rows * n_s + u_h) * n + k_h
            uniq, inv = np.unique(key, return_inverse=True)
            deepest = np.zeros(uniq.size)
            np.maximum.at(deepest, inv, pen)
            out[slot] += np.bincount(uniq // (n_s * n), weights=deepest, minlength=N)
        return out[0], out[1]

    # -- ends from coefficients ------------------------------------------------------------------------
    def components(self, x: np.ndarray):
        """Actual ends and unit cable directions as components, each (N, n_s, n), for coefficient rows
        x (N, D) laid out as (robot k, basis m, axis c)."""
        N = x.shape[0]
        c = x.reshape(N, self.n, self.M, 3).transpose(0, 3, 2, 1)  # (N, 3, M, n)
        off = np.matmul(self.phi, c)  # (N, 3, n_s, n)
        dx = off[:, 0] + self.d0[0]
        dy = off[:, 1] + self.d0[1]
        dz = off[:, 2] + self.d0[2]
        inv = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx * inv, dy * inv, dz * inv
        L = self.L
        return (self.Ac[0] + L * ux, self.Ac[1] + L * uy, self.Ac[2] + L * uz), (ux, uy, uz)

    def ends(self, x: np.ndarray) -> np.ndarray:
        """Actual ends (N, n_s, n, 3) for coefficient rows x (N, D) (offsets + exact radial projection)."""
        (px, py, pz), _ = self.components(np.asarray(x, dtype=float))
        return np.stack([px, py, pz], axis=-1)

    # -- cost ------------------------------------------------------------------------------------------
    def terms(self, x: np.ndarray):
        """(dict of F_rob terms, each (N,), stability (N,) or None) for coefficient rows x (N, D)."""
        (px, py, pz), (ux, uy, uz) = self.components(x)
        N = px.shape[0]
        tmin, tmax = self.tlim
        sx, sy, sz = np.diff(px, axis=1), np.diff(py, axis=1), np.diff(pz, axis=1)
        K = np.sqrt(sx * sx + sy * sy + sz * sz).sum(axis=1)  # (N, n)
        smooth = 0.0
        for s_ in (sx, sy, sz):
            a_ = np.diff(s_, axis=1)
            smooth = smooth + np.einsum("nuk,nuk->n", a_, a_)
        smooth = smooth / self.ds_bar
        c_t = np.var(K, axis=1)
        if self.pi.size:
            qx, qy, qz = (p_[..., self.pi] - p_[..., self.pj] for p_ in (px, py, pz))
            dist = np.sqrt(qx * qx + qy * qy + qz * qz).reshape(N, -1)
            hinge = np.maximum(0.0, self.d_safe - dist).sum(axis=1)
            p_sep = np.maximum(0.0, self.d_safe_pen - dist).sum(axis=1)
        else:
            hinge = p_sep = np.zeros(N)
        # C_F: e = (P − P̄) − (P⁰ − P̄⁰) = d − mean_k d with d = P − P⁰,
        # so Σ_k ‖e‖² = Σ_k ‖d‖² − ‖Σ_k d‖²/n
        c_f = 0.0
        for p_, r_ in zip((px, py, pz), self.P0c):
            d_ = p_ - r_
            sk = d_ @ self.ones_n
            c_f = c_f + np.einsum("nuk,nuk->n", d_, d_) - np.einsum("nu,nu->n", sk, sk) / self.n
        c_f = np.maximum(c_f, 0.0)
        residual = 0.0
        if self.n == 3:
            T, cof, det = _tensions3(ux, uy, uz, self.f[:, 0], self.f[:, 1], self.f[:, 2])
        else:
            U = np.stack([ux, uy, uz], axis=-2)  # (N, n_s, 3, n)
            tr = st.tensions_from_directions(U, self.f, self.tlim)
            # n = 2: out-of-plane loads leave an equilibrium residual (spec §2.4); n ≥ 4: ≈ 0
            T, residual = tr.tensions_n, tr.residual_n.sum(axis=1)
        T = np.nan_to_num(T, nan=1e12, posinf=1e12, neginf=-1e12)
        lo_t, hi_t = self.tlim_pen
        excess_t = (np.maximum(0.0, lo_t - T) + np.maximum(0.0, T - hi_t)).sum(axis=(1, 2))
        p_ten = (excess_t + residual) / (tmax - tmin)
        viol, rho = _joint_violation(px, py, pz, self.bases, self.links, self.joint_pen, return_rho=True)
        p_joint = viol.sum(axis=(1, 2))
        p_reach = (np.maximum(0.0, rho - self.rmax_pen) + np.maximum(0.0, self.rmin_pen - rho)).sum(axis=(1, 2))
        p_cab, p_end = self._collision_penalties(px, py, pz)
        t_mean = T.mean(axis=2)
        balance = (np.var(T, axis=2) / np.maximum(t_mean * t_mean, 1e-300)).sum(axis=1)
        terms = {"length": K.sum(axis=1), "smoothness": smooth, "C_T": c_t, "C_S": hinge, "C_F": c_f,
                 "balance": balance, "P_ten": p_ten, "P_reach": p_reach, "P_joint": p_joint, "P_cab": p_cab,
                 "P_end": p_end, "P_sep": p_sep}
        stab = None
        if self.with_stability:
            if self.n == 3:
                s = _stability3(self.H[:, 0], self.H[:, 1], px, py, cof, det, T, self.tlim)
            else:
                P = np.stack([px, py, pz], axis=-1)
                s = sb.stability_factor(np.broadcast_to(self.H, (N, self.n_s, 3)), P, T, self.tlim,
                                        np.broadcast_to(self.A, (N, self.n_s, 3))).sc
            stab = s.min(axis=1)
        return terms, stab

    def combine(self, terms) -> np.ndarray:
        p = self.params
        pen = sum(terms[k] for k in ("P_ten", "P_reach", "P_joint", "P_cab", "P_end", "P_sep"))
        return (terms["length"] + p.w_sm * terms["smoothness"] + p.w_T * terms["C_T"] + p.w_S * terms["C_S"]
                + p.w_F * terms["C_F"] + p.w_tension_balance * terms["balance"] + p.w_pen * pen)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        terms, stab = self.terms(np.asarray(x, dtype=float))
        return Evaluation(self.combine(terms), stab)

    def problem(self) -> Problem:
        D = 3 * self.M * self.n
        return Problem("force_position_coordination", np.full(D, -self.c_max), np.full(D, self.c_max),
                       self.evaluate)


# ---------------------------------------------------------------------------------------------------------
# coordinate
# ---------------------------------------------------------------------------------------------------------
def _check_rig_lumped(rig: RigConfig) -> None:
    offs = rig.attachment_offsets_m
    if not np.allclose(offs, offs[0]):
        raise ValueError("scenario.rig.object.attachment: force–position coordination supports the lumped "
                         "attachment only (spec §2.5, §8.3)")


def _final_checks(scenario: Scenario, t, H, A, P, geometry):
    """Exact clearances of payload, cables and ends at the sample times (static + moving)."""
    att = np.broadcast_to(A[:, None, :], P.shape)
    static = ObstacleSet.from_shapes(scenario.static_obstacles)
    if scenario.dynamic_obstacles:
        return col.dynamic_clearances(t, H, P, att, scenario.dynamic_obstacles, geometry, "exact",
                                      static_obstacles=static)
    return col.system_clearances(H, P, att, static, geometry, "exact")


def coordinate(scenario: Scenario, object_trajectory: trj.Trajectory, algorithm: str = "sdbo",
               rng: Optional[np.random.Generator] = None, *, iterations: int = 100, population: int = 30,
               params: CoordinationParams = CoordinationParams()) -> CoordinationResult:
    """Force–position coordination of an executed payload trajectory (spec §8; see the module docstring).

    scenario: rig and obstacles (static, and moving ones evaluated at the sample times).
    object_trajectory: time-stamped payload centre positions (≥ 2 samples).
    algorithm: 'pso', 'dbo', 'idbo', 'sdbo' (``mcss_planning.optim``) or 'nominal' (no optimisation).
    rng: numpy Generator, the only source of randomness (required unless algorithm is 'nominal').
    iterations, population: optimiser budget (spec §8.4: 100 and 30).

    Raises ValueError for bad input and McssError (TENSION_INFEASIBLE / UNREACHABLE) when no sample of the
    nominal placement exists; per-sample infeasibility is reported in the result, never hidden.
    """
    t_start = time.perf_counter()
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario: expected a mcss_core.config.Scenario, got {type(scenario).__name__}")
    if not isinstance(params, CoordinationParams):
        raise ValueError(f"params: expected CoordinationParams, got {type(params).__name__}")
    if not isinstance(algorithm, str) or algorithm.lower() not in ALGORITHMS:
        raise ValueError(f"algorithm: expected one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    algorithm = algorithm.lower()
    if algorithm != "nominal":
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
        _count(iterations, "iterations", 1)
        _count(population, "population", 5)
    rig = scenario.rig
    _check_rig_lumped(rig)
    L = float(rig.cable.length_m)

    # 1. resample, accelerations
    t, H, acc = resample_object_trajectory(object_trajectory, params.n_samples, params.resample_method,
                                           params.sg_window, params.sg_polyorder)
    A = H + rig.attachment_offsets_m[0]

    # 2. nominal
    t_nom = time.perf_counter()
    placement = nominal_placement(rig, H, acc, params.continuity_weight)
    nominal_runtime = time.perf_counter() - t_nom
    nom_reason = tuple(str(r) for r in placement.reason)
    finite_rows = np.all(np.isfinite(placement.ends_m), axis=(1, 2))
    if not np.any(finite_rows):
        reasons = sorted(set(nom_reason))
        code = ErrorCode.UNREACHABLE if set(reasons) <= {"unreachable", "reach", "joint_limits"} \
            else ErrorCode.TENSION_INFEASIBLE
        raise McssError(code, "no nominal robot-end placement exists at any sample "
                              f"(reasons: {', '.join(reasons)})")
    P0 = _fill_nominal(placement.ends_m, A, L)

    # 3. optimisation of the offsets
    t_opt = time.perf_counter()
    obstacles = _obstacles_at(scenario, t)
    problem = _RobotEndProblem(rig, obstacles, t, H, acc, P0, params, with_stability=(algorithm == "sdbo"))
    D = 3 * problem.M * problem.n
    zero = np.zeros((1, D))
    nominal_fitness = float(problem.combine(problem.terms(zero)[0])[0])
    optim = None
    best = zero[0]
    used_nominal = True
    if algorithm != "nominal":
        opts = dict(params.optimizer_options or {})
        # the nominal ends (zero offsets) join the initial population: the search starts from them and
        # its result is never worse than the nominal
        optim = minimize(algorithm, problem.problem(), Termination(max_iterations=int(iterations)), rng,
                         population=int(population), initial_points=zero, **opts)
        if np.isfinite(optim.best_fitness) and optim.best_fitness < nominal_fitness:
            best = np.asarray(optim.best_x, dtype=float)
            used_nominal = False
    terms, _ = problem.terms(best[None, :])
    fitness = float(problem.combine(terms)[0])
    optimisation_runtime = time.perf_counter() - t_opt
    P = np.ascontiguousarray(problem.ends(best[None, :])[0])

    # 4. joints, tensions, checks
    choice = kin.joint_trajectory(P, rig.bases_m, rig.links_m, rig.joint_limits_rad)
    q = choice.joints_rad
    ik_ok = np.asarray(choice.ok, dtype=bool)
    if np.any(ik_ok):
        fk = kin.forward_kinematics(np.where(ik_ok[..., None], q, 0.0), rig.bases_m, rig.links_m)
        fk_err = float(np.max(np.linalg.norm(fk - P, axis=-1)[ik_ok]))
    else:
        fk_err = float("nan")
    tr = st.tensions(P, A[:, None, :], rig.object.mass_kg, rig.tension_limits_n, acc, rig.gravity_mps2)
    ten_reason = tuple(str(r) for r in tr.reason)
    stability = float(np.min(sb.stability_factor(H, P, tr.tensions_n, rig.tension_limits_n, A).sc))
    geometry = col.SystemGeometry.from_rig(rig)
    clr = _final_checks(scenario, t, H, A, P, geometry)
    nom_clr = _final_checks(scenario, t, H, A, P0, geometry)
    seps = col.robot_separation(P)
    cable_hit = clr.cable_clearance_m < 0.0
    end_hit = clr.end_clearance_m < 0.0
    obj_hit = clr.object_clearance_m < 0.0
    reasons = []
    for i in range(problem.n_s):  # per-sample labels (n_s strings; all checks above are vectorised)
        if not np.all(ik_ok[i]):
            reasons.append("unreachable")
        elif not tr.feasible[i]:
            reasons.append(ten_reason[i])
        elif np.any(cable_hit[i]):
            reasons.append("cable_collision")
        elif np.any(end_hit[i]):
            reasons.append("end_collision")
        elif obj_hit[i]:
            reasons.append("object_collision")
        elif seps[i] < rig.min_robot_separation_m:
            reasons.append("separation")
        else:
            reasons.append("ok")
    length_err = float(np.max(np.abs(np.linalg.norm(P - A[:, None, :], axis=-1) - L)))
    coeffs = best.reshape(problem.n, problem.M, 3)
    runtime = time.perf_counter() - t_start
    return CoordinationResult(
        algorithm=algorithm, t_s=t, object_positions_m=H, object_accelerations_mps2=acc, attachments_m=A,
        nominal_ends_m=P0, ends_m=P, offset_coefficients_m=coeffs, joints_rad=q, ik_ok=ik_ok,
        ik_branch=np.asarray(choice.branch),
        tensions_n=np.asarray(tr.tensions_n), tension_feasible=np.asarray(tr.feasible, dtype=bool),
        tension_reason=ten_reason, feasible=np.array([r == "ok" for r in reasons]), reason=tuple(reasons),
        nominal_feasible=np.asarray(placement.feasible, dtype=bool), nominal_reason=nom_reason,
        cable_length_error_max_m=length_err, fk_error_max_m=fk_err,
        min_robot_separation_m=float(np.min(seps)), cable_collisions=int(np.count_nonzero(cable_hit)),
        end_collisions=int(np.count_nonzero(end_hit)), object_collisions=int(np.count_nonzero(obj_hit)),
        nominal_cable_collisions=int(np.count_nonzero(nom_clr.cable_clearance_m < 0.0)),
        nominal_end_collisions=int(np.count_nonzero(nom_clr.end_clearance_m < 0.0)),
        min_object_clearance_m=float(np.min(clr.object_clearance_m)),
        min_cable_clearance_m=float(np.min(clr.cable_clearance_m)),
        min_end_clearance_m=float(np.min(clr.end_clearance_m)),
        total_length_m=float(terms["length"][0]), fitness=fitness, nominal_fitness=nominal_fitness,
        fitness_terms={k: float(v[0]) for k, v in terms.items()}, stability=stability,
        average_curvature_radius_m=trj.mean_average_curvature_radius_m(np.swapaxes(P, 0, 1)),
        c_max_m=problem.c_max, optim=optim, used_nominal=used_nominal, runtime_s=runtime,
        nominal_runtime_s=nominal_runtime, optimisation_runtime_s=optimisation_runtime)


# ---------------------------------------------------------------------------------------------------------
# solve_configuration (service-style)
# ---------------------------------------------------------------------------------------------------------
_UNREACHABLE_REASONS = ("unreachable", "reach", "joint_limits", "separation")
_TENSION_REASONS = ("singular", "out_of_plane", "negative", "slack", "over_limit")


def _nan_config(n: int):
    return np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.full(n, np.nan)


def _vector3(value, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected 3 numbers, got {value!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{name}: expected shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains non-finite values {a.tolist()}")
    return a


def solve_configuration(rig: RigConfig, object_position, object_acceleration=(0.0, 0.0, 0.0), *,
                        obstacles=None) -> ConfigurationResult:
    """Robot ends, joints and tensions holding the payload at one position (spec §2.5, §2.2, §2.4).

    §2.5 least tension variance placement (w_c = 0) with the load m(v̇ − g), joints by IK (spec default
    branch front/elbow-up when valid), tensions recomputed from equilibrium (never clamped).
    ``obstacles``: optional Shapes or an ObstacleSet; a cable, robot end or the payload in collision (exact
    Eq. 7 with the safety margin) makes the result infeasible with ErrorCode.COLLISION.

    Never raises: bad input (NaN, wrong shape, bad obstacles) → INVALID_GOAL; no end placement within
    reach/joint limits/separation → UNREACHABLE; tensions outside [T_min, T_max] or singular →
    TENSION_INFEASIBLE; solver not converged → UNKNOWN.
    """
    n = rig.n_robots if isinstance(rig, RigConfig) else 0
    ends, joints, tens = _nan_config(n)
    try:
        if not isinstance(rig, RigConfig):
            raise ValueError(f"rig: expected a RigConfig, got {type(rig).__name__}")
        H = _vector3(object_position, "object_position")
        acc = _vector3(object_acceleration, "object_acceleration")
        obs = None
        if obstacles is not None:
            obs = obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet.from_shapes(obstacles)
            if obs.is_batched:
                raise ValueError("obstacles: expected an unbatched obstacle set")
        _check_rig_lumped(rig)
    except (ValueError, TypeError) as exc:
        return ConfigurationResult(ends, joints, tens, False, ErrorCode.INVALID_GOAL, str(exc))
    try:
        # necessary conditions of U T = f with T_min ≤ T ≤ T_max and cables pulling upward (β > 0, §2.5):
        # f_z = Σ T_k u_kz > 0 and ‖f‖ ≤ Σ T_k ≤ n T_max
        f = st.load_vector(rig.object.mass_kg, acc, rig.gravity_mps2)
        tmax = float(rig.tension_limits_n[1])
        if f[2] <= 0.0:
            return ConfigurationResult(ends, joints, tens, False, ErrorCode.TENSION_INFEASIBLE,
                                       f"load m(a − g) = {np.round(f, 6).tolist()} N does not point upward: "
                                       f"cables cannot hold the payload")
        if np.linalg.norm(f) > n * tmax:
            return ConfigurationResult(ends, joints, tens, False, ErrorCode.TENSION_INFEASIBLE,
                                       f"load ‖m(a − g)‖ = {np.linalg.norm(f):.3f} N exceeds n·T_max = "
                                       f"{n * tmax:.3f} N")
        prob = st.anchor_problem_from_rig(rig)
        pl = st.place_anchors_problem(prob, H, acc)
        reason = str(pl.reason)
        P = np.asarray(pl.ends_m, dtype=float)
        if np.all(np.isfinite(P)):
            ends = P
            ik = kin.inverse_kinematics_rig(rig, P)
            choice = kin.choose_branches(
                kin.IKResult(ik.joints_rad[None], ik.valid[None], ik.in_shell[None], ik.on_axis[None]),
                rig.joint_limits_rad)
            joints = choice.joints_rad[0]
            A = H + rig.attachment_offsets_m[0]
            tr = st.tensions(P, A, rig.object.mass_kg, rig.tension_limits_n, acc, rig.gravity_mps2)
            tens = np.asarray(tr.tensions_n, dtype=float)
        if not bool(pl.feasible):
            if reason in _UNREACHABLE_REASONS:
                code = ErrorCode.UNREACHABLE
            elif reason in _TENSION_REASONS:
                code = ErrorCode.TENSION_INFEASIBLE
            else:
                code = ErrorCode.UNKNOWN
            return ConfigurationResult(ends, joints, tens, False, code,
                                       f"no robot-end placement at {H.tolist()}: {reason}")
        if not (np.all(choice.ok) and bool(tr.feasible)):  # the placement's own final check failed here
            why = "no IK branch within the joint limits" if not np.all(choice.ok) else f"tensions: {tr.reason}"
            code = ErrorCode.UNREACHABLE if not np.all(choice.ok) else ErrorCode.TENSION_INFEASIBLE
            return ConfigurationResult(ends, joints, tens, False, code, why)
        if obs is not None and obs.n_obstacles:
            geo = col.SystemGeometry.from_rig(rig)
            clr = col.system_clearances(H[None], P[None], np.broadcast_to(A, (1, n, 3)), obs, geo, "exact")
            if bool(clr.collides[0]):
                parts = []
                if clr.object_clearance_m[0] < 0:
                    parts.append(f"payload (clearance {clr.object_clearance_m[0]:.3f} m)")
                for k in np.nonzero(clr.cable_clearance_m[0] < 0)[0]:
                    parts.append(f"cable {k} (clearance {clr.cable_clearance_m[0, k]:.3f} m)")
                for k in np.nonzero(clr.end_clearance_m[0] < 0)[0]:
                    parts.append(f"robot end {k} (clearance {clr.end_clearance_m[0, k]:.3f} m)")
                return ConfigurationResult(ends, joints, tens, False, ErrorCode.COLLISION,
                                           "collision: " + ", ".join(parts))
        return ConfigurationResult(ends, joints, tens, True, ErrorCode.NONE, "")
    except Exception as exc:  # a service answer, never an exception escaping (spec of the node API)
        return ConfigurationResult(ends, joints, tens, False, ErrorCode.UNKNOWN,
                                   f"internal error: {type(exc).__name__}: {exc}")


def check_goal_fields(goal_m, planner_id: str = "", speed_limit_mps: float = 0.0,
                      planners: Tuple[str, ...] = ()) -> np.ndarray:
    """The checks of a MoveObject goal that need nothing but the goal: 3 finite coordinates, a known
    planner id ('' = the default), speed_limit_mps finite, >= 0 and 0 (a per-goal cap is not supported).
    Returns the goal; raises :class:`McssError` naming the field."""
    try:
        goal = np.asarray(goal_m, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise McssError(ErrorCode.INVALID_GOAL, f"goal: expected 3 numbers, got {goal_m!r}") from None
    if goal.shape != (3,) or not np.all(np.isfinite(goal)):
        raise McssError(ErrorCode.INVALID_GOAL, f"goal: coordinates must be 3 finite numbers, got {goal.tolist()}")
    if not isinstance(planner_id, str):
        raise McssError(ErrorCode.UNKNOWN_PLANNER, f"planner_id: expected a string, got {planner_id!r}")
    if planner_id and planner_id not in planners:
        raise McssError(ErrorCode.UNKNOWN_PLANNER, f"planner_id: {planner_id!r} is not one of {', '.join(planners)}")
    v = speed_limit_mps
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise McssError(ErrorCode.INVALID_GOAL, f"speed_limit_mps: must be a finite number >= 0, got {v!r}")
    if v > 0:
        raise McssError(ErrorCode.INVALID_GOAL, "speed_limit_mps: a per-goal speed cap is not supported yet; "
                                                "send 0 (the configured v_nom/v_max apply)")
    return goal


def check_move_goal(scenario: Scenario, start_m, goal_m, planner_id: str = "", speed_limit_mps: float = 0.0,
                    planners: Tuple[str, ...] = ()) -> ConfigurationResult:
    """The checks of a MoveObject goal before anything moves (the mission's, pure):
    :func:`check_goal_fields`, then start and goal inside the workspace and clear of static obstacles
    (exact Eq. 7), and a feasible configuration at the goal (reach, joint limits, tensions in [T_min,
    T_max]). Returns the goal's configuration; raises :class:`McssError` with the error code and a
    message naming the field, and nothing else for any input (fuzzed in the tests)."""
    goal = check_goal_fields(goal_m, planner_id, speed_limit_mps, planners)
    check_endpoints(scenario, start_m, goal)
    conf = solve_configuration(scenario.rig, goal)
    if not conf.feasible:
        raise McssError(conf.error_code, f"goal {goal.tolist()}: {conf.reason}")
    return conf
