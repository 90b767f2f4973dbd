"""The evolution loop: ask, evaluate through a map, tell, checkpoint, show progress."""

from __future__ import annotations

import dataclasses
import functools
import inspect
import json
import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import genes as gt
from .. import variant
from ..character import Character, default_character
from ..errors import OutputExistsError
from .algorithm import GeneticAlgorithm
from .evaluation import DEFAULT_EVALUATE, evaluate_population, load_evaluate, on_body, on_model
from .evolve_spec import Encoding, EvolveSpec
from .result import EvolveResult

__all__ = ["starting_gene", "evolve", "default_evaluate"]

log = logging.getLogger(__name__)


def default_evaluate() -> Callable:
    """The project's fitness function, :func:`runner_usd.fitness.evaluate`."""
    return load_evaluate(DEFAULT_EVALUATE)


def evolve(spec: EvolveSpec, seed: int = 0, evaluate: Callable | None = None, *,
           map: Callable | None = None, chunks: int = 1, checkpoint=None, resume: bool = False,
           force: bool = False, progress: bool = True, character=None) -> EvolveResult:
    """Evolve genes for a spec and return the best (and, in pareto mode, the front).

    Parameters
    ----------
    spec : EvolveSpec
    seed : int
        The same spec and seed give the same result bit for bit, whatever ``map`` and ``chunks``.
    evaluate : callable, optional
        ``evaluate(genes (B, G), beta) -> Scores``; :func:`runner_usd.fitness.evaluate` if None.
    map : callable, optional
        DEAP-style ``map(fn, chunks)``, e.g. ``lambda f, xs: client.gather(client.map(f, xs))``
        for a Dask client; the built-in ``map`` (in-process) if None.
    chunks : int
        Chunks per generation handed to ``map`` (1: one batched call).
    checkpoint : path-like, optional
        Written atomically after every generation (and before the first), ``.npz``.
    resume : bool
        Continue from ``checkpoint`` if it exists (it must be for the same spec and seed; a
        larger ``spec.generations`` extends a run).
    force : bool
        Start over even if ``checkpoint`` exists.
    progress : bool
        Show a tqdm bar (generation, best eval, feasible share) on stderr.
    character : runner_usd.character.Character, optional
        The body to run (default: the adult): it gives the leg length and mass unless the spec
        sets or frees them, and every gene is simulated on it (``evaluate`` gets it as
        ``character=``; a fitness function without that parameter serves the adult only).

    Returns
    -------
    EvolveResult

    Raises
    ------
    OutputExistsError
        ``checkpoint`` exists and neither ``resume`` nor ``force`` was given.
    KeyboardInterrupt
        Passed on; the checkpoint on disk is then the last finished generation's.
    """
    if evaluate is None:
        evaluate = default_evaluate()
    body = character if character is not None else default_character()
    key = _least_key(spec, seed, evaluate, body)
    # bound to the body and to the model that runs here, on every worker
    evaluate = on_model(on_body(evaluate, body))
    reference = None
    if spec.beta > 0 and not spec.pareto and _takes_reference(evaluate):
        reference = least_effort(spec, seed, evaluate, map=map, chunks=chunks, character=body,
                                 key=key)
        if reference is not None:
            evaluate = functools.partial(evaluate, reference=reference)
    path = Path(checkpoint) if checkpoint is not None else None
    if path is not None and path.exists() and resume:
        ga = GeneticAlgorithm.load(path, spec, seed, body)
        log.info("resuming %s at generation %d of %d", path, ga.generation, spec.generations)
    elif path is not None and path.exists() and not force:
        err = OutputExistsError(path)
        err.args = (f"{path}: checkpoint exists; pass --resume to continue it or --force to "
                    "start over",)
        raise err
    else:
        prior, start = starting_gene(spec, evaluate, map=map, chunks=chunks, character=body)
        ga = GeneticAlgorithm(spec, seed, body, prior=prior)
        ga.start = start
    if path is not None:
        ga.save(path)  # resumable from the very start

    # deferred: tqdm, loaded on first use
    from tqdm.auto import tqdm

    bar = tqdm(total=spec.generations, initial=min(ga.generation, spec.generations),
               desc=f"evolve {spec.speed:g} m/s", unit="gen", disable=not progress,
               dynamic_ncols=True)
    try:
        while not ga.stop():
            genes = ga.ask()
            scores = evaluate_population(genes, evaluate, spec.beta, map=map, chunks=chunks)
            ga.tell(genes, scores)
            if path is not None:
                ga.save(path)
            h = ga.history[-1]
            best = "-" if h["best_eval"] is None else f"{h['best_eval']:.5f}"
            bar.set_postfix_str(f"best {best} feasible {h['feasible'] / h['batch']:.0%}",
                                refresh=False)
            bar.update(1)
    except KeyboardInterrupt:
        if path is not None:
            log.warning("interrupted at generation %d; resume from %s", ga.generation, path)
        raise
    finally:
        bar.close()
    result = ga.result()
    result.character = body
    if ga.start:
        result.extra["start"] = dict(ga.start)
    if reference is not None:
        result.extra["beta_reference"] = dict(reference)
    if spec.beta == 0 and not spec.pareto and _takes_reference(evaluate):
        # what least_effort would evolve again for a β > 0 run of the same spec and seed
        _LEAST.setdefault(key, _reference_of(result, evaluate))
    return result


# The grid of starting_gene: landing angle θ₀ (rad) and stiffness κ relative to the default's;
# together they decide whether a spring hop has a steady cycle at a speed (the swing genes
# mostly do not). The band of steady cycles is narrow at a jog (at 2 m/s, 2 of these 744 genes
# have one, both landing steeply: θ₀ 0.05 and 0.1), so the angles start at the gene's bound.
START_ANGLES = np.linspace(0.05, 0.80, 31)  # rad
START_STIFFNESS = np.geomspace(0.1, 4.0, 24)  # 1, times the body's default κ


def starting_gene(spec: EvolveSpec, evaluate: Callable, *, map=None, chunks: int = 1,
                  character=None) -> tuple[np.ndarray | None, dict]:
    """The first generation's centre when the default gene does not run at the spec's speed.

    The default gene (carried to the body) is a human run at 5–7 m/s, but at 2, 3, 4, 8 and
    10 m/s it has no steady cycle, and a first generation around it then holds a feasible gene
    only by chance (at 3 m/s, seed 2, none in 40 generations of 128). So the default is scored
    first; where it is eliminated, a coarse grid over θ₀ and κ (:data:`START_ANGLES` ×
    :data:`START_STIFFNESS`, the other genes the default's) is scored with the run's own
    ``evaluate`` and β, and its best feasible gene becomes the centre. Deterministic: the grid
    does not depend on the seed.

    Returns
    -------
    prior : (G,) float64 or None
        None: the default gene runs (or nothing on the grid does); start from it.
    info : dict
        What was done, for the result's ``extra["start"]`` (empty when nothing was).
    """
    enc = Encoding(spec.fixed_values(character))
    t = enc.template
    first = evaluate_population(t[None, :], evaluate, spec.beta, map=map, chunks=1)
    free = [n for n in ("landing_angle", "stiffness") if n not in enc.fixed]
    if first["feasible"][0] or not free:
        return None, {}
    th = START_ANGLES if "landing_angle" in free else t[[gt.INDEX["landing_angle"]]]
    ks = (START_STIFFNESS * t[gt.INDEX["stiffness"]] if "stiffness" in free
          else t[[gt.INDEX["stiffness"]]])
    grid = np.repeat(t[None, :], len(th) * len(ks), axis=0)
    grid[:, gt.INDEX["landing_angle"]] = np.repeat(th, len(ks))
    grid[:, gt.INDEX["stiffness"]] = np.tile(ks, len(th))
    grid = np.clip(grid, gt.LOW, gt.HIGH)
    s = evaluate_population(grid, evaluate, spec.beta, map=map, chunks=chunks)
    info = {"reason": "the default gene has no steady run at this speed",
            "grid_evaluations": int(len(grid) + 1), "grid_feasible": int(s["feasible"].sum())}
    if not s["feasible"].any():
        return None, info
    best = int(np.argmin(np.where(s["feasible"], s["eval"], np.inf)))
    info["gene"] = {n: float(grid[best, i]) for i, n in enumerate(gt.NAMES)}
    return grid[best], info


def _takes_reference(evaluate: Callable) -> bool:
    """Whether a fitness function accepts ``reference=`` (the built-in one does)."""
    try:
        return "reference" in inspect.signature(evaluate).parameters
    except (TypeError, ValueError):
        return False


# (spec at β = 0, seed, fitness function, body hash) -> reference, for this process
_LEAST: dict = {}


def least_effort(spec: EvolveSpec, seed: int, evaluate: Callable, *, map=None, chunks: int = 1,
                 character=None, key=None) -> dict | None:
    """The speed's most economical run: ``effort`` E_r and ``angular`` E_θ of the best gene of
    the same evolution at β = 0.

    β > 0 aims above it (eq 16, see :func:`runner_usd.fitness.eval_beta`), so that every β
    above 0 asks for a run brisker than the most economical one, at every speed. The same spec
    and seed give the same reference (it is an evolution like any other), so results stay
    bit-identical whatever the map; within a process it is computed once. None when the
    evolution found no feasible gene or the fitness function reports no ``angular``.
    """
    body = character if character is not None else default_character()
    key = key if key is not None else _least_key(spec, seed, evaluate, body)
    if key not in _LEAST:
        r = evolve(dataclasses.replace(spec, beta=0.0), seed, evaluate, map=map, chunks=chunks,
                   progress=False, character=body)
        _LEAST[key] = _reference_of(r, evaluate)
    return _LEAST[key]


def _least_key(spec: EvolveSpec, seed: int, evaluate: Callable, body: Character) -> tuple:
    base = dataclasses.replace(spec, beta=0.0)
    return (json.dumps(base.to_dict(), sort_keys=True), int(seed), evaluate, body.content_hash(),
            variant.current())


def _reference_of(result: EvolveResult, evaluate: Callable) -> dict | None:
    """``effort`` and ``angular`` of a β = 0 result's best gene; None without them (no feasible
    gene: eq 16 as printed, and the β run will most likely fail too)."""
    if result.gene is None:
        return None
    s = evaluate(np.asarray(result.gene)[None, :], 0.0)
    angular = getattr(s, "angular", None)
    if angular is None:
        return None
    return {"effort": float(result.scores["effort"]), "angular": float(angular[0])}
