"""Property test over the whole gene box: simulate returns finite arrays or flags infeasible."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from runner_usd import genes as G
from runner_usd.fitness import score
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
