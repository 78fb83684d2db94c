"""Local target selection of IDWA (spec §6.4, Eqs. 18–19) and the stuck escape (§6.5 extension).

P_gg = Γ(s* + ℓ_look) on the unpassed part of the global path (:func:`lookahead_point`); P_lg is P_gg
when it is near and free (Eq. 18), else the best point of the Fibonacci window sphere (Eq. 19,
:func:`select_local_target`). :func:`escape_target` gives the temporary sub-goal of the stuck escape.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from mcss_core.validation import integer

from mcss_planning.tracking import PredictedObstacles

from .global_path import GlobalPath
from .params import IdwaParams
from .world import LocalWorld

__all__ = ["LocalTarget", "fibonacci_sphere", "lookahead_point", "select_local_target", "escape_target"]


def fibonacci_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors (Fibonacci lattice, spec §6.4) (n, 3)."""
    n = integer(n, "n", ge=1)
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = math.pi * (3.0 - math.sqrt(5.0)) * np.arange(n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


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


def lookahead_point(path: GlobalPath, position_m, s_min_m: float, params: IdwaParams) -> Tuple[np.ndarray, float]:
    """(P_gg, s*): the path point ℓ_look beyond the projection s* of p on the unpassed part (§6.4)."""
    s_star, _ = path.project(position_m, s_min_m)
    return path.point_at(min(path.length_m, s_star + params.lookahead_m)), s_star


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


@dataclass(frozen=True, eq=False)
class _Window:
    """The window sphere around p as both target rules see it: P_gg, the window points, their
    per-obstacle segment clearances ``seg``, endpoint clearance, Ω mask and minimum segment clearance."""

    p: np.ndarray
    p_gg: np.ndarray
    s_star: float
    points: np.ndarray
    seg: np.ndarray
    end: np.ndarray
    in_ws: np.ndarray
    seg_min: np.ndarray

    @classmethod
    def around(cls, world: LocalWorld, position_m, t_s: float, path: GlobalPath, s_min_m: float,
               predicted: PredictedObstacles, params: IdwaParams) -> "_Window":
        p = np.asarray(position_m, dtype=float).reshape(3)
        p_gg, s_star = lookahead_point(path, p, s_min_m, params)
        pts, seg, end, in_ws = _window_segments(world, p, t_s, predicted, params)
        seg_min = seg.min(axis=1) if seg.shape[1] else np.full(pts.shape[0], np.inf)
        return cls(p, p_gg, s_star, pts, seg, end, in_ws, seg_min)

    def freeze(self, valid: np.ndarray, cost: np.ndarray) -> None:
        """Make the arrays a :class:`LocalTarget` shares read-only (before a window point is picked)."""
        for arr in (self.points, valid, cost, self.seg_min):
            arr.setflags(write=False)

    def result(self, point, source: str, valid: np.ndarray, cost: np.ndarray) -> LocalTarget:
        """The :class:`LocalTarget` at ``point`` with this window's arrays."""
        return LocalTarget(np.asarray(point, dtype=float), source, self.p_gg, self.s_star, self.points, valid, cost,
                           self.seg_min)

    def clearest(self, valid: np.ndarray) -> np.ndarray:
        """The valid window point with the largest segment clearance (the fallbacks)."""
        return self.points[int(np.argmax(np.where(valid, self.seg_min, -np.inf)))]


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
    w = _Window.around(world, position_m, t_s, path, s_min_m, predicted, params)
    p, p_gg, pts, seg, seg_min = w.p, w.p_gg, w.points, w.seg, w.seg_min
    dist = float(np.linalg.norm(p_gg - p))
    valid = w.in_ws & (w.end >= params.d_infl_m)
    g1 = np.linalg.norm(pts - p, axis=1) + params.kappa_o * np.maximum(0.0, params.d_infl_m - seg).sum(axis=1)
    g1 = np.where(seg_min < 0.0, np.inf, g1)
    g2 = np.linalg.norm(p_gg - pts, axis=1)
    cost = np.where(valid, g1 + g2, np.inf)
    w.freeze(valid, cost)
    if dist <= params.window_radius_m:
        free = float(world.static_clearance(p_gg)) >= 0.0
        if free and predicted.n_obstacles:
            t_arr = t_s + dist / params.v_nom_mps
            free = float(world.dynamic_clearance(p_gg[None], [t_arr], predicted)[0]) >= 0.0
        if free:
            return w.result(p_gg, "global", valid, cost)
    if np.any(np.isfinite(cost)):
        return w.result(pts[int(np.argmin(cost))], "window", valid, cost)
    if np.any(valid):
        return w.result(w.clearest(valid), "window_fallback", valid, cost)
    return w.result(p_gg, "global_fallback", valid, cost)


def escape_target(world: LocalWorld, position_m, t_s: float, path: GlobalPath, s_min_m: float,
                  predicted: PredictedObstacles, params: IdwaParams) -> LocalTarget:
    """Temporary sub-goal for the stuck escape [DESIGN CHOICE, §6.5 extension].

    On the window sphere, among points inside Ω whose segment [p, P_ρ] does not violate Eq. 7, maximise the
    clearance-weighted progress  (‖P_gg − p‖ − ‖P_gg − P_ρ‖)·min(1, segment clearance / d_infl). If no point
    makes positive progress, back off: the valid point with the largest segment clearance ('backoff').
    With no valid point at all, P_gg is returned ('global_fallback').
    """
    w = _Window.around(world, position_m, t_s, path, s_min_m, predicted, params)
    p, p_gg, pts, seg_min = w.p, w.p_gg, w.points, w.seg_min
    valid = w.in_ws & (seg_min >= 0.0)
    progress = np.linalg.norm(p_gg - p) - np.linalg.norm(p_gg - pts, axis=1)
    weight = np.minimum(1.0, np.maximum(0.0, seg_min) / params.d_infl_m)
    score = np.where(valid, progress * weight, -np.inf)
    cost = -score
    w.freeze(valid, cost)
    if np.any(valid) and float(np.max(score)) > 0.0:
        return w.result(pts[int(np.argmax(score))], "escape", valid, cost)
    if np.any(valid):
        return w.result(w.clearest(valid), "backoff", valid, cost)
    return w.result(p_gg, "global_fallback", valid, cost)
