"""Property tests: over the whole gene box simulate returns finite arrays or flags infeasible;
near each model's default gene the runs it finds are whole human motions."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from runner_usd import genes as G
from runner_usd import variant
from runner_usd.fitness import score
from runner_usd.gait import metrics
from runner_usd.model import REASONS, simulate


def _gene():
    cols = []
    for g in G.GENES:
        if g.name == "alpha":  # the singular band is a ParameterError, tested elsewhere
            cols.append(st.one_of(st.floats(g.low, 0.5 - G.ALPHA_SINGULAR_BAND),
                                  st.floats(0.5 + G.ALPHA_SINGULAR_BAND, g.high)))
        else:
            cols.append(st.floats(g.low, g.high, allow_nan=False))
    return st.tuples(*cols)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_gene(), min_size=1, max_size=6))
def test_simulate_is_finite_or_flags_infeasible(rows):
    X = np.array(rows, dtype=np.float64)
    sim = simulate(X)
    sc = score(sim)
    assert sim.feasible.shape == (len(X),)
    assert set(sim.reason_names()) <= set(REASONS)
    for arr in (sim.angles, sim.Z, sim.X, sim.cm, sim.grid_t, sc.eval):
        assert np.all(np.isfinite(arr))
    f = sim.feasible
    assert np.all(np.isfinite(sc.gamma[f])) and np.all(np.isfinite(sc.effort[f]))
    assert np.all((sc.eval >= 0) & (sc.eval <= 1))
    for i in np.flatnonzero(f)[:1]:
        m = sim.motion(int(i), fps=24)
        for a in (m.root_translation, m.joint_rotations, m.feet, m.cm_current):
            assert np.all(np.isfinite(a))
        assert np.allclose(np.linalg.norm(m.joint_rotations, axis=-1), 1.0)


# Genes near each model's default gene (every free gene within ±5 % of it), drawn as the
# property below draws them: lists of 1-4 genes. Measured with 300 of hypothesis's own examples
# (edges and zeros too): on the paper's model 97 % of the examples have a gene that runs (94 %
# of their genes; 86 % of 400 uniform draws), on the natural model 74 % (57 % of their genes;
# 54 % of uniform draws: its default gene is the GA's optimum, on the edge of the foot going
# below the ground). So the property reaches the Motion in most examples on both models; the
# whole box above runs 1 % of its genes.
_NEAR = ("stiffness", "landing_angle", "alpha", "swing_scale_x", "swing_scale_y",
         "swing_start_x", "swing_start_y", "speed", "eta")


def _near(model, rel):
    """Genes of ``model`` around its default gene, each free gene scaled by 1 + ``rel``."""
    X = np.tile(G.default_gene(model), (len(rel), 1))
    X[:, [G.INDEX[n] for n in _NEAR]] *= 1.0 + np.asarray(rel)
    return X


@pytest.mark.parametrize("model", variant.NAMES)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(*[st.floats(-0.05, 0.05) for _ in _NEAR]), min_size=1, max_size=4))
def test_feasible_runs_are_whole_human_motions(model, rows):
    with variant.using(model):
        sim = simulate(_near(model, rows))
        sc = score(sim)
        for i in np.flatnonzero(sim.feasible):
            m = sim.motion(int(i), fps=60)
            assert np.all(np.isfinite(m.joint_rotations)) and np.all(np.isfinite(m.cm_current))
            assert np.allclose(np.linalg.norm(m.joint_rotations, axis=-1), 1.0)
            # a run: some frames have no foot on the ground (duty factors of human runs reach
            # 0.33 at 5 m/s, so both feet together may touch for two thirds of the cycle)
            assert not m.contact.any(axis=1).all()
            assert 0.0 < sc.gamma[i] <= 1.0 and 0.0 < sc.effort[i] < np.inf
            # the feet never go below the ground, and the stance foot does not slide
            assert np.all(m.feet[..., 1] >= sim.geometry.ankle_height[i] - 1e-6)
            assert metrics(m)["foot_slide"] < 1e-9


@pytest.mark.parametrize("model", variant.NAMES)
def test_the_property_draws_mostly_reach_the_motion(model):
    # The property above says nothing about genes that do not run: it is only as strong as the
    # share of its draws with a gene that reaches the Motion (measured: see the comment above).
    rng = np.random.default_rng(0)
    sizes = rng.integers(1, 5, 100)  # 100 draws of 1-4 genes, 250 genes
    with variant.using(model):
        ok = simulate(_near(model, rng.uniform(-0.05, 0.05, (sizes.sum(), len(_NEAR))))).feasible
    reached = [part.any() for part in np.split(ok, np.cumsum(sizes)[:-1])]
    assert np.mean(reached) > 0.6, (model, np.mean(reached), ok.mean())
