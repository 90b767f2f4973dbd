"""§5 of the paper reproduced with small populations: evolved runs and the emotion dial β."""

import numpy as np
import pytest

from runner_usd.evolve import EvolveSpec, evolve
from runner_usd.gait import metrics
from runner_usd.model import simulate


@pytest.mark.parametrize("speed", [2.0, 5.0, 7.0])
def test_optimized_runs_are_feasible_steady_and_smooth(speed):
    r = evolve(EvolveSpec(speed=speed, beta=0.0, population=48, generations=12), seed=1,
               progress=False)
    assert r.gene is not None and r.scores["feasible"]
    sim = simulate(r.gene)
    assert sim.feasible[0] and sim.balance_residual[0] < 1e-9  # a steady, periodic cycle
    m = sim.motion(0, fps=240, cycles=2)
    met = metrics(m)
    assert met["foot_slide"] < 1e-9
    assert np.isclose(met["average_velocity"], speed, rtol=0.05)
    # smooth: no jump in pose across the cycle seam, and finite scores
    k = (m.num_frames - 1) // 2
    assert np.allclose(m.joint_rotations[k], m.joint_rotations[0], atol=1e-9)
    assert np.isfinite(r.scores["gamma"]) and np.isfinite(r.scores["effort"])


def test_beta_raises_effort_monotonically_at_10_ms_for_three_seeds():
    betas = (0.0, 0.2, 0.45, 0.7)
    for seed in (1, 2, 3):
        e = []
        for beta in betas:
            r = evolve(EvolveSpec(speed=10.0, beta=beta, population=96, generations=20),
                       seed=seed, progress=False)
            assert r.gene is not None
            e.append(r.scores["effort"])
        assert all(b >= a for a, b in zip(e, e[1:], strict=False)), (seed, e)
        assert e[3] > 3 * e[1], (seed, e)  # brisk (β = 0.7) clearly above normal (β = 0.2)
