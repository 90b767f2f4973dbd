"""The genetic algorithm as an ask/tell object, in the style of pycma.

::

    ga = GeneticAlgorithm(spec, seed)
    while not ga.stop():
        X = ga.ask()                     # (B, G) float64 genes
        ga.tell(X, evaluate(X, beta))    # Scores with (B,) eval, gamma, effort, feasible, reason
    result = ga.result()

The design, for a bounded continuous problem where many points are infeasible and whose good
runs fall in a few separate basins (gait families: a stiff, short-stepped spring against a soft,
bounding one at the same speed — measured at 5 m/s, a single population settles in the wrong
one on 3 seeds of 8 by generation 20 and never leaves it):

- Free genes live in the unit box (:class:`~runner_usd.evolve.evolve_spec.Encoding`). The first
  generation is a Latin hypercube sample of it, of which ``spec.prior_share`` is replaced by the
  table's default gene and a Gaussian cloud (σ = ``spec.prior_sigma`` box widths) around it: the
  defaults describe a human run, so they are a prior on where good runs are, as CMA-ES's start
  point is (the optimizer benchmark starts CMA-ES there too). Random genes rarely run (measured
  at 5 m/s: 0.05 % of uniform samples, 1 % of the cloud), so this also makes small budgets work.
- Islands with successive halving (exploration): the population is split into ``spec.islands``
  sub-populations that breed separately; at equal intervals the worse half of the islands (by
  best eval) is dropped and the survivors grow to fill the population, down to two (one when no
  refinement follows). Independent islands settle in different basins; halving spends the
  budget on the best ones.
- Offspring within an island: binary tournament on survival rank among the feasible parents,
  bounded SBX (η_c = 15), then either bounded polynomial mutation (η_m = 20, rate 1/n; the
  NSGA-II reference operators) or, for half of the children, a Gaussian mutation whose step per
  gene is the feasible parents' standard deviation (rate 1/2); a quarter of the children
  (``spec.model_share``) are instead sampled from a Gaussian fitted, rank-weighted as in CMA-ES,
  to the best half of the feasible parents (:func:`~runner_usd.evolve.operators.model_sample`).
- Elitism within an island: (μ + λ) survival, so its best gene is never lost. Infeasible genes
  (eliminated, §4.1: eval = +inf) rank after every feasible one; exact duplicates rank after the
  unique genes so that copies don't crowd out diversity. While fewer parents than the island's
  size are feasible, up to ``spec.immigrants`` of its children are fresh uniform samples.
- Refinement: after ``spec.explore`` of the generations, each surviving island's best gene is
  refined by its own CMA-ES (:class:`~runner_usd.evolve.strategy.EvolutionStrategy`, λ = the
  island's size, a step from the island's spread) for the rest of the budget: inside a basin the
  genes that matter are correlated (κ with θ₀), and covariance adaptation follows that valley
  far faster than crossover does; two basins refined to the end, rather than one, is what makes
  the better one come out (measured at 5 m/s, whose best runs sit on the cadence limit in two
  basins 1.5e-4 apart). The best gene ever evaluated is kept (a hall of fame), so the reported
  best never gets worse. Measured (``runner-usd bench optimizers``, 256 × 100 at 5 m/s): see the
  README's performance section.
- Multi-objective mode (``spec.pareto``): one population, no refinement phase; survival by the
  two-sided non-dominated rank over (γ, E_r) and crowding distance (NSGA-II) measured in eq 15's
  coordinates γ/(1+γ) and E_r/(1+E_r) (the latter is the β that targets E_r), see
  :mod:`runner_usd.evolve.pareto`.
- Every generation is exactly B evaluations, so budgets compare fairly with other optimizers.
- The phases are planned for the run's generations when it starts; resuming with more
  generations extends the last phase (the plan is part of the checkpoint).
- Determinism: one ``numpy.random.Generator`` (PCG64) seeded from ``seed``; every operator draws a
  data-independent amount of randomness, so the same spec and seed give the same genes bit for
  bit, whatever map evaluated them. The generator's state is part of the checkpoint.
"""

from __future__ import annotations

import numpy as np

from .. import genes as gt
from .. import variant
from ..errors import InputError, ParameterError
from . import checkpoint as ckpt
from .evaluation import as_scores, concat_scores, empty_scores, take_scores
from .evolve_spec import Encoding, EvolveSpec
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
from .strategy import EvolutionStrategy

__all__ = ["GeneticAlgorithm"]

# Spec keys that may differ when a run is resumed: more generations extend a finished run (its
# last phase goes on; the plan of phases is kept from the run's start).
_RESUMABLE_CHANGES = ("generations",)

_MIN_ISLAND = 8  # individuals; smaller islands breed too few distinct children to explore
# Unit-box widths: the refinement's start step, twice the best island's spread within these.
# The floor keeps the strategy's first generations wide enough to see past the shallow dips
# the step map's discretisation leaves in the landscape (measured at 5 m/s, seeds 0-7: with a
# floor of 0.001, 4 of 8 runs stopped in a dip 1e-4 above the best; with 0.05, none did).
_SIGMA0_RANGE = (0.05, 0.3)


def island_sizes(population: int, count: int) -> list[int]:
    """Split ``population`` into ``count`` islands, the first ones one larger if uneven."""
    q, r = divmod(population, count)
    return [q + (k < r) for k in range(count)]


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
    plan : int
        The generations the phases were planned for (``spec.generations`` at the start).
    """

    def __init__(self, spec: EvolveSpec, seed: int = 0, character=None, *, prior=None,
                 _fixed=None, _plan=None):
        if not isinstance(spec, EvolveSpec):
            raise TypeError(f"spec must be an EvolveSpec, not {type(spec).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ParameterError("seed", seed, "an integer >= 0")
        self.spec = spec
        self.seed = int(seed)
        self.fixed = dict(_fixed) if _fixed is not None else spec.fixed_values(character)
        self.encoding = Encoding(self.fixed)
        # the first generation's centre: the default gene carried to the body unless the
        # caller found a better one (runner_usd.evolve.driver.starting_gene)
        self.prior = (self.encoding.template.copy() if prior is None else
                      self.encoding.decode(self.encoding.encode(np.asarray(prior)[None, :]))[0])
        self.start: dict = {}  # how the centre was found (driver.starting_gene), kept with it
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed)))
        self.plan = int(spec.generations if _plan is None else _plan)
        self.generation = 0
        self.evaluations = 0
        self.history: list[dict] = []
        n = self.encoding.n
        # Islands' parents, each sorted best first: unit box, genes, scores.
        self._islands: list[tuple[np.ndarray, np.ndarray, dict]] = []
        self._es: list[EvolutionStrategy] = []  # the refinement: one per surviving island
        # The best gene ever told (single-objective mode): unit box, gene, scores of one.
        self._hof = (np.empty((0, n)), np.empty((0, gt.G)), empty_scores())
        self._pending: tuple[np.ndarray, np.ndarray] | None = None

    # -- the plan -----------------------------------------------------------------------------

    @property
    def explore_generations(self) -> int:
        """Generations bred by the islands before the refinement (all of them in pareto mode)."""
        if self.spec.pareto or self.spec.explore >= 1.0:
            return self.plan
        return max(1, min(self.plan, round(self.spec.explore * self.plan)))

    def islands_at(self, generation: int) -> int:
        """Islands breeding ``generation`` (0-based); 0 once the refinement has started."""
        if generation >= self.explore_generations:
            return 0
        first = 1 if self.spec.pareto else max(1, min(self.spec.islands,
                                                       self.spec.population // _MIN_ISLAND))
        # Halve down to one island, or to two when a refinement follows: each of those is
        # refined on its own (two basins are kept to the end; the better wins).
        last = 2 if self.explore_generations < self.plan else 1
        counts = [first]
        while counts[-1] > last:
            counts.append((counts[-1] + 1) // 2)
        return counts[generation * len(counts) // self.explore_generations]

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
            B = self.spec.population
            if self._es:
                u = np.concatenate([es.ask(self.rng) for es in self._es])
            elif not self._islands:
                u = np.concatenate([self._first(m)
                                    for m in island_sizes(B, self.islands_at(0))])
            else:
                sizes = island_sizes(B, len(self._islands))
                u = np.concatenate([self._breed(isl[0], isl[2], m)
                                    for isl, m in zip(self._islands, sizes, strict=True)])
            self._pending = (u, self.encoding.decode(u))
        return self._pending[1].copy()

    def tell(self, genes: np.ndarray, scores) -> None:
        """Take the scores of a generation and select the survivors.

        Parameters
        ----------
        genes : (B', G) float64
            Usually what :meth:`ask` returned; other genes are accepted (their fixed genes are
            taken as they are; in the island phase they are split over the islands in order,
            in the refinement they must be as many as asked).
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
        if not self.spec.pareto:
            self._keep_best(u, genes, s)

        if self._es:
            bounds = np.cumsum([0] + [es.popsize for es in self._es])
            if bounds[-1] != len(u):
                raise ValueError(f"the refinement asked for {bounds[-1]} genes, not {len(u)}")
            for es, a, b in zip(self._es, bounds[:-1], bounds[1:], strict=True):
                es.tell(u[a:b], s["eval"][a:b], s["feasible"][a:b])
            evals = s["eval"][s["feasible"]]
        else:
            self._survive(u, genes, s)
            evals = self._parent_evals()
        islands = 0 if self._es else len(self._islands)

        self._pending = None
        self.history.append(self._record(len(genes), feasible, eliminated, evals, islands))
        self.generation += 1
        self.evaluations += len(genes)
        self._advance()

    # -- the phases ---------------------------------------------------------------------------

    def _first(self, m: int) -> np.ndarray:
        """An island's first generation: Latin hypercube, part of it around the default gene."""
        sp, n = self.spec, self.encoding.n
        u = latin_hypercube(self.rng, m, n)
        z = self.rng.standard_normal((m, n))
        k = round(sp.prior_share * m)
        if k:
            x0 = self.encoding.encode(self.prior[None, :])
            y = x0 + sp.prior_sigma * z[:k]
            y[0] = x0[0]  # the centre itself: the default gene, feasible where the defaults run
            u[:k] = np.clip(1.0 - np.abs(1.0 - np.abs(y)), 0.0, 1.0)  # reflect into the box
        return u

    def _survive(self, u: np.ndarray, x: np.ndarray, s: dict) -> None:
        if not self._islands:  # the first generation: nobody to compete with yet
            self._islands = [(np.empty((0, u.shape[1])), np.empty((0, gt.G)), empty_scores())
                             for _ in range(self.islands_at(0))]
        sizes = island_sizes(self.spec.population, len(self._islands))
        bounds = np.cumsum([0] + island_sizes(len(u), len(self._islands)))
        out = []
        for k, (pu, px, ps) in enumerate(self._islands):
            sl = slice(bounds[k], bounds[k + 1])
            all_u, all_x = np.concatenate([pu, u[sl]]), np.concatenate([px, x[sl]])
            all_s = concat_scores([ps, take_scores(s, np.arange(len(u))[sl])])
            keep = self._survival_order(all_u, all_s)[: sizes[k]]
            out.append((all_u[keep], all_x[keep], take_scores(all_s, keep)))
        self._islands = out

    def _advance(self) -> None:
        """Between generations: drop the worse islands, or start the refinement."""
        if self.generation >= self.spec.generations:
            return
        if len(self._es) > 1:
            # Half-way through the refinement the worse basin is dropped; the better strategy
            # goes on with the whole population (λ = B) to converge.
            e = self.explore_generations
            if self.generation >= e + (self.plan - e) // 2:
                best = [es.best_eval for es in self._es]
                k = int(np.lexsort((np.arange(len(best)), best))[0])
                self._es = [self._es[k]]
                self._es[0].resize(self.spec.population)
            return
        if self._es:
            return
        nxt = self.islands_at(self.generation)
        if nxt == 0 and self.generation >= self.explore_generations:
            self._start_refinement()
        elif 0 < nxt < len(self._islands):
            best = [float(isl[2]["eval"][0]) if len(isl[0]) and isl[2]["feasible"][0]
                    else np.inf for isl in self._islands]
            keep = sorted(np.lexsort((np.arange(len(best)), best))[:nxt])
            # Survivors keep their parents; the next generation's children fill them up.
            self._islands = [self._islands[k] for k in keep]

    def _start_refinement(self) -> None:
        """One CMA-ES per island with a feasible best, from that best, λ = the island's size."""
        starts = []
        for pu, _, ps in self._islands:
            f = pu[ps["feasible"]]  # best first
            if len(f):
                top = f[: max(4, len(f) // 4)]
                sigma = 2.0 * float(top.std(axis=0).mean()) if len(top) >= 2 else 1.0
                starts.append((f[0], min(max(sigma, _SIGMA0_RANGE[0]), _SIGMA0_RANGE[1])))
        if not starts:  # nothing feasible yet: start where CMA-ES users would, at the default
            starts = [(self.encoding.encode(self.prior[None, :])[0], self.spec.prior_sigma)]
        sizes = island_sizes(self.spec.population, len(starts))
        self._es = [EvolutionStrategy(m, sg, lam) for (m, sg), lam in zip(starts, sizes,
                                                                          strict=True)]
        self._islands = []

    def _keep_best(self, u: np.ndarray, x: np.ndarray, s: dict) -> None:
        f = np.flatnonzero(s["feasible"])
        if not len(f):
            return
        i = int(f[np.argmin(s["eval"][f])])  # the first of equal bests
        hs = self._hof[2]
        if not len(hs["eval"]) or s["eval"][i] < hs["eval"][0]:
            self._hof = (u[i:i + 1].copy(), x[i:i + 1].copy(), take_scores(s, [i]))

    # -- the operators ------------------------------------------------------------------------

    def _breed(self, pu: np.ndarray, ps: dict, B: int) -> np.ndarray:
        """``B`` children of one island's parents ``pu`` (sorted best first)."""
        sp, rng, n = self.spec, self.rng, self.encoding.n
        k = int(ps["feasible"].sum())  # feasible parents come first
        n_imm = B if k == 0 else min(B - min(k, B), int(sp.immigrants * B))
        n_bred = B - n_imm
        pairs = (n_bred + 1) // 2
        idx = tournament(rng, max(k, 1), 2 * pairs, sp.tournament)
        p1, p2 = pu[idx[0::2]], pu[idx[1::2]]
        c1, c2 = sbx(rng, p1, p2, sp.crossover_eta, sp.crossover_rate)
        children = np.stack([c1, c2], axis=1).reshape(-1, n)[:n_bred]
        rate = sp.mutation_rate if sp.mutation_rate is not None else 1.0 / n
        poly = polynomial_mutation(rng, children, sp.mutation_eta, rate)
        # Step = the feasible parents' spread per gene (floored so that copies still move).
        spread = np.maximum(pu[:k].std(axis=0), 1e-8) if k >= 2 else np.full(n, 0.1)
        gauss = gaussian_mutation(rng, children, spread, sp.gaussian_rate)
        children = np.where(rng.random((n_bred, 1)) < sp.gaussian_share, gauss, poly)
        n_model = int(sp.model_share * n_bred)
        if n_model:
            children[:n_model] = model_sample(rng, pu[:k], n_model)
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

    def _pareto_parents(self) -> tuple[np.ndarray, dict]:
        if not self._islands:
            return np.empty((0, gt.G)), empty_scores()
        return self._islands[0][1], self._islands[0][2]

    def _front_index(self) -> np.ndarray:
        """Parents on the front (feasible, rank 0), sorted by E_r then γ (pareto mode)."""
        x, s = self._pareto_parents()
        f = s["feasible"]
        if not f.any():
            return np.empty(0, dtype=int)
        rank, _ = self._front_rank(s)
        idx = np.flatnonzero(f & (rank == 0))
        dup = np.ones(len(idx), dtype=bool)
        dup[np.unique(x[idx], axis=0, return_index=True)[1]] = False
        idx = idx[~dup]
        return idx[np.lexsort((s["gamma"][idx], s["effort"][idx]))]

    def _best(self) -> tuple[np.ndarray, float, float, float] | None:
        """The best gene (G,), its γ, E_r and eval (eq 16 over the front in pareto mode)."""
        if not self.spec.pareto:
            x, s = self._hof[1], self._hof[2]
            if not len(x):
                return None
            return x[0], float(s["gamma"][0]), float(s["effort"][0]), float(s["eval"][0])
        x, s = self._pareto_parents()
        idx = self._front_index()
        if not len(idx):
            return None
        i = int(idx[pick(s["gamma"][idx], s["effort"][idx], self.spec.beta)])
        g, e = float(s["gamma"][i]), float(s["effort"][i])
        return x[i], g, e, float(eval_beta(g, e, self.spec.beta))

    def _parent_evals(self) -> np.ndarray:
        if self.spec.pareto:
            _, s = self._pareto_parents()
            f = s["feasible"]
            return eval_beta(s["gamma"][f], s["effort"][f], self.spec.beta)
        if not self._islands:
            return np.empty(0)
        return np.concatenate([isl[2]["eval"][isl[2]["feasible"]] for isl in self._islands])

    def _record(self, batch: int, feasible: int, eliminated: dict, evals: np.ndarray,
                islands: int) -> dict:
        b = self._best()
        h = {"generation": self.generation, "evaluations": self.evaluations + batch,
             "batch": batch, "feasible": feasible, "eliminated": eliminated,
             "best_eval": None if b is None else b[3],
             "median_eval": float(np.median(evals)) if len(evals) else None,
             "best_gamma": None if b is None else b[1],
             "best_effort": None if b is None else b[2],
             "phase": "islands" if islands else "refine", "islands": islands}
        if self.spec.pareto:
            h["front_size"] = int(len(self._front_index()))
        return h

    @property
    def best(self) -> tuple[np.ndarray | None, float | None]:
        """The best gene so far, (G,) float64 or None, and its eval."""
        b = self._best()
        return (None, None) if b is None else (b[0].copy(), b[3])

    def result(self) -> EvolveResult:
        """The best gene, its scores, the history and (pareto mode) the front."""
        b = self._best()
        if b is None:
            gene, scores = None, {"eval": None, "gamma": None, "effort": None,
                                  "feasible": False, "reason": None}
        else:
            gene = b[0].copy()
            scores = {"eval": b[3], "gamma": b[1], "effort": b[2], "feasible": True,
                      "reason": 0}
        front = None
        if self.spec.pareto:
            x, s = self._pareto_parents()
            idx = self._front_index()
            front = Front(x[idx].copy(), s["gamma"][idx].copy(), s["effort"][idx].copy())
        return EvolveResult(spec=self.spec, seed=self.seed, fixed=dict(self.fixed), gene=gene,
                            scores=scores, history=[dict(h) for h in self.history],
                            generations=self.generation, evaluations=self.evaluations,
                            front=front)

    # -- checkpoints --------------------------------------------------------------------------

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """The whole state: arrays and JSON metadata (what a checkpoint holds)."""
        n = self.encoding.n
        isl = self._islands
        scores = concat_scores([empty_scores()] + [i[2] for i in isl])
        arrays = {
            "parents_u": np.concatenate([i[0] for i in isl]) if isl else np.empty((0, n)),
            "parents_x": np.concatenate([i[1] for i in isl]) if isl else np.empty((0, gt.G)),
            "island_sizes": np.array([len(i[0]) for i in isl], dtype=np.int64),
            **{f"score_{k}": v for k, v in scores.items()},
            "best_u": self._hof[0], "best_x": self._hof[1], "prior": self.prior,
            **{f"best_score_{k}": v for k, v in self._hof[2].items()}}
        meta = {"spec": self.spec.to_dict(), "seed": self.seed, "fixed": self.fixed,
                "plan": self.plan, "generation": self.generation,
                "evaluations": self.evaluations, "history": self.history,
                "rng": self.rng.bit_generator.state, "start": self.start,
                "model": variant.current()}
        meta["strategy"] = []
        for k, es in enumerate(self._es):
            es_arrays, es_meta = es.state()
            arrays.update({f"{name}_{k}": v for name, v in es_arrays.items()})
            meta["strategy"].append(es_meta)
        return arrays, meta

    def save(self, path) -> None:
        """Write a checkpoint atomically (temporary file + ``os.replace``)."""
        ckpt.save(path, *self.state())

    @classmethod
    def from_state(cls, arrays: dict, meta: dict) -> GeneticAlgorithm:
        spec = EvolveSpec.from_dict(meta["spec"])
        model = meta.get("model", variant.PAPER)  # checkpoints from before record none
        if model != variant.current():
            raise InputError(f"checkpoint model = {model!r} is not allowed; allowed: a "
                             f"checkpoint of the {variant.current()!r} model that runs now "
                             "(start over with --force)")
        ga = cls(spec, int(meta["seed"]), prior=arrays.get("prior"), _fixed=meta["fixed"],
                 _plan=int(meta["plan"]))
        bg = np.random.PCG64()
        bg.state = meta["rng"]
        ga.rng = np.random.Generator(bg)
        ga.generation, ga.evaluations = int(meta["generation"]), int(meta["evaluations"])
        ga.history = [dict(h) for h in meta["history"]]
        ga.start = dict(meta.get("start") or {})
        pu, px = arrays["parents_u"], arrays["parents_x"]
        n = ga.encoding.n
        if pu.shape != (len(px), n) or px.shape[1:] != (gt.G,):
            raise InputError("checkpoint arrays do not match its spec")
        ps = as_scores({k: arrays[f"score_{k}"] for k in empty_scores()}, len(pu))
        bounds = np.cumsum([0, *arrays["island_sizes"].tolist()])
        if bounds[-1] != len(pu):
            raise InputError("checkpoint island sizes do not match its parents")
        ga._islands = [(pu[a:b], px[a:b], take_scores(ps, np.arange(a, b)))
                       for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        bu, bx = arrays["best_u"], arrays["best_x"]
        ga._hof = (bu, bx, as_scores({k: arrays[f"best_score_{k}"] for k in empty_scores()},
                                     len(bu)))
        for k, es_meta in enumerate(meta["strategy"]):
            es_arrays = {name: arrays[f"{name}_{k}"] for name in ("es_mean", "es_C", "es_pc",
                                                                  "es_ps")}
            ga._es.append(EvolutionStrategy.from_state(es_arrays, es_meta))
            if ga._es[-1].n != n:
                raise InputError("checkpoint strategy does not match its spec")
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
