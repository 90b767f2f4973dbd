"""``runner-usd bench``: every benchmark has --help and --quick, and --json prints JSON."""

from __future__ import annotations

import json

import pytest

from runner_usd.cli import main
from runner_usd.cli.bench import BENCHES


@pytest.mark.parametrize("name", sorted(BENCHES))
def test_every_benchmark_prints_help_without_running(name, capsys):
    with pytest.raises(SystemExit) as e:
        main(["bench", name, "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "--quick" in out and "usage:" in out


def test_bench_model_quick_json(capsys):
    assert main(["bench", "--json", "model", "--quick"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert [row["batch"] for row in r["rows"]] == [1, 256]
    assert all(row["ratio_vs_one_at_a_time"] > 0 for row in r["rows"])
