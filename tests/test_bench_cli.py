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


def _bench_json(capsys, *argv):
    """``runner-usd bench --json NAME ARGV...``: exit 0 and the JSON it printed (nothing else)."""
    assert main(["bench", "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_bench_usd_write_quick_json_reports_both_baselines(capsys):
    r = _bench_json(capsys, "usd-write", "--quick")
    assert r["frames"] == 1000 and r["joints"] == 18
    # a fair race: every writer authors the same layer, ours with two travel samples
    assert r["same_samples"] and r["travel_samples"] == 2
    for way in ("numpy", "gf"):  # both reference writers, the whole file and the samples alone
        assert r[f"{way}_ratio"] == pytest.approx(r[f"{way}_s"] / r["ours_s"])
        assert r[f"{way}_samples_ratio"] > 0


def test_bench_retarget_quick_json(capsys):
    r = _bench_json(capsys, "retarget", "--quick")
    assert r["frames"] == 500 and r["rig_joints"] == 60 and r["ratio"] > 0


def test_bench_realism_quick_json(capsys):
    r = _bench_json(capsys, "realism", "--quick", "--model", "paper")  # --model among its own
    assert [s["speed"] for s in r["speeds"]] == [5.0] and r["seeds"] == [0]
    assert r["speeds"][0]["rows"] and r["model"] == "paper"


def test_bench_optimizers_quick_json(capsys):
    # only our GA: pycma and DEAP come with the [bench] extra, not with [test]
    r = _bench_json(capsys, "optimizers", "--quick", "--methods", "ours")
    assert list(r["methods"]) == ["ours"] and 0 < r["methods"]["ours"]["best_eval"] < 1
    assert (r["population"], r["generations"]) == (32, 5)


def test_bench_render_quick_json(capsys):
    r = _bench_json(capsys, "render", "--quick")
    assert list(r["sizes"]) == ["320x180"] and r["sizes"]["320x180"]["frames"] == 4
    assert r["sizes"]["320x180"]["fps"] > 0


def test_bench_farm_quick_json_with_the_light_stages(capsys):
    # the farm's stand-in stages keep this to seconds; the real stages' speed-up is the
    # benchmark's own business (the same code path past the stages)
    r = _bench_json(capsys, "farm", "--quick", "--stages", "selftest", "--profile", "evolution")
    e = r["evolution"]
    assert list(r) == ["evolution"] and e["runs"] == 2 and e["ok_runs"] == 2
    assert e["identical"] and e["speedup"] > 0 and e["threads_per_worker"] == 1
    assert set(e["batch_s"]) == {"1", "2"} and e["limit"]


def test_bench_json_may_come_after_the_benchmarks_own_options(capsys):
    assert main(["bench", "usd-write", "--quick", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == 1000
