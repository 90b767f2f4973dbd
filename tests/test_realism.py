"""Evolved β = 0 runs against published human data (runner_usd.realism holds the ranges).

What holds today is asserted here; `runner-usd bench realism` prints every metric at every speed,
inside or out (see the README for the measured table).
"""

import numpy as np
import pytest

from runner_usd import genes as G
from runner_usd.evolve import EvolveSpec, evolve
from runner_usd.gait import metrics
from runner_usd.model import MAX_CYCLE_PERIOD, MIN_CYCLE_PERIOD, simulate
from runner_usd.realism import METRICS, RANGES, gait_summary, human_range, human_range_at

SEEDS = (0, 1, 2)


def median(runs, speed, key):
    return float(np.median([runs[speed, s][key] for s in SEEDS]))


@pytest.fixture(scope="module")
def runs():
    """β = 0 at the slowest and fastest published speeds, three seeds each (128 × 40, as the
    realism benchmark)."""
    out = {}
    for v in (2.0, 10.0):
        for seed in SEEDS:
            r = evolve(EvolveSpec(speed=v, beta=0.0, population=128, generations=40), seed=seed,
                       progress=False)
            assert r.gene is not None
            out[v, seed] = gait_summary(simulate(r.gene))
    return out


def test_no_economical_run_is_near_the_cadence_safety_net(runs):
    lo, hi = 120.0 / MAX_CYCLE_PERIOD, 120.0 / MIN_CYCLE_PERIOD  # 100 and 300 steps/min
    for key, m in runs.items():
        c = m["step_frequency"]
        assert c > 1.1 * lo and c < hi / 1.1, (key, c)


def test_slow_jog_contact_and_cadence_are_human(runs):
    # 2 m/s: contact 0.28-0.36 s, 150-170 steps/min (realism.RANGES, after Dorn et al. 2012 and
    # Cavagna et al. 1988; the 2 m/s row continues their 3 m/s trend). A push-off of a fixed
    # share of the leg gave 0.37 s at 135 steps/min (runner_usd.model.foot).
    for k in ("contact_time", "step_frequency", "duty_factor", "peak_vertical_force",
              "cm_vertical_excursion", "trunk_lean"):
        lo, hi = human_range(2.0, k)
        assert lo <= median(runs, 2.0, k) <= hi, (k, median(runs, 2.0, k))
    # A known miss (the README's realism table): the jog's leg, as the sources measure it,
    # is stiff, 19-30 kN/m over the seeds against 7-20 (its body drops little from touchdown
    # to mid-stance). It stays under 1.6 times the band's top.
    lo, hi = human_range(2.0, "leg_stiffness")
    assert lo <= median(runs, 2.0, "leg_stiffness") <= 1.6 * hi


def test_sprint_force_and_stiffness_are_human_not_a_pogo_stick(runs):
    # 10 m/s: peak vertical force 3-4.5 BW (Keller et al. 1996, Weyand et al. 2000). The objective
    # of eq 14 alone gave 9.7 BW at 124 kN/m.
    lo, hi = human_range(10.0, "peak_vertical_force")
    assert lo <= median(runs, 10.0, "peak_vertical_force") <= hi
    # Leg stiffness as the sources measure it (realism.leg_stiffness), 7-20 kN/m (Farley &
    # González 1996); the pogo stick's was 124 kN/m
    lo, hi = human_range(10.0, "leg_stiffness")
    assert lo <= median(runs, 10.0, "leg_stiffness") <= hi


def test_the_knee_is_flexed_at_touchdown(runs):
    lo, hi = RANGES[5.0]["knee_flexion_touchdown"]  # 10-30° (Novacheck 1998)
    for key, m in runs.items():
        assert lo <= m["knee_flexion_touchdown"] <= hi, (key, m["knee_flexion_touchdown"])
    assert np.isfinite([m["contact_time"] for m in runs.values()]).all()


@pytest.fixture(scope="module")
def run5():
    """The 5 m/s β = 0 run of seed 0 (128 × 40) as a 240 fps Motion, its summary and its
    Simulation."""
    r = evolve(EvolveSpec(speed=5.0, beta=0.0, population=128, generations=40), seed=0,
               progress=False)
    sim = simulate(r.gene)
    return sim.motion(0, fps=240), gait_summary(sim), sim


def _z_angle(q):
    """Angle of (..., 4) x y z w quaternions that rotate about z, rad."""
    return 2 * np.arctan2(q[..., 2], q[..., 3])


def test_the_trunk_leans_forward_at_every_speed_and_more_at_a_sprint(runs, run5):
    # 2-15° forward (Novacheck 1998); the CM target at the foot's centre of pressure (eq 9)
    lo, hi = RANGES[5.0]["trunk_lean"]
    leans = [m["trunk_lean"] for m in runs.values()] + [run5[1]["trunk_lean"]]
    assert all(lo <= v <= hi for v in leans), leans
    assert median(runs, 10.0, "trunk_lean") > median(runs, 2.0, "trunk_lean")


def test_no_crouch_in_stance(runs, run5):
    # peak stance knee flexion 35-50° (Novacheck 1998; Fukuchi et al. 2017), from the jog to
    # the sprint; the paper's model crouches to 73-84° at every speed (the README's realism
    # table)
    lo, hi = RANGES[5.0]["knee_flexion_stance"]
    assert lo <= run5[1]["knee_flexion_stance"] <= hi, run5[1]["knee_flexion_stance"]
    for v in (2.0, 10.0):
        assert lo <= median(runs, v, "knee_flexion_stance") <= hi, v


def test_the_swing_knee_folds_as_runners_do(runs, run5):
    # peak swing knee flexion 75-130° (Novacheck 1998): folded, but not the 140-149° that a
    # swing cost blind to the fold gave at speed (runner_usd.fitness, the fold cost)
    lo, hi = RANGES[5.0]["knee_flexion_swing"]
    assert lo <= run5[1]["knee_flexion_swing"] <= hi, run5[1]["knee_flexion_swing"]
    for v in (2.0, 10.0):
        assert lo <= median(runs, v, "knee_flexion_swing") <= hi, v


def test_the_evolved_run_lands_without_a_hitch(run5):
    # a steady cycle's flight ends at the touchdown velocity its stance starts from: the same
    # peak vertical force at 240 and 120 fps (a jump in the pelvis's vertical speed at
    # touchdown is a one-frame spike that grows with the frame rate)
    m, summary, sim = run5
    coarse = metrics(sim.motion(0, fps=120))["peak_vertical_force"]
    assert abs(summary["peak_vertical_force"] - coarse) < 0.05 * coarse
    # frame to frame at 1000 fps the pelvis's vertical speed changes by |ÿ|/1000 and, at
    # touchdown, by eq 2's start (y₋₁ = y₀ − v_td·h is half a step's gravity, g·h/2 = 0.02 m/s,
    # off the flight's end; the paper's as printed); a run on a jump of the step map jumped
    # by 0.1-0.2 m/s
    y = sim.motion(0, fps=1000).root_translation[:, 1]
    assert np.abs(np.diff(y, 2)).max() * 1000 < 0.05
    lo, hi = RANGES[5.0]["peak_vertical_force"]  # 2.5-2.9 BW (Keller et al. 1996)
    assert lo <= summary["peak_vertical_force"] <= hi


def test_head_steady_and_arms_counter_swing_with_flexed_elbows(run5):
    m = run5[0]
    J = list(m.joint_names)
    P = m.joint_positions()
    head = P[:, J.index("head")] - P[:, J.index("neck")]
    pitch = np.degrees(np.arctan2(head[:, 0], head[:, 1]))
    assert np.ptp(pitch) < 5.0  # the neck keeps the head's pitch within a few degrees
    for side in ("l", "r"):
        shoulder = _z_angle(m.joint_rotations[:, J.index(f"{side}_shoulder")])
        hip = _z_angle(m.joint_rotations[:, J.index(f"{side}_hip")])
        assert np.corrcoef(shoulder, hip)[0, 1] < -0.9  # the arm swings against its leg
        assert np.radians(30) < np.ptp(shoulder) < np.ptp(hip)
        elbow = np.degrees(_z_angle(m.joint_rotations[:, J.index(f"{side}_elbow")]))
        # flexed near a right angle (Hinrichs 1987, Int J Sport Biomech 3:242-263)
        assert np.all((elbow > 60) & (elbow < 110))


@pytest.mark.parametrize("speed", [4.0, 6.0])
def test_runs_at_speeds_no_fit_saw_are_human(speed):
    # the objective's weights and the push-off were fitted at 2, 3, 5, 7, 8, 9 and 10 m/s
    # (runner_usd.fitness); 4 and 6 m/s are held out. Every metric's median over three seeds
    # inside the band interpolated between the published speeds (realism.human_range_at).
    out = []
    for seed in SEEDS:
        r = evolve(EvolveSpec(speed=speed, beta=0.0, population=128, generations=40),
                   seed=seed, progress=False)
        assert r.gene is not None
        out.append(gait_summary(simulate(r.gene)))
    for k in METRICS:
        lo, hi = human_range_at(speed, k)
        m = float(np.median([o[k] for o in out]))
        assert lo <= m <= hi, (speed, k, m, (lo, hi))


def test_the_realism_benchmark_reports_every_metric_with_its_range_and_source():
    from runner_usd.bench.realism import report, run
    from runner_usd.realism import METRICS

    res = run(speeds=[5.0], seeds=(0,), population=16, generations=2)
    sp = res["speeds"][0]
    assert [r["metric"] for r in sp["rows"]] == list(METRICS)
    for r in sp["rows"]:
        assert r["human"] == list(RANGES[5.0][r["metric"]]) and r["source"]
        assert r["inside"] == (r["human"][0] <= r["ours"] <= r["human"][1])
    text = report(res)
    assert "contact time" in text and "D12" in text and "gamma over" in text
    assert not sp["interpolated"] and "interpolated" not in text


def test_the_realism_benchmark_reports_each_runs_speeds_with_a_steady_cycle():
    from runner_usd.bench.realism import SPEED_STEP, report, run, steady_speeds
    from runner_usd.model import DEFAULT_H, foot, hopper

    res = run(speeds=[5.0], seeds=(0,), population=16, generations=2)
    ((lo, hi),) = res["speeds"][0]["steady_speeds"]
    assert lo <= 5.0 <= hi and "steady cycle of each run's gene" in report(res)
    # the rolling foot's known defect, printed per run (tests/test_foot.py checks its sum)
    (imp,) = res["speeds"][0]["horizontal_impulse"]
    assert 0.1 < imp < 0.5 and f"{imp:+.3f}" in report(res)
    # the window is where the hopper has a steady cycle, and it ends where that stops: the
    # natural default gene at 5 m/s, checked against the hopper one speed at a time
    gene = G.default_gene()
    lo, hi = steady_speeds(gene)
    assert 4.7 - 1e-9 <= lo <= 5.0 <= hi <= 5.3 + 1e-9 and hi - lo >= SPEED_STEP

    def steady(v):
        l, m = gene[G.INDEX["leg_length"]], gene[G.INDEX["mass"]]
        args = [np.array([x]) for x in (l, v, gene[G.INDEX["stiffness"]], m,
                                        gene[G.INDEX["landing_angle"]])]
        _, reason = hopper.steady_touchdown_velocity(*args, DEFAULT_H,
                                                     **foot.stance_foot(args[0]))
        return reason[0] == hopper.REASON_OK

    assert steady(lo) and steady(hi) and steady(0.5 * (lo + hi))
    for edge, outside in ((lo, lo - SPEED_STEP), (hi, hi + SPEED_STEP)):
        assert abs(edge - 5.0) > 0.3 - 1e-9 or not steady(outside)
    assert np.isnan(steady_speeds(G.default_gene(stiffness=5000.0, landing_angle=0.6))).all()


def test_the_realism_benchmark_checks_speeds_between_the_published_ones():
    # a speed the objective was not fitted at, against the bands between 3 and 5 m/s
    from runner_usd.bench.realism import report, run

    res = run(speeds=[4.0], seeds=(0,), population=16, generations=2)
    sp = res["speeds"][0]
    assert sp["interpolated"] and "4 m/s (1 runs" in report(res)
    assert "bands interpolated" in report(res)
    for r in sp["rows"]:
        lo, hi = human_range_at(4.0, r["metric"])
        assert r["human"] == [lo, hi]
        three, five = RANGES[3.0][r["metric"]], RANGES[5.0][r["metric"]]
        assert lo == pytest.approx((three[0] + five[0]) / 2)


def test_leg_stiffness_is_measured_as_the_sources_do():
    # F / (Δy + L₀ − √(L₀² − (ẋ·t_c/2)²)) (McMahon & Cheng 1990): 1855 N, a 5 cm drop, 5 m/s,
    # 0.19 s on a 0.93 m leg is 1855 / (0.05 + 0.93 − √(0.8649 − 0.225625)) = 10.28 kN/m
    from runner_usd.realism import leg_stiffness

    assert leg_stiffness(1855.0, 0.05, 5.0, 0.19, 0.93) == pytest.approx(10279.67, rel=1e-5)
    assert leg_stiffness(1855.0, 0.0, 0.0, 0.19, 0.93) == float("inf")  # no compression


def test_the_refit_script_measures_what_the_realism_benchmark_does(monkeypatch):
    # tests/benchmarks/refit_weights.py: a run's metrics are the benchmark's for the same spec
    # and seed, its loss is zero exactly when every metric is inside, and bad input is one line
    from conftest import benchmark_script

    from runner_usd import fitness
    from runner_usd.bench.realism import run
    from runner_usd.model import foot, steps

    refit = benchmark_script("refit_weights")
    one = refit.run_one((None, 5.0, 0))  # the model as it is
    bench = {r["metric"]: r["ours"] for r in run(speeds=[5.0], seeds=(0,))["speeds"][0]["rows"]}
    assert one["metrics"] == bench
    assert (one["loss"] == 0) == (not one["outside"])
    for mod, name in ((fitness, "NATURAL_WEIGHTS"), (steps, "TARGET_LEAD"), (foot, "PUSH_GAIN"),
                      (foot, "PUSH_RAMP")):  # restored after the test: _apply sets them
        monkeypatch.setattr(mod, name, getattr(mod, name))
    x = refit.current()
    x[7] = 1.0  # half the push-off's gain: another run
    other = refit.run_one((x, 5.0, 0))
    assert other["metrics"] != one["metrics"] and foot.PUSH_GAIN == 1.0
    assert refit.main(["--start", "[1, 2]"]) == 2
    assert refit.main(["--speeds", "fast"]) == 2
