"""Tests of the optimiser framework (mcss_planning.optim; spec §4.1, §5, §9, §12)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcss_planning.optim import (ALGORITHMS, BatchEvaluator, Evaluation, OptimResult, Problem, SearchSpace,
                                 Termination, available_algorithms, minimize)
from mcss_planning.optim.base import resolve_options
from mcss_planning.optim.dbo import (ball_rolling, dance_on_obstacle, dance_tangent, greedy_update,
                                     group_sizes, roll_without_obstacle, shrinking_region)
from mcss_planning.optim.idbo import chebyshev_initialization
from mcss_planning.optim.pso import inertia_weight, move_particles
from mcss_planning.optim.sdbo import (IMPROVEMENTS, SDBO, acceleration_factor, mutate_best,
                                      sca_amplitude, sca_inertia_weight, select_fittest, sine_cosine_update,
                                      stability_pull)

D = 12
ALGOS = ("pso", "dbo", "idbo", "sdbo")
ALL_OFF = {name: False for name in IMPROVEMENTS}
NO_STABILITY = {"stability": False, "acceleration": False}   # for problems without S_c


def no_stability_options(algorithm):
    return dict(NO_STABILITY) if algorithm == "sdbo" else {}


# --------------------------------------------------------------------------------------------------
# test problems (12-D, box [-3, 3]); optima away from the centre and the corners of the box
# --------------------------------------------------------------------------------------------------
SHIFT = 0.5


def sphere(x):
    return Evaluation(np.sum((x - SHIFT) ** 2, axis=1))


def rastrigin(x):
    y = x - SHIFT
    return Evaluation(10.0 * x.shape[1] + np.sum(y ** 2 - 10.0 * np.cos(2.0 * np.pi * y), axis=1))


def rosenbrock(x):
    """Standard Rosenbrock, optimum 0 at x = (1, ..., 1) (u = 2/3 in unit space)."""
    return Evaluation(np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1))


def box_problem(fn, name, dim=D, half=3.0):
    return Problem(name, -half * np.ones(dim), half * np.ones(dim), fn)


class Spy:
    """Wraps an evaluate function; records every batch (real-space copy) and its result."""

    def __init__(self, fn):
        self.fn = fn
        self.batches = []
        self.results = []

    def __call__(self, x):
        self.batches.append(np.array(x, copy=True))
        out = self.fn(x)
        self.results.append(out)
        return out


def half_space_problem(w_st, spy=None):
    """S_c = 0 where x_0 < 0, else 1 (spec §5.5 threshold 0.6); fitness = sphere toward an unstable
    point (x_0 = -0.5) + w_st·max(0, S_th - S_c) (the P_st form of spec §4.2). The constrained optimum
    lies on the stable side of x_0 = 0 (f = 0.25); the unstable optimum has f = 0.6·w_st."""
    c = np.full(D, 0.5)
    c[0] = -0.5

    def fn(x):
        s = (x[:, 0] >= 0.0).astype(float)
        return Evaluation(np.sum((x - c) ** 2, axis=1) + w_st * np.maximum(0.0, 0.6 - s), s)

    return box_problem(spy(fn) if spy else fn, "half_space_stability")


def graded_stability_sphere(x):
    """Sphere with a smooth synthetic stability factor in [0, 1] (for flag/trajectory tests)."""
    s = 0.5 * (1.0 + np.tanh(x[:, 0] + 0.5 * x[:, 1]))
    return Evaluation(np.sum((x - SHIFT) ** 2, axis=1) + 10.0 * np.maximum(0.0, 0.6 - s), s)


def run(algorithm, problem, seed=0, iterations=100, **options):
    return minimize(algorithm, problem, Termination(max_iterations=iterations), np.random.default_rng(seed),
                    **options)


# --------------------------------------------------------------------------------------------------
# search quality on standard functions
# --------------------------------------------------------------------------------------------------
# best/initial-best after 100 iterations, N = 30, every seed of SEEDS (measured worst cases ~0.07, 0.43
# and 0.04; the bounds leave margin but still require a substantial improvement)
IMPROVEMENT = {"sphere": 0.1, "rastrigin": 0.6, "rosenbrock": 0.1}
FUNCTIONS = {"sphere": sphere, "rastrigin": rastrigin, "rosenbrock": rosenbrock}
SEEDS = (0, 1, 2)


@pytest.mark.parametrize("algorithm", ALGOS)
@pytest.mark.parametrize("function", sorted(FUNCTIONS))
def test_every_algorithm_improves_substantially(algorithm, function):
    problem = box_problem(FUNCTIONS[function], function)
    for seed in SEEDS:
        res = run(algorithm, problem, seed, **no_stability_options(algorithm))
        assert res.best_fitness <= IMPROVEMENT[function] * res.initial_best_fitness, \
            (algorithm, function, seed)
        assert np.all(np.diff(res.convergence) <= 0.0)
        assert res.convergence[-1] == res.best_fitness


# sphere (optimum 0 at x = 0.5·1): median over 5 seeds of the final best fitness <= SPHERE_TOL, i.e. a
# median distance to the optimum below sqrt(0.1) = 0.32 (box half-width 3)
SPHERE_TOL = 0.1


@pytest.mark.parametrize("algorithm", ALGOS)
def test_sphere_ends_within_tolerance(algorithm):
    problem = box_problem(sphere, "sphere")
    results = [run(algorithm, problem, seed, **no_stability_options(algorithm)) for seed in range(5)]
    assert np.median([r.best_fitness for r in results]) <= SPHERE_TOL
    for r in results:
        assert r.best_fitness == pytest.approx(float(np.sum((r.best_x - SHIFT) ** 2)), rel=1e-12)


# --------------------------------------------------------------------------------------------------
# determinism, results, labels
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("algorithm", ALGOS)
def test_deterministic_for_a_seed_and_different_across_seeds(algorithm):
    problem = box_problem(rastrigin, "rastrigin")
    opts = no_stability_options(algorithm)
    a = run(algorithm, problem, 7, iterations=20, **opts)
    b = run(algorithm, problem, 7, iterations=20, **opts)
    c = run(algorithm, problem, 8, iterations=20, **opts)
    np.testing.assert_array_equal(a.best_x, b.best_x)
    np.testing.assert_array_equal(a.convergence, b.convergence)
    np.testing.assert_array_equal(a.mean_fitness, b.mean_fitness)
    assert (a.n_calls, a.n_evaluations) == (b.n_calls, b.n_evaluations)
    assert not np.array_equal(a.best_x, c.best_x)
    assert not np.array_equal(a.convergence, c.convergence)


@pytest.mark.parametrize("algorithm", ALGOS)
def test_result_fields(algorithm):
    res = run(algorithm, box_problem(sphere, "sphere"), 3, iterations=15, **no_stability_options(algorithm))
    assert isinstance(res, OptimResult)
    assert res.algorithm == algorithm
    assert res.iterations == 15 and res.stop_reason == "max_iterations"
    assert res.convergence.shape == (15,) and res.mean_fitness.shape == (15,)
    assert np.all(res.mean_fitness >= res.convergence)
    assert res.best_x.shape == (D,)
    assert res.best_stability is None
    assert res.runtime_s > 0.0
    assert res.options["population"] == 30 and res.options["space"] == "unit"
    assert res.best_fitness <= res.initial_best_fitness
    with pytest.raises(AttributeError):
        res.best_fitness = 0.0
    assert not res.best_x.flags.writeable


def test_labels():
    problem = box_problem(sphere, "sphere")
    assert "stand-in" in run("idbo", problem, iterations=1).label
    assert run("pso", problem, iterations=1).label.startswith("PSO")
    assert run("dbo", problem, iterations=1).label.startswith("DBO")
    assert run("sdbo", box_problem(graded_stability_sphere, "g"), iterations=1).label == "SDBO (spec §5)"
    assert "off: stability, acceleration" in run("sdbo", problem, iterations=1, **NO_STABILITY).label
    assert available_algorithms() == tuple(ALGORITHMS) == ALGOS


def test_best_stability_is_reported_when_the_problem_has_one():
    res = run("dbo", box_problem(graded_stability_sphere, "g"), 1, iterations=10)
    x = res.best_x
    expected = 0.5 * (1.0 + math.tanh(x[0] + 0.5 * x[1]))
    assert res.best_stability == pytest.approx(expected, rel=1e-12)


# --------------------------------------------------------------------------------------------------
# DBO structure (spec §5.1)
# --------------------------------------------------------------------------------------------------
def test_dbo_group_sizes():
    assert group_sizes(30) == (6, 6, 7, 11)
    assert group_sizes(10) == (2, 2, 2, 4)
    assert group_sizes(50) == (10, 10, 12, 18)
    for n in range(5, 201):
        sizes = group_sizes(n)
        assert sum(sizes) == n and min(sizes) >= 1
        for size, frac in zip(sizes, (6 / 30, 6 / 30, 7 / 30, 11 / 30)):
            assert abs(size - frac * n) <= 1.5, (n, sizes)
    with pytest.raises(ValueError, match="at least 5"):
        group_sizes(4)


def test_dbo_rollers_are_evaluated_before_the_rest():
    """X* needs the rollers' fitness: per iteration one call with the rollers, one with the others."""
    for n in (10, 30, 50):
        spy = Spy(sphere)
        res = run("dbo", box_problem(spy, "sphere"), population=n, iterations=6)
        n_roll = group_sizes(n)[0]
        assert [b.shape[0] for b in spy.batches] == [n] + [n_roll, n - n_roll] * 6
        assert res.n_calls == len(spy.batches) and res.n_evaluations == n + 6 * n


def test_ball_rolling_matches_eqs_1_and_2_row_by_row():
    rng = np.random.default_rng(5)
    x, x_prev, worst = rng.random((8, D)), rng.random((8, D)), rng.random(D)
    r = rng.random((3, 8))
    r[0, :4] = 0.95      # dance
    r[0, 4:] = 0.5       # roll
    r[1] = [0.05, 0.5, 0.05, 0.5, 0.05, 0.5, 0.05, 0.5]
    out = ball_rolling(x, x_prev, worst, r, k=0.1, b=0.3, p_alpha_negative=0.1, p_dance=0.1,
                       r2_per_iteration=False)
    alpha = np.where(r[1] > 0.1, 1.0, -1.0)
    for i in range(4):
        np.testing.assert_allclose(out[i], x[i] + np.tan(np.pi * r[2, i]) * np.abs(x[i] - x_prev[i]))
    for i in range(4, 8):
        np.testing.assert_allclose(out[i], x[i] + alpha[i] * 0.1 * x_prev[i] + 0.3 * np.abs(x[i] - worst))
    # per-iteration switch: r2[0] decides for every beetle
    r[0, 0] = 0.2
    out_iter = ball_rolling(x, x_prev, worst, r, k=0.1, b=0.3, p_alpha_negative=0.1, p_dance=0.1,
                            r2_per_iteration=True)
    np.testing.assert_allclose(out_iter, roll_without_obstacle(x, x_prev, worst, alpha, 0.1, 0.3))


def test_dance_skips_singular_angles():
    x = np.ones((5, 3))
    x_prev = np.zeros((5, 3))
    theta = np.array([0.0, 0.5 * np.pi + 5e-4, np.pi - 1e-4, 0.5e-3, 0.3])
    out = dance_on_obstacle(x, x_prev, theta)
    np.testing.assert_array_equal(out[:4], x[:4])
    np.testing.assert_allclose(out[4], 1.0 + np.tan(0.3))
    theta = np.linspace(0.0, np.pi, 100001, endpoint=False)
    assert np.all(np.abs(dance_tangent(theta)) <= 1.0 / math.tan(1e-3) + 1.0)


@given(center=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), r=st.floats(0.0, 1.0),
       space=st.sampled_from(["unit", "centered"]))
@settings(max_examples=60, deadline=None)
def test_shrinking_regions_are_ordered_and_inside_the_box(center, r, space):
    lo = 0.0 if space == "unit" else -1.0
    c = np.clip(np.array(center), lo, 1.0)
    lower, upper = shrinking_region(c, r, lo, 1.0)
    assert np.all(lower <= upper) and np.all(lower >= lo) and np.all(upper <= 1.0)
    assert np.all(lower <= c + 1e-15) and np.all(c <= upper + 1e-15)
    if space == "unit":   # spec formula max(X(1-R), Lb), min(X(1+R), Ub)
        np.testing.assert_allclose(lower, np.maximum(c * (1 - r), 0.0))
        np.testing.assert_allclose(upper, np.minimum(c * (1 + r), 1.0))


def test_greedy_update_keeps_only_strict_improvements_and_leaves_inputs_alone():
    rng = np.random.default_rng(2)
    mx, tx = rng.random((6, 4)), rng.random((6, 4))
    mf = np.array([1.0, 2.0, 3.0, np.inf, 5.0, 6.0])
    tf = np.array([0.5, 2.0, 4.0, 7.0, np.inf, 1.0])
    copies = [a.copy() for a in (mx, mf, tx, tf)]
    x, f, s = greedy_update(mx, mf, None, tx, tf, None)
    better = np.array([True, False, False, True, False, True])
    np.testing.assert_array_equal(x, np.where(better[:, None], tx, mx))
    np.testing.assert_array_equal(f, np.where(better, tf, mf))
    assert s is None
    for a, b in zip((mx, mf, tx, tf), copies):
        np.testing.assert_array_equal(a, b)


def test_dbo_r2_flag_changes_the_search():
    problem = box_problem(rastrigin, "rastrigin")
    a = run("dbo", problem, 4, iterations=30)
    b = run("dbo", problem, 4, iterations=30, dbo_r2_per_iteration=True)
    assert not np.array_equal(a.mean_fitness, b.mean_fitness)


# --------------------------------------------------------------------------------------------------
# IDBO and PSO steps
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["unit", "centered"])
def test_chebyshev_initialisation(kind):
    space = SearchSpace(-np.ones(D), np.ones(D), kind)
    u = chebyshev_initialization(np.random.default_rng(0), 30, space)
    assert u.shape == (30, D) and np.all(u >= space.lo) and np.all(u <= space.hi)
    assert len(np.unique(u.round(12), axis=0)) == 30          # no duplicated individuals
    z = 2.0 * (u - space.lo) / space.width - 1.0               # back to [-1, 1]
    for i in range(1, 30):                                    # z_{n+1} = cos(n arccos z_n), n from 2
        np.testing.assert_allclose(z[i], np.cos((i + 1) * np.arccos(np.clip(z[i - 1], -1, 1))), atol=1e-9)


def test_pso_schedule_and_reflection():
    assert inertia_weight(1, 100, 0.9, 0.4) == 0.9
    assert inertia_weight(100, 100, 0.9, 0.4) == pytest.approx(0.4)
    x = np.array([[0.9, 0.1, 0.5]])
    v = np.array([[0.2, -0.3, 0.1]])
    x_new, v_new = move_particles(x, v, 0.0, 1.0)
    np.testing.assert_allclose(x_new, [[1.0, 0.0, 0.6]])
    np.testing.assert_allclose(v_new, [[-0.2, 0.3, 0.1]])


def test_pso_one_call_per_iteration():
    spy = Spy(sphere)
    res = run("pso", box_problem(spy, "sphere"), iterations=9, population=12)
    assert [b.shape[0] for b in spy.batches] == [12] * 10
    assert res.n_calls == 10 and res.n_evaluations == 120


# --------------------------------------------------------------------------------------------------
# SDBO (spec §5.2–§5.7)
# --------------------------------------------------------------------------------------------------
def test_obl_keeps_the_fittest_n_of_2n():
    spy = Spy(sphere)
    problem = box_problem(spy, "sphere")
    space = SearchSpace.for_problem(problem)
    options = resolve_options("sdbo", SDBO.option_specs, dict(NO_STABILITY))
    algo = SDBO(options, 30, space, 100, 0.6)
    algo.initialize(BatchEvaluator(problem, space), np.random.default_rng(11))
    assert len(spy.batches) == 1 and spy.batches[0].shape == (60, D)   # one call, 2N points
    x = spy.batches[0]
    np.testing.assert_allclose(x[30:], problem.lower + problem.upper - x[:30], atol=1e-12)   # Eq. 8
    f = spy.results[0].fitness
    np.testing.assert_array_equal(np.sort(algo.mem_f), np.sort(f)[:30])
    assert algo.mem_f.max() <= np.sort(f)[29]
    np.testing.assert_allclose(space.to_real(algo.mem_x), x[select_fittest(f, 30)], atol=1e-12)
    assert algo.best_f == f.min()


def test_select_fittest_breaks_ties_by_index():
    f = np.array([3.0, 1.0, 1.0, 2.0, 1.0])
    np.testing.assert_array_equal(select_fittest(f, 3), [1, 2, 4])


def sdbo_call_sizes(options, n=30, iterations=5):
    """Batch sizes of the initial call and, per iteration, of that iteration's calls."""
    spy = Spy(graded_stability_sphere)
    marks = []
    res = minimize("sdbo", box_problem(spy, "g"), Termination(iterations), np.random.default_rng(2),
                   population=n, callback=lambda i, b: marks.append(len(spy.batches)), **options)
    sizes = [b.shape[0] for b in spy.batches]
    assert res.n_calls == len(sizes) and res.n_evaluations == sum(sizes)
    per_iteration = [sizes[a:b] for a, b in zip([1] + marks[:-1], marks)]
    return sizes[0], per_iteration


def test_sdbo_evaluation_calls_per_step():
    assert sdbo_call_sizes(ALL_OFF) == (30, [[6, 24]] * 5)
    assert sdbo_call_sizes({**ALL_OFF, "obl": True}) == (60, [[6, 24]] * 5)
    assert sdbo_call_sizes({**ALL_OFF, "mutation": True}) == (30, [[6, 24, 1]] * 5)
    first, per_iteration = sdbo_call_sizes({**ALL_OFF, "stability": True})
    # rollers, rest, then at most one batched re-evaluation of the moved (unstable) trials
    assert first == 30
    for calls in per_iteration:
        assert calls[:2] == [6, 24] and len(calls) <= 3
        assert all(1 <= c <= 30 for c in calls[2:])
    assert any(len(calls) == 3 for calls in per_iteration)
    first, per_iteration = sdbo_call_sizes({}, n=10)
    assert first == 20 and all(calls[:2] == [2, 8] and calls[-1] == 1 and len(calls) in (3, 4)
                               for calls in per_iteration)


@pytest.mark.parametrize("space", ["unit", "centered"])
@pytest.mark.parametrize("problem_fn", [rastrigin, graded_stability_sphere])
def test_sdbo_with_all_improvements_off_is_dbo(space, problem_fn):
    problem = box_problem(problem_fn, "p")
    for seed in (0, 1):
        a = run("dbo", problem, seed, iterations=40, space=space)
        b = run("sdbo", problem, seed, iterations=40, space=space, **ALL_OFF)
        np.testing.assert_array_equal(a.best_x, b.best_x)
        np.testing.assert_array_equal(a.convergence, b.convergence)
        np.testing.assert_array_equal(a.mean_fitness, b.mean_fitness)
        assert (a.n_calls, a.n_evaluations, a.best_stability) == \
            (b.n_calls, b.n_evaluations, b.best_stability)
    a = run("dbo", problem, 3, iterations=20, population=13, dbo_r2_per_iteration=True, k=0.2)
    b = run("sdbo", problem, 3, iterations=20, population=13, dbo_r2_per_iteration=True, k=0.2, **ALL_OFF)
    np.testing.assert_array_equal(a.convergence, b.convergence)


def evaluated_points(algorithm, problem_fn, seed, iterations, **options):
    """The search trajectory: every point the run evaluates, in order."""
    spy = Spy(problem_fn)
    run(algorithm, box_problem(spy, "p"), seed, iterations=iterations, **options)
    return np.concatenate(spy.batches)


@pytest.mark.parametrize("change", [
    {"obl": False}, {"sca": False}, {"mutation": False}, {"stability": False}, {"acceleration": False},
    {"sca_original_ranges": True}, {"mutation_operator": "gauss_rel"}, {"mutation_operator": "cauchy_abs"},
    {"stability_target": "best_stable"}, {"space": "centered"}, {"gamma": 1.2}, {"sca_members": 2},
])
def test_each_sdbo_option_changes_the_trajectory(change):
    base = evaluated_points("sdbo", graded_stability_sphere, 6, 40)
    other = evaluated_points("sdbo", graded_stability_sphere, 6, 40, **change)
    assert base.shape != other.shape or not np.array_equal(base, other), change


def test_mutation_replace_worst_overwrites_the_worst_memory_on_acceptance():
    problem = box_problem(lambda x: Evaluation(np.sum(x, axis=1)), "slope")    # optimum at u = 0
    space = SearchSpace.for_problem(problem)
    for replace in (False, True):
        options = resolve_options("sdbo", SDBO.option_specs, {**ALL_OFF, "mutation": True,
                                                               "mutation_replace_worst": replace})
        algo = SDBO(options, 10, space, 10, 0.6)
        ev = BatchEvaluator(problem, space)
        rng = np.random.default_rng(0)
        algo.initialize(ev, rng)
        algo.best_u = np.full(D, 0.9)                                           # a poor best
        algo.best_f = float(np.sum(space.to_real(algo.best_u)))
        worst = int(algo.mem_f.argmax())
        mem_before = algo.mem_x.copy()
        for t in range(1, 30):
            algo.after_update(t, ev, rng)
            if algo.n_mutations_accepted:
                break
        assert algo.n_mutations_accepted == 1
        if replace:
            np.testing.assert_array_equal(algo.mem_x[worst], algo.best_u)
            assert algo.mem_f[worst] == algo.best_f
        else:
            np.testing.assert_array_equal(algo.mem_x, mem_before)


def test_acceleration_without_stability_has_no_effect():
    """ε_c only scales the Eq. 15 pull (spec §5.6)."""
    problem = box_problem(graded_stability_sphere, "g")
    a = run("sdbo", problem, 6, iterations=30, stability=False, acceleration=True)
    b = run("sdbo", problem, 6, iterations=30, stability=False, acceleration=False)
    np.testing.assert_array_equal(a.convergence, b.convergence)


def test_sca_update_formula_and_schedules():
    assert sca_inertia_weight(0, 100, 0.9, 0.4) == 0.9
    assert sca_inertia_weight(100, 100, 0.9, 0.4) == pytest.approx(0.4)
    assert sca_amplitude(0, 100, 2.0, 3.0) == 2.0
    assert sca_amplitude(100, 100, 2.0, 3.0) == pytest.approx(2.0 * math.exp(-3.0))
    rng = np.random.default_rng(0)
    x, p = rng.random((5, D)), rng.random(D)
    r = rng.random((3, 5, D))
    s2, s3, s4 = 2 * np.pi * r[0], 4 * r[1] - 2, 2 * r[2] - 1
    expected = 0.7 * x + 0.5 * np.where(s4 < 0, np.sin(s2), np.cos(s2)) * np.abs(s3 * p - x)
    np.testing.assert_allclose(sine_cosine_update(x, p, 0.7, 0.5, r), expected, atol=1e-12)
    s3o = 2 * r[1]
    expected_o = 0.7 * x + 0.5 * np.where(r[2] < 0.5, np.sin(s2), np.cos(s2)) * np.abs(s3o * p - x)
    np.testing.assert_allclose(sine_cosine_update(x, p, 0.7, 0.5, r, True), expected_o, atol=1e-12)


def test_sca_members_are_the_last_thieves():
    problem = box_problem(graded_stability_sphere, "g")
    for n, expected in ((30, 5), (10, 2), (50, 8), (5, 1)):
        space = SearchSpace.for_problem(problem)
        algo = SDBO(resolve_options("sdbo", SDBO.option_specs, {}), n, space, 10, 0.6)
        assert algo.n_sca == expected
    algo = SDBO(resolve_options("sdbo", SDBO.option_specs, {"sca_members": 20}), 30, space, 10, 0.6)
    assert algo.n_sca == 11


def test_acceleration_factor_range():
    f = np.array([0.0, 1.0, 2.0, 5.0, 100.0, np.inf])
    eps = acceleration_factor(f, 1.0, 3.0, 1.5)
    np.testing.assert_allclose(eps, [1.0, 1.0, 1.25, 1.5, 1.5, 1.5])
    np.testing.assert_array_equal(acceleration_factor(f, math.inf, math.inf, 1.5), np.ones(6))
    np.testing.assert_array_equal(acceleration_factor(f, 1.0, 3.0, 1.0), np.ones(6))


@given(seed=st.integers(0, 2 ** 32 - 1), eps=st.floats(1.0, 1.5), s=st.floats(0.0, 0.599))
@settings(max_examples=50, deadline=None)
def test_stability_pull_never_moves_away_from_the_target(seed, eps, s):
    rng = np.random.default_rng(seed)
    x, target = rng.random((4, D)), rng.random(D)
    new, moved = stability_pull(x, np.full(4, s), target, np.full(4, eps), 0.6, rng.random((4, D)))
    assert np.all(np.abs(new - target) <= np.abs(x - target) + 1e-12)
    assert np.all(moved)
    # continuous at the threshold: no pull at S_c = S_th
    same, moved0 = stability_pull(x, np.full(4, 0.6), target, np.full(4, eps), 0.6, rng.random((4, D)))
    np.testing.assert_allclose(same, x)
    assert not moved0.any()


@pytest.mark.parametrize("operator", ["cauchy_rel", "gauss_rel", "cauchy_abs"])
def test_mutation_operators_stay_in_bounds(operator):
    rng = np.random.default_rng(1)
    for lo in (0.0, -1.0):
        for _ in range(50):
            best = rng.uniform(lo, 1.0, D)
            m = mutate_best(best, rng, operator, 0.05, 1.0 - lo, lo, 1.0)
            assert m.shape == (D,) and np.all(m >= lo) and np.all(m <= 1.0)
            assert not np.array_equal(m, best)


def test_mutation_is_greedy():
    spy = Spy(sphere)
    res = run("sdbo", box_problem(spy, "sphere"), 9, iterations=30, **{**ALL_OFF, "mutation": True})
    mutants = [(b, r.fitness[0]) for b, r in zip(spy.batches, spy.results) if b.shape[0] == 1]
    assert len(mutants) == 30
    assert res.best_fitness <= min(f for _, f in mutants)
    assert res.best_fitness == min(float(r.fitness.min()) for r in spy.results)


def test_stability_option_needs_stability_from_the_problem():
    with pytest.raises(ValueError, match="stability=None.*SDBO option stability=True"):
        run("sdbo", box_problem(sphere, "sphere"), iterations=2)
    run("sdbo", box_problem(sphere, "sphere"), iterations=2, stability=False)   # fine without


def stable_fraction(algorithm, problem, seeds, **options):
    results = [run(algorithm, problem, seed, **options) for seed in seeds]
    return sum(r.best_stability >= 0.6 for r in results), results


@pytest.mark.parametrize("w_st", [0.45, 1.0])
def test_stability_pull_toward_best_stable_memory_ends_stable_more_often_than_dbo(w_st):
    """S_c = 0 in half the space; the raw objective pulls into the unstable half. Over 10 seeds SDBO's
    stability-constrained update (Eq. 15, with the pull toward the best stable memory) ends on a stable
    best strictly more often than plain DBO, and in at least 8 of the 10 runs.

    Measured: DBO 4/10 (w=0.45) and 8/10 (w=1); SDBO stability only 10/10 and 10/10. The spec's literal
    target X^b reaches 1/10 and 2/10 here (it converges into the unstable basin once X^b is unstable),
    see the module docstring of sdbo.py.
    """
    problem = half_space_problem(w_st)
    seeds = range(10)
    n_dbo, _ = stable_fraction("dbo", problem, seeds)
    n_sdbo, results = stable_fraction("sdbo", problem, seeds, **{**ALL_OFF, "stability": True},
                                      stability_target="best_stable")
    assert n_sdbo > n_dbo and n_sdbo >= 8, (n_dbo, n_sdbo)
    n_all, _ = stable_fraction("sdbo", problem, seeds, stability_target="best_stable")
    assert n_all > n_dbo, (n_dbo, n_all)


def test_stability_pull_moves_unstable_trials_and_reevaluates_them():
    spy = Spy(lambda x: Evaluation(np.sum(x ** 2, axis=1), (x[:, 0] >= 0.0).astype(float)))
    problem = box_problem(spy, "half")
    space = SearchSpace.for_problem(problem)
    options = resolve_options("sdbo", SDBO.option_specs, {**ALL_OFF, "stability": True})
    algo = SDBO(options, 30, space, 20, 0.6)
    ev = BatchEvaluator(problem, space, "stability")
    rng = np.random.default_rng(3)
    algo.initialize(ev, rng)
    for t in range(1, 6):
        algo.iterate(t, ev, rng)
    assert algo.n_repaired > 0
    # every re-evaluated batch holds only points that were unstable trials before: never all N at once
    assert all(b.shape[0] < 30 for b in spy.batches[1:])


# --------------------------------------------------------------------------------------------------
# termination and callback
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("algorithm", ALGOS)
def test_callback_can_stop_the_run(algorithm):
    seen = []

    def callback(iteration, best):
        seen.append((iteration, best))
        return iteration == 5

    res = minimize(algorithm, box_problem(sphere, "sphere"), Termination(100), np.random.default_rng(0),
                   callback=callback, **no_stability_options(algorithm))
    assert res.iterations == 5 and res.stop_reason == "callback"
    assert [i for i, _ in seen] == [1, 2, 3, 4, 5]
    np.testing.assert_array_equal([b for _, b in seen], res.convergence)


def test_callback_returning_none_does_not_stop():
    res = minimize("dbo", box_problem(sphere, "sphere"), Termination(12), np.random.default_rng(0),
                   callback=lambda i, b: None)
    assert res.iterations == 12 and res.stop_reason == "max_iterations"


def test_max_evaluations_and_target_fitness():
    problem = box_problem(sphere, "sphere")
    res = minimize("pso", problem, Termination(100, max_evaluations=300), np.random.default_rng(0))
    assert res.stop_reason == "max_evaluations" and res.n_evaluations == 300 and res.iterations == 9
    res = minimize("dbo", problem, Termination(500, target_fitness=1.0), np.random.default_rng(0))
    assert res.stop_reason == "target_fitness" and res.best_fitness <= 1.0
    assert res.convergence[-2] > 1.0 if res.iterations > 1 else True
    res = minimize("dbo", problem, Termination(10, target_fitness=1e9), np.random.default_rng(0))
    assert res.iterations == 0 and res.convergence.shape == (0,)


# --------------------------------------------------------------------------------------------------
# bounds (property test) and the search-space mapping
# --------------------------------------------------------------------------------------------------
@given(seed=st.integers(0, 2 ** 32 - 1), dim=st.integers(1, 5), algorithm=st.sampled_from(ALGOS),
       space=st.sampled_from(["unit", "centered"]), population=st.integers(5, 12),
       lower=st.floats(-1e3, 1e3), log_width=st.floats(-3.0, 3.0))
@settings(max_examples=60, deadline=None)
def test_bounds_are_always_respected(seed, dim, algorithm, space, population, lower, log_width):
    rng = np.random.default_rng(seed)
    lo = lower + rng.uniform(-1.0, 1.0, dim)
    hi = lo + 10.0 ** log_width * rng.uniform(0.5, 2.0, dim)
    centre = rng.uniform(lo, hi)

    def fn(x):
        return Evaluation(np.sum(((x - centre) / (hi - lo)) ** 2, axis=1),
                          0.5 * (1.0 + np.sin(7.0 * np.sum((x - lo) / (hi - lo), axis=1))))

    spy = Spy(fn)
    res = minimize(algorithm, Problem("box", lo, hi, spy), Termination(8), np.random.default_rng(seed),
                   population=population, space=space)
    for batch in spy.batches:
        assert np.all(np.isfinite(batch))
        assert np.all(batch >= lo) and np.all(batch <= hi)
    assert np.all(res.best_x >= lo) and np.all(res.best_x <= hi)
    assert res.n_evaluations == sum(b.shape[0] for b in spy.batches)


@pytest.mark.parametrize("kind", ["unit", "centered"])
def test_search_space_round_trip(kind):
    lower, upper = np.array([-3.0, 0.0, 10.0]), np.array([3.0, 1e-3, 20.0])
    space = SearchSpace(lower, upper, kind)
    np.testing.assert_array_equal(space.to_real(np.full(3, space.lo)), lower)
    np.testing.assert_array_equal(space.to_real(np.full(3, space.hi)), upper)
    x = np.array([[0.5, 2e-4, 17.0]])
    np.testing.assert_allclose(space.to_real(space.to_search(x)), x)
    np.testing.assert_allclose(space.to_real(space.opposite(space.to_search(x))), lower + upper - x)


# --------------------------------------------------------------------------------------------------
# invalid fitness values
# --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("algorithm", ALGOS)
def test_nan_and_inf_fitness_are_the_worst_and_counted(algorithm):
    def fn(x):
        f = np.sum((x - SHIFT) ** 2, axis=1)
        f[x[:, 0] < -1.0] = np.nan
        f[x[:, 1] > 2.0] = np.inf
        f[x[:, 2] < -2.0] = -np.inf
        return Evaluation(f, np.ones(x.shape[0]))

    res = run(algorithm, box_problem(fn, "nan"), 0, iterations=30)
    assert res.n_invalid > 0
    assert math.isfinite(res.best_fitness) and res.best_x[0] >= -1.0 and res.best_x[2] >= -2.0
    assert res.best_fitness == pytest.approx(float(np.sum((res.best_x - SHIFT) ** 2)))
    assert np.all(np.isfinite(res.mean_fitness))


@pytest.mark.parametrize("algorithm", ALGOS)
def test_all_nan_fitness_does_not_crash(algorithm):
    res = run(algorithm, box_problem(lambda x: Evaluation(np.full(x.shape[0], np.nan), np.zeros(x.shape[0])),
                                     "nan"), 0, iterations=5)
    assert res.best_fitness == math.inf and res.n_invalid == res.n_evaluations
    assert res.best_x.shape == (D,) and np.all(np.abs(res.best_x) <= 3.0)


def test_nan_stability_counts_as_unstable():
    problem = box_problem(lambda x: Evaluation(np.sum(x ** 2, axis=1), np.full(x.shape[0], np.nan)), "s")
    space = SearchSpace.for_problem(problem)
    ev = BatchEvaluator(problem, space)
    f, s = ev(np.full((3, D), 0.5))
    np.testing.assert_array_equal(s, 0.0)
    assert ev.n_invalid_stability == 3


# --------------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------------
def test_bad_problems_raise_clear_errors():
    with pytest.raises(ValueError, match="lower must be < upper.*index \\[1\\]"):
        Problem("p", [0.0, 1.0], [1.0, 1.0], sphere)
    with pytest.raises(ValueError, match="lower must be < upper"):
        Problem("p", [2.0], [1.0], sphere)
    with pytest.raises(ValueError, match="lower: non-finite"):
        Problem("p", [np.nan, 0.0], [1.0, 1.0], sphere)
    with pytest.raises(ValueError, match="upper: non-finite"):
        Problem("p", [0.0], [np.inf], sphere)
    with pytest.raises(ValueError, match="upper: shape"):
        Problem("p", [0.0, 0.0], [1.0], sphere)
    with pytest.raises(ValueError, match="evaluate"):
        Problem("p", [0.0], [1.0], "not callable")
    with pytest.raises(ValueError, match="stability_threshold"):
        Problem("p", [0.0], [1.0], sphere, stability_threshold=1.5)
    with pytest.raises(ValueError, match="name"):
        Problem("", [0.0], [1.0], sphere)


def test_bad_minimize_arguments_raise_clear_errors():
    problem = box_problem(sphere, "sphere")
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="unknown algorithm 'ga'; valid algorithms: pso, dbo, idbo, sdbo"):
        minimize("ga", problem, Termination(5), rng)
    for bad in (4, 0, -3, 2.5, True):
        with pytest.raises(ValueError, match="population"):
            minimize("dbo", problem, Termination(5), rng, population=bad)
    with pytest.raises(ValueError, match="unknown option.*'kk'.*valid options: .*dbo_r2_per_iteration"):
        minimize("dbo", problem, Termination(5), rng, kk=0.1)
    with pytest.raises(ValueError, match="option 'k' of algorithm 'dbo'"):
        minimize("dbo", problem, Termination(5), rng, k=0.5)
    with pytest.raises(ValueError, match="option 'space'.*'unit', 'centered'"):
        minimize("pso", problem, Termination(5), rng, space="log")
    with pytest.raises(ValueError, match="option 'obl'.*True or False"):
        minimize("sdbo", problem, Termination(5), rng, obl=1)
    with pytest.raises(ValueError, match="option 'mutation_operator'"):
        minimize("sdbo", problem, Termination(5), rng, mutation_operator="levy")
    with pytest.raises(ValueError, match="w_max must be >= w_min"):
        minimize("sdbo", problem, Termination(5), rng, w_max=0.3, **NO_STABILITY)
    with pytest.raises(ValueError, match="unknown option.*'obl'"):
        minimize("dbo", problem, Termination(5), rng, obl=True)
    with pytest.raises(ValueError, match="rng"):
        minimize("dbo", problem, Termination(5), 42)
    with pytest.raises(ValueError, match="problem"):
        minimize("dbo", "sphere", Termination(5), rng)
    with pytest.raises(ValueError, match="callback"):
        minimize("dbo", problem, Termination(5), rng, callback=3)


def test_bad_termination_raises():
    for kwargs in ({"max_iterations": 0}, {"max_iterations": 2.0}, {"max_evaluations": 0},
                   {"target_fitness": math.nan}):
        with pytest.raises(ValueError, match="Termination"):
            Termination(**kwargs)


def test_bad_evaluate_output_raises():
    rng = np.random.default_rng(0)
    wrong = box_problem(lambda x: Evaluation(np.zeros(x.shape[0] + 1)), "wrong")
    with pytest.raises(ValueError, match="'wrong'.*shape \\(31,\\).*expected \\(30,\\)"):
        minimize("dbo", wrong, Termination(3), rng)
    calls = []

    def flaky(x):
        calls.append(1)
        return Evaluation(np.zeros(x.shape[0]), np.ones(x.shape[0]) if len(calls) == 1 else None)

    with pytest.raises(ValueError, match="consistently"):
        minimize("dbo", box_problem(flaky, "flaky"), Termination(3), rng)
    with pytest.raises(ValueError, match="Evaluation.stability"):
        Evaluation(np.zeros(3), np.zeros(2))


@pytest.mark.parametrize("algorithm", ALGOS)
def test_initial_points_join_the_population_and_bound_the_result(algorithm):
    """A known point given as initial_points is evaluated with the initial population: the initial best
    is no worse than it, and neither is the result (the coordination's nominal-offsets warm start)."""
    problem = box_problem(rastrigin, "rastrigin")
    x0 = np.full((1, D), SHIFT + 0.02)  # near the optimum: far better than any random member
    f0 = float(rastrigin(x0).fitness[0])
    plain = run(algorithm, problem, 3, iterations=2, **no_stability_options(algorithm))
    seeded = minimize(algorithm, problem, Termination(max_iterations=2), np.random.default_rng(3), population=20,
                      initial_points=x0, **no_stability_options(algorithm))
    assert plain.initial_best_fitness > f0 + 1.0  # without it the start is far worse...
    assert seeded.initial_best_fitness == pytest.approx(f0, rel=1e-12)  # ...with it, it is that point
    assert seeded.best_fitness <= f0
    with pytest.raises(ValueError, match="initial_points"):
        minimize(algorithm, problem, Termination(max_iterations=2), np.random.default_rng(3), population=20,
                 initial_points=np.zeros((1, D + 1)), **no_stability_options(algorithm))
