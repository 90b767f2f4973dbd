"""``runner-usd validate``: usd-core validators plus the animation checks none of them make."""

from __future__ import annotations

import json
from pathlib import Path

from runner_usd.usd import animation
from runner_usd.usd.validate import usd_validators, validate

BAD = Path(__file__).parent / "data" / "usd_bad_anim.usda"  # every animation-data defect


def test_good_file_exits_0(tmp_path, motion, cli_run, capsys):
    path = animation.write_animation(motion, tmp_path / "run.usdc")
    assert cli_run("validate", [str(path)]) == 0
    assert capsys.readouterr().out.strip() == f"{path}: ok"


def test_usd_validators_miss_what_our_checks_find():
    from pxr import Usd

    assert usd_validators(Usd.Stage.Open(str(BAD))) == []  # why the project has its own checks
    checks = {p.check for p in validate(BAD)}
    assert checks == {"runner:timing", "runner:finite", "runner:lengths", "runner:joints",
                      "runner:timerange", "runner:unit", "runner:hemisphere", "runner:resolve"}


def test_bad_file_one_line_per_problem_exit_1(cli_run, capsys):
    assert cli_run("validate", [str(BAD)]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(validate(BAD))
    assert all(line.startswith(f"{BAD}: /") for line in lines)
    text = "\n".join(lines)
    assert "scales has no value" in text and "|q| = 1.5" in text
    assert "Anim.translations: translations arrays of length [1] for 2 joints" in text
    assert cli_run("validate", [str(BAD), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False and len(report["files"][str(BAD)]) == len(lines)


def test_unreadable_exit_2_one_line(tmp_path, motion, cli_run, capsys):
    path = animation.write_animation(motion, tmp_path / "run.usda")
    cut = tmp_path / "cut.usda"
    cut.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])  # truncated
    junk = tmp_path / "junk.usdc"
    junk.write_bytes(b"not usd at all\n")
    for f in (cut, junk, tmp_path / "missing.usda"):
        assert cli_run("validate", [str(f)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(f) in err and "Traceback" not in err


def test_broken_written_file_is_caught(tmp_path, motion):
    """Damage a real file the way a bad exporter would: drop a joint from one sample."""
    from pxr import Sdf, Vt

    path = animation.write_animation(motion, tmp_path / "run.usda")
    layer = Sdf.Layer.FindOrOpen(str(path))
    attr = Sdf.Path("/Runner/Skel/Anim.rotations")
    short = list(layer.QueryTimeSample(attr, 5))[:-1]
    layer.SetTimeSample(attr, 5, Vt.QuatfArray(short))
    layer.Save()
    problems = validate(path)
    assert [p.check for p in problems] == ["runner:lengths"]
    assert "length [17] for 18 joints" in problems[0].message
