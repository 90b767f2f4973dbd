"""``runner-usd demo``, the main job, on a small budget: everything it lists exists and is valid."""

from __future__ import annotations

import json
import os

SMALL = ["--population", "64", "--generations", "8", "--size", "96x54", "-q"]


def test_demo_writes_and_lists_every_output(tmp_path, cli_run, capsys):
    from runner_usd.usd.validate import validate

    out = tmp_path / "demo"
    assert cli_run("demo", [*SMALL, "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    files = doc["files"]
    assert {"gene", "animation", "loop", "summary", "sheet", "strobe"} <= set(files)
    for p in files.values():
        assert os.path.isfile(p), p
    for k in ("gene", "animation", "loop"):
        assert validate(files[k]) == [], k  # usd-core's validators and our animation checks
    frames = sorted(os.listdir(doc["render"]["out_dir"]))
    assert len(frames) >= 2 and all(f.endswith(".png") for f in frames)
    assert doc["scores"]["feasible"] and 0 < doc["scores"]["eval"] < 1
    assert abs(doc["metrics"]["average_velocity"] - 5.0) < 0.25
    # a second demo into the same folder is refused without --force, before any work
    assert cli_run("demo", [*SMALL, "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
