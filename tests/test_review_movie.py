"""Review movies: real H.264 / ProRes files from a real render, read back with PyAV.

Fixtures: tests/data/review_run.usda (a two-cycle synthetic run at 4 m/s, 33 frames, written
without the loop flag) and the looped synthetic cycle of tests/usd_fixtures.py written by our
animation writer. Renders are small (66x38: not a multiple of 16 on purpose) so the module takes
a few seconds.
"""

from __future__ import annotations

import hashlib
import json
import os

import av  # a dependency of the package: the movie writer needs it
import numpy as np
import pytest

from runner_usd.errors import OutputExistsError, ParameterError
from runner_usd.review.clip import read_clip
from runner_usd.review.movie import MovieWriter
from runner_usd.review.render import render_clip

DATA = os.path.join(os.path.dirname(__file__), "data")
RUN = os.path.join(DATA, "review_run.usda")


def _movie(out, src=RUN, **kw):
    return render_clip(src, str(out), size=(66, 38), formats=(), movie=True, progress=False,
                       **kw)


@pytest.fixture(scope="module")
def looped(tmp_path_factory):
    from usd_fixtures import synthetic_motion

    from runner_usd.usd.animation import write_animation

    out = tmp_path_factory.mktemp("movie")
    src = str(write_animation(synthetic_motion(cycles=1), out / "loop.usda"))
    return src, _movie(out, src, cycles=3)


def test_a_looping_clip_plays_n_times_at_its_rate_in_yuv420p(looped):
    src, movie = looped
    clip = read_clip(src)
    assert bool(clip.meta["custom"].get("looped"))
    c = av.open(movie["movie"])
    v = c.streams.video[0]
    frames = [f for f in c.decode(video=0)]
    # the seam frame shows once per play: F + 2 (F - 1) frames for three plays
    assert len(frames) == movie["movie_frames"] == clip.num_frames + 2 * (clip.num_frames - 1)
    assert float(v.average_rate) == pytest.approx(clip.fps)
    assert v.codec_context.name == "h264" and frames[0].format.name == "yuv420p"
    assert (frames[0].width, frames[0].height) == (66, 38)
    assert clip.meta["gene_hash"] in c.metadata["comment"]
    assert "runner_usd " in c.metadata["comment"]  # the toolkit's version
    assert c.metadata["title"] == clip.name and c.metadata["description"] == "loop.usda"
    # fast start: the index (moov) comes before the media (mdat)
    head = open(movie["movie"], "rb").read()
    assert head.find(b"moov") < head.find(b"mdat")
    # plays match: frame k of the second play is frame k of the first
    def px(k):
        return frames[k].to_ndarray(format="rgb24").astype(int)

    same = np.abs(px(5) - px(clip.num_frames - 1 + 5)).mean()  # up to compression noise
    other = np.abs(px(5) - px(5 + clip.num_frames // 2)).mean()  # half a cycle on
    assert same < 0.5 * other, (same, other)
    assert not [p for p in os.listdir(os.path.dirname(movie["movie"])) if ".part-" in p]


def test_a_clip_without_the_loop_flag_plays_whole(tmp_path):
    s = _movie(tmp_path, cycles=2)
    assert s["movie_frames"] == 2 * read_clip(RUN).num_frames


def test_same_clip_and_settings_give_the_same_bytes(tmp_path):
    a = _movie(tmp_path / "a", cycles=1)["movie"]
    b = _movie(tmp_path / "b", cycles=1)["movie"]
    assert hashlib.sha256(open(a, "rb").read()).digest() == \
        hashlib.sha256(open(b, "rb").read()).digest()
    with pytest.raises(OutputExistsError):
        _movie(tmp_path / "a", cycles=1)


def test_prores_for_editorial(tmp_path):
    s = _movie(tmp_path, codec="prores")
    assert s["movie"].endswith(".mov")
    c = av.open(s["movie"])
    assert c.streams.video[0].codec_context.name == "prores"
    assert len(list(c.decode(video=0))) == read_clip(RUN).num_frames


def test_bad_movie_settings_are_one_line_and_nothing_is_left(tmp_path, cli_run, capsys):
    with pytest.raises(ParameterError):
        _movie(tmp_path, codec="vp9")
    with pytest.raises(ParameterError):
        _movie(tmp_path, cycles=0)
    for bad, word in ((["--cycles", "0"], "--cycles"), (["--size", "65x37"], "even"),
                      (["--out", "/proc/no_such/x"], "cannot create")):
        argv = [RUN, "--out", str(tmp_path), "--movie", "--format", "none", *bad]
        assert cli_run("render", argv) == 2, bad
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0], err
    path = str(tmp_path / "x.mp4")
    w = MovieWriter(path, 24.0, 64, 36)
    w.add(np.zeros((36, 64, 3), np.uint8))
    w.abort()  # an interrupted movie leaves nothing
    assert not os.listdir(tmp_path) or all(".part-" not in p and p != "x.mp4"
                                           for p in os.listdir(tmp_path))


def test_a_batch_run_gets_its_movie(tmp_path, cli_run):
    spec = tmp_path / "m.toml"
    spec.write_text('[batch]\nseed = 2\npopulation = 12\ngenerations = 2\nformats = "none"\n'
                    'sheet = false\nstrobe = false\nloop_cycles = 0\nsize = "64x36"\n'
                    'movie = true\nmovie_cycles = 2\nmovie_size = "64x36"\n'
                    '[[run]]\nname = "mv"\nspeed = 5.0\n',
                    encoding="utf-8")
    assert cli_run("batch", [str(spec), "--out", str(tmp_path / "b"), "--serial"]) == 0
    run = json.loads((tmp_path / "b" / "mv" / "run.json").read_text())
    path = tmp_path / "b" / "mv" / run["files"]["movie"]
    assert path.suffix == ".mp4" and len(list(av.open(str(path)).decode(video=0))) > 2


def test_compare_plays_two_clips_side_by_side_in_sync(looped, tmp_path, cli_run):
    from runner_usd.review.compare import compare_movie

    src, _ = looped
    out = str(tmp_path / "ab.mp4")
    s = compare_movie(RUN, src, out, size=(64, 36), progress=False)
    a, b = read_clip(RUN), read_clip(src)
    assert s["frames"] == max(a.num_frames, b.num_frames) and s["size"] == [128, 36]
    c = av.open(out)
    frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == s["frames"] and frames[0].shape == (36, 128, 3)
    assert a.meta["gene_hash"] in c.metadata["comment"]
    # the halves are two renders (different clips), each with its own burn-in
    assert np.abs(frames[3][:, :64].astype(int) - frames[3][:, 64:]).mean() > 1.0
    assert cli_run("compare", [RUN, src, "--movie", "--out", out, "--size", "64x36"]) == 2


def test_an_unknown_codec_is_one_line(cli_run, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        cli_run("render", [RUN, "--out", str(tmp_path), "--movie", "--codec", "vp9"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--codec" in err[0] and "h264" in err[0]
