"""Batch specs: one clear line for every bad input before any work, and seeds that never move.

Fixtures: tests/data/batch_bad_toml.toml, batch_bad_key.toml, batch_bad_range.toml,
batch_bad_duplicate.toml, batch_bad_name.toml, batch_bad_type.toml, batch_tiny.toml; the
samples/batch_small.toml, samples/library.toml, samples/section5.toml and
samples/paper_model.toml and samples/natural_running.toml specs.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from runner_usd.batch import derive_seed, load, loads
from runner_usd.errors import InputError, ParameterError, RunnerError

DATA = Path(__file__).parent / "data"
SAMPLES = Path(__file__).parent.parent / "samples"


@pytest.mark.parametrize("fixture, expect", [
    ("batch_bad_toml.toml", ["not valid TOML", "line 6"]),
    ("batch_bad_key.toml", ["run[1].sped", "did you mean 'speed'"]),
    ("batch_bad_range.toml", ["run[1].speed = 40.0", "[0.3, 15] m/s"]),
    ("batch_bad_duplicate.toml", ["run[1].name = 'Jog'", "duplicates run[0].name"]),
    ("batch_bad_name.toml", ["run[0].name = '../escape'", "path separators"]),
    ("batch_bad_type.toml", ["batch.population = 'many'", "an integer"]),
])
def test_bad_spec_is_one_line_exit_2_and_nothing_written(fixture, expect, tmp_path, capsys,
                                                         cli_run):
    out = tmp_path / "out"
    assert cli_run("batch", [str(DATA / fixture), "--out", str(out), "--serial"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err and str(DATA / fixture) in err
    for e in expect:
        assert e in err
    assert not out.exists()  # checked before any work


@pytest.mark.parametrize("text, where, allowed", [
    ('[[run]]\nname="a"\nbeta=1.0', "run[0].beta", "[0, 1)"),
    ('[[run]]\nname="a"\nbeta=-0.1', "run[0].beta", "[0, 1)"),
    ('[[run]]\nname="a"\nbeta=false', "run[0].beta", "a number"),  # not β = 0
    ('[[run]]\nname="a"\neta=60', "run[0].eta", "[0, 50]"),
    ('[[run]]\nname="a"\npopulation=2', "run[0].population", "integer in [4"),
    ('[[run]]\nname="a"\ngenerations=true', "run[0].generations", "integer"),
    ('[[run]]\nname="a"\nspeed="fast"', "run[0].speed", "a number"),
    ('[[run]]\nname="a"\nspeed=nan', "run[0].speed", "finite"),
    ('[[run]]\nname="a"\nseed=-1', "run[0].seed", "[0, 2147483647]"),
    ('[[run]]\nname=".hidden"', "run[0].name", "not starting"),
    ('[[run]]\nname="a/b"', "run[0].name", "path separators"),
    ('[[run]]\nname="a b"', "run[0].name", "A-Z a-z 0-9"),
    ('[[run]]\nname="CON"', "run[0].name", "a file name"),
    ('[[run]]\nname=""', "run[0].name", "1-100 characters"),
    ('[[run]]\nname="a"\ncharacter={mass=500}', "run[0].character.mass", "[20, 200] kg"),
    ('[[run]]\nname="a"\ncharacter={mas=2}', "run[0].character.mas", "did you mean 'mass'"),
    ('[[run]]\nname="a"\nfixed={speed=3}', "run[0].fixed.speed", "unknown key"),
    ('[[run]]\nname="a"\nfixed={alpha=0.5}', "run[0].fixed.alpha", "eq 8"),
    ('[[run]]\nname="a"\nfree=["stiffness"]', "run[0].free", "leg_length, mass, eta"),
    ('[[run]]\nname="a"\nfixed={stiffness=1e4, landing_angle=0.4, alpha=0.9, swing_scale_x=1, '
     'swing_scale_y=1, swing_start_x=0, swing_start_y=-0.5}', "run[0].fixed", "one free gene"),
    ('[[run]]\nname="a"\nemotion="very brisk"', "run[0].emotion", "variant name"),
    ('[[run]]\nname="a"\nsize="big"', "run[0].size", "WIDTHxHEIGHT"),
    ('[[run]]\nname="a"\nformats="gif"', "run[0].formats", "exr, png, jpg"),
    ('[[run]]\nname="a"\ncamera="top"', "run[0].camera", "'side' or 'three-quarter'"),
    ('[[run]]\nname="a"\nframes="9:2"', "run[0].frames", "A <= B"),
    ('[[run]]\nname="a"\nfps=0', "run[0].fps", "[1, 1000]"),
    ('[[run]]\nname="a"\nformat="fbx"', "run[0].format", "'usda' or 'usdc'"),
    ('[[run]]\nname="a"\nmeters_per_unit=0', "run[0].meters_per_unit", "> 0"),
    ('[[run]]\nname="a"\nmodel="mocap"', "run[0].model", "'natural' or 'paper'"),
    ('[batch]\nspeed=99\n[[run]]\nname="a"\nspeed=3', "batch.speed", "[0.3, 15]"),
    ('[batch]\nsed=1\n[[run]]\nname="a"', "batch.sed", "did you mean 'seed'"),
    ('[batch]\n[run]\nname="a"', "run", "[[run]]"),
    ('[batch]\nseed=1', "no runs", "[[run]]"),
    ('[[run]]\nspeed=3', "run[0]", "no name"),
    ('[[run]]\nname="a"\n[[run]]\nname="A"', "run[1].name", "unique"),
    ('runs=1', "runs", "did you mean 'run'"),
])
def test_bad_values_name_the_key_path_value_and_what_is_allowed(text, where, allowed):
    with pytest.raises((InputError, ParameterError)) as e:
        loads(text, "spec.toml")
    msg = str(e.value)
    assert isinstance(e.value, RunnerError) and "\n" not in msg
    assert msg.startswith("spec.toml: ") and where in msg and allowed in msg, msg


def test_a_run_takes_batch_defaults_and_merges_tables_key_by_key():
    b = loads('[batch]\npopulation=20\nsize="64x36"\ncharacter={mass=80, leg_length=0.9}\n'
              'fixed={alpha=0.8}\n'
              '[[run]]\nname="a"\n'
              '[[run]]\nname="b"\npopulation=8\ncharacter={mass=60}\nfixed={stiffness=9000}')
    a, c = b.runs
    assert a["population"] == 20 and c["population"] == 8
    assert a["render"]["size"] == [64, 36] == c["render"]["size"]
    assert {k: c["character"][k] for k in ("leg_length", "mass")} == {"leg_length": 0.9,
                                                                      "mass": 60.0}
    assert c["character"]["body"]["name"] == "adult"  # no body named: the default adult
    assert c["fixed"] == {"stiffness": 9000.0, "alpha": 0.8}
    # the character's leg and mass and η are fixed genes of the evolution
    assert c["evolve"]["fixed"] == {"alpha": 0.8, "eta": 5.0, "leg_length": 0.9, "mass": 60.0,
                                   "stiffness": 9000.0}
    assert a["emotion"] == "beta_0"  # the default variant name follows β
    assert a["model"] == "natural"  # the default model


def test_the_paper_models_sample_runs_every_run_on_it_and_the_default_is_natural():
    # fixture: samples/paper_model.toml and samples/natural_running.toml (no model key)
    assert [r["model"] for r in load(SAMPLES / "paper_model.toml").runs] == ["paper"] * 3
    assert [r["model"] for r in load(SAMPLES / "natural_running.toml").runs] == ["natural"] * 3


def test_an_error_in_an_inherited_default_names_the_batch_key():
    with pytest.raises(ParameterError, match=r"batch\.size"):
        loads('[batch]\nsize="1x1"\n[[run]]\nname="a"', "s.toml")


def test_resolved_runs_are_plain_json_and_picklable():
    b = load(DATA / "batch_tiny.toml")
    for run in b.runs:
        assert json.loads(json.dumps(run, allow_nan=False)) == run
        assert pickle.loads(pickle.dumps(run)) == run


def test_derived_seeds_depend_on_the_batch_seed_and_name_only():
    base = '[batch]\nseed=5\n[[run]]\nname="jog"\n[[run]]\nname="sprint"\n'
    one = {r["name"]: r["seed"] for r in loads(base).runs}
    # another run added first, and the two reordered: theirs do not move
    more = ('[batch]\nseed=5\n[[run]]\nname="new"\n[[run]]\nname="sprint"\n'
            '[[run]]\nname="jog"\n')
    two = {r["name"]: r["seed"] for r in loads(more).runs}
    assert two["jog"] == one["jog"] and two["sprint"] == one["sprint"]
    assert len({one["jog"], one["sprint"], two["new"]}) == 3
    other = {r["name"]: r["seed"] for r in loads(base.replace("seed=5", "seed=6")).runs}
    assert other["jog"] != one["jog"]
    explicit = loads('[batch]\nseed=5\n[[run]]\nname="jog"\nseed=42').runs[0]
    assert explicit["seed"] == 42
    assert all(0 <= s < 2**31 for s in (*one.values(), *two.values()))


def test_derived_seeds_do_not_depend_on_the_process():
    # Python's str hash changes per process (PYTHONHASHSEED): the seed must not
    code = "from runner_usd.batch import derive_seed; print(derive_seed(5, 'jog'))"
    env = {**os.environ, "PYTHONHASHSEED": "123"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=60)
    assert int(out.stdout) == derive_seed(5, "jog")


def test_relative_out_is_resolved_against_the_spec_folder(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[batch]\nout = "shots"\n[[run]]\nname = "a"\n')
    assert Path(load(spec).out) == tmp_path / "shots"


@pytest.mark.parametrize("sample", ["batch_small.toml", "library.toml", "section5.toml",
                                    "paper_model.toml"])
def test_samples_check_and_nothing_is_written(sample, tmp_path, capsys, cli_run):
    out = tmp_path / "never"
    assert cli_run("batch", [str(SAMPLES / sample), "--check", "--out", str(out)]) == 0
    assert "ok" in capsys.readouterr().out
    assert not out.exists()


def test_check_json_lists_the_resolved_runs(capsys, cli_run):
    assert cli_run("batch", [str(DATA / "batch_tiny.toml"), "--check", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in d["runs"]] == ["jog", "brisk", "stiff_fail"]
    assert d["runs"][0] == load(DATA / "batch_tiny.toml").runs[0]


def test_missing_spec_and_missing_out_are_exit_2(tmp_path, capsys, cli_run):
    assert cli_run("batch", [str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
    assert cli_run("batch", [str(DATA / "batch_tiny.toml"), "--serial"]) == 2
    assert "--out" in capsys.readouterr().err


def test_help_has_examples():
    from runner_usd.cli import build_parser

    text = build_parser()._subparsers._group_actions[0].choices["batch"].format_help()
    assert "runner-usd batch" in text and "--render-chunks" in text and "--check" in text
