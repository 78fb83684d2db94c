"""Waypoint encoding of an object path and its batched spline (spec §4.1).

A decision vector X = [w_1, ..., w_nw] (D = 3·n_w) holds the intermediate waypoints; the path is a
chord-length-parametrised natural cubic spline through [q_s, w_1, ..., w_nw, q_e], sampled at N_s points.
Everything is vectorised over the population axis: one call handles every candidate of an iteration
(the per-candidate scipy CubicSpline would be a Python loop of N calls).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcss_core.validation import integer


@dataclass(frozen=True)
class PathEncoding:
    """Maps decision vectors to waypoint polylines (spec §4.1; n_w in 3..8, default 4)."""

    start_m: np.ndarray
    goal_m: np.ndarray
    n_waypoints: int = 4
    n_samples: int = 100

    def __post_init__(self) -> None:
        integer(self.n_waypoints, "n_waypoints", ge=1, le=8)
        integer(self.n_samples, "n_samples", ge=4)
        object.__setattr__(self, "start_m", np.asarray(self.start_m, dtype=float).reshape(3))
        object.__setattr__(self, "goal_m", np.asarray(self.goal_m, dtype=float).reshape(3))

    @property
    def dim(self) -> int:
        return 3 * self.n_waypoints

    def control_points(self, X: np.ndarray) -> np.ndarray:
        """(N, D) decision vectors -> (N, n_w + 2, 3) points [q_s, w_1..w_nw, q_e]."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.dim:
            raise ValueError(f"decision vector: expected {self.dim} columns, got {X.shape[1]}")
        n = X.shape[0]
        pts = np.empty((n, self.n_waypoints + 2, 3))
        pts[:, 0] = self.start_m
        pts[:, -1] = self.goal_m
        pts[:, 1:-1] = X.reshape(n, self.n_waypoints, 3)
        return pts

    def straight_line(self) -> np.ndarray:
        """The decision vector of evenly spaced waypoints on the start-goal segment."""
        t = np.arange(1, self.n_waypoints + 1) / (self.n_waypoints + 1)
        return (self.start_m + t[:, None] * (self.goal_m - self.start_m)).reshape(-1)

    def sample(self, X: np.ndarray) -> np.ndarray:
        """(N, D) -> (N, n_samples, 3) spline samples, uniform in the chord-length parameter."""
        return natural_cubic_spline(self.control_points(X), self.n_samples)


def natural_cubic_spline(points: np.ndarray, n_samples: int) -> np.ndarray:
    """Chord-length natural cubic spline through each row of `points` (N, M, 3), batched.

    Knots s_j are cumulative chord lengths; the second derivatives m_j solve the usual tridiagonal
    system with m_0 = m_{M-1} = 0 (natural end conditions), for all candidates in one batched solve.
    Each segment becomes a cubic in t = s - s_j; samples are uniform in s over [0, s_{M-1}] and their
    segments are found by one searchsorted over all candidates. Coincident consecutive points get a
    tiny chord (1e-9 m) so the system stays regular. Equal to scipy's CubicSpline(bc_type='natural')
    on the same knots (a test checks it).
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 3 or P.shape[2] != 3 or P.shape[1] < 2:
        raise ValueError(f"points: expected (N, M>=2, 3), got {P.shape}")
    n, m, _ = P.shape
    d = P[:, 1:] - P[:, :-1]
    h = np.maximum(np.sqrt((d * d).sum(axis=2)), 1e-9)  # (n, m-1) chord lengths
    knots = np.empty((n, m))
    knots[:, 0] = 0.0
    np.cumsum(h, axis=1, out=knots[:, 1:])
    slope = d / h[:, :, None]
    M2 = np.zeros((n, m, 3))
    if m > 2:
        k = m - 2
        A = np.zeros((n, k, k))
        idx = np.arange(k)
        A[:, idx, idx] = 2.0 * (h[:, :-1] + h[:, 1:])
        A[:, idx[1:], idx[:-1]] = h[:, 1:-1]
        A[:, idx[:-1], idx[1:]] = h[:, 1:-1]
        M2[:, 1:-1] = np.linalg.solve(A, 6.0 * (slope[:, 1:] - slope[:, :-1]))
    hh = h[:, :, None]
    coef = np.empty((n, m - 1, 4, 3))  # P_j + c1 t + c2 t^2 + c3 t^3 on segment j
    coef[:, :, 0] = P[:, :-1]
    coef[:, :, 1] = slope - hh * (2.0 * M2[:, :-1] + M2[:, 1:]) / 6.0
    coef[:, :, 2] = 0.5 * M2[:, :-1]
    coef[:, :, 3] = (M2[:, 1:] - M2[:, :-1]) / (6.0 * hh)
    total = knots[:, -1]
    u = np.linspace(0.0, 1.0, n_samples)
    rows = np.arange(n)[:, None]
    offset = 2.0 * rows  # candidate i searches in [2i, 2i + 1]: one sorted array for all
    interior = knots[:, 1:-1] / total[:, None] + offset
    seg = np.searchsorted(interior.ravel(), (u[None, :] + offset).ravel(), side="right")
    seg = seg.reshape(n, n_samples) - (m - 2) * rows
    flat = seg + (m - 1) * rows
    c = coef.reshape(-1, 4, 3)[flat]  # (n, S, 4, 3)
    t = (total[:, None] * u[None, :] - knots[:, :-1].ravel()[flat])[..., None]
    return c[:, :, 0] + t * (c[:, :, 1] + t * (c[:, :, 2] + t * c[:, :, 3]))


def segment_lengths(samples: np.ndarray) -> np.ndarray:
    """(N, S, 3) -> (N, S-1) spacing ‖H_{i+1} − H_i‖ of consecutive samples."""
    d = np.diff(samples, axis=-2)
    return np.sqrt((d * d).sum(axis=-1))


def polyline_lengths(samples: np.ndarray, ds: np.ndarray = None) -> np.ndarray:
    """(N, S, 3) -> (N,) total length; the spec's L_path = Σ ‖H_{i+1} − H_i‖."""
    return (segment_lengths(samples) if ds is None else ds).sum(axis=-1)


def sample_weights(samples: np.ndarray, ds: np.ndarray = None) -> np.ndarray:
    """(N, S, 3) -> (N, S) arc-length weight of each sample (half of each adjacent spacing), so that
    Σ_i f(H_i)·w_i approximates ∫ f ds (the spec's Σ_i f(H_i)·Δs_i)."""
    ds = segment_lengths(samples) if ds is None else ds
    w = np.zeros(ds.shape[:-1] + (ds.shape[-1] + 1,))
    w[..., :-1] += 0.5 * ds
    w[..., 1:] += 0.5 * ds
    return w


def cumulative_arc_length(samples: np.ndarray, ds: np.ndarray = None) -> np.ndarray:
    """(N, S, 3) -> (N, S) arc length from the start at each sample."""
    ds = segment_lengths(samples) if ds is None else ds
    out = np.zeros(ds.shape[:-1] + (ds.shape[-1] + 1,))
    out[..., 1:] = np.cumsum(ds, axis=-1)
    return out
