"""The natural model's departures besides the foot (runner_usd.variant): eq 7's blends
joined to the stances' rates, a leg that is cheaper to swing as it folds, and the switch
between the natural model and the paper's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from runner_usd import fitness, variant
from runner_usd import genes as G
from runner_usd.character import default_character
from runner_usd.errors import ParameterError
from runner_usd.model import legs, simulate

SAMPLES = Path(__file__).parent.parent / "samples"

# A 5 m/s gene with a steady cycle on the natural model (none on the paper's fixed foot) and a
# folded swing (L⃗y −0.45 m).
GENE = dict(stiffness=14000.0, landing_angle=0.26, alpha=0.7, swing_scale_x=1.5,
            swing_scale_y=0.3, swing_start_x=-0.15, swing_start_y=-0.45)
# A 5 m/s gene with a steady cycle on the paper's fixed foot.
PAPER_GENE: dict = {}  # the paper model's default gene


def _rates(sim, delta=1e-6):
    """One-sided rates of the four leg angles just before and just after each phase switch,
    (2, W, 4) rad/s: rows takeoff 0, touchdown 0, takeoff 1, touchdown 1; columns thigh and
    knee of the left leg, then of the right."""
    st = sim.steps
    to = st.t0 + st.ts
    t_sw = np.stack([to[:, 0], to[:, 0] + st.T[:, 0], to[:, 1], to[:, 1] + st.T[:, 1]], axis=1)
    t = np.concatenate([t_sw - delta, t_sw, t_sw + delta], axis=1)
    k = st.kinematics(t)
    geo = sim.geometry
    thigh, _, knee = legs.leg_angles(k["phi"], k["d"], geo.thigh[:, None, None],
                                     geo.shank[:, None, None])
    ang = np.stack([thigh[..., 0], knee[..., 0], thigh[..., 1], knee[..., 1]], axis=-1)[0]
    a, b, c = np.split(ang, 3)
    return np.stack([(b - a) / delta, (c - b) / delta])


def _jump(sim):
    """|rate after − rate before| at each switch and leg angle, (W, 4) rad/s."""
    before, after = _rates(sim)
    return np.abs(after - before)


@pytest.mark.parametrize("model", [variant.NATURAL], indirect=True)
def test_the_blends_start_at_the_stances_rates_and_the_swing_lands_on_its_own(model):
    sim = simulate(G.default_gene(**GENE)[None], grids=False)
    assert sim.feasible[0], sim.reason_names()
    jump = _jump(sim)
    # takeoff (rows 0, 2): every leg angle leaves the stance at the rate it had (to the
    # rates' one-sided difference, O(δ·θ̈))
    assert jump[[0, 2]].max() < 0.01, jump
    # touchdown: the swinging leg (left at the touchdown ending step 0's flight, right after
    # step 1's) goes on at its rate; the landing leg's knee takes the impact
    assert jump[1, :2].max() < 0.01 and jump[3, 2:].max() < 0.01, jump
    assert jump[1, 3] > 5 and jump[3, 1] > 5, jump  # rad/s


def test_the_papers_blends_jump_at_takeoff(paper_model):
    sim = simulate(G.default_gene(**PAPER_GENE)[None], grids=False)
    assert sim.feasible[0], sim.reason_names()
    jump = _jump(sim)
    assert jump[[0, 2]].max() > 5  # rad/s: eq 7 starts each flight at a rate of its own


def test_a_folded_leg_has_less_inertia_about_the_hip():
    body = default_character()
    A, B = body.swing_inertia()
    assert A + B == pytest.approx(body.inertia_about("l_hip", 2), rel=0.01)  # straight: at rest
    assert 0.55 < A / (A + B) < 0.7  # folded to 90°: about 60 % (Winter's segments)


@pytest.mark.parametrize("model", [variant.NATURAL], indirect=True)
def test_the_swing_costs_less_on_a_folded_leg(model):
    g = np.stack([G.default_gene(**GENE), G.default_gene(**dict(GENE, swing_start_y=-0.7))])
    sim = simulate(g, grids=False)
    assert sim.feasible.all(), sim.reason_names()
    fold = sim.node_fold
    assert ((fold > 0) & (fold <= 1 + 1e-12)).all()
    # the share is that of the knees' flexion at the same nodes (the fold cost reads those)
    A, B = sim.character.swing_inertia()
    assert np.allclose(fold, (A + B * np.cos(sim.node_knees)) / (A + B), rtol=0, atol=1e-15)
    assert sim.node_knees.max() > 1.5  # rad: the swing knee folds past 85°
    with variant.using(variant.PAPER):  # the same runs, each swing at the straight leg's cost
        flat = fitness.metabolic(simulate(g, grids=False))["swing"]
    share = fitness.metabolic(sim)["swing"] / flat
    assert (share < 1).all() and share[0] < share[1]  # the more folded swing costs less


def test_the_model_switch_is_checked_scoped_and_restored():
    before = variant.current()
    assert variant.current() == before == variant.NATURAL and variant.natural()  # the default
    with variant.using(variant.PAPER):
        assert variant.current() == variant.PAPER and not variant.natural()
        with variant.using(variant.NATURAL):
            assert variant.natural()
        assert variant.current() == variant.PAPER
    assert variant.current() == before
    with pytest.raises(ParameterError, match="model = 'mocap' is not allowed; allowed: "):
        with variant.using("mocap"):
            pass
    assert variant.current() == before


@pytest.mark.parametrize("model", variant.NAMES)
def test_a_run_replays_byte_identically_on_its_own_model(tmp_path, cli_run, model):
    from runner_usd.usd import delivery, gene_asset

    with variant.using(model):
        gene = G.default_gene(**(GENE if model == variant.NATURAL else {}))
        sim = simulate(gene[None])
        files = delivery.write_delivery(tmp_path, "run5", sim.motion(0, fps=24.0),
                                        provenance={"seed": 0, "spec": "test"})
    assert gene_asset.read_gene_asset(files["gene"]).model == model
    other = variant.PAPER if model == variant.NATURAL else variant.NATURAL
    with variant.using(other):  # the replay runs the asset's model, not the one running
        out = tmp_path / "replayed.usda"
        assert cli_run("replay", [str(files["gene"]), "--out", str(out)]) == 0
        assert out.read_bytes() == files["animation"].read_bytes()
        # where the same gene has no steady cycle at all
        assert not simulate(gene[None], grids=False).feasible[0]


def test_a_checkpoint_resumes_only_on_the_model_that_wrote_it(tmp_path):
    from runner_usd.errors import InputError
    from runner_usd.evolve import EvolveSpec
    from runner_usd.evolve.algorithm import GeneticAlgorithm

    ck = tmp_path / "run.ckpt.npz"
    spec, body = EvolveSpec(speed=5.0, population=8, generations=2), default_character()
    with variant.using(variant.PAPER):
        GeneticAlgorithm(spec, 0, body).save(ck)
        assert GeneticAlgorithm.load(ck, spec, 0, body).generation == 0
    assert variant.natural()  # the default
    with pytest.raises(InputError, match="checkpoint model = 'paper' is not allowed; "
                                         "allowed: a checkpoint of the 'natural' model"):
        GeneticAlgorithm.load(ck, spec, 0, body)


def test_a_batch_run_on_the_natural_model_records_it(tmp_path, cli_run):
    spec = tmp_path / "nat.toml"
    spec.write_text('[batch]\nseed = 1\npopulation = 16\ngenerations = 3\nformats = "none"\n'
                    'sheet = false\nstrobe = false\nloop_cycles = 0\n'
                    '[[run]]\nname = "nat"\nspeed = 5.0\nmodel = "natural"\n')
    assert cli_run("batch", [str(spec), "--out", str(tmp_path / "out"), "--serial", "-q"]) == 0
    from runner_usd.usd import gene_asset

    asset = gene_asset.read_gene_asset(tmp_path / "out" / "nat" / "nat.gene.usda")
    assert asset.model == variant.NATURAL
    with variant.using(variant.NATURAL):  # the gene is the natural model's and runs on it
        assert simulate(asset.gene[None], grids=False).feasible[0]


def test_each_model_has_a_default_gene_that_runs_on_it():
    assert set(G.MODEL_DEFAULTS) == set(variant.NAMES)
    for name in variant.NAMES:
        with variant.using(name):
            sim = simulate(G.default_gene(name)[None], grids=False)
            assert sim.feasible[0], (name, sim.reason_names())
            assert np.array_equal(G.default_gene(), G.default_gene(name))  # the one that runs
    with variant.using(variant.NATURAL):  # the paper's default has no cycle on the rolling foot
        assert not simulate(G.default_gene(variant.PAPER)[None], grids=False).feasible[0]
    with pytest.raises(ParameterError, match="model = 'mocap' is not allowed"):
        G.default_gene("mocap")
    assert G.default_gene("natural", speed=4.5)[G.INDEX["speed"]] == 4.5


def test_a_knee_folded_past_its_range_is_infeasible_on_the_natural_model():
    from runner_usd.model.simulate import KNEE_RANGE, REASONS

    # the natural default gene with the lifted foot drawn up behind the hip: a knee past 150°
    g = np.stack([G.default_gene("natural"),
                  G.default_gene("natural", swing_start_x=-0.35, swing_start_y=-0.2)])
    with variant.using(variant.NATURAL):
        sim = simulate(g)
    assert sim.feasible[0] and REASONS[sim.reason[1]] == "knee_range", sim.reason_names()
    knees = sim.angles[0, [1, 3]]  # the feasible run's knees stay within the range
    assert knees.max() < KNEE_RANGE
    with variant.using(variant.PAPER):  # the paper's legs have no range: the knee is not why
        assert REASONS[simulate(g[1:], grids=False).reason[0]] != "knee_range"


def test_simulate_runs_each_models_own_default_gene(cli_run, capsys):
    import json

    for name in variant.NAMES:
        assert cli_run("simulate", ["--model", name, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["feasible"] and out["gene"] == G.to_dict(G.default_gene(name))
    with pytest.raises(SystemExit) as e:  # argparse's own check: one line, exit 2
        cli_run("simulate", ["--model", "mocap"])
    assert e.value.code == 2 and "invalid choice: 'mocap'" in capsys.readouterr().err


@pytest.mark.parametrize("model", [variant.NATURAL], indirect=True)
def test_the_natural_default_is_a_human_run_at_5_ms(model):
    # every realism metric of runner_usd.realism inside its published band at 5 m/s (the
    # paper's model crouches to 70–85°)
    from runner_usd.realism import RANGES, gait_summary

    gait = gait_summary(simulate(G.default_gene(model)[None]))
    outside = {k: (round(gait[k], 3), band) for k, band in RANGES[5.0].items()
               if not band[0] <= gait[k] <= band[1]}
    assert not outside, outside


def test_the_papers_figure_specs_run_on_the_papers_model(cli_run, capsys):
    # fixture: samples/fig11_balance_5ms.toml names [model] variant = "paper"
    from runner_usd import run_spec

    spec = SAMPLES / "fig11_balance_5ms.toml"
    sp = run_spec.load(spec)
    assert sp.variant == variant.PAPER and variant.natural()  # the default runs meanwhile
    assert sp.simulate().feasible[0] and not simulate(sp.gene[None]).feasible[0]
    assert cli_run("simulate", ["--spec", str(spec), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["feasible"]
    assert cli_run("simulate", ["--spec", str(spec), "--model", "natural"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'paper', the model" in err[0], err


def test_a_spec_naming_an_unknown_model_is_one_line(tmp_path):
    # fixture: samples/fig06_one_leg.toml with its [model] variant changed
    from runner_usd import run_spec

    bad = tmp_path / "bad.toml"
    bad.write_text((SAMPLES / "fig06_one_leg.toml").read_text().replace('variant = "paper"',
                                                                        'variant = "mocap"'))
    with pytest.raises(ParameterError, match=r"bad.toml \[model\]: variant = 'mocap' is not "
                                             r"allowed; allowed: 'natural' or 'paper'"):
        run_spec.load(bad)
