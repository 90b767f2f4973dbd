"""The render benchmark runs and reports what it measured (no timed assertions)."""

from __future__ import annotations

import math

from runner_usd.bench import render as bench


def test_bench_render_reports_side_by_side(capsys):
    r = bench.run(sizes=[(160, 90)], frames=3, rounds=1)
    v = r["sizes"]["160x90"]
    for k in ("static_s", "render_s", "pipeline_s", "fps", "ratio", "render_ratio", "movie_s",
              "movie_ratio", "hard_s", "soft_ratio"):
        assert math.isfinite(v[k]) and v[k] > 0, k
    assert r["gl"]["platform"] in ("egl", "osmesa")
    assert all(k in bench.report(r) for k in ("pipe/static", "movie/pipe", "soft/hard"))
    assert bench.main(["--sizes", "160x90", "--frames", "2", "--rounds", "1", "--json"]) == 0
    assert '"ratio"' in capsys.readouterr().out
