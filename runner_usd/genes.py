"""The gene table: every parameter of the running model with its unit, bounds and default.

The gene of the paper's §4 is the sequence (l, ẋ, κ, θ₀, m, α, S_x, S_y, L⃗, η). This module is
the single source of truth for it: the model, the genetic algorithm, the USD schema attributes
(``runner:gene:<usd_name>``) and the command line all read this table.

A population is a ``(B, G)`` float64 array whose columns follow :data:`GENES`; a single gene is a
batch of one. Nothing here knows about simulation, USD or the command line.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import variant
from .character import default_character
from .errors import ParameterError

__all__ = [
    "scaled_default",
    "for_body",
    "Gene",
    "GENES",
    "NAMES",
    "INDEX",
    "G",
    "LOW",
    "HIGH",
    "DEFAULT",
    "MODEL_DEFAULTS",
    "ALPHA_SINGULAR_BAND",
    "default_gene",
    "as_batch",
    "check",
    "to_dict",
    "gene_hash",
]


@dataclass(frozen=True)
class Gene:
    """One gene: a named, bounded model parameter.

    Attributes
    ----------
    name : str
        Python name (also the key in spec files and JSON).
    symbol : str
        The paper's symbol.
    unit : str
        SI unit ("1" for dimensionless).
    low, high : float
        Closed bounds; values outside are a :class:`~runner_usd.errors.ParameterError`.
    default : float
        Value used when neither the user nor the character sets it.
    usd_name : str
        Attribute suffix in the RunnerGeneAPI schema: ``runner:gene:<usd_name>``.
    doc : str
        One sentence for help texts and the schema documentation.
    """

    name: str
    symbol: str
    unit: str
    low: float
    high: float
    default: float
    usd_name: str
    doc: str


# Defaults describe an adult human runner (the default body's spring, 0.846 m, and 70 kg) that has
# a steady cycle at 5 m/s. The spring is exactly the adult's (runner_usd.character: 0.985 × its
# hip-to-ankle 0.491 × 1.75 m), so that the adult's evolutions start from this very gene.
_ADULT_SPRING = default_character().spring_length  # m
GENES: tuple[Gene, ...] = (
    Gene("leg_length", "l", "m", 0.3, 3.0, _ADULT_SPRING, "legLength",
         "Rest length of the leg spring, hip joint to ankle (eq 1-5); the body is scaled to it."),
    Gene("speed", "ẋ", "m/s", 0.3, 15.0, 5.0, "speed",
         "Constant horizontal speed of the hip (§3.1.1)."),
    Gene("stiffness", "κ", "N/m", 200.0, 200000.0, 20000.0, "stiffness",
         "Spring constant of the supporting leg (eq 2)."),
    Gene("landing_angle", "θ₀", "rad", 0.05, 1.2, 0.45, "landingAngle",
         "Angle between the landing leg and the vertical at touchdown (eq 1)."),
    Gene("mass", "m", "kg", 20.0, 200.0, 70.0, "mass",
         "Body mass carried by the hopper (eq 2) and shared out over the segments (eq 10)."),
    Gene("alpha", "α", "1", 0.0, 1.5, 0.9, "alpha",
         "Time of the extremum of the leg-swing blend B_c as a fraction of flight (eq 8)."),
    Gene("swing_scale_x", "S_x", "1", 0.0, 4.0, 1.5, "swingScaleX",
         "Lifted-foot horizontal velocity as a multiple of the hip's (eq 6)."),
    Gene("swing_scale_y", "S_y", "1", -4.0, 4.0, 1.0, "swingScaleY",
         "Lifted-foot vertical velocity as a multiple of the hip's (eq 6)."),
    Gene("swing_start_x", "L⃗x", "m", -2.0, 2.0, -0.30, "swingStartX",
         "Forward component of L⃗ = FOOT − HIP of the lifted foot at touchdown (§3.2)."),
    Gene("swing_start_y", "L⃗y", "m", -3.0, 0.0, -0.65, "swingStartY",
         "Vertical component of L⃗ = FOOT − HIP of the lifted foot at touchdown (§3.2)."),
    Gene("eta", "η", "rad/s^2", 0.0, 50.0, 5.0, "eta",
         "Balance sensitivity: trunk rotation rate per unit centre-of-mass error (eq 13)."),
)

NAMES: tuple[str, ...] = tuple(g.name for g in GENES)
INDEX: dict[str, int] = {g.name: i for i, g in enumerate(GENES)}
G = len(GENES)
LOW = np.array([g.low for g in GENES])  # (G,) float64
HIGH = np.array([g.high for g in GENES])  # (G,) float64
DEFAULT = np.array([g.default for g in GENES])  # (G,) float64

# The default gene of each model (runner_usd.variant.NAMES), as overrides of DEFAULT (the
# table's defaults, the paper's model's). The paper's defaults have no steady cycle on the
# natural model's rolling foot, so the natural model starts from a steady 5 m/s run of the
# default adult: a β = 0 evolution (128 × 40, seed 6) to 3 digits, made with a push-off of a
# fixed share of the leg (the alternative runner_usd.model.foot measured). With the push in
# proportion to the leg's peak shortening it runs with every realism metric inside at 5 m/s,
# and 80 % of its ±5 % κ / ±2 % θ₀ neighbours run (400 of them). Re-evolved from it (12 seeds,
# on an earlier push-off rule), its swing genes started the other speeds' evolutions worse.
MODEL_DEFAULTS: dict[str, dict[str, float]] = {
    variant.PAPER: {},
    variant.NATURAL: {"stiffness": 14100.0, "landing_angle": 0.244, "alpha": 0.562,
                      "swing_scale_x": 1.4, "swing_scale_y": -2.39, "swing_start_x": -0.145,
                      "swing_start_y": -0.636},
}

# Eq 8 divides by (1 − 2α); α within this distance of 0.5 is rejected as singular.
ALPHA_SINGULAR_BAND = 0.02


def default_gene(model: str | None = None, **overrides: float) -> np.ndarray:
    """The default gene of ``model`` (:data:`MODEL_DEFAULTS`; None: the model that runs now,
    :func:`runner_usd.variant.current`) with some values replaced.

    Returns
    -------
    (G,) float64
    """
    model = variant.current() if model is None else model
    if model not in MODEL_DEFAULTS:
        raise ParameterError("model", model, " or ".join(repr(m) for m in sorted(MODEL_DEFAULTS)))
    g = DEFAULT.copy()
    for k, v in {**MODEL_DEFAULTS[model], **overrides}.items():
        if k not in INDEX:
            raise ParameterError(k, v, "one of " + ", ".join(NAMES))
        g[INDEX[k]] = v
    return g


def scaled_default(leg_length: float, mass: float, model: str | None = None) -> np.ndarray:
    """The default gene of ``model`` (None: the model that runs now) carried to another body
    by dynamic similarity, (G,) float64.

    Runs of bodies of leg l and mass m are alike at equal Froude number ẋ²/(g·l) when lengths
    scale with l, times with √(l/g) and forces with m·g (Alexander & Jayes 1983, J Zool
    201:135–152): the lifted foot's L⃗ scales with l and the spring κ with m·g/l; angles, α, S
    and η carry over. The adult's default gene is returned unchanged for the adult.
    """
    d = default_gene(model)
    k = float(leg_length) / d[INDEX["leg_length"]]
    w = float(mass) / d[INDEX["mass"]]
    d[INDEX["leg_length"]], d[INDEX["mass"]] = float(leg_length), float(mass)
    for n in ("swing_start_x", "swing_start_y"):
        d[INDEX[n]] *= k
    d[INDEX["stiffness"]] *= w / k
    return np.clip(d, LOW, HIGH)


def for_body(gene, body) -> np.ndarray:
    """``gene`` with the leg length and mass of ``body`` (a Character), the rest unchanged."""
    g = np.array(gene, dtype=np.float64)
    g[..., INDEX["leg_length"]] = body.spring_length
    g[..., INDEX["mass"]] = body.mass
    return g


def as_batch(genes) -> np.ndarray:
    """Turn a gene, a list of genes or a population into a ``(B, G)`` float64 array.

    Parameters
    ----------
    genes : mapping, sequence of mappings, (G,) or (B, G) array-like
        Mappings may give any subset of :data:`NAMES`; missing genes take their default.

    Returns
    -------
    (B, G) float64
        A new array (the input is never modified).
    """
    if isinstance(genes, Mapping):
        return default_gene(**genes)[None, :]
    if isinstance(genes, Sequence) and genes and isinstance(genes[0], Mapping):
        return np.stack([default_gene(**g) for g in genes])
    arr = np.array(genes, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != G:
        raise ParameterError("genes", f"array of shape {arr.shape}", f"(B, {G}) or ({G},)")
    return arr


def check(batch: np.ndarray, where: str = "") -> None:
    """Raise :class:`ParameterError` for the first non-finite, out-of-range or singular value.

    Parameters
    ----------
    batch : (B, G) float64
    where : str
        Context for the message (a file name, a spec key).
    """
    bad = ~np.isfinite(batch) | (batch < LOW) | (batch > HIGH)
    alpha = batch[:, INDEX["alpha"]]
    singular = np.abs(alpha - 0.5) < ALPHA_SINGULAR_BAND
    if bad.any():
        b, j = np.argwhere(bad)[0]
        gene = GENES[j]
        ctx = where or (f"individual {b}" if len(batch) > 1 else "")
        raise ParameterError(gene.name, float(batch[b, j]),
                             f"[{gene.low:g}, {gene.high:g}] {gene.unit}", ctx)
    if singular.any():
        b = int(np.argmax(singular))
        ctx = where or (f"individual {b}" if len(batch) > 1 else "")
        raise ParameterError(
            "alpha", float(alpha[b]),
            f"[0, 1.5] except |alpha - 0.5| < {ALPHA_SINGULAR_BAND} (eq 8 is singular at 0.5)",
            ctx)


def to_dict(gene: np.ndarray) -> dict[str, float]:
    """``{name: value}`` for one gene, ``(G,)`` array."""
    gene = np.asarray(gene, dtype=np.float64).reshape(G)
    return {n: float(v) for n, v in zip(NAMES, gene, strict=True)}


def gene_hash(gene: np.ndarray) -> str:
    """A short, stable hash of one gene's exact float64 values (16 hex digits)."""
    data = np.ascontiguousarray(np.asarray(gene, dtype="<f8").reshape(G)).tobytes()
    return hashlib.sha256(data).hexdigest()[:16]
