"""Batches: many runs from one TOML spec, each evolved, delivered as USD, rendered and summed up.

::

    from runner_usd.batch import load, run_serial, summarize
    batch = load("samples/batch_small.toml")          # checked before any work (exit 2 on error)
    results = run_serial(batch.runs, "out")           # or runner_usd.farm.run_batch on Dask
    summarize(results)

Modules, in dependency order: :mod:`.batch_spec` (the TOML spec, resolved runs, derived seeds),
:mod:`.stages` (evolve, render, finish: the per-run functions the executors call),
:mod:`.summary` (table and JSON) and :mod:`.serial` (the in-process executor). The gait
library asset is :mod:`runner_usd.usd.library`. The model and the USD writers know nothing of
batches; this package only composes them.
"""

from __future__ import annotations

from .batch_spec import Batch, derive_seed, load, loads, resolve
from .serial import run_serial
from .stages import (
    chunk_range,
    evolve_stage,
    finish_stage,
    is_complete,
    read_run,
    render_stage,
    run_dir,
    stale,
)
from .summary import format_table, summarize, write_summary

__all__ = [
    "Batch", "load", "loads", "resolve", "derive_seed",
    "evolve_stage", "render_stage", "finish_stage", "is_complete", "read_run", "run_dir",
    "chunk_range", "stale",
    "summarize", "write_summary", "format_table",
    "run_serial",
]
