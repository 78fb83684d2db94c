"""The online coordination run ahead of the arms along a planned path (issue 17: a goal that cannot be
coordinated is refused up front, never started and then faulted).

:func:`preview_path` feeds the planned poses, at their own times, to a fresh
:class:`.online.OnlineCoordinator` seeded with the measured joints, exactly as the coordinator node will
see them from the local planner's TRACK mode (same placement, continuity, joint-limit margins, step guard
and tension check; accelerations from the poses' second differences, as the local planner's Δv/Δt). The
first setpoint the coordinator would refuse ends the preview with its error code, reason and position.
What it cannot foresee: IDWA's detours around moving obstacles and the servo's lag (the arms follow the
placements, they do not sit on them). Pure: numpy and the MCSS core only.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from mcss_core import validation as val
from mcss_core.config import RigConfig
from mcss_core.errors import ErrorCode

from .online import OnlineCoordinator, OnlineParams

__all__ = ["PathPreview", "preview_path", "resample_at_period"]


@dataclass(frozen=True)
class PathPreview:
    """Outcome of :func:`preview_path`: ``feasible``; else the first refused pose ``failed_index`` (into the
    poses), its ``failed_position_m``, ``error_code`` and ``reason``. Over the poses solved: the tension range
    ``tension_range_n`` (N, from equilibrium), the largest joint speed the placements ask for
    ``max_joint_speed_radps`` (|Δφ|/Δt), and the solver's total wall time ``solve_time_s``."""

    feasible: bool
    error_code: ErrorCode
    reason: str
    failed_index: Optional[int]
    failed_position_m: Optional[np.ndarray]
    tension_range_n: tuple
    max_joint_speed_radps: float
    solve_time_s: float

    def speed_scale(self, max_joint_speed_radps: float, use: float) -> float:
        """The time-law scale s ≤ 1 that keeps the previewed joint speeds within ``use`` of the cap: running
        the path at s times its speed (its times divided by s) scales every joint speed by s and every
        acceleration by s²."""
        cap = val.positive(max_joint_speed_radps, "max_joint_speed_radps") * val.positive(use, "use")
        return 1.0 if self.max_joint_speed_radps <= cap else cap / self.max_joint_speed_radps

    def describe(self) -> str:
        if self.feasible:
            return (f"coordinated along the path: tensions {self.tension_range_n[0]:.1f}..{self.tension_range_n[1]:.1f} N, "
                    f"joint speeds up to {self.max_joint_speed_radps:.2f} rad/s")
        return (f"no coordinated formation at pose {self.failed_index} "
                f"{np.round(self.failed_position_m, 3).tolist()}: {self.reason}")


def resample_at_period(times_s: np.ndarray, values: np.ndarray, period_s: float):
    """(t (M,), values (M, ...)): ``values`` (K, ...) given at ``times_s`` (K,) resampled every ``period_s``
    from the first time, linear between the samples and the last sample held after the last time (the
    last resampled time is the first at or after it). The coordinator gets one setpoint per control
    period whatever a path's sampling: :func:`preview_path` and ``mcss replay`` see the path this way."""
    t0 = np.asarray(times_s, dtype=float)
    v0 = np.asarray(values, dtype=float)
    n = int(np.ceil((t0[-1] - t0[0]) / period_s - 1e-9))
    t = t0[0] + period_s * np.arange(n + 1)
    flat = v0.reshape(len(t0), -1)
    out = np.stack([np.interp(t, t0, flat[:, j]) for j in range(flat.shape[1])], axis=1)  # np.interp holds the end
    return t, out.reshape((len(t),) + v0.shape[1:])


def preview_path(rig: RigConfig, params: Optional[OnlineParams], joints_rad, positions_m, times_s,
                 control_period_s: float = 0.1) -> PathPreview:
    """Run the online coordination along ``positions_m`` (K,3) at ``times_s`` (K,) (strictly increasing),
    seeded with the measured ``joints_rad`` (n,3); the first pose is where the object is (not solved).

    The path is first resampled every ``control_period_s`` (the local planner's Δt), positions linear
    between the poses and the end pose held after the last, because the coordinator gets a setpoint per
    period whatever the path's sampling: the time law's last sample, a few ms after the one before, would
    otherwise turn the placement's last small adjustment into a joint speed (1.34 rad/s instead of 0.72
    on scenario 1's straight leg). ``failed_index`` counts these resampled setpoints."""
    P0 = val.array(positions_m, "positions_m", (None, 3))
    t0 = val.array(times_s, "times_s", (len(P0),))
    if len(P0) < 2:
        raise ValueError("positions_m: a path needs at least two poses")
    if np.any(np.diff(t0) <= 0.0):
        raise ValueError("times_s: must be strictly increasing")
    period = val.positive(control_period_s, "control_period_s")
    t, P = resample_at_period(t0, P0, period)
    dt = np.diff(t)
    v = np.diff(P, axis=0) / dt[:, None]  # over each interval, as the local planner's reference velocity
    acc = np.zeros_like(P)
    acc[1:-1] = np.diff(v, axis=0) / (0.5 * (dt[:-1] + dt[1:]))[:, None]  # the time law's last sample is closer
    oc = OnlineCoordinator(rig, params)
    oc.seed_from_joints(joints_rad)
    lo, hi, top, spent = np.inf, -np.inf, 0.0, 0.0
    for k in range(1, len(P)):
        q_prev = oc.joints_rad.copy()
        sol = oc.solve(P[k], acc[k], float(dt[k - 1]))
        spent += sol.solve_time_s
        if not sol.feasible:
            return PathPreview(False, sol.error_code, sol.reason, k, P[k].copy(), (lo, hi), top, spent)
        lo, hi = min(lo, float(sol.tensions_n.min())), max(hi, float(sol.tensions_n.max()))
        top = max(top, float(np.max(np.abs(sol.joints_rad - q_prev))) / float(dt[k - 1]))
    return PathPreview(True, ErrorCode.NONE, "", None, None, (lo, hi), top, spent)
