"""The batch review page, opened in a real browser (headless Chromium).

A tiny batch (tests/data/batch_page.toml: two runs with movies, one that fails) is run for real;
its page is loaded from file:// with ``?selftest=1``, and the page's own check (images decoded,
videos loaded with the duration of their frames and playing, the comparison view playing both)
is read back from the DOM and compared with summary.json. Skipped where no Chromium exists
(Debian's ``chromium``; .ci/run installs it when it can).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import pytest

from runner_usd.review.page import build_page

DATA = os.path.join(os.path.dirname(__file__), "data")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    from runner_usd.cli import main

    out = tmp_path_factory.mktemp("page") / "b"
    main(["batch", os.path.join(DATA, "batch_page.toml"), "--out", str(out), "--serial", "-q"])
    return out


def _selftest(page):
    p = subprocess.run(
        [CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu",
         "--autoplay-policy=no-user-gesture-required", "--virtual-time-budget=30000",
         "--dump-dom", f"file://{page}?selftest=1"],
        capture_output=True, text=True, timeout=120)
    start = p.stdout.find('<pre id="selftest" hidden="">')
    assert start >= 0, p.stderr[-2000:]
    text = p.stdout[start:].split(">", 1)[1].split("</pre>", 1)[0]
    import html

    return json.loads(html.unescape(text))


def test_the_page_is_one_offline_file_with_relative_media(batch):
    page = batch / "review" / "index.html"
    text = page.read_text(encoding="utf-8")
    assert "http://" not in text and "https://" not in text  # no CDN, fonts or scripts
    assert 'src="/' not in text  # relative paths only
    summary = json.loads((batch / "summary.json").read_text())
    for r in summary["runs"]:
        assert f'data-name="{r["name"]}"' in text
        if r["status"] != "ok":
            assert r["reason"].split(" (")[0] in text
    # rebuilt by runner-usd review, byte for byte
    before = page.read_bytes()
    assert build_page(batch) == page and page.read_bytes() == before


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium here (apt-get install chromium)")
def test_in_chromium_media_play_and_the_table_equals_the_summary(batch):
    res = _selftest(batch / "review" / "index.html")
    if not all(v.get("advanced") for v in res["videos"]) or res["compare"] != {"a": True,
                                                                              "b": True}:
        # Headless Chromium's timers run on virtual time, which a busy machine can outpace its
        # video decoder with (the page's own players and the side-by-side pair alike); one
        # more page load, and the same assertions hold for it.
        res = _selftest(batch / "review" / "index.html")
    assert res["errors"] == []
    assert res["images"] and all(i["width"] > 0 for i in res["images"])
    summary = json.loads((batch / "summary.json").read_text())
    ok = [r for r in summary["runs"] if r["status"] == "ok"]
    assert len(res["videos"]) == len(ok) == 2
    for v in res["videos"]:
        assert "error" not in v, v
        assert abs(v["duration"] - v["expected"]) < 1 / 24 and v["advanced"], v
    assert res["compare"] == {"a": True, "b": True}
    by_name = {r["name"]: r for r in summary["runs"]}
    for row in res["table"]:
        s = by_name[row["name"]]
        if s["status"] != "ok":
            continue
        for k in ("eval", "gamma", "effort"):
            assert float(row["cells"][k]) == pytest.approx(s["scores"][k], rel=1e-5), (row, k)


def test_review_of_a_folder_without_a_batch_is_one_line(tmp_path, cli_run, capsys):
    assert cli_run("review", [str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "summary.json" in err[0]


def test_a_batch_folder_with_no_runs_is_one_line(tmp_path, cli_run, capsys):
    (tmp_path / "summary.json").write_text('{"format": "runner_usd.batch.summary", "runs": []}')
    assert cli_run("review", [str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no runs" in err[0]
    assert not (tmp_path / "review").exists()  # nothing written
