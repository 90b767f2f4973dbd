"""``--fitness MODULE:FUNCTION`` reaches every path that scores a gene.

The plug-in here, :func:`half_evaluate`, is the project's fitness with eval halved: a score that
no built-in path produces, so each test sees whose function scored the gene.
"""

import json

import numpy as np

from runner_usd import fitness, variant
from runner_usd import genes as G
from runner_usd.usd.gene_asset import read_gene_asset

PLUGIN = "test_fitness_plugin:half_evaluate"
DATA = __import__("pathlib").Path(__file__).parent / "data"


def half_evaluate(genes, beta=0.0):
    sc = fitness.evaluate(genes, beta)
    sc.eval = np.where(sc.feasible, sc.eval / 2, 1.0)
    return sc


def _real_eval(gene, beta=0.0):
    return float(fitness.evaluate(np.asarray(gene)[None, :], beta).eval[0])


def test_simulate_scores_with_the_plugin(cli_run, capsys):
    assert cli_run("simulate", ["--json", "--fitness", PLUGIN]) == 0
    out = json.loads(capsys.readouterr().out)
    assert np.isclose(out["scores"]["eval"], _real_eval(G.default_gene()) / 2)
    assert {"angular", "metabolic"} <= set(out["scores"])  # the parts of E_r


def test_blend_scores_with_the_plugin(cli_run, tmp_path):
    # tests/data/ramp_3ms.gene.usda and ramp_7ms.gene.usda: two evolved gene assets
    out = tmp_path / "mid.gene.usda"
    assert cli_run("blend", [str(DATA / "ramp_3ms.gene.usda"), str(DATA / "ramp_7ms.gene.usda"),
                             "--weight", "0.5", "--out", str(out), "--fitness", PLUGIN]) == 0
    a = read_gene_asset(out)
    with variant.using(a.model):  # blend runs the assets' model (these record none: paper)
        assert np.isclose(a.scores["eval"], _real_eval(a.gene, a.beta) / 2)


def test_batch_and_demo_evolve_with_the_plugin(cli_run, tmp_path, capsys):
    spec = tmp_path / "plug.toml"
    spec.write_text(f'[batch]\nseed = 3\npopulation = 12\ngenerations = 2\nformats = "none"\n'
                    f'sheet = false\nstrobe = false\nloop_cycles = 0\nfitness = "{PLUGIN}"\n'
                    '[[run]]\nname = "plug"\nspeed = 5.0\n', encoding="utf-8")
    assert cli_run("batch", [str(spec), "--out", str(tmp_path / "b"), "--serial"]) == 0
    run = json.loads((tmp_path / "b" / "plug" / "run.json").read_text())
    gene = G.as_batch(run["gene"])[0]
    assert np.isclose(run["scores"]["eval"], _real_eval(gene) / 2)
    capsys.readouterr()
    assert cli_run("demo", ["--out", str(tmp_path / "d"), "--population", "12",
                            "--generations", "2", "--no-render", "--json",
                            "--fitness", PLUGIN]) == 0
    s = json.loads(capsys.readouterr().out)
    gene = G.as_batch(s["gene"])[0]
    assert np.isclose(s["scores"]["eval"], _real_eval(gene) / 2)


def test_a_plugin_that_cannot_be_imported_is_one_line(cli_run, tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text('[batch]\nfitness = "no_such_module:evaluate"\n[[run]]\nname = "a"\n',
                    encoding="utf-8")
    assert cli_run("batch", [str(spec), "--check"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "batch.fitness" in err[0] and "no_such_module" in err[0]
    assert cli_run("simulate", ["--fitness", "no_such_module:evaluate"]) == 2
