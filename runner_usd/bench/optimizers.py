"""Benchmark: our genetic algorithm against DEAP and pycma at the same evaluation budget.

Side by side in one run, each at ``population x generations`` evaluations and for several seeds
(medians reported):

Every method starts from the same initial population, our GA's first generation for the seed
(a Latin hypercube with the default gene and a cloud around it), and pays for evaluating it:

- **deap**: ``algorithms.eaMuPlusLambda`` on the same unit-box gene encoding, with DEAP's bounded
  SBX and polynomial mutation and the evaluation wired one gene at a time through
  ``toolbox.map`` — the way a DEAP user plugs in a per-individual fitness function; its first
  population is the initial population.
- **cma**: pycma's CMA-ES, ask/tell, population = our population, the batched evaluation,
  started at the initial population's best gene (σ₀ = 0.25 of the unit box); infeasible genes
  get eval 1.0 (worse than any feasible one, eq 16 < 1; CMA-ES uses ranks only); restarted
  with a new seed when it stops early (a flat all-infeasible generation) until the budget is
  spent.
- **ours**: :func:`runner_usd.evolve.evolve`, in-process batched map.

Prints the best eval and the wall time of each, and the ratios. deap and cma are the optional
extra ``bench`` (``pip install -e '.[bench]'``).

    runner-usd bench optimizers                        # 256 x 100, 5 seeds, runner_usd.fitness
    python -m runner_usd.bench.optimizers --population 64 --generations 20 --seeds 3
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import random
import sys
import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from .. import genes as gt
from .. import variant
from ..errors import ParameterError, RunnerError
from ..evolve import Encoding, EvolveSpec, GeneticAlgorithm, evolve, load_evaluate
from ..evolve.evaluation import as_scores

__all__ = ["METHODS", "run", "main"]

METHODS = ("ours", "cma", "deap")
INFEASIBLE_EVAL = 1.0  # what CMA-ES is told for an eliminated gene (any feasible eval is < 1)


def _name(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"


def _ours(evaluate, spec: EvolveSpec, seed: int) -> dict:
    t0 = time.perf_counter()
    r = evolve(spec, seed, evaluate, progress=False)
    wall = time.perf_counter() - t0
    return {"best_eval": r.scores["eval"], "wall_s": wall, "evaluations": r.evaluations}


def initial_population(spec: EvolveSpec, seed: int) -> np.ndarray:
    """Our GA's first generation for ``seed``, (population, G) genes: every method's start."""
    return GeneticAlgorithm(spec, seed).ask()


def _cma(evaluate, spec: EvolveSpec, seed: int) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "could not import matplotlib" at import time
        # deferred: pycma, loaded on first use
        import cma

    enc = Encoding(spec.fixed_values())
    t0 = time.perf_counter()
    first = initial_population(spec, seed)
    s0 = as_scores(evaluate(first, spec.beta), len(first))
    evals = len(first)
    best = float(s0["eval"].min())
    start = first[int(np.argmin(s0["eval"]))] if s0["feasible"].any() else enc.template
    x0 = enc.encode(gt.as_batch(start))[0]
    opts = {"bounds": [0.0, 1.0], "popsize": spec.population, "seed": seed + 1,
            "maxfevals": spec.population * (spec.generations - 1), "verbose": -9,
            # all-infeasible generations are flat; keep going rather than stop
            "tolflatfitness": spec.generations}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # flat-fitness notices while everything is infeasible
        restarts = 0
        es = cma.CMAEvolutionStrategy(x0, 0.25, opts)
        for _ in range(spec.generations - 1):
            if es.stop():
                # e.g. a first generation with no feasible gene is flat (tolfun): restart with
                # another seed, as CMA-ES users do, until the budget is spent
                restarts += 1
                opts["seed"] = seed + 1 + 1000 * restarts
                es = cma.CMAEvolutionStrategy(x0, 0.25, opts)
            u = np.array(es.ask())
            s = as_scores(evaluate(enc.decode(u), spec.beta), len(u))
            evals += len(u)
            best = min(best, float(s["eval"].min()))
            es.tell(list(u), np.where(s["feasible"], s["eval"], INFEASIBLE_EVAL).tolist())
    wall = time.perf_counter() - t0
    return {"best_eval": best if np.isfinite(best) else None, "wall_s": wall, "evaluations": evals,
            "restarts": restarts}


def _deap(evaluate, spec: EvolveSpec, seed: int) -> dict:
    # deferred: DEAP, loaded on first use
    from deap import algorithms, base, creator, tools

    enc = Encoding(spec.fixed_values())
    n, beta = enc.n, spec.beta
    if not hasattr(creator, "RunnerFitnessMin"):
        creator.create("RunnerFitnessMin", base.Fitness, weights=(-1.0,))
        creator.create("RunnerIndividual", list, fitness=creator.RunnerFitnessMin)
    count = [0]

    def one(ind):  # the per-individual fitness a DEAP user writes
        count[0] += 1
        s = as_scores(evaluate(enc.decode(np.array([ind])), beta), 1)
        return (float(s["eval"][0]),)

    tb = base.Toolbox()
    tb.register("evaluate", one)
    tb.register("mate", tools.cxSimulatedBinaryBounded, eta=15.0, low=0.0, up=1.0)
    tb.register("mutate", tools.mutPolynomialBounded, eta=20.0, low=0.0, up=1.0, indpb=1.0 / n)
    tb.register("select", tools.selBest)
    tb.register("map", map)
    random.seed(seed)
    t0 = time.perf_counter()
    pop = [creator.RunnerIndividual(map(float, u))
           for u in enc.encode(initial_population(spec, seed))]
    hof = tools.HallOfFame(1)
    algorithms.eaMuPlusLambda(pop, tb, mu=spec.population, lambda_=spec.population, cxpb=0.7,
                              mutpb=0.3, ngen=spec.generations - 1, halloffame=hof,
                              verbose=False)
    wall = time.perf_counter() - t0
    best = hof[0].fitness.values[0]
    return {"best_eval": best if np.isfinite(best) else None, "wall_s": wall,
            "evaluations": count[0]}


_RUNNERS = {"ours": _ours, "cma": _cma, "deap": _deap}


def _median(values) -> float | None:
    v = [np.inf if x is None else x for x in values]
    m = float(np.median(v)) if v else np.inf
    return m if np.isfinite(m) else None


def run(evaluate: Callable | None = None, *, speed: float = 5.0, beta: float = 0.0,
        population: int = 256, generations: int = 100, seeds: int = 5, seed0: int = 0,
        methods: Sequence[str] = METHODS, log: Callable[[str], None] | None = None) -> dict:
    """Run each optimizer for each seed and summarise.

    Parameters
    ----------
    evaluate : callable, optional
        ``evaluate(genes (B, G), beta) -> Scores``; :func:`runner_usd.fitness.evaluate` if None.
    speed, beta : float
        The task (m/s; β of eq 16).
    population, generations : int
        The budget of every method: population x generations evaluations.
    seeds : int
        Seeds ``seed0 .. seed0 + seeds - 1``; medians over them are reported.
    methods : sequence of str
        Any of :data:`METHODS`.
    log : callable, optional
        Called with one line per finished run.

    Returns
    -------
    dict
        ``methods[name]``: median best_eval and wall_s and the per-seed runs; ``ratios``:
        wall-time ratios (other / ours) and best-eval differences (ours - other, <= 0 is ours
        as good or better).
    """
    for m in methods:
        if m not in _RUNNERS:
            raise ParameterError("method", m, ", ".join(METHODS))
        if m != "ours" and importlib.util.find_spec(m) is None:
            raise ParameterError("method", m, f"methods whose package is installed ({m} is "
                                 "in the optional extra: pip install -e '.[bench]')")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ParameterError("seeds", seeds, "an integer >= 1")
    if isinstance(seed0, bool) or not isinstance(seed0, int) or seed0 < 0:
        raise ParameterError("first seed", seed0, "an integer >= 0")
    evaluate = evaluate or load_evaluate()
    spec = EvolveSpec(speed=speed, beta=beta, population=population, generations=generations)
    out = {"evaluate": _name(evaluate), "model": variant.current(), "speed": spec.speed,
           "beta": spec.beta,
           "population": population, "generations": generations,
           "budget": population * generations,
           "seeds": list(range(seed0, seed0 + seeds)), "methods": {}}
    for m in methods:
        runs = []
        for s in out["seeds"]:
            r = dict(_RUNNERS[m](evaluate, spec, s), seed=s)
            runs.append(r)
            if log:
                log(f"{m:5s} seed {s}: best eval {_fmt(r['best_eval'])}, "
                    f"{r['wall_s']:.3f} s, {r['evaluations']} evaluations")
        out["methods"][m] = {"best_eval": _median(r["best_eval"] for r in runs),
                             "wall_s": float(np.median([r["wall_s"] for r in runs])),
                             "runs": runs}
    ratios = {}
    ours = out["methods"].get("ours")
    for m, v in out["methods"].items():
        if m == "ours" or ours is None:
            continue
        ratios[f"wall_{m}_over_ours"] = v["wall_s"] / max(ours["wall_s"], 1e-12)
        if v["best_eval"] is not None and ours["best_eval"] is not None:
            ratios[f"eval_ours_minus_{m}"] = ours["best_eval"] - v["best_eval"]
    out["ratios"] = ratios
    return out


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.6f}"


def format_table(res: dict) -> str:
    """The summary as a small text table."""
    lines = [f"optimizers at {res['population']} x {res['generations']} = {res['budget']} "
             f"evaluations, speed {res['speed']:g} m/s, beta {res['beta']:g}, "
             f"median of {len(res['seeds'])} seeds, evaluate = {res['evaluate']}, "
             f"{res.get('model', 'paper')} model",
             f"{'method':8s} {'best eval':>12s} {'wall s':>10s}"]
    for m, v in res["methods"].items():
        lines.append(f"{m:8s} {_fmt(v['best_eval']):>12s} {v['wall_s']:10.3f}")
    for k, v in res["ratios"].items():
        lines.append(f"{k} = {v:.4g}")
    return "\n".join(lines)


HELP = "our GA vs DEAP and pycma CMA-ES at the same evaluation budget"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="runner-usd bench optimizers", description=HELP)
    p.add_argument("--speed", type=float, default=5.0, help="m/s (default 5)")
    p.add_argument("--beta", type=float, default=0.0, help="beta of eq 16 (default 0)")
    p.add_argument("--population", type=int, default=256, help="default 256")
    p.add_argument("--generations", type=int, default=100, help="default 100")
    p.add_argument("--seeds", type=int, default=5, help="seeds per method (default 5)")
    p.add_argument("--first-seed", type=int, default=0, metavar="N",
                   help="seeds are N .. N + seeds - 1 (default 0)")
    p.add_argument("--methods", default=",".join(METHODS),
                   help="comma-separated subset of " + ",".join(METHODS))
    p.add_argument("--fitness", default=None, metavar="MODULE:FUNCTION",
                   help="evaluation function (default runner_usd.fitness:evaluate)")
    p.add_argument("--quick", action="store_true", help="32 x 5, one seed")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.quick:
        args.population, args.generations, args.seeds = 32, 5, 1
    try:
        res = run(load_evaluate(args.fitness), speed=args.speed, beta=args.beta,
                  population=args.population, generations=args.generations, seeds=args.seeds,
                  seed0=args.first_seed,
                  methods=[m.strip() for m in args.methods.split(",") if m.strip()],
                  log=None if args.json else lambda line: print(line, file=sys.stderr))
    except RunnerError as e:
        print(f"runner-usd bench optimizers: error: {e}", file=sys.stderr)
        return e.exit_code
    print(json.dumps(res, indent=2, allow_nan=False) if args.json else format_table(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
