"""The running model of §3 against the paper's statements and the errata's corrections.

Fixture files: samples/fig06_one_leg.toml, fig07_one_leg.toml, fig09_two_leg.toml,
fig10_balance_1ms.toml, fig11_balance_5ms.toml, fig12_stagger.toml.
"""

from pathlib import Path

import numpy as np
import pytest

from runner_usd import genes as G
from runner_usd import run_spec as spec
from runner_usd import variant
from runner_usd.character import default_character
from runner_usd.errors import ParameterError
from runner_usd.fitness import evaluate, score
from runner_usd.gait import metrics
from runner_usd.model import balance, hopper, legs, simulate

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def load(name):
    return spec.load(SAMPLES / name)


def test_jump_time_is_the_positive_root_of_eq3():
    T, ok = hopper.jump_time(1.0, 2.0, 1.2)
    assert ok and T > 0
    assert np.isclose(1.0 + 2.0 * T + 0.5 * hopper.GRAVITY * T**2, 1.2)
    _, ok = hopper.jump_time(1.0, 0.5, 2.0)  # never reaches y_f: no real root
    assert not ok


def test_corrected_eq8_blend():
    T = 0.4
    for alpha in (0.0, 0.3, 0.9, 1.0, 1.4):
        assert np.isclose(legs.blend_swing(0.0, T, alpha), 0.0)
        assert np.isclose(legs.blend_swing(T, T, alpha), 1.0)
    t = np.linspace(0, T, 2001)
    b = legs.blend_swing(t, T, 0.9)
    assert np.isclose(t[np.argmax(b)], 0.9 * T, atol=T / 1000)  # extremum at αT (text)
    assert np.all(np.diff(legs.blend_swing(t, T, 1.0)) >= 0)  # α = 1: monotonic


def test_alpha_singularity_is_a_clear_error():
    with pytest.raises(ParameterError, match="alpha"):
        simulate(G.default_gene(alpha=0.5))


@pytest.mark.parametrize("name,value", [("speed", np.nan), ("stiffness", -1.0),
                                        ("landing_angle", 3.0)])
def test_bad_genes_name_parameter_value_and_range(name, value):
    with pytest.raises(ParameterError) as e:
        simulate(G.default_gene(**{name: value}))
    msg = str(e.value)
    assert name in msg and "allowed" in msg and str(G.GENES[G.INDEX[name]].low).rstrip("0")[:3] \
        in msg


def test_fig6_alternates_stance_and_flight_with_eq4_T_and_has_a_cycle(paper_model):
    s = load("fig06_one_leg.toml")
    sim = s.simulate()
    st = sim.steps
    # The hopper repeats: the steady touchdown velocity of this set is a fixed point.
    g = s.gene
    v, reason = hopper.steady_touchdown_velocity(*(np.array([g[G.INDEX[k]]]) for k in (
        "leg_length", "speed", "stiffness", "mass", "landing_angle")), 0.005)
    # -2.8204 m/s at h = 5 ms; it converges to -2.8228 (h = 0.2 ms), so the step map's takeoff
    # (quintic crossing) is accurate to 1 mm/s at the paper's coarse step.
    assert reason[0] == 0 and np.isclose(v[0], -2.8204, atol=1e-3)
    assert np.allclose(st.v_td[0], v[0], atol=1e-9)
    # Flight time is eq 4 from the takeoff state, stance ends when d > l.
    T, ok = hopper.jump_time(st.y_to[0], st.v_to[0], 2.0 * np.cos(np.pi / 4))
    assert ok.all() and np.allclose(st.T[0], T)
    t = np.linspace(0, st.duration[0] - 1e-6, 4000)[None]
    kin = st.kinematics(t)
    stance = kin["in_stance"][0]
    switches = np.count_nonzero(np.diff(stance.astype(int)))
    assert switches == 2 * st.num_steps - 1
    d = np.hypot(kin["hip"][0, :, 0] - kin["foot"][0, :, 0, 0], kin["hip"][0, :, 1])
    assert np.all(d[stance] <= 2.0 + 1e-9)


@pytest.mark.parametrize("name", ["fig07_one_leg.toml", "fig09_two_leg.toml"])
def test_fig7_and_fig9_have_no_cycle_each_hop_lands_faster(name, paper_model):
    s = load(name)
    g = s.gene
    args = [np.array([g[G.INDEX[k]]]) for k in ("leg_length", "speed", "stiffness", "mass",
                                                "landing_angle")]
    _, reason = hopper.steady_touchdown_velocity(*args, s.model["h"])
    assert reason[0] == hopper.REASON_NO_CYCLE
    sim = s.simulate()
    assert sim.feasible[0]
    v = sim.steps.v_td[0]
    assert np.all(np.diff(np.abs(v)) > 0)


def test_two_legs_alternate(paper_model):
    sim = load("fig09_two_leg.toml").simulate()
    m = sim.motion(0, fps=200)
    modes = m.mode[np.r_[True, np.diff(m.mode) != 0]]
    assert list(modes[:4]) == [0, 1, 2, 3]
    assert m.contact[:, 0].any() and m.contact[:, 1].any()
    assert not (m.contact[:, 0] & m.contact[:, 1]).any()  # running: never both feet down


@pytest.fixture(scope="module")
def steady():
    sim = simulate(G.default_gene())
    assert sim.feasible[0], sim.reason_names()
    return sim


def test_feet_pinned_in_stance_and_above_ground(steady):
    m = steady.motion(0, fps=240, cycles=3)
    ix = steady.character.index
    pos = m.joint_positions()
    ankles = pos[:, [ix("l_ankle"), ix("r_ankle")]]
    gap = np.abs(ankles - m.feet).max(axis=2)
    assert gap[m.contact].max() < 1e-9  # the skeleton stands on the hopper's FOOT
    # in swing it follows it too; just before touchdown a straight leg reaching for the
    # landing configuration stops at its own length (under 1 mm on the natural model)
    assert gap.max() < 1e-3
    met = metrics(m)
    assert met["foot_slide"] < 1e-9
    toes = pos[:, [ix("l_toe"), ix("r_toe")], 1]
    assert toes[m.contact].min() > -1e-9
    assert toes.min() > -1e-3  # that straight leg's toe: under 1 mm into the ground
    assert np.all(m.feet[..., 1] >= steady.geometry.ankle_height[0] - 1e-9)


def test_cycle_loops_without_seam_and_without_drift(steady):
    m = steady.motion(0, fps=24, cycles=4)
    n = (m.num_frames - 1) // 4
    assert m.looped
    for c in range(1, 5):
        assert np.allclose(m.joint_rotations[c * n], m.joint_rotations[0], atol=1e-12)
        assert np.isclose(m.root_translation[c * n, 0] - m.root_translation[0, 0],
                          c * m.stride_length)
        assert np.allclose(m.root_translation[c * n, 1:], m.root_translation[0, 1:])
    # Velocity is continuous across the seam: the balance state is periodic.
    assert steady.balance_residual[0] < 1e-9
    fine = steady.motion(0, fps=480, cycles=2)
    k = (fine.num_frames - 1) // 2
    q = fine.joint_rotations
    assert np.allclose(q[k + 1] - q[k], q[1] - q[0], atol=1e-9)


def test_balance_cm_follows_target_at_1_and_5_ms(paper_model):
    for name in ("fig10_balance_1ms.toml", "fig11_balance_5ms.toml"):
        sim = load(name).simulate()
        assert sim.feasible[0], (name, sim.reason_names())
        n = sim.grid_n[0]
        dx = sim.target[0, :n, 0] - sim.cm[0, :n, 0]
        # eq 12–13 integrate δx: on the periodic orbit its mean over the cycle vanishes.
        assert abs(dx.mean()) < 1e-3 * np.abs(dx).mean() + 1e-6
        dz = sim.target[0, :n, 2] - sim.cm[0, :n, 2]
        assert abs(dz.mean()) < 1e-6 + 1e-3 * np.abs(dz).mean()


def test_larger_eta_shrinks_delta_faster(paper_model):
    g = G.default_gene()
    v = simulate(g).steps.v_td[0, 0]
    drift = {}
    for eta in (2.0, 10.0):
        sim = simulate(G.default_gene(eta=eta), steady=False, n_steps=16, initial_velocity=v)
        assert sim.feasible[0]
        n = sim.grid_n[0]
        dx = sim.target[0, :n, 0] - sim.cm[0, :n, 0]
        per = n // 8  # one stride is two steps
        means = np.abs([dx[k * per:(k + 1) * per].mean() for k in range(8)])
        drift[eta] = means[-1] / means[0]
    assert drift[10.0] < drift[2.0] < 1.0


def test_stagger_biases_cm_to_the_sound_leg(paper_model):
    s = load("fig12_stagger.toml")
    right_staggers = s.simulate()
    left_staggers = simulate(s.gene, steady=False, n_steps=4, initial_velocity=-0.73,
                             stiffness_scale=(2.5, 1.0))
    assert right_staggers.feasible[0] and left_staggers.feasible[0]
    st = right_staggers.steps
    assert np.all(st.ts[0, 1::2] < st.ts[0, 0::2])  # the staggering (right) stance is shorter
    z_r = right_staggers.cm[0, :right_staggers.grid_n[0], 2].mean()
    z_l = left_staggers.cm[0, :left_staggers.grid_n[0], 2].mean()
    assert z_r < 0 < z_l  # biased to the left (−z) when the right leg staggers, and vice versa
    # The current CM follows the target's lateral swing (Fig 13), lagging as an integrator does.
    n = right_staggers.grid_n[0]
    cm_z, tgt_z = right_staggers.cm[0, :n, 2], right_staggers.target[0, :n, 2]
    lags = range(0, n // 4, max(1, n // 64))
    assert max(np.corrcoef(cm_z[k:], tgt_z[:n - k])[0, 1] for k in lags) > 0.8


def test_gait_metrics(steady):
    met = metrics(steady.motion(0, fps=240))
    assert 0 < met["duty_factor"] < 0.5  # running: each foot down less than half the stride
    assert met["flight_time"] > 0 and met["contact_time"] > 0
    assert np.isclose(met["average_velocity"], G.DEFAULT[G.INDEX["speed"]], rtol=0.02)
    assert 1.0 < met["peak_vertical_force"] < 10.0
    assert met["cm_vertical_excursion"] > 0


def test_batch_of_one_equals_member_of_batch():
    rng = np.random.default_rng(3)
    X = np.repeat(G.default_gene()[None], 9, 0)
    X[:, G.INDEX["stiffness"]] *= 1 + 0.03 * rng.standard_normal(9)
    X[3] = G.default_gene(landing_angle=0.9)  # a very different member
    whole = simulate(X)
    for i in (0, 5):
        one = simulate(X[i])
        assert one.feasible[0] == whole.feasible[i]
        assert np.array_equal(one.Z[0, :one.grid_n[0] + 1], whole.Z[i, :whole.grid_n[i] + 1])


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)
def test_batch_composition_across_slices_is_bit_identical(model):
    # Large enough to span several kinematics slices and to reorder by grid length.
    rng = np.random.default_rng(5)
    X = np.repeat(G.default_gene()[None], 300, 0)
    X[:, G.INDEX["stiffness"]] *= 1 + 0.08 * rng.standard_normal(300)
    X[:, G.INDEX["landing_angle"]] *= 1 + 0.04 * rng.standard_normal(300)
    whole = simulate(X)
    sub = np.arange(299, 0, -7)  # another batch: reversed, a third of the size
    part = simulate(X[sub])
    assert whole.feasible.sum() > (250 if model == variant.PAPER else 120)
    for i in (sub[0], sub[20], sub[-1], int(np.argmax(whole.grid_n)), int(np.argmin(whole.grid_n))):
        one = simulate(X[i])
        m = one.grid_n[0] + 1
        pairs = [(whole, i)] + [(part, int(k)) for k in np.flatnonzero(sub == i)]
        for other, k in pairs:
            assert one.reason[0] == other.reason[k]
            for name in ("Z", "X", "cm", "target", "grid_t"):
                assert np.array_equal(getattr(one, name)[0, :m], getattr(other, name)[k, :m]), name
            assert np.array_equal(one.angles[0, :, :m], other.angles[k, :, :m])


@pytest.mark.parametrize("model", variant.NAMES, indirect=True)
def test_scoring_without_grids_gives_the_same_scores_and_no_motion(model):
    # fitness.evaluate simulates with grids=False (the GA's call); the scores must be those of
    # the full simulation bit for bit, and the grid-less simulation refuses to make a clip.
    rng = np.random.default_rng(11)
    X = np.repeat(G.default_gene()[None], 200, 0)
    X[:, G.INDEX["stiffness"]] *= 1 + 0.08 * rng.standard_normal(200)
    X[:, G.INDEX["landing_angle"]] *= 1 + 0.04 * rng.standard_normal(200)
    full, lean = simulate(X), simulate(X, grids=False)
    assert full.feasible.sum() > (150 if model == variant.PAPER else 80)
    a, b = score(full), evaluate(X)
    for f in a.__dataclass_fields__:
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    for name in ("node_acc", "node_vacc", "node_knees", "node_fold", "node_dt",
                 "balance_residual"):
        assert np.array_equal(getattr(full, name), getattr(lean, name)), name
    assert lean.angles.shape[-1] == 0 and lean.cm.shape[1] == 0
    with pytest.raises(ParameterError, match="grids"):
        lean.motion(int(np.argmax(lean.feasible)))


def _balance_as_printed(ub, lower, lower_mass, pelvis_y, target, thigh_l, thigh_r, eta, xdot, h,
                        n_end):
    """Eq 10–13 step by step with the general upper_moment: the reference for balance.Rule."""
    B, N1 = thigh_l.shape
    Z, X, cm = np.zeros((B, N1)), np.zeros((B, N1)), np.zeros((B, N1, 3))
    z, x = np.zeros((B, 3)), np.zeros((B, 3))  # (now, −h, −2h)
    M = ub.mass + lower_mass
    for n in range(N1):
        Z[:, n], X[:, n] = z[:, 0], x[:, 0]
        arm_l, arm_r = balance.arm_angles(thigh_l[:, n], thigh_r[:, n], z[:, 0])
        u = balance.upper_moment(ub, z[:, 0], x[:, 0], arm_l, arm_r)
        base = np.stack([lower[0][:, n], lower[1][:, n], lower[2]], -1) + ub.mass[:, None] * (
            np.stack([0 * pelvis_y[:, n], pelvis_y[:, n], 0 * pelvis_y[:, n]], -1)
            + ub.spine_offset)
        cm[:, n] = (base + u) / M[:, None]  # eq 10
        zd = eta * h / xdot * (target[0][:, n] - cm[:, n, 0])  # eq 11, 13
        xd = eta * h / xdot * (target[1][:, n] - cm[:, n, 2])
        go = n < n_end
        for s, d in ((z, zd), (x, xd)):
            new = s[:, 0] + ((s[:, 0] - s[:, 1]) + (s[:, 0] - 2 * s[:, 1] + s[:, 2]) + d) / 2
            s[go] = np.stack([new, s[:, 0], s[:, 1]], -1)[go]  # eq 12 as printed
    return Z, X, cm, np.concatenate([z, x], axis=1)


def test_balance_rule_matches_eq10_to_13_as_printed_in_any_order():
    B, N1 = 5, 60
    t = np.linspace(0, 1, N1)[None, :] * np.array([1.0, 0.9, 1.1, 0.8, 1.0])[:, None]
    mass = np.array([70.0, 60.0, 80.0, 65.0, 75.0])
    ub = balance.upper_body(default_character(), np.array([1.0, 0.95, 1.05, 0.9, 1.0]), mass)
    thigh_l, thigh_r = 0.5 * np.sin(2 * np.pi * t), -0.5 * np.sin(2 * np.pi * t)
    lower = (2.0 * np.sin(2 * np.pi * t + 0.3), 20.0 + np.cos(4 * np.pi * t),
             np.array([0.0, 0.01, -0.02, 0.0, 0.03]))
    pelvis_y = 0.95 + 0.03 * np.cos(4 * np.pi * t)
    target = (0.05 * np.sin(2 * np.pi * t), 0.08 * np.sign(np.sin(2 * np.pi * t)))
    args = (ub, lower, 0.3 * mass, pelvis_y, target, thigh_l, thigh_r,
            np.array([5.0, 2.0, 8.0, 5.0, 3.0]), np.array([3.0, 1.0, 5.0, 4.0, 2.0]),
            np.full(B, 1 / 240), np.array([40, 59, 20, 59, 33]))  # unsorted grid lengths
    Z, X, cm, state = balance.simulate(*args)
    Zr, Xr, cmr, stater = _balance_as_printed(*args)
    assert np.abs(Z).max() > 1e-3 and np.abs(X).max() > 1e-3  # the trunk does move
    for a, r in ((Z, Zr), (X, Xr), (cm, cmr), (state, stater)):
        assert np.allclose(a, r, rtol=0, atol=1e-12)


def test_the_model_imports_none_of_usd_rendering_dask_or_the_command_line():
    """The one-way flow: ``import runner_usd.model`` loads numpy, not pxr, pyrender, Dask, ..."""
    import subprocess
    import sys

    code = ("import sys, runner_usd.model, runner_usd.fitness, runner_usd.evolve; "
            "bad = sorted({m.split('.')[0] for m in sys.modules} & {'pxr', 'pyrender', "
            "'OpenGL', 'dask', 'distributed', 'OpenImageIO', 'av', 'tqdm'}); print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def test_the_foot_leaves_on_its_toes_and_lands_flat(paper_model):
    # Toe-off: the ankle plantarflexes about 20-30° (Novacheck 1998); the model lands midfoot,
    # flat. In stance the foot is flat, the toe tip never goes below the ground, and the
    # pitch is continuous (a loop's seam too).
    m = simulate(G.DEFAULT).motion(0, fps=120, cycles=2)
    pos = m.joint_positions()
    for side, k in (("l", 0), ("r", 1)):
        a, t = m.joint(f"{side}_ankle"), m.joint(f"{side}_toe")
        d = pos[:, t] - pos[:, a]
        pitch = np.degrees(np.arctan2(-d[:, 1], d[:, 0]))  # ankle→toe below horizontal
        down = pitch - np.median(pitch[m.contact[:, k]])  # toes down from flat, deg
        assert np.abs(down[m.contact[:, k]]).max() < 1e-6  # flat in stance
        assert 20.0 <= down.max() <= 30.0, down.max()
        assert pos[:, t, 1].min() > -1e-9  # the toe tip stays on or above the ground
        assert np.abs(np.diff(down)).max() < 3.0  # no jump at 120 fps (3° a frame)
        td = np.flatnonzero(np.diff(m.contact[:, k].astype(int)) == 1) + 1
        assert len(td) and np.abs(down[td - 1]).max() < 1.0  # flat again for the landing


def test_knee_lift_and_arm_swing_read_the_posed_limbs():
    # knee lift: the thigh's peak angle forward of straight down, which is the model's hip
    # angle (the pelvis does not pitch); arm swing: the upper arm's range, the shoulder's
    # angle plus the trunk's lean under it (eq 11's arms hang from the leaning spine)
    sim = simulate(G.default_gene())
    m = sim.motion(0, fps=240)
    met = metrics(m)
    n = int(sim.grid_n[0]) + 1
    thigh, arm, lean = (sim.angles[0, k, :n] for k in (0, 4, 6))
    assert met["knee_lift"] == pytest.approx(np.degrees(thigh.max()), abs=0.5)
    assert met["arm_swing"] == pytest.approx(np.degrees(np.ptp(arm - lean)), abs=2.0)
    assert 40 < met["knee_lift"] < 90 and 30 < met["arm_swing"] < 90  # deg, a run's
