"""One velocity decision of IDWA or DWA: admissibility masks, scores and the selection (spec §6.2–§6.3).

:func:`make_decision` applies V_r (V_s ∩ V_d ∩ V_a) and the Eq. 7 discard, scores the admissible
candidates with the given critics (Eq. 17) and picks v* = argmax G. When no candidate is admissible the
least-bad one (largest minimum clearance over the horizon) is returned, flagged ``feasible=False``
[DESIGN CHOICE]. The :class:`Decision` keeps everything needed to explain it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Sequence, Tuple

import numpy as np

from .critics import CriticContext, CriticScore, score_candidates
from .rollout import Rollout
from .window import VelocityWindow

__all__ = ["Decision", "make_decision"]

@dataclass(frozen=True, eq=False)
class Decision:
    """One IDWA (or DWA) velocity decision with everything needed to explain it.

    Masks over the N candidates: ``in_window`` (V_s ∩ V_d), ``stop_ok`` (V_a), ``static_ok``/``dynamic_ok``
    (Eq. 7 over the horizon: C > 0, D > 0), ``in_workspace``; ``admissible`` = all of them (V_r minus the
    Eq. 7 violators). ``feasible`` is False when no candidate is admissible: then ``selected_index`` is
    the in-window candidate with the largest minimum clearance over the horizon (least-bad fallback).
    """

    t_s: float
    position_m: np.ndarray
    current_velocity_mps: np.ndarray
    target_m: np.ndarray
    window: VelocityWindow
    rollout: Rollout
    stop_ok: np.ndarray
    static_ok: np.ndarray
    dynamic_ok: np.ndarray
    admissible: np.ndarray
    critics: Tuple[CriticScore, ...]
    total_score: np.ndarray
    selected_index: int
    feasible: bool
    closing: bool = False
    d_min_m: float = math.inf
    weights: Dict[str, float] = field(default_factory=dict)

    @property
    def velocity_mps(self) -> np.ndarray:
        return self.window.velocities_mps[self.selected_index]

    @property
    def candidates_mps(self) -> np.ndarray:
        return self.window.velocities_mps

    @property
    def in_window(self) -> np.ndarray:
        return self.window.in_window

    @property
    def in_workspace(self) -> np.ndarray:
        return self.rollout.in_workspace

    @property
    def n_candidates(self) -> int:
        return int(np.count_nonzero(self.window.in_window))

    @property
    def n_admissible(self) -> int:
        return int(np.count_nonzero(self.admissible))

    @property
    def v_max_eff_mps(self) -> float:
        return self.window.v_max_eff_mps

    def critic(self, name: str) -> CriticScore:
        for c in self.critics:
            if c.name == name:
                return c
        raise KeyError(f"no critic named {name!r} (have {[c.name for c in self.critics]})")

    def approach_speeds_mps(self) -> np.ndarray:
        """v · unit(target − p) per candidate (N,)."""
        d = self.target_m - self.position_m
        n = float(np.linalg.norm(d))
        if n == 0.0:
            return np.zeros(self.window.velocities_mps.shape[0])
        return self.window.velocities_mps @ (d / n)

    @property
    def selected_approach_speed_mps(self) -> float:
        return float(self.approach_speeds_mps()[self.selected_index])

    def evaluation_table(self) -> Dict[str, object]:
        """Per-candidate scores for debugging / the ROS ``~/evaluation`` topic: candidates (N, 3), masks,
        and for each critic its raw, scaled and weighted score, plus the total G and the selection."""
        return {
            "t_s": self.t_s,
            "candidates_mps": self.window.velocities_mps,
            "in_window": self.window.in_window,
            "admissible": self.admissible,
            "critics": {c.name: {"weight": c.weight, "raw": c.raw, "scaled": c.scaled, "factor": c.factor,
                                 "weighted": c.weighted} for c in self.critics},
            "total": self.total_score,
            "selected_index": self.selected_index,
            "feasible": self.feasible,
        }


def make_decision(critics: Sequence[Tuple[object, float]], ctx: CriticContext, t_s: float, *,
                  closing: bool = False, d_min_m: float = math.inf) -> Decision:
    """Apply the admissibility masks (V_r and Eq. 7), score with ``critics`` and pick argmax G."""
    win, ro = ctx.window, ctx.rollout
    speeds = np.sqrt(np.einsum("ij,ij->i", win.velocities_mps, win.velocities_mps))
    stop_ok = speeds <= np.sqrt(2.0 * ctx.a_max_mps2 * ro.free_distance_m) + 1e-12
    static_ok = ro.horizon_static().min(axis=1) > 0.0
    dynamic_ok = ro.horizon_dynamic().min(axis=1) > 0.0
    admissible = win.in_window & stop_ok & static_ok & dynamic_ok & ro.in_workspace
    scores, total = score_candidates(critics, ctx, admissible)
    feasible = bool(np.any(admissible))
    if feasible:
        sel = int(np.argmax(total))
    else:
        least = np.minimum(ro.horizon_static().min(axis=1), ro.horizon_dynamic().min(axis=1))
        least = np.where(win.in_window, least, -np.inf)
        sel = int(np.argmax(least))
    for arr in (stop_ok, static_ok, dynamic_ok, admissible):
        arr.setflags(write=False)
    return Decision(float(t_s), ctx.position_m, ctx.velocity_mps, ctx.target_m, win, ro, stop_ok, static_ok,
                    dynamic_ok, admissible, scores, total, sel, feasible, closing, float(d_min_m),
                    {c.name: c.weight for c in scores})
