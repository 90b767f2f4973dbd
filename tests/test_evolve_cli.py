"""``runner-usd evolve`` and the optimizer benchmark, on the stand-in fitness of test_evolve."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runner_usd.cli import COMMANDS
from runner_usd.evolve import EvolveResult

STANDIN = ["--fitness", "test_evolve:standin_evaluate"]
SMALL = ["--speed", "5", "--seed", "1", "--population", "24", "--generations", "6", "-q"]


def test_evolve_is_a_registered_subcommand():
    assert COMMANDS["evolve"] == "evolve"


def test_evolve_writes_the_result_atomically_and_refuses_to_overwrite(tmp_path, cli_run, capsys):
    out = tmp_path / "run5.json"
    assert cli_run("evolve", [*SMALL, *STANDIN, "--out", str(out)]) == 0
    r = EvolveResult.load(out)
    assert r.feasible and r.spec.speed == 5.0 and r.seed == 1 and len(r.history) == 6
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run5.json"]  # checkpoint removed
    assert "best eval" in capsys.readouterr().out
    assert cli_run("evolve", [*SMALL, *STANDIN, "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert cli_run("evolve", [*SMALL, *STANDIN, "--out", str(out), "--force"]) == 0
    assert EvolveResult.load(out).to_json() == r.to_json()  # same seed, same bytes


def test_evolve_json_and_pareto(cli_run, capsys):
    assert cli_run("evolve", [*SMALL, *STANDIN, "--json", "--pareto", "--beta", "0.2"]) == 0
    doc = json.loads(capsys.readouterr().out, parse_constant=pytest.fail)
    assert doc["spec"]["pareto"] and doc["front"]["genes"] and doc["gene"]["speed"] == 5.0


def test_evolve_resume_after_interruption(tmp_path, cli_run, capsys):
    out, ck = tmp_path / "r.json", tmp_path / "r.json.ckpt.npz"
    assert cli_run("evolve", [*SMALL, *STANDIN, "--out", str(out)]) == 0
    ref = out.read_text()
    out.unlink()
    # an interrupted run: a checkpoint of 3 generations and no result
    from test_evolve import Interrupt, standin_evaluate

    from runner_usd.evolve import EvolveSpec, evolve

    with pytest.raises(KeyboardInterrupt):
        evolve(EvolveSpec(speed=5.0, population=24, generations=6), seed=1,
               evaluate=Interrupt(standin_evaluate, at=4, population=24), checkpoint=ck,
               progress=False)
    assert cli_run("evolve", [*SMALL, *STANDIN, "--out", str(out)]) == 2  # neither flag
    assert "--resume" in capsys.readouterr().err
    assert cli_run("evolve", [*SMALL, *STANDIN, "--out", str(out), "--resume"]) == 0
    assert out.read_text() == ref and not ck.exists()


@pytest.mark.parametrize("argv, words", [
    (["--beta", "1"], "beta"),
    (["--set", "stiffness"], "GENE=VALUE"),
    (["--set", "wings=2"], "wings"),
    (["--free", "speed"], "speed"),
    (["--fitness", "no_such_module:evaluate"], "no_such_module"),
    (["--out", "/no/such/dir/r.json"], "--out"),
])
def test_evolve_bad_input_is_one_line_and_exit_2(argv, words, cli_run, capsys):
    assert cli_run("evolve", [*SMALL, *STANDIN, *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and "Traceback" not in err


def test_evolve_without_a_feasible_gene_exits_1(tmp_path, cli_run, capsys):
    out = tmp_path / "none.json"
    rc = cli_run("evolve", [*SMALL, "--fitness", "test_evolve:infeasible_evaluate",
                            "--out", str(out)])
    assert rc == 1 and "no feasible gene" in capsys.readouterr().err
    assert EvolveResult.load(out).gene is None


def test_optimizer_benchmark_runs_side_by_side():
    from test_evolve import standin_evaluate

    from runner_usd.bench import optimizers

    methods = ["ours"] + [m for m in ("cma", "deap") if _installed(m)]
    res = optimizers.run(standin_evaluate, population=16, generations=4, seeds=2,
                         methods=methods)
    assert list(res["methods"]) == methods and res["budget"] == 64
    for m in methods:
        runs = res["methods"][m]["runs"]
        assert [r["seed"] for r in runs] == [0, 1]
        assert all(r["evaluations"] <= 64 and r["wall_s"] > 0 for r in runs)
    assert res["methods"]["ours"]["runs"][0]["evaluations"] == 64
    for m in methods[1:]:
        assert f"wall_{m}_over_ours" in res["ratios"]
    assert "ours" in optimizers.format_table(res)
    json.dumps(res, allow_nan=False)


def test_optimizer_benchmark_main_reports_bad_input(capsys):
    from runner_usd.bench import optimizers

    assert optimizers.main(["--methods", "ours,nope", *STANDIN]) == 2
    assert "nope" in capsys.readouterr().err


def _installed(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


def test_evolve_delivers_usd_and_describes_the_motion(tmp_path, cli_run, capsys):
    """--usd writes gene asset, animation and loop side by side; the JSON carries the Motion."""
    from runner_usd.usd import gene_asset

    out, usd = tmp_path / "r.json", tmp_path / "shot"
    argv = ["--speed", "5", "--seed", "1", "--population", "48", "--generations", "6", "-q",
            "--out", str(out), "--usd", str(usd), "--name", "r5", "--loop-cycles", "3"]
    assert cli_run("evolve", argv) == 0
    names = sorted(p.name for p in usd.iterdir())
    assert {"r5.gene.usda", "r5.usda", "r5.loop.usda"} <= set(names)
    r = EvolveResult.load(out)
    m, g = r.extra["motion"], r.extra["metrics"]
    assert m["frames"] >= 2 and m["fps"] == 24.0 and m["period_s"] > 0
    assert abs(g["average_velocity"] - 5.0) < 0.25 and g["foot_slide"] < 1e-6
    assert set(r.extra["files"]) >= {"gene", "animation", "loop"}
    gene = gene_asset.read_gene_asset(usd / "r5.gene.usda")
    assert list(gene.gene) == list(r.gene)
    capsys.readouterr()
    assert cli_run("evolve", argv) == 2  # the outputs exist: refused before evolving
    assert "exists" in capsys.readouterr().err


def test_every_optimizer_starts_from_the_same_initial_population():
    """Each method evaluates our GA's first generation first, so none ends worse than its best."""
    from test_evolve import standin_evaluate

    from runner_usd.bench import optimizers
    from runner_usd.evolve import EvolveSpec, GeneticAlgorithm
    from runner_usd.evolve.evaluation import as_scores

    spec = EvolveSpec(speed=5.0, population=64, generations=3)
    first = optimizers.initial_population(spec, 0)
    np.testing.assert_array_equal(first, GeneticAlgorithm(spec, 0).ask())
    start = float(as_scores(standin_evaluate(first, 0.0), len(first))["eval"].min())
    assert np.isfinite(start)  # the first generation holds feasible genes
    methods = ["ours"] + [m for m in ("cma", "deap") if _installed(m)]
    res = optimizers.run(standin_evaluate, population=64, generations=3, seeds=1,
                         methods=methods)
    for m in methods:
        assert res["methods"][m]["runs"][0]["best_eval"] <= start, m
