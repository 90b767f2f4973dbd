"""Rendering a clip in frame chunks (as the farm does) gives the pixels of one whole render.

Fixture: tests/data/review_run.usda (a two-cycle synthetic run, time codes 0..32).
"""

from __future__ import annotations

import os

import numpy as np

from runner_usd.review.render import render_clip

RUN = os.path.join(os.path.dirname(__file__), "data", "review_run.usda")


def _png(path):
    from OpenImageIO import ImageBuf

    buf = ImageBuf(str(path))
    spec = buf.spec()
    return np.asarray(buf.get_pixels("uint8")).reshape(spec.height, spec.width, spec.nchannels)


def test_chunked_frames_equal_the_whole_render(tmp_path):
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    render_clip(RUN, str(whole), frames="0:12", size=(96, 54), progress=False)
    for rng in ("0:5", "6:12"):
        render_clip(RUN, str(parts), frames=rng, size=(96, 54), progress=False)
    names = sorted(p.name for p in whole.iterdir())
    assert len(names) == 13 and names == sorted(p.name for p in parts.iterdir())
    for n in names:
        assert np.array_equal(_png(whole / n), _png(parts / n)), n
    # and the frames differ from one another: the comparison is not of blank images
    assert not np.array_equal(_png(whole / names[0]), _png(whole / names[6]))
