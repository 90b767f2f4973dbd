"""Gene assets: byte-stable, diffable, exact round trip, and a strict reader."""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np
import pytest
from usd_fixtures import SCORES

from runner_usd import genes
from runner_usd.errors import InputError, OutputExistsError, ParameterError
from runner_usd.usd.gene_asset import read_gene_asset, write_gene_asset
from runner_usd.usd.validate import validate

DATA = Path(__file__).parent / "data"


# The assets here carry the paper model's default gene, written and read on the paper's model
# (tests/conftest.py: paper_model); the two models meet in the model tests at the end.
pytestmark = pytest.mark.usefixtures("paper_model")


def _write(path, gene=None, **kw):
    kw.setdefault("beta", 0.2)
    kw.setdefault("scores", SCORES)
    kw.setdefault("provenance", {"seed": 1, "generation": 12, "spec": "test"})
    return write_gene_asset(path, genes.DEFAULT if gene is None else gene, **kw)


def test_byte_stable_and_one_line_diff(tmp_path):
    a = _write(tmp_path / "a.usda")
    b = _write(tmp_path / "b.usda")
    assert a.read_bytes() == b.read_bytes()
    text = a.read_text()
    assert "Gene" in text and "RunnerGeneAPI" in text
    names = [ln.split()[1] for ln in text.splitlines() if " runner:" in ln]
    assert names == sorted(names) and len(names) == genes.G + 1 + 4 + 7 + 3
    c = _write(tmp_path / "c.usda", genes.default_gene(speed=6.5))
    diff = [ln for ln in difflib.unified_diff(text.splitlines(), c.read_text().splitlines(),
                                              lineterm="", n=0) if ln[:1] in "+-"]
    assert diff == ["--- ", "+++ ", "-    double runner:gene:speed = 5",
                    "+    double runner:gene:speed = 6.5"]


def test_exact_round_trip_and_validators(tmp_path):
    from pxr import Usd

    from runner_usd.usd.validate import usd_validators

    rng = np.random.default_rng(0)
    for i in range(10):
        g = genes.LOW + rng.random(genes.G) * (genes.HIGH - genes.LOW)
        g[genes.INDEX["alpha"]] = 0.9
        p = _write(tmp_path / f"g{i}.usda", g, beta=float(rng.random() * 0.99))
        back = read_gene_asset(p)
        np.testing.assert_array_equal(back.gene, g)  # bit for bit
    assert back.scores == SCORES and back.provenance["generation"] == 12
    assert back.provenance["usdVersion"] == ".".join(map(str, Usd.GetVersion()))
    assert usd_validators(Usd.Stage.Open(str(p))) == [] and validate(p) == []


def test_refuses_overwrite_and_bad_values_before_writing(tmp_path):
    p = _write(tmp_path / "g.usda")
    with pytest.raises(OutputExistsError):
        _write(p)
    _write(p, force=True)
    with pytest.raises(ParameterError, match=r"speed = 20\.0 .*\[0\.3, 15\] m/s"):
        _write(tmp_path / "x.usda", genes.default_gene(speed=20))
    with pytest.raises(ParameterError, match="beta"):
        _write(tmp_path / "x.usda", beta=1.0)
    with pytest.raises(ParameterError, match=r"\.usda"):
        _write(tmp_path / "x.usdc")
    assert not (tmp_path / "x.usda").exists() and not (tmp_path / "x.usdc").exists()


LINE = {
    "mass": "    double runner:gene:mass = 70\n",
    "beta": "    double runner:beta = 0.2\n",
    "alpha": "    double runner:gene:alpha = 0.9\n",
    "model": '    string runner:provenance:model = "paper"\n',
}

CASES = [  # (name, old text, new text, error type, every part the one line must name)
    ("missing", LINE["mass"], "", InputError,
     ["/Gene.runner:gene:mass", "missing", "[20, 200] kg"]),
    ("wrong type", LINE["mass"], LINE["mass"].replace("double", "float"), InputError,
     ["/Gene.runner:gene:mass", "type float", "double in [20, 200] kg"]),
    ("string", LINE["mass"], '    string runner:gene:mass = "70"\n', InputError,
     ["runner:gene:mass", "type string"]),
    ("nan", LINE["mass"], LINE["mass"].replace("70", "nan"), ParameterError,
     ["/Gene.runner:gene:mass", "nan", "[20, 200] kg"]),
    ("out of range", LINE["mass"], LINE["mass"].replace("70", "500"), ParameterError,
     ["/Gene.runner:gene:mass = 500.0", "[20, 200] kg"]),
    ("beta >= 1", LINE["beta"], LINE["beta"].replace("0.2", "1"), ParameterError,
     ["/Gene.runner:beta = 1.0", "[0, 1)"]),
    ("negative beta", LINE["beta"], LINE["beta"].replace("0.2", "-0.1"), ParameterError,
     ["runner:beta = -0.1", "[0, 1)"]),
    ("alpha singular", LINE["alpha"], LINE["alpha"].replace("0.9", "0.5"), ParameterError,
     ["/Gene.runner:gene:alpha = 0.5", "singular"]),
    ("unknown model", LINE["model"], LINE["model"].replace("paper", "mocap"), ParameterError,
     ["/Gene.runner:provenance:model = 'mocap'", "'natural' or 'paper'"]),
    ("typo", LINE["mass"], LINE["mass"].replace("mass", "mas"), InputError,
     ["runner:gene:mas", "did you mean runner:gene:mass"]),
    ("sublayer", "(\n", "(\n    subLayers = [@base.usda@]\n", InputError,
     ["base.usda", "self-contained"]),
    ("no api", '    prepend apiSchemas = ["RunnerGeneAPI"]\n', "", InputError,
     ["0 prims apply RunnerGeneAPI"]),
]


@pytest.mark.parametrize("name,old,new,err,parts", CASES, ids=[c[0] for c in CASES])
def test_bad_gene_asset_one_clear_line(tmp_path, name, old, new, err, parts):
    good = _write(tmp_path / "good.usda").read_text()
    assert old in good
    bad = tmp_path / "bad.usda"
    bad.write_text(good.replace(old, new, 1))
    with pytest.raises(err) as e:
        read_gene_asset(bad)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(bad))
    for part in parts:
        assert part in msg


@pytest.mark.parametrize("content", ["not usd\n", None, b"\x00\x01PXR-USDC"],
                         ids=["text", "truncated", "binary"])
def test_not_usd_or_truncated(tmp_path, content):
    p = tmp_path / "bad.usda"
    if content is None:
        good = _write(tmp_path / "good.usda").read_text()
        content = good[: len(good) * 2 // 3]
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(InputError, match="not a readable USD file") as e:
        read_gene_asset(p)
    assert "\n" not in str(e.value) and str(p) in str(e.value)


def test_named_fixtures():
    # tests/data/usd_gene_missing.usda: no runner:gene:stiffness
    with pytest.raises(InputError, match=r"stiffness: missing; allowed: double in \[200, 200000\]"):
        read_gene_asset(DATA / "usd_gene_missing.usda")
    # tests/data/usd_gene_reference.usda: references another layer
    with pytest.raises(InputError, match=r"other_gene\.usda.*self-contained"):
        read_gene_asset(DATA / "usd_gene_reference.usda")
    assert [p.check for p in validate(DATA / "usd_gene_missing.usda")] == ["runner:gene"]


def test_reads_the_gene_of_an_animation_file(tmp_path, motion):
    from runner_usd.usd.animation import write_animation

    p = write_animation(motion, tmp_path / "run.usdc", beta=0.3, scores=SCORES)
    a = read_gene_asset(p)
    assert a.prim == "/Runner/Skel/Anim" and a.beta == 0.3
    np.testing.assert_array_equal(a.gene, motion.gene)


def test_an_asset_from_before_the_metabolic_terms_reads_with_one_line(tmp_path, caplog, cli_run,
                                                                      capsys):
    """tests/data/usd_gene_before_parts.gene.usda scores gamma, effort and eval only (no
    angular, metabolic), as assets were written before E_r had parts."""
    import logging

    src = Path(__file__).parent / "data" / "usd_gene_before_parts.gene.usda"
    with caplog.at_level(logging.WARNING):
        a = read_gene_asset(src)
    assert "angular" not in a.scores and "effort" in a.scores
    assert a.model == "paper"  # written before the natural model: it ran the paper's
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1 and str(src) in lines[0]
    assert "runner:score:angular" in lines[0] and "runner:provenance:model" in lines[0]
    # replay still rebuilds it, byte for byte the same on a second run
    out1, out2 = tmp_path / "a.usda", tmp_path / "b.usda"
    assert cli_run("replay", [str(src), "--out", str(out1)]) == 0
    assert cli_run("replay", [str(src), "--out", str(out2)]) == 0
    assert out1.read_bytes() == out2.read_bytes()


def test_an_asset_records_the_model_that_ran(tmp_path):
    from runner_usd import variant

    assert read_gene_asset(_write(tmp_path / "p.usda")).model == "paper"  # the one running
    with variant.using(variant.NATURAL):
        path = _write(tmp_path / "n.usda")
    assert 'runner:provenance:model = "natural"' in path.read_text()
    assert read_gene_asset(path).model == "natural"


def test_assets_of_two_models_do_not_mix(tmp_path):
    from runner_usd import variant
    from runner_usd.usd.gene_asset import common_model

    paper = read_gene_asset(_write(tmp_path / "p.usda"))
    with variant.using(variant.NATURAL):
        natural = read_gene_asset(_write(tmp_path / "n.usda"))
    assert common_model(paper, paper) == "paper"
    with pytest.raises(InputError, match="different models \\(paper, natural\\); allowed: gene "
                                         "assets of one model"):
        common_model(paper, natural)
