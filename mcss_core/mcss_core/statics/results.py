"""Result types of the statics solvers (spec §2.4, §2.5), their reason codes and the tolerances that
classify a solution.

Tensions are always equilibrium solutions; they are NEVER clamped. A solution outside [T_min, T_max] (or a
geometry without a solution) is returned as it is and flagged infeasible with a reason code.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["REASON_NAMES", "OK", "SINGULAR", "OUT_OF_PLANE", "NEGATIVE", "SLACK", "OVER_LIMIT", "RESIDUAL_TOL_N",
           "TENSION_TOL_N", "DET_TOL", "TensionResult", "reason_codes", "ForwardStaticsResult", "ANCHOR_REASONS",
           "AnchorPlacement"]

# reason codes
REASON_NAMES = ("ok", "singular", "out_of_plane", "negative", "slack", "over_limit")
OK, SINGULAR, OUT_OF_PLANE, NEGATIVE, SLACK, OVER_LIMIT = range(6)

RESIDUAL_TOL_N = 1e-9  # equilibrium residual accepted as exact (out-of-plane test for n = 2)
TENSION_TOL_N = 1e-9  # rounding allowance on the bounds for a bounded (active-set) solution
DET_TOL = 1e-9  # |det U| of unit vectors (n = 3) / third singular value (n ≥ 4): singular below this


class _Reasons:
    """The ``reason`` names of a result's ``reason_code`` (table ``_REASONS`` of the class)."""

    _REASONS = ()  # the reason names, set by each result class

    @property
    def reason(self) -> np.ndarray:
        return np.asarray(self._REASONS, dtype=object)[self.reason_code]


@dataclass(frozen=True)
class TensionResult(_Reasons):
    """Cable tensions from equilibrium (spec §2.4); never clamped.

    tensions_n (…, n); feasible (…) — exact equilibrium with T_min ≤ T ≤ T_max; reason_code (…) index
    into REASON_NAMES (priority singular > out_of_plane > negative > slack > over_limit); residual_n (…)
    the equilibrium residual ‖U T − f‖ (force rows, or the 6-row wrench for the rigid body).
    """

    _REASONS = REASON_NAMES

    tensions_n: np.ndarray
    feasible: np.ndarray
    reason_code: np.ndarray
    residual_n: np.ndarray


def reason_codes(T, tmin, tmax, singular, out_of_plane, tol=TENSION_TOL_N):
    """Reason code per sample (see :class:`TensionResult`) of tensions T (…, n) for the given masks."""
    code = np.full(T.shape[:-1], OK, dtype=np.int8)
    over = np.any(T > tmax + tol, axis=-1)
    slack = np.any(T < tmin - tol, axis=-1)
    neg = np.any(T < 0.0, axis=-1)
    for mask, c in ((over, OVER_LIMIT), (slack, SLACK), (neg, NEGATIVE), (out_of_plane, OUT_OF_PLANE),
                    (singular, SINGULAR)):
        code = np.where(mask, c, code)
    return code


@dataclass(frozen=True)
class ForwardStaticsResult:
    """Static equilibrium pose for given robot ends (spec §2.4 forward solver)."""

    com_m: np.ndarray
    euler_rad: np.ndarray
    rotation: np.ndarray
    attachments_m: np.ndarray
    cable_lengths_m: np.ndarray
    tensions: TensionResult
    success: bool
    message: str


ANCHOR_REASONS = ("ok", "unreachable", "reach", "joint_limits", "separation", "singular", "out_of_plane",
                  "negative", "slack", "over_limit", "not_converged")


@dataclass(frozen=True)
class AnchorPlacement(_Reasons):
    """Robot-end placement for payload positions (spec §2.5).

    ends_m (…, n, 3); tensions_n (…, n) exact equilibrium tensions (never clamped); feasible (…);
    reason_code (…) index into ANCHOR_REASONS; objective (…) Var(T)/T̄² + w_c Σ‖P − P_prev‖²/L²;
    attachment_m (…, 3); angles_rad (…, n, 2) = (ψ_k, β_k); residual_n (…) equilibrium residual.
    """

    _REASONS = ANCHOR_REASONS

    ends_m: np.ndarray
    tensions_n: np.ndarray
    feasible: np.ndarray
    reason_code: np.ndarray
    objective: np.ndarray
    attachment_m: np.ndarray
    angles_rad: np.ndarray
    residual_n: np.ndarray
