"""Scoring a run (§4.1–4.2): smoothness γ and effort E_r (eq 14), eval (eq 15) and β (eq 16).

All batched over a population. Lower eval is better; infeasible genes score eval = 1 (the
supremum of eq 15), with γ = E_r = inf and ``feasible`` False.

Choices the paper leaves open (errata), made here:

* **γ, robust form.** Eq 14 prints Σᵢ (max{θ̇_j, θ̇_s + θ̈_s}/min{…} − 1)², undefined when the
  two rates have opposite signs or one is zero. We read θ̈_s·h (units), compare magnitudes with
  a floor ε = :data:`GAMMA_EPS` (so that near-zero rates do not explode), and count a sign flip
  as (|a| + |b| + ε)/ε — a large disconnect that is continuous with the same-sign branch at 0.
  We score both phase switches of each step (takeoff, as printed, and touchdown, because a
  looping clip shows both) and average over the steps.
* **E_r, where and how scaled.** θ̈ is taken on quadrature nodes placed per phase (stance and
  flight of each step, :data:`runner_usd.model.simulate.EFFORT_NODES` midpoints each) by second
  differences that stay within the phase, and integrated by the midpoint rule (Σ … ·dt, so it
  does not depend on the step). At a switch θ̇ jumps and θ̈ is a delta whose square would grow
  as 1/h; that jump is what γ measures. Why per phase: just after touchdown and before takeoff
  the knee, near full extension, has a steep θ̈ transient, and a sum over the uniform grid
  depended on where the grid fell against the switch — E_r jumped by 15 % between genes 1e-6
  apart, and the GA optimised that aliasing. On the phase nodes E_r is a smooth function of the
  genes (within 2 % of the converged integral at 96 nodes). E_r is made dimensionless by m·ẋ·g/l
  (kg·m/s³, the units of ∫Iθ̈²dt per metre) times :data:`EFFORT_SCALE`. The constant puts the
  most economical runs (β = 0) at E_r ≈ 0.05 at 2 m/s, 0.15 at 5 m/s and 0.23 at 10 m/s
  (measured, 128 × 40 evolutions), below the target of every β ≥ 0.2, so β sweeps from the
  minimum-effort gait (β = 0) through brisk ones (β/(1−β) = 0.25 at β = 0.2, 2.33 at β = 0.7)
  at 2–10 m/s.
* **β = 0.** Eq 15 (E_r itself); β > 0 uses eq 16 (E = (β/(1−β) − E_r)²).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

__all__ = ["Scores", "gamma", "effort", "eval_eq15", "eval_beta", "evaluate", "score",
           "check_beta", "GAMMA_EPS", "EFFORT_SCALE"]

GAMMA_EPS = 0.5  # rad/s, floor of the rate magnitudes in γ
EFFORT_SCALE = 60.0  # 1, E_r = ∫Σ I θ̈² dt / distance / (EFFORT_SCALE · m·ẋ·g/l)
_G = 9.81  # m/s²


@dataclass
class Scores:
    """Scores of a population, each (B,).

    Attributes
    ----------
    eval : float64, in [0, 1]; 1 for infeasible genes
    gamma : float64, γ (inf if infeasible)
    effort : float64, E_r (inf if infeasible)
    energy : float64, the E of eq 16 (E_r itself when β = 0)
    feasible : bool
    reason : int, index into runner_usd.model.REASONS
    """

    eval: np.ndarray
    gamma: np.ndarray
    effort: np.ndarray
    energy: np.ndarray
    feasible: np.ndarray
    reason: np.ndarray

    def __len__(self) -> int:
        return len(self.eval)

    def take(self, idx) -> Scores:
        return Scores(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))

    @staticmethod
    def concat(parts) -> Scores:
        return Scores(*(np.concatenate([getattr(p, f) for p in parts])
                        for f in Scores.__dataclass_fields__))


def check_beta(beta) -> float:
    """β must satisfy 0 ≤ β < 1 (eq 16)."""
    try:
        b = float(beta)
    except (TypeError, ValueError):
        raise ParameterError("beta", beta, "a number in [0, 1)") from None
    if not (np.isfinite(b) and 0.0 <= b < 1.0):
        raise ParameterError("beta", beta, "[0, 1) (eq 16 divides by 1 − β)")
    return b


def gamma(switch_rates: dict, h: float) -> np.ndarray:
    """Smoothness γ of eq 14 (robust form, see the module docstring).

    Parameters
    ----------
    switch_rates : dict of (B, W, 4) float64
        ``before`` θ̇_s, ``before_acc`` θ̈_s, ``after`` θ̇_j at W phase switches.
    h : float
        Integration step, s (θ̈_s·h is the predicted change of rate over one step).

    Returns
    -------
    (B,) float64
    """
    a = switch_rates["after"]
    b = switch_rates["before"] + switch_rates["before_acc"] * h
    ma, mb = np.abs(a), np.abs(b)
    same = a * b >= 0
    ratio = np.where(same, (np.maximum(ma, mb) + GAMMA_EPS) / (np.minimum(ma, mb) + GAMMA_EPS),
                     (ma + mb + GAMMA_EPS) / GAMMA_EPS)
    W = a.shape[1]
    steps = max(1, int(np.ceil(W / 2)))  # two switches per step
    return np.sum((ratio - 1.0) ** 2, axis=(1, 2)) / steps


def effort(node_acc, node_dt, inertia, distance, mass, leg_length, speed) -> np.ndarray:
    """Energy consumption rate E_r of eq 14, dimensionless (see the module docstring).

    Parameters
    ----------
    node_acc : (B, K, Q) float64, rad/s²
        θ̈ of each scored angle at the quadrature nodes (``Simulation.node_acc``).
    node_dt : (B, Q) float64, s
        The nodes' weights.
    inertia : (B, K) float64, kg·m²
    distance : (B,) float64, m
    mass, leg_length, speed : (B,) float64, kg, m and m/s

    Returns
    -------
    (B,) float64
    """
    per_node = np.zeros(node_dt.shape)
    for k in range(node_acc.shape[1]):  # a fixed order: the sum does not depend on the batch
        per_node += inertia[:, k, None] * node_acc[:, k] ** 2
    work = np.sum(per_node * node_dt, axis=1)  # ∫ Σ I θ̈² dt over the cycle
    per_metre = work / distance  # eq 14: ∫ Σ |θ̈|² I dt / (x_tf − x_ts)
    unit = EFFORT_SCALE * mass * speed * _G / leg_length
    return per_metre / unit


def eval_eq15(gamma_, effort_):
    """eval(γ, E_r) = 1 − 1/(2(1+γ)) − 1/(2(1+E_r)) (eq 15)."""
    return 1.0 - 0.5 / (1.0 + gamma_) - 0.5 / (1.0 + effort_)


def eval_beta(gamma_, effort_, beta):
    """eval(γ, E) with E = (β/(1−β) − E_r)² (eq 16).

    Returns
    -------
    eval, E : arrays
    """
    beta = check_beta(beta)
    E = (beta / (1.0 - beta) - effort_) ** 2
    return eval_eq15(gamma_, E), E


def score(sim, beta: float = 0.0) -> Scores:
    """Scores of a :class:`runner_usd.model.Simulation`."""
    from . import genes as G

    beta = check_beta(beta)
    g = gamma(sim.switch_rates, sim.steps.h)
    e = effort(sim.node_acc, sim.node_dt, sim.inertia, sim.distance,
               sim.genes[:, G.INDEX["mass"]], sim.genes[:, G.INDEX["leg_length"]],
               sim.genes[:, G.INDEX["speed"]])
    if beta == 0.0:
        ev, E = eval_eq15(g, e), e
    else:
        ev, E = eval_beta(g, e, beta)
    ok = sim.feasible & np.isfinite(ev)
    inf = np.full(len(ok), np.inf)
    return Scores(eval=np.where(ok, ev, 1.0), gamma=np.where(ok, g, inf),
                  effort=np.where(ok, e, inf), energy=np.where(ok, E, inf), feasible=ok,
                  reason=np.where(ok | (sim.reason != 0), sim.reason, 6))


def evaluate(genes, beta: float = 0.0, character=None, h: float | None = None) -> Scores:
    """Simulate and score a population: the function the genetic algorithm calls.

    Parameters
    ----------
    genes : (B, G) float64
    beta : float, 0 ≤ β < 1

    Returns
    -------
    Scores
    """
    from .model import DEFAULT_H, simulate

    beta = check_beta(beta)
    sim = simulate(genes, character=character, h=DEFAULT_H if h is None else h)
    return score(sim, beta)
