"""The velocity window of IDWA and DWA: candidate generation over V_s ∩ V_d (spec §6.2, Eq. 16).

The candidates are the n_v³ tensor grid over the per-axis dynamic window, with the norm part of V_s and
the proximity-scaled speed limit v_max,eff (§6.2 improvement, :func:`proximity_speed_limit`).
:func:`window_axes` and :func:`window_from_axes` are the two halves of :func:`velocity_window`, so that
the planner can bound the window box before it knows v_max,eff.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from mcss_core.validation import array, integer

__all__ = ["VelocityWindow", "velocity_window", "window_axes", "window_from_axes", "proximity_speed_limit"]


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


def window_axes(v: np.ndarray, dv: float, vmax: float, n_v: int) -> Tuple[np.ndarray, np.ndarray]:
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


def window_from_axes(axes: np.ndarray, ib: np.ndarray, v: np.ndarray, dv: float, vmax: float,
                     veff: float) -> VelocityWindow:
    """The window of the grid ``axes`` (3, n_v) with braking indices ``ib``: the norm part of V_s,
    ‖v‖ <= min(v_max, max(v_max,eff, ‖v(t)‖ − dv)), with the braking candidate always kept."""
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
    v = array(np.reshape(v_now, 3), "v_now")
    dv = float(a_max_mps2) * float(dt_w_s)
    vmax = float(v_max_mps)
    veff = vmax if v_max_eff_mps is None else min(vmax, float(v_max_eff_mps))
    axes, ib = window_axes(v, dv, vmax, integer(n_v, "n_v", ge=2))
    return window_from_axes(axes, ib, v, dv, vmax, veff)


def proximity_speed_limit(v_max_mps: float, d_min_m: float, d_cap_m: float, floor: float = 0.4) -> float:
    """v_max,eff = v_max·(floor + (1 − floor)·min(1, d_min/d_cap)) (spec §6.2 improvement, floor 0.4)."""
    ratio = min(1.0, max(0.0, float(d_min_m)) / float(d_cap_m)) if math.isfinite(d_min_m) else 1.0
    return float(v_max_mps) * (floor + (1.0 - floor) * ratio)
