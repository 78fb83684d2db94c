"""Global-best particle swarm optimisation, the PSO baseline of spec §9 (He et al. 2021 stand-in).

[DESIGN CHOICE, spec §9/§11] The cited hybrid PSO's operators are not in our source, so this is the
textbook global-best PSO:

* inertia weight decreasing linearly from ``w_start`` = 0.9 (first iteration) to ``w_end`` = 0.4 (last);
* acceleration coefficients ``c1 = c2 = 2.0``;
* velocity limit ``v_max = 0.2·(ub − lb)`` (``v_max_fraction``) per dimension;
* position clipping and velocity reflection (v ← −v in that dimension) at the bounds;
* random initialisation: positions uniform in the box, velocities uniform in [−v_max, v_max]
  ([DESIGN CHOICE]).

All of this acts in the normalised search space of spec §4.1 (``space`` option).
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Tuple

import numpy as np

from .base import SPACE_OPTION, Algorithm, finite_mean, number_option
from .problem import BatchEvaluator


def inertia_weight(t: int, t_max: int, w_start: float, w_end: float) -> float:
    """Linear inertia schedule: w_start at t = 1, w_end at t = t_max (spec §9)."""
    if t_max <= 1:
        return w_start
    return w_start - (w_start - w_end) * (t - 1) / (t_max - 1)


def update_velocity(v: np.ndarray, x: np.ndarray, p_best: np.ndarray, g_best: np.ndarray, w: float,
                    c1: float, c2: float, v_max: float, rng: np.random.Generator) -> np.ndarray:
    """v ← w·v + c1·r1⊙(p_i − x_i) + c2·r2⊙(g − x_i), clamped to [−v_max, v_max]."""
    r = rng.random((2,) + x.shape)
    v_new = w * v + c1 * r[0] * (p_best - x) + c2 * r[1] * (g_best - x)
    return np.minimum(np.maximum(v_new, -v_max), v_max)


def move_particles(x: np.ndarray, v: np.ndarray, lo: float, hi: float) -> Tuple[np.ndarray, np.ndarray]:
    """x ← x + v, clipped to [lo, hi]; velocity components that hit a bound are reflected."""
    x_new = x + v
    out = (x_new < lo) | (x_new > hi)
    x_new = np.minimum(np.maximum(x_new, lo), hi)
    v_new = np.where(out, -v, v)
    return x_new, v_new


class PSO(Algorithm):
    """Global-best PSO (spec §9). Options: space, w_start, w_end, c1, c2, v_max_fraction."""

    name = "pso"
    label = "PSO (global-best, spec §9)"
    option_specs = MappingProxyType({
        "space": SPACE_OPTION,
        "w_start": number_option(0.9, 0.0, 2.0),
        "w_end": number_option(0.4, 0.0, 2.0),
        "c1": number_option(2.0, 0.0, 4.0),
        "c2": number_option(2.0, 0.0, 4.0),
        "v_max_fraction": number_option(0.2, 0.0, 1.0, lo_open=True),
    })

    def initialize(self, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        self.v_max = self.options["v_max_fraction"] * self.space.width
        self.x = self.space.uniform(rng, self.n)
        self.v = rng.uniform(-self.v_max, self.v_max, (self.n, self.dim))
        f, s = evaluate(self.x)
        self.f = f
        self.p_x = self.x.copy()
        self.p_f = f.copy()
        self.p_s = None if s is None else s.copy()
        self._offer_best(self.p_x, self.p_f, self.p_s)

    def population_arrays(self):
        return self.p_x, self.p_f, self.p_s

    def iterate(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        o = self.options
        w = inertia_weight(t, self.max_iterations, o["w_start"], o["w_end"])
        v = update_velocity(self.v, self.x, self.p_x, self.best_u, w, o["c1"], o["c2"], self.v_max, rng)
        self.x, self.v = move_particles(self.x, v, self.lo, self.hi)
        f, s = evaluate(self.x)
        self.f = f
        better = f < self.p_f
        self.p_x[better] = self.x[better]
        self.p_f[better] = f[better]
        if s is not None:
            self.p_s[better] = s[better]
        self._offer_best(self.p_x, self.p_f, self.p_s)

    def mean_fitness(self) -> float:
        return finite_mean(self.f)
