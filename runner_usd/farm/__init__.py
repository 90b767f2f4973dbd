"""The farm: batches and large populations on Dask, a LocalCluster or an existing cluster.

::

    from runner_usd import farm
    with farm.connect(workers=2) as client:              # or farm.connect("tls://head:8786")
        summaries = farm.run_batch(client, batch.runs, "out/")
        result = evolve(spec, seed=1, map=farm.DaskMap(client), chunks=8)

Modules, in dependency order: :mod:`.worker` (per-worker setup: GL platform, USD schema),
:mod:`.cluster` (connecting; command-line options), :mod:`.maps` (a DEAP-style map on Dask),
:mod:`.graph` (a batch as a graph of stage tasks) and :mod:`.selftest` (stand-in stages for
tests and the benchmark). The farm only composes: the stages it runs are
:mod:`runner_usd.batch.stages`, and nothing below it knows about Dask.
"""

from __future__ import annotations

import importlib

# name -> module of this package; imported on first use, so that the command line can add its
# Dask options without importing Dask (``distributed`` takes half a second to import).
_EXPORTS = {
    "connect": "cluster", "connect_from_args": "cluster", "add_cluster_arguments": "cluster",
    "dask_log_level": "cluster", "DEFAULT_ALLOWED_FAILURES": "cluster", "cores": "cluster",
    "run_batch": "graph", "task_keys": "graph",
    "DaskMap": "maps", "evolve_map": "maps",
    "WorkerSetup": "worker", "PLUGIN_NAME": "worker", "worker_state": "worker",
    "check_workers": "worker",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_EXPORTS])
