"""Integration with the real model: deliver a simulated run, replay it, loop it, blend genes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runner_usd import genes
from runner_usd.model import simulate
from runner_usd.usd import delivery, gene_asset
from runner_usd.usd.validate import validate

SCORES = {"gamma": 0.5, "effort": 0.25, "eval": 0.4, "feasible": True}


def _skel_world(path, frames):
    from pxr import Usd, UsdGeom, UsdSkel

    st = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(st.GetDefaultPrim()), Usd.PrimDefaultPredicate)
    sq = cache.GetSkelQuery(UsdSkel.Skeleton(st.GetPrimAtPath("/Runner/Skel")))
    w = [np.array(sq.ComputeJointWorldTransforms(UsdGeom.XformCache(f))).reshape(-1, 4, 4)
         for f in range(frames)]
    return np.swapaxes(np.array(w), -1, -2)


@pytest.fixture(scope="module")
def delivered(tmp_path_factory):
    d = tmp_path_factory.mktemp("deliver")
    gene = genes.default_gene(speed=5.0)
    sim = simulate(gene[None, :])
    assert sim.feasible[0]
    m = sim.motion(0, fps=24.0, cycles=1)
    from runner_usd.gait import metrics

    gait = metrics(sim.motion(0, fps=240.0))  # as the toolkit computes them
    assert all(np.isfinite(v) for v in gait.values())
    files = delivery.write_delivery(d, "run5", m, beta=0.2, scores=SCORES,
                                    provenance={"seed": 1, "generation": 9, "spec": "test"},
                                    metrics=gait,
                                    delivery=delivery.Delivery(loop_cycles=4))
    return d, sim, m, files, gait


def test_delivered_files_are_valid_and_match_the_model(delivered):
    d, sim, m, files, _ = delivered
    assert set(files) == {"gene", "animation", "loop", "clip", "manifest"}
    for p in files.values():
        assert validate(p) == [], [x.line(p) for x in validate(p)]
    np.testing.assert_allclose(_skel_world(files["animation"], m.num_frames),
                               m.world_matrices(), atol=1e-5)
    # the looped run equals a directly simulated 4-cycle run
    m4 = sim.motion(0, fps=24.0, cycles=4)
    np.testing.assert_allclose(_skel_world(files["loop"], m4.num_frames), m4.world_matrices(),
                               atol=1e-4)
    a = gene_asset.read_gene_asset(files["gene"])
    np.testing.assert_array_equal(a.gene, m.gene)


def test_replay_is_byte_identical(delivered, tmp_path, cli_run, capsys):
    d, _, _, files, _ = delivered
    out = tmp_path / "replayed.usda"
    assert cli_run("replay", [str(files["gene"]), "--out", str(out)]) == 0
    assert out.read_bytes() == files["animation"].read_bytes()
    assert cli_run("replay", [str(files["gene"]), "--out", str(out)]) == 2  # exists
    assert "exists" in capsys.readouterr().err
    assert cli_run("replay", [str(files["gene"]), "--out", str(tmp_path / "z.usdc"),
                              "--up-axis", "Z", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert validate(summary["files"]["animation"]) == []


def test_replay_bad_gene_asset_exit_2(tmp_path, cli_run, capsys):
    bad = tmp_path / "bad.gene.usda"
    bad.write_text("#usda 1.0\ndef Scope \"Gene\" {\n")  # truncated
    assert cli_run("replay", [str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err
    assert list(tmp_path.iterdir()) == [bad]


def test_inspect(delivered, cli_run, capsys):
    _, _, _, files, gait = delivered
    for f in (files["gene"], files["animation"], files["loop"]):
        assert cli_run("inspect", [str(f), "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["genes"]["speed"] == 5.0 and d["beta"] == 0.2
        assert d["metrics"] == gait  # exact: floats round-trip through the files
    assert cli_run("inspect", [str(files["gene"])]) == 0
    assert "landing_angle" in capsys.readouterr().out


def test_blend(tmp_path, cli_run, capsys, paper_model):
    # the paper model's default gene at 5 and 7 m/s, whose blends have steady cycles on it
    from runner_usd.cli.blend import blend_genes

    a = gene_asset.write_gene_asset(tmp_path / "a.gene.usda", genes.default_gene(speed=5.0))
    b = gene_asset.write_gene_asset(tmp_path / "b.gene.usda", genes.default_gene(speed=7.0),
                                    beta=0.4)
    out = tmp_path / "mid.gene.usda"
    assert cli_run("blend", [str(a), str(b), "-w", "0.5", "--out", str(out)]) == 0
    mid = gene_asset.read_gene_asset(out)
    assert mid.gene[genes.INDEX["speed"]] == pytest.approx(6.0)
    assert mid.beta == pytest.approx(0.2) and mid.scores["feasible"] is True
    np.testing.assert_array_equal(blend_genes(genes.DEFAULT, mid.gene, 0.0), genes.DEFAULT)
    k = genes.INDEX["stiffness"]
    g = blend_genes(genes.default_gene(stiffness=1e3), genes.default_gene(stiffness=1e5), 0.5)
    assert g[k] == pytest.approx(1e4)  # geometric
    # a blend that lands on the eq 8 singularity is reported and not written
    a2 = gene_asset.write_gene_asset(tmp_path / "a2.gene.usda", genes.default_gene(alpha=0.3))
    b2 = gene_asset.write_gene_asset(tmp_path / "b2.gene.usda", genes.default_gene(alpha=0.7))
    capsys.readouterr()
    out2 = tmp_path / "bad.gene.usda"
    assert cli_run("blend", [str(a2), str(b2), "-w", "0.5", "--out", str(out2)]) == 1
    assert "alpha" in capsys.readouterr().err and not out2.exists()
