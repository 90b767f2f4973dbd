"""The rolling foot (runner_usd.model.foot): the stance over a moving centre of pressure, the
push-off, and the heel that rises about the toe."""

from __future__ import annotations

import numpy as np
from conftest import benchmark_script

from runner_usd import genes as G
from runner_usd.gait import metrics
from runner_usd.model import DEFAULT_H, foot, hopper, simulate

TOE = (0.20, -0.068)  # m, the default adult's toe tip from the ankle, about
# A gene with a steady cycle on the rolling foot: the natural model's default (5 m/s).
ROLLING_GENE = dict(G.MODEL_DEFAULTS["natural"])


def test_the_foot_stays_flat_within_reach_and_turns_about_its_toe_beyond():
    reach = 0.846
    r0 = (1 - foot.SOFT_REACH) * reach
    ang = np.linspace(-0.6, 0.9, 41)
    for r in (0.5, r0 * 0.999):  # within reach: flat
        ax, ay, pitch, d, _ = foot.toe_pivot(r * np.sin(ang), r * np.cos(ang), reach, *TOE)
        assert not ax.any() and not ay.any() and not pitch.any()
        np.testing.assert_allclose(d, r)
    # the hip behind the ankle (early stance, touchdown at d = reach): flat
    ax, ay, pitch, d, _ = foot.toe_pivot(-0.3, np.sqrt(reach**2 - 0.09), reach, *TOE)
    assert ax == ay == pitch == 0.0
    hx, hy = 0.2 + 0.4 * np.linspace(0, 1, 50), np.full(50, 0.80)  # hips ahead, out of reach
    ax, ay, pitch, d, _ = foot.toe_pivot(hx, hy, reach, *TOE)
    flat = np.hypot(hx, hy)
    r = r0 + (reach - r0) * np.tanh((flat - r0) / (reach - r0))
    np.testing.assert_allclose(np.hypot(hx - ax, hy - ay), r, atol=1e-12)  # the leg at r
    np.testing.assert_allclose(d, r, atol=1e-15)
    assert (r < reach).all() and (np.diff(r) > 0).all()
    np.testing.assert_allclose(np.hypot(ax - TOE[0], ay - TOE[1]), np.hypot(*TOE), atol=1e-12)
    assert (ay > 0).all() and (pitch > 0).all() and (np.diff(pitch) > 0).all()  # heel up
    # continuous where the heel starts to rise: just past it the ankle has hardly moved
    edge = r0 * (1 + 1e-9) / np.hypot(0.35, 0.8)
    ax, ay, pitch, d, _ = foot.toe_pivot(0.35 * edge, 0.8 * edge, reach, *TOE)
    assert abs(ax) < 1e-6 and abs(ay) < 1e-6 and 0 <= pitch < 1e-5


def test_a_rolling_stance_is_eq2_at_the_hips_speed_over_the_centre_of_pressure():
    # eq 2 holds ẋ constant, so over a centre of pressure moving at cop·ẋ it is the fixed-foot
    # stance at (1 − cop)·ẋ, bit for bit
    l, xdot, kappa, m, th, v = 0.846, 5.0, 12000.0, 70.0, 0.35, -0.6
    rolled = hopper.stance(l, xdot, kappa, m, th, v, DEFAULT_H, cop=0.14)
    fixed = hopper.stance(l, xdot * (1.0 - 0.14), kappa, m, th, v, DEFAULT_H)
    for k in ("duration", "y_takeoff", "v_takeoff", "x_takeoff"):
        np.testing.assert_array_equal(getattr(rolled, k), getattr(fixed, k), err_msg=k)


def test_the_push_off_lengthens_the_leg_by_its_gain_times_the_compression():
    l, xdot, kappa, m, th, v = 0.846, 5.0, 12000.0, 70.0, 0.35, -0.6
    base = hopper.stance(l, xdot, kappa, m, th, v, DEFAULT_H)
    gains = np.array([1e-7, 0.3, 0.6, 1.2])
    ramp = 0.5 * l
    st = hopper.stance(l, xdot, kappa, m, th, v, DEFAULT_H, push=gains, ramp=ramp)
    d_to = np.hypot(st.x_takeoff, st.y_takeoff)
    x0 = -l * np.sin(th)  # eq 1
    for i, gain in enumerate(gains):
        # the rule by hand over the kernel's samples: the rest length at sample k is
        # l + gain·(the leg's peak shortening l − d over the samples before k)·smoothstep(x)
        squeeze = 0.0
        for k in range(int(st.n[i]) + 2):
            x = x0 + xdot * k * DEFAULT_H
            d = np.hypot(x, st.y[i, k])
            squeeze = max(squeeze, l - d)
        z = np.clip(st.x_takeoff[i] / ramp, 0.0, 1.0)
        assert 0.02 < squeeze < 0.2  # a running leg's compression, m
        np.testing.assert_allclose(d_to[i], l + gain * squeeze * z * z * (3 - 2 * z), atol=1e-9)
    assert (np.diff(d_to) > 0).all() and (np.diff(st.duration) > 0).all()
    assert abs(st.duration[0] - base.duration) < 1e-6  # a vanishing push is the paper's stance


def test_a_stiffer_leg_pushes_off_less():
    # the push follows the load: a stiffer spring compresses less and lengthens less by toe-off
    l, xdot, m, th, v = 0.846, 5.0, 70.0, 0.35, -0.6
    kappa = np.array([8000.0, 12000.0, 20000.0])
    st = hopper.stance(l, xdot, kappa, m, th, v, DEFAULT_H, push=1.0, ramp=0.5 * l)
    assert (np.diff(np.hypot(st.x_takeoff, st.y_takeoff)) < 0).all()


# A 5 m/s gene (κ, θ₀) whose leg turned from shortening to lengthening within a sample of the
# touchdown velocity's steady value, where a push-off that counted only the samples of a
# shortening leg jumped by 9 mm of rest length: the step map jumped by 0.3 m/s there, and the
# steady search had closed on the jump (a touchdown velocity 0.2 m/s off the flight's).
JUMP_GENE = dict(stiffness=12675.1, landing_angle=0.27229)


def _hopper_args(genes):
    """(l, ẋ, κ, m, θ₀) of genes (B, G) for :mod:`runner_usd.model.hopper`."""
    return [genes[:, G.INDEX[k]] for k in ("leg_length", "speed", "stiffness", "mass",
                                            "landing_angle")]


def _step_residual(genes, v):
    """step(v) − v of eq 2–4 on the rolling foot for genes (B, G) at touchdown velocities v."""
    args = _hopper_args(genes)
    vn, _ = hopper.step_map(*args, v, DEFAULT_H, **foot.stance_foot(args[0]))
    return vn - v


def test_the_step_map_is_continuous_in_the_touchdown_velocity(model):
    # the push-off is a running maximum of the leg's shortening over the samples, so no
    # sample's place decides it: f(v) = step(v) − v moves by about its slope between close v
    for gene in (G.default_gene(**ROLLING_GENE), G.default_gene(**{**ROLLING_GENE, **JUMP_GENE})):
        args = _hopper_args(gene[None])
        v0, reason = hopper.steady_touchdown_velocity(*args, DEFAULT_H,
                                                      **foot.stance_foot(args[0]))
        assert reason[0] == hopper.REASON_OK
        # from harder landings to softer ones, short of where the flight fails (eq 4's root,
        # whose slope grows without bound there)
        v = v0[0] + np.linspace(-0.1, 0.03, 1301)
        f = _step_residual(np.repeat(gene[None], len(v), 0), v)
        assert np.isfinite(f).all()
        assert np.abs(np.diff(f)).max() < 10 * (v[1] - v[0])  # |f'| is 1–3 here; a jump 300×


def test_every_steady_cycle_is_a_fixed_point_of_the_step_map(model):
    # the steady touchdown velocity is one the step map returns; a sign change of f across a
    # jump would be passed over (hopper.FIX_TOL)
    rng = np.random.default_rng(11)
    g = np.repeat(G.default_gene(**ROLLING_GENE)[None], 1500, 0)
    g[:, G.INDEX["speed"]] = rng.uniform(2.0, 10.0, len(g))
    g[:, G.INDEX["stiffness"]] = rng.uniform(6e3, 4e4, len(g))
    g[:, G.INDEX["landing_angle"]] = rng.uniform(0.1, 0.5, len(g))
    sim = simulate(g, grids=False)
    ok = sim.feasible
    assert ok.sum() > 100
    f = _step_residual(g[ok], sim.steps.v_td[ok, 0])
    assert np.abs(f).max() <= hopper.FIX_TOL


def test_a_simulated_stance_keeps_the_toe_on_the_ground_and_leaves_on_it(model):
    sim = simulate(G.default_gene(**ROLLING_GENE)[None])
    assert sim.feasible[0], sim.reason_names()
    m = sim.motion(0, fps=240)
    toes = m.joint_positions()[:, [m.joint("l_toe"), m.joint("r_toe")]]
    for k in range(2):
        down = m.contact[:-1, k]  # the last frame is the seam, frame 0 again
        toes_k, feet_k = toes[:-1, k], m.feet[:-1, k]
        assert np.abs(toes_k[down, 1]).max() < 1e-6  # the toe tip on the ground throughout
        heel_up = feet_k[down, 1] > sim.geometry.ankle_height[0] + 1e-4
        assert heel_up.any() and not heel_up.all()  # flat first, heel up before takeoff
        first_up = np.flatnonzero(heel_up)[0]
        assert heel_up[first_up:].all()  # once the heel rises it stays up until takeoff
    assert metrics(m)["foot_slide"] < 1e-9  # pinned at the ankle, then at the toe


def test_the_natural_model_is_scored_with_its_own_weights(model):
    from runner_usd import fitness

    sim = simulate(G.default_gene(**ROLLING_GENE)[None], grids=False)
    m = fitness.metabolic(sim)
    w = fitness.NATURAL_WEIGHTS
    expect = (w[0] * m["swing"] + w[1] * m["force"] + w[2] * m["knee"] + w[3] * m["support"]
              + w[4] * m["bounce"] + w[5] * m["fold"])
    np.testing.assert_allclose(m["total"], expect, rtol=1e-15)
    assert w[:4] != (fitness.SWING_WEIGHT, fitness.FORCE_WEIGHT, fitness.KNEE_WEIGHT,
                     fitness.SUPPORT_WEIGHT)


def test_the_rolling_stance_has_a_net_forward_impulse_that_the_papers_has_not():
    """Steps.horizontal_impulse: eq 2's ignored horizontal force, summed over the stance. The
    paper's stance over a fixed foot is symmetric (it takes off where it landed, mirrored) and
    has almost none; the rolling foot's takes off far past the centre of pressure on a leg the
    push-off lengthened: a known defect of the natural model (model/foot.py), which bench
    realism prints per run."""
    from runner_usd import variant

    with variant.using("paper"):
        st = simulate(G.default_gene()[None]).steps
        x0 = -st.l[0] * np.sin(st.theta0[0])
        assert abs(st.x_to[0, 0] + x0) < 0.01  # symmetric
        assert abs(st.horizontal_impulse()[0]) < 0.01
    st = simulate(G.default_gene()[None]).steps
    imp = st.horizontal_impulse()[0]
    # between the spring line's tilts at touchdown (back) and at takeoff (forward)
    y0 = st.l[0] * np.cos(st.theta0[0])
    lo, hi = -st.l[0] * np.sin(st.theta0[0]) / y0, st.x_to[0, 0] / st.y_to[0, 0]
    assert lo < 0 < 0.1 < imp < hi


def test_the_integrated_stance_conserves_energy_without_push_off_or_rolling(monkeypatch, capsys):
    # tests/benchmarks/integrated_stance.py, the probe of the stance with its horizontal motion
    probe = benchmark_script("integrated_stance")
    monkeypatch.setattr(foot, "COP_SHARE", 0.0)  # a fixed pivot: a conservative spring-mass
    l, m, g = 0.846, 70.0, probe.g
    kappa, theta0, v_td, xdot = (np.array([a]) for a in (15000.0, 0.3, 0.6, 4.0))
    ts, (x, y, vx, vy), peak = probe.stance(kappa, theta0, 0.0, v_td, xdot, l, m)
    energy = lambda u, w, h: 0.5 * (u * u + w * w) + g * h  # noqa: E731 (J/kg; spring at rest)
    e0, e1 = energy(xdot, -v_td, l * np.cos(theta0)), energy(vx, vy, y)
    assert ts[0] > 0 and peak[0] > 1 and abs(e1[0] - e0[0]) < 1e-3 * e0[0]
    # with a push-off the stance ends with more energy than it began
    _, (_, y2, vx2, vy2), _ = probe.stance(kappa, theta0, 2.0, v_td, xdot, l, m)
    assert energy(vx2, vy2, y2)[0] > e0[0] + 0.05
    for bad in (["--kappa", "1,2"], ["--gains", "a"], ["--collision", "1"]):
        assert probe.main(bad) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
