"""Connecting to Dask: a LocalCluster sized to the machine, or an existing cluster by address.

::

    from runner_usd import farm
    with farm.connect() as client:                       # LocalCluster: one process per core
        summaries = farm.run_batch(client, runs, "out/")
    with farm.connect("tls://farm-head:8786") as client:  # an existing cluster (jobqueue, k8s)
        ...

Workers are processes (started with ``spawn``, so that no parent state such as a bound GL
platform or a built USD schema registry leaks in), one thread each: the unit of work is a
batched numpy evaluation, which does not gain from threads in one interpreter. Every worker
gets :class:`~runner_usd.farm.worker.WorkerSetup` before its first task.

Security (TLS certificates, ``require-encryption``) comes from Dask's own configuration
(``distributed.comm.tls.*`` in ``~/.config/dask/*.yaml`` or ``DASK_DISTRIBUTED__COMM__TLS__...``
environment variables), read by ``distributed.Security()``; this module adds no options of its
own. Retries after worker deaths are the scheduler's ``distributed.scheduler.allowed-failures``:
set here for a LocalCluster, the cluster's own setting when joining one.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator

from ..errors import InputError, ParameterError

__all__ = ["connect", "cores", "dask_log_level", "add_cluster_arguments", "connect_from_args",
           "DEFAULT_ALLOWED_FAILURES"]

log = logging.getLogger(__name__)

DEFAULT_ALLOWED_FAILURES = 3  # Dask's default: a task may see 3 worker deaths, the 4th fails it


def cores() -> int:
    """CPU cores this process may use (its affinity mask, e.g. a container's share)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return os.cpu_count() or 1


def dask_log_level(verbose: int = 0) -> int:
    """Level of Dask's console logging for a ``-v`` count: quiet (critical only) unless -v.

    -v shows Dask's warnings (worker deaths, restarts), -vv its info messages. Worker logs
    kept for :meth:`Client.get_worker_logs` are not affected.
    """
    return logging.CRITICAL if verbose <= 0 else logging.WARNING if verbose == 1 else logging.INFO


class _DaskBelow(logging.Filter):
    """Drops Dask's records below a level (on handlers that Dask's records propagate to)."""

    def __init__(self, level: int):
        super().__init__()
        self.level = level

    def filter(self, record: logging.LogRecord) -> bool:
        dask_record = record.name.split(".", 1)[0] in ("distributed", "tornado", "bokeh")
        return not dask_record or record.levelno >= self.level


@contextlib.contextmanager
def _quiet(level: int) -> Iterator[None]:
    """Dask's console logging in this process at ``level``, whoever configured logging first.

    Dask adds its own console handler unless the root logger has one (the command line sets
    one up first); then its records propagate to the root's handlers, filtered here.
    """
    logger = logging.getLogger("distributed")
    old = [(h, h.level) for h in logger.handlers if isinstance(h, logging.StreamHandler)]
    for h, _ in old:
        h.setLevel(level)
    filt = _DaskBelow(level)
    roots = list(logging.getLogger().handlers)
    for h in roots:
        h.addFilter(filt)
    try:
        yield
    finally:
        for h, lvl in old:
            h.setLevel(lvl)
        for h in roots:
            h.removeFilter(filt)


@contextlib.contextmanager
def connect(scheduler: str | None = None, workers: int | None = None,
            allowed_failures: int = DEFAULT_ALLOWED_FAILURES, threads_per_worker: int = 1, *,
            verbose: int = 0, gl: str | None = None, dashboard: bool = False,
            timeout: float = 60.0):
    """A Dask client, set up for runner_usd tasks, closed on exit.

    Parameters
    ----------
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:8786``, ``tls://host:8786``); None
        starts a LocalCluster.
    workers : int, optional
        LocalCluster: number of worker processes (default: one per core, :func:`cores`). Existing
        cluster: wait until this many workers have joined (a batch queue may start them late).
    allowed_failures : int
        LocalCluster: worker deaths a task may cause before it is failed (Dask's
        ``distributed.scheduler.allowed-failures``). For an existing cluster this is the
        scheduler's own setting; a different value here is reported, not applied.
    threads_per_worker : int
        LocalCluster: threads per worker process.
    verbose : int
        ``-v`` count (see :func:`dask_log_level`).
    gl : str, optional
        GL platform for the workers (see :class:`~runner_usd.farm.worker.WorkerSetup`).
    dashboard : bool
        LocalCluster: serve Dask's dashboard on :8787 (needs bokeh).
    timeout : float
        Seconds to wait for the scheduler or the workers, s.

    Yields
    ------
    distributed.Client

    Raises
    ------
    ParameterError
        ``workers``, ``threads_per_worker`` or ``allowed_failures`` out of range.
    InputError
        The scheduler cannot be reached, or its workers cannot run runner_usd.
    """
    # deferred: Dask, jinja2, loaded on first use
    import dask
    from distributed import Client, LocalCluster, Security

    from .worker import WorkerSetup

    _check_int("--workers", workers, 1, allow_none=True)
    _check_int("threads_per_worker", threads_per_worker, 1)
    _check_int("--allowed-failures", allowed_failures, 0)
    level = dask_log_level(verbose)
    with contextlib.ExitStack() as stack:
        stack.enter_context(_quiet(level))
        if scheduler is None:
            n = workers or cores()
            share = max(1, cores() // n)  # cores per worker process
            stack.enter_context(dask.config.set({
                "distributed.scheduler.allowed-failures": int(allowed_failures),
                "distributed.worker.multiprocessing-method": "spawn",
                # Dask already pins numpy's BLAS to 1 thread per worker; Mesa's software GL
                # gets the worker's share of the cores, not a thread per core in every worker
                "distributed.nanny.pre-spawn-environ.LP_NUM_THREADS":
                    os.environ.get("LP_NUM_THREADS", str(share)),
                # ... and so do the model's compiled kernels (runner_usd.model.kernels.THREADS)
                "distributed.nanny.pre-spawn-environ.RUNNER_USD_THREADS":
                    os.environ.get("RUNNER_USD_THREADS", str(share)),
            }))
            cluster = stack.enter_context(LocalCluster(
                n_workers=n, threads_per_worker=threads_per_worker, processes=True,
                silence_logs=level,
                # the scheduler's HTTP server always starts; off a fixed port unless asked for,
                # so that several batches (or users) on one machine do not collide on :8787
                dashboard_address=":8787" if dashboard else ":0",
                scheduler_kwargs={"dashboard": bool(dashboard)}))
            client = stack.enter_context(Client(cluster, timeout=timeout))
        else:
            try:
                client = stack.enter_context(Client(scheduler, security=Security(),
                                                    timeout=timeout))
            except (OSError, TimeoutError, ValueError) as e:
                raise InputError(f"--scheduler {scheduler}: cannot connect ({e}); TLS and "
                                 "other security settings come from Dask's configuration "
                                 "(distributed.comm.tls.*)") from None
            _report_allowed_failures(client, allowed_failures)
            if workers:
                try:
                    client.wait_for_workers(workers, timeout=timeout)
                except TimeoutError:
                    raise InputError(f"--scheduler {scheduler}: fewer than {workers} workers "
                                     f"joined within {timeout:g} s") from None
        try:
            client.register_plugin(WorkerSetup(gl=gl, ignore_sigint=scheduler is None),
                                   name=WorkerSetup.name)
        except Exception as e:  # the worker environment cannot import or set up runner_usd
            where = scheduler or "LocalCluster"
            raise InputError(f"{where}: worker setup failed ({type(e).__name__}: {e}); the "
                             "workers need runner_usd installed and a working usd-core") from None
        log.info("dask: %s, %d workers", client.dashboard_link if dashboard else
                 client.scheduler.address, len(client.scheduler_info()["workers"]))
        yield client


def _scheduler_allowed_failures(dask_scheduler=None) -> int:
    return int(dask_scheduler.allowed_failures)


def _report_allowed_failures(client, wanted: int) -> None:
    try:
        actual = client.run_on_scheduler(_scheduler_allowed_failures)
    except Exception:  # a scheduler may refuse run_on_scheduler (pickle disabled)
        return
    if actual != wanted:
        log.warning("allowed-failures is the scheduler's setting: %d (asked for %d); set "
                    "distributed.scheduler.allowed-failures where the scheduler starts",
                    actual, wanted)


def _check_int(name: str, value, low: int, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ParameterError(name, value, f"an integer >= {low}")


# --- command-line hooks -------------------------------------------------------------------------

def add_cluster_arguments(p, retries: bool = True) -> None:
    """Add ``--workers``, ``--scheduler`` (and ``--allowed-failures``) to an argparse parser."""
    g = p.add_argument_group("Dask")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: one per core); with --scheduler, "
                        "wait for N workers")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="join an existing Dask cluster, e.g. tcp://farm-head:8786 (TLS and "
                        "other security from Dask's configuration)")
    if retries:
        g.add_argument("--allowed-failures", type=int, default=DEFAULT_ALLOWED_FAILURES,
                       metavar="N", help="worker deaths a task may cause before it fails "
                                         f"(local cluster; default {DEFAULT_ALLOWED_FAILURES})")


def connect_from_args(args):
    """:func:`connect` with the options of :func:`add_cluster_arguments` (and -v, --gl)."""
    return connect(getattr(args, "scheduler", None), getattr(args, "workers", None),
                   allowed_failures=getattr(args, "allowed_failures", DEFAULT_ALLOWED_FAILURES),
                   verbose=getattr(args, "verbose", 0) or 0, gl=getattr(args, "gl", None))
