"""Bodies as data: presets, body files, the body through evolve, USD, replay, blend and ramp."""

from __future__ import annotations

import json

import numpy as np
import pytest

from runner_usd import bodies
from runner_usd.character import SPRING_RATIO, Character, default_character
from runner_usd.errors import RunnerError


@pytest.mark.parametrize("name", bodies.PRESETS)
def test_every_preset_is_a_whole_body_that_round_trips_exactly(name):
    b = bodies.preset(name)
    assert b.name == name
    assert sum(s.mass_fraction for s in b.segments) == pytest.approx(1.0, abs=1e-12)
    assert b.rest_positions[b.index("head"), 1] == pytest.approx(b.height)
    again = bodies.from_data(json.loads(b.to_json()))
    assert again == b and again.content_hash() == b.content_hash()
    np.testing.assert_array_equal(again.rest_positions, b.rest_positions)


def test_presets_differ_where_they_should():
    adult, child, heavy, tall, long_legs = (bodies.preset(n) for n in bodies.PRESETS)
    assert len({b.content_hash() for b in (adult, child, heavy, tall, long_legs)}) == 5
    assert adult == default_character()
    # an 8-year-old (CDC 50th percentiles) with relatively shorter legs and a heavier head
    assert (child.height, child.mass) == (1.28, 25.6)
    assert child.leg_length / child.height < adult.leg_length / adult.height
    head = {b.name: next(s.mass_fraction for s in b.segments if s.name == "head")
            for b in (adult, child)}
    assert head["child"] == 0.12 and head["adult"] == 0.081
    # heavy: same skeleton, more mass; the paper's long legs: a spring of 1.75 m
    np.testing.assert_array_equal(heavy.rest_positions, adult.rest_positions)
    assert heavy.mass == 100.0 and heavy.content_hash() != adult.content_hash()
    assert SPRING_RATIO * long_legs.leg_length == pytest.approx(1.75)
    upper = adult.index("neck")
    lift = long_legs.rest_positions[upper, 1] - adult.rest_positions[upper, 1]
    assert long_legs.rest_positions[adult.index("head"), 1] - lift == pytest.approx(1.75)


def test_the_hash_ignores_the_name_only():
    a = default_character()
    assert a.renamed("hero").content_hash() == a.content_hash()
    assert a.renamed("hero") != a  # equality is of the whole record


def test_a_body_file_scales_segments_and_masses(tmp_path):
    # fixture: written here, hero.body.toml
    f = tmp_path / "hero.body.toml"
    f.write_text('height = 1.82\nmass = 78.0\n[segments]\nthigh = 0.45\nshank = 0.43\n'
                 'foot = 0.27\n[mass_fractions]\nhead = 0.07\n')
    b = bodies.load_body(f)
    assert b.name == "hero" and b.mass == 78.0
    assert b.thigh == pytest.approx(0.45) and b.shank == pytest.approx(0.43)
    toe = b.rest_positions[b.index("l_toe")] - b.rest_positions[b.index("l_ankle")]
    assert toe[0] == pytest.approx(0.27 * 0.75)
    fr = {s.name: s.mass_fraction for s in b.segments}
    assert fr["head"] == 0.07 and sum(fr.values()) == pytest.approx(1.0)
    assert bodies.resolve(str(f)) == b
    j = tmp_path / "hero.json"  # what gene assets store reads back as a body file too
    j.write_text(b.to_json())
    assert bodies.load_body(j).content_hash() == b.content_hash()


@pytest.mark.parametrize("text, where", [
    ("height = 9.0\n", "height"),
    ("mass = -3\n", "mass"),
    ("preset = \"giant\"\n", "giant"),
    ("hight = 1.8\n", "hight"),
    ("[mass_fractions]\nwing = 0.1\n", "mass_fractions.wing"),
    ("[segments]\nneck = 0.1\n", "segments.neck"),
    ("height = [1.8]\n", "height"),
])
def test_a_bad_body_file_is_one_line_naming_the_file_and_key(tmp_path, text, where):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(RunnerError) as e:
        bodies.load_body(f)
    msg = str(e.value)
    assert "\n" not in msg and str(f) in msg and where in msg, msg


def test_an_unknown_character_name_lists_the_presets():
    with pytest.raises(RunnerError) as e:
        bodies.resolve("hobbit", "--character")
    assert "adult, child, heavy, tall, long_legs" in str(e.value)


def test_evolve_runs_every_gene_on_the_body_it_is_given():
    from runner_usd.evolve import EvolveSpec, evolve
    from runner_usd.evolve.evaluation import score_gene

    child = bodies.preset("child")
    r = evolve(EvolveSpec(speed=3.0, population=48, generations=8), seed=0, progress=False,
               character=child)
    assert r.gene is not None and r.fixed["leg_length"] == pytest.approx(child.spring_length)
    assert r.fixed["mass"] == child.mass and r.body == child
    on_child = score_gene(r.gene, character=child)["eval"]
    assert on_child == pytest.approx(r.scores["eval"], rel=1e-12)
    # the same gene on the adult's proportions (scaled to the child's leg) scores otherwise
    assert score_gene(r.gene)["eval"] != pytest.approx(on_child, rel=1e-9)
    assert type(r).from_json(r.to_json()).body == child


def test_a_fitness_without_a_character_parameter_serves_the_adult_only():
    from runner_usd.evolve.evaluation import on_body

    def adult_only(genes, beta):
        return None

    assert on_body(adult_only, default_character()) is adult_only
    with pytest.raises(RunnerError, match="character="):
        on_body(adult_only, bodies.preset("tall"))


@pytest.fixture(scope="module")
def child_run(tmp_path_factory):
    """A child's evolved run delivered to USD (kid.gene.usda, kid.usda, kid.loop.*)."""
    from runner_usd.cli import main

    d = tmp_path_factory.mktemp("kid")
    assert main(["evolve", "--speed", "3", "--character", "child", "--population", "32",
                 "--generations", "6", "--usd", str(d), "--name", "kid", "-q"]) == 0
    return d


def test_gene_assets_record_the_body_and_replay_is_byte_identical(child_run, cli_run):
    from runner_usd.usd import gene_asset

    asset = gene_asset.read_gene_asset(child_run / "kid.gene.usda")
    assert asset.character == bodies.preset("child")
    text = (child_run / "kid.usda").read_text()
    assert 'runner:character:hash = "' + asset.character.content_hash() + '"' in text
    before = {p.name: p.read_bytes() for p in child_run.iterdir()}
    assert cli_run("replay", [str(child_run / "kid.gene.usda"), "--force", "-q"]) == 0
    assert (child_run / "kid.usda").read_bytes() == before["kid.usda"]


def test_an_edited_body_no_longer_matches_its_hash(child_run, tmp_path, cli_run, capsys):
    src = (child_run / "kid.gene.usda").read_text()
    bad = tmp_path / "edited.gene.usda"
    bad.write_text(src.replace('"mass":25.6', '"mass":30.0'))
    assert bad.read_text() != src
    assert cli_run("replay", [str(bad), "--out", str(tmp_path / "x.usda")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "runner:character:hash" in err and "does not match" in err


def test_blend_and_ramp_refuse_two_bodies(child_run, tmp_path, cli_run, capsys):
    from runner_usd.usd import gene_asset

    kid = gene_asset.read_gene_asset(child_run / "kid.gene.usda")
    adult = tmp_path / "adult.gene.usda"
    gene_asset.write_gene_asset(adult, kid.gene, beta=0.0)  # same genes, the default body
    for cmd, extra in (("blend", ["-w", "0.5", "--out", str(tmp_path / "b.gene.usda")]),
                       ("ramp", ["--out", str(tmp_path / "r.usda")])):
        assert cli_run(cmd, [str(child_run / "kid.gene.usda"), str(adult), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "different bodies" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adult.gene.usda"]


def test_a_batch_run_names_its_body(tmp_path):
    from runner_usd.batch.batch_spec import loads

    (tmp_path / "hero.toml").write_text("height = 1.9\nmass = 85\n")
    b = loads('[[run]]\nname="kid"\nspeed=3.0\ncharacter="child"\n'
              '[[run]]\nname="hero"\nspeed=3.0\ncharacter={body="hero.toml", mass=90}\n',
              path=str(tmp_path / "spec.toml"))
    kid, hero = b.runs
    child = bodies.preset("child")
    assert Character.from_dict(kid["character"]["body"]) == child
    assert kid["evolve"]["fixed"]["leg_length"] == pytest.approx(child.spring_length)
    assert hero["character"]["body"]["height"] == 1.9 and hero["evolve"]["fixed"]["mass"] == 90


def test_a_short_legged_body_gets_its_own_gait_scaled_as_dynamic_similarity_says():
    """At equal Froude number ẋ²/(g·l), cadence scales with √(g/l) and stride with l
    (Alexander & Jayes 1983, J Zool 201:135–152; children's running follows it, Schepens,
    Willems & Cavagna 1998, J Physiol 509:927–940): the child evolves its own quicker, shorter
    steps, not the adult's stretched ones. Measured at 5 m/s for the adult (seeds 0, 1): the
    ratios land within 2 % of the prediction."""
    from runner_usd.evolve import EvolveSpec, evolve

    adult, child = bodies.preset("adult"), bodies.preset("child")
    k = child.spring_length / adult.spring_length
    cadence, stride = [], []
    for seed in (0, 1):
        ra = evolve(EvolveSpec(speed=5.0, population=128, generations=40), seed=seed,
                    progress=False)
        rc = evolve(EvolveSpec(speed=round(5.0 * np.sqrt(k), 4), population=128,
                               generations=40), seed=seed, progress=False, character=child)
        ma, mc = ra.describe()["metrics"], rc.describe()["metrics"]
        cadence.append(mc["step_frequency"] / ma["step_frequency"])
        stride.append(mc["stride_length"] / ma["stride_length"])
    assert np.mean(cadence) == pytest.approx(1 / np.sqrt(k), rel=0.06), cadence
    assert np.mean(stride) == pytest.approx(k, rel=0.06), stride
    assert min(cadence) > 1.08  # quicker steps than the adult's, every seed


def test_the_default_gene_is_the_default_bodys_own():
    from runner_usd import genes

    adult = default_character()
    assert genes.DEFAULT[genes.INDEX["leg_length"]] == adult.spring_length
    np.testing.assert_array_equal(genes.scaled_default(adult.spring_length, adult.mass),
                                  genes.default_gene())
    kid = bodies.preset("child")
    g = genes.scaled_default(kid.spring_length, kid.mass)
    k = kid.spring_length / adult.spring_length
    assert g[genes.INDEX["swing_start_y"]] == pytest.approx(k * genes.default_gene()[
        genes.INDEX["swing_start_y"]])
    assert g[genes.INDEX["landing_angle"]] == genes.default_gene()[genes.INDEX["landing_angle"]]


def test_replay_and_blend_can_run_the_genes_on_another_body(child_run, tmp_path, cli_run):
    from pxr import Usd

    from runner_usd.usd import gene_asset

    src = str(child_run / "kid.gene.usda")
    # fixture: written here, bighead.toml: the child with a heavier head (same legs and mass)
    (tmp_path / "bighead.toml").write_text('preset = "child"\n[mass_fractions]\nhead = 0.14\n')
    body = bodies.load_body(tmp_path / "bighead.toml")
    out = tmp_path / "bighead.usda"
    assert cli_run("replay", [src, "--character", str(tmp_path / "bighead.toml"), "--out",
                              str(out), "-q"]) == 0
    stage = Usd.Stage.Open(str(out))
    anim = stage.GetPrimAtPath("/Runner/Skel/Anim")
    assert anim.GetAttribute("runner:character:hash").Get() == body.content_hash()
    assert out.read_bytes() != (child_run / "kid.usda").read_bytes()  # another body's motion
    # on a body whose legs the genes do not fit, no steady run: exit 1, nothing written
    assert cli_run("replay", [src, "--character", "adult", "--out", str(tmp_path / "a.usda"),
                              "-q"]) == 1
    assert not (tmp_path / "a.usda").exists()
    blended = tmp_path / "b.gene.usda"
    assert cli_run("blend", [src, src, "-w", "0.5", "--character", str(tmp_path / "bighead.toml"),
                             "--out", str(blended), "-q"]) == 0
    assert gene_asset.read_gene_asset(blended).character == body
