"""What to evolve: the spec of a run and the normalised encoding of its free genes.

A spec fixes some genes (the speed always; leg length and mass from the character unless the user
sets them; η = 5 unless freed, §4 of the paper) and leaves the others free. The genetic algorithm
works on the free genes only, in the unit box ``[0, 1]^n``; :func:`decode` maps that box onto the
gene table's bounds (:data:`runner_usd.genes.LOW` / :data:`~runner_usd.genes.HIGH`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from .. import genes as gt
from .. import variant
from ..character import default_character
from ..errors import ParameterError
from ..fitness import check_beta

__all__ = ["EvolveSpec", "Encoding", "DEFAULT_FIXED", "LOG_SCALED"]

# Genes fixed unless the user frees them, and where their value comes from (§4: "length of legs
# and mass are set as a predefined value"; the paper's runs use η = 5).
DEFAULT_FIXED = ("leg_length", "mass", "eta")

# A gene whose bounds span at least this ratio is searched on a log scale: κ spans 200–200 000 N/m,
# and a linear unit box would put 90 % of random springs above 20 000 N/m.
_LOG_RATIO = 100.0
LOG_SCALED = tuple(g.name for g in gt.GENES if g.low > 0 and g.high / g.low >= _LOG_RATIO)


@dataclass(frozen=True)
class EvolveSpec:
    """A run of the genetic algorithm: the task and its settings (JSON-serialisable).

    Attributes
    ----------
    speed : float
        ẋ, m/s; always fixed (the animator's request).
    beta : float
        β of eq 16, ``0 <= beta < 1``; 0 is the most economical run, larger is brisker.
    population : int
        Individuals per generation (B); one generation is one batch of B evaluations.
    generations : int
        Generations including the initial random one; the budget is ``population * generations``.
    fixed : mapping of str to float
        Genes the user sets (any gene but speed; ``speed`` may be given if it equals ``speed``).
    free : tuple of str
        Genes that are fixed by default (leg_length, mass, eta) but are to be evolved.
    pareto : bool
        Multi-objective mode: evolve a front over (γ, E_r) instead of eq 16 at one β.
    pareto_beta_max : float
        The largest β the front must serve; efforts above its target β/(1-β) count as equal.
    tournament : int
        Tournament size of the parent selection.
    crossover_rate : float
        Probability that a pair of parents is recombined by SBX.
    crossover_eta : float
        Distribution index of SBX (larger: children closer to their parents).
    mutation_eta : float
        Distribution index of the polynomial mutation.
    mutation_rate : float or None
        Per-gene probability of the polynomial mutation; None means 1 / (number of free genes).
    gaussian_share : float
        Share of children mutated by the spread-scaled Gaussian instead of the polynomial one.
    gaussian_rate : float
        Per-gene probability of the Gaussian mutation.
    model_share : float
        Share of each bred generation sampled from a Gaussian fitted to the best feasible
        parents (:func:`~runner_usd.evolve.operators.model_sample`) instead of bred by SBX.
    immigrants : float
        Largest share of a generation drawn at random (not bred) while the population is
        short of feasible individuals.
    islands : int
        Sub-populations that breed apart at the start; the worse half is dropped at equal
        intervals of the exploration (successive halving). At most one per 8 individuals.
    explore : float
        Share of the generations bred by the islands, ``0 < explore <= 1``; the rest refine the
        best gene with CMA-ES (:mod:`~runner_usd.evolve.strategy`). 1: the GA alone.
    prior_share : float
        Share of the first generation drawn around the table's default gene (the rest is a
        Latin hypercube sample of the box).
    prior_sigma : float
        Spread of those draws, in unit-box widths (> 0).
    """

    speed: float
    beta: float = 0.0
    population: int = 64
    generations: int = 40
    fixed: Mapping[str, float] = field(default_factory=dict)
    free: tuple[str, ...] = ()
    pareto: bool = False
    pareto_beta_max: float = 0.9
    tournament: int = 2
    crossover_rate: float = 0.9
    crossover_eta: float = 15.0
    mutation_eta: float = 20.0
    mutation_rate: float | None = None
    gaussian_share: float = 0.5
    gaussian_rate: float = 0.5
    immigrants: float = 0.5
    model_share: float = 0.25
    islands: int = 4
    explore: float = 0.4
    prior_share: float = 0.5
    prior_sigma: float = 0.25

    def __post_init__(self):
        object.__setattr__(self, "speed", _real("speed", self.speed))
        object.__setattr__(self, "beta", _real("beta", self.beta))
        object.__setattr__(self, "fixed", {str(k): _real(k, v) for k, v in
                                           sorted(dict(self.fixed).items())})
        object.__setattr__(self, "free", tuple(sorted(set(self.free), key=_gene_order)))
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ParameterError` for the first setting that is not allowed."""
        lo, hi = gt.LOW[gt.INDEX["speed"]], gt.HIGH[gt.INDEX["speed"]]
        if not lo <= self.speed <= hi:
            raise ParameterError("speed", self.speed, f"[{lo:g}, {hi:g}] m/s")
        check_beta(self.beta)
        _int_at_least("population", self.population, 4)
        _int_at_least("generations", self.generations, 1)
        _int_at_least("tournament", self.tournament, 1)
        _int_at_least("islands", self.islands, 1)
        for name in self.free:
            if name not in gt.INDEX:
                raise ParameterError("free", name, "gene names: " + ", ".join(gt.NAMES))
            if name == "speed":
                raise ParameterError("free", name, "any gene but speed (the speed is the request)")
        for name, value in self.fixed.items():
            if name not in gt.INDEX:
                raise ParameterError("fixed", name, "gene names: " + ", ".join(gt.NAMES))
            if name in self.free:
                raise ParameterError(name, value, "a gene is either fixed or free, not both")
            if name == "speed" and value != self.speed:
                raise ParameterError("fixed speed", value, f"the spec's speed {self.speed:g}")
            g = gt.GENES[gt.INDEX[name]]
            if not g.low <= value <= g.high:
                raise ParameterError(name, value, f"[{g.low:g}, {g.high:g}] {g.unit}")
        if "alpha" in self.fixed and abs(self.fixed["alpha"] - 0.5) < gt.ALPHA_SINGULAR_BAND:
            raise ParameterError("alpha", self.fixed["alpha"],
                                 f"|alpha - 0.5| >= {gt.ALPHA_SINGULAR_BAND} (eq 8)")
        if not 0.0 < self.pareto_beta_max < 1.0:
            raise ParameterError("pareto_beta_max", self.pareto_beta_max, "0 < value < 1")
        for name in ("crossover_rate", "immigrants", "gaussian_share", "gaussian_rate",
                     "model_share", "prior_share"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ParameterError(name, v, "[0, 1]")
        if not 0.0 < self.explore <= 1.0:
            raise ParameterError("explore", self.explore, "0 < explore <= 1")
        if not (math.isfinite(self.prior_sigma) and self.prior_sigma > 0):
            raise ParameterError("prior_sigma", self.prior_sigma, "a finite number > 0")
        for name in ("crossover_eta", "mutation_eta"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(name, v, "a finite number >= 0")
        if self.mutation_rate is not None and not 0.0 <= self.mutation_rate <= 1.0:
            raise ParameterError("mutation_rate", self.mutation_rate, "[0, 1] or None")

    def to_dict(self) -> dict:
        """Plain JSON types."""
        d = asdict(self)
        d["fixed"] = dict(self.fixed)
        d["free"] = list(self.free)
        return d

    @classmethod
    def from_dict(cls, d: Mapping) -> EvolveSpec:
        """Inverse of :meth:`to_dict`; unknown keys are a :class:`ParameterError`."""
        known = {f.name for f in fields(cls)}
        for k in d:
            if k not in known:
                raise ParameterError("spec key", k, "one of " + ", ".join(sorted(known)))
        d = dict(d)
        if "free" in d:
            d["free"] = tuple(d["free"])
        return cls(**d)

    def fixed_values(self, character=None) -> dict[str, float]:
        """Every fixed gene with its value, in gene-table order.

        Parameters
        ----------
        character : runner_usd.character.Character, optional
            Gives leg_length (m) and mass (kg) unless set or freed; the default runner if None.
        """
        out: dict[str, float] = {"speed": self.speed}
        need_char = any(n not in self.free and n not in self.fixed for n in ("leg_length", "mass"))
        if need_char and character is None:
            character = default_character()
        for name in DEFAULT_FIXED:
            if name in self.free or name in self.fixed:
                continue
            if name == "leg_length":  # the spring's rest length of this body (the gene's unit)
                out[name] = float(character.spring_length)
            elif name == "mass":
                out[name] = float(character.mass)
            else:
                out[name] = float(gt.DEFAULT[gt.INDEX[name]])
        out.update(self.fixed)
        return {n: out[n] for n in gt.NAMES if n in out}


class Encoding:
    """The map between the unit box of the free genes and full ``(B, G)`` gene arrays.

    Parameters
    ----------
    fixed : mapping of str to float
        Every fixed gene and its value (:meth:`EvolveSpec.fixed_values`).

    Attributes
    ----------
    free : (n,) int
        Columns of the gene table that are searched.
    n : int
        Number of free genes.
    """

    def __init__(self, fixed: Mapping[str, float]):
        self.fixed = dict(fixed)
        # the default gene of the model that runs, carried to the body's leg and mass (the
        # first generation's centre)
        self.template = gt.scaled_default(  # (G,) float64
            self.fixed.get("leg_length", gt.DEFAULT[gt.INDEX["leg_length"]]),
            self.fixed.get("mass", gt.DEFAULT[gt.INDEX["mass"]]), variant.current())
        for k, v in self.fixed.items():
            self.template[gt.INDEX[k]] = v
        self.free = np.array([i for i, n in enumerate(gt.NAMES) if n not in self.fixed], dtype=int)
        if self.free.size == 0:
            raise ParameterError("fixed", "every gene", "at least one free gene to evolve")
        self.n = int(self.free.size)
        self.names = tuple(gt.NAMES[i] for i in self.free)
        self._log = np.array([gt.NAMES[i] in LOG_SCALED for i in self.free], dtype=bool)
        lo, hi = gt.LOW[self.free].copy(), gt.HIGH[self.free].copy()
        lo[self._log], hi[self._log] = np.log(lo[self._log]), np.log(hi[self._log])
        self._lo, self._span = lo, hi - lo
        a = gt.INDEX["alpha"]
        self._alpha = a if a in self.free else None

    def decode(self, u: np.ndarray) -> np.ndarray:
        """Unit box to genes.

        Parameters
        ----------
        u : (B, n) float64 in [0, 1]

        Returns
        -------
        (B, G) float64
            Within the gene table's bounds; α never within ALPHA_SINGULAR_BAND of 0.5 (values
            there are moved to the band's nearer edge, so no evaluation is spent on eq 8's pole).
        """
        u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
        v = self._lo + u * self._span
        v[:, self._log] = np.exp(v[:, self._log])
        x = np.repeat(self.template[None, :], len(u), axis=0)
        x[:, self.free] = np.clip(v, gt.LOW[self.free], gt.HIGH[self.free])
        if self._alpha is not None:
            al = x[:, self._alpha]
            band = gt.ALPHA_SINGULAR_BAND
            edge = np.where(al < 0.5, np.nextafter(0.5 - band, -1.0), np.nextafter(0.5 + band, 2.0))
            x[:, self._alpha] = np.where(np.abs(al - 0.5) < band, edge, al)
        return x

    def encode(self, x: np.ndarray) -> np.ndarray:
        """Genes to the unit box (fixed columns are ignored).

        Parameters
        ----------
        x : (B, G) float64

        Returns
        -------
        (B, n) float64 in [0, 1]
        """
        v = np.asarray(x, dtype=np.float64)[:, self.free]
        v[:, self._log] = np.log(np.maximum(v[:, self._log], 1e-300))
        return np.clip((v - self._lo) / self._span, 0.0, 1.0)


def _gene_order(name: str):
    return (gt.INDEX.get(name, len(gt.NAMES)), name)


def _real(name, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(str(name), value, "a number") from None
    if not math.isfinite(v):
        raise ParameterError(str(name), value, "a finite number")
    return v


def _int_at_least(name: str, value, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ParameterError(name, value, f"an integer >= {low}")
