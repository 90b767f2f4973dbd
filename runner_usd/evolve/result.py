"""The outcome of an evolution: best gene, its scores, history and (multi-objective) front.

JSON round-trips exactly (floats are written with ``repr``, which Python reads back bit for bit),
holds no wall-clock time or host name, and never NaN or Infinity (``allow_nan=False``; missing
values are ``null``). Later stages add to :attr:`EvolveResult.extra` (the best gene's Motion
summary and gait metrics) with plain JSON types.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import genes as gt
from ..bodies import from_data
from ..character import default_character
from ..errors import InputError, OutputExistsError
from ..files import atomic_write_bytes
from ..fitness import angular_effort, check_beta, metabolic
from ..gait import METRIC_UNITS, metrics
from ..model import REASONS, simulate
from .evolve_spec import EvolveSpec
from .pareto import eval_beta, pick

__all__ = ["Front", "EvolveResult", "FORMAT", "VERSION"]

FORMAT = "runner_usd.evolve.result"
VERSION = 1


@dataclass
class Front:
    """A Pareto front over (γ, E_r) (see :mod:`runner_usd.evolve.pareto`), sorted by E_r.

    Attributes
    ----------
    genes : (K, G) float64
    gamma, effort : (K,) float64
        γ and E_r (eq 14) of each gene; all finite.
    """

    genes: np.ndarray
    gamma: np.ndarray
    effort: np.ndarray

    def __len__(self) -> int:
        return len(self.gamma)

    def eval(self, beta: float) -> np.ndarray:
        """Eq 16 at ``beta`` for every gene of the front, (K,) float64."""
        return eval_beta(self.gamma, self.effort, beta)

    def pick(self, beta: float) -> int:
        """Index of the gene eq 16 prefers for ``beta`` (0 <= β < 1)."""
        return pick(self.gamma, self.effort, check_beta(beta))

    def to_dict(self) -> dict:
        return {"genes": [gt.to_dict(g) for g in self.genes],
                "gamma": [float(v) for v in self.gamma],
                "effort": [float(v) for v in self.effort]}

    @classmethod
    def from_dict(cls, d: Mapping) -> Front:
        genes = gt.as_batch(list(d["genes"])) if d["genes"] else np.empty((0, gt.G))
        return cls(genes, np.array(d["gamma"], dtype=np.float64),
                   np.array(d["effort"], dtype=np.float64))


@dataclass
class EvolveResult:
    """What :func:`runner_usd.evolve.evolve` returns.

    Attributes
    ----------
    spec : EvolveSpec
    seed : int
    fixed : dict of str to float
        The fixed genes and the values they had (speed, leg length and mass from the character,
        η unless freed, anything the user set).
    gene : (G,) float64 or None
        The best gene; None when no feasible gene was found.
    scores : dict
        eval, gamma, effort (float or None), feasible (bool), reason (int) of the best gene.
        In the multi-objective mode eval is eq 16 at ``spec.beta`` over the front.
    history : list of dict
        One entry per generation: generation, evaluations (cumulative), batch, feasible,
        eliminated ({reason code: count}), best_eval (the best gene so far), median_eval (of
        the parents in the island phase, of the generation in the refinement), best_gamma,
        best_effort (None where no feasible individual), phase ("islands" or "refine"),
        islands (breeding that generation; 0 in the refinement), and front_size in the
        multi-objective mode.
    generations, evaluations : int
        Generations run and genes evaluated.
    front : Front or None
        The multi-objective mode's front.
    extra : dict
        Room for later stages (Motion summary, gait metrics); plain JSON types.
    character : runner_usd.character.Character or None
        The body the genes ran on (None: the default adult).
    """

    spec: EvolveSpec
    seed: int
    fixed: dict[str, float]
    gene: np.ndarray | None
    scores: dict
    history: list[dict]
    generations: int
    evaluations: int
    front: Front | None = None
    extra: dict = field(default_factory=dict)
    character: object = None

    @property
    def body(self):
        """The body the genes ran on, a :class:`runner_usd.character.Character`."""
        return self.character if self.character is not None else default_character()

    @property
    def feasible(self) -> bool:
        return self.gene is not None

    def gene_dict(self) -> dict[str, float] | None:
        return None if self.gene is None else gt.to_dict(self.gene)

    def pick(self, beta: float) -> tuple[np.ndarray, dict]:
        """The front's gene for ``beta`` and its scores, without evolving again.

        Returns
        -------
        gene : (G,) float64
        scores : dict with eval (eq 16 at beta), gamma, effort
        """
        if self.front is None or len(self.front) == 0:
            raise InputError("this result has no Pareto front; evolve with pareto=True")
        i = self.front.pick(beta)
        return self.front.genes[i].copy(), {
            "eval": float(self.front.eval(beta)[i]), "gamma": float(self.front.gamma[i]),
            "effort": float(self.front.effort[i])}

    def motion(self, fps: float = 24.0, cycles: int = 1):
        """The best gene's steady Motion (see :meth:`runner_usd.model.Simulation.motion`).

        Raises
        ------
        InputError
            No feasible gene was found.
        """
        if self.gene is None:
            raise InputError("this result has no feasible gene")

        return simulate(self.gene, character=self.body).motion(0, fps=fps, cycles=cycles)

    def describe(self, fps: float = 24.0) -> dict:
        """Fill :attr:`extra` with the best gene's Motion summary and gait metrics.

        The metrics are measured at 240 fps (finer than any delivery rate, so contact times are
        not quantised to the clip's frames); the summary describes the clip at ``fps``.
        Returns :attr:`extra`. A result without a feasible gene is left as it is.
        """
        if self.gene is None:
            return self.extra

        sim = simulate(self.gene, character=self.body)
        if not sim.feasible[0]:
            # only with a custom evaluation: the built-in one never picks a gene the model rejects

            self.extra.update(motion=None, metrics=None, model_reason=REASONS[sim.reason[0]])
            return self.extra
        clip = sim.motion(0, fps=fps, cycles=1)
        self.extra["motion"] = {
            "fps": float(clip.fps), "frames": int(clip.num_frames), "joints": int(clip.num_joints),
            "period_s": float(clip.period), "stride_length_m": float(clip.stride_length),
            "speed_m_s": float(clip.stride_length / clip.period), "cycles": int(clip.cycles),
            "looped": bool(clip.looped)}
        self.extra["metrics"] = {k: float(v) for k, v in metrics(sim.motion(0, fps=240)).items()}

        parts = {k: float(v[0]) for k, v in metabolic(sim).items()}
        self.extra["effort_parts"] = {"angular": float(angular_effort(sim)[0]),
                                      "metabolic": parts.pop("total"), **parts}
        self.extra["metric_units"] = dict(METRIC_UNITS)
        return self.extra

    def to_dict(self) -> dict:
        return {
            "format": FORMAT, "version": VERSION,
            "spec": self.spec.to_dict(), "seed": int(self.seed),
            "fixed": {k: float(v) for k, v in self.fixed.items()},
            "gene": self.gene_dict(), "scores": dict(self.scores),
            "history": [dict(h) for h in self.history],
            "generations": int(self.generations), "evaluations": int(self.evaluations),
            "front": None if self.front is None else self.front.to_dict(),
            "extra": dict(self.extra),
            "character": self.body.to_dict(),
        }

    def to_json(self) -> str:
        """The result as a JSON document (sorted keys, no NaN/Infinity)."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, d: Mapping) -> EvolveResult:
        if d.get("format") != FORMAT or d.get("version") != VERSION:
            raise InputError(f"format {d.get('format')!r} version {d.get('version')!r}; "
                             f"expected {FORMAT!r} version {VERSION}")
        return cls(
            spec=EvolveSpec.from_dict(d["spec"]), seed=int(d["seed"]),
            fixed={k: float(v) for k, v in d["fixed"].items()},
            gene=None if d["gene"] is None else gt.as_batch(d["gene"])[0],
            scores=dict(d["scores"]), history=[dict(h) for h in d["history"]],
            generations=int(d["generations"]), evaluations=int(d["evaluations"]),
            front=None if d.get("front") is None else Front.from_dict(d["front"]),
            extra=dict(d.get("extra") or {}),
            character=_body_of(d.get("character")))

    @classmethod
    def from_json(cls, text: str) -> EvolveResult:
        try:
            d = json.loads(text)
        except ValueError as e:
            raise InputError(f"not an evolve result: {e}") from None
        try:
            return cls.from_dict(d)
        except (KeyError, TypeError, AttributeError) as e:
            raise InputError(f"not an evolve result: missing or malformed {e}") from None

    def save(self, path, force: bool = False) -> Path:
        """Write :meth:`to_json` atomically; an existing file needs ``force=True``."""
        path = Path(path)
        if path.exists() and not force:
            raise OutputExistsError(path)
        atomic_write_bytes(path, self.to_json().encode())
        return path

    @classmethod
    def load(cls, path) -> EvolveResult:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as e:
            raise InputError(f"{path}: cannot read ({e.strerror})") from None
        try:
            return cls.from_json(text)
        except InputError as e:
            raise InputError(f"{path}: {e}") from None


def _body_of(data):
    """The body a result recorded (None for results written before bodies were recorded)."""
    if data is None:
        return None

    return from_data(data, "character")


def delivered_effort_parts(result: EvolveResult) -> dict[str, float]:
    """E_r's two parts (``angular``, ``metabolic``) of a described result, for its USD scores."""
    parts = (result.extra or {}).get("effort_parts") or {}
    return {k: float(parts[k]) for k in ("angular", "metabolic") if k in parts}
