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


@pytest.mark.parametrize("speed", [5.0, 10.0])
def test_beta_raises_effort_strictly_above_the_speeds_least_at_three_seeds(speed):
    """E_r rises strictly over β ∈ {0, 0.2, 0.45, 0.7}; β aims at the excess over β = 0's E_r."""
    betas = (0.0, 0.2, 0.45, 0.7)
    for seed in (1, 2, 3):
        e, ref = [], None
        for beta in betas:
            r = evolve(EvolveSpec(speed=speed, beta=beta, population=64, generations=16),
                       seed=seed, progress=False)
            assert r.gene is not None
            e.append(r.scores["effort"])
            if beta > 0:
                ref = r.extra["effort_reference"]
                assert ref == e[0]  # the same evolution at β = 0
        assert all(b > a for a, b in zip(e, e[1:], strict=False)), (seed, e)
        excess = np.array(e[1:]) / ref - 1
        target = np.array(betas[1:]) / (1 - np.array(betas[1:]))
        # near the aim (64 × 16 is a small budget; γ trades against E in eq 16)
        assert np.all((excess > 0.4 * target) & (excess < 1.6 * target)), (seed, excess)
