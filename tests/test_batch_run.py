"""Serial batches end to end: files, run.json, the summary, a failing run, re-runs, the library.

Fixture: tests/data/batch_tiny.toml (three runs of 16 x 3 evaluations, 64x36 frames; the run
"stiff_fail" cannot stand on its 200 N/m spring). The batch runs once per module, in-process
through the real stages (model, USD writers, headless renderer).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from runner_usd.batch import (
    chunk_range,
    evolve_stage,
    finish_stage,
    is_complete,
    load,
    read_run,
    render_stage,
    run_serial,
)

DATA = Path(__file__).parent / "data"
TINY = DATA / "batch_tiny.toml"


def _pixels(path: Path) -> np.ndarray:
    from OpenImageIO import ImageBuf

    return np.asarray(ImageBuf(str(path)).get_pixels("uint8"))


def _mtimes(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns
            for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def batch():
    return load(TINY)


@pytest.fixture(scope="module")
def done(batch, tmp_path_factory):
    """The tiny batch run serially with two frame chunks: (out folder, results)."""
    out = tmp_path_factory.mktemp("batch") / "out"
    results = run_serial(batch.runs, str(out), render_chunks=2, progress=False)
    return out, results


def test_chunks_tile_the_frame_range_exactly():
    for first, last, n in [(0, 15, 1), (0, 15, 2), (0, 15, 3), (3, 9, 7), (0, 4, 8)]:
        parts = [chunk_range(first, last, k, n) for k in range(n)]
        frames = [f for p in parts if p for f in range(p[0], p[1] + 1)]
        assert frames == list(range(first, last + 1))
        sizes = [p[1] - p[0] + 1 for p in parts if p]
        assert max(sizes) - min(sizes) <= 1
    # more chunks than frames: some are empty
    assert sum(chunk_range(0, 2, k, 5) is None for k in range(5)) == 2


def test_every_run_is_reported_and_the_failure_has_its_reason(done):
    out, results = done
    by = {r["name"]: r for r in results}
    assert [r["name"] for r in results] == ["jog", "brisk", "stiff_fail"]
    assert by["jog"]["status"] == by["brisk"]["status"] == "ok", \
        [(r["name"], r.get("reason")) for r in results]
    fail = by["stiff_fail"]
    assert fail["status"] == "failed" and fail["final"] is True
    assert "no feasible gene" in fail["reason"] and "hip_ground" in fail["reason"]
    assert not (out / "stiff_fail" / "stiff_fail.usda").exists()


def test_ok_runs_have_every_file_and_a_complete_run_json(done, batch):
    out, results = done
    for res, run in zip(results[:2], batch.runs[:2], strict=True):
        d = out / run["name"]
        data = json.loads((d / "run.json").read_text())
        assert data["run"] == run and data["status"] == "ok" and data["seed"] == run["seed"]
        assert {k: v for k, v in res.items() if k not in ("dir", "skipped")} == data
        for key in ("gene", "animation", "loop", "clip", "manifest", "evolve", "sheet",
                    "frames_first", "frames_last"):
            assert (d / data["files"][key]).is_file(), key
        assert ("strobe" in data["files"]) == run["render"]["strobe"]
        fr = data["rendered"]
        frames = sorted((d / "frames").glob(f"{run['name']}.*.png"))
        assert fr["count"] == len(frames) == fr["last"] - fr["first"] + 1 > 1
        for k in ("eval", "gamma", "effort"):
            assert np.isfinite(data["scores"][k])
        assert data["metrics"]["step_frequency"] > 0 and data["metrics"]["stride_length"] > 0
        assert is_complete(run, str(out))
    assert is_complete(batch.runs[2], str(out))  # a final failure is a result, not redone


def test_the_animation_carries_the_runs_seed_and_beta(done, batch):
    from pxr import Usd

    out, _ = done
    run = batch.runs[1]
    st = Usd.Stage.Open(str(out / "brisk" / "brisk.usda"))
    anim = st.GetPrimAtPath("/Runner/Skel/Anim")
    assert anim.GetAttribute("runner:provenance:seed").Get() == run["seed"]
    assert anim.GetAttribute("runner:beta").Get() == pytest.approx(0.3)
    assert st.GetTimeCodesPerSecond() == st.GetFramesPerSecond() == 24.0


def test_cli_rerun_skips_complete_runs_writes_the_summary_and_exits_1(done, batch, capsys,
                                                                      cli_run):
    out, _ = done
    before = {n: _mtimes(out / n) for n in batch.names()}
    assert cli_run("batch", [str(TINY), "--out", str(out), "--serial", "-q"]) == 1
    table = capsys.readouterr().out
    assert "ok (done)" in table and "stiff_fail: failed: no feasible gene" in table
    assert {n: _mtimes(out / n) for n in batch.names()} == before  # nothing rewritten
    s = json.loads((out / "summary.json").read_text())
    assert [r["name"] for r in s["runs"]] == batch.names()
    assert [r["status"] for r in s["runs"]] == ["ok", "ok", "failed"]
    assert s["counts"] == {"runs": 3, "ok": 2, "failed": 1, "pending": 0, "skipped": 3}
    assert "no feasible gene" in s["runs"][2]["reason"]
    lib = out / "library.usda"
    t = lib.stat().st_mtime_ns
    assert cli_run("batch", [str(TINY), "--out", str(out), "--serial", "-q", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["counts"]["ok"] == 2
    assert lib.stat().st_mtime_ns == t  # an unchanged library is not rewritten


def test_force_redoes_a_run_with_identical_usd_bytes(done, batch, tmp_path):
    out, _ = done
    jog = batch.runs[0]
    d = tmp_path / "out"
    shutil.copytree(out / "jog", d / "jog")
    old = {p: (d / "jog" / p).read_bytes() for p in ("jog.usda", "jog.gene.usda",
                                                     "jog.loop.usda", "jog.loop.clip.usdc")}
    t0 = _mtimes(d / "jog")
    [res] = run_serial([jog], str(d), force=True, progress=False)
    assert res["status"] == "ok" and res["skipped"] is False
    t1 = _mtimes(d / "jog")
    assert all(t1[p] != t0[p] for p in ("jog.usda", "run.json", "frames/jog.0000.png"))
    for p, b in old.items():  # deterministic: same spec and seed, same bytes
        assert (d / "jog" / p).read_bytes() == b, p


def test_a_lost_run_json_resumes_after_the_evolve_stage(done, batch, tmp_path):
    out, _ = done
    jog = batch.runs[0]
    d = tmp_path / "out"
    shutil.copytree(out / "jog", d / "jog")
    (d / "jog" / "run.json").unlink()  # as if killed between the render and the finish
    assert not is_complete(jog, str(d))
    t0 = _mtimes(d / "jog")
    [res] = run_serial([jog], str(d), progress=False)
    assert res["status"] == "ok" and is_complete(jog, str(d))
    t1 = _mtimes(d / "jog")
    assert t1["jog.gene.usda"] == t0["jog.gene.usda"]  # evolve stage reused (evolved.json)
    assert t1["frames/jog.0000.png"] != t0["frames/jog.0000.png"]  # rendering redone


def test_is_complete_checks_the_spec_the_files_and_the_animation(done, batch, tmp_path):
    out, _ = done
    jog = batch.runs[0]
    d = tmp_path / "out"
    shutil.copytree(out / "jog", d / "jog")
    assert is_complete(jog, str(d))
    assert not is_complete({**jog, "beta": 0.1}, str(d))  # another spec
    frame = d / "jog" / "frames" / "jog.0001.png"
    frame.rename(frame.with_suffix(".bak"))
    assert not is_complete(jog, str(d))  # a missing frame
    frame.with_suffix(".bak").rename(frame)
    (d / "jog" / "jog.usda").write_text("#usda 1.0\n(\n")  # truncated animation
    assert not is_complete(jog, str(d))


def test_another_specs_run_is_not_replaced_without_force(done, batch, tmp_path, capsys, cli_run):
    out, _ = done
    d = tmp_path / "out"
    shutil.copytree(out / "jog", d / "jog")
    spec = tmp_path / "other.toml"
    spec.write_text(TINY.read_text().replace("seed = 11", "seed = 12"))
    before = _mtimes(d)
    assert cli_run("batch", [str(spec), "--out", str(d), "--serial", "-q"]) == 2
    err = capsys.readouterr().err
    assert "different spec" in err and "--force" in err and len(err.strip().splitlines()) == 1
    assert _mtimes(d) == before
    # the stage itself refuses too (the farm calls it directly)
    other = load(spec).runs[0]
    ev = evolve_stage(other, str(d))
    assert ev["status"] == "failed" and "different spec" in ev["reason"]


def test_ctrl_c_keeps_finished_runs_and_reports_pending(batch, tmp_path, capsys, cli_run,
                                                        monkeypatch):
    import runner_usd.batch.serial as serial

    real = serial.evolve_stage

    def interrupted_on_the_second(run, out_dir, force=False):
        if run["name"] != "jog":
            raise KeyboardInterrupt
        return real(run, out_dir, force)

    monkeypatch.setattr(serial, "evolve_stage", interrupted_on_the_second)
    out = tmp_path / "out"
    assert cli_run("batch", [str(TINY), "--out", str(out), "--serial", "-q"]) == 130
    assert "again to resume" in capsys.readouterr().err
    assert is_complete(batch.runs[0], str(out)) and not (out / "brisk" / "run.json").exists()
    s = json.loads((out / "summary.json").read_text())
    assert [r["status"] for r in s["runs"]] == ["ok", "pending", "pending"]


def test_stages_skip_failed_runs_and_finish_reports_a_render_failure(done, batch):
    out, results = done
    ev = {**results[2], "dir": str(out / "stiff_fail")}
    assert render_stage(ev, 0, 2)["status"] == "skipped"
    jog = json.loads((out / "jog" / "evolved.json").read_text())  # the evolve stage's result
    evolved = {**jog, "dir": str(out / "jog"),
               "files": dict(jog["files"], animation="missing.usda")}
    r = render_stage(evolved, 0, 1)
    assert r["status"] == "failed" and "missing.usda" in r["reason"]
    tmp = Path(out).parent / "copy"
    shutil.copytree(out / "jog", tmp / "jog")
    evolved["dir"] = str(tmp / "jog")
    fin = finish_stage(evolved, [r])
    assert fin["status"] == "failed" and fin["final"] is False
    assert not is_complete(batch.runs[0], str(tmp))  # retried by the next batch run


# --- the gait library ---------------------------------------------------------------------------

def test_library_validates_and_each_selection_is_that_runs_clip(done, batch):
    from pxr import Sdf, Usd, UsdGeom, UsdSkel, UsdUtils

    from runner_usd.usd.validate import usd_validators

    out, _ = done
    from runner_usd.usd.library import variant_prims, write_library

    lib = out / "library.usda"

    write_library(lib, [read_run(r, str(out)) for r in batch.runs], force=True)
    delegate = UsdUtils.CoalescingDiagnosticDelegate()
    st = Usd.Stage.Open(str(lib))
    assert [d.commentary for d in delegate.TakeUncoalescedDiagnostics()] == []
    assert usd_validators(st) == []
    assert st.GetDefaultPrim().GetPath() == Sdf.Path("/GaitLibrary")
    assert UsdGeom.GetStageUpAxis(st) == "Y" and UsdGeom.GetStageMetersPerUnit(st) == 1.0
    assert st.GetTimeCodesPerSecond() == st.GetFramesPerSecond() == 24.0
    info = st.GetRootLayer().customLayerData["runner"]
    assert list(info["failed"]) == ["stiff_fail"] and "hip_ground" in \
        info["failedReasons"]["stiff_fail"]
    assert sorted(info["gaits"]) == ["brisk", "jog"]
    assert sorted(map(str, (tuple(sorted(v.items())) for v in variant_prims(st)))) == \
        sorted(map(str, (tuple(sorted(g["variants"].items())) for g in info["gaits"].values())))
    assert info["gaits"]["brisk"]["variants"] == {"speed": "6ms", "emotion": "brisk"}
    assert info["gaits"]["jog"]["variants"] == {"speed": "5ms", "emotion": "beta_0"}
    text = lib.read_text()
    assert "@./jog/jog.loop.usda@" in text and str(out) not in text  # relative asset paths

    prim = st.GetPrimAtPath("/GaitLibrary/Runner")
    for name, g in info["gaits"].items():
        for vset, sel in g["variants"].items():
            assert prim.GetVariantSet(vset).SetVariantSelection(sel)
        cache = UsdSkel.Cache()
        cache.Populate(UsdSkel.Root(prim), Usd.PrimDefaultPredicate)
        skel = UsdSkel.Skeleton(st.GetPrimAtPath("/GaitLibrary/Runner/Skel"))
        query = cache.GetSkelQuery(skel)
        anim = query.GetAnimQuery().GetPrim()
        assert anim.GetPath() == Sdf.Path("/GaitLibrary/Runner/Skel/Anim")
        # the run's own looping file, read on its own, gives the same joint transforms
        own = Usd.Stage.Open(str(out / name / f"{name}.loop.usda"))
        ocache = UsdSkel.Cache()
        ocache.Populate(UsdSkel.Root(own.GetPrimAtPath("/Runner")), Usd.PrimDefaultPredicate)
        oquery = ocache.GetSkelQuery(UsdSkel.Skeleton(own.GetPrimAtPath("/Runner/Skel")))
        ohash = own.GetPrimAtPath("/Runner/Skel/Anim").GetCustomDataByKey("runner")["geneHash"]
        assert anim.GetCustomDataByKey("runner")["geneHash"] == ohash
        for t in (0.0, 5.5, 9.0):
            a = np.array(query.ComputeJointLocalTransforms(t))
            b = np.array(oquery.ComputeJointLocalTransforms(t))
            assert a.shape == b.shape and np.allclose(a, b, atol=1e-6)


def test_library_with_a_shared_speed_and_emotion_adds_a_run_set(done, batch, tmp_path):
    from pxr import Usd

    from runner_usd.usd.library import variant_prims, write_library

    out, _ = done
    jog = read_run(batch.runs[0], str(out))
    twin = {**jog, "name": "jog_twin"}  # same speed and emotion, another name
    lib = tmp_path / "lib.usda"
    write_library(lib, [jog, twin])
    st = Usd.Stage.Open(str(lib))
    assert sorted(v["run"] for v in variant_prims(st)) == ["jog", "jog_twin"]
    with pytest.raises(Exception, match="exists"):
        write_library(lib, [jog])  # a different library needs force
    os.utime(lib, ns=(1, 1))
    write_library(lib, [jog, twin])  # identical: not rewritten, no error
    assert lib.stat().st_mtime_ns == 1


def test_cli_on_a_dask_local_cluster_writes_what_the_serial_batch_wrote(done, batch, tmp_path,
                                                                       capsys, cli_run):
    """The default executor (runner_usd.farm, 2 process workers) against run_serial above."""
    out, serial = done
    d = tmp_path / "dask"
    assert cli_run("batch", [str(TINY), "--out", str(d), "--workers", "2", "-q",
                             "--render-chunks", "2"]) == 1  # stiff_fail fails
    capsys.readouterr()
    s = json.loads((d / "summary.json").read_text())
    assert [r["status"] for r in s["runs"]] == ["ok", "ok", "failed"]
    for a, run in zip(serial, batch.runs, strict=True):
        b = read_run(run, str(d))
        assert (b.get("gene"), b["scores"], b.get("metrics")) == (a.get("gene"), a["scores"],
                                                           a.get("metrics"))
        if a["status"] != "ok":
            continue
        for key in ("gene", "animation", "loop", "clip", "manifest"):
            assert (d / run["name"] / b["files"][key]).read_bytes() == \
                (out / run["name"] / a["files"][key]).read_bytes(), (run["name"], key)
        # frames: the same pixels (their headers name the source file, in another folder)
        assert np.array_equal(_pixels(d / run["name"] / b["files"]["frames_last"]),
                              _pixels(out / run["name"] / a["files"]["frames_last"]))
    from runner_usd.usd.library import build_library

    serial_lib, _, _ = build_library(out / "library.usda", serial)
    assert (d / "library.usda").read_text() == serial_lib.ExportToString()
