"""Review renders: invariants of real headless renders of a USD file (not golden pixels).

Fixture: tests/data/review_run.usda (a two-cycle synthetic run at 4 m/s, 33 frames). Renders are
160x90 so the module takes a few seconds.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os

import numpy as np
import pytest

from runner_usd.errors import OutputExistsError
from runner_usd.review import frames as fr
from runner_usd.review.clip import read_clip
from runner_usd.review.render import render_clip, render_frame, renderer
from runner_usd.review.scene import ReviewScene

DATA = os.path.join(os.path.dirname(__file__), "data")
RUN = os.path.join(DATA, "review_run.usda")
W, H = 160, 90


def _png(path):
    from OpenImageIO import ImageBuf

    buf = ImageBuf(path)
    spec = buf.spec()
    return np.asarray(buf.get_pixels("uint8")).reshape(spec.height, spec.width, spec.nchannels)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("review")
    summary = render_clip(RUN, str(d), size=(W, H), formats=("png", "exr", "jpg"), sheet=True,
                          strobe=True, plots=True, progress=False)
    return d, summary


@pytest.fixture(scope="module")
def plates():
    """Per-frame renders of the same scene with the figure hidden (ground, sky)."""
    clip = read_clip(RUN)
    scene = ReviewScene(clip, "side", W / H)
    scene.set_figure_visible(False)
    imgs = np.stack([render_frame(scene, i, W, H) for i in range(clip.num_frames)])
    scene.set_figure_visible(True)
    return imgs


def _mask(img, plate):
    return np.abs(img.astype(int) - plate.astype(int)).max(-1) > 24


def test_summary_and_files(out):
    d, s = out
    assert s["frames"] == 33 and s["first_frame"] == 0 and s["last_frame"] == 32
    for f in ("png", "exr", "jpg"):
        names = sorted(p for p in os.listdir(d) if p.endswith("." + f) and p[-8:-4].isdigit())
        assert len(names) == 33, f
        assert names[0] == f"review_run.0000.{f}" and names[-1] == f"review_run.0032.{f}"
    assert not [p for p in os.listdir(d) if ".tmp" in p]  # atomic writes left no temp file
    for k in ("sheet", "strobe", "cm_plot", "angles_plot"):
        assert os.path.exists(s["files"][k])
    assert s["gl"]["platform"] in ("egl", "osmesa")
    json.dumps(s)  # JSON-ready


def test_figure_is_in_frame(out, plates):
    d, _ = out
    for i in range(33):
        img = _png(os.path.join(d, f"review_run.{i:04d}.png"))
        assert img.shape == (H, W, 3)
        share = _mask(img, plates[i]).mean()
        assert 0.03 < share < 0.35, (i, share)


def test_figure_moves_with_the_root():
    """A fixed camera: the figure's image centroid advances with the SkelRoot's travel."""
    clip = read_clip(RUN, frames="8:24")
    scene = ReviewScene(clip, "side", W / H, follow=False)
    xs = []
    for i in range(0, clip.num_frames, 4):
        img = render_frame(scene, i, W, H)
        scene.set_figure_visible(False)
        plate = render_frame(scene, i, W, H)
        scene.set_figure_visible(True)
        m = _mask(img, plate)
        xs.append(np.nonzero(m)[1].mean())
    assert np.all(np.diff(xs) > 3), xs  # the runner goes left to right (x forward)


def test_following_camera_keeps_the_figure_and_slides_the_ground(out, plates):
    d, _ = out
    cx = []
    for i in (0, 16, 32):
        img = _png(os.path.join(d, f"review_run.{i:04d}.png"))
        cx.append(np.nonzero(_mask(img, plates[i]))[1].mean())
    assert np.ptp(cx) < 0.15 * W  # the camera follows: the figure stays near the middle
    # the ground markings move backwards under a following camera: frame 1 vs frame 0
    row = plates[:, int(H * 0.9)].astype(float).mean(-1)  # (F, W) a row of ground
    a, b = row[0] - row[0].mean(), row[1] - row[1].mean()
    shifts = range(-20, 21)
    best = max(shifts, key=lambda s: float(np.dot(np.roll(a, s)[25:-25], b[25:-25])))
    assert best < 0, best


def test_left_and_right_legs_alternate(out, plates):
    """Side view: which leg is in front (by colour: left blue, right orange) flips each step."""
    d, _ = out
    signs = []
    for i in range(33):
        img = _png(os.path.join(d, f"review_run.{i:04d}.png")).astype(int)
        m = _mask(img, plates[i])
        ys = np.nonzero(m)[0]
        low = np.zeros_like(m)
        low[int(ys.min() + 0.55 * (ys.max() - ys.min())):] = True  # the legs: lower part
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        blue = m & low & (b > r + 40)
        orange = m & low & (r > b + 60) & (g > 80)
        assert blue.sum() > 5 and orange.sum() > 5, i
        signs.append(np.sign(np.nonzero(blue)[1].mean() - np.nonzero(orange)[1].mean()))
    flips = int(np.sum(np.diff(signs) != 0))
    assert 3 <= flips <= 6, signs  # two cycles: four steps


def test_metadata_in_every_header(out):
    from OpenImageIO import ImageInput

    d, _ = out
    src = os.path.abspath(RUN)
    for f in ("png", "exr", "jpg"):
        for i in (0, 17, 32):
            path = os.path.join(d, f"review_run.{i:04d}.{f}")
            h = fr.read_header(path)  # the JSON description, all formats
            assert h["runner:source"] == src
            assert h["runner:geneHash"] == "0123456789abcdef"
            assert h["runner:speed"] == 4.0 and h["runner:beta"] == 0.2
            assert h["runner:eta"] == 5.0 and h["runner:frame"] == i
            inp = ImageInput.open(path)
            spec = inp.spec()
            inp.close()
            assert spec.getattribute("DateTime") in (None, "")  # no wall clock in the files
            if f == "exr":  # typed attributes
                assert spec.getattribute("runner:speed") == 4.0
                assert spec.getattribute("runner:frame") == i
                assert spec.getattribute("runner:geneHash") == "0123456789abcdef"
            if f == "png":  # text chunks
                assert spec.getattribute("runner:beta") == "0.2"


def test_exr_is_linear_half_and_png_is_8_bit(out):
    from OpenImageIO import ImageBuf

    d, _ = out
    exr = ImageBuf(os.path.join(d, "review_run.0010.exr"))
    png = ImageBuf(os.path.join(d, "review_run.0010.png"))
    assert str(exr.spec().format) == "half" and exr.nchannels == 3
    assert str(png.spec().format) == "uint8" and png.nchannels == 3
    assert exr.spec().getattribute("oiio:ColorSpace") == "lin_rec709_scene"
    lin = np.asarray(exr.get_pixels("float")).reshape(H, W, 3)
    enc = np.asarray(png.get_pixels("float")).reshape(H, W, 3)  # 0..1
    assert np.abs(lin - enc ** 2.2).max() < 2e-3  # linear = decoded display values
    mid = (enc > 0.3) & (enc < 0.8)
    assert np.all(lin[mid] < enc[mid])  # not display-encoded


def test_burn_in_only_touches_the_text_corner(tmp_path):
    a = render_clip(RUN, str(tmp_path / "a"), frames="4:4", size=(W, H), progress=False)
    b = render_clip(RUN, str(tmp_path / "b"), frames="4:4", size=(W, H), burn_in=True,
                    progress=False)
    ia, ib = _png(a["files"]["frames"][0]), _png(b["files"]["frames"][0])
    diff = np.abs(ia.astype(int) - ib.astype(int)).max(-1) > 0
    assert diff[: H // 3].sum() > 50  # text at the top left
    assert diff[H // 2:].sum() == 0


def test_existing_files_are_not_overwritten(out):
    d, _ = out
    with pytest.raises(OutputExistsError, match="review_run.0000.png"):
        render_clip(RUN, str(d), frames="0:0", size=(W, H), progress=False)


def test_sheet_and_strobe(out):
    d, s = out
    sheet = _png(s["files"]["sheet"])
    assert sheet.shape[1] > 4 * W and sheet.shape[0] > 2 * H // 2  # 33 tiles, 8 a row
    assert s["sheet"] == s["files"]["sheet"] and s["strobe"] == s["files"]["strobe"]
    st = s["strobe_info"]
    assert st["cycle_frames"] == 16 and len(st["frames"]) == 8
    assert st["frames"] == sorted(st["frames"]) and st["frames"][-1] < 16  # one cycle
    img = _png(s["files"]["strobe"])
    assert img.shape[0] >= 240 and img.shape[1] > 3 * img.shape[0]  # poses side by side
    h = fr.read_header(s["files"]["strobe"])
    assert h["runner:sheet"] == "strobe" and len(h["runner:timeCodes"].split(",")) == 8
    # eight heads in a row: at head height only heads differ from the flat background colour
    pic = img[st["band"]:].astype(int)
    sky = pic[2, 2]
    band = pic[int(0.17 * len(pic)):int(0.22 * len(pic))]
    cols = np.abs(band - sky).max(-1).max(0) > 30
    runs = int(np.sum(np.diff(cols.astype(int)) == 1) + cols[0])
    assert runs == 8, runs


def test_strobe_poses_are_one_cycle_in_even_slots():
    from runner_usd.review.scene import figure_height, strobe_poses

    clip = read_clip(RUN)
    idx, pos = strobe_poses(clip, 8)
    assert list(idx) == [0, 2, 4, 6, 8, 10, 12, 14]
    root = pos[:, 0]
    assert np.allclose(np.diff(root[:, 0]), 0.65 * figure_height(clip))
    rel = pos - root[:, None]  # the poses themselves are the clip's
    assert np.allclose(rel, clip.positions[idx] - clip.positions[idx, :1])
    idx_t, pos_t = strobe_poses(clip, 8, travel=True)
    assert np.allclose(pos_t, clip.positions[idx_t])


def test_one_renderer_per_process():
    r1 = renderer(W, H)
    r2 = renderer(2 * W, 2 * H)
    assert r1 is r2 and (r2.viewport_width, r2.viewport_height) == (2 * W, 2 * H)


def _spawned_render(q):
    from runner_usd.review.clip import read_clip as rc
    from runner_usd.review.render import render_frame as rf
    from runner_usd.review.scene import ReviewScene as RS

    img = rf(RS(rc(RUN), "side", W / H), 3, W, H)
    q.put(int(img.std() > 5))


def _forked_render(q):
    from runner_usd.errors import RunnerError

    try:
        render_frame(ReviewScene(read_clip(RUN), "side", W / H), 3, W, H)
        q.put("rendered")
    except RunnerError as e:
        q.put(str(e))


def test_gl_in_a_spawned_process_and_a_clear_error_after_fork():
    renderer(W, H)  # this process has GL now
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_spawned_render, args=(q,))
    p.start()
    assert q.get(timeout=120) == 1
    p.join(30)
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_forked_render, args=(q,))
    p.start()
    msg = q.get(timeout=60)
    p.join(30)
    assert "does not survive fork" in msg


def test_soft_shadows_have_a_penumbra_hard_ones_do_not():
    """Where the figure frame is darker than its clean plate (shadow, and the figure itself in
    both), the soft shadow's filtered shadow map leaves a wide band of slight darkening: the
    penumbra. One shadow-casting light either way (one shadow-map pass)."""
    clip = read_clip(RUN)
    w, h = 320, 180

    def shadow_profile(soft):
        scene = ReviewScene(clip, "side", w / h, soft_shadows=soft)
        assert len(scene.scene.spot_light_nodes) == 1
        scene.set_figure_visible(False)
        plate = render_frame(scene, 5, w, h).astype(float).mean(-1)
        scene.set_figure_visible(True)
        img = render_frame(scene, 5, w, h).astype(float).mean(-1)
        dark = np.clip((plate - img) / np.maximum(plate, 1), 0, 1)
        return np.sum((dark > 0.03) & (dark < 0.1)), np.sum(dark >= 0.03)

    soft_partial, soft_all = shadow_profile(True)
    hard_partial, hard_all = shadow_profile(False)
    assert soft_all > 0 and hard_all > 0
    # measured 0.153 against 0.062 (a filter radius of 0 gives the hard 0.062)
    assert soft_partial / soft_all > 2 * hard_partial / hard_all, (soft_partial, soft_all,
                                                                   hard_partial, hard_all)


def test_soft_shadows_do_not_shadow_the_ground_itself():
    """With the figure hidden, the soft-shadowed ground equals the ground rendered without
    shadows: the wide filter's taps do not see the ground (or its 1-2 mm lines) as occluders."""
    scene = ReviewScene(read_clip(RUN), "side", 320 / 180)
    scene.set_figure_visible(False)
    for i in (0, 12, 25):
        soft = render_frame(scene, i, 320, 180).astype(int)
        bare, _ = renderer(320, 180).render(scene.scene, flags=0)  # no shadow maps at all
        assert np.abs(soft - bare).max() <= 2, i
