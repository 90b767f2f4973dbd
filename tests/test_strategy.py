"""The refinement phase: runner_usd.evolve.strategy (CMA-ES) and the GA's phases around it."""

from __future__ import annotations

import numpy as np

from runner_usd import genes as gt
from runner_usd.evolve import EvolveSpec, GeneticAlgorithm, evolve
from runner_usd.evolve.strategy import EvolutionStrategy, fold

N = 7
_Q = np.linalg.qr(np.random.default_rng(42).standard_normal((N, N)))[0]


def valley(u, decades=3.0):
    """A rotated ellipsoid in the unit box, minimum 0 at 0.4: a narrow correlated valley.

    Its Hessian's condition number is ``10 ** (2 * decades)``.
    """
    y = (u - 0.4) @ _Q.T * np.logspace(0, decades, N)
    return np.sum(y * y, axis=1)


def test_strategy_learns_a_narrow_rotated_valley_and_stays_in_the_box():
    rng = np.random.default_rng(0)
    es = EvolutionStrategy(np.full(N, 0.8), 0.2, 16)
    for _ in range(300):
        x = es.ask(rng)
        assert (x >= 0).all() and (x <= 1).all()
        es.tell(x, valley(x), np.ones(len(x), dtype=bool))
    assert valley(fold(es.mean)[None])[0] < 1e-8
    np.testing.assert_allclose(fold(es.mean), 0.4, atol=1e-4)
    # The learned covariance is the inverse Hessian's shape: its axes follow the valley.
    cond = np.linalg.cond(es.C)
    assert 1e4 < cond < 1e8


def test_strategy_converges_to_an_optimum_on_the_bound():
    # The best runs put α or κ at a bound; the folded coordinates make that an interior optimum.
    rng = np.random.default_rng(2)
    target = np.array([1.0, 0.0, 0.3, 1.0, 0.6, 0.0, 0.5])
    es = EvolutionStrategy(np.full(N, 0.5), 0.2, 16)
    for _ in range(300):
        x = es.ask(rng)
        es.tell(x, np.sum((x - target) ** 2, axis=1), np.ones(len(x), dtype=bool))
    np.testing.assert_allclose(fold(es.mean), target, atol=1e-6)
    assert es.sigma < 1e-5


def test_strategy_with_nothing_feasible_keeps_its_mean_and_halves_its_step():
    es = EvolutionStrategy(np.full(N, 0.5), 0.2, 8)
    x = es.ask(np.random.default_rng(1))
    es.tell(x, np.ones(8), np.zeros(8, dtype=bool))
    assert es.sigma == 0.1 and (es.mean == 0.5).all()


def test_strategy_state_round_trips_to_the_same_samples():
    rng = np.random.default_rng(3)
    es = EvolutionStrategy(np.full(N, 0.3), 0.1, 12)
    for _ in range(5):
        x = es.ask(rng)
        es.tell(x, valley(x), np.ones(len(x), dtype=bool))
    copy = EvolutionStrategy.from_state(*es.state())
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    assert es.ask(r1).tobytes() == copy.ask(r2).tobytes()


def valley_evaluate(genes, beta=0.0):
    """The valley over the GA's own unit box (as the stand-ins of test_evolve do)."""
    from runner_usd.evolve import Encoding

    enc = Encoding(EvolveSpec(speed=5.0).fixed_values())
    g = valley(enc.encode(np.asarray(genes)), decades=1.5)
    n = len(g)
    return {"eval": g / (1 + g), "gamma": g, "effort": np.zeros(n),
            "feasible": np.ones(n, dtype=bool), "reason": np.zeros(n, dtype=int)}


def test_islands_halve_then_the_refinement_takes_over():
    ga = GeneticAlgorithm(EvolveSpec(speed=5.0, population=32, generations=12, explore=0.5),
                          seed=0)
    assert ga.explore_generations == 6
    while not ga.stop():
        if ga.generation == 6:
            assert [es.popsize for es in ga._es] == [16, 16]  # a strategy per island ...
        if ga.generation == 9:
            assert [es.popsize for es in ga._es] == [32]  # ... until the better one goes on
        X = ga.ask()
        assert X.shape == (32, gt.G)  # every generation is the same budget
        ga.tell(X, valley_evaluate(X))
    h = ga.history
    assert [r["islands"] for r in h] == [4, 4, 4, 2, 2, 2] + [0] * 6  # two are refined
    assert [r["phase"] for r in h] == ["islands"] * 6 + ["refine"] * 6
    best = [r["best_eval"] for r in h]
    assert all(b1 <= b0 for b0, b1 in zip(best, best[1:], strict=False))  # the hall of fame


def test_refinement_beats_the_ga_alone_in_a_narrow_valley_at_the_same_budget(paper_model):
    # the searches start around the paper model's default gene, where these were measured
    def best(explore, seed):
        spec = EvolveSpec(speed=5.0, population=32, generations=80, explore=explore)
        return evolve(spec, seed, valley_evaluate, progress=False).scores["gamma"]

    # Measured (two strategies of λ = 16): 0.0069 vs 0.23, 0.031 vs 0.26, 0.0040 vs 0.033.
    for seed in range(3):
        assert best(0.5, seed) < 0.25 * best(1.0, seed)


def test_small_populations_use_fewer_islands():
    ga = GeneticAlgorithm(EvolveSpec(speed=5.0, population=20, generations=4), seed=0)
    assert ga.islands_at(0) == 2  # at most one island per 8 individuals
    ga = GeneticAlgorithm(EvolveSpec(speed=5.0, population=20, generations=4, pareto=True),
                          seed=0)
    assert ga.explore_generations == 4 and ga.islands_at(0) == 1  # pareto: one population
