"""Time-sampled trajectories: time law, derivatives and metrics (spec §4.3, §10.8).

Pure numpy/scipy.  A :class:`Trajectory` is a frozen pair (t_s (N,), positions_m (N, 3)).

* Time law (§4.3) [DESIGN CHOICE]: :func:`time_parametrise` runs a path at a trapezoidal speed profile
  along arc length (v_nom, a_max; :class:`mcss_core.timelaw.TrapezoidalProfile`), sampled every
  Δt = 0.1 s with a final sample exactly at the end.
* Derivatives (§4.3): finite differences at the sample spacing, each preceded by a 5-point
  Savitzky–Golay filter (window and polynomial order are keyword options; spec default window 5,
  polynomial order 2 [DESIGN CHOICE: the spec does not give the order]).
* Metrics (§10.8): trajectory length Σ‖p_{i+1} − p_i‖; average curvature radius from the discrete
  Menger curvature, capped at ρ_cap = 10 m, averaged over interior samples and then over robots.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.interpolate import CubicSpline

from .timelaw import TrapezoidalProfile
from .validation import array, number, positive

DEFAULT_SG_WINDOW = 5
DEFAULT_SG_POLYORDER = 2
DEFAULT_CURVATURE_CAP_M = 10.0


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float, copy=True)
    arr.setflags(write=False)
    return arr


def _points(points, field: str, min_count: int = 1) -> np.ndarray:
    p = array(points, field, (None, 3))
    if p.shape[0] < min_count:
        raise ValueError(f"{field}: need at least {min_count} points, got {p.shape[0]}")
    return p


# ---------------------------------------------------------------------------------------------------
# Smoothing and derivatives
# ---------------------------------------------------------------------------------------------------

def savgol_smooth(t_s, values, window: int = DEFAULT_SG_WINDOW, polyorder: int = DEFAULT_SG_POLYORDER) -> np.ndarray:
    """Savitzky–Golay smoothing of ``values`` (N, ...) sampled at times ``t_s`` (N,) (spec §4.3).

    Each sample is replaced by the value at its own time of the least-squares polynomial of degree
    ``polyorder`` through the ``window`` samples around it (centred; at the ends the first/last full
    window is used, like scipy's ``mode="interp"``).  For uniform times this equals
    ``scipy.signal.savgol_filter(values, window, polyorder, axis=0, mode="interp")``; for non-uniform
    times (e.g. a shorter last step) the fit is done in t, so polynomials up to ``polyorder`` pass
    unchanged.  With fewer samples than the window, the window shrinks to all samples; when the window
    holds at most ``polyorder`` + 1 samples the fit interpolates and the data are returned unchanged.
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(values, dtype=float)
    if isinstance(window, bool) or int(window) != window or window < 1:
        raise ValueError(f"window: expected a positive integer, got {window!r}")
    if isinstance(polyorder, bool) or int(polyorder) != polyorder or polyorder < 0:
        raise ValueError(f"polyorder: expected a non-negative integer, got {polyorder!r}")
    if polyorder >= window:
        raise ValueError(f"polyorder: must be less than window ({window}), got {polyorder}")
    if t.ndim != 1 or y.shape[:1] != t.shape:
        raise ValueError(f"values: leading axis must match t_s {t.shape}, got {y.shape}")
    n = t.size
    w = min(int(window), n)
    p = min(int(polyorder), w - 1)
    if w <= p + 1:
        return y.copy()
    start = np.clip(np.arange(n) - w // 2, 0, n - w)
    idx = start[:, None] + np.arange(w)[None, :]                   # (N, w)
    scale = float(np.max(np.abs(t[idx] - t[:, None]))) or 1.0
    tau = (t[idx] - t[:, None]) / scale                            # (N, w) local time, conditioned
    vander = tau[..., None] ** np.arange(p + 1)                    # (N, w, p+1)
    # weights of the constant coefficient: e0^T (V^T V)^{-1} V^T
    gram = np.einsum("nwi,nwj->nij", vander, vander)
    e0 = np.zeros((n, p + 1))
    e0[:, 0] = 1.0
    coef = np.linalg.solve(gram, e0[..., None])[..., 0]            # (N, p+1)
    weights = np.einsum("nwi,ni->nw", vander, coef)                # (N, w)
    flat = y.reshape(n, -1)
    out = np.einsum("nw,nwk->nk", weights, flat[idx])
    return out.reshape(y.shape)


def finite_derivative(t_s, values, *, smooth: bool = True, window: int = DEFAULT_SG_WINDOW,
                      polyorder: int = DEFAULT_SG_POLYORDER) -> np.ndarray:
    """d(values)/dt at the samples (N, ...): optional Savitzky–Golay pass, then second-order finite
    differences at the sample spacing (central inside, one-sided at the ends; ``numpy.gradient``)."""
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(values, dtype=float)
    if t.size < 2:
        raise ValueError(f"t_s: need at least 2 samples for a derivative, got {t.size}")
    if smooth:
        y = savgol_smooth(t, y, window, polyorder)
    return np.gradient(y, t, axis=0, edge_order=2 if t.size >= 3 else 1)


# ---------------------------------------------------------------------------------------------------
# Curvature (spec §10.8)
# ---------------------------------------------------------------------------------------------------

def path_length_m(points) -> float:
    """Σ‖p_{i+1} − p_i‖ (spec §10.8)."""
    p = _points(points, "points")
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def menger_curvature(points, min_side_m: float = 1e-12) -> np.ndarray:
    """Discrete Menger curvature at interior samples (N−2,): κ_i = 4·Area(p_{i−1}, p_i, p_{i+1}) /
    (|a||b||c|) (spec §10.8).  Triangles with a side shorter than ``min_side_m`` (repeated points)
    have no defined curvature and give NaN."""
    p = _points(points, "points", 3)
    a = p[1:-1] - p[:-2]
    b = p[2:] - p[1:-1]
    c = p[2:] - p[:-2]
    la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
    twice_area = np.linalg.norm(np.cross(a, c), axis=1)
    denom = la * lb * lc
    ok = (la > min_side_m) & (lb > min_side_m) & (lc > min_side_m)
    return np.where(ok, 2.0 * twice_area / np.where(ok, denom, 1.0), np.nan)


def average_curvature_radius_m(points, cap_m: float = DEFAULT_CURVATURE_CAP_M) -> float:
    """Average of ρ_i = min(1/κ_i, ρ_cap) over interior samples (spec §10.8, Table 3).

    [DESIGN CHOICE §10.8] ρ_cap = 10 m.  Samples with undefined curvature (repeated points, e.g. a
    robot standing still) are left out; NaN if no interior sample has a defined curvature.
    """
    cap = positive(cap_m, "cap_m")
    kappa = menger_curvature(points)
    valid = np.isfinite(kappa)
    if not np.any(valid):
        return float("nan")
    k = kappa[valid]
    rho = np.minimum(np.divide(1.0, k, out=np.full_like(k, np.inf), where=k > 0.0), cap)
    return float(np.mean(rho))


def mean_average_curvature_radius_m(trajectories, cap_m: float = DEFAULT_CURVATURE_CAP_M) -> float:
    """Average curvature radius per robot, then averaged over the robots (spec §10.8).

    ``trajectories``: a sequence of Trajectory or (N_k, 3) arrays, or an array (n_r, N, 3).
    """
    items = list(trajectories) if not isinstance(trajectories, np.ndarray) else list(np.asarray(trajectories))
    if not items:
        raise ValueError("trajectories: need at least one trajectory")
    radii = [average_curvature_radius_m(tr.positions_m if isinstance(tr, Trajectory) else tr, cap_m)
             for tr in items]
    return float(np.mean(radii))


# ---------------------------------------------------------------------------------------------------
# Trajectory
# ---------------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Trajectory:
    """Positions sampled at strictly increasing finite times (spec §4.3, §10.8).

    ``t_s`` (N,), ``positions_m`` (N, 3); arrays are copied and made read-only.
    """

    t_s: np.ndarray
    positions_m: np.ndarray

    def __post_init__(self):
        t = np.asarray(self.t_s, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"t_s: expected a non-empty 1-D array, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("t_s: contains non-finite values")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("t_s: times must be strictly increasing")
        p = _points(self.positions_m, "positions_m")
        if p.shape[0] != t.size:
            raise ValueError(f"positions_m: expected {t.size} samples (as t_s), got {p.shape[0]}")
        object.__setattr__(self, "t_s", _readonly(t))
        object.__setattr__(self, "positions_m", _readonly(p))

    @property
    def n_samples(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def length_m(self) -> float:
        """Trajectory length Σ‖p_{i+1} − p_i‖ (spec §10.8)."""
        return path_length_m(self.positions_m)

    def position_at(self, t_s, method: str = "linear") -> np.ndarray:
        """Interpolated positions at times within [t_0, t_end]: (3,) for a scalar, (T, 3) for (T,)."""
        t = np.asarray(t_s, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError("t_s: contains non-finite values")
        if np.any(t < self.t_s[0]) or np.any(t > self.t_s[-1]):
            raise ValueError(f"t_s: times must lie in [{self.t_s[0]}, {self.t_s[-1]}]")
        if method == "linear":
            flat = t.reshape(-1)
            out = np.stack([np.interp(flat, self.t_s, self.positions_m[:, k]) for k in range(3)], axis=-1)
            return out.reshape(t.shape + (3,))
        if method == "cubic":
            if self.n_samples < 2:
                return np.broadcast_to(self.positions_m[0], t.shape + (3,)).copy()
            return CubicSpline(self.t_s, self.positions_m, axis=0)(t)
        raise ValueError(f"method: expected 'linear' or 'cubic', got {method!r}")

    def resample(self, dt_s: Optional[float] = None, times_s=None, method: str = "linear") -> "Trajectory":
        """Resample at ``times_s`` (strictly increasing, inside the time span) or every ``dt_s`` from t_0
        (with a final sample exactly at t_end); ``method`` 'linear' or 'cubic' (scipy CubicSpline,
        not-a-knot)."""
        if (dt_s is None) == (times_s is None):
            raise ValueError("resample: give exactly one of dt_s or times_s")
        if dt_s is not None:
            times = _uniform_times(float(self.t_s[0]), float(self.t_s[-1]), positive(dt_s, "dt_s"))
        else:
            times = np.asarray(times_s, dtype=float)
            if times.ndim != 1 or times.size < 1:
                raise ValueError(f"times_s: expected a non-empty 1-D array, got shape {times.shape}")
        return Trajectory(times, self.position_at(times, method))

    # -- derivatives (spec §4.3) ---------------------------------------------------------------------
    def derivative(self, order: int, *, smooth: bool = True, window: int = DEFAULT_SG_WINDOW,
                   polyorder: int = DEFAULT_SG_POLYORDER) -> np.ndarray:
        """order-th time derivative at the samples (N, 3), each differentiation preceded by the
        Savitzky–Golay filter when ``smooth`` (spec §4.3)."""
        if isinstance(order, bool) or int(order) != order or order < 1:
            raise ValueError(f"order: expected a positive integer, got {order!r}")
        y = self.positions_m
        for _ in range(int(order)):
            y = finite_derivative(self.t_s, y, smooth=smooth, window=window, polyorder=polyorder)
        return y

    def velocities_mps(self, **kw) -> np.ndarray:
        return self.derivative(1, **kw)

    def accelerations_mps2(self, **kw) -> np.ndarray:
        return self.derivative(2, **kw)

    def jerks_mps3(self, **kw) -> np.ndarray:
        return self.derivative(3, **kw)

    def average_curvature_radius_m(self, cap_m: float = DEFAULT_CURVATURE_CAP_M) -> float:
        return average_curvature_radius_m(self.positions_m, cap_m)


def _uniform_times(t0: float, t_end: float, dt: float) -> np.ndarray:
    """t0, t0+dt, ... below t_end, plus t_end itself (a last step within 1e-9·dt of dt is merged)."""
    span = t_end - t0
    n = int(np.floor(span / dt + 1e-9))
    times = t0 + dt * np.arange(n + 1)
    if span - n * dt > 1e-9 * dt:
        times = np.append(times, t_end)
    else:
        times[-1] = t_end
    return times


# ---------------------------------------------------------------------------------------------------
# Time law (spec §4.3)
# ---------------------------------------------------------------------------------------------------

def time_parametrise(path_points, v_nom_mps: float, a_max_mps2: float, dt_s: float = 0.1,
                     t0_s: float = 0.0) -> Trajectory:
    """Run a polyline path at a trapezoidal speed profile along arc length (spec §4.3) [DESIGN CHOICE].

    Samples at t0, t0 + dt, ... plus one sample exactly at the end time, where the position is exactly
    the last path point.  a_max bounds the acceleration along the path; at corners of the polyline the
    direction changes and the sampled acceleration also has a normal component.  A path of zero length
    gives a single sample.
    """
    pts = _points(path_points, "path_points")
    v = positive(v_nom_mps, "v_nom_mps")
    a = positive(a_max_mps2, "a_max_mps2")
    dt = positive(dt_s, "dt_s")
    t0 = number(t0_s, "t0_s")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 0.0])
    pts = pts[keep]
    s_knots = np.concatenate([[0.0], np.cumsum(seg[seg > 0.0])])
    length = float(s_knots[-1])
    if length == 0.0:
        return Trajectory(np.array([t0]), pts[:1])
    profile = TrapezoidalProfile(length, v, a)
    rel = _uniform_times(0.0, profile.duration_s, dt)
    s = profile.arc_length_at(rel)
    s[0], s[-1] = 0.0, length
    positions = np.stack([np.interp(s, s_knots, pts[:, k]) for k in range(3)], axis=-1)
    positions[0], positions[-1] = pts[0], pts[-1]
    return Trajectory(t0 + rel, positions)
