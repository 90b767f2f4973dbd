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
def test_beta_raises_effort_strictly_above_the_speeds_most_economical_run(speed):
    """E_r rises strictly over β ∈ {0, 0.2, 0.45, 0.7} for three seeds; β aims at E_r's excess
    over the β = 0 run's in units of that run's own limb effort E_θ (the natural model, the
    default; fitness.eval_beta)."""
    from runner_usd.fitness import score

    betas = (0.0, 0.2, 0.45, 0.7)
    target = np.array(betas[1:]) / (1 - np.array(betas[1:]))
    xs = []
    looks = {0.0: [], 0.7: []}  # (cadence, knee lift) of the economical and the brisk runs
    for seed in (0, 1, 2):
        e, x = [], []
        for beta in betas:
            r = evolve(EvolveSpec(speed=speed, beta=beta, population=128, generations=40),
                       seed=seed, progress=False)
            assert r.gene is not None
            e.append(r.scores["effort"])
            if beta in looks:
                met = metrics(simulate(r.gene).motion(0, fps=240))
                looks[beta].append((met["step_frequency"], met["knee_lift"]))
            if beta > 0:
                ref = r.extra["beta_reference"]
                assert ref["effort"] == e[0]  # the same evolution at β = 0
                x.append((score(simulate(r.gene)).effort[0] - ref["effort"]) / ref["angular"])
        assert all(b > a for a, b in zip(e, e[1:], strict=False)), (seed, e)
        # near the aim (γ and E_m trade against it in eq 16, and a 128 × 40 evolution stops
        # short of it: measured within 0.06 of it for every seed at 10 m/s, and at 5 m/s
        # within 0.19, 0.24–0.43 for an aim of 0.25; E_θ,0 is 3–4 % of E_r there, so 0.19 of
        # it is under 1 % of E_r)
        assert np.all(np.abs(np.array(x) - target) < 0.2 + 0.1 * target), (seed, x)
        xs.append(x)
    median = np.median(np.array(xs), axis=0)
    assert np.all(np.abs(median - target) < 0.2), xs
    # visibly brisker at β = 0.7: quicker steps or a higher knee (medians over the seeds;
    # measured at 10 m/s cadence 253 → 282 steps/min, knee lift 65° → 67°; at 5 m/s cadence
    # 188 → 191, knee lift 35° → 71°)
    (cad0, lift0), (cad1, lift1) = (np.median(np.array(looks[b]), axis=0) for b in (0.0, 0.7))
    assert cad1 >= 1.05 * cad0 or lift1 >= lift0 + 10, looks
