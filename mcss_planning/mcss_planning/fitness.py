"""The fitness F_obj of an object path (spec §4.2), batched over the population.

F_obj = L_path + w_col·P_col + w_st·P_st + w_bd·P_bd [+ w_dyn·P_dyn]

* P_col: ∫ penetration of the payload into static obstacles ds. The payload is its true shape
  (vertical cylinder or sphere) in the default 'exact' collision model, or Table 1 bounding spheres in
  'paper' mode (Eq. 7, the paper's distance–size criterion); the rig's safety margin s_th is added in
  both, so a path with P_col = 0 keeps at least s_th of clearance.
* P_st: ∫ max(0, S_th − S_c(H)) ds with S_c from a stability function (the cached map of §2.5/§5.5).
* P_bd: ∫ distance of the centre outside the workspace box ds, where the floor of the box is raised by
  the payload's half height + s_th (the floor is a physical surface; the payload may not dip into it).
* P_dyn: ∫ penetration into the moving obstacles at the time each sample is reached ds (planners that
  know the obstacles' motion; the time of a spline sample on the executed time law, or the actual stamps of an
  executed trajectory, spec §7). [DESIGN CHOICE] the time of a sample is that of the trapezoidal time law
  the path is executed with (mcss_core.timelaw.trapezoid_time_of_arc), not s/v_nom, so the space–time
  check matches the run.

The integrals are sums over samples weighted by their arc length (path.sample_weights), so every
penalty is in metres × metres-of-path and vanishes exactly on feasible paths: fitness == length then.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Union

import numpy as np

from mcss_core.world import World
from mcss_core.config import Scenario
from mcss_core.geometry import (BodyPenetration, Sphere, body_distances, body_penetration_sums,
                                moving_body_penetration_sums)
from mcss_core.timelaw import trapezoid_time_of_arc
from mcss_core.validation import one_of, positive

from .optim.problem import Evaluation, Problem
from .path import PathEncoding, cumulative_arc_length, polyline_lengths, sample_weights, segment_lengths

StabilityFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class FitnessWeights:
    """Penalty weights of F_obj (spec §4.2 defaults, m⁻¹) and the stability threshold S_th (Eq. 13)."""

    collision_per_m: float = 1000.0
    stability_per_m: float = 100.0
    bounds_per_m: float = 1000.0
    dynamic_per_m: float = 1000.0
    stability_threshold: float = 0.6


@dataclass(frozen=True)
class FitnessTerms:
    """Every term of F_obj for N paths (arrays of shape (N,))."""

    fitness: np.ndarray
    length_m: np.ndarray
    collision: np.ndarray
    stability_deficit: np.ndarray
    bounds: np.ndarray
    dynamic: np.ndarray
    min_stability: np.ndarray
    min_static_clearance_m: np.ndarray
    min_dynamic_clearance_m: np.ndarray


class PathFitness:
    """F_obj for a scenario; `problem()` wraps it as an optimiser Problem over the waypoint vector."""

    def __init__(self, scenario: Union[Scenario, World], encoding: PathEncoding, *, collision_mode: str = "exact",
                 stability: Optional[StabilityFn] = None, include_dynamic: bool = False,
                 v_nom_mps: float = 0.3, a_max_mps2: float = 0.5, weights: FitnessWeights = FitnessWeights(),
                 cuboid_divisor: float = 2.0, continuous: bool = True,
                 anchors: Optional[Callable[[np.ndarray], np.ndarray]] = None):
        one_of(collision_mode, "collision_mode", ("exact", "paper"))
        positive(v_nom_mps, "v_nom_mps")
        self.world = scenario if isinstance(scenario, World) else World(scenario)
        scenario = self.world.scenario
        self.scenario = scenario
        self.encoding = encoding
        self.collision_mode = collision_mode
        self.stability = stability
        self.include_dynamic = include_dynamic and bool(scenario.dynamic_obstacles)
        self.v_nom_mps = float(v_nom_mps)
        self.a_max_mps2 = float(a_max_mps2)
        self.continuous = bool(continuous)
        self.anchors = anchors
        self.weights = weights
        self.cuboid_divisor = cuboid_divisor
        self.geometry = self.world.geometry
        self.body = self.geometry.object_body
        self.margin_m = scenario.rig.safety_margin_m
        rig = scenario.rig
        self._attach = np.asarray(rig.attachment_offsets_m, dtype=float)[0]
        self._cable_size = float(rig.cable.radius_m) + self.margin_m
        self._end_body = Sphere((0.0, 0.0, 0.0), float(rig.robot_end_radius_m))
        self.static = self.world.static
        self._moving = self.world.dynamic_template
        self.lo = np.asarray(scenario.workspace.min_m, dtype=float)
        self.hi = np.asarray(scenario.workspace.max_m, dtype=float)
        # The workspace floor (z = min z) is physical: the payload's lowest point keeps s_th above it
        # [DESIGN CHOICE; the other faces of the box bound the centre only, as in spec §4.2].
        self.floor_z_m = float(self.lo[2]) + self._body_half_height() + self.margin_m
        self.centre_lo = self.lo.copy()
        self.centre_lo[2] = max(self.lo[2], self.floor_z_m)

    def _body_half_height(self) -> float:
        b = self.body
        return float(b.radius_m) if not hasattr(b, "height_m") else 0.5 * float(b.height_m)

    # -- clearances ------------------------------------------------------------------------------
    def static_clearance(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) payload centres -> (...,) clearance to the nearest static obstacle, m (Eq. 7:
        negative = collision; s_th included)."""
        pts = np.asarray(points, dtype=float)
        if len(self.static) == 0:
            return np.full(pts.shape[:-1], np.inf)
        d = body_distances(pts, self.body, self.static, self.collision_mode, self.cuboid_divisor)
        return d.min(axis=-1) - self.margin_m

    def point_penetration_checker(self) -> Callable[[float, float, float], float]:
        """A scalar callable (x, y, z) -> Σ penetration of the payload at that centre into the static
        obstacles' safety margins (0 = valid), for planners that test one state at a time (OMPL)."""
        return BodyPenetration(self.body, self.static, self.margin_m, self.collision_mode, self.cuboid_divisor)

    def dynamic_clearance(self, points: np.ndarray, times_s: np.ndarray) -> np.ndarray:
        """(..., 3) centres at times (...) -> (...,) clearance to the nearest moving obstacle, m."""
        pts = np.asarray(points, dtype=float)
        t = np.asarray(times_s, dtype=float)
        if not self.scenario.dynamic_obstacles:
            return np.full(pts.shape[:-1], np.inf)
        flat_t = t.reshape(-1)
        refs = self.world.dynamic_reference_points(flat_t)
        moving = self._moving.at_positions(refs)  # (T, n, 3) centres
        d = body_distances(pts.reshape(-1, 1, 3), self.body, moving, self.collision_mode,
                           self.cuboid_divisor)  # (T, 1, n)
        return d.min(axis=-1).reshape(pts.shape[:-1]) - self.margin_m

    # -- F_obj -----------------------------------------------------------------------------------
    def terms_of_samples(self, samples: np.ndarray, times_s: Optional[np.ndarray] = None,
                         with_dynamic: Optional[bool] = None, detailed: bool = True) -> FitnessTerms:
        """F_obj terms of N sampled paths (N, S, 3); `times_s` (N, S) are the sample times (default
        s/v_nom). `with_dynamic` overrides whether P_dyn is included. `detailed=False` (the optimiser's
        hot path) skips the minimum static clearance, which F_obj does not need (reported as NaN).

        P_col sums the penetration over every obstacle (Σ_ℓ δ(H_i, Θ_ℓ), spec §4.2)."""
        H = np.asarray(samples, dtype=float)
        if H.ndim == 2:
            H = H[None]
        ds = segment_lengths(H)
        w = sample_weights(H, ds)
        length = polyline_lengths(H, ds)
        wt = self.weights
        if detailed:
            clear = self.static_clearance(H)
            clear_min = clear.min(axis=1)
        else:
            clear_min = np.full(H.shape[0], np.nan)
        # Conservative continuous check [DESIGN CHOICE]: distance is 1-Lipschitz, so a sample whose
        # clearance exceeds half the spacing to its neighbours keeps the whole stretch between them clear.
        # Without it the optimiser hides penetrations between the N_s samples.
        half_gap = np.zeros(H.shape[:2])
        half_gap[:, :-1] = 0.5 * ds
        half_gap[:, 1:] = np.maximum(half_gap[:, 1:], 0.5 * ds)
        margin = self.margin_m + half_gap if self.continuous else np.full(H.shape[:2], self.margin_m)
        pen = body_penetration_sums(H.reshape(-1, 3), self.body, self.static, margin.reshape(-1),
                                    self.collision_mode, self.cuboid_divisor).reshape(H.shape[:2])
        if self.anchors is not None:
            pen = pen + self.cable_and_end_penetration(H)
        p_col = (pen * w).sum(axis=1)
        outside = np.maximum(np.maximum(self.centre_lo - H, H - self.hi), 0.0)
        p_bd = (np.sqrt((outside * outside).sum(axis=2)) * w).sum(axis=1)
        if self.stability is not None:
            s_c = np.asarray(self.stability(H.reshape(-1, 3)), dtype=float).reshape(H.shape[:2])
            p_st = (np.maximum(0.0, wt.stability_threshold - s_c) * w).sum(axis=1)
            s_min = s_c.min(axis=1)
        else:
            p_st = np.zeros(H.shape[0])
            s_min = np.full(H.shape[0], np.nan)
        use_dyn = self.include_dynamic if with_dynamic is None else (with_dynamic and
                                                                     bool(self.scenario.dynamic_obstacles))
        if use_dyn:
            if times_s is None:
                s_arc = cumulative_arc_length(H, ds)
                t = trapezoid_time_of_arc(s_arc, s_arc[:, -1:], self.v_nom_mps, self.a_max_mps2)
            else:
                t = np.asarray(times_s, float)
            t = t.reshape(H.shape[:2])
            refs = self.world.dynamic_reference_points(t.reshape(-1))
            dpen = moving_body_penetration_sums(H.reshape(-1, 3), self.body, self._moving, refs,
                                                self.margin_m, self.collision_mode,
                                                self.cuboid_divisor).reshape(H.shape[:2])
            p_dyn = (dpen * w).sum(axis=1)
            dmin = (self.dynamic_clearance(H, t).min(axis=1) if detailed
                    else np.full(H.shape[0], np.nan))
        else:
            p_dyn = np.zeros(H.shape[0])
            dmin = np.full(H.shape[0], np.nan)
        fitness = (length + wt.collision_per_m * p_col + wt.stability_per_m * p_st
                   + wt.bounds_per_m * p_bd + wt.dynamic_per_m * p_dyn)
        return FitnessTerms(fitness=fitness, length_m=length, collision=p_col, stability_deficit=p_st,
                            bounds=p_bd, dynamic=p_dyn, min_stability=s_min,
                            min_static_clearance_m=clear_min, min_dynamic_clearance_m=dmin)

    def cable_and_end_penetration(self, H: np.ndarray) -> np.ndarray:
        """(N, S) penetration of the cables and robot-end spheres into the static obstacles, with the ends
        the anchors function gives for each sample [DESIGN CHOICE: the spec keeps this check off in the
        global stage; `mcss plan` turns it on because the coordination stage cannot clear a cable that the
        object path forces through an obstacle]. Cables are capsules (radius r_c + s_th) from the lumped
        attachment to the end, tested against the obstacles' bounding spheres (conservative and cheap);
        ends are spheres (r_e + s_th) with exact distances. Samples without an anchor solution add nothing
        here (the stability term already penalises them)."""
        K = H.shape[0] * H.shape[1]
        pts = H.reshape(K, 3)
        E = np.asarray(self.anchors(pts), dtype=float)  # (K, n, 3)
        ok = np.all(np.isfinite(E), axis=(1, 2))
        out = np.zeros(K)
        if len(self.static) == 0 or not ok.any():
            return out.reshape(H.shape[:2])
        A = pts[ok] + self._attach
        Eo = E[ok]
        C = self.static.centers_m
        R = self.static.bounding_radii(2.0)
        AP = Eo - A[:, None, :]                                      # (k, n, 3)
        AC = C[None, :, :] - A[:, None, :]                           # (k, m, 3)
        t = np.einsum("knd,kmd->knm", AP, AC) / np.maximum((AP * AP).sum(axis=2), 1e-12)[:, :, None]
        t = np.clip(t, 0.0, 1.0)
        closest = A[:, None, None, :] + t[..., None] * AP[:, :, None, :]   # (k, n, m, 3)
        d = np.sqrt(((closest - C[None, None]) ** 2).sum(axis=3)) - R[None, None, :]
        cab = np.maximum(0.0, self._cable_size - d).sum(axis=(1, 2))
        endpen = body_penetration_sums(Eo.reshape(-1, 3), self._end_body, self.static, self.margin_m,
                                       "exact").reshape(Eo.shape[:2]).sum(axis=1)
        out[ok] = cab + endpen
        return out.reshape(H.shape[:2])

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Optimiser callback: (N, D) waypoint vectors -> fitness and path stability min S_c."""
        terms = self.terms_of_samples(self.encoding.sample(X), detailed=False)
        return Evaluation(fitness=terms.fitness,
                          stability=None if self.stability is None else terms.min_stability)

    def problem(self) -> Problem:
        """The waypoints live in the workspace box (spec §4.1)."""
        n = self.encoding.n_waypoints
        return Problem(name=f"path:{self.scenario.name}", lower=np.tile(self.lo, n),
                       upper=np.tile(self.hi, n), evaluate=self.evaluate,
                       stability_threshold=self.weights.stability_threshold)
