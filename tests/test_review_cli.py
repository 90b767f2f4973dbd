"""``runner-usd render`` and ``runner-usd doctor``: options, JSON, one-line errors, GL platforms.

Fixtures: tests/data/review_run.usda, review_noskel.usda, review_truncated.usda.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import subprocess
import sys

import pytest

from runner_usd import cli
from runner_usd.review import gl

DATA = os.path.join(os.path.dirname(__file__), "data")
RUN = os.path.join(DATA, "review_run.usda")
NOSKEL = os.path.join(DATA, "review_noskel.usda")
TRUNCATED = os.path.join(DATA, "review_truncated.usda")

# Run one subcommand through the real dispatch (errors -> one line + exit code), in a fresh
# process so that the GL platform choice is that process's own.
_ONE = """
import argparse, sys
from runner_usd import cli
mod = __import__("runner_usd.cli." + sys.argv[1], fromlist=["run"])
p = argparse.ArgumentParser(prog="runner-usd " + sys.argv[1])
cli.add_common(p); mod.add_arguments(p); p.set_defaults(_run=mod.run, command=sys.argv[1])
sys.exit(cli.dispatch(p.parse_args(sys.argv[2:])))
"""


def one(module: str, *argv, env=None):
    e = {**os.environ, **(env or {})}
    for k in ("PYOPENGL_PLATFORM", gl.ENV):
        if env is None or k not in env:
            e.pop(k, None)
    return subprocess.run([sys.executable, "-c", _ONE, module, *argv], capture_output=True,
                          text=True, env=e, timeout=300)


def in_process(module: str, *argv) -> int:
    mod = importlib.import_module(f"runner_usd.cli.{module}")
    p = argparse.ArgumentParser(prog=f"runner-usd {module}")
    cli.add_common(p)
    mod.add_arguments(p)
    p.set_defaults(_run=mod.run, command=module)
    return cli.dispatch(p.parse_args(list(argv)))


def test_registered_in_the_command_table():
    assert cli.COMMANDS["render"] == "render" and cli.COMMANDS["doctor"] == "doctor"
    for m in ("render", "doctor"):
        mod = importlib.import_module(f"runner_usd.cli.{m}")
        assert mod.HELP and "runner-usd" in mod.EXAMPLES and callable(mod.main)


def test_render_json_summary(tmp_path, capsys):
    rc = in_process("render", RUN, "--out", str(tmp_path), "--frames", "2:5", "--size", "160x90",
                    "--format", "png,exr", "--sheet", "--json")
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["frames"] == 4 and s["first_frame"] == 2 and s["formats"] == ["png", "exr"]
    assert os.path.exists(tmp_path / "review_run.0005.exr")
    assert os.path.exists(s["files"]["sheet"])
    # existing files: exit 2 and one line, unless --force
    rc = in_process("render", RUN, "--out", str(tmp_path), "--frames", "2:5", "--size", "160x90")
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and "exists; pass --force" in err
    assert in_process("render", RUN, "--out", str(tmp_path), "--frames", "2:2", "--size",
                      "160x90", "--force", "-q") == 0


def test_plots_only_need_no_gl(tmp_path, capsys):
    hist = tmp_path / "history.json"
    hist.write_text(json.dumps({"history": [{"generation": g, "best_eval": 3.0 / (g + 1),
                                             "median_eval": 5.0 / (g + 1)} for g in range(5)]}))
    rc = in_process("render", RUN, "--out", str(tmp_path / "o"), "--format", "none", "--plots",
                    "--history", str(hist), "--json")
    s = json.loads(capsys.readouterr().out)
    assert rc == 0 and "gl" not in s
    for k in ("cm_plot", "angles_plot", "fitness_plot"):
        assert os.path.getsize(s["files"][k]) > 1000
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    rc = in_process("render", RUN, "--out", str(tmp_path / "p"), "--format", "none",
                    "--history", str(bad))
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "bad.json: not JSON" in err and "\n" not in err


@pytest.mark.parametrize("path, words", [(NOSKEL, "no UsdSkel Skeleton prim"),
                                         (TRUNCATED, "cannot be read as USD"),
                                         (os.path.join(DATA, "review_missing.usda"),
                                          "no such file")])
def test_bad_files_give_one_line_and_exit_2(tmp_path, path, words):
    # review_noskel.usda, review_truncated.usda, and a missing file
    p = one("render", path, "--out", str(tmp_path), "--size", "160x90")
    lines = [s for s in p.stderr.splitlines() if s.strip()]
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and os.path.basename(path) in lines[0] and words in lines[0]
    assert "Traceback" not in p.stderr
    assert not os.listdir(tmp_path)  # nothing written


@pytest.mark.parametrize("argv, words", [(["--size", "10x10"], "--size"),
                                         (["--format", "gif"], "--format"),
                                         (["--frames", "9:3"], "--frames"),
                                         (["--fps", "0"], "--fps")])
def test_bad_options_give_one_line_and_exit_2(tmp_path, capsys, argv, words):
    rc = in_process("render", RUN, "--out", str(tmp_path), *argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and words in err and "\n" not in err


def test_gl_option_in_a_fresh_process(tmp_path):
    """--gl osmesa renders where libOSMesa works, else exits 1 with one line saying why."""
    ok, why = gl.quick_check("osmesa")
    p = one("render", RUN, "--out", str(tmp_path), "--frames", "0:1", "--size", "160x90",
            "--gl", "osmesa", "--json")
    if ok:
        assert p.returncode == 0, p.stderr
        assert json.loads(p.stdout)["gl"]["platform"] == "osmesa"
    else:
        lines = [s for s in p.stderr.splitlines() if s.strip()]
        assert p.returncode == 1 and len(lines) == 1
        assert "'osmesa' does not work here" in lines[0] and why in lines[0]
    # the environment variable chooses too
    p = one("render", RUN, "--out", str(tmp_path / "egl"), "--frames", "0:0", "--size",
            "160x90", "--json", env={gl.ENV: "egl"})
    if gl.quick_check("egl")[0]:
        assert p.returncode == 0, p.stderr
        assert json.loads(p.stdout)["gl"]["platform"] == "egl"


def test_unknown_platform_is_a_clear_error():
    with pytest.raises(gl.GLError, match="'vulkan' is not known; allowed: auto, egl, osmesa"):
        gl.select("vulkan")


def test_doctor_reports_every_platform():
    p = one("doctor", "--json")
    rep = json.loads(p.stdout)
    names = [r["platform"] for r in rep["platforms"]]
    assert names == list(gl.PLATFORMS)
    for r in rep["platforms"]:
        assert isinstance(r["ok"], bool) and r["reason"]
        if r["ok"]:
            assert r["renderer"] and r["version"]
    first_ok = next((r["platform"] for r in rep["platforms"] if r["ok"]), None)
    assert rep["auto"] == first_ok
    assert p.returncode == (0 if first_ok else 1)
    text = one("render", "--check")
    assert "GL platforms" in text.stdout and "auto picks" in text.stdout


def _registry_complete() -> bool:
    return all(importlib.util.find_spec(f"runner_usd.cli.{m}") for m in cli.COMMANDS.values())


@pytest.mark.skipif(not _registry_complete(), reason="a subcommand module of COMMANDS is missing")
def test_console_command(tmp_path):
    main = ["-c", "import sys; from runner_usd.cli import main; sys.exit(main())"]
    p = subprocess.run([sys.executable, *main, "render", RUN, "--out",
                        str(tmp_path), "--frames", "0:1", "--size", "160x90", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["frames"] == 2
    p = subprocess.run([sys.executable, *main, "render", NOSKEL, "--out",
                        str(tmp_path / "x")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1


def test_auto_falls_back_to_osmesa_when_egl_fails(tmp_path):
    """No EGL vendor library: auto picks OSMesa where it works, else one line and exit 1."""
    broken = {"__EGL_VENDOR_LIBRARY_FILENAMES": str(tmp_path / "no-such-vendor.json")}
    p = one("render", RUN, "--out", str(tmp_path / "auto"), "--frames", "0:0", "--size",
            "160x90", "--json", env=broken)
    if gl.quick_check("osmesa")[0]:
        assert p.returncode == 0, p.stderr
        assert json.loads(p.stdout)["gl"]["platform"] == "osmesa"
    else:
        lines = [s for s in p.stderr.splitlines() if s.strip()]
        assert p.returncode == 1 and len(lines) == 1 and "egl" in lines[0], p.stderr
        assert not (tmp_path / "auto").exists() or not os.listdir(tmp_path / "auto")
