"""A DEAP-style ``map`` on Dask, so that one large population is evaluated across workers.

::

    with farm.connect(workers=2) as client:
        result = evolve(spec, seed=1, map=farm.DaskMap(client), chunks=8)

:func:`runner_usd.evolve.evolve` cuts each generation into ``chunks`` gene arrays and calls
``map(fn, chunks)``; each chunk's scores depend on its genes only, and the results come back in
order, so the best gene is bit-identical to an in-process run whatever the number of workers.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable

from .cluster import connect_from_args

__all__ = ["DaskMap", "evolve_map"]


class DaskMap:
    """``map(fn, chunks) -> list`` that runs each chunk as a Dask task.

    Parameters
    ----------
    client : distributed.Client, optional
        The client to submit through. None: from inside a Dask task, through
        ``distributed.worker_client()`` (the calling task leaves the worker's thread pool while
        it waits, so the chunks can run on the same worker).
    """

    def __init__(self, client=None):
        self.client = client

    def __call__(self, fn: Callable, chunks: Iterable) -> list:
        chunks = list(chunks)
        if self.client is not None:
            return self.client.gather(self.client.map(fn, chunks, pure=False))
        # deferred: Dask, loaded on first use
        from distributed import worker_client

        with worker_client() as client:
            return client.gather(client.map(fn, chunks, pure=False))

    @property
    def threads(self) -> int:
        """Worker threads of the cluster now: a natural ``chunks`` (0 without a client)."""
        if self.client is None:
            return 0
        return sum(w["nthreads"] for w in self.client.scheduler_info()["workers"].values())


@contextlib.contextmanager
def evolve_map(args):
    """For ``runner-usd evolve``: ``(map, chunks)`` from ``--workers/--scheduler/--chunks``.

    Without ``--workers`` or ``--scheduler``: ``(None, args.chunks)``, the in-process run.
    With either: a cluster from :func:`~runner_usd.farm.cluster.connect_from_args` and a
    :class:`DaskMap` on it; ``chunks`` is ``--chunks`` when above 1, else one per worker thread.
    The cluster closes when the block ends.
    """
    chunks = int(getattr(args, "chunks", 1) or 1)
    if getattr(args, "workers", None) is None and getattr(args, "scheduler", None) is None:
        yield None, chunks
        return

    with connect_from_args(args) as client:
        m = DaskMap(client)
        yield m, chunks if chunks > 1 else max(1, m.threads)
