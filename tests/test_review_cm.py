"""The Figure 13 plot reads the centre of mass the animation file stores (runner:cm:current /
runner:cm:target), never Python objects; only a file without them falls back to an
approximation, and the plot says so. The clips are written here from a real simulated run."""

from __future__ import annotations

import numpy as np
import pytest

from runner_usd import genes
from runner_usd.review import plots
from runner_usd.review.clip import derive_cm, read_clip
from runner_usd.usd import animation


@pytest.fixture(scope="module")
def motion():
    from runner_usd.model import simulate

    sim = simulate(genes.default_gene()[None])
    assert sim.feasible[0]
    return sim.motion(0, fps=24.0, cycles=2)


def _meta(png):
    from OpenImageIO import ImageInput

    inp = ImageInput.open(str(png))
    try:
        spec = inp.spec()
        return {k: spec.getattribute(k) for k in ("runner:plot", "runner:cmSource")}
    finally:
        inp.close()


@pytest.mark.parametrize("up,mpu,root_motion", [("Y", 1.0, "travel"), ("Z", 0.01, "in_place")])
def test_plotted_cm_is_the_motions_cm(tmp_path, motion, up, mpu, root_motion):
    path = animation.write_animation(motion, tmp_path / "run.usdc", up_axis=up,
                                     meters_per_unit=mpu, root_motion=root_motion)
    clip = read_clip(str(path))
    cs = plots.cm_series(clip)
    ref = motion if root_motion == "travel" else animation.in_place(motion)
    assert cs["source"] == "file"
    assert np.ptp(ref.cm_target[:, 0] - ref.cm_current[:, 0]) > 0.01  # two distinct series
    np.testing.assert_allclose(cs["current"], ref.cm_current, atol=1e-6)
    np.testing.assert_allclose(cs["target"], ref.cm_target, atol=1e-6)
    for k in ("current", "target"):  # the plotted components, on the plot's own axes
        want = getattr(ref, f"cm_{k}")
        np.testing.assert_allclose(cs[f"{k}_forward"], want @ cs["forward"], atol=1e-6)
        np.testing.assert_allclose(cs[f"{k}_lateral"], want @ cs["lateral"], atol=1e-6)
        np.testing.assert_allclose(cs[f"{k}_height"], want[:, 1], atol=1e-6)
    info = plots.cm_plot(clip, str(tmp_path / "cm.png"))
    assert info["cm_source"] == "file" and "from the file" in info["title"]
    d = ref.cm_target - ref.cm_current
    assert info["mean_abs_lateral_error"] == pytest.approx(np.mean(np.abs(d[:, 2])), abs=1e-6)
    assert _meta(tmp_path / "cm.png") == {"runner:plot": "cm", "runner:cmSource": "file"}


def test_file_without_cm_falls_back_and_says_so(tmp_path, motion):
    from pxr import Sdf

    path = animation.write_animation(motion, tmp_path / "run.usda")
    layer = Sdf.Layer.FindOrOpen(str(path))
    skel = layer.GetPrimAtPath("/Runner/Skel")
    for name in (animation.CM_CURRENT, animation.CM_TARGET):
        skel.RemoveProperty(skel.properties[name])
    layer.Save()
    clip = read_clip(str(path))
    cs = plots.cm_series(clip)
    assert cs["source"] == "joints"
    cur, tar = derive_cm(clip)
    np.testing.assert_array_equal(cs["target"], tar)
    np.testing.assert_allclose(cs["current"], motion.cm_current, atol=1e-4)  # eq 10, same body
    assert np.abs(cs["target"] - motion.cm_target).max() > 1e-3  # only an approximation
    info = plots.cm_plot(clip, str(tmp_path / "cm.png"))
    assert info["cm_source"] == "joints" and "APPROXIMATED" in info["title"]
    assert _meta(tmp_path / "cm.png")["runner:cmSource"] == "joints"
