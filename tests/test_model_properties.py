"""Property test over the whole gene box: simulate returns finite arrays or flags infeasible."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from runner_usd import genes as G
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


# Genes near the default gene (every free gene within ±5 % of it), the feasible region around
# it: 86 % of 400 uniform draws run, and under hypothesis's own draws (edges and zeros too)
# 94 % of 300 examples had a gene that runs (91 % of their genes), so the property below
# reaches the Motion in most examples; the whole box above runs 1 % of its genes.
_NEAR = ("stiffness", "landing_angle", "alpha", "swing_scale_x", "swing_scale_y",
         "swing_start_x", "swing_start_y", "speed", "eta")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(*[st.floats(-0.05, 0.05) for _ in _NEAR]), min_size=1, max_size=4))
def test_feasible_runs_are_whole_human_motions(rows):
    X = np.tile(G.DEFAULT, (len(rows), 1))
    cols = [G.INDEX[n] for n in _NEAR]
    X[:, cols] *= 1.0 + np.array(rows)
    sim = simulate(X)
    sc = score(sim)
    for i in np.flatnonzero(sim.feasible):
        m = sim.motion(int(i), fps=60)
        assert np.all(np.isfinite(m.joint_rotations)) and np.all(np.isfinite(m.cm_current))
        assert np.allclose(np.linalg.norm(m.joint_rotations, axis=-1), 1.0)
        assert m.contact.any(axis=1).mean() < 0.6  # a run: there is a flight phase
        assert 0.0 < sc.gamma[i] <= 1.0 and 0.0 < sc.effort[i] < np.inf
        # the feet never go below the ground, and the stance foot does not slide
        assert np.all(m.feet[..., 1] >= sim.geometry.ankle_height[i] - 1e-6)
        assert metrics(m)["foot_slide"] < 1e-9


def test_the_region_near_the_default_gene_mostly_runs():
    # The property above says nothing about genes that do not run: it is only as strong as the
    # share of its draws that reach the Motion (86 % when measured; see the comment above it).
    rng = np.random.default_rng(0)
    X = np.tile(G.DEFAULT, (400, 1))
    X[:, [G.INDEX[n] for n in _NEAR]] *= 1.0 + rng.uniform(-0.05, 0.05, (400, len(_NEAR)))
    assert simulate(X).feasible.mean() > 0.75
