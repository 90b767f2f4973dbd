"""Pareto fronts over (γ, E_r): non-dominated sorting, crowding, and picking a gene for any β.

The multi-objective mode goes beyond the paper: instead of evolving again for every β, it evolves
one front of trade-offs between smoothness γ and effort E_r (eq 14) and picks the gene that
minimises eq 16 for the β asked for.

Departure from a plain min-min front, and why: eq 16 rewards E_r *near* the target β/(1-β), not
the least E_r. A front that minimises both γ and E_r keeps only genes that serve β = 0 when
smoothness does not cost effort. The front here is two-sided: the non-dominated genes of
(γ, E_r) together with those of (γ, -E_r), the latter with E_r capped at the target of the largest
β served (efforts beyond it are all equally brisk). For a trade-off curve "least γ at each effort"
that falls and then rises (or is monotone), the two sides together are the whole curve, so every
β in ``[0, beta_max]`` finds its best gene on it.
"""

from __future__ import annotations

import numpy as np

from ..fitness import eval_any

__all__ = ["eval_beta", "target_effort", "nondominated_rank", "crowding_distance",
           "two_sided_rank", "pick"]


def target_effort(beta) -> np.ndarray:
    """The excess over the least E_r that eq 16 aims at, β/(1-β) (dimensionless)."""
    beta = np.asarray(beta, dtype=np.float64)
    return beta / (1.0 - beta)


def eval_beta(gamma, effort, beta, reference=None) -> np.ndarray:
    """Eq 15 / 16 over a front, by :func:`runner_usd.fitness.eval_any` (the one definition).

    Parameters
    ----------
    gamma, effort : (K,) float64
        γ and E_r of eq 14 (both >= 0).
    beta : float
        0 <= β < 1. At β = 0 this is eq 15 (E = E_r), the convention of
        :func:`runner_usd.fitness.score`, so that a pick at β = 0 agrees with evolving at β = 0.
    reference : float, optional
        The least E_r that β's excess is measured from; None: eq 16 as printed (the front's
        mode, whose fitness functions may have a least effort of 0, where an excess is
        undefined).

    Returns
    -------
    (K,) float64 in [0, 1)
    """
    gamma = np.asarray(gamma, dtype=np.float64)
    effort = np.asarray(effort, dtype=np.float64)
    return eval_any(gamma, effort, beta, reference)[0]


def nondominated_rank(f: np.ndarray) -> np.ndarray:
    """Front index of each point under minimisation (NSGA-II's fast non-dominated sort).

    Parameters
    ----------
    f : (N, M) float64
        Objectives, all minimised; rows with a non-finite value share the last front.

    Returns
    -------
    (N,) int
        0 for the non-dominated points, 1 for those dominated only by front 0, and so on.
    """
    f = np.asarray(f, dtype=np.float64)
    N = len(f)
    ok = np.all(np.isfinite(f), axis=1)
    le = np.all(f[:, None, :] <= f[None, :, :], axis=2)
    lt = np.any(f[:, None, :] < f[None, :, :], axis=2)
    dom = le & lt & ok[:, None] & ok[None, :]  # dom[i, j]: i dominates j
    count = dom.sum(axis=0)
    rank = np.full(N, -1, dtype=int)
    remaining = ok.copy()
    r = 0
    while remaining.any():  # one pass per front, not per point
        front = remaining & (count == 0)
        rank[front] = r
        remaining &= ~front
        count = count - dom[front].sum(axis=0)
        r += 1
    rank[~ok] = r
    return rank


def crowding_distance(f: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """NSGA-II crowding distance within each front.

    Parameters
    ----------
    f : (N, M) float64
    rank : (N,) int

    Returns
    -------
    (N,) float64
        Sum over objectives of the normalised gap between a point's neighbours on its front;
        +inf at each front's extremes (they are kept first).
    """
    f = np.asarray(f, dtype=np.float64)
    N, M = f.shape
    dist = np.zeros(N)
    for r in np.unique(rank):  # loop over fronts and objectives only
        idx = np.flatnonzero(rank == r)
        if len(idx) <= 2:
            dist[idx] = np.inf
            continue
        for m in range(M):
            v = f[idx, m]
            if not np.all(np.isfinite(v)):
                continue
            order = np.argsort(v, kind="stable")
            sv = v[order]
            span = sv[-1] - sv[0]
            gap = np.zeros(len(idx))
            gap[1:-1] = (sv[2:] - sv[:-2]) / span if span > 0 else 0.0
            gap[0] = gap[-1] = np.inf
            dist[idx[order]] += gap
    return dist


def two_sided_rank(gamma: np.ndarray, effort: np.ndarray, effort_cap: float) -> np.ndarray:
    """Front index on the two-sided front over (γ, E_r) (see the module's note).

    Parameters
    ----------
    gamma, effort : (N,) float64
        Non-finite for infeasible points (they rank last).
    effort_cap : float
        E_r beyond this counts as equal on the brisk side (the target of the largest β served).

    Returns
    -------
    (N,) int
        The better of the point's ranks under (γ, E_r) and under (γ, -min(E_r, cap)).
    """
    low = nondominated_rank(np.stack([gamma, effort], axis=1))
    high = nondominated_rank(np.stack([gamma, -np.minimum(effort, effort_cap)], axis=1))
    return np.minimum(low, high)


def pick(gamma, effort, beta: float) -> int:
    """Index of the point of a front that eq 16 prefers for ``beta`` (first one on ties)."""
    e = eval_beta(gamma, effort, beta)
    if e.size == 0 or not np.isfinite(e).any():
        raise ValueError("no feasible point to pick from")
    return int(np.nanargmin(np.where(np.isfinite(e), e, np.nan)))
