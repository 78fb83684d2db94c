"""Optimisation problem, search-space mapping and the counting batch evaluator (spec §4.1, §12).

The optimisers never see a path: they minimise any :class:`Problem` whose ``evaluate`` maps a whole
population of real-space decision vectors ``(N, D)`` to an :class:`Evaluation` (fitness ``(N,)`` and,
optionally, the stability factor ``S_c`` ``(N,)`` of spec §5.5, used by SDBO's Eq. 15).

The optimisers work in a normalised space (spec §4.1, [DESIGN CHOICE]):

* ``space='unit'`` (default): ``u = (X − lb)/(ub − lb) ∈ [0, 1]^D``;
* ``space='centered'``: ``u ∈ [−1, 1]^D``, the sensitivity check of spec §12 for the origin-dependent
  DBO regions ``X*(1 ± R)`` and SCA's ``w·X``.

:class:`SearchSpace` is the one place where that mapping lives. :class:`BatchEvaluator` is the one place
where ``problem.evaluate`` is called: it maps to real space, checks shapes, replaces NaN/±inf fitness by
``+inf`` (the worst value, counted in ``n_invalid``), NaN stability by 0, and counts calls and
evaluations.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Tuple, Union

import numpy as np

from mcss_core.validation import number

SPACES = ("unit", "centered")


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Result of evaluating a population.

    fitness: (N,) objective values (minimised). Non-finite values are allowed here; the evaluator treats
        them as +inf.
    stability: (N,) stability factor S_c ∈ [0, 1] of each individual (spec §5.5, Eq. 13), or None when
        the problem has no notion of stability.
    """

    fitness: np.ndarray
    stability: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        f = np.array(self.fitness, dtype=float)
        if f.ndim != 1:
            raise ValueError(f"Evaluation.fitness: expected a 1-D array (N,), got shape {f.shape}")
        object.__setattr__(self, "fitness", _readonly(f))
        if self.stability is not None:
            s = np.array(self.stability, dtype=float)
            if s.shape != f.shape:
                raise ValueError(
                    f"Evaluation.stability: expected shape {f.shape} like fitness, got {s.shape}")
            object.__setattr__(self, "stability", _readonly(s))


EvaluateFn = Callable[[np.ndarray], Union[Evaluation, np.ndarray]]


@dataclass(frozen=True, eq=False)
class Problem:
    """A box-bounded minimisation problem.

    name: label used in messages.
    lower, upper: (D,) real-space bounds, finite, lower < upper element-wise.
    evaluate: called with a (N, D) float array of real-space points (a fresh copy, inside the bounds);
        returns an :class:`Evaluation` (a bare (N,) fitness array is accepted too). Called once per
        population step with the whole batch, never per individual.
    stability_threshold: S_th of spec §5.5/§5.6 (default 0.6, [PAPER]).
    """

    name: str
    lower: np.ndarray
    upper: np.ndarray
    evaluate: EvaluateFn
    stability_threshold: float = 0.6

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Problem.name: expected a non-empty string, got {self.name!r}")
        try:
            lo = np.array(self.lower, dtype=float)
            hi = np.array(self.upper, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"Problem {self.name!r}: lower/upper must be numeric arrays ({exc})") from None
        if lo.ndim != 1 or lo.size == 0:
            raise ValueError(
                f"Problem {self.name!r}: lower: expected a non-empty 1-D array, got shape {lo.shape}")
        if hi.shape != lo.shape:
            raise ValueError(
                f"Problem {self.name!r}: upper: shape {hi.shape} differs from lower's {lo.shape}")
        for field, arr in (("lower", lo), ("upper", hi)):
            if not np.all(np.isfinite(arr)):
                bad = np.flatnonzero(~np.isfinite(arr)).tolist()
                raise ValueError(f"Problem {self.name!r}: {field}: non-finite value(s) at index {bad}")
        if not np.all(lo < hi):
            bad = np.flatnonzero(~(lo < hi)).tolist()
            raise ValueError(
                f"Problem {self.name!r}: lower must be < upper in every dimension; violated at index {bad}")
        if not callable(self.evaluate):
            raise ValueError(f"Problem {self.name!r}: evaluate: expected a callable, got {self.evaluate!r}")
        th = number(self.stability_threshold, f"Problem {self.name!r}: stability_threshold", gt=0.0, le=1.0)
        object.__setattr__(self, "lower", _readonly(lo))
        object.__setattr__(self, "upper", _readonly(hi))
        object.__setattr__(self, "stability_threshold", th)

    @property
    def dimension(self) -> int:
        return int(self.lower.size)


@dataclass(frozen=True, eq=False)
class SearchSpace:
    """Affine map between the optimiser's normalised space and the problem's real space (spec §4.1).

    kind 'unit': u ∈ [0, 1]^D; kind 'centered': u ∈ [−1, 1]^D (spec §12 bias check).
    """

    lower: np.ndarray
    upper: np.ndarray
    kind: str = "unit"

    def __post_init__(self) -> None:
        if self.kind not in SPACES:
            raise ValueError(f"space: unknown value {self.kind!r}; valid: {', '.join(SPACES)}")
        lower = _readonly(np.array(self.lower, dtype=float))
        upper = _readonly(np.array(self.upper, dtype=float))
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        lo = 0.0 if self.kind == "unit" else -1.0
        scale = (upper - lower) / (1.0 - lo)
        object.__setattr__(self, "_scale", _readonly(scale))
        object.__setattr__(self, "_offset", _readonly(lower - lo * scale))

    @classmethod
    def for_problem(cls, problem: Problem, kind: str = "unit") -> "SearchSpace":
        return cls(problem.lower, problem.upper, kind)

    @property
    def lo(self) -> float:
        """Lower bound of every normalised coordinate (0 or −1)."""
        return 0.0 if self.kind == "unit" else -1.0

    @property
    def hi(self) -> float:
        """Upper bound of every normalised coordinate (1)."""
        return 1.0

    @property
    def width(self) -> float:
        """hi − lo: the normalised range (1 or 2)."""
        return self.hi - self.lo

    @property
    def dimension(self) -> int:
        return int(self.lower.size)

    def to_real(self, u: np.ndarray) -> np.ndarray:
        """Normalised → real space (new array), clipped to [lower, upper] against rounding."""
        x = np.asarray(u, dtype=float) * self._scale
        x += self._offset
        np.maximum(x, self.lower, out=x)
        np.minimum(x, self.upper, out=x)
        return x

    def to_search(self, x: np.ndarray) -> np.ndarray:
        """Real → normalised space (no clipping)."""
        x = np.asarray(x, dtype=float)
        return self.lo + (x - self.lower) * (self.width / (self.upper - self.lower))

    def clip(self, u: np.ndarray) -> np.ndarray:
        """Clip to the normalised box (new array)."""
        return np.minimum(np.maximum(u, self.lo), self.hi)

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n points uniformly distributed in the normalised box."""
        return self.lo + self.width * rng.random((n, self.dimension))

    def opposite(self, u: np.ndarray) -> np.ndarray:
        """Opposition-based point a + b − u (spec Eq. 8; 1 − u in unit space, −u in centered space)."""
        return (self.lo + self.hi) - np.asarray(u, dtype=float)


class BatchEvaluator:
    """Calls ``problem.evaluate`` on a batch of normalised points; the only caller of it.

    Returns ``(fitness, stability)`` as fresh float arrays: fitness (N,) with non-finite values replaced
    by +inf (the worst value; counted in ``n_invalid``), stability (N,) with NaN replaced by 0 (counted
    in ``n_invalid_stability``), or None when the problem gives none. Counts ``n_calls`` and
    ``n_evaluations``. ``require_stability`` (a reason string, e.g. "SDBO option stability=True (spec
    §5.6)") turns a missing stability into a ValueError. A problem must either always or never return
    stability.
    """

    __slots__ = ("problem", "space", "require_stability", "n_calls", "n_evaluations", "n_invalid",
                 "n_invalid_stability", "has_stability", "_rows")

    def __init__(self, problem: Problem, space: SearchSpace, require_stability: str = "") -> None:
        if space.dimension != problem.dimension:
            raise ValueError(f"space: dimension {space.dimension} differs from problem's {problem.dimension}")
        self.problem = problem
        self.space = space
        self.require_stability = require_stability
        self.n_calls = 0
        self.n_evaluations = 0
        self.n_invalid = 0
        self.n_invalid_stability = 0
        self.has_stability: Optional[bool] = None   # decided by the first call
        self._rows = np.empty((4, 0, space.dimension))   # broadcast copies of scale/offset/lower/upper

    def _to_real(self, u: np.ndarray) -> np.ndarray:
        """SearchSpace.to_real on pre-broadcast rows (same-shape ufuncs are cheaper than broadcasting)."""
        n = u.shape[0]
        if self._rows.shape[1] < n:
            sp = self.space
            base = np.stack((sp._scale, sp._offset, sp.lower, sp.upper))[:, None, :]
            self._rows = np.ascontiguousarray(np.broadcast_to(base, (4, max(n, 64), sp.dimension)))
        r = self._rows
        x = np.multiply(u, r[0, :n])
        x += r[1, :n]
        np.maximum(x, r[2, :n], out=x)
        np.minimum(x, r[3, :n], out=x)
        return x

    def __call__(self, u: np.ndarray) -> Tuple[np.ndarray, Optional[np.ndarray]]:
        n = u.shape[0]
        x = self._to_real(u)
        out = self.problem.evaluate(x)
        name = self.problem.name
        if isinstance(out, Evaluation):
            f_raw, s_raw = out.fitness, out.stability
        else:
            f_raw, s_raw = out, None
        f = np.array(f_raw, dtype=float)
        if f.shape != (n,):
            raise ValueError(
                f"problem {name!r}: evaluate returned fitness of shape {f.shape} for {n} points; "
                f"expected ({n},)")
        if s_raw is None:
            if self.require_stability:
                raise ValueError(
                    f"problem {name!r}: evaluate returned stability=None, but {self.require_stability} "
                    f"needs the stability factor S_c of every individual; return "
                    f"Evaluation(fitness, stability) or switch that option off")
            if self.has_stability:
                raise ValueError(f"problem {name!r}: evaluate returned stability on an earlier call "
                                 f"but None now; it must do one or the other consistently")
            self.has_stability = False
            s = None
            all_finite = np.count_nonzero(np.isfinite(f)) == n
        else:
            if self.has_stability is False:
                raise ValueError(f"problem {name!r}: evaluate returned no stability on an earlier call "
                                 f"but an array now; it must do one or the other consistently")
            self.has_stability = True
            s = np.array(s_raw, dtype=float)
            if s.shape != (n,):
                raise ValueError(
                    f"problem {name!r}: evaluate returned stability of shape {s.shape} for {n} points; "
                    f"expected ({n},)")
            all_finite = np.count_nonzero(np.isfinite(f + s)) == n    # one check for both arrays
        if not all_finite:
            finite = np.isfinite(f)
            n_bad = int(n - np.count_nonzero(finite))
            if n_bad:
                self.n_invalid += n_bad
                f[~finite] = np.inf
            if s is not None:
                nan = np.isnan(s)
                n_nan = int(np.count_nonzero(nan))
                if n_nan:
                    self.n_invalid_stability += n_nan
                    s[nan] = 0.0
        self.n_calls += 1
        self.n_evaluations += n
        return f, s
