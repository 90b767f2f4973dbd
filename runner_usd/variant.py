"""Which model runs: the natural-running model (the default) or the paper's as printed.

``"natural"`` (:data:`NATURAL`, the default) is the paper's hopper and balance rule with the
departures that open human runs, each documented where it lives:

* a rolling foot (:mod:`runner_usd.model.foot`): a centre of pressure that travels, a push-off
  and a heel that rises about the toe, with eq 9's target on the spring's line
  (:mod:`runner_usd.model.steps`);
* eq 7's blends joined C¹ to the stances at takeoff, and for the swinging leg at touchdown
  (:mod:`runner_usd.model.steps`);
* a leg that is cheaper to swing as it folds (its inertia about the hip, in E_θ and the swing
  cost), a bounce cost, a cost of the knee's deep fold, and the objective's weights fitted
  for this model
  (:mod:`runner_usd.fitness`);
* a knee that folds no further than its range of motion
  (:data:`runner_usd.model.simulate.KNEE_RANGE`), and a default gene that runs on the rolling
  foot (:data:`runner_usd.genes.MODEL_DEFAULTS`).

``"paper"`` (:data:`PAPER`) is §3–§4 as printed (with the errata and the objective's
metabolic terms): a fixed, flat foot, eq 7's blends as printed and the fixed-foot weights. It
reproduces the paper's figures in the tests (the figures' spec files name it) and replays gene
assets that record no model. Its β = 0 runs crouch on the flat foot at every speed; the natural
model's land inside more of the published human ranges at the speeds neither was fitted at
(``runner-usd bench realism``; the README quotes both).

The choice is process-wide state read at call time; :func:`using` switches it for a block,
the commands' ``--model`` for a command, and an evaluation function bound with
:func:`runner_usd.evolve.evaluation.on_model` carries it to Dask workers. Gene assets record
the model that ran (``runner:provenance:model``) and replay runs that one.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from .errors import ParameterError

__all__ = ["PAPER", "NATURAL", "NAMES", "current", "natural", "using", "check"]

PAPER = "paper"
NATURAL = "natural"
NAMES = (NATURAL, PAPER)

_state = {"model": NATURAL}


def current() -> str:
    """The model that runs now: :data:`NATURAL` or :data:`PAPER`."""
    return _state["model"]


def natural() -> bool:
    """Whether the natural-running model runs (the departures listed in the module docstring)."""
    return _state["model"] == NATURAL


def check(name, where: str = "", key: str = "model") -> str:
    """``name`` if it is one of :data:`NAMES`, else one :class:`ParameterError` line."""
    if name not in NAMES:
        raise ParameterError(key, name, " or ".join(repr(n) for n in NAMES), where)
    return name


@contextmanager
def using(name: str) -> Iterator[str]:
    """Run the block with model ``name`` (checked), restoring the previous one after it."""
    before = _state["model"]
    _state["model"] = check(name)
    try:
        yield name
    finally:
        _state["model"] = before
