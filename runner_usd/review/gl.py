"""The GL platform: which headless OpenGL the renderer uses, chosen before OpenGL is imported.

PyOpenGL binds to one platform (``PYOPENGL_PLATFORM``) when ``OpenGL`` is first imported, and
pyrender imports it, so the choice happens here, first, in the process that renders:

- ``egl``: EGL. Mesa's software EGL (llvmpipe) on a machine with no GPU — with
  ``EGL_PLATFORM=surfaceless``, which needs no display and no DRM device; NVIDIA's EGL on a
  GPU host.
- ``osmesa``: Mesa's off-screen software GL (Debian package ``libosmesa6``); the fallback.

The choice is, in order: the ``platform`` argument (``--gl``), the environment variable
``RUNNER_USD_GL``, ``PYOPENGL_PLATFORM`` if already set, else automatic: the first platform of
:data:`PLATFORMS` whose library loads and whose display or context initialises (a ctypes check
that does not import OpenGL, so the choice stays open). :func:`probe` runs a real render in a
subprocess per platform for ``runner-usd doctor`` (a failed GL start can abort a process).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import subprocess
import sys
import time

import numpy as np

from ..errors import RunnerError

__all__ = ["PLATFORMS", "ENV", "GLError", "select", "selected", "quick_check", "probe",
           "probe_all"]

PLATFORMS: tuple[str, ...] = ("egl", "osmesa")  # automatic order: EGL first
ENV = "RUNNER_USD_GL"

_EGL_DEFAULT_DISPLAY = 0
_EGL_PLATFORM_DEVICE = 0x313F  # EGL_PLATFORM_DEVICE_EXT
_OSMESA_RGBA = 0x1908  # GL_RGBA


class GLError(RunnerError):
    """No usable GL platform, or a platform that cannot be used in this process.

    An environment failure, not bad input: exit code 1.
    """

    exit_code = 1


def selected() -> str | None:
    """The platform this process is bound to (None while OpenGL is not imported and none set)."""
    return os.environ.get("PYOPENGL_PLATFORM") or None


def _set(platform: str) -> str:
    os.environ["PYOPENGL_PLATFORM"] = platform
    if platform == "egl":
        # Mesa's EGL without a display: surfaceless is 2-3x faster than probing X/DRM first.
        # NVIDIA's EGL ignores it. A value the user set wins.
        os.environ.setdefault("EGL_PLATFORM", "surfaceless")
    return platform


def select(platform: str | None = None) -> str:
    """Choose the GL platform for this process and set ``PYOPENGL_PLATFORM``.

    Parameters
    ----------
    platform : {"auto", "egl", "osmesa"} or None
        None: ``$RUNNER_USD_GL``, then ``$PYOPENGL_PLATFORM``, then automatic.

    Returns
    -------
    str
        The platform chosen.

    Raises
    ------
    GLError
        When no platform works, the one asked for is unknown, or OpenGL is already imported
        with another platform (a process keeps its first platform).
    """
    want = (platform or os.environ.get(ENV) or os.environ.get("PYOPENGL_PLATFORM") or "auto")
    want = want.strip().lower()
    if want not in ("auto", *PLATFORMS):
        raise GLError(f"GL platform {want!r} is not known; allowed: auto, "
                      + ", ".join(PLATFORMS))
    current = selected()
    if "OpenGL" in sys.modules:
        # Too late to choose: PyOpenGL is bound. Accept it if it is what was asked for.
        if want in ("auto", current):
            if current is None:
                raise GLError("OpenGL was imported before a GL platform was chosen; import "
                              "runner_usd.review before pyrender or OpenGL")
            return current
        raise GLError(f"GL platform {want!r} asked for, but this process already uses "
                      f"{current!r} (chosen before OpenGL was imported); start a new process")
    if want != "auto":
        ok, why = quick_check(want)
        if not ok:
            raise GLError(f"GL platform {want!r} does not work here: {why} "
                          "(run `runner-usd doctor` to see all platforms)")
        return _set(want)
    reasons = []
    for p in PLATFORMS:
        ok, why = quick_check(p)
        if ok:
            return _set(p)
        reasons.append(f"{p}: {why}")
    raise GLError("no headless GL platform works here (" + "; ".join(reasons) + "); install "
                  "Mesa's EGL (libegl-mesa0 libgl1-mesa-dri) or OSMesa (libosmesa6)")


def quick_check(platform: str) -> tuple[bool, str]:
    """Whether a platform's library loads and initialises, without importing OpenGL.

    Returns
    -------
    (bool, str)
        Success and a one-line reason (the library and version, or what failed).
    """
    if platform == "egl":
        return _check_egl()
    if platform == "osmesa":
        return _check_osmesa()
    return False, f"unknown platform {platform!r}"


def _load(names) -> ctypes.CDLL | None:
    for n in names:
        if not n:
            continue
        try:
            return ctypes.CDLL(n)
        except OSError:
            continue
    return None


def _egl_display(lib):
    """The display pyrender will use: EGL device ``$EGL_DEVICE_ID`` (default 0) through
    ``eglGetPlatformDisplayEXT`` when the device extension exists (NVIDIA, recent Mesa),
    else the default display. Returns (display or None, description)."""
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    qd = lib.eglGetProcAddress(b"eglQueryDevicesEXT")
    gpd = lib.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if qd and gpd:
        query = ctypes.CFUNCTYPE(ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p),
                                 ctypes.POINTER(ctypes.c_int))(qd)
        n = ctypes.c_int()
        if query(0, None, ctypes.byref(n)) and n.value > 0:
            devs = (ctypes.c_void_p * n.value)()
            query(n.value, devs, ctypes.byref(n))
            dev = int(os.environ.get("EGL_DEVICE_ID", "0") or 0)
            if not 0 <= dev < n.value:
                return None, f"EGL_DEVICE_ID={dev} but {n.value} EGL device(s)"
            get = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p,
                                   ctypes.c_void_p)(gpd)
            return get(_EGL_PLATFORM_DEVICE, devs[dev], None), f"device {dev} of {n.value}"
    lib.eglGetDisplay.restype = ctypes.c_void_p
    lib.eglGetDisplay.argtypes = [ctypes.c_void_p]
    return lib.eglGetDisplay(ctypes.c_void_p(_EGL_DEFAULT_DISPLAY)), "default display"


def _check_egl() -> tuple[bool, str]:
    lib = _load(["libEGL.so.1", ctypes.util.find_library("EGL")])
    if lib is None:
        return False, "libEGL.so.1 not found (Debian: libegl1 and libegl-mesa0 or a GPU driver)"
    env = os.environ.get("EGL_PLATFORM")
    os.environ.setdefault("EGL_PLATFORM", "surfaceless")  # as _set will, so the check is true
    try:
        lib.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int),
                                      ctypes.POINTER(ctypes.c_int)]
        lib.eglTerminate.argtypes = [ctypes.c_void_p]
        lib.eglGetError.restype = ctypes.c_int
        dpy, which = _egl_display(lib)
        if not dpy:
            return False, f"no EGL display ({which}; EGL error 0x{lib.eglGetError():x})"
        major, minor = ctypes.c_int(), ctypes.c_int()
        if not lib.eglInitialize(dpy, ctypes.byref(major), ctypes.byref(minor)):
            return False, f"eglInitialize failed ({which}; EGL error 0x{lib.eglGetError():x})"
        lib.eglQueryString.restype = ctypes.c_char_p
        lib.eglQueryString.argtypes = [ctypes.c_void_p, ctypes.c_int]
        vendor = (lib.eglQueryString(dpy, 0x3053) or b"?").decode(errors="replace")  # VENDOR
        lib.eglTerminate(dpy)
        return True, f"EGL {major.value}.{minor.value} ({vendor}, {which})"
    finally:
        if env is None and selected() != "egl":
            os.environ.pop("EGL_PLATFORM", None)


def _check_osmesa() -> tuple[bool, str]:
    lib = _load(["libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so",
                 ctypes.util.find_library("OSMesa")])
    if lib is None:
        return False, "libOSMesa not found (Debian: apt-get install libosmesa6)"
    if not hasattr(lib, "OSMesaCreateContextAttribs"):
        return False, "libOSMesa lacks OSMesaCreateContextAttribs (too old for pyrender)"
    lib.OSMesaCreateContextExt.restype = ctypes.c_void_p
    lib.OSMesaCreateContextExt.argtypes = [ctypes.c_uint, ctypes.c_int, ctypes.c_int,
                                           ctypes.c_int, ctypes.c_void_p]
    lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
    ctx = lib.OSMesaCreateContextExt(_OSMESA_RGBA, 24, 0, 0, None)
    if not ctx:
        return False, "OSMesaCreateContextExt failed"
    lib.OSMesaDestroyContext(ctx)
    return True, "OSMesa (Mesa off-screen)"


# ---------------------------------------------------------------------------------------------
# Full probe: a real pyrender render in a fresh process per platform.

def probe(platform: str, timeout: float = 60.0) -> dict:
    """Render a small scene with one platform in a subprocess.

    Returns
    -------
    dict
        ``platform``, ``ok`` (bool), ``reason`` (one line), and when it worked ``renderer``,
        ``version`` (GL strings) and ``ms`` (milliseconds per 160x90 frame).
    """
    env = {k: v for k, v in os.environ.items() if k not in ("PYOPENGL_PLATFORM", ENV)}
    cmd = [sys.executable, "-c", f"from runner_usd.review.gl import _probe_main; "
                                 f"_probe_main({platform!r})"]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return {"platform": platform, "ok": False, "reason": f"no answer in {timeout:g} s"}
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                break
    err = [s for s in p.stderr.strip().splitlines() if s.strip()]
    why = err[-1].strip() if err else f"exited with code {p.returncode}"
    return {"platform": platform, "ok": False, "reason": why[:300]}


def probe_all(timeout: float = 60.0) -> list[dict]:
    """:func:`probe` for every platform of :data:`PLATFORMS`, plus which one ``auto`` picks."""
    out = []
    for p in PLATFORMS:
        ok, why = quick_check(p)
        r = probe(p, timeout) if ok else {"platform": p, "ok": False, "reason": why}
        r["check"] = why
        out.append(r)
    return out


def _probe_main(platform: str) -> None:  # runs in the probe subprocess

    result = {"platform": platform, "ok": False}
    try:
        select(platform)
        # deferred: PyOpenGL, pyrender, trimesh, loaded on first use
        import pyrender
        import trimesh
        from OpenGL import GL

        r = pyrender.OffscreenRenderer(160, 90)
        scene = pyrender.Scene(bg_color=[0, 0, 0, 1], ambient_light=[0.5, 0.5, 0.5])
        scene.add(pyrender.Mesh.from_trimesh(trimesh.creation.box((1, 1, 1))))
        pose = np.eye(4)
        pose[2, 3] = 3.0
        scene.add(pyrender.PerspectiveCamera(yfov=0.8), pose=pose)
        scene.add(pyrender.DirectionalLight(intensity=3.0), pose=pose)
        r.render(scene)
        t0 = time.perf_counter()
        color, _ = r.render(scene)
        ms = (time.perf_counter() - t0) * 1e3
        if not (color > 0).any():
            raise RuntimeError("rendered an empty image")
        result.update(ok=True, renderer=GL.glGetString(GL.GL_RENDERER).decode(),
                      version=GL.glGetString(GL.GL_VERSION).decode(), ms=round(ms, 2),
                      reason="renders")
        r.delete()
    except BaseException as e:  # report, never raise: this is the probe
        msg = str(e).strip().splitlines()
        result["reason"] = f"{type(e).__name__}: {msg[-1] if msg else ''}"[:300]
    print(json.dumps(result), flush=True)
