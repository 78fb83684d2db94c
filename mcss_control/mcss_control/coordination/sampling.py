"""The inputs of the §8.4 robot-end problem: the payload trajectory at n_s equal time steps with its
accelerations and the nominal robot ends P_k^0(u) (spec §8.3), and the cubic B-spline offset bases φ_m
that vanish at the first and last sample (spec §8.4). Pure."""
from __future__ import annotations

from typing import Optional

import numpy as np
from scipy.interpolate import BSpline

from mcss_core import statics as st
from mcss_core import trajectory as trj
from mcss_core import validation as val
from mcss_core.config import RigConfig

__all__ = ["offset_basis", "resample_object_trajectory", "nominal_placement", "fill_nominal"]


def offset_basis(n_samples: int, n_basis: int = 4) -> np.ndarray:
    """Φ (n_samples, M): M cubic B-spline bases over the samples that vanish at the first and last sample
    (spec §8.4). Clamped knot vector on s ∈ [0, 1] with M − 2 uniform interior knots gives M + 2 bases; the
    first and last (the only non-zero ones at s = 0 and s = 1) are dropped [DESIGN CHOICE]."""
    n_s = val.integer(n_samples, "n_samples", ge=3)
    M = val.integer(n_basis, "n_basis", ge=2)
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
        n_s = val.integer(n_samples, "n_samples", ge=3)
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


def fill_nominal(ends: np.ndarray, attach: np.ndarray, L: float) -> np.ndarray:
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

