"""The genetic algorithm as an ask/tell object, in the style of pycma.

::

    ga = GeneticAlgorithm(spec, seed)
    while not ga.stop():
        X = ga.ask()                     # (B, G) float64 genes
        ga.tell(X, evaluate(X, beta))    # Scores with (B,) eval, gamma, effort, feasible, reason
    result = ga.result()

The design, for a bounded continuous problem where many points are infeasible:

- Free genes live in the unit box (:class:`~runner_usd.evolve.spec.Encoding`); the first
  generation is a Latin hypercube sample of it.
- Offspring: binary tournament on survival rank among the feasible parents, bounded SBX
  (η_c = 15), then either bounded polynomial mutation (η_m = 20, rate 1/n; the NSGA-II reference
  operators) or, for half of the children, a Gaussian mutation whose step per gene is the
  feasible parents' standard deviation (rate 1/2). The second adapts its step to the
  population's convergence and brings the final precision to that of CMA-ES on the stand-in
  problems of the tests (see runner_usd.bench.optimizers); the first keeps exploring.
- A quarter of the bred children (``spec.model_share``) are instead sampled from a Gaussian
  fitted, rank-weighted as in CMA-ES, to the best half of the feasible parents
  (:func:`~runner_usd.evolve.operators.model_sample`): the genes of a good run are correlated
  (stiffness with landing angle, swing scales with α), which per-gene mutation cannot follow.
  Measured at 128 × 30, seeds 0–7, real fitness at 5 m/s: median best eval 0.5907 without,
  0.5896 with a quarter, 0.5918 with half (a small gain, within the spread between seeds).
- Elitism: (μ + λ) survival with μ = λ = B, so the best gene is never lost. Infeasible genes
  (eliminated, §4.1: eval = +inf) rank after every feasible one; exact duplicates rank after the
  unique genes so that copies don't crowd out diversity.
- Keeping the population alive: while fewer than B parents are feasible, up to
  ``spec.immigrants`` of each generation are fresh uniform samples instead of children of
  infeasible parents (with no feasible parent at all, the whole generation is resampled). Every
  generation is exactly B evaluations, so budgets compare fairly with other optimizers.
- Multi-objective mode (``spec.pareto``): survival by the two-sided non-dominated rank over
  (γ, E_r) and crowding distance (NSGA-II) measured in eq 15's coordinates γ/(1+γ) and
  E_r/(1+E_r) (the latter is the β that targets E_r), see :mod:`runner_usd.evolve.pareto`.
- Determinism: one ``numpy.random.Generator`` (PCG64) seeded from ``seed``; every operator draws a
  data-independent amount of randomness, so the same spec and seed give the same genes bit for
  bit, whatever map evaluated them. The generator's state is part of the checkpoint.
"""

from __future__ import annotations

import numpy as np

from .. import genes as gt
from ..errors import InputError, ParameterError
from . import checkpoint as ckpt
from .evaluation import as_scores, concat_scores, empty_scores, take_scores
from .operators import (
    gaussian_mutation,
    latin_hypercube,
    model_sample,
    polynomial_mutation,
    sbx,
    tournament,
)
from .pareto import crowding_distance, eval_beta, pick, target_effort, two_sided_rank
from .result import EvolveResult, Front
from .spec import Encoding, EvolveSpec

__all__ = ["GeneticAlgorithm"]

# Spec keys that may differ when a run is resumed: more generations extend a finished run and
# give exactly the longer uninterrupted run (nothing else depends on the total).
_RESUMABLE_CHANGES = ("generations",)


class GeneticAlgorithm:
    """Ask/tell genetic algorithm over the free genes of an :class:`EvolveSpec`.

    Parameters
    ----------
    spec : EvolveSpec
    seed : int
        Seed of the algorithm's random generator (>= 0).
    character : runner_usd.character.Character, optional
        Gives leg length and mass when the spec does not set or free them.

    Attributes
    ----------
    generation : int
        Generations told so far.
    evaluations : int
        Genes told so far.
    history : list of dict
        See :class:`~runner_usd.evolve.result.EvolveResult`.
    """

    def __init__(self, spec: EvolveSpec, seed: int = 0, character=None, *, _fixed=None):
        if not isinstance(spec, EvolveSpec):
            raise TypeError(f"spec must be an EvolveSpec, not {type(spec).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ParameterError("seed", seed, "an integer >= 0")
        self.spec = spec
        self.seed = int(seed)
        self.fixed = dict(_fixed) if _fixed is not None else spec.fixed_values(character)
        self.encoding = Encoding(self.fixed)
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed)))
        self.generation = 0
        self.evaluations = 0
        self.history: list[dict] = []
        n = self.encoding.n
        self._u = np.empty((0, n))  # parents, unit box, sorted best first
        self._x = np.empty((0, gt.G))  # parents, genes
        self._s = empty_scores()  # parents' scores
        self._pending: tuple[np.ndarray, np.ndarray] | None = None

    # -- ask / tell ---------------------------------------------------------------------------

    def stop(self) -> bool:
        """True once ``spec.generations`` generations have been told."""
        return self.generation >= self.spec.generations

    def ask(self) -> np.ndarray:
        """The next generation to evaluate.

        Returns
        -------
        (B, G) float64
            Genes within the table's bounds; fixed genes hold their fixed values. Asking again
            before :meth:`tell` returns the same genes.
        """
        if self._pending is None:
            u = self._breed() if len(self._u) else latin_hypercube(
                self.rng, self.spec.population, self.encoding.n)
            self._pending = (u, self.encoding.decode(u))
        return self._pending[1].copy()

    def tell(self, genes: np.ndarray, scores) -> None:
        """Take the scores of a generation and select the survivors.

        Parameters
        ----------
        genes : (B', G) float64
            Usually what :meth:`ask` returned; other genes are accepted (their fixed genes are
            taken as they are).
        scores : Scores or mapping
            ``(B',)`` eval, gamma, effort, feasible, reason.
        """
        genes = np.asarray(genes, dtype=np.float64)
        if genes.ndim != 2 or genes.shape[1] != gt.G:
            raise ValueError(f"genes must be (B, {gt.G}), not {genes.shape}")
        if self._pending is not None and np.array_equal(genes, self._pending[1]):
            u = self._pending[0]
        else:
            u = self.encoding.encode(genes)
        s = as_scores(scores, len(genes))
        feasible = int(s["feasible"].sum())
        codes, counts = np.unique(s["reason"][~s["feasible"]], return_counts=True)
        eliminated = {str(int(c)): int(k) for c, k in zip(codes, counts, strict=True)}

        all_u = np.concatenate([self._u, u])
        all_x = np.concatenate([self._x, genes])
        all_s = concat_scores([self._s, s])
        keep = self._survival_order(all_u, all_s)[: self.spec.population]
        self._u, self._x, self._s = all_u[keep], all_x[keep], take_scores(all_s, keep)

        self._pending = None
        self.history.append(self._record(len(genes), feasible, eliminated))
        self.generation += 1
        self.evaluations += len(genes)

    # -- the operators ------------------------------------------------------------------------

    def _breed(self) -> np.ndarray:
        sp, rng, n = self.spec, self.rng, self.encoding.n
        B = sp.population
        k = int(self._s["feasible"].sum())  # feasible parents come first
        n_imm = B if k == 0 else min(B - min(k, B), int(sp.immigrants * B))
        n_bred = B - n_imm
        pairs = (n_bred + 1) // 2
        idx = tournament(rng, max(k, 1), 2 * pairs, sp.tournament)
        p1, p2 = self._u[idx[0::2]], self._u[idx[1::2]]
        c1, c2 = sbx(rng, p1, p2, sp.crossover_eta, sp.crossover_rate)
        children = np.stack([c1, c2], axis=1).reshape(-1, n)[:n_bred]
        rate = sp.mutation_rate if sp.mutation_rate is not None else 1.0 / n
        poly = polynomial_mutation(rng, children, sp.mutation_eta, rate)
        # Step = the feasible parents' spread per gene (floored so that copies still move).
        spread = np.maximum(self._u[:k].std(axis=0), 1e-8) if k >= 2 else np.full(n, 0.1)
        gauss = gaussian_mutation(rng, children, spread, sp.gaussian_rate)
        children = np.where(rng.random((n_bred, 1)) < sp.gaussian_share, gauss, poly)
        n_model = int(sp.model_share * n_bred)
        if n_model:
            children[:n_model] = model_sample(rng, self._u[:k], n_model)
        return np.concatenate([children, rng.random((n_imm, n))])

    def _survival_order(self, u: np.ndarray, s: dict) -> np.ndarray:
        N = len(u)
        order = np.arange(N)
        dup = np.ones(N, dtype=bool)
        dup[np.unique(u, axis=0, return_index=True)[1]] = False  # first copy of a row stays
        infeasible = ~s["feasible"]
        if not self.spec.pareto:
            return np.lexsort((order, s["eval"], dup, infeasible))
        rank, crowd = self._front_rank(s)
        return np.lexsort((order, -crowd, rank, dup, infeasible))

    def _front_rank(self, s: dict) -> tuple[np.ndarray, np.ndarray]:
        rank = two_sided_rank(s["gamma"], s["effort"],
                              float(target_effort(self.spec.pareto_beta_max)))
        # Crowding in eq 15's own coordinates x/(1+x): E_r/(1+E_r) is the β whose target is E_r,
        # so the front is spread evenly over the β a user may pick, not over raw effort.
        f = np.stack([s["gamma"], s["effort"]], axis=1)
        crowd = crowding_distance(1.0 - 1.0 / (1.0 + f), rank)
        return rank, crowd

    # -- results ------------------------------------------------------------------------------

    def _front_index(self) -> np.ndarray:
        """Parents on the front (feasible, rank 0), sorted by E_r then γ."""
        f = self._s["feasible"]
        if not f.any():
            return np.empty(0, dtype=int)
        rank, _ = self._front_rank(self._s)
        idx = np.flatnonzero(f & (rank == 0))
        dup = np.ones(len(idx), dtype=bool)
        dup[np.unique(self._x[idx], axis=0, return_index=True)[1]] = False
        idx = idx[~dup]
        return idx[np.lexsort((self._s["gamma"][idx], self._s["effort"][idx]))]

    def _best(self) -> tuple[int | None, float | None]:
        """Index of the best parent and its eval (eq 16 over the front in pareto mode)."""
        if not self._s["feasible"].any():
            return None, None
        if not self.spec.pareto:
            return 0, float(self._s["eval"][0])
        idx = self._front_index()
        j = pick(self._s["gamma"][idx], self._s["effort"][idx], self.spec.beta)
        return int(idx[j]), float(eval_beta(self._s["gamma"][idx[j]], self._s["effort"][idx[j]],
                                            self.spec.beta))

    def _parent_evals(self) -> np.ndarray:
        f = self._s["feasible"]
        if self.spec.pareto:
            return eval_beta(self._s["gamma"][f], self._s["effort"][f], self.spec.beta)
        return self._s["eval"][f]

    def _record(self, batch: int, feasible: int, eliminated: dict) -> dict:
        i, best = self._best()
        evals = self._parent_evals()
        h = {"generation": self.generation, "evaluations": self.evaluations + batch,
             "batch": batch, "feasible": feasible, "eliminated": eliminated,
             "best_eval": best,
             "median_eval": float(np.median(evals)) if len(evals) else None,
             "best_gamma": None if i is None else float(self._s["gamma"][i]),
             "best_effort": None if i is None else float(self._s["effort"][i])}
        if self.spec.pareto:
            h["front_size"] = int(len(self._front_index()))
        return h

    @property
    def best(self) -> tuple[np.ndarray | None, float | None]:
        """The best gene so far, (G,) float64 or None, and its eval."""
        i, e = self._best()
        return (None if i is None else self._x[i].copy()), e

    def result(self) -> EvolveResult:
        """The best gene, its scores, the history and (pareto mode) the front."""
        i, e = self._best()
        if i is None:
            gene, scores = None, {"eval": None, "gamma": None, "effort": None,
                                  "feasible": False, "reason": None}
        else:
            gene = self._x[i].copy()
            scores = {"eval": e, "gamma": float(self._s["gamma"][i]),
                      "effort": float(self._s["effort"][i]), "feasible": True, "reason": 0}
        front = None
        if self.spec.pareto:
            idx = self._front_index()
            front = Front(self._x[idx].copy(), self._s["gamma"][idx].copy(),
                          self._s["effort"][idx].copy())
        return EvolveResult(spec=self.spec, seed=self.seed, fixed=dict(self.fixed), gene=gene,
                            scores=scores, history=[dict(h) for h in self.history],
                            generations=self.generation, evaluations=self.evaluations,
                            front=front)

    # -- checkpoints --------------------------------------------------------------------------

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """The whole state: arrays and JSON metadata (what a checkpoint holds)."""
        arrays = {"parents_u": self._u, "parents_x": self._x,
                  **{f"score_{k}": v for k, v in self._s.items()}}
        meta = {"spec": self.spec.to_dict(), "seed": self.seed, "fixed": self.fixed,
                "generation": self.generation, "evaluations": self.evaluations,
                "history": self.history, "rng": self.rng.bit_generator.state}
        return arrays, meta

    def save(self, path) -> None:
        """Write a checkpoint atomically (temporary file + ``os.replace``)."""
        ckpt.save(path, *self.state())

    @classmethod
    def from_state(cls, arrays: dict, meta: dict) -> GeneticAlgorithm:
        spec = EvolveSpec.from_dict(meta["spec"])
        ga = cls(spec, int(meta["seed"]), _fixed=meta["fixed"])
        bg = np.random.PCG64()
        bg.state = meta["rng"]
        ga.rng = np.random.Generator(bg)
        ga.generation, ga.evaluations = int(meta["generation"]), int(meta["evaluations"])
        ga.history = [dict(h) for h in meta["history"]]
        ga._u, ga._x = arrays["parents_u"], arrays["parents_x"]
        ga._s = as_scores({k: arrays[f"score_{k}"] for k in ga._s}, len(ga._u))
        if ga._u.shape != (len(ga._x), ga.encoding.n) or ga._x.shape[1:] != (gt.G,):
            raise InputError("checkpoint arrays do not match its spec")
        return ga

    @classmethod
    def load(cls, path, spec: EvolveSpec | None = None, seed: int | None = None,
             character=None) -> GeneticAlgorithm:
        """Resume from a checkpoint.

        Parameters
        ----------
        path : path-like
        spec, seed, character : optional
            When given, they must match what the checkpoint was written for (the number of
            generations may be larger, to extend a run); the given spec is then used.

        Raises
        ------
        InputError
            Unreadable checkpoint, or one written for a different run (names the key).
        """
        arrays, meta = ckpt.load(path)
        try:
            if spec is not None:
                mine, theirs = spec.to_dict(), meta["spec"]
                for key in sorted(set(mine) | set(theirs)):
                    if key not in _RESUMABLE_CHANGES and mine.get(key) != theirs.get(key):
                        raise InputError(f"{path}: checkpoint was written for {key} = "
                                         f"{theirs.get(key)!r}, not {mine.get(key)!r}; "
                                         "pass --force to start over")
                fixed = spec.fixed_values(character)
                if fixed != meta["fixed"]:
                    raise InputError(f"{path}: checkpoint was written for fixed genes "
                                     f"{meta['fixed']}, not {fixed}; pass --force to start over")
                meta = dict(meta, spec=spec.to_dict())
            if seed is not None and int(seed) != int(meta["seed"]):
                raise InputError(f"{path}: checkpoint was written for seed = {meta['seed']}, "
                                 f"not {seed}; pass --force to start over")
            return cls.from_state(arrays, meta)
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"{path}: malformed evolve checkpoint ({e})") from None
