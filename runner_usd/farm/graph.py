"""A batch as a Dask graph: per run, evolve → render chunks → finish, on any cluster.

::

    with farm.connect() as client:
        summaries = farm.run_batch(client, batch.runs, "out/")

For each run that is not complete (or every run with ``force``), three kinds of task are
submitted, futures passed as arguments so Dask orders them::

    evolve-<name>  ->  render-<name>-1of2, render-<name>-2of2  ->  finish-<name>

The stage functions are :mod:`runner_usd.batch.stages` (top-level and pure: each is a function
of its arguments, the run's seed among them), so a run gives the same genes and the same bytes
whichever worker runs it and however many there are. Keys are made from the run names and a
token of the inputs, so the graph is the same on every submission.

Faults:

- A stage that *returns* ``status: "failed"`` (infeasible speed, bad input) is a result like
  any other; its run's summary says why.
- A stage that *raises* ends its run's tasks; the summary holds ``status: "failed"``, the
  ``stage``, the ``reason`` (exception type and message), the remote ``traceback`` and the
  tail of that worker's ``log``. The other runs finish.
- A worker that dies has its tasks rerun elsewhere by the scheduler; a task that has been on
  ``allowed-failures + 1`` dying workers fails with Dask's ``KilledWorker``, reported the same
  way.
- Ctrl-C (``KeyboardInterrupt``) cancels (releases) what is outstanding and is raised again;
  finished runs are complete on disk, and a re-run skips them (the evolve stage resumes from
  its checkpoint).
"""

from __future__ import annotations

import logging
import os
import traceback as _traceback
from collections.abc import Callable, Sequence

from ..errors import ParameterError

__all__ = ["run_batch", "task_keys"]

log = logging.getLogger(__name__)

_LOG_TAIL = 12  # worker log lines quoted with a failure
_TB_LINES = 30  # traceback lines kept


def _stage_module(stages):
    if stages is not None:
        return stages
    # deferred: usd-core (pxr), loaded on first use
    from ..batch import stages as real

    return real


def task_keys(run: dict, out_dir: str, force: bool, render_chunks: int) -> dict:
    """The Dask keys of a run's tasks: ``{"evolve": k, "render": [k, ...], "finish": k}``.

    Deterministic: the run's name plus a short token of everything that goes into its tasks,
    so a changed run (or ``force``) never reuses a result the scheduler still holds.
    """
    # deferred: Dask, loaded on first use
    from dask.base import tokenize

    name = run["name"]
    tok = tokenize(run, str(out_dir), bool(force), int(render_chunks))[:10]
    n = int(render_chunks)
    return {"evolve": f"evolve-{name}-{tok}",
            "render": [f"render-{name}-{k + 1}of{n}-{tok}" for k in range(n)],
            "finish": f"finish-{name}-{tok}"}


def run_batch(client, runs: Sequence[dict], out_dir, *, force: bool = False,
              render_chunks: int = 2, progress: bool = True, stages=None,
              on_result: Callable[[dict], None] | None = None) -> list[dict]:
    """Run a batch on a Dask cluster and return every run's summary, in the order of ``runs``.

    Parameters
    ----------
    client : distributed.Client
        E.g. from :func:`runner_usd.farm.connect`; the workers must see ``out_dir`` (a shared
        file system on a real cluster).
    runs : sequence of dict
        Resolved runs (:func:`runner_usd.batch.batch_spec.load`), each with a unique ``name``.
    out_dir : path-like
    force : bool
        Redo complete runs too (passed on to the evolve stage).
    render_chunks : int
        Frame chunks per run, each its own task.
    progress : bool
        A tqdm bar over finished runs (and, in its text, frame chunks) on stderr.
    stages : module, optional
        Provides ``evolve_stage``, ``render_stage``, ``finish_stage``, ``is_complete`` and
        ``read_run``; :mod:`runner_usd.batch.stages` if None.
    on_result : callable, optional
        Called with each run's summary as it finishes (in completion order).

    Returns
    -------
    list of dict
        One summary per run, as :func:`runner_usd.batch.run_serial` gives them: the finish
        stage's (``skipped`` False), a complete run's run.json (``skipped`` True), or for a
        task that raised or was lost with its workers: ``name``, ``run``, ``status``
        "failed", ``final`` False, ``stage``, ``reason``, ``traceback``, ``worker``, ``log``.

    Raises
    ------
    ParameterError
        Duplicate run names or ``render_chunks`` < 1.
    KeyboardInterrupt
        After cancelling the outstanding tasks.
    """
    # deferred: Dask, tqdm, loaded on first use
    from distributed import as_completed
    from tqdm.auto import tqdm


    st = _stage_module(stages)
    # absolute: a worker's working folder is not the client's (the same path must reach the
    # same files on every worker: one machine, or a shared file system)
    out = os.path.abspath(os.fspath(out_dir))
    if isinstance(render_chunks, bool) or not isinstance(render_chunks, int) or render_chunks < 1:
        raise ParameterError("render_chunks", render_chunks, "an integer >= 1")
    names = [r["name"] for r in runs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError("run name", dup[0], "unique names (a run's folder and task keys)")

    summaries: dict[str, dict] = {}
    todo = []
    for run in runs:
        if not force and st.is_complete(run, out):
            summaries[run["name"]] = _stored_summary(st, run, out)
        else:
            todo.append(run)
    if not todo:
        return [summaries[n] for n in names]

    # Depth first: a run's renders and finish outrank the next run's evolve, so runs finish
    # (and are safe on disk) one after another rather than all at the end.
    by_name = {r["name"]: r for r in todo}
    owner: dict[str, tuple[str, str, int]] = {}  # future key -> (run name, kind, chunk)
    stage_futures: dict[str, dict] = {}
    futures = []
    for i, run in enumerate(todo):
        keys = task_keys(run, out, force, render_chunks)
        prio = 2 * (len(todo) - i)
        ev = client.submit(st.evolve_stage, run, out, force, key=keys["evolve"], priority=prio)
        rs = [client.submit(st.render_stage, ev, k, render_chunks, key=key, priority=prio + 1)
              for k, key in enumerate(keys["render"])]
        fin = client.submit(st.finish_stage, ev, rs, key=keys["finish"], priority=prio + 1)
        stage_futures[run["name"]] = {"evolve": ev, "render": rs, "finish": fin}
        owner[ev.key] = (run["name"], "evolve", -1)
        owner.update({f.key: (run["name"], "render", k) for k, f in enumerate(rs)})
        owner[fin.key] = (run["name"], "finish", -1)
        futures += [ev, *rs, fin]

    total_chunks = len(todo) * render_chunks
    chunks_done = frames = failed = 0
    bar = tqdm(total=len(todo), desc="batch", unit="run", disable=not progress,
               dynamic_ncols=True)
    try:
        for fut in as_completed(futures):
            name, kind, k = owner[fut.key]
            if kind == "render" and fut.status == "finished":
                chunks_done += 1
                frames += _frames(fut.result())
            elif kind == "finish":
                if fut.status == "finished":
                    summary = {**fut.result(), "skipped": False}
                else:
                    summary = _failure(client, by_name[name], stage_futures[name],
                                       render_chunks)
                summaries[name] = summary
                failed += summary.get("status") != "ok"
                bar.update(1)
                if on_result is not None:
                    on_result(summary)
            bar.set_postfix_str(f"chunks {chunks_done}/{total_chunks} frames {frames} "
                                f"failed {failed}", refresh=False)
    except BaseException:  # Ctrl-C or a failing callback: stop the cluster's work for this batch
        # Releasing our futures cancels what no other client wants: queued tasks are dropped,
        # running ones abandoned. (client.cancel would do the same, but its late
        # "cancelled-keys" report would also cancel a re-submission of these same keys.)
        for f in futures:
            f.release()
        raise
    finally:
        bar.close()
    return [summaries[n] for n in names]


def _frames(result) -> int:
    """Frames a render chunk rendered: its ``count`` (or ``frames``, a number or a list)."""
    if isinstance(result, dict):
        v = result.get("count", result.get("frames", 0))
        if isinstance(v, int | float) and not isinstance(v, bool):
            return int(v)
        if isinstance(v, list | tuple):
            return len(v)
    return 0


def _stored_summary(st, run: dict, out: str) -> dict:
    """A complete run's summary, as the serial executor gives it: its run.json, skipped."""
    data = st.read_run(run, out) if hasattr(st, "read_run") else None
    return {**(data or {"name": run["name"], "status": "ok"}), "skipped": True}


def _erred_on(keys, dask_scheduler=None) -> dict[str, list[str]]:  # runs on the scheduler
    out = {}
    for k in keys:
        ts = dask_scheduler.tasks.get(k)
        if ts is not None:
            out[k] = sorted(getattr(ts, "erred_on", None) or ())
    return out


def _failure(client, run: dict, futs: dict, render_chunks: int) -> dict:
    """The summary of a run whose tasks raised or were lost: the first stage that failed."""
    order = [("evolve", futs["evolve"])]
    order += [(f"render {k + 1}/{render_chunks}", f) for k, f in enumerate(futs["render"])]
    order.append(("finish", futs["finish"]))
    stage, fut = next(((s, f) for s, f in order if f.status in ("error", "cancelled", "lost")),
                      order[-1])
    # final False: not the run's deterministic outcome, so the next batch run retries it
    out = {"name": run["name"], "status": "failed", "final": False, "skipped": False,
           "run": run, "seed": run.get("seed"), "stage": stage, "key": str(fut.key)}
    if fut.status == "cancelled":
        out["reason"] = f"{stage}: task cancelled"
        return out
    exc = fut.exception()
    if type(exc).__name__ == "KilledWorker":
        out["reason"] = (f"{stage}: the worker running it died on every try (Dask "
                         f"allowed-failures exhausted): {_one_line(exc)}")
    else:
        out["reason"] = f"{stage}: {type(exc).__name__}: {_one_line(exc)}"
    tb = fut.traceback()
    if tb is not None:
        lines = "".join(_traceback.format_tb(tb)).splitlines()
        out["traceback"] = "\n".join(lines[-_TB_LINES:])
    try:
        workers = client.run_on_scheduler(_erred_on, [fut.key]).get(fut.key, [])
    except Exception:  # the scheduler may refuse run_on_scheduler; the traceback is enough
        workers = []
    if workers:
        out["worker"] = workers[-1]
        out["log"] = _log_tail(client, workers[-1])
    log.info("run %s failed: %s", run["name"], out["reason"])
    return out


def _log_tail(client, address: str) -> list[str]:
    try:
        alive = client.scheduler_info()["workers"]
        if address not in alive:
            return [f"(worker {address} has left the cluster; its log is gone)"]
        logs = client.get_worker_logs(n=_LOG_TAIL, workers=[address]).get(address, [])
    except Exception as e:  # logs are a courtesy; never fail the batch for them
        return [f"(worker log unavailable: {type(e).__name__}: {e})"]
    return [f"{level}: {msg}" for level, msg in reversed(logs)]


def _one_line(exc) -> str:
    text = " ".join(str(exc).split())
    return text[:500] if text else type(exc).__name__
