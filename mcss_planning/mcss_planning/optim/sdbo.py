"""SDBO: the stable dung beetle optimiser (spec §5.2–§5.7), built on :mod:`.dbo`.

Five improvements over DBO (spec §5.1), each switchable for ablation (all on by default):

``obl``          opposition-based initialisation, Eq. 8: P ~ U, OP = lb + ub − P (1 − u in unit space);
                 one call evaluates the 2N points; the N fittest are kept. [DESIGN CHOICE] they keep their
                 order in P ∪ OP (not sorted by fitness), so the role assignment stays random as in DBO.
``sca``          sine–cosine update, Eqs. 9–11, replacing DBO Eq. 7 for the last thieves (indices 26–30
                 for N = 30). [DESIGN CHOICE] for other N the number of SCA members is round(5·N/30)
                 (at least 1, at most all thieves), or ``sca_members``.
                 w = w_max − (w_max − w_min)·t/T (Eq. 9), s1 = a·exp(−c·t/T) (Eq. 10), per dimension
                 s2 ~ U(0, 2π), s3 ~ U(−2, 2), s4 ~ U(−1, 1) [PAPER], sin if s4 < 0 else cos [DESIGN
                 CHOICE]; P = X^b; clipped to the bounds. ``sca_original_ranges=True``: Mirjalili's
                 r3 ~ U(0, 2), r4 ~ U(0, 1) with threshold 0.5.
``mutation``     optimal-individual mutation, Eq. 12, once per iteration after the greedy update, greedy
                 acceptance (one extra evaluation): ``mutation_operator`` 'cauchy_rel' (default,
                 X_b + X_b⊙tan(π(rand − 0.5))), 'gauss_rel' (X_b⊙(1 + N(0,1))), 'cauchy_abs'
                 (X_b + σ_m·(ub − lb)⊙tan(π(rand − 0.5)), σ_m = ``mutation_sigma`` = 0.05).
                 ``mutation_replace_worst=True`` also overwrites the worst memory with an accepted X_m
                 (the optional variant of spec §5.4).
``stability``    stability-constrained update, Eq. 15: a trial with S_c < S_th is pulled toward X^b,
                 X̃ + ε_c·(1 − S_c/S_th)·r⊙(X^b − X̃), r ~ U(0,1)^D, clipped; the moved trials are
                 re-evaluated in one batched call. Needs ``Evaluation.stability``; a problem that returns
                 None raises ValueError (never a silent skip).
                 ``stability_target`` [DESIGN CHOICE, default 'best' = the spec's X^b]: 'best_stable'
                 pulls toward the best memory with S_c >= S_th instead whenever X^b itself is unstable
                 (identical to 'best' while X^b is stable, the case the spec assumes). Why it exists:
                 on a half-space test (S_c = 0 for x_0 < 0, sphere toward an unstable point, P_st-type
                 penalty; test_optim.py) the literal pull toward an unstable X^b drives the population
                 into the unstable basin — 10 seeds, stable final best: DBO 4/10 and 8/10 (penalty 0.45,
                 1.0), SDBO stability-only with 'best' 1/10 and 2/10, with 'best_stable' 10/10 and 10/10.
``acceleration`` acceleration factor, Eq. 14: ε_c = 1 + (Γ − 1)·clip((f_i − f_best)/(f_ave − f_best
                 + 1e−12), 0, 1) ∈ [1, Γ], Γ = ``gamma`` = 1.5, f_best/f_ave over the memories before the
                 update; off → ε_c = 1. ε_c only scales the Eq. 15 pull, so it has no effect when
                 ``stability`` is off (spec §5.6).

With all five off SDBO is exactly DBO (same random stream, same result for the same seed).

Evaluation calls per iteration: rollers, rest (as DBO), + one for the re-evaluation of pulled trials
(when any moved), + one for the mutant (spec §5.7 budget: 2N + T·N·(1 + p_repair) + T).
"""
from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any, Mapping, Tuple

import numpy as np

from .base import OptionSpec, bool_option, choice_option, finite_mean, number_option
from .dbo import DBO, DBO_OPTION_SPECS, clip_inplace, thief_stealing
from .problem import BatchEvaluator, SearchSpace

IMPROVEMENTS = ("obl", "sca", "mutation", "stability", "acceleration")
MUTATION_OPERATORS = ("cauchy_rel", "gauss_rel", "cauchy_abs")


def _optional_count(v: Any) -> bool:
    return v is None or (isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 0)


SDBO_OPTION_SPECS = dict(DBO_OPTION_SPECS)
SDBO_OPTION_SPECS.update({
    "obl": bool_option(True),
    "sca": bool_option(True),
    "mutation": bool_option(True),
    "stability": bool_option(True),
    "acceleration": bool_option(True),
    "sca_original_ranges": bool_option(False),
    "sca_members": OptionSpec(None, _optional_count, "None or an integer >= 0"),
    "w_max": number_option(0.9, 0.0, 2.0),
    "w_min": number_option(0.4, 0.0, 2.0),
    "sca_a": number_option(2.0, 0.0, 10.0, lo_open=True),
    "sca_c": number_option(3.0, 0.0, 100.0),
    "mutation_operator": choice_option("cauchy_rel", MUTATION_OPERATORS),
    "mutation_sigma": number_option(0.05, 0.0, 1.0, lo_open=True),
    "mutation_replace_worst": bool_option(False),
    "gamma": number_option(1.5, 1.0, 10.0),
    "stability_target": choice_option("best", ("best", "best_stable")),
})


# --------------------------------------------------------------------------------------------------
# §5.2 opposition-based learning (Eq. 8)
# --------------------------------------------------------------------------------------------------
def opposition_population(u: np.ndarray, space: SearchSpace) -> np.ndarray:
    """Eq. 8: OP_ij = a_j + b_j − X_ij in the normalised box."""
    return space.opposite(u)


def select_fittest(f: np.ndarray, n: int) -> np.ndarray:
    """Indices of the n smallest fitness values (stable for ties), returned in ascending index order."""
    return np.sort(np.argsort(f, kind="stable")[:n])


# --------------------------------------------------------------------------------------------------
# §5.3 sine–cosine strategy (Eqs. 9–11)
# --------------------------------------------------------------------------------------------------
def sca_inertia_weight(t: int, t_max: int, w_max: float, w_min: float) -> float:
    """Eq. 9: w = w_max − (w_max − w_min)·t/T."""
    return w_max - (w_max - w_min) * t / t_max


def sca_amplitude(t: int, t_max: int, a: float, c: float) -> float:
    """Eq. 10: s1 = a·exp(−c·t/T)."""
    return a * math.exp(-c * t / t_max)


def sine_cosine_update(x: np.ndarray, p: np.ndarray, w: float, s1: float, r: np.ndarray,
                       original_ranges: bool = False) -> np.ndarray:
    """Eq. 11: w·x + s1·{sin|cos}(s2)·|s3·P − x| per dimension, unclipped (the caller clips).

    r: U(0,1) variates (3, n, D) giving s2 = 2π·r0 ~ U(0, 2π), s3 = 4·r1 − 2 ~ U(−2, 2),
    s4 = 2·r2 − 1 ~ U(−1, 1) with sin when s4 < 0 ([PAPER] ranges). ``original_ranges``: Mirjalili's
    r3 = 2·r1 ~ U(0, 2), r4 = r2 ~ U(0, 1), sin when r4 < 0.5. (Both switches reduce to r2 < 0.5.)
    """
    s2 = (2.0 * np.pi) * r[0]
    if original_ranges:
        s3p = (2.0 * p) * r[1]
    else:
        s3p = (4.0 * p) * r[1]
        s3p -= 2.0 * p
    osc = np.where(r[2] < 0.5, np.sin(s2), np.cos(s2))
    s3p -= x
    np.abs(s3p, out=s3p)
    s3p *= osc
    s3p *= s1
    s3p += w * x
    return s3p


# --------------------------------------------------------------------------------------------------
# §5.4 optimal-individual mutation (Eq. 12)
# --------------------------------------------------------------------------------------------------
def mutate_best(x_best: np.ndarray, rng: np.random.Generator, operator: str, sigma: float, width: float,
                lo: float, hi: float) -> np.ndarray:
    """Eq. 12 and its alternatives; returns the clipped mutant (D,).

    'cauchy_rel': X_b + X_b⊙tan(π(rand − 0.5)); 'gauss_rel': X_b⊙(1 + N(0,1));
    'cauchy_abs': X_b + σ_m·(ub − lb)⊙tan(π(rand − 0.5)), with ub − lb = ``width`` of the normalised box.
    """
    if operator == "gauss_rel":
        m = 1.0 + rng.standard_normal(x_best.shape)
        m *= x_best
    else:
        m = np.tan(np.pi * (rng.random(x_best.shape) - 0.5))
        if operator == "cauchy_rel":
            m *= x_best
        elif operator == "cauchy_abs":
            m *= sigma * width
        else:
            raise ValueError(f"mutation_operator: unknown value {operator!r}; valid: "
                             f"{', '.join(MUTATION_OPERATORS)}")
        m += x_best
    return clip_inplace(m, lo, hi)


# --------------------------------------------------------------------------------------------------
# §5.6 acceleration factor and stability-constrained update (Eqs. 14–15)
# --------------------------------------------------------------------------------------------------
def acceleration_factor(f_trial: np.ndarray, f_best: float, f_ave: float, gamma: float) -> np.ndarray:
    """Eq. 14: ε_c = 1 + (Γ − 1)·clip((f_i − f_best)/(f_ave − f_best + 1e−12), 0, 1) ∈ [1, Γ].

    f_best, f_ave: best and mean of the finite memory fitness values. An infinite trial fitness gives
    ε_c = Γ. Without any finite memory fitness (f_best = inf) there is no scale and ε_c = 1.
    Computed as clip(1 + (Γ − 1)·(f_i − f_best)/(f_ave − f_best + 1e−12), 1, Γ) (the same for Γ >= 1).
    """
    if not math.isfinite(f_best) or gamma == 1.0:
        return np.ones(f_trial.shape)
    eps = f_trial - f_best
    eps *= (gamma - 1.0) / (f_ave - f_best + 1e-12)
    eps += 1.0
    return clip_inplace(eps, 1.0, gamma)


def stability_pull(x_trial: np.ndarray, s_trial: np.ndarray, x_best: np.ndarray, eps: np.ndarray,
                   s_th: float, r: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Eq. 15 for trials with S_c < S_th: increment ε_c·(1 − S_c/S_th)·r⊙(X^b − X̃), r ~ U(0,1) (n, D).

    Returns (X̃ + increment, unclipped; moved (n,) bool = the increment is non-zero). S_c is expected in
    [0, S_th) here, so the factor (1 − S_c/S_th) lies in (0, 1] and vanishes continuously at the threshold.
    """
    scale = s_th - s_trial
    scale *= eps
    scale *= 1.0 / s_th
    inc = x_best - x_trial
    inc *= r
    inc *= scale[:, None]
    moved = inc.any(axis=1)
    inc += x_trial
    return inc, moved


# --------------------------------------------------------------------------------------------------
# The algorithm
# --------------------------------------------------------------------------------------------------
class SDBO(DBO):
    """SDBO of spec §5 (pseudocode §5.7). Options: the DBO ones plus obl, sca, mutation, stability,
    acceleration (bools, default True), sca_original_ranges, sca_members, w_max, w_min, sca_a, sca_c,
    mutation_operator, mutation_sigma, mutation_replace_worst, gamma, stability_target."""

    name = "sdbo"
    label = "SDBO (spec §5)"
    option_specs = MappingProxyType(dict(SDBO_OPTION_SPECS))

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        n_thief = self.sizes[3]
        requested = self.options["sca_members"]
        if requested is None:
            requested = max(1, int(math.floor(5.0 * self.n / 30.0 + 0.5)))
        self.n_sca = min(requested, n_thief) if self.options["sca"] else 0
        self.n_repaired = 0          # trials moved by Eq. 15 (diagnostic)
        self.n_mutations_accepted = 0

    @classmethod
    def check_options(cls, options: Mapping[str, Any]) -> None:
        if options["w_max"] < options["w_min"]:
            raise ValueError(f"options 'w_max' ({options['w_max']}) and 'w_min' ({options['w_min']}) of "
                             f"algorithm 'sdbo': w_max must be >= w_min (Eq. 9)")

    @classmethod
    def stability_requirement(cls, options: Mapping[str, Any]) -> str:
        return "SDBO option stability=True (spec §5.6, Eq. 15)" if options["stability"] else ""

    @classmethod
    def make_label(cls, options: Mapping[str, Any]) -> str:
        off = [name for name in IMPROVEMENTS if not options[name]]
        return cls.label if not off else f"SDBO (spec §5; off: {', '.join(off)})"

    # -- §5.2 -------------------------------------------------------------------------------------
    def initialize(self, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        if not self.options["obl"]:
            super().initialize(evaluate, rng)
            return
        p = self.initial_population(rng)
        both = np.concatenate((p, opposition_population(p, self.space)))
        f, s = evaluate(both)
        keep = select_fittest(f, self.n)
        self.set_population(both[keep], f[keep], None if s is None else s[keep])

    # -- §5.3 -------------------------------------------------------------------------------------
    def thief_trials(self, t: int, g: np.ndarray, x_star: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Thieves (unclipped): DBO Eq. 7 for the first ones, Eq. 11 for the last ``n_sca`` (their rows of
        g are drawn but unused, so that the random stream matches DBO's)."""
        x = self.mem_x[self.s_thief]
        trial = thief_stealing(x, self.best_u, x_star, g, self.options["thief_s"])
        if self.n_sca:
            o = self.options
            w = sca_inertia_weight(t, self.max_iterations, o["w_max"], o["w_min"])
            s1 = sca_amplitude(t, self.max_iterations, o["sca_a"], o["sca_c"])
            xs = x[-self.n_sca:]
            trial[-self.n_sca:] = sine_cosine_update(xs, self.best_u, w, s1, rng.random((3,) + xs.shape),
                                                     o["sca_original_ranges"])
        return trial

    # -- §5.6 -------------------------------------------------------------------------------------
    def after_trials(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        o = self.options
        if not o["stability"]:
            return
        trial_x, trial_f, trial_s = self.trial_x, self.trial_f, self.trial_s
        idx = np.flatnonzero(trial_s < self.stability_threshold)
        k = idx.size
        if k == 0:
            return
        if o["acceleration"]:
            mem_f = self.mem_f
            eps = acceleration_factor(trial_f[idx], float(mem_f[mem_f.argmin()]), finite_mean(mem_f),
                                      o["gamma"])
        else:
            eps = np.ones(k)
        x_new, moved = stability_pull(trial_x[idx], trial_s[idx], self.pull_target(), eps,
                                      self.stability_threshold, rng.random((k, self.dim)))
        clip_inplace(x_new, self.lo, self.hi)
        n_moved = np.count_nonzero(moved)
        if n_moved == 0:
            return
        if n_moved < k:
            idx = idx[moved]
            x_new = x_new[moved]
        f, s = evaluate(x_new)
        trial_x[idx] = x_new
        trial_f[idx] = f
        trial_s[idx] = s
        self.n_repaired += int(n_moved)

    def diagnostics(self) -> dict:
        return {"n_repaired": self.n_repaired, "n_mutations_accepted": self.n_mutations_accepted,
                "n_sca_members": self.n_sca}

    def pull_target(self) -> np.ndarray:
        """The point Eq. 15 pulls toward: X^b (spec), or with ``stability_target='best_stable'`` the best
        memory with S_c >= S_th (X^b when there is none)."""
        if self.options["stability_target"] == "best" or self.best_s is None \
                or self.best_s >= self.stability_threshold:
            return self.best_u
        stable = self.mem_s >= self.stability_threshold
        if not np.count_nonzero(stable):
            return self.best_u
        return self.mem_x[np.where(stable, self.mem_f, np.inf).argmin()]

    # -- §5.4 -------------------------------------------------------------------------------------
    def after_update(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        o = self.options
        if not o["mutation"]:
            return
        m = mutate_best(self.best_u, rng, o["mutation_operator"], o["mutation_sigma"], self.space.width,
                        self.lo, self.hi)
        f, s = evaluate(m[None, :])
        if f[0] < self.best_f:
            self.best_u = m
            self.best_f = float(f[0])
            self.best_s = None if s is None else float(s[0])
            self.n_mutations_accepted += 1
            if o["mutation_replace_worst"]:
                j = int(np.argmax(self.mem_f))
                self.mem_x[j] = m
                self.mem_f[j] = f[0]
                if s is not None:
                    self.mem_s[j] = s[0]
