"""Scoring a population through an injectable ``map``.

The fitness function has the interface of :func:`runner_usd.fitness.evaluate`:
``evaluate(genes (B, G) float64, beta: float) -> Scores`` whose attributes (or keys) ``eval``,
``gamma``, ``effort``, ``feasible`` and ``reason`` are ``(B,)`` arrays. The population is cut into
chunks and handed to ``map(fn, chunks)`` in the DEAP style, so any map plugs in: the built-in
``map`` (the default, one batched call in-process), ``concurrent.futures`` executors, or a Dask
client (``lambda f, xs: client.gather(client.map(f, xs))``; futures are also resolved here).
Results are the same whatever the map, because each gene's scores depend on that gene only.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Callable, Mapping

import numpy as np

from .. import variant
from ..character import default_character
from ..errors import ParameterError

__all__ = ["on_body", "SCORE_FIELDS", "NONFINITE", "DEFAULT_EVALUATE", "as_scores", "score_chunk",
           "evaluate_population", "empty_scores", "concat_scores", "take_scores", "load_evaluate",
           "score_gene", "OnModel", "on_model"]

# The project's fitness function, as "module:function".
DEFAULT_EVALUATE = "runner_usd.fitness:evaluate"

SCORE_FIELDS = ("eval", "gamma", "effort", "feasible", "reason")

# Reason code given here to an individual flagged feasible whose scores are not finite: such a gene
# is eliminated rather than let a NaN reach the ranking or the output.
NONFINITE = -1

_DTYPES = {"eval": np.float64, "gamma": np.float64, "effort": np.float64, "feasible": bool,
           "reason": np.int64}


def as_scores(scores, count: int) -> dict[str, np.ndarray]:
    """Normalise what an evaluation function returned.

    Parameters
    ----------
    scores : object with attributes, or mapping, of the :data:`SCORE_FIELDS`
    count : int
        Expected batch size B.

    Returns
    -------
    dict of (B,) arrays
        eval, gamma, effort float64 (+inf where infeasible), feasible bool, reason int64
        (0 where feasible).
    """
    get = scores.__getitem__ if isinstance(scores, Mapping) else functools.partial(getattr, scores)
    out = {}
    for name in SCORE_FIELDS:
        try:
            value = get(name)
        except (KeyError, AttributeError):
            raise TypeError(f"evaluation result has no {name!r}; expected {SCORE_FIELDS}") from None
        arr = np.asarray(value).astype(_DTYPES[name], copy=True).reshape(-1)
        if arr.shape != (count,):
            raise ValueError(f"evaluation result {name!r} has shape {arr.shape}; "
                             f"expected ({count},)")
        out[name] = arr
    finite = np.isfinite(out["eval"]) & np.isfinite(out["gamma"]) & np.isfinite(out["effort"])
    bad = out["feasible"] & ~finite
    out["reason"][bad] = NONFINITE
    out["feasible"] &= finite
    out["reason"][out["feasible"]] = 0
    for name in ("eval", "gamma", "effort"):
        out[name][~out["feasible"]] = np.inf
    return out


def score_chunk(genes: np.ndarray, evaluate: Callable, beta: float) -> dict[str, np.ndarray]:
    """Evaluate one chunk; a module-level function so that it pickles for process pools / Dask."""
    return as_scores(evaluate(genes, beta), len(genes))


def empty_scores() -> dict[str, np.ndarray]:
    return {name: np.empty(0, dtype=_DTYPES[name]) for name in SCORE_FIELDS}


def concat_scores(parts) -> dict[str, np.ndarray]:
    parts = list(parts)
    return {name: np.concatenate([p[name] for p in parts]).astype(_DTYPES[name])
            for name in SCORE_FIELDS}


def take_scores(scores: Mapping, index) -> dict[str, np.ndarray]:
    return {name: scores[name][index] for name in SCORE_FIELDS}


def evaluate_population(genes: np.ndarray, evaluate: Callable, beta: float, *,
                        map: Callable | None = None, chunks: int = 1) -> dict[str, np.ndarray]:
    """Score a population through ``map``.

    Parameters
    ----------
    genes : (B, G) float64
    evaluate : callable
        ``evaluate(genes (b, G), beta) -> Scores``.
    beta : float
        β of eq 16.
    map : callable, optional
        ``map(fn, list_of_chunks) -> iterable of results`` (results may be futures with
        ``.result()``); the built-in ``map`` if None.
    chunks : int
        Number of chunks (1: one batched call).

    Returns
    -------
    dict of (B,) arrays, see :func:`as_scores`.
    """
    genes = np.asarray(genes, dtype=np.float64)
    parts = [p for p in np.array_split(genes, max(1, min(int(chunks), len(genes)))) if len(p)]
    fn = functools.partial(score_chunk, evaluate=evaluate, beta=float(beta))
    results = list((map or _builtin_map)(fn, parts))
    results = [r.result() if callable(getattr(r, "result", None)) else r for r in results]
    if len(results) != len(parts):
        raise ValueError(f"map returned {len(results)} results for {len(parts)} chunks")
    # Re-normalise: a remote worker may hand back lists or other array types.
    return concat_scores(as_scores(r, len(p)) for r, p in zip(results, parts, strict=True))


_builtin_map = map


def load_evaluate(name: str | None = None) -> Callable:
    """An evaluation function named ``"module:function"`` (default :data:`DEFAULT_EVALUATE`).

    Raises
    ------
    ParameterError
        Malformed name, or the module or function cannot be found.
    """
    name = name or DEFAULT_EVALUATE
    modname, sep, attr = name.partition(":")
    if not sep or not modname or not attr:
        raise ParameterError("fitness", name, "MODULE:FUNCTION, e.g. " + DEFAULT_EVALUATE)
    try:
        mod = importlib.import_module(modname)
    except ImportError as e:
        raise ParameterError("fitness", name, f"an importable module ({e})") from None
    fn = mod
    for part in attr.split("."):
        fn = getattr(fn, part, None)
    if not callable(fn):
        raise ParameterError("fitness", name, f"a function in module {modname}")
    return fn


def on_body(evaluate: Callable, body) -> Callable:
    """``evaluate`` bound to ``body`` (a Character, as ``character=``); unchanged for the default
    adult, so that a fitness plug-in without that parameter serves the adult.

    Raises
    ------
    ParameterError
        ``body`` is not the adult and ``evaluate`` takes no ``character`` parameter.
    """
    if body == default_character():
        return evaluate
    try:
        takes = "character" in inspect.signature(evaluate).parameters
    except (TypeError, ValueError):
        takes = False
    if not takes:
        name = getattr(evaluate, "__qualname__", repr(evaluate))
        raise ParameterError("fitness", name, f"a function with a character= parameter (the "
                             f"run's body is {body.name!r}, not the default adult)")
    return functools.partial(evaluate, character=body)


class OnModel:
    """``evaluate`` run under a model (:mod:`runner_usd.variant`) wherever it is called:
    picklable, so a Dask worker runs the model the caller asked for, not its own default.
    Its signature is ``evaluate``'s."""

    def __init__(self, evaluate: Callable, model: str):
        self.evaluate, self.model = evaluate, variant.check(model)
        try:
            self.__signature__ = inspect.signature(evaluate)
        except (TypeError, ValueError):
            pass

    def __call__(self, *args, **kwargs):
        with variant.using(self.model):
            return self.evaluate(*args, **kwargs)

    def __eq__(self, other) -> bool:
        return (isinstance(other, OnModel) and other.model == self.model
                and other.evaluate == self.evaluate)

    def __hash__(self) -> int:
        return hash((OnModel, self.model, self.evaluate))


def on_model(evaluate: Callable, model: str | None = None) -> Callable:
    """``evaluate`` bound to ``model`` (default: the one that runs now), see :class:`OnModel`."""
    return OnModel(evaluate, variant.current() if model is None else model)


def score_gene(gene, beta: float = 0.0, fitness: str | None = None, character=None) -> dict:
    """One gene's scores by the fitness function named ``fitness`` (None: the project's).

    The path every command that scores a single gene takes (simulate, blend), so that
    ``--fitness MODULE:FUNCTION`` means the same everywhere.

    Returns
    -------
    dict
        ``eval``, ``gamma``, ``effort`` (float; inf when infeasible), ``feasible`` (bool),
        ``reason`` (int), and ``angular`` and ``metabolic`` when the function reports them.
    """
    evaluate = on_body(load_evaluate(fitness), character or default_character())
    raw = evaluate(np.asarray(gene, dtype=np.float64).reshape(1, -1), beta)
    s = as_scores(raw, 1)
    out = {k: (bool(v[0]) if k == "feasible" else int(v[0]) if k == "reason" else float(v[0]))
           for k, v in s.items()}
    get = raw.get if isinstance(raw, Mapping) else functools.partial(getattr, raw)
    for k in ("angular", "metabolic"):
        v = get(k, None)
        if v is not None and out["feasible"]:
            out[k] = float(np.asarray(v).reshape(-1)[0])
    return out
