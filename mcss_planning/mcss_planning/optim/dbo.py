"""Dung beetle optimiser, the DBO baseline of spec §5.1 (Xue & Shen 2023, the authors' demo logic).

Population roles by index (spec §5.1): rollers, brood balls, small (foraging) beetles, thieves, sized
6 / 6 / 7 / 11 for N = 30 and in the proportions 6/30, 6/30, 7/30, rounded half-up, remainder to the
thieves, for other N (:func:`group_sizes`).

Each individual keeps a personal-best memory ``x_i`` (the code's ``pX``) and the previous iteration's
memory ``x_i(t−1)`` (``XX``); every rule acts on these memories and produces a trial. Trials are
evaluated and a greedy per-individual replacement updates the memories. ``X^b`` is the global best,
``X*`` the best trial position right after the rolling step (over the current trial array, as in the
code), ``X^w`` the worst trial position at the start of the iteration.

Evaluation calls per iteration: two batched calls, one for the rollers and one for the rest, because
``X*`` needs the rollers' fitness before the brood balls and thieves move (spec §5.1).

Parameters (spec §5.1, §11): k = 0.1, b = 0.3, P(α = −1) = 0.1, dance when r2 ≥ 0.9 (P(dance) = 0.1),
thief S = 0.5. [DESIGN CHOICE] r2 is drawn per beetle; ``dbo_r2_per_iteration=True`` draws it once per
iteration as the official code does. The dance angle θ ~ U(0, π) skips θ within 1e−3 of 0, π/2, π
(the beetle stays put there).

All rules act in the normalised space of spec §4.1 (``space`` option); the breeding and foraging
regions carry min/max guards so that they stay ordered in ``space='centered'`` too (spec §12).
"""
from __future__ import annotations

import math
from types import MappingProxyType
from typing import Optional, Tuple

import numpy as np

from .base import SPACE_OPTION, Algorithm, bool_option, finite_mean, number_option
from .problem import BatchEvaluator

#: group proportions of the official code for N = 30: 6 / 6 / 7 / (rest = 11)
GROUP_FRACTIONS = (6.0 / 30.0, 6.0 / 30.0, 7.0 / 30.0)
THETA_SINGULAR_TOL = 1e-3

DBO_OPTION_SPECS = {
    "space": SPACE_OPTION,
    "k": number_option(0.1, 0.0, 0.2, lo_open=True),             # deflection coefficient, paper (0, 0.2]
    "b": number_option(0.3, 0.0, 1.0, lo_open=True, hi_open=True),  # paper (0, 1)
    "p_alpha_negative": number_option(0.1, 0.0, 1.0),           # P(α = −1); code: a = 1 if rand > 0.1
    "p_dance": number_option(0.1, 0.0, 1.0),                    # dance when r2 >= 1 − p_dance = 0.9
    "thief_s": number_option(0.5, 0.0, 10.0, lo_open=True),     # thief constant S (code's /2)
    "dbo_r2_per_iteration": bool_option(False),
}


def _round_half_up(v: float) -> int:
    return int(math.floor(v + 0.5))


def group_sizes(n: int) -> Tuple[int, int, int, int]:
    """(rollers, brood balls, foragers, thieves) for a population of n >= 5 (spec §5.1).

    n = 30 → (6, 6, 7, 11); other n: the proportions 0.2 / 0.2 / 0.2333 rounded half-up (at least 1
    each), the remainder (at least 1) to the thieves.
    """
    if n < 5:
        raise ValueError(f"population: DBO needs at least 5 individuals, got {n}")
    sizes = [max(1, _round_half_up(frac * n)) for frac in GROUP_FRACTIONS]
    while sum(sizes) > n - 1:          # keep at least one thief (never triggers for n >= 5)
        sizes[int(np.argmax(sizes))] -= 1
    return sizes[0], sizes[1], sizes[2], n - sum(sizes)


def group_slices(n: int) -> Tuple[slice, slice, slice, slice]:
    """Index slices of the four roles (rollers, brood, foragers, thieves)."""
    a, b, c, _ = group_sizes(n)
    return slice(0, a), slice(a, a + b), slice(a + b, a + b + c), slice(a + b + c, n)


def clip_inplace(a: np.ndarray, lo, hi) -> np.ndarray:
    """Clip an array (a temporary or a slice view of the algorithm's own state) in place."""
    np.maximum(a, lo, out=a)
    np.minimum(a, hi, out=a)
    return a


# --------------------------------------------------------------------------------------------------
# Ball rolling (DBO Eqs. 1–2)
#
# The rule functions below are pure: they take the random variates as arguments and return the raw
# (unclipped) rule value; DBO.iterate applies the bounds of spec §5.1 (rollers, foragers and thieves to
# the global bounds, brood balls to [Lb*, Ub*]).
# --------------------------------------------------------------------------------------------------
def roll_without_obstacle(x: np.ndarray, x_prev: np.ndarray, worst: np.ndarray, alpha: np.ndarray,
                          k: float, b: float) -> np.ndarray:
    """DBO Eq. 1: x_i(t+1) = x_i(t) + α·k·x_i(t−1) + b·|x_i(t) − X^w|  (α per beetle, shape (n,))."""
    out = np.abs(x - worst)
    out *= b
    out += x
    out += (alpha * k)[:, None] * x_prev
    return out


def dance_tangent(theta: np.ndarray) -> np.ndarray:
    """tan θ, with 0 for θ within 1e−3 of the singular angles 0, π/2, π (the beetle keeps x_i)."""
    m = np.remainder(theta, 0.5 * np.pi)
    tan = np.tan(theta)
    tan[(m < THETA_SINGULAR_TOL) | (m > 0.5 * np.pi - THETA_SINGULAR_TOL)] = 0.0
    return tan


def dance_on_obstacle(x: np.ndarray, x_prev: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """DBO Eq. 2: x_i(t+1) = x_i(t) + tan(θ)·|x_i(t) − x_i(t−1)|; θ within 1e−3 of 0, π/2, π → x_i kept."""
    out = np.abs(x - x_prev)
    out *= dance_tangent(theta)[:, None]
    out += x
    return out


def dance_mask(r2: np.ndarray, p_dance: float, per_iteration: bool) -> np.ndarray:
    """Obstacle switch (spec §5.1): dance when r2 >= 1 − p_dance (= 0.9). r2 (n,) holds one draw per
    beetle; with ``per_iteration`` (the official code, flag ``dbo_r2_per_iteration``) r2[0] decides
    for all."""
    if per_iteration:
        return np.full(r2.shape[0], bool(r2[0] >= 1.0 - p_dance))
    return r2 >= 1.0 - p_dance


def ball_rolling(x: np.ndarray, x_prev: np.ndarray, worst: np.ndarray, r: np.ndarray, *, k: float,
                 b: float, p_alpha_negative: float, p_dance: float, r2_per_iteration: bool) -> np.ndarray:
    """Rolling trials (DBO Eqs. 1–2), unclipped.

    r: U(0,1) variates (3, n): row 0 is r2 (dance when r2 >= 1 − p_dance = 0.9; with
    ``r2_per_iteration`` r2[0] decides for every roller), row 1 gives α = −1 when <= p_alpha_negative
    (else +1), row 2 gives θ = π·r.
    """
    dance = dance_mask(r[0], p_dance, r2_per_iteration)
    alpha = np.where(r[1] > p_alpha_negative, 1.0, -1.0)
    if not np.count_nonzero(dance):
        return roll_without_obstacle(x, x_prev, worst, alpha, k, b)
    # Eq. 1 on the rolling rows and Eq. 2 on the dancing rows as one expression with per-row coefficients:
    # x + [roll]·(α·k·x(t−1) + b·|x − X^w|) + [dance]·tan θ·|x − x(t−1)|
    roll = ~dance
    out = np.abs(x - worst)
    out *= (b * roll)[:, None]
    out += x
    out += (alpha * (k * roll))[:, None] * x_prev
    out += (dance_tangent(np.pi * r[2]) * dance)[:, None] * np.abs(x - x_prev)
    return out


# --------------------------------------------------------------------------------------------------
# Breeding, foraging, stealing (DBO Eqs. 3–7)
# --------------------------------------------------------------------------------------------------
def shrinking_region(center: np.ndarray, r: float, lo: float, hi: float) -> Tuple[np.ndarray, np.ndarray]:
    """DBO Eqs. 3 and 5: [center·(1 − R), center·(1 + R)] clipped to the bounds, with min/max guards.

    With center = X* this is the breeding region (Lb*, Ub*), with center = X^b the foraging region
    (Lb^b, Ub^b). In unit space this is max(X·(1 − R), Lb), min(X·(1 + R), Ub); the min/max guard
    keeps lower <= upper when coordinates are negative (space='centered', spec §12).
    """
    if lo >= 0.0 and r >= 0.0:
        # center >= lo >= 0: center·(1 − R) lies in [0, center], center·(1 + R) >= center (same result)
        return center * (1.0 - r), np.minimum(center * (1.0 + r), hi)
    a = clip_inplace(center * (1.0 - r), lo, hi)
    c = clip_inplace(center * (1.0 + r), lo, hi)
    return np.minimum(a, c), np.maximum(a, c)


def brood_ball(x: np.ndarray, x_star: np.ndarray, lb_star: np.ndarray, ub_star: np.ndarray,
               b12: np.ndarray) -> np.ndarray:
    """DBO Eq. 4: B_i = X* + b1⊙(B_i − Lb*) + b2⊙(B_i − Ub*), unclipped; b12 = (b1, b2) ~ U(0,1), (2, n, D).

    The caller clips to [Lb*, Ub*]."""
    trial = b12[0] * (x - lb_star)
    trial += b12[1] * (x - ub_star)
    trial += x_star
    return trial


def small_beetle_foraging(x: np.ndarray, lb_b: np.ndarray, ub_b: np.ndarray, c1: np.ndarray,
                          c2: np.ndarray) -> np.ndarray:
    """DBO Eq. 6: x_i + C1·(x_i − Lb^b) + C2⊙(x_i − Ub^b), unclipped; C1 ~ N(0,1) per beetle (n, 1),
    C2 ~ U(0,1) (n, D)."""
    trial = c1 * (x - lb_b)
    trial += c2 * (x - ub_b)
    trial += x
    return trial


def thief_stealing(x: np.ndarray, x_best: np.ndarray, x_star: np.ndarray, g: np.ndarray,
                   s: float) -> np.ndarray:
    """DBO Eq. 7: X^b + S·g⊙(|x_i − X*| + |x_i − X^b|), unclipped; g ~ N(0,1) (n, D)."""
    spread = np.abs(x - x_star)
    spread += np.abs(x - x_best)
    spread *= g
    spread *= s
    spread += x_best
    return spread


def greedy_update(mem_x: np.ndarray, mem_f: np.ndarray, mem_s: Optional[np.ndarray], trial_x: np.ndarray,
                  trial_f: np.ndarray, trial_s: Optional[np.ndarray]
                  ) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
    """Greedy per-individual replacement (spec §5.1): a memory takes its trial only if strictly better.

    Returns new (x, f, s) arrays; the inputs are not modified.
    """
    better = trial_f < mem_f
    x = np.where(better[:, None], trial_x, mem_x)
    f = np.where(better, trial_f, mem_f)
    s = None if mem_s is None else np.where(better, trial_s, mem_s)
    return x, f, s


# --------------------------------------------------------------------------------------------------
# The algorithm
# --------------------------------------------------------------------------------------------------
class DBO(Algorithm):
    """DBO of spec §5.1, random initialisation. Options: space, k, b, p_alpha_negative, p_dance,
    thief_s, dbo_r2_per_iteration.

    Random numbers per iteration: one U(0,1) draw (rolling block, b1/b2 of the brood balls, C2 of the
    foragers) and one N(0,1) draw (C1 of the foragers, g of the thieves), sliced by role.
    Subclasses (IDBO, SDBO) replace single steps through the hooks ``initial_population``,
    ``rolling_trials``, ``thief_trials``, ``after_trials`` and ``after_update``.
    """

    name = "dbo"
    label = "DBO (Xue & Shen 2023, spec §5.1)"
    option_specs = MappingProxyType(dict(DBO_OPTION_SPECS))
    rolling_rows = 3          # U(0,1) variates per roller and iteration

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.sizes = group_sizes(self.n)
        self.s_roll, self.s_brood, self.s_forage, self.s_thief = group_slices(self.n)
        self.s_tail = slice(self.s_roll.stop, self.n)
        self.s_global_clip = slice(self.s_forage.start, self.n)   # foragers and thieves
        n1, n2, n3, n4 = self.sizes
        d = self.dim
        c1 = self.rolling_rows * n1
        c2 = c1 + 2 * n2 * d
        self._u_cuts = (c1, c2, c2 + n3 * d)
        self._z_cuts = (n3, n3 + n4 * d)

    # -- initialisation ---------------------------------------------------------------------------
    def initial_population(self, rng: np.random.Generator) -> np.ndarray:
        """Random uniform initialisation in the normalised box."""
        return self.space.uniform(rng, self.n)

    def initialize(self, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        u = self.initial_population(rng)
        f, s = evaluate(u)
        self.set_population(u, f, s)

    def set_population(self, u: np.ndarray, f: np.ndarray, s: Optional[np.ndarray]) -> None:
        """Memories x_i ← u, x_i(t−1) ← u, trials ← u, X^b ← best (spec §5.7 first line)."""
        self.mem_x = u.copy()
        self.mem_f = f.copy()
        self.mem_s = None if s is None else s.copy()
        self.prev_x = u.copy()
        self.trial_x = u.copy()
        self.trial_f = f.copy()
        self.trial_s = None if s is None else s.copy()
        self._offer_best(self.mem_x, self.mem_f, self.mem_s)

    def population_arrays(self):
        return self.mem_x, self.mem_f, self.mem_s

    # -- steps (hooks) ----------------------------------------------------------------------------
    def rolling_trials(self, r: np.ndarray, worst: np.ndarray) -> np.ndarray:
        """Rollers: DBO Eqs. 1–2 (unclipped); r: U(0,1) (rolling_rows, n_roll)."""
        o = self.options
        sl = self.s_roll
        return ball_rolling(self.mem_x[sl], self.prev_x[sl], worst, r, k=o["k"], b=o["b"],
                            p_alpha_negative=o["p_alpha_negative"], p_dance=o["p_dance"],
                            r2_per_iteration=o["dbo_r2_per_iteration"])

    def thief_trials(self, t: int, g: np.ndarray, x_star: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Thieves: DBO Eq. 7 (unclipped); g: N(0,1) (n_thief, D)."""
        return thief_stealing(self.mem_x[self.s_thief], self.best_u, x_star, g, self.options["thief_s"])

    def after_trials(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        """Hook between trial evaluation and the greedy update (SDBO: Eqs. 14–15)."""

    def after_update(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        """Hook after the greedy update (SDBO: Eq. 12)."""

    # -- one iteration ----------------------------------------------------------------------------
    def iterate(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        n1, n2, n3, n4 = self.sizes
        d = self.dim
        lo, hi = self.lo, self.hi
        c1, c2, c3 = self._u_cuts
        u = rng.random(c3)
        u_roll, u_brood, u_forage = u[:c1], u[c1:c2], u[c2:]
        z1, z2 = self._z_cuts
        z = rng.standard_normal(z2)
        z_forage, z_thief = z[:z1], z[z1:]
        r = 1.0 - t / self.max_iterations
        trial_x, trial_f, trial_s = self.trial_x, self.trial_f, self.trial_s
        worst = trial_x[trial_f.argmax()].copy()

        # rollers (evaluated first: X* depends on them)
        sl = self.s_roll
        trial_x[sl] = self.rolling_trials(u_roll.reshape(self.rolling_rows, n1), worst)
        clip_inplace(trial_x[sl], lo, hi)
        f, s = evaluate(trial_x[sl])
        trial_f[sl] = f
        if s is not None:
            trial_s[sl] = s
        x_star = trial_x[trial_f.argmin()].copy()

        # brood balls, foragers, thieves (one batched call)
        lb_star, ub_star = shrinking_region(x_star, r, lo, hi)
        sb = self.s_brood
        trial_x[sb] = brood_ball(self.mem_x[sb], x_star, lb_star, ub_star, u_brood.reshape(2, n2, d))
        clip_inplace(trial_x[sb], lb_star, ub_star)
        lb_b, ub_b = shrinking_region(self.best_u, r, lo, hi)
        sf = self.s_forage
        trial_x[sf] = small_beetle_foraging(self.mem_x[sf], lb_b, ub_b, z_forage.reshape(n3, 1),
                                            u_forage.reshape(n3, d))
        trial_x[self.s_thief] = self.thief_trials(t, z_thief.reshape(n4, d), x_star, rng)
        clip_inplace(trial_x[self.s_global_clip], lo, hi)
        tail = self.s_tail
        f, s = evaluate(trial_x[tail])
        trial_f[tail] = f
        if s is not None:
            trial_s[tail] = s

        self.after_trials(t, evaluate, rng)

        # greedy memory update; x_i(t−1) ← previous memories; X^b
        self.prev_x = self.mem_x
        self.mem_x, self.mem_f, self.mem_s = greedy_update(self.mem_x, self.mem_f, self.mem_s,
                                                           trial_x, trial_f, trial_s)
        self._offer_best(self.mem_x, self.mem_f, self.mem_s)

        self.after_update(t, evaluate, rng)

    def mean_fitness(self) -> float:
        return finite_mean(self.mem_f)


__all__ = [
    "DBO", "clip_inplace", "group_sizes", "group_slices", "roll_without_obstacle", "dance_tangent",
    "dance_on_obstacle", "dance_mask", "ball_rolling", "shrinking_region", "brood_ball",
    "small_beetle_foraging", "thief_stealing", "greedy_update", "DBO_OPTION_SPECS",
]
