"""The planar spring hopper of §3.1: standing phase (eq 2), flight (eq 3, 4) and the step map.

Coordinates are the hopper's plane: x forward, y up, measured from the FOOT point (the ankle).
Everything is batched: parameters are arrays that broadcast together (a population ``(B,)``, or
``(B, M)`` when several candidate touchdown velocities are tried at once).

A *step* starts at touchdown with the leg at rest length l and angle θ₀ (eq 1), compresses and
rebounds on the foot (eq 2) until the leg is longer than its rest length again, then flies
ballistically (eq 3) for the jump time T (eq 4) until the hip is back at the touchdown height
l·cos θ₀. The paper's foot is a fixed point with a constant rest length; the model's rolls and
pushes off (:mod:`runner_usd.model.foot`; ``cop``, ``push`` and ``ramp`` of :func:`stance`,
which default to the paper's).
Because ẋ is held constant (§3.1.1) the step map v_td → v_td' does not conserve vertical energy;
a steady run is a fixed point of it (:func:`steady_touchdown_velocity`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..constants import STANDARD_GRAVITY
from . import kernels

__all__ = ["GRAVITY", "Stance", "stance", "jump_time", "step_map", "steady_touchdown_velocity",
           "REASON_OK", "REASON_HIP_GROUND", "REASON_NO_FLIGHT", "REASON_NO_CYCLE"]

GRAVITY = -STANDARD_GRAVITY  # m/s², signed along +y (errata: eq 2–4 need g < 0)

# Infeasibility codes shared with the rest of the model (see runner_usd.model.REASONS).
REASON_OK = 0
REASON_HIP_GROUND = 1  # the hip reached the ground during stance
REASON_NO_FLIGHT = 2  # eq 4 has no positive real jump time
REASON_NO_CYCLE = 3  # no touchdown velocity repeats itself (no steady run)

# The fixed-point search stops once the bracket around the steady touchdown velocity is this
# small relative to it: far below anything the kinematics or the scores resolve.
REL_TOL = 1e-13  # 1
# A touchdown velocity is steady when the step map returns it within this: far below anything
# the kinematics resolve (over a flight, 1e-7 m), far above the search's own residual (about
# 1e-13 m/s). A sign change of step(v) − v across a jump of the step map closes on the jump
# with a residual of its size, and is no steady run.
FIX_TOL = 1e-6  # m/s


@dataclass
class Stance:
    """One standing phase per element of a batch (all arrays broadcast to shape S).

    Attributes
    ----------
    y : (*S, K) float64
        Hip height at t = k·h from touchdown, m (samples past ``n + 2`` are padding).
    v : (*S, K) float64
        Hip vertical velocity at the samples (central differences), m/s.
    a : (*S, K) float64
        Hip vertical acceleration at the samples (second differences: eq 2's own), m/s².
    n : (*S,) int
        Index of the last sample with the leg compressed (d ≤ l).
    duration : (*S,) float64
        Time from touchdown to takeoff (d = l), s; interpolated between samples n and n+1.
    y_takeoff, v_takeoff : (*S,) float64
        Hip height (m) and vertical velocity (m/s) at takeoff.
    x_takeoff : (*S,) float64
        Hip x relative to the centre of pressure at takeoff, m (negative: it is ahead).
    reason : (*S,) int
        REASON_OK or REASON_HIP_GROUND.
    """

    y: np.ndarray
    v: np.ndarray
    a: np.ndarray
    n: np.ndarray
    duration: np.ndarray
    y_takeoff: np.ndarray
    v_takeoff: np.ndarray
    x_takeoff: np.ndarray
    reason: np.ndarray


def stance(l, xdot, kappa, m, theta0, v_td, h, keep_samples=True, cop=0.0, push=0.0,
           ramp=1.0, start=0.0) -> Stance:
    """Simulate standing phases by eq 2, from touchdown (eq 1) to takeoff, all at once.

    Parameters
    ----------
    l, xdot, kappa, m, theta0 : array-like, broadcastable
        Leg length (m), horizontal speed (m/s), spring constant (N/m), mass (kg), landing
        angle (rad).
    v_td : array-like
        Vertical hip velocity at touchdown, m/s (negative: landing).
    h : float
        Integration step, s.
    keep_samples : bool
        Keep the sampled trajectory (needed for kinematics; the fixed-point search does not).
    cop, push, ramp, start : array-like, broadcastable
        The rolling foot (:mod:`runner_usd.model.foot`): the centre of pressure moves forward
        at cop·ẋ (1), and the rest length grows by push (1, a gain) times the leg's peak
        shortening so far (l − d), complete when the hip is ramp (m) past it, from
        where the hip was start × its touchdown place (1). The defaults, 0, 0, 1 and 0, are
        eq 2 as printed: a fixed foot and a constant rest length. x is measured from the
        moving centre of pressure.

    Returns
    -------
    Stance
    """
    l, xdot, kappa, m, theta0, v_td, cop, push, ramp, start = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (l, xdot, kappa, m, theta0, v_td, cop,
                                                     push, ramp, start)))
    shape = l.shape
    # The hip passes the centre of pressure and the leg lengthens past its rest no later than
    # x = l·(1 + push) (the push-off adds push times a compression under l; the hip moves over
    # the centre of pressure at (1 − cop)·ẋ).
    max_steps = int(np.ceil(np.max(l * (1 + np.sin(theta0) + push)
                                   / (xdot * (1.0 - cop) * h)))) + 3
    k_over_m = kappa / m
    # eq 1: HIP₀ = (−l sin θ₀, l cos θ₀), FOOT₀ = (0, 0); the touchdown velocity seeds the
    # two-step recursion of eq 2: y_t = g h² + κ(l − d) h² cos θ / m + 2 y_{t−h} − y_{t−2h},
    # where the spring only pushes (a leg longer than l is off the ground and cannot pull the
    # hip down), until d > l. The crossing d = l between samples n and n+1 is found on the
    # quintic Hermite through them (the heights, central-difference velocities and eq 2's
    # accelerations at both samples; the one runner_usd.model.steps interpolates the stance
    # with): a linear guess, then Newton. It is continuous in v_td, so the fixed-point search
    # sees a continuous step map, and accurate to far below h, so takeoff and flight do not
    # wobble as the crossing slides past samples. The loop is compiled (kernels.stance).
    flat = [np.ascontiguousarray(a.ravel()) for a in (l, xdot, k_over_m, theta0, v_td)]
    foot = [np.ascontiguousarray(a.ravel()) for a in (cop, push, ramp, start)]
    parts = kernels.chunks(len(flat[0]))
    res = kernels.parallel(lambda sl: kernels.stance(*(a[sl] for a in flat), float(h), max_steps,
                                                     float(GRAVITY), *(a[sl] for a in foot)),
                           parts)
    reason, n = (np.concatenate([r[c] for r in res]).reshape(shape) for c in (0, 2))
    takeoff = np.concatenate([r[1] for r in res])
    duration, y_to, v_to, x_to = (takeoff[:, c].reshape(shape) for c in range(4))
    n_safe = n
    if keep_samples:  # the batch's loop: until its last individual takes off
        K = max(r[3] for r in res) + 3
        samples = np.concatenate(kernels.parallel(
            lambda sl: kernels.stance_samples(*(a[sl] for a in flat), float(h), float(GRAVITY),
                                              K, *(a[sl] for a in foot)), parts))

    if keep_samples:
        Yp = samples.reshape(shape + (samples.shape[1],))
        Y = Yp[..., 1:]  # drop sample -1
        V = np.empty_like(Y)
        V[..., :-1] = (Yp[..., 2:] - Yp[..., :-2]) / (2 * h)
        V[..., -1] = V[..., -2]
        A = np.empty_like(Y)
        A[..., :-1] = (Yp[..., 2:] - 2 * Yp[..., 1:-1] + Yp[..., :-2]) / (h * h)
        A[..., -1] = A[..., -2]
    else:
        Y = V = A = np.zeros(shape + (0,))
    bad = reason != REASON_OK
    return Stance(y=Y, v=V, a=A, n=np.where(bad, 0, n_safe), duration=np.where(bad, 0.0, duration),
                  y_takeoff=np.where(bad, 0.0, y_to), v_takeoff=np.where(bad, 0.0, v_to),
                  x_takeoff=np.where(bad, 0.0, x_to), reason=reason)


def quintic(f, h, y0, v0, a0, y1, v1, a1):
    """Height and its rate at fraction f of a step on the quintic Hermite through two samples.

    Parameters
    ----------
    f : array, in [0, 1]
        Fraction of the step h (s) from sample 0.
    y0, v0, a0, y1, v1, a1 : arrays
        Height (m), rate (m/s) and acceleration (m/s²) at the two samples.

    Returns
    -------
    y, dy : arrays, m and m/s
    """
    return kernels.quintic(f, float(h), y0, v0, a0, y1, v1, a1)  # compiled, fused


def jump_time(y0, v0, y_f):
    """Flight time T of eq 4, batched.

    T = (−ẏ₀ − √(ẏ₀² + 2·g·c)) / g with c = y_f − y₀ (g < 0): the later root of
    y₀ + ẏ₀ t + g t²/2 = y_f.

    Returns
    -------
    T : ndarray, s
        NaN where there is no positive real root.
    ok : ndarray of bool
    """
    y0, v0, y_f = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (y0, v0, y_f)))
    disc = v0 * v0 + 2 * GRAVITY * (y_f - y0)
    ok = disc >= 0
    T = np.where(ok, (-v0 - np.sqrt(np.where(ok, disc, 0.0))) / GRAVITY, np.nan)
    ok &= T > 0
    return np.where(ok, T, np.nan), ok


def step_map(l, xdot, kappa, m, theta0, v_td, h, cop=0.0, push=0.0, ramp=1.0, start=0.0):
    """The touchdown velocity of the next step for touchdown velocity ``v_td`` (eq 2–4);
    ``cop``, ``push``, ``ramp``, ``start``: the rolling foot, as in :func:`stance`.

    Returns
    -------
    v_next : ndarray, m/s
        NaN where the step fails.
    reason : ndarray of int
    """
    st = stance(l, xdot, kappa, m, theta0, v_td, h, False, cop, push, ramp, start)
    y_f = np.asarray(l) * np.cos(theta0)
    T, ok = jump_time(st.y_takeoff, st.v_takeoff, y_f)
    reason = np.where(st.reason != REASON_OK, st.reason,
                      np.where(ok, REASON_OK, REASON_NO_FLIGHT))
    v_next = np.where(reason == REASON_OK, st.v_takeoff + GRAVITY * T, np.nan)
    return v_next, reason


def steady_touchdown_velocity(l, xdot, kappa, m, theta0, h, grid=24, iters=24, cop=0.0,
                              push=0.0, ramp=1.0, start=0.0):
    """The touchdown velocity that the step map returns unchanged (a steady run), batched.

    Scans v_td on a geometric grid from −0.01 m/s to about three times the free-fall speed
    from leg height, takes the first sign change of f(v) = step(v) − v (the lowest steady
    hop) and refines it by regula falsi. The step map is continuous in v because the takeoff is
    interpolated between integration samples and the push-off follows a running maximum of the
    leg's shortening (:mod:`runner_usd.model.foot`); should a bracket still close on a jump
    (|f| > :data:`FIX_TOL` there), it is no steady run and the scan goes on to the next sign
    change.

    Parameters
    ----------
    l, xdot, kappa, m, theta0 : (B,) float64
    h : float
        Integration step of eq 2, s.
    cop, push, ramp, start : (B,) float64 or float
        The rolling foot, as in :func:`stance`.

    Returns
    -------
    v : (B,) float64
        Steady touchdown velocity, m/s (NaN where none).
    reason : (B,) int
        REASON_OK, REASON_NO_CYCLE, or the failure of the steps tried.
    """
    l, xdot, kappa, m, theta0 = (np.asarray(a, dtype=np.float64) for a in
                                 (l, xdot, kappa, m, theta0))
    cop, push, ramp, start = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                                   for a in (cop, push, ramp, start)), l)[:4]
    vmax = 3.0 * np.sqrt(2 * -GRAVITY * l) + 1.0
    frac = np.geomspace(0.01, 1.0, grid)
    cand = np.ascontiguousarray(-(frac[None, :] * vmax[:, None]))  # (B, M), small |v| to large
    # Each individual's scan stops at its first sign change that holds a root, and its
    # Illinois regula falsi runs until its bracket has closed to REL_TOL of v (or for ``iters``
    # rounds): when to stop depends on the individual alone, so a gene's result does not depend
    # on the rest of its batch. Compiled (kernels.steady_search), with the numbers of the
    # batched numpy scan.
    cop, push, ramp, start = (np.ascontiguousarray(a) for a in (cop, push, ramp, start))
    flat = [np.ascontiguousarray(a) for a in (l, xdot, kappa / m, theta0, l * np.cos(theta0))]
    # eq 2's loop bound, as stance's (the hip is past the foot and the leg past its rest)
    max_steps = (np.ceil(l * (1 + np.sin(theta0) + push) / (xdot * (1.0 - cop) * h))
                 .astype(np.int64) + 3)
    v = np.empty(len(l))
    reason = np.empty(len(l), dtype=np.int64)
    kernels.parallel(lambda sl: kernels.steady_search(
        *(a[sl] for a in flat), max_steps[sl], cand[sl], float(h), float(GRAVITY),
        *(a[sl] for a in (cop, push, ramp, start)), int(iters), float(REL_TOL),
        float(FIX_TOL), v[sl],
        reason[sl]), kernels.chunks(len(l)))
    return v, reason
