"""The process's one offscreen renderer (pyrender), and a frame rendered with it.

One pyrender ``OffscreenRenderer`` per process, created on first use in the process that renders
(a GL context does not survive ``fork``, and creating renderers again and again is known to fail
in pyrender); a different size only resizes its framebuffer. pyrender and PyOpenGL are imported
on first use (deferred on purpose: importing them picks a GL platform).
"""

from __future__ import annotations

import atexit
import os

import numpy as np

from . import gl

__all__ = ["renderer", "render_frame", "gl_info", "SHADOW_FLAGS"]

SHADOW_FLAGS = 128  # pyrender.RenderFlags.SHADOWS_SPOT (the constant, so pyrender loads late)
_STATE: dict = {"pid": None, "renderer": None}


def renderer(width: int, height: int):
    """The process's offscreen renderer at this size, created on first use.

    Raises
    ------
    GLError
        When the chosen GL platform cannot start a context.
    """
    pid = os.getpid()
    if _STATE["pid"] is not None and _STATE["pid"] != pid:
        # Mesa's EGL/OSMesa state (and llvmpipe's threads) do not survive fork: even a new
        # context fails in the child. Say so instead of crashing inside EGL.
        raise gl.GLError(f"this process was forked from process {_STATE['pid']} after it had "
                         "started GL; a GL context does not survive fork: render in a spawned "
                         "process (multiprocessing 'spawn', Dask's default) or start GL only "
                         "in the worker")
    if _STATE["pid"] is None:  # first use in this process
        platform = gl.select()
        # deferred: pyrender, loaded on first use
        import pyrender

        try:
            r = pyrender.OffscreenRenderer(width, height)
        except Exception as e:
            msg = str(e).strip().splitlines()
            raise gl.GLError(f"GL platform {platform!r}: cannot start an offscreen renderer "
                             f"({type(e).__name__}: {msg[-1] if msg else ''}); run "
                             "`runner-usd doctor`") from None
        _STATE.update(pid=pid, renderer=r)
        atexit.register(_close, pid)  # before interpreter teardown, or PyOpenGL prints noise
    r = _STATE["renderer"]
    if (r.viewport_width, r.viewport_height) != (width, height):
        r.viewport_width, r.viewport_height = width, height
    return r


def _close(pid: int) -> None:
    r = _STATE.get("renderer")
    if r is not None and _STATE.get("pid") == pid == os.getpid():
        try:
            r.delete()
        except Exception:  # at exit, a failed GL teardown is not worth a traceback
            pass
        _STATE["renderer"] = None


def gl_info() -> dict:
    """Platform, GL renderer and version strings of this process's renderer (starts it)."""
    renderer(16, 16)
    # deferred: PyOpenGL, loaded on first use
    from OpenGL import GL

    r = _STATE["renderer"]
    r._platform.make_current()
    try:
        return {"platform": gl.selected(),
                "renderer": GL.glGetString(GL.GL_RENDERER).decode(errors="replace"),
                "version": GL.glGetString(GL.GL_VERSION).decode(errors="replace")}
    finally:
        r._platform.make_uncurrent()


def render_frame(scene, i: int, width: int, height: int) -> np.ndarray:
    """Pose a :class:`~runner_usd.review.scene.ReviewScene` at frame ``i`` and render it.

    Returns
    -------
    (height, width, 3) uint8
        Display-encoded colour (pyrender applies a 1/2.2 power).
    """
    scene.pose(i)
    color, _ = renderer(width, height).render(scene.scene, flags=SHADOW_FLAGS)
    return color
