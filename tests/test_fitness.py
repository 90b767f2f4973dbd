"""Scores (eq 14-16) of an individual do not depend on the batch it is scored in.

The GA compares evals bit for bit, and a Dask map scores a generation in chunks, so an
individual's γ, E_r and eval must be the same in any batch (padding, neighbours, order).
"""

from __future__ import annotations

import numpy as np
import pytest

from runner_usd import genes as G
from runner_usd import variant
from runner_usd.fitness import evaluate


def _same(a, b):
    return np.all((a == b) | (np.isinf(a) & np.isinf(b)))


# Springs (N/m) and landing angles (rad) around each model's default gene with steady cycles of
# many lengths, some infeasible.
_SAMPLED = {variant.PAPER: ((5e3, 2e5), (0.15, 0.6)), variant.NATURAL: ((5e3, 4e4), (0.1, 0.45))}


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)
def test_scores_are_bit_identical_whatever_the_batch(model):
    rng = np.random.default_rng(4)
    (k0, k1), (t0, t1) = _SAMPLED[model]
    X = np.repeat(G.default_gene()[None], 160, 0)
    X[:, G.INDEX["stiffness"]] = np.exp(rng.uniform(np.log(k0), np.log(k1), 160))
    X[:, G.INDEX["landing_angle"]] = rng.uniform(t0, t1, 160)
    X[:, G.INDEX["speed"]] = rng.uniform(2.0, 8.0, 160)
    full = evaluate(X, 0.2)
    assert full.feasible.sum() >= 10  # enough feasible individuals of varied cycle lengths
    few = np.flatnonzero(full.feasible)[:5]
    for idx in (np.arange(0, len(X), 3), np.arange(len(X))[::-1], few):
        part = evaluate(X[idx], 0.2)
        for k in ("eval", "gamma", "effort"):
            assert _same(getattr(part, k), getattr(full, k)[idx]), k


def test_cadences_outside_the_human_range_are_eliminated_as_not_running(paper_model):
    """A steady cycle longer than MAX_CYCLE_PERIOD (cadence < 100 steps/min: bounding) or
    shorter than MIN_CYCLE_PERIOD (> 300 steps/min: vibrating) is not a run."""
    from runner_usd.model import MAX_CYCLE_PERIOD, MIN_CYCLE_PERIOD, REASONS, simulate

    rng = np.random.default_rng(7)
    X = np.repeat(G.default_gene()[None], 300, 0)
    X[:, G.INDEX["stiffness"]] = np.exp(rng.uniform(np.log(2e3), np.log(2e5), 300))
    X[:, G.INDEX["landing_angle"]] = rng.uniform(0.1, 0.8, 300)
    sim = simulate(X)
    code = REASONS.index("not_running")
    d = sim.steps.duration
    out = sim.reason == code
    assert (out & (d > MAX_CYCLE_PERIOD)).sum() >= 3  # the sample reaches bounding gaits ...
    assert (out & (d < MIN_CYCLE_PERIOD)).sum() >= 3  # ... and vibrating ones
    assert np.all((d[sim.feasible] <= MAX_CYCLE_PERIOD) & (d[sim.feasible] >= MIN_CYCLE_PERIOD))
    assert np.all((d[out] > MAX_CYCLE_PERIOD) | (d[out] < MIN_CYCLE_PERIOD))
    assert not evaluate(X[sim.reason == code], 0.0).feasible.any()


def test_effort_is_smooth_in_the_genes_not_aliased_to_the_grid(paper_model):
    """E_r along a fine line of genes changes smoothly: no jumps as switches cross grid points.

    Summed over the uniform simulation grid, E_r jumped by up to 15 % between genes 1e-6 apart
    (where a touchdown slid past a grid point); on the per-phase quadrature nodes it does not.
    """
    from runner_usd.model import simulate

    n = 81
    X = np.repeat(G.default_gene()[None], n, 0)
    k0 = X[0, G.INDEX["stiffness"]]
    X[:, G.INDEX["stiffness"]] = k0 * (1 + np.linspace(-0.03, 0.03, n))  # ±3 %
    s = evaluate(X, 0.0)
    assert s.feasible.all()
    sim = simulate(X)
    st = sim.steps
    switches = np.concatenate([st.t0, st.t0 + st.ts], axis=1) / sim.grid_h[:, None]
    assert np.abs(np.diff(np.floor(switches), axis=0)).sum() >= 20  # switches cross the grid
    e = s.effort
    step = np.diff(e)
    # Smooth: every step is small and the steps change slowly, without outliers (summed on the
    # uniform grid, single steps of E_r's angular part jumped by up to 15 %); the angular
    # part's steps are small as well.
    assert np.abs(step).max() < 1e-2 * e.mean()
    curv = np.abs(np.diff(step))
    assert curv.max() < 2 * np.median(curv) + 1e-6 * e.mean()
    a = s.angular
    assert np.abs(np.diff(a)).max() < 2e-3 * a.mean()


def test_gamma_is_bounded_smooth_and_ranks_near_ties(paper_model):
    """γ (eq 14, the bounded reading of fitness.gamma) is in [0, 1], smooth along a gene, and
    differs between genes of near-equal E_r, so eq 15 orders them by smoothness."""
    from runner_usd import genes as G
    from runner_usd.fitness import eval_eq15, evaluate

    n = 81
    X = np.repeat(G.default_gene()[None], n, 0)
    X[:, G.INDEX["swing_scale_y"]] = np.linspace(0.6, 1.4, n)  # a swing gene: E_r barely moves
    s = evaluate(X, 0.0)
    assert s.feasible.all()
    g = s.gamma
    assert np.all((g >= 0) & (g <= 1))
    assert np.abs(np.diff(g)).max() < 0.02 * g.mean()  # no jumps (the ratio form gave 1e4)
    assert np.ptp(g) > 0.01  # it varies
    # near-equal E_r, different γ: eq 15 follows γ
    e_span = np.ptp(s.effort) / s.effort.mean()
    ev = eval_eq15(g, s.effort)
    assert e_span < 0.05
    assert np.corrcoef(ev, g)[0, 1] > 0.9
