"""Variation and selection operators on the unit box, batched over the population.

Every operator draws a fixed number of random values from the generator it is given (whatever the
data), so a run is a pure function of its seed. Arrays are ``(P, n)`` float64 in ``[0, 1]``.

The choices are the standard ones for bounded real-coded GAs (Deb & Agrawal 1995; Deb 2002, the
NSGA-II reference code): simulated binary crossover (SBX) and polynomial mutation, both in their
bounded forms so that children never leave the box, and tournament selection on rank. Beside
them, a Gaussian mutation whose step is the population's own spread per gene: its steps shrink
as the population converges (as an evolution strategy's do), which gives the final digits that
fixed-size polynomial steps do not reach.
"""

from __future__ import annotations

import numpy as np

__all__ = ["latin_hypercube", "tournament", "sbx", "polynomial_mutation", "gaussian_mutation"]


def latin_hypercube(rng: np.random.Generator, count: int, n: int) -> np.ndarray:
    """A Latin hypercube sample of the unit box: each gene's range cut into ``count`` strata.

    Returns
    -------
    (count, n) float64
        Better coverage than i.i.d. uniform points for the first generation.
    """
    strata = rng.permuted(np.tile(np.arange(count), (n, 1)), axis=1).T  # (count, n)
    return (strata + rng.random((count, n))) / count


def tournament(rng: np.random.Generator, pool: int, count: int, size: int) -> np.ndarray:
    """Indices of ``count`` tournament winners from a pool sorted best first.

    Parameters
    ----------
    pool : int
        Pool size; index 0 is the best (the survival order), so a tournament's winner is the
        smallest index drawn.
    count, size : int
        Number of winners and tournament size.

    Returns
    -------
    (count,) int
    """
    return rng.integers(0, pool, size=(count, size)).min(axis=1)


def _sbx_betaq(rand: np.ndarray, beta: np.ndarray, eta: float) -> np.ndarray:
    # Bounded SBX spread factor (Deb & Agrawal 1995, as in the NSGA-II C code).
    alpha = 2.0 - beta ** -(eta + 1.0)
    ra = rand * alpha
    inv = 1.0 / (eta + 1.0)
    low = np.power(np.maximum(ra, 0.0), inv)
    high = np.power(1.0 / np.maximum(2.0 - ra, 1e-300), inv)
    return np.where(rand <= 1.0 / alpha, low, high)


def sbx(rng: np.random.Generator, p1: np.ndarray, p2: np.ndarray, eta: float,
        rate: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounded simulated binary crossover on pairs of parents.

    Parameters
    ----------
    p1, p2 : (P, n) float64 in [0, 1]
        Paired parents.
    eta : float
        Distribution index (15 is customary; larger keeps children nearer their parents).
    rate : float
        Probability that a pair is recombined at all; each gene of a recombined pair is then
        recombined with probability 1/2.

    Returns
    -------
    c1, c2 : (P, n) float64 in [0, 1]
    """
    P, n = p1.shape
    pair = rng.random((P, 1)) < rate
    gene = rng.random((P, n)) < 0.5
    rand = rng.random((P, n))
    swap = rng.random((P, n)) < 0.5
    y1, y2 = np.minimum(p1, p2), np.maximum(p1, p2)
    diff = y2 - y1
    do = pair & gene & (diff > 1e-14)
    d = np.where(do, diff, 1.0)
    b1 = _sbx_betaq(rand, 1.0 + 2.0 * y1 / d, eta)
    b2 = _sbx_betaq(rand, 1.0 + 2.0 * (1.0 - y2) / d, eta)
    c1 = np.clip(0.5 * ((y1 + y2) - b1 * d), 0.0, 1.0)
    c2 = np.clip(0.5 * ((y1 + y2) + b2 * d), 0.0, 1.0)
    c1, c2 = np.where(swap, c2, c1), np.where(swap, c1, c2)
    return np.where(do, c1, p1), np.where(do, c2, p2)


def polynomial_mutation(rng: np.random.Generator, x: np.ndarray, eta: float,
                        rate: float) -> np.ndarray:
    """Bounded polynomial mutation (Deb 2002).

    Parameters
    ----------
    x : (P, n) float64 in [0, 1]
    eta : float
        Distribution index (20 is customary: most steps are a few percent of the range).
    rate : float
        Per-gene mutation probability.

    Returns
    -------
    (P, n) float64 in [0, 1]
    """
    mutate = rng.random(x.shape) < rate
    r = rng.random(x.shape)
    inv = 1.0 / (eta + 1.0)
    lower = r < 0.5
    xy = np.where(lower, 1.0 - x, x)  # 1 - room left towards the bound the step goes to
    val = np.where(lower, 2.0 * r + (1.0 - 2.0 * r) * xy ** (eta + 1.0),
                   2.0 * (1.0 - r) + 2.0 * (r - 0.5) * xy ** (eta + 1.0))
    dq = np.where(lower, val ** inv - 1.0, 1.0 - val ** inv)
    return np.where(mutate, np.clip(x + dq, 0.0, 1.0), x)


def gaussian_mutation(rng: np.random.Generator, x: np.ndarray, sigma: np.ndarray,
                      rate: float) -> np.ndarray:
    """Gaussian steps of per-gene size ``sigma``, clipped to the box.

    Parameters
    ----------
    x : (P, n) float64 in [0, 1]
    sigma : (n,) float64
        Step size per gene (the parents' standard deviation, so it adapts to convergence).
    rate : float
        Per-gene mutation probability.

    Returns
    -------
    (P, n) float64 in [0, 1]
    """
    mutate = rng.random(x.shape) < rate
    step = rng.standard_normal(x.shape) * sigma
    return np.where(mutate, np.clip(x + step, 0.0, 1.0), x)


def model_sample(rng: np.random.Generator, parents: np.ndarray, count: int) -> np.ndarray:
    """Children sampled from a Gaussian fitted to the best parents (estimation of distribution).

    The mean and covariance are rank-weighted over the best half of ``parents`` with the
    weights of CMA-ES's rank-μ update (w_i ∝ ln(μ + ½) − ln i), so the samples follow the
    correlations between genes that coordinate-wise mutation misses (e.g. stiffness against
    landing angle). Samples are reflected into the box. The draw is ``count × n`` normals
    whatever the parents, so the generator's stream does not depend on the data.

    Parameters
    ----------
    parents : (K, n) float64 in [0, 1]
        Feasible parents, best first (K >= 4 for a model; fewer returns uniform samples).
    count : int

    Returns
    -------
    (count, n) float64 in [0, 1]
    """
    n = parents.shape[1]
    z = rng.standard_normal((count, n))
    u = rng.random((count, n))
    K = len(parents)
    if K < 4:
        return u
    mu = K // 2
    w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
    w /= w.sum()
    best = parents[:mu]
    mean = w @ best
    d = best - mean
    cov = (d * w[:, None]).T @ d + 1e-12 * np.eye(n)  # ridge: copies make it singular
    y = mean + z @ np.linalg.cholesky(cov).T
    y = 1.0 - np.abs(1.0 - np.abs(y))  # reflect at 0 and 1
    return np.clip(y, 0.0, 1.0)
