"""The critics of IDWA and their Υ-normalised weighted sum (spec §6.3, Eq. 17).

Each critic is independent (the nav2 DWB pattern): it reads a :class:`CriticContext` and returns a raw
score per candidate (and optionally a per-candidate factor); :func:`score_candidates` normalises each
over the admissible set (x̂ = x / Σ x) and forms G = ι·Â + β·cos Δη·B̂ + τ·Ĉ + γ·D̂. Every critic's raw,
scaled and weighted score is kept (:class:`CriticScore`, for the ROS ``~/evaluation`` topic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Tuple

import numpy as np

from .rollout import Rollout
from .window import VelocityWindow

__all__ = ["CriticContext", "CriticScore", "HeadingCritic", "VelocityCritic", "StaticClearanceCritic",
           "DynamicClearanceCritic", "score_candidates"]

@dataclass(frozen=True, eq=False)
class CriticContext:
    """Everything a critic may read (the trajectory generator's output and the local goal)."""

    position_m: np.ndarray
    velocity_mps: np.ndarray
    target_m: np.ndarray
    window: VelocityWindow
    rollout: Rollout
    horizon_s: float
    d_cap_m: float
    a_max_mps2: float

    @property
    def velocities_mps(self) -> np.ndarray:
        return self.window.velocities_mps


@dataclass(frozen=True, eq=False)
class CriticScore:
    """One critic's scores over the N candidates: raw x(v), Υ-normalised x̂ = x / Σ_{V_r} x, per-candidate
    factor (cos Δη for the velocity critic, else 1) and the weighted contribution w·factor·x̂ to G."""

    name: str
    weight: float
    raw: np.ndarray
    scaled: np.ndarray
    factor: np.ndarray
    weighted: np.ndarray


@dataclass(frozen=True)
class HeadingCritic:
    """A(v) = π − θ(v), θ = angle between v and (P_lg − p_end(v)), p_end = p + T_p·v (§6.3; Fox heading).

    θ := π/2 for v = 0 (no direction) and θ := 0 when p_end is exactly the target."""

    name: str = "heading"

    def score(self, ctx: CriticContext):
        v = ctx.velocities_mps
        d = ctx.target_m[None, :] - (ctx.position_m[None, :] + ctx.horizon_s * v)
        nv = np.sqrt(np.einsum("ij,ij->i", v, v))
        nd = np.sqrt(np.einsum("ij,ij->i", d, d))
        dot = np.einsum("ij,ij->i", v, d)
        den = nv * nd
        cos = np.divide(dot, den, out=np.ones_like(dot), where=den > 0.0)
        theta = np.where(nv > 0.0, np.arccos(np.clip(cos, -1.0, 1.0)), 0.5 * math.pi)
        return math.pi - theta, None


@dataclass(frozen=True)
class VelocityCritic:
    """B(v) = ‖v‖ with the smoothness factor cos Δη, Δη = angle between v and v(t) (0 if v(t) = 0) (§6.3)."""

    name: str = "velocity"
    smoothness: bool = True

    def score(self, ctx: CriticContext):
        v = ctx.velocities_mps
        nv = np.sqrt(np.einsum("ij,ij->i", v, v))
        if not self.smoothness:
            return nv, None
        v0 = ctx.velocity_mps
        n0 = float(np.linalg.norm(v0))
        den = nv * n0
        cos = np.divide(v @ v0, den, out=np.ones_like(nv), where=den > 0.0)
        return nv, np.clip(cos, -1.0, 1.0)


@dataclass(frozen=True)
class StaticClearanceCritic:
    """C(v) = min(d_cap, min over the horizon of the clearance to the static obstacles) (§6.3)."""

    name: str = "static_clearance"

    def score(self, ctx: CriticContext):
        return np.minimum(ctx.d_cap_m, ctx.rollout.horizon_static().min(axis=1)), None


@dataclass(frozen=True)
class DynamicClearanceCritic:
    """D(v) = min(d_cap, min_j clearance of p(t+jΔt) to each moving obstacle predicted at t+jΔt) (§6.3)."""

    name: str = "dynamic_clearance"

    def score(self, ctx: CriticContext):
        return np.minimum(ctx.d_cap_m, ctx.rollout.horizon_dynamic().min(axis=1)), None


def score_candidates(critics: Sequence[Tuple[object, float]], ctx: CriticContext,
                     admissible: np.ndarray) -> Tuple[Tuple[CriticScore, ...], np.ndarray]:
    """Υ-normalised weighted sum (Eq. 17): each critic's raw x over the admissible set V_r is scaled to
    x̂ = x / Σ_{v'∈V_r} x(v') (0 when the sum is 0), multiplied by its weight and factor, and summed.
    Inadmissible candidates get G = −inf (their raw scores are still recorded)."""
    n = ctx.velocities_mps.shape[0]
    total = np.zeros(n)
    out = []
    for critic, weight in critics:
        raw, factor = critic.score(ctx)
        raw = np.asarray(raw, dtype=float)
        factor = np.ones(n) if factor is None else np.asarray(factor, dtype=float)
        s = float(np.sum(raw[admissible]))
        scaled = np.where(admissible, raw / s, 0.0) if s > 0.0 else np.zeros(n)
        weighted = float(weight) * factor * scaled
        total += weighted
        for arr in (raw, scaled, factor, weighted):
            arr.setflags(write=False)
        out.append(CriticScore(critic.name, float(weight), raw, scaled, factor, weighted))
    total = np.where(admissible, total, -np.inf)
    total.setflags(write=False)
    return tuple(out), total
