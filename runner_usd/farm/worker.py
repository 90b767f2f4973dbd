"""Per-worker setup: the GL platform and the USD schema, before any task runs in a worker.

PyOpenGL binds to one platform when ``OpenGL`` is first imported, and usd-core reads codeless
schemas only if they are registered before its schema registry exists, so both must happen in
each worker process before a task touches USD or GL. :class:`WorkerSetup` is a Dask
``WorkerPlugin`` registered on the client: the scheduler hands it to every worker that joins
later (a replacement for a dead worker, an autoscaled one) before that worker runs a task.

Unpickling the plugin imports :mod:`runner_usd`, which registers the schema (see
:mod:`runner_usd.usd.schema`); :meth:`WorkerSetup.setup` then checks that it loaded and chooses
the GL platform with :func:`runner_usd.review.gl.select` (a ctypes check; OpenGL is not
imported) and the worker's share of Mesa's render threads (``LP_NUM_THREADS``). A worker with
no usable GL still runs evolution tasks; its render tasks fail with the reason recorded here.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading

from distributed import WorkerPlugin

from ..review import gl

__all__ = ["PLUGIN_NAME", "LP_THREADS", "WorkerSetup", "worker_state", "check_workers"]

PLUGIN_NAME = "runner-usd-setup"
LP_THREADS = "LP_NUM_THREADS"  # Mesa llvmpipe's render threads per process

# What setup found in this (worker) process; read by worker_state().
_STATE: dict = {"setup": False, "gl": None, "gl_error": None, "schema": False,
                "sigint_ignored": False}


class WorkerSetup(WorkerPlugin):
    """Prepare a worker process for runner_usd tasks.

    Parameters
    ----------
    gl : {"auto", "egl", "osmesa"} or None
        GL platform for :func:`runner_usd.review.gl.select` (None: the worker's
        ``$RUNNER_USD_GL``, then ``$PYOPENGL_PLATFORM``, then automatic).
    log_level : int
        Level of the ``runner_usd`` logger in the worker; its records go to the worker's log
        (``client.get_worker_logs()``), which the batch quotes when a task fails.
    ignore_sigint : bool
        Ignore SIGINT in the worker process. For local workers, which share the terminal's
        process group: Ctrl-C is for the client, which cancels the batch and closes the
        cluster; a worker killed by it midway would only add tracebacks.
    """

    name = PLUGIN_NAME

    def __init__(self, gl: str | None = None, log_level: int = logging.INFO,
                 ignore_sigint: bool = False):
        self.gl = gl
        self.log_level = int(log_level)
        self.ignore_sigint = bool(ignore_sigint)

    def setup(self, worker) -> None:
        # deferred: usd-core (pxr), loaded on first use
        from ..usd import schema

        schema.require()  # raises RunnerError when RunnerGeneAPI has no definition here
        _STATE["schema"] = schema.is_registered()
        # Mesa's software GL (llvmpipe) starts a thread per core in every process; a worker
        # gets its share: its own thread count unless the cluster set one (a LocalCluster sets
        # cores / workers).
        os.environ.setdefault(LP_THREADS, str(max(1, int(getattr(worker, "nthreads", 1) or 1))))
        _STATE["gl"], _STATE["gl_error"] = _select_gl(self.gl)
        log = logging.getLogger("runner_usd")
        log.setLevel(self.log_level)
        handler = getattr(worker, "_deque_handler", None)  # the worker's own log (get_logs)
        if handler is not None and handler not in log.handlers:
            log.addHandler(handler)
        if self.ignore_sigint and threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        _STATE["sigint_ignored"] = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        _STATE["setup"] = True


def _select_gl(platform: str | None) -> tuple[str | None, str | None]:
    try:
        return gl.select(platform), None
    except gl.GLError as e:  # evolution still works; renders will report this
        return None, str(e)


def worker_state() -> dict:
    """What the setup did in this process (run it on workers with ``client.run``).

    Returns
    -------
    dict
        ``setup`` (the plugin ran), ``schema`` (RunnerGeneAPI has a prim definition),
        ``gl`` (platform chosen or None), ``gl_error``, ``pyopengl_platform`` and
        ``egl_platform``, ``lp_num_threads`` (the environment), ``opengl_imported``,
        ``sigint_ignored``, ``pid``.
    """
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import schema

    return {**_STATE, "schema": schema.is_registered(),
            "pyopengl_platform": os.environ.get("PYOPENGL_PLATFORM"),
            "egl_platform": os.environ.get("EGL_PLATFORM"),
            "lp_num_threads": os.environ.get(LP_THREADS),
            "opengl_imported": "OpenGL" in sys.modules, "pid": os.getpid()}


def check_workers(client) -> dict[str, dict]:
    """:func:`worker_state` of every worker, ``{address: state}``."""
    return client.run(worker_state)
