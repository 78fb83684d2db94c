"""Optimiser framework: termination, result, option handling, algorithm base class and ``minimize``.

pymoo-like separation (architecture §6): a :class:`~mcss_planning.optim.problem.Problem` (fitness and
optionally stability), an algorithm (one module per method: ``pso``, ``dbo``, ``idbo``, ``sdbo``; spec §5,
§9) and a :class:`Termination`. Algorithms work on the whole population at once in the normalised space
of spec §4.1 (``space='unit'``, default) or ``space='centered'`` (spec §12), through the counting
:class:`~mcss_planning.optim.problem.BatchEvaluator`.

Every run records the best-so-far fitness per iteration (the Fig. 11 curve of spec §5.7) and the
population's mean fitness per iteration.
"""
from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, ClassVar, Dict, Mapping, Optional, Tuple

import numpy as np

from mcss_core.validation import integer, number
from mcss_core.validation import rng as check_rng

from .problem import SPACES, BatchEvaluator, Problem, SearchSpace

#: name → "module:class" (resolved lazily; the algorithm modules import this one).
ALGORITHMS: Mapping[str, str] = MappingProxyType({
    "pso": "pso:PSO",
    "dbo": "dbo:DBO",
    "idbo": "idbo:IDBO",
    "sdbo": "sdbo:SDBO",
})

MIN_POPULATION = 5

Callback = Callable[[int, float], Optional[bool]]


# --------------------------------------------------------------------------------------------------
# Termination and result
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Termination:
    """When to stop (checked after every iteration).

    max_iterations: T_max; also sets the schedules that depend on t/T_max (DBO's R, PSO's and SCA's w,
        SCA's s1). Spec default 100 (§5.7, §11).
    max_evaluations: optional budget; the run stops after the first iteration that reaches it (an
        iteration is never cut in half, so the count may overshoot by one iteration's evaluations).
    target_fitness: optional; stop as soon as the best fitness is <= this value.
    """

    max_iterations: int = 100
    max_evaluations: Optional[int] = None
    target_fitness: Optional[float] = None

    def __post_init__(self) -> None:
        integer(self.max_iterations, "Termination.max_iterations", ge=1)
        if self.max_evaluations is not None:
            integer(self.max_evaluations, "Termination.max_evaluations", ge=1)
        if self.target_fitness is not None:
            number(self.target_fitness, "Termination.target_fitness")


@dataclass(frozen=True, eq=False)
class OptimResult:
    """Outcome of one run of :func:`minimize`.

    best_x is in real space; best_stability is S_c of best_x (None when the problem gives none).
    convergence[t-1] is the best-so-far fitness after iteration t; mean_fitness[t-1] is the mean of the
    finite fitness values of the population after iteration t (DBO family: the memories; PSO: the
    particles' current positions); both have length ``iterations``. initial_best_fitness is the best of
    the initial population. n_invalid counts non-finite fitness values returned by the problem (treated
    as +inf). stop_reason is one of 'max_iterations', 'max_evaluations', 'target_fitness', 'callback'.
    options holds every option actually used (defaults included) plus 'population'. best_u is best_x in
    the normalised search space. diagnostics holds algorithm counters (e.g. SDBO's n_repaired,
    n_mutations_accepted) and n_invalid_stability.
    """

    algorithm: str
    label: str
    best_x: np.ndarray
    best_fitness: float
    best_stability: Optional[float]
    convergence: np.ndarray
    mean_fitness: np.ndarray
    n_evaluations: int
    n_calls: int
    iterations: int
    runtime_s: float
    options: Dict[str, Any]
    initial_best_fitness: float = math.inf
    n_invalid: int = 0
    stop_reason: str = "max_iterations"
    best_u: Optional[np.ndarray] = field(default=None, repr=False)
    diagnostics: Dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------------
# Options
# --------------------------------------------------------------------------------------------------
def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


@dataclass(frozen=True)
class OptionSpec:
    """One keyword option of an algorithm: default, validity check and a description of valid values."""

    default: Any
    check: Callable[[Any], bool]
    expected: str
    convert: Callable[[Any], Any] = lambda v: v


def number_option(default: float, lo: float = -math.inf, hi: float = math.inf,
                  lo_open: bool = False, hi_open: bool = False) -> OptionSpec:
    """A finite real option in the interval lo..hi (open/closed as given)."""
    def check(v: Any) -> bool:
        if not _is_real(v) or not math.isfinite(float(v)):
            return False
        v = float(v)
        ok_lo = v > lo if lo_open else v >= lo
        ok_hi = v < hi if hi_open else v <= hi
        return ok_lo and ok_hi
    lb = "(" if lo_open else "["
    ub = ")" if hi_open else "]"
    return OptionSpec(default, check, f"a finite number in {lb}{lo:g}, {hi:g}{ub}", float)


def bool_option(default: bool) -> OptionSpec:
    return OptionSpec(default, lambda v: isinstance(v, (bool, np.bool_)), "True or False", bool)


def choice_option(default: str, choices: Tuple[str, ...]) -> OptionSpec:
    return OptionSpec(default, lambda v: isinstance(v, str) and v in choices,
                      "one of " + ", ".join(repr(c) for c in choices))


SPACE_OPTION = choice_option("unit", SPACES)


def resolve_options(algorithm: str, specs: Mapping[str, OptionSpec],
                    given: Mapping[str, Any]) -> Dict[str, Any]:
    """Defaults overlaid with the given options; unknown names or invalid values → ValueError."""
    unknown = sorted(set(given) - set(specs))
    if unknown:
        raise ValueError(f"unknown option(s) {', '.join(repr(u) for u in unknown)} for algorithm "
                         f"{algorithm!r}; valid options: {', '.join(sorted(specs))}")
    out: Dict[str, Any] = {}
    for name, spec in specs.items():
        if name in given:
            value = given[name]
            if not spec.check(value):
                raise ValueError(f"option {name!r} of algorithm {algorithm!r}: expected {spec.expected}, "
                                 f"got {value!r}")
            out[name] = spec.convert(value)
        else:
            out[name] = spec.default
    return out


# --------------------------------------------------------------------------------------------------
# Algorithm base class
# --------------------------------------------------------------------------------------------------
class Algorithm:
    """Population-based optimiser state machine: ``initialize`` once, then ``iterate(t)`` for t = 1..T.

    Subclasses set ``name``, ``option_specs`` and maintain ``best_u`` (normalised), ``best_f`` and
    ``best_s`` (stability of the best or None). All evaluations go through the BatchEvaluator, one call
    per population step.
    """

    name: ClassVar[str] = ""
    label: ClassVar[str] = ""
    option_specs: ClassVar[Mapping[str, OptionSpec]] = MappingProxyType({"space": SPACE_OPTION})

    def __init__(self, options: Mapping[str, Any], population: int, space: SearchSpace,
                 max_iterations: int, stability_threshold: float) -> None:
        self.options = dict(options)
        self.n = int(population)
        self.space = space
        self.dim = space.dimension
        self.lo = space.lo
        self.hi = space.hi
        self.max_iterations = int(max_iterations)
        self.stability_threshold = float(stability_threshold)
        self.best_u: np.ndarray = np.empty(0)
        self.best_f: float = math.inf
        self.best_s: Optional[float] = None

    # -- hooks for minimize ---------------------------------------------------------------------
    @classmethod
    def check_options(cls, options: Mapping[str, Any]) -> None:
        """Cross-option consistency checks (ValueError)."""

    @classmethod
    def stability_requirement(cls, options: Mapping[str, Any]) -> str:
        """Non-empty reason string when these options need ``Evaluation.stability``."""
        return ""

    @classmethod
    def make_label(cls, options: Mapping[str, Any]) -> str:
        return cls.label

    def initialize(self, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def iterate(self, t: int, evaluate: BatchEvaluator, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def mean_fitness(self) -> float:
        raise NotImplementedError

    def diagnostics(self) -> Dict[str, Any]:
        """Algorithm-specific counters for the result."""
        return {}

    # -- shared helpers -------------------------------------------------------------------------
    def clip(self, u: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(u, self.lo), self.hi)

    def population_arrays(self) -> Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]:
        """(positions, fitness, stability) of the members that carry the search (the memories), as
        views the optimiser keeps using; :meth:`include` writes into them."""
        raise NotImplementedError

    def include(self, u: np.ndarray, f: np.ndarray, s: Optional[np.ndarray]) -> None:
        """Put the evaluated points ``u`` (normalised) in place of the worst members of the population
        where they are better, and offer them as the best (``minimize(initial_points=...)``)."""
        x, fx, sx = self.population_arrays()
        worst = np.argsort(fx, kind="stable")[::-1][:len(u)]
        for row, j in enumerate(worst):
            if f[row] < fx[j]:
                x[j], fx[j] = u[row], f[row]
                if sx is not None and s is not None:
                    sx[j] = s[row]
        self._offer_best(u, f, s)

    def _offer_best(self, u: np.ndarray, f: np.ndarray, s: Optional[np.ndarray]) -> None:
        """Replace the global best by the best of (u, f, s) if strictly better."""
        j = int(f.argmin())
        if f[j] < self.best_f or self.best_u.size == 0:
            self.best_f = float(f[j])
            self.best_u = u[j].copy()
            self.best_s = None if s is None else float(s[j])


def finite_mean(f: np.ndarray) -> float:
    """Mean of the finite entries (inf when none is finite)."""
    values = f.tolist()
    total = sum(values)
    if math.isfinite(total):
        return total / len(values)
    finite = [v for v in values if math.isfinite(v)]
    return sum(finite) / len(finite) if finite else math.inf


def get_algorithm(name: str) -> type:
    """The Algorithm class registered under ``name`` (ValueError listing the valid names)."""
    if not isinstance(name, str) or name.lower() not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; valid algorithms: {', '.join(ALGORITHMS)}")
    module_name, cls_name = ALGORITHMS[name.lower()].split(":")
    module = importlib.import_module(f"{__package__}.{module_name}")
    return getattr(module, cls_name)


def available_algorithms() -> Tuple[str, ...]:
    return tuple(ALGORITHMS)


# --------------------------------------------------------------------------------------------------
# minimize
# --------------------------------------------------------------------------------------------------
def minimize(algorithm: str, problem: Problem, termination: Termination, rng: np.random.Generator,
             population: int = 30, callback: Optional[Callback] = None,
             initial_points: Optional[np.ndarray] = None, **options: Any) -> OptimResult:
    """Minimise ``problem`` with the named algorithm ('pso', 'dbo', 'idbo', 'sdbo').

    rng: the only source of randomness (same generator state → same result).
    population: N_P >= 5 (spec default 30).
    callback(iteration, best_fitness): called after every iteration; returning True stops the run
        (stop_reason 'callback'), e.g. for progress feedback and cancellation.
    initial_points: optional (k, D) points of the problem's space (k < population) evaluated after the
        initialisation and put in place of the worst members where better (a known feasible solution,
        e.g. the nominal robot-end trajectory, so the result is never worse than it).
    options: algorithm keyword options (see each module); unknown or invalid ones raise ValueError.
    """
    cls = get_algorithm(algorithm)
    if not isinstance(problem, Problem):
        raise ValueError(f"problem: expected a Problem, got {type(problem).__name__}")
    if not isinstance(termination, Termination):
        raise ValueError(f"termination: expected a Termination, got {type(termination).__name__}")
    check_rng(rng)
    integer(population, "population", ge=MIN_POPULATION)
    if callback is not None and not callable(callback):
        raise ValueError(f"callback: expected a callable or None, got {callback!r}")
    resolved = resolve_options(cls.name, cls.option_specs, options)
    cls.check_options(resolved)

    t_start = time.perf_counter()
    space = SearchSpace.for_problem(problem, resolved["space"])
    evaluate = BatchEvaluator(problem, space, cls.stability_requirement(resolved))
    algo = cls(resolved, population, space, termination.max_iterations, problem.stability_threshold)
    algo.initialize(evaluate, rng)
    if initial_points is not None:
        pts = np.asarray(initial_points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != space.dimension or not 0 < len(pts) < population \
                or not np.all(np.isfinite(pts)):
            raise ValueError(f"initial_points: expected k x {space.dimension} finite values with 0 < k < "
                             f"population ({population}), got shape {pts.shape}")
        u0 = space.clip(space.to_search(pts))
        f0, s0 = evaluate(u0)
        algo.include(u0, f0, s0)
    initial_best = algo.best_f

    convergence = []
    mean_fitness = []
    target = termination.target_fitness
    budget = termination.max_evaluations

    def reached() -> Optional[str]:
        if target is not None and algo.best_f <= target:
            return "target_fitness"
        if budget is not None and evaluate.n_evaluations >= budget:
            return "max_evaluations"
        return None

    stop_reason = reached()
    t = 0
    while stop_reason is None and t < termination.max_iterations:
        t += 1
        algo.iterate(t, evaluate, rng)
        convergence.append(algo.best_f)
        mean_fitness.append(algo.mean_fitness())
        if callback is not None and callback(t, algo.best_f):
            stop_reason = "callback"
            break
        stop_reason = reached()
    if stop_reason is None:
        stop_reason = "max_iterations"
    runtime = time.perf_counter() - t_start

    best_u = algo.best_u.copy()
    best_u.setflags(write=False)
    best_x = space.to_real(best_u)
    best_x.setflags(write=False)
    conv = np.asarray(convergence, dtype=float)
    conv.setflags(write=False)
    meanf = np.asarray(mean_fitness, dtype=float)
    meanf.setflags(write=False)
    used = dict(resolved)
    used["population"] = int(population)
    diagnostics = dict(algo.diagnostics())
    diagnostics["n_invalid_stability"] = evaluate.n_invalid_stability
    return OptimResult(
        algorithm=cls.name,
        label=cls.make_label(resolved),
        best_x=best_x,
        best_fitness=float(algo.best_f),
        best_stability=algo.best_s,
        convergence=conv,
        mean_fitness=meanf,
        n_evaluations=evaluate.n_evaluations,
        n_calls=evaluate.n_calls,
        iterations=t,
        runtime_s=runtime,
        options=used,
        initial_best_fitness=float(initial_best),
        n_invalid=evaluate.n_invalid,
        stop_reason=stop_reason,
        best_u=best_u,
        diagnostics=diagnostics,
    )
