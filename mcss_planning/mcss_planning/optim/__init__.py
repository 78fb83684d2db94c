"""Population-based optimisers for mcss_planning (spec §5, §9): problem / algorithm / termination.

    from mcss_planning.optim import Problem, Evaluation, Termination, minimize
    result = minimize("sdbo", problem, Termination(max_iterations=100), np.random.default_rng(1))

Algorithms: 'pso' (spec §9), 'dbo' (§5.1), 'idbo' (§9 stand-in), 'sdbo' (§5.2–§5.7). They know nothing
about paths: they minimise any :class:`Problem`.
"""
from .base import (ALGORITHMS, Algorithm, OptimResult, Termination, available_algorithms, get_algorithm,
                   minimize)
from .problem import SPACES, BatchEvaluator, Evaluation, Problem, SearchSpace

__all__ = [
    "ALGORITHMS", "Algorithm", "BatchEvaluator", "Evaluation", "OptimResult", "Problem", "SPACES",
    "SearchSpace", "Termination", "available_algorithms", "get_algorithm", "minimize",
]
