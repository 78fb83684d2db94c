"""What a replay measured against its plan (:mod:`mcss_control.replay`, whose docstring defines every
figure), issue 17's criteria, and the plot. Pure: no ROS import."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from mcss_core.config import RigConfig

from .plan import PlanMotion
from .run import ReplayTrace

__all__ = ["ReplayFigures", "CRITERIA", "MIN_AXIS_SPAN_M", "LAG_MIN_SPEED_MPS", "replay_figures", "plot_replay"]

#: issue 17's figures for a replay (:meth:`ReplayFigures.failed_criteria`): centre error at every plan
#: sample, R² on every axis the planned centre spans more than ``motion_axis_span_m``, the residual swing
#: (tilt in the hold), the window-averaged cable forces within ``tension_tolerance_pct`` of the plan or
#: ``tension_tolerance_weight_pct`` of the weight, whichever is larger, no slack at any physics step
CRITERIA = {"centre_error_max_mm": 5.0, "fitting_degree_min_pct": 99.5, "motion_axis_span_m": 0.05,
            "residual_swing_max_deg": 0.5, "tension_tolerance_pct": 5.0, "tension_tolerance_weight_pct": 1.0}
MIN_AXIS_SPAN_M = 1e-3  # m; an axis the planned centre spans less than this has no fitting degree
LAG_MIN_SPEED_MPS = 1e-3  # m/s; the lag is measured where the plan moves at least this fast


# -- the figures ------------------------------------------------------------------------------------------
def _interp_rows(t: np.ndarray, ts: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (J, ...) at times ``ts`` (J,) linearly interpolated at ``t`` (K,)."""
    flat = values.reshape(len(ts), -1)
    out = np.stack([np.interp(t, ts, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((len(t),) + values.shape[1:])


def _opt(x: Optional[float], digits: int) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else round(float(x), digits)


@dataclass(frozen=True)
class ReplayFigures:
    """The replay's figures (module docstring for their definitions); lengths in mm, angles in degrees,
    ``None`` where a figure does not exist (an axis without planned motion, no planned tensions)."""

    mode: str
    rig: str
    scenario: str
    duration_s: float
    hold_s: float
    n_samples: int
    fitting_degree_pct: Dict[str, Optional[float]]
    centre_error_max_mm: float
    centre_error_rms_mm: float
    lag_max_mm: Optional[float]
    tilt_max_deg: float
    residual_swing_mm: float
    tension_error_max_pct: Optional[float]
    tension_error_median_pct: Optional[float]
    slack_s: float
    below_tmin_s: float
    tension_min_n: float
    tension_max_n: float
    tension_min_limit_n: float
    start_offset_mm: float
    end_error_max_mm: float
    attachment_error_max_mm: float
    plan_joint_speed_max_radps: float
    commands_sent: int
    commands_refused: int
    command_path: Optional[str]
    residual_swing_deg: float = float("nan")
    tension_window_error_max_pct: Optional[float] = None
    tension_tolerance_ratio_max: Optional[float] = None
    tension_step_min_n: float = float("nan")
    motion_axes: Tuple[str, ...] = ()

    def to_dict(self) -> Dict[str, Any]:
        return dataclasses.asdict(self)

    def describe(self) -> List[str]:
        """The figures as the lines `mcss replay` prints."""
        def num(x, fmt):
            return "n/a" if x is None else format(x, fmt)

        how = ("servo: the graph's commands through the plant's servos" if self.mode == "servo"
               else "ideal ends: the ends exactly on the plan")
        lines = [f"mcss replay: {self.scenario} on {self.rig}, {how}; {self.duration_s:.2f} s of plan "
                 f"({self.n_samples} samples) + {self.hold_s:g} s hold"]
        if self.command_path:
            lines.append(f"  command path: {self.command_path}; {self.commands_sent} commands sent, "
                         f"{self.commands_refused} refused by the drivers; the plan asks joint speeds up to "
                         f"{self.plan_joint_speed_max_radps:.2f} rad/s")
        fd = self.fitting_degree_pct
        lines += [
            "  fitting degree R²: " + ", ".join(f"{a} " + ("n/a (no planned motion)" if fd[a] is None else
                                                          f"{fd[a]:.2f} %") for a in "xyz"),
            f"  centre error: max {self.centre_error_max_mm:.1f} mm, RMS {self.centre_error_rms_mm:.1f} mm; lag "
            f"behind the plan along the path (start offset out): max {num(self.lag_max_mm, '.2f')} mm; start offset "
            f"{self.start_offset_mm:.2f} mm",
            f"  tilt: max {self.tilt_max_deg:.3f}°",
            f"  residual swing in the {self.hold_s:g} s after the end: {self.residual_swing_mm:.2f} mm (max "
            f"deviation of the centre from its mean)",
            f"  tensions vs planned: error max {num(self.tension_error_max_pct, '.1f')} %, median "
            f"{num(self.tension_error_median_pct, '.1f')} %; achieved {self.tension_min_n:.1f}.."
            f"{self.tension_max_n:.1f} N",
            f"  slack: {self.slack_s:.2f} s with a cable at 0 N, {self.below_tmin_s:.2f} s below T_min "
            f"{self.tension_min_limit_n:g} N",
            f"  robot ends: max {self.end_error_max_mm:.1f} mm off the plan; attachment point max "
            f"{self.attachment_error_max_mm:.2f} mm",
            f"  issue 17: residual swing {self.residual_swing_deg:.3f}° (tilt in the hold); cable forces averaged "
            f"over each plan sample: error max {num(self.tension_window_error_max_pct, '.2f')} %, "
            f"{num(self.tension_tolerance_ratio_max, '.2f')} of the tolerance (5 % or 1 % of the weight); least "
            f"force at any physics step {self.tension_step_min_n:.2f} N",
            "  issue 17 criteria: " + ("all met" if not self.failed_criteria() else
                                       "NOT met: " + "; ".join(self.failed_criteria())),
        ]
        return lines

    def failed_criteria(self) -> List[str]:
        """The issue-17 figures this replay misses (empty: all met; :data:`CRITERIA`)."""
        out = []
        if self.centre_error_max_mm > CRITERIA["centre_error_max_mm"]:
            out.append(f"centre error {self.centre_error_max_mm:.2f} > {CRITERIA['centre_error_max_mm']:g} mm")
        for a in self.motion_axes:
            r2 = self.fitting_degree_pct.get(a)
            if r2 is None or r2 < CRITERIA["fitting_degree_min_pct"]:
                out.append(f"R² {a} {r2} < {CRITERIA['fitting_degree_min_pct']:g} %")
        if not self.residual_swing_deg <= CRITERIA["residual_swing_max_deg"]:
            out.append(f"residual swing {self.residual_swing_deg:.3f} > {CRITERIA['residual_swing_max_deg']:g}°")
        if self.tension_tolerance_ratio_max is None or self.tension_tolerance_ratio_max > 1.0:
            out.append(f"cable forces {self.tension_tolerance_ratio_max} of the tolerance")
        if not self.tension_step_min_n > 0.0:
            out.append(f"slack: a cable at {self.tension_step_min_n:.3f} N at some physics step")
        return out


def replay_figures(motion: PlanMotion, rig: RigConfig, trace: ReplayTrace) -> ReplayFigures:
    """The figures of ``trace`` against ``motion`` (module docstring)."""
    if not isinstance(trace, ReplayTrace):
        raise ValueError(f"trace: expected ReplayTrace, got {type(trace).__name__}")
    t = motion.t_s - motion.t_s[0]
    H = motion.object_m
    c = _interp_rows(t, trace.pose_t_s, trace.object_m)
    err = c - H
    # fitting degree per axis
    fd: Dict[str, Optional[float]] = {}
    for j, axis in enumerate("xyz"):
        span = float(np.ptp(H[:, j]))
        ss_tot = float(np.sum((H[:, j] - H[:, j].mean()) ** 2))
        fd[axis] = None if span < MIN_AXIS_SPAN_M else \
            round(100.0 * (1.0 - float(np.sum(err[:, j] ** 2)) / ss_tot), 3)
    dist = np.linalg.norm(err, axis=1)
    # the lag along the planned direction of motion
    v = np.gradient(H, t, axis=0)
    speed = np.linalg.norm(v, axis=1)
    moving = speed >= LAG_MIN_SPEED_MPS
    lag = None
    if np.any(moving):
        dyn = err[moving] - err[0]  # the motion's part: the start offset (the cables' static sag) taken out
        lag = float(np.max(-np.einsum("ij,ij->i", dyn, v[moving] / speed[moving, None]))) * 1e3
    # the residual swing over the hold
    after = trace.pose_t_s > t[-1] + 1e-9
    tail = trace.object_m[after]
    swing = float(np.linalg.norm(tail - tail.mean(axis=0), axis=1).max()) * 1e3 if len(tail) else float("nan")
    # tensions
    T_ach = _interp_rows(t, trace.tension_t_s, trace.tensions_n)
    T_plan = motion.tensions_n
    ok = np.isfinite(T_plan) & (T_plan > 0.0)
    e_max = e_med = None
    if np.any(ok):
        rel = 100.0 * np.abs(T_ach[ok] - T_plan[ok]) / T_plan[ok]
        e_max, e_med = float(rel.max()), float(np.median(rel))
    forces = trace.tensions_n[1:]
    tmin = float(rig.tension_limits_n[0])
    slack = float(np.count_nonzero(np.any(forces <= 0.0, axis=1))) * trace.tick_s
    below = float(np.count_nonzero(np.any(forces < tmin, axis=1))) * trace.tick_s
    # issue 17: the cable forces averaged over each plan sample's window (the tick means whose midpoints
    # fall within half a sample period of it) against the plan, with the tolerance
    dt_plan = float(np.median(np.diff(t))) if len(t) > 1 else trace.tick_s
    tt = trace.tension_t_s[1:]
    lo_i = np.searchsorted(tt, t - 0.5 * dt_plan, side="left")
    hi_i = np.searchsorted(tt, t + 0.5 * dt_plan, side="right")
    csum = np.concatenate([np.zeros((1, forces.shape[1])), np.cumsum(forces, axis=0)])
    cnt = np.maximum(hi_i - lo_i, 1)[:, None]
    T_win = (csum[hi_i] - csum[lo_i]) / cnt
    w_err = w_ratio = None
    if np.any(ok):
        weight = rig.object.mass_kg * rig.gravity_mps2
        dT = np.abs(T_win[ok] - T_plan[ok])
        w_err = float(np.max(100.0 * dT / T_plan[ok]))
        tol = np.maximum(CRITERIA["tension_tolerance_pct"] / 100.0 * T_plan[ok],
                         CRITERIA["tension_tolerance_weight_pct"] / 100.0 * weight)
        w_ratio = float(np.max(dT / tol))
    step_min = float(np.min(trace.tensions_step_min_n[1:])) if trace.tensions_step_min_n is not None \
        else float("nan")
    swing_deg = math.degrees(float(trace.tilt_rad[after].max())) if np.any(after) else float("nan")
    axes = tuple(a for j, a in enumerate("xyz") if float(np.ptp(H[:, j])) > CRITERIA["motion_axis_span_m"])
    ends = _interp_rows(t, trace.pose_t_s, trace.ends_m)
    att = _interp_rows(t, trace.pose_t_s, trace.attachment_m)
    offs = np.asarray(rig.attachment_offsets_m, dtype=float)[0]
    sp_dt = np.diff(trace.setpoint_t_s)  # the joint speeds the plan asks for, setpoint to setpoint
    plan_speed = float(np.max(np.abs(np.diff(trace.setpoint_joints_rad, axis=0)) / sp_dt[:, None, None]))
    return ReplayFigures(
        mode=trace.mode, rig=rig.name, scenario=motion.scenario, duration_s=round(motion.duration_s, 4),
        hold_s=trace.hold_s, n_samples=len(t), fitting_degree_pct=fd,
        centre_error_max_mm=round(float(dist.max()) * 1e3, 4),
        centre_error_rms_mm=round(float(np.sqrt(np.mean(dist ** 2))) * 1e3, 4),
        lag_max_mm=_opt(lag, 4), tilt_max_deg=round(math.degrees(float(trace.tilt_rad.max())), 4),
        residual_swing_mm=round(swing, 4), tension_error_max_pct=_opt(e_max, 3),
        tension_error_median_pct=_opt(e_med, 3), slack_s=round(slack, 3), below_tmin_s=round(below, 3),
        tension_min_n=round(float(forces.min()), 3), tension_max_n=round(float(forces.max()), 3),
        tension_min_limit_n=tmin, start_offset_mm=round(float(np.linalg.norm(trace.object_m[0] - H[0])) * 1e3, 4),
        end_error_max_mm=round(float(np.linalg.norm(ends - motion.ends_m, axis=-1).max()) * 1e3, 4),
        attachment_error_max_mm=round(float(np.linalg.norm(att - motion.attachments_m(offs), axis=1).max()) * 1e3, 4),
        plan_joint_speed_max_radps=round(plan_speed, 4), commands_sent=trace.commands_sent,
        commands_refused=trace.commands_refused,
        command_path=trace.path.describe(rig) if trace.path is not None else None,
        residual_swing_deg=round(swing_deg, 4), tension_window_error_max_pct=_opt(w_err, 3),
        tension_tolerance_ratio_max=_opt(w_ratio, 4), tension_step_min_n=round(step_min, 4), motion_axes=axes)


# -- the plot ---------------------------------------------------------------------------------------------
def plot_replay(motion: PlanMotion, trace: ReplayTrace, figures: ReplayFigures, out_path) -> Path:
    """Planned vs achieved: the path seen from above, the centre's coordinates, the cable tensions and
    the tilt over time (matplotlib, Agg backend); written to ``out_path`` (PNG), returned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_path)
    t = motion.t_s - motion.t_s[0]
    H = motion.object_m
    fig, ax = plt.subplots(2, 2, figsize=(13, 8.5))
    a = ax[0, 0]
    a.plot(H[:, 0], H[:, 1], "k--", lw=1.2, label="planned centre")
    a.plot(trace.object_m[:, 0], trace.object_m[:, 1], "C3", lw=1.0, label="achieved centre")
    a.plot(H[0, 0], H[0, 1], "ko", ms=4)
    a.set_xlabel("x (m)")
    a.set_ylabel("y (m)")
    a.set_aspect("equal", adjustable="datalim")
    a.set_title("path, from above")
    a.legend(fontsize=8)
    a = ax[0, 1]
    for j, axis in enumerate("xyz"):
        a.plot(t, H[:, j], f"C{j}--", lw=1.2, label=f"{axis} planned")
        a.plot(trace.pose_t_s, trace.object_m[:, j], f"C{j}", lw=0.9, label=f"{axis} achieved")
    a.axvline(t[-1], color="grey", lw=0.8, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("centre (m)")
    fd = figures.fitting_degree_pct
    a.set_title("centre; R² " + ", ".join(f"{k} {'n/a' if v is None else f'{v:.2f} %'}" for k, v in fd.items()))
    a.legend(fontsize=7, ncol=3)
    a = ax[1, 0]
    for k in range(motion.n_robots):
        a.plot(t, motion.tensions_n[:, k], f"C{k}--", lw=1.2, label=f"cable {k + 1} planned")
        a.plot(trace.tension_t_s, trace.tensions_n[:, k], f"C{k}", lw=0.7, label=f"cable {k + 1} achieved")
    a.axhline(figures.tension_min_limit_n, color="grey", lw=0.8, ls=":")
    a.axvline(t[-1], color="grey", lw=0.8, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("tension (N)")
    a.set_title(f"tensions; error max {figures.tension_error_max_pct} %, median {figures.tension_error_median_pct} %")
    a.legend(fontsize=7, ncol=2)
    a = ax[1, 1]
    a.plot(trace.pose_t_s, np.degrees(trace.tilt_rad), "C4", lw=0.9, label="tilt (deg)")
    err = np.linalg.norm(_interp_rows(t, trace.pose_t_s, trace.object_m) - H, axis=1) * 1e3
    b = a.twinx()
    b.plot(t, err, "C1", lw=0.9, label="centre error (mm)")
    a.axvline(t[-1], color="grey", lw=0.8, ls=":")
    a.set_xlabel("t (s)")
    a.set_ylabel("tilt (deg)", color="C4")
    b.set_ylabel("centre error (mm)", color="C1")
    a.set_title(f"tilt max {figures.tilt_max_deg:.2f}°, centre error max {figures.centre_error_max_mm:.1f} mm")
    fig.suptitle(f"mcss replay ({figures.mode}): {figures.scenario} on {figures.rig}")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
