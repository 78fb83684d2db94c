"""Result types of the force–position coordination: :class:`CoordinationResult` of the offline §8.4
robot-end optimisation, :class:`ConfigurationResult` of one payload state, and the Table 3 columns
(spec §8.5, §10.5, §10.8). Pure."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

import numpy as np

from mcss_core.errors import ErrorCode
from mcss_planning.optim import OptimResult

__all__ = ["CoordinationResult", "ConfigurationResult", "Table3Metrics", "table3_metrics"]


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
    #: rad: the start formation's turn about the vertical that kept the nominal's joints continuous
    #: (0: the default start; None: no start tried did; sampling.continuous_nominal)
    nominal_start_rotation_rad: Optional[float] = 0.0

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
