"""The process's one offscreen renderer (pyrender), and a frame rendered with it.

One pyrender ``OffscreenRenderer`` per process, created on first use in the process that renders
(a GL context does not survive ``fork``, and creating renderers again and again is known to fail
in pyrender); a different size only resizes its framebuffer. pyrender and PyOpenGL are imported
on first use (deferred on purpose: importing them picks a GL platform).

The renderer compiles its shaders from :data:`SHADER_DIR`: pyrender's own, with a soft-shadow
filter in ``mesh.frag`` (see the comment at its top) that a render turns on with a radius
(:func:`render`).
"""

from __future__ import annotations

import atexit
import os

import numpy as np

from . import gl

__all__ = ["renderer", "render", "render_frame", "gl_info", "SHADOW_FLAGS", "SHADER_DIR"]

SHADOW_FLAGS = 128  # pyrender.RenderFlags.SHADOWS_SPOT (the constant, so pyrender loads late)
# pyrender's mesh and shadow-map shaders (all it compiles under SHADOW_FLAGS), mesh.frag with a
# soft-shadow filter
SHADER_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "shaders")
_SOFT_DEFINE = "SOFT_SHADOW_RADIUS"  # mesh.frag's define: the filter's radius, radians
_STATE: dict = {"pid": None, "renderer": None, "programs": None}


def _program_cache(pyrender):
    """pyrender's shader program cache reading :data:`SHADER_DIR`, whose programs get the
    soft-shadow define while its ``shadow_radius`` (radians) is above 0 (the define is part of a
    program's cache key, so soft and hard programs are compiled once each)."""

    class Programs(pyrender.shader_program.ShaderProgramCache):
        shadow_radius = 0.0

        def get_program(self, vertex_shader, fragment_shader, geometry_shader=None,
                        defines=None):
            if self.shadow_radius > 0:
                defines = {**(defines or {}), _SOFT_DEFINE: f"{self.shadow_radius:.9g}"}
            return super().get_program(vertex_shader, fragment_shader, geometry_shader,
                                       defines)

    return Programs(shader_dir=SHADER_DIR)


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
        # pyrender has no public way to choose its shaders: this replaces a private attribute.
        try:
            inner = r._renderer
            inner._program_cache  # noqa: B018 - there to be replaced
            programs = _program_cache(pyrender)
        except AttributeError:
            try:
                r.delete()
            except Exception:  # a renderer of unknown shape: the error below is the one to see
                pass
            raise gl.GLError(f"pyrender {getattr(pyrender, '__version__', '?')} has no "
                             "OffscreenRenderer._renderer._program_cache (a ShaderProgramCache) "
                             "for runner_usd's shaders in runner_usd/review/shaders") from None
        inner._program_cache = programs
        _STATE.update(pid=pid, renderer=r, programs=programs)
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


def render(scene, width: int, height: int, shadow_radius: float = 0.0) -> np.ndarray:
    """Render a pyrender scene with spot-light shadows on the process's renderer.

    Parameters
    ----------
    scene : pyrender.Scene
    width, height : int
        px.
    shadow_radius : float
        Radians: the soft-shadow filter's radius seen from the light; 0 gives pyrender's hard
        shadows.

    Returns
    -------
    (height, width, 3) uint8
        Display-encoded colour (pyrender applies a 1/2.2 power).
    """
    r = renderer(width, height)
    _STATE["programs"].shadow_radius = float(shadow_radius)
    color, _ = r.render(scene, flags=SHADOW_FLAGS)
    return color


def render_frame(scene, i: int, width: int, height: int) -> np.ndarray:
    """Pose a :class:`~runner_usd.review.scene.ReviewScene` at frame ``i`` and render it
    (its shadows as :attr:`~runner_usd.review.scene.ReviewScene.shadow_radius` says).

    Returns
    -------
    (height, width, 3) uint8
        Display-encoded colour (pyrender applies a 1/2.2 power).
    """
    scene.pose(i)
    return render(scene.scene, width, height, scene.shadow_radius)
