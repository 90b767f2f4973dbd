"""A covariance-matrix-adapting evolution strategy: the genetic algorithm's local refinement.

The genetic algorithm finds the basin of a good run (which gait family: stiff and short-stepped,
or soft and bounding); inside that basin the genes that matter are strongly correlated (κ with
θ₀, the swing scales with α), and a step-size-controlled Gaussian that learns those correlations
refines the gene far faster than crossover and mutation do. This is the (μ/μ_w, λ)-CMA-ES of
N. Hansen, "The CMA Evolution Strategy: A Tutorial" (arXiv:1604.00772, 2016), with its default
constants (tutorial table 1); its equation numbers are cited below. Departures, and why:

- Bounds: the strategy moves in unbounded coordinates that are folded into the unit box
  (x ↦ 1 − |1 − x mod 2|) only to be evaluated, as pycma's boundary transform maps them. A gene
  at its bound — the best runs have α or κ there — is then an ordinary optimum of the folded
  problem. (Reflecting the samples and updating with the reflected steps, tried first, pushes
  the mean off a bound optimum: measured at 5 m/s, it stalled 3 seeds of 8 short of it while
  the step grew.)
- Infeasible genes (eliminated, §4.1 of the paper) rank after every feasible one; with no
  feasible sample at all the mean stays and the step halves, because the mean is then the best
  gene known and a smaller step samples closer to it.
- The eigendecomposition is redone every generation (n ≤ 11 genes: microseconds), so the state is
  just mean, step, covariance and the two paths — what a checkpoint holds.

The strategy draws exactly ``λ × n`` standard normals per generation whatever the scores, so a
run is deterministic for a seed.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["EvolutionStrategy", "fold"]

_SIGMA_MAX = 0.5  # unit-box widths; a larger step only samples the walls


def fold(x: np.ndarray) -> np.ndarray:
    """Fold unbounded coordinates into [0, 1], mirror-periodically (period 2)."""
    return 1.0 - np.abs(1.0 - np.mod(x, 2.0))


class EvolutionStrategy:
    """CMA-ES over the unit box, ask/tell.

    Parameters
    ----------
    mean : (n,) float64
        Start point (the best gene of the genetic algorithm), unit-box coordinates.
    sigma : float
        Start step, in unit-box widths.
    popsize : int
        λ, samples per generation (>= 4).

    Attributes
    ----------
    mean : (n,) float64
        Unbounded coordinates; :func:`fold` maps them into the box.
    sigma : float
    C : (n, n) float64
        Covariance (unit-box coordinates, before the step).
    pc, ps : (n,) float64
        Evolution paths of the covariance and of the step (eq 24, 31).
    generation : int
    best_eval : float
        The lowest feasible eval told so far (inf before any).
    """

    def __init__(self, mean: np.ndarray, sigma: float, popsize: int):
        self.mean = np.array(mean, dtype=np.float64)
        n = self.n = len(self.mean)
        self.sigma = float(min(max(sigma, 1e-12), _SIGMA_MAX))
        self.C = np.eye(n)
        self.pc = np.zeros(n)
        self.ps = np.zeros(n)
        self.generation = 0
        self.best_eval = np.inf
        self._pending: np.ndarray | None = None
        self.resize(popsize)

    def resize(self, popsize: int) -> None:
        """Change λ (and the constants that follow from it), keeping the learned state."""
        n = self.n
        self.popsize = lam = int(popsize)
        # Strategy constants: the tutorial's defaults (its table 1), positive weights only.
        mu = lam // 2
        w = math.log((lam + 1) / 2) - np.log(np.arange(1, mu + 1))
        self.weights = w / w.sum()
        self.mueff = mueff = 1.0 / float(np.sum(self.weights**2))
        self.cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
        self.cs = (mueff + 2) / (n + mueff + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + mueff)
        self.cmu = min(1 - self.c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (n + 1)) - 1) + self.cs
        self.chin = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))  # E‖N(0, I)‖

    def _eigen(self) -> tuple[np.ndarray, np.ndarray]:
        d2, B = np.linalg.eigh(self.C)
        return B, np.sqrt(np.maximum(d2, 1e-20))

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """λ samples, (λ, n) float64 in [0, 1] (eq 38–40, folded into the box)."""
        z = rng.standard_normal((self.popsize, self.n))
        B, D = self._eigen()
        self._pending = self.mean + self.sigma * (z * D) @ B.T
        return fold(self._pending)

    def tell(self, x: np.ndarray, evals: np.ndarray, feasible: np.ndarray) -> None:
        """Update from the samples' scores.

        Parameters
        ----------
        x : (λ, n) float64
            What :meth:`ask` returned (the update uses the unfolded samples behind it; other
            points are taken as they are).
        evals : (λ,) float64
            Lower is better.
        feasible : (λ,) bool
        """
        if self._pending is not None and np.array_equal(x, fold(self._pending)):
            x = self._pending
        self._pending = None
        self.generation += 1
        if feasible.any():
            self.best_eval = min(self.best_eval, float(np.min(evals[feasible])))
        if not feasible.any():
            self.sigma *= 0.5
            return
        mu = len(self.weights)
        order = np.lexsort((np.arange(len(x)), evals, ~feasible))[:mu]
        w = self.weights
        y = (x[order] - self.mean) / self.sigma
        yw = w @ y  # eq 41
        self.mean = self.mean + self.sigma * yw  # eq 42 (c_m = 1)
        B, D = self._eigen()
        c_inv_sqrt = (B / D) @ B.T
        cs, cc, c1, cmu, mueff = self.cs, self.cc, self.c1, self.cmu, self.mueff
        self.ps = (1 - cs) * self.ps + math.sqrt(cs * (2 - cs) * mueff) * (c_inv_sqrt @ yw)  # 43
        ps_norm = float(np.linalg.norm(self.ps))
        hsig = (ps_norm / math.sqrt(1 - (1 - cs) ** (2 * self.generation)) / self.chin
                < 1.4 + 2 / (self.n + 1))
        self.pc = (1 - cc) * self.pc + hsig * math.sqrt(cc * (2 - cc) * mueff) * yw  # eq 45
        dh = (1 - hsig) * cc * (2 - cc)
        rank_mu = (y * w[:, None]).T @ y
        self.C = ((1 - c1 - cmu + c1 * dh) * self.C + c1 * np.outer(self.pc, self.pc)
                  + cmu * rank_mu)  # eq 47
        self.C = (self.C + self.C.T) / 2
        self.sigma *= math.exp((cs / self.damps) * (ps_norm / self.chin - 1))  # eq 44
        self.sigma = float(min(max(self.sigma, 1e-12), _SIGMA_MAX))

    # -- checkpoints --------------------------------------------------------------------------

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        arrays = {"es_mean": self.mean, "es_C": self.C, "es_pc": self.pc, "es_ps": self.ps}
        return arrays, {"sigma": self.sigma, "popsize": self.popsize,
                        "generation": self.generation,
                        "best_eval": None if math.isinf(self.best_eval) else self.best_eval}

    @classmethod
    def from_state(cls, arrays: dict, meta: dict) -> EvolutionStrategy:
        es = cls(arrays["es_mean"], float(meta["sigma"]), int(meta["popsize"]))
        es.sigma = float(meta["sigma"])  # exactly, not re-clamped
        es.C = np.array(arrays["es_C"], dtype=np.float64)
        es.pc = np.array(arrays["es_pc"], dtype=np.float64)
        es.ps = np.array(arrays["es_ps"], dtype=np.float64)
        es.generation = int(meta["generation"])
        es.best_eval = np.inf if meta["best_eval"] is None else float(meta["best_eval"])
        if es.C.shape != (es.n, es.n) or es.pc.shape != (es.n,) or es.ps.shape != (es.n,):
            raise ValueError("evolution strategy arrays do not match its mean")
        return es
