"""Run specs: small TOML files that name a gene and how to run it (the samples/ folder).

A spec has a ``[gene]`` table (any of runner_usd.genes.NAMES; missing genes take their default)
and a ``[model]`` table::

    [model]
    steady = false          # true: the steady gait cycle; false: n_steps hops from eq 1
    n_steps = 6
    h = 0.005               # s, integration step of eq 2
    initial_velocity = 0.0  # m/s, touchdown velocity of the first hop (free runs)
    stiffness_scale = [1.0, 1.0]  # κ multiplier of the left and right leg (a staggering leg)

Unknown keys and bad values are one-line errors naming the file, the key and what is allowed.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import genes as G
from . import variant
from .errors import InputError, ParameterError
from .model import simulate

__all__ = ["RunSpec", "load", "MODEL_KEYS"]

MODEL_KEYS = {"steady": bool, "n_steps": int, "h": float, "initial_velocity": float,
              "stiffness_scale": list, "figure": str, "description": str, "variant": str}
TOP_KEYS = {"gene", "model", "expect"}


@dataclass
class RunSpec:
    """A parsed spec.

    Attributes
    ----------
    name : str
    gene : (G,) float64
    model : dict
        Keyword arguments for runner_usd.model.simulate.
    expect : dict
        What the paper states for this figure (used by the tests and shown by ``simulate``).
    variant : str or None
        The model it runs on (:mod:`runner_usd.variant`; ``[model] variant``): the paper's
        figures name ``"paper"``; None runs the one running.
    """

    name: str
    gene: np.ndarray
    model: dict = field(default_factory=dict)
    expect: dict = field(default_factory=dict)
    description: str = ""
    variant: str | None = None

    def simulate(self, character=None):
        with variant.using(self.variant or variant.current()):
            return simulate(self.gene, character=character, **self.model)


def _unknown(path, table, key, allowed):
    close = difflib.get_close_matches(key, list(allowed), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return InputError(f"{path}: [{table}] unknown key {key!r}{hint}; allowed: "
                      + ", ".join(sorted(allowed)))


def load(path) -> RunSpec:
    """Read a spec file; raises InputError / ParameterError with a one-line message."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e.__class__.__name__})") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: not valid TOML ({e})") from None
    for k in data:
        if k not in TOP_KEYS:
            raise _unknown(path, "top level", k, TOP_KEYS)
    gene_tab = data.get("gene", {})
    for k, v in gene_tab.items():
        if k not in G.INDEX:
            raise _unknown(path, "gene", k, G.NAMES)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ParameterError(k, v, "a number", str(path))
    model = dict(data.get("model", {}))
    runs_on = model.pop("variant", None)
    if runs_on is not None:
        variant.check(runs_on, f"{path} [model]", "variant")
    gene = G.default_gene(runs_on, **{k: float(v) for k, v in gene_tab.items()})
    G.check(gene[None, :], where=str(path))
    description = str(model.pop("description", ""))
    model.pop("figure", None)
    for k, v in model.items():
        if k not in MODEL_KEYS:
            raise _unknown(path, "model", k, MODEL_KEYS)
        want = MODEL_KEYS[k]
        ok = isinstance(v, want) and not (want is not bool and isinstance(v, bool))
        if want is float and isinstance(v, int) and not isinstance(v, bool):
            ok, model[k] = True, float(v)
        if not ok:
            raise ParameterError(k, v, f"a {want.__name__}", f"{path} [model]")
    if "stiffness_scale" in model:
        model["stiffness_scale"] = tuple(float(x) for x in model["stiffness_scale"])
    return RunSpec(name=path.stem, gene=gene, model=model, expect=dict(data.get("expect", {})),
                   description=description, variant=runs_on)
