"""The in-process executor: every run's stages one after the other, in this process.

The same stages, in the same order of data, as the Dask farm (:mod:`runner_usd.farm`), so a
serial batch and a farmed one write the same files. Useful without a cluster, for debugging
(tracebacks in one process) and as the reference the farm's results are compared with.
"""

from __future__ import annotations

import logging

from ..errors import ParameterError
from .stages import evolve_stage, finish_stage, is_complete, read_run, render_stage

__all__ = ["run_serial"]

log = logging.getLogger(__name__)


def run_serial(runs: list[dict], out_dir: str, force: bool = False, render_chunks: int = 1,
               progress: bool = True) -> list[dict]:
    """Run a batch in this process.

    Parameters
    ----------
    runs : list of dict
        Resolved runs (:attr:`runner_usd.batch.batch_spec.Batch.runs`).
    out_dir : str
        The batch folder; run NAME writes into ``out_dir/NAME/``.
    force : bool
        Redo runs that are complete (:func:`~runner_usd.batch.stages.is_complete`).
    render_chunks : int
        Frame chunks per run (rendered one after the other here; the farm spreads them).
    progress : bool
        A tqdm bar over runs on stderr.

    Returns
    -------
    list of dict
        One run summary per run, in the order of ``runs`` (:func:`finish_stage`'s dict, or the
        run.json of a complete run with ``skipped: True``).

    Raises
    ------
    KeyboardInterrupt
        Passed on; runs finished before it are complete on disk, the one in progress resumes.
    """
    # deferred: tqdm, loaded on first use
    from tqdm.auto import tqdm


    if isinstance(render_chunks, bool) or not isinstance(render_chunks, int) or render_chunks < 1:
        raise ParameterError("render_chunks", render_chunks, "an integer >= 1")
    results = []
    bar = tqdm(total=len(runs), desc="batch", unit="run", disable=not progress,
               dynamic_ncols=True)
    try:
        for run in runs:
            bar.set_postfix_str(run["name"], refresh=True)
            if not force and is_complete(run, out_dir):
                log.info("run %s: complete, skipped", run["name"])
                res = {**read_run(run, out_dir), "skipped": True}
            else:
                evolved = evolve_stage(run, out_dir, force)
                renders = [render_stage(evolved, k, render_chunks) for k in range(render_chunks)]
                res = {**finish_stage(evolved, renders), "skipped": False}
            if res.get("status") != "ok":
                log.warning("run %s failed: %s", run["name"], res.get("reason"))
            results.append(res)
            bar.update(1)
    finally:
        bar.close()
    return results
