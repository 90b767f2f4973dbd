"""Evolution (§4 of the paper): a genetic algorithm over the gene table, ask/tell and batched.

::

    from runner_usd.evolve import EvolveSpec, evolve
    result = evolve(EvolveSpec(speed=5.0, beta=0.0), seed=1)       # runner_usd.fitness.evaluate
    result.gene, result.scores, result.history

    ga = GeneticAlgorithm(spec, seed)                               # or drive it yourself
    while not ga.stop():
        X = ga.ask()
        ga.tell(X, evaluate(X, spec.beta))

Modules, in dependency order: :mod:`.evolve_spec` (what to evolve, unit-box encoding),
:mod:`.operators` (selection, SBX, mutation), :mod:`.pareto` (fronts and eq 16),
:mod:`.evaluation` (scoring through an injectable map), :mod:`.checkpoint` (atomic state files),
:mod:`.result`, :mod:`.algorithm` (the ask/tell GA) and :mod:`.driver` (the loop).
The evolution knows the gene table and the evaluation interface only; nothing of USD or the CLI.
"""

from __future__ import annotations

from .algorithm import GeneticAlgorithm
from .driver import default_evaluate, evolve
from .evaluation import (
    DEFAULT_EVALUATE,
    NONFINITE,
    SCORE_FIELDS,
    evaluate_population,
    load_evaluate,
)
from .evolve_spec import DEFAULT_FIXED, LOG_SCALED, Encoding, EvolveSpec  # noqa: I001
from .pareto import crowding_distance, eval_beta, nondominated_rank, pick, two_sided_rank
from .result import EvolveResult, Front

__all__ = [
    "EvolveSpec", "Encoding", "DEFAULT_FIXED", "LOG_SCALED",
    "eval_beta", "nondominated_rank", "crowding_distance", "two_sided_rank", "pick",
    "SCORE_FIELDS", "NONFINITE", "DEFAULT_EVALUATE", "evaluate_population", "load_evaluate",
    "EvolveResult", "Front", "GeneticAlgorithm", "evolve", "default_evaluate",
]
