"""Scoring a run (§4.1–4.2): smoothness γ and effort E_r (eq 14), eval (eq 15) and β (eq 16).

The one place eval is computed (:func:`eval_any`; the Pareto mode calls it too). All batched
over a population. Lower eval is better; infeasible genes score eval = 1 (the supremum of eq 15),
with γ = E_r = inf and ``feasible`` False.

Eq 14's E_r, "the integration of energy ... divided by translation distance", is computed as
E_r = E_θ + E_m:

* **E_θ, the angular part (eq 14 as printed).** Σ I θ̈² dt per metre over the actuated joints.
  θ̈ is taken on quadrature nodes placed per phase (stance and flight of each step,
  :data:`runner_usd.model.simulate.EFFORT_NODES` midpoints each) by second differences that stay
  within the phase, integrated by the midpoint rule; summed over the uniform grid it jumped by
  15 % between genes 1e-6 apart (the touchdown sliding past a grid point), on the phase nodes it
  is smooth in the genes. Made dimensionless by m·ẋ·g/l (kg·m/s³, the units of ∫Iθ̈²dt per
  metre) times :data:`EFFORT_SCALE`. *Departure:* the supporting leg's hip and knee during its
  stance are left out: they are the hopper's spring (eq 2), whose cost is the support force's
  below. Scored on their θ̈ (the knee near full extension just after touchdown), the cheapest run
  was a pogo stick: 300 steps/min, 0.07 s contacts, 5 body weights at 5 m/s.
* **E_m, the metabolic part (departure: what eq 14 lacks).** Joint accelerations alone are
  minimised by impulsive running (contact time → 0; Srinivasan & Ruina 2006, Nature
  439:72–75). Humans pay for fast leg swing and for hard, short contacts, and their cadence sits
  between the two. :func:`metabolic` adds, per metre and body weight: the leg swing
  (Doke, Donelan & Kuo 2005: ∝ f⁴), the cubed stress of the ground force and of the knee
  extensors (Crowninshield & Brand 1981; the knee's moment arm after Biewener et al. 2004), and
  Kram & Taylor's (1990) support cost ∝ 1/t_c. Lengths are in units of l and times of √(l/g),
  so one set of weights serves every speed and body (Froude scaling); no weight depends on the
  speed.
* **The weights are a fit.** Data: every feasible gene scored by 128 × 40 evolutions at 2, 3,
  5, 7 and 10 m/s under six trial weightings (seeds 0 and 1; about 62,000 genes), with their
  gait metrics; weights chosen by random search with local refinement so that each speed's
  least-E_r gene lies inside the published human ranges of :mod:`runner_usd.realism` (contact
  time, cadence, peak force, duty factor, CoM excursion, leg stiffness) at **3, 5 and 7 m/s
  only**; 2 and 10 m/s were held
  out and land inside too; adding the chosen weights' own evolutions (87,000 genes) left the
  picks inside (``runner-usd bench realism`` measures it with fresh evolutions).
  Among the terms tried, a bounce term (Cavagna's vertical work per metre) took weight 0.
* **The natural model** (:mod:`runner_usd.variant`) departs in four more places. The
  leg is cheaper to swing as it folds: the hip's θ̈ is weighted by the whole leg's inertia
  about the hip at each node (:meth:`runner_usd.character.Character.swing_inertia`, A + B·cos of
  the knee flexion; a straight leg's is the rest inertia), and the swing cost by the swinging
  legs' mean inertia share (distal mass costs runners more: Myers & Steudel 1985, J Exp Biol
  116:363–373). A bounce cost, the body's rise from its lowest point in stance to its peak in
  flight per metre (the vertical work of Cavagna et al. 1988), is added. A fold cost charges
  the knee's passive moment, which grows about e-fold per 20° of flexion (Riener & Edrich 1999,
  J Biomech 32:539–544): with the swing's cost falling as the leg folds and nothing charging the
  fold itself, the sprints folded the swing knee to 140–149°, where runners reach about
  90–130° (Novacheck 1998). Its weights, :data:`NATURAL_WEIGHTS`, are a fit of the six weights,
  eq 9's lead (:data:`runner_usd.model.steps.TARGET_LEAD`) and the foot's push-off gain and
  its ramp (:data:`runner_usd.model.foot.PUSH_GAIN`, :data:`runner_usd.model.foot.PUSH_RAMP`),
  each run's loss the distance outside the human ranges of :mod:`runner_usd.realism` in
  units of their widths, plus 0.3 for each metric outside (the ranges interpolated
  between the published speeds, :func:`runner_usd.realism.human_range_at`), of fresh 128 × 40
  evolutions of seeds 0 and 1, on the natural model with its knee range, by CMA-ES (popsize
  8): first at **2, 3, 5, 7 and 10 m/s** (10 iterations, σ 0.2, from weights (9.46, 0.0763,
  0.124, 0.00785, 0.722, 10.4), a lead of 4.0 ms, a gain of 2.0 and a ramp of 0.585·l), then
  with **8** (6 iterations, σ 0.15) and **9 m/s** (5 iterations, σ 0.12) added, each from the
  one before's best. Without them the fit ran stiff and landed hard there (4.2 body weights
  and 25 kN/m at 8 m/s, 5.4 and 38 at 9): steady cycles of a human contact exist at those
  speeds on a narrower band of κ and θ₀ than at 7 or 10. Held out: 4 and 6 m/s, the speeds
  halfway between (2.5, 3.5, … 9.5 m/s) and seed 2. ``runner-usd bench realism`` measures
  the result with fresh evolutions from the natural model's default gene; the README quotes
  it. ``tests/benchmarks/refit_weights.py`` measures this loss at any speeds and seeds, and
  runs the fit.
* **γ, a bounded reading.** Eq 14 prints Σᵢ (max{θ̇_j, θ̇_s + θ̈_s}/min{…} − 1)², undefined
  when the two rates have opposite signs or one is zero — and eq 7 starts every flight at a
  rate of its own, so the knee's rate flips sign at takeoff for every gene and a
  sign-counting form gave γ ≈ 10⁴ whatever the gene (ranking nothing). Here |max/min − 1| =
  |a − b|/min(|a|, |b|) is read symmetrically and bounded: r = (a − b)/(|a| + |b| + ω₀) per
  leg angle and switch (a = θ̇_j, b = θ̇_s + θ̈_s·h, ω₀ = :data:`GAMMA_RATE_FLOOR`·√(g/l)),
  γ = mean of r² over the four leg angles and both switches of each step (takeoff as printed,
  and touchdown, which a looping clip shows too). γ ∈ [0, 1], smooth in the genes; over the
  genes an evolution scores it spreads about 0.32–0.56 (5–95 %) on the paper's model and is
  about 40 % of eval, about 0.08–0.39 and a fifth of eval on the natural one, and it reorders
  about 40–50 % of the pairs whose E_r differ by under 1 % (measured by ``runner-usd bench
  realism``).
* **β.** β = 0 is eq 15 with E_r. For β > 0, eq 16 as printed aims E_r itself at β/(1−β), and
  the least E_r of a speed (0.6–0.9 with the metabolic part) lies above the targets of β = 0.2
  and 0.45, which would then all mean "most economical". *Departure:* β aims at the extra
  joint-acceleration effort in units of the most economical run's E_r (the β = 0 run of the
  same spec and seed, :func:`runner_usd.evolve.driver.least_effort`), while the metabolic part
  stays as small as it can (:func:`eval_beta`). Aimed at E_r as a whole, the extra effort went
  into hard, short contacts (6–13 body weights at 10 m/s); aimed at E_θ it goes into the limbs:
  higher knee lift, a faster leg swing, more bounce and trunk lean, contacts and cadence still
  human. On the natural model E_θ is a sixteenth of E_r, and in units of E_r,0 β = 0.7 asked
  for about 40 times the limb effort, which the genetic algorithm found only in stiff pogo runs
  at 10 m/s (0.073 s contacts, 5 body weights). There β aims at the whole effort's excess
  over the most economical run, counted in units of that run's own limb effort E_θ,0, while
  the metabolic part is charged besides, so the excess goes where it costs least (measured
  at 5 m/s, β = 0.7: mostly into quicker steps, E_m 8–14 % up and E_θ 1.2–1.4×): E_r
  rises with β by construction (aimed at E_θ alone, the genetic algorithm's noise in E_m, about
  2 % of E_r between seeds, was larger than β = 0.2's step). The Pareto mode (a front over
  (γ, E_r)) keeps eq 16 as printed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import genes as G
from . import variant
from .constants import STANDARD_GRAVITY
from .errors import ParameterError
from .model import DEFAULT_H, kernels, simulate
from .model.simulate import KNEE_RANGE

__all__ = ["Scores", "gamma", "angular_effort", "metabolic", "eval_eq15", "eval_beta", "eval_any",
           "evaluate", "score", "check_beta", "GAMMA_RATE_FLOOR", "EFFORT_SCALE",
           "SWING_WEIGHT", "FORCE_WEIGHT", "KNEE_WEIGHT", "SUPPORT_WEIGHT", "NATURAL_WEIGHTS",
           "KNEE_REFERENCE", "FOLD_SCALE"]

GAMMA_RATE_FLOOR = 1.0  # 1, rate floor of γ in units of √(g/l) (about 3.4 rad/s for l = 0.85 m)
EFFORT_SCALE = 60.0  # 1, E_r = ∫Σ I θ̈² dt / distance / (EFFORT_SCALE · m·ẋ·g/l)
# Weights of the metabolic terms (dimensionless; a fit, see the module docstring).
SWING_WEIGHT = 8.12  # 1
FORCE_WEIGHT = 0.0513  # 1
KNEE_WEIGHT = 0.0165  # 1
SUPPORT_WEIGHT = 0.0049  # 1
# The same four, a bounce and a fold weight for the natural model (runner_usd.variant; the
# fit is in the module docstring): swing, force, knee, support, bounce, fold.
NATURAL_WEIGHTS = (11.49856, 0.04717, 0.1165, 0.0057, 1.2661, 13.33417)  # 1
KNEE_REFERENCE = np.radians(40.0)  # rad, a runner's knee flexion at mid-stance (Novacheck 1998)
# The passive knee moment that resists deep flexion grows about e-fold per 20° (Riener & Edrich
# 1999, J Biomech 32:539–544: exponent 0.0495 per degree of knee flexion).
FOLD_SCALE = np.radians(20.0)  # rad
_G = STANDARD_GRAVITY  # m/s²
_DEFAULT_LEG = 0.846  # m, about the default gene's l (γ's floor when no leg length is given)


@dataclass
class Scores:
    """Scores of a population, each (B,).

    Attributes
    ----------
    eval : float64, in [0, 1]; 1 for infeasible genes
    gamma : float64, γ (inf if infeasible)
    effort : float64, E_r of eq 14 with the metabolic terms, E_θ + E_m (inf if infeasible)
    angular : float64, E_θ, eq 14's angular-acceleration effort as printed (inf if infeasible)
    metabolic : float64, E_m, the weighted metabolic terms (inf if infeasible)
    energy : float64, the E of eq 16 (E_r itself when β = 0)
    feasible : bool
    reason : int, index into runner_usd.model.REASONS
    """

    eval: np.ndarray
    gamma: np.ndarray
    effort: np.ndarray
    angular: np.ndarray
    metabolic: np.ndarray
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


def check_beta(beta, where: str = "", name: str = "beta") -> float:
    """β must be a finite number with 0 ≤ β < 1 (eq 16 divides by 1 − β): the one home of the
    rule. ``where`` (a file) and ``name`` (a key or attribute) go into the error line."""
    try:
        b = float(beta)
    except (TypeError, ValueError):
        raise ParameterError(name, beta, "a number in [0, 1)", where) from None
    if not (np.isfinite(b) and 0.0 <= b < 1.0):
        raise ParameterError(name, beta, "[0, 1) (eq 16 divides by 1 - beta)", where)
    return b


def gamma(switch_rates: dict, h: float, leg_length=None) -> np.ndarray:
    """Smoothness γ of eq 14 (robust form, see the module docstring).

    Parameters
    ----------
    switch_rates : dict of (B, W, 4) float64
        ``before`` θ̇_s, ``before_acc`` θ̈_s, ``after`` θ̇_j at W phase switches, rad/s.
    h : float
        Integration step, s (θ̈_s·h is the predicted change of rate over one step).
    leg_length : (B,) float64, optional
        l, m: sets the rate floor ω₀ = √(g/l) (default: the default gene's leg).

    Returns
    -------
    (B,) float64, in [0, 1]
    """
    a = switch_rates["after"]
    b = switch_rates["before"] + switch_rates["before_acc"] * h
    l = np.full(a.shape[0], _DEFAULT_LEG) if leg_length is None else np.asarray(leg_length)
    floor = (GAMMA_RATE_FLOOR * np.sqrt(_G / l))[:, None, None]  # rad/s
    # |max/min − 1| of eq 14 is |a − b| / min(|a|, |b|); the symmetric, bounded reading:
    r = (a - b) / (np.abs(a) + np.abs(b) + floor)
    return np.mean(r * r, axis=(1, 2))


def phase_views(sim):
    """(B, P, M) views of the node arrays and the stance mask of each phase (P,)."""
    B, K, Q = sim.node_acc.shape
    P = 2 * sim.steps.num_steps
    M = Q // P
    stance = (np.arange(P) % 2) == 0  # each step: stance, then flight
    return P, M, stance


def angular_effort(sim) -> np.ndarray:
    """E_θ, the angular-acceleration part of E_r (eq 14 as printed), dimensionless.

    Σ over the actuated angles of ∫ I θ̈² dt per metre, on the phase nodes. The supporting
    leg's hip and knee during its stance are the hopper's spring (eq 2) and are left out: their
    cost is the support force's (:func:`metabolic`).

    Parameters
    ----------
    sim : runner_usd.model.Simulation
        Uses ``node_acc`` (B, K, P·M) rad/s², ``node_dt`` (B, P·M) s, ``inertia`` (B, K)
        kg·m², ``distance`` (B,) m and the mass, leg length and speed genes.

    Returns
    -------
    (B,) float64
    """
    P, M, stance = phase_views(sim)
    B, K, _ = sim.node_acc.shape
    acc = sim.node_acc.reshape(B, K, P, M)
    dt = sim.node_dt.reshape(B, P, M)
    # actuated[k, p]: angle k is scored in phase p (step p // 2 stands on leg (p // 2) % 2).
    actuated = np.ones((K, P), dtype=bool)
    for p in np.flatnonzero(stance):
        leg = (p // 2) % 2
        actuated[2 * leg:2 * leg + 2, p] = False
    # ∫ Σ I θ̈² dt over the run, each gene on its own (compiled: kernels.effort_sum)
    work = np.empty(B)
    acc, dt = np.ascontiguousarray(acc), np.ascontiguousarray(dt)
    inertia, act = np.ascontiguousarray(sim.inertia, dtype=np.float64), actuated.astype(np.float64)
    if variant.natural():
        # the hip turns the whole leg, whose inertia falls as the knee folds: the hips' θ̈
        # times √fold, in the kernel (no copy of node_acc)
        fold = np.ascontiguousarray(sim.node_fold.reshape(B, 2, P, M))
        kernels.parallel(lambda sl: kernels.effort_sum_folded(
            acc[sl], fold[sl], inertia[sl], act, dt[sl], work[sl]), kernels.chunks(B))
    else:
        kernels.parallel(lambda sl: kernels.effort_sum(
            acc[sl], inertia[sl], act, dt[sl], work[sl]), kernels.chunks(B))
    per_metre = work / sim.distance  # eq 14: ∫ Σ |θ̈|² I dt / (x_tf − x_ts)
    g = sim.genes
    unit = (EFFORT_SCALE * g[:, G.INDEX["mass"]] * g[:, G.INDEX["speed"]] * _G
            / g[:, G.INDEX["leg_length"]])
    return per_metre / unit


def metabolic(sim) -> dict[str, np.ndarray]:
    """The costs eq 14 lacks, per metre and body weight (dimensionless), each (B,).

    ``swing``: (f·√(l/g))⁴ · √(g·l) / ẋ, f the stride frequency — swinging the leg faster
    costs roughly the fourth power of its frequency (Doke, Donelan & Kuo 2005, J Exp Biol
    208:439–445); per metre, so short, quick steps cost.
    ``force``: √(g·l) · ∫ (F/mg)³ dt per metre over stance, F the vertical ground force of eq 2
    — the cubed muscle stress of Crowninshield & Brand (1981, J Biomech 14:793–801), which
    short, hard contacts cost.
    ``knee``: the same with the knee extensors' force, F·sin(θ_k/2) / sin(θ_ref/2): the ground
    force's moment arm about the knee grows with its flexion θ_k, so a crouched stance needs
    more muscle force for the same support (effective mechanical advantage, Biewener et al.
    2004, J Appl Physiol 97:2266–2274; crouched running costs more, McMahon, Valiant &
    Frederick 1987, J Appl Physiol 62:2326–2337). θ_ref = :data:`KNEE_REFERENCE`.
    ``support``: l / (ẋ·t_c) — Kram & Taylor's (1990, Nature 346:265–267) cost of supporting
    body weight, ∝ 1/t_c, per metre.
    ``bounce`` (the natural model only): the body's rise from its lowest point in stance to its
    peak in flight, per metre (Cavagna et al. 1988, J Physiol 399:81–92).
    ``fold`` (the natural model only): √(g·l) · ∫ (τ_p/τ_p,max)³ dt per metre over both knees,
    the cubed passive moment of the knee's flexion, τ_p ∝ exp(θ_k/:data:`FOLD_SCALE`) (Riener &
    Edrich 1999), relative to its value at the knee's range of motion
    (:data:`runner_usd.model.simulate.KNEE_RANGE`): deep folds of the swing knee cost.
    ``total``: Σ weight · term with :data:`SWING_WEIGHT`, :data:`FORCE_WEIGHT`,
    :data:`KNEE_WEIGHT`, :data:`SUPPORT_WEIGHT` (:data:`NATURAL_WEIGHTS` on the natural model,
    where the swing is weighted by the swinging legs' inertia share too).
    Lengths are in units of l and times of √(l/g), so one set of weights serves every body
    and speed (Froude scaling).
    """
    P, M, stance = phase_views(sim)
    B = sim.size
    g = sim.genes
    l, xdot = g[:, G.INDEX["leg_length"]], g[:, G.INDEX["speed"]]
    st = sim.steps
    dist = sim.distance
    f = st.num_steps / (2.0 * st.duration)  # strides per second
    swing = (f * np.sqrt(l / _G)) ** 4 * np.sqrt(_G * l) / xdot
    if variant.natural():
        # a folded leg is cheaper to swing: the cost scales with its inertia about the hip,
        # the lifted leg's in stance and both legs' in flight
        fold = sim.node_fold.reshape(B, 2, P, M)
        on = np.zeros((P, 2))
        on[~stance] = 0.5
        on[np.flatnonzero(stance), 1 - (np.flatnonzero(stance) // 2) % 2] = 1.0
        share = np.einsum("bkpm,pk,bpm->b", fold, on, sim.node_dt.reshape(B, P, M))
        swing = swing * share / np.maximum(np.sum(sim.node_dt, axis=1), 1e-12)
    unit = np.sqrt(_G * l) / dist
    cubes = np.empty((2, B))  # ∫ (F/mg)³ dt and ∫ (F/mg · arm)³ dt over stance, s
    on = np.flatnonzero(stance)  # the stance phases

    def part(sl):  # row blocks on threads (numpy lets go of the GIL): each row on its own
        b = sl.stop - sl.start
        F = np.maximum(1.0 + sim.node_vacc[sl].reshape(b, P, M)[:, stance] / _G, 0.0)  # BW
        dt = sim.node_dt[sl].reshape(b, P, M)[:, stance]
        # the supporting knee: step p // 2 stands on leg (p // 2) % 2
        knee = sim.node_knees[sl].reshape(b, 2, P, M)[:, (on // 2) % 2, on]
        arm = np.sin(0.5 * knee) / np.sin(0.5 * KNEE_REFERENCE)
        cubes[0, sl] = np.sum((F ** 3 * dt).reshape(b, -1), axis=1)
        cubes[1, sl] = np.sum(((F * arm) ** 3 * dt).reshape(b, -1), axis=1)

    kernels.parallel(part, kernels.chunks(B))
    force, knee = unit * cubes[0], unit * cubes[1]
    support = l * np.mean(1.0 / np.maximum(st.ts, 1e-9), axis=1) / xdot
    out = {"swing": swing, "force": force, "knee": knee, "support": support}
    if variant.natural():
        out["bounce"] = _bounce(st, dist)
        out["fold"] = unit * _fold(sim)
        w = NATURAL_WEIGHTS
        out["total"] = (w[0] * swing + w[1] * force + w[2] * knee + w[3] * support
                        + w[4] * out["bounce"] + w[5] * out["fold"])
    else:
        w = (SWING_WEIGHT, FORCE_WEIGHT, KNEE_WEIGHT, SUPPORT_WEIGHT)
        out["total"] = w[0] * swing + w[1] * force + w[2] * knee + w[3] * support
    return out


def _fold(sim):
    """∫ (τ_p(θ_k)/τ_p(KNEE_RANGE))³ dt over both knees, s, (B,): the cubed passive moment
    τ_p ∝ exp(θ_k/:data:`FOLD_SCALE`) of each knee's flexion θ_k at the nodes
    (``node_knees``), relative to its value at the knee's range of motion
    (:data:`runner_usd.model.simulate.KNEE_RANGE`)."""
    out = np.empty(sim.size)

    def part(sl):  # row blocks on threads, as metabolic's
        rel = np.exp(3.0 * (sim.node_knees[sl] - KNEE_RANGE) / FOLD_SCALE)  # (b, 2, P·M)
        out[sl] = np.sum(rel * sim.node_dt[sl, None, :], axis=(1, 2))

    kernels.parallel(part, kernels.chunks(sim.size))
    return out


def _bounce(st, dist):
    """The body's rise from its lowest point in stance to its peak in flight, per metre, (B,).

    The low point from the stance sample nearest it, y − v²/(2a) (smooth in the genes; the
    vertex lies within a sample of it, and there is none where the low point is an end of the
    stance), over the samples inside the stance only (those past takeoff depend on the batch's
    longest stance).
    """
    inside = np.arange(st.y.shape[-1]) * st.h <= st.ts[..., None]
    k = np.argmin(np.where(inside, st.y, np.inf), axis=-1)[..., None]
    y, v, a = (np.take_along_axis(x, k, axis=-1)[..., 0] for x in (st.y, st.v, st.a))
    low = y - np.where(a > 0, np.minimum(v * v / (2 * np.maximum(a, 1e-9)), np.abs(v) * st.h), 0)
    peak = np.maximum(st.y_to + np.maximum(st.v_to, 0.0) ** 2 / (2 * _G), st.y[..., 0])
    return (np.max(peak, axis=1) - np.min(low, axis=1)) * st.num_steps / dist


def eval_eq15(gamma_, effort_):
    """eval(γ, E_r) = 1 − 1/(2(1+γ)) − 1/(2(1+E_r)) (eq 15)."""
    return 1.0 - 0.5 / (1.0 + gamma_) - 0.5 / (1.0 + effort_)


def eval_beta(gamma_, effort_, beta, reference=None, angular=None, metabolic_=None):
    """eval(γ, E) of eq 16 for β > 0.

    Without ``reference``, eq 16 as printed: E = (β/(1−β) − E_r)². With ``reference``, the
    β = 0 run of the same speed and body (a mapping: its ``effort`` E_r,0 and ``angular``
    E_θ,0), β aims at the extra joint-acceleration effort, in units of the most economical
    run's whole effort, while the metabolic part stays as small as it can:

        x = (E_θ − E_θ,0) / E_r,0,   E = (β/(1−β) − x)² + E_m / E_r,0

    (departure, see the module docstring): β = 0.2 asks for 25 % of E_r,0 more effort of the
    limbs and trunk, β = 0.7 for 233 %, at every speed; E_m ranks the genes that reach it. On
    the natural model x is the whole effort's excess in units of the economical run's limb
    effort, x = (E_r − E_r,0) / E_θ,0: β = 0.2 asks for a quarter of E_θ,0 more effort, and
    E_m's charge sends it where it costs least.

    Parameters
    ----------
    gamma_, effort_ : arrays
        γ and E_r (= E_θ + E_m).
    beta : float, 0 ≤ β < 1
    reference : mapping with ``effort`` and ``angular`` (floats), optional
    angular, metabolic_ : arrays, optional
        E_θ and E_m (needed with ``reference``).

    Returns
    -------
    eval, E : arrays
    """
    beta = check_beta(beta)
    t = beta / (1.0 - beta)
    if reference is None:
        E = (t - np.asarray(effort_)) ** 2
    else:
        e0, a0 = float(reference["effort"]), float(reference["angular"])
        if variant.natural() and a0 > 0:  # the whole excess, in the limbs' own unit
            x = (np.asarray(effort_) - e0) / a0
        else:
            x = (np.asarray(angular) - a0) / e0
        E = (t - x) ** 2 + np.asarray(metabolic_) / e0
    return eval_eq15(gamma_, E), E


def eval_any(gamma_, effort_, beta, reference=None, angular=None, metabolic_=None):
    """Eq 15 at β = 0, eq 16 otherwise: the one place eval is computed. Returns eval, E."""
    if float(beta) == 0.0:
        return eval_eq15(gamma_, effort_), np.asarray(effort_, dtype=np.float64)
    return eval_beta(gamma_, effort_, beta, reference, angular, metabolic_)


def score(sim, beta: float = 0.0, reference=None) -> Scores:
    """Scores of a :class:`runner_usd.model.Simulation` (eq 14–16 with the metabolic terms).

    ``reference``: the β = 0 run's ``effort`` and ``angular`` (β > 0 aims above it, see
    :func:`eval_beta`); None scores eq 16 as printed.
    """
    beta = check_beta(beta)
    g = gamma(sim.switch_rates, sim.steps.h, sim.genes[:, G.INDEX["leg_length"]])
    a = angular_effort(sim)
    m = metabolic(sim)["total"]
    e = a + m
    ev, E = eval_any(g, e, beta, reference, a, m)
    ok = sim.feasible & np.isfinite(ev)
    inf = np.full(len(ok), np.inf)
    return Scores(eval=np.where(ok, ev, 1.0), gamma=np.where(ok, g, inf),
                  effort=np.where(ok, e, inf), angular=np.where(ok, a, inf),
                  metabolic=np.where(ok, m, inf), energy=np.where(ok, E, inf), feasible=ok,
                  reason=np.where(ok | (sim.reason != 0), sim.reason, 6))


def evaluate(genes, beta: float = 0.0, character=None, h: float | None = None,
             reference=None) -> Scores:
    """Simulate and score a population: the function the genetic algorithm calls.

    Parameters
    ----------
    genes : (B, G) float64
    beta : float, 0 ≤ β < 1
    character : Character, optional
    h : float, optional
        Integration step of eq 2, s.
    reference : mapping, optional
        The β = 0 run's ``effort`` and ``angular``; β > 0 then aims above it
        (:func:`eval_beta`).

    Returns
    -------
    Scores
    """
    beta = check_beta(beta)
    sim = simulate(genes, character=character, h=DEFAULT_H if h is None else h, grids=False)
    return score(sim, beta, reference)
