"""IDBO baseline — a STAND-IN for Hu et al. 2024 (spec §9).

The exact IDBO variant of the paper cannot be identified from our text. [DESIGN CHOICE, spec §9] This
module implements a widely used public "IDBO" pattern (``pausme/DBO: .../IDBO.m``) on top of
:mod:`.dbo`:

(i)  Chebyshev chaotic-map initialisation ``z_{n+1} = cos(n·arccos z_n)``, one chain per dimension along
     the population index from a random start ``z_1 ~ U(−1, 1)`` (injected rng), mapped from [−1, 1] to
     the bounds. [DESIGN CHOICE] n counts from 2: with n = 1 the map returns z_1 itself and would
     duplicate the first individual.
(ii) golden-sine rolling update (replaces DBO Eq. 1; the dance of DBO Eq. 2 is unchanged):
     ``x ← x·|sin R1| + R2·sin R1·|x1·X^b − x2·x|``, R1 ~ U(0, 2π), R2 ~ U(0, π) per beetle,
     τ = (√5 − 1)/2, x1 = −π + (1 − τ)·2π, x2 = −π + τ·2π;
(iii) every other group as DBO (spec §5.1).

Every result carries the label "IDBO (stand-in, spec §9)".
"""
from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np

from .dbo import DBO, DBO_OPTION_SPECS, dance_mask, dance_on_obstacle
from .problem import SearchSpace

GOLDEN_TAU = (math.sqrt(5.0) - 1.0) / 2.0
GOLDEN_X1 = -math.pi + (1.0 - GOLDEN_TAU) * 2.0 * math.pi
GOLDEN_X2 = -math.pi + GOLDEN_TAU * 2.0 * math.pi


def chebyshev_sequence(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """(n, d) Chebyshev chaotic values in [−1, 1]: z_1 ~ U(−1, 1)^d, z_{i} = cos(i·arccos z_{i−1}), i >= 2."""
    z = np.empty((n, d))
    z[0] = rng.uniform(-1.0, 1.0, d)
    for i in range(1, n):
        z[i] = np.cos((i + 1) * np.arccos(np.clip(z[i - 1], -1.0, 1.0)))
    return z


def chebyshev_initialization(rng: np.random.Generator, n: int, space: SearchSpace) -> np.ndarray:
    """IDBO step (i): the Chebyshev sequence mapped from [−1, 1] to the normalised box."""
    z = chebyshev_sequence(rng, n, space.dimension)
    return space.clip(space.lo + 0.5 * (z + 1.0) * space.width)


def golden_sine_roll(x: np.ndarray, x_best: np.ndarray, r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """IDBO step (ii): x·|sin R1| + R2·sin R1·|x1·X^b − x2·x| (R1, R2 per beetle, shape (n,))."""
    sin_r1 = np.sin(r1)
    out = np.abs(GOLDEN_X1 * x_best - GOLDEN_X2 * x)
    out *= (r2 * sin_r1)[:, None]
    out += x * np.abs(sin_r1)[:, None]
    return out


class IDBO(DBO):
    """IDBO stand-in (spec §9): Chebyshev init + golden-sine rolling, rest as DBO. Options as DBO."""

    name = "idbo"
    label = "IDBO (stand-in, spec §9)"
    option_specs = MappingProxyType(dict(DBO_OPTION_SPECS))

    def initial_population(self, rng: np.random.Generator) -> np.ndarray:
        return chebyshev_initialization(rng, self.n, self.space)

    rolling_rows = 4          # r2, R1/(2π), R2/π, θ/π per roller

    def rolling_trials(self, r: np.ndarray, worst: np.ndarray) -> np.ndarray:
        """Rollers (unclipped): golden-sine update without obstacle, DBO Eq. 2 dance with one.
        r: U(0,1) (4, n_roll) → r2, R1 = 2π·r, R2 = π·r, θ = π·r."""
        o = self.options
        sl = self.s_roll
        x = self.mem_x[sl]
        dance = dance_mask(r[0], o["p_dance"], o["dbo_r2_per_iteration"])
        trial = golden_sine_roll(x, self.best_u, 2.0 * np.pi * r[1], np.pi * r[2])
        if np.count_nonzero(dance):
            trial[dance] = dance_on_obstacle(x[dance], self.prev_x[sl][dance], np.pi * r[3][dance])
        return trial
