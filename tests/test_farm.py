"""The farm on a real Dask LocalCluster: 2 worker processes (spawned), 1 thread each.

The batch graph runs the stand-in stages of :mod:`runner_usd.farm.selftest` (a real evolution
and a real simulation per run, written as JSON), so that faults can be injected; the batch
helper's real stages are exercised in tests/test_farm_stages.py.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from runner_usd import farm, variant
from runner_usd.errors import InputError, ParameterError
from runner_usd.evolve import EvolveSpec, evolve
from runner_usd.farm import selftest

ALLOWED_FAILURES = 2


def _run(name, speed, seed, generations, **extra):
    spec = EvolveSpec(speed=speed, population=32, generations=generations)
    return {"name": name, "seed": seed, "evolve": spec.to_dict(), **extra}


# Runs that were, with the model of this writing, two feasible and one ending cleanly with
# status "failed" (no feasible gene); either outcome must be the same on the farm.
RUNS = [_run("r6", 6.0, 3, 5), _run("r7", 7.0, 3, 4), _run("r6b", 6.0, 4, 4)]


@pytest.fixture(scope="module")
def client():
    with farm.connect(workers=2, allowed_failures=ALLOWED_FAILURES) as c:
        yield c


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The same runs called in-process, one after another."""
    return selftest.serial(RUNS, str(tmp_path_factory.mktemp("serial")))


def _core(results):
    """Summaries without what may differ between executors: skipped flag, wall times, folder."""
    return [{k: v for k, v in r.items() if k not in ("skipped", "seconds", "dir")}
            for r in results]


def _pids(client) -> set[int]:
    return set(client.run(os.getpid).values())


def test_reference_exercises_the_render_path(reference):
    # at least one feasible run, so that render chunks and their files are compared too
    ok = [r for r in reference if r["status"] == "ok"]
    assert ok, "no feasible run: retune RUNS (speed, seed, generations) to the current model"
    assert all(r["frames"] > 0 and len(r["chunks"]) == 2 for r in ok)


def test_worker_setup_on_every_worker(client):
    from runner_usd.review import gl

    states = farm.check_workers(client)
    assert len(states) == 2
    assert len({s["pid"] for s in states.values()}) == 2 and os.getpid() not in \
        {s["pid"] for s in states.values()}  # separate processes
    for s in states.values():
        assert s["setup"] and s["schema"]
        assert not s["opengl_imported"]  # chosen before any GL import
        assert s["sigint_ignored"]  # Ctrl-C in the terminal is the client's to handle
        # Mesa's render threads: the worker's share of the cores (or the caller's setting)
        assert s["lp_num_threads"] == os.environ.get("LP_NUM_THREADS",
                                                     str(max(1, (os.cpu_count() or 1) // 2)))
        if s["gl"] is not None:
            assert s["gl"] in gl.PLATFORMS and s["pyopengl_platform"] == s["gl"]
        else:
            assert s["gl_error"]
    assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures) \
        == ALLOWED_FAILURES


def test_batch_matches_serial(client, reference, tmp_path):
    seen = []
    out = farm.run_batch(client, RUNS, tmp_path, stages=selftest, progress=False,
                         on_result=seen.append)
    assert _core(out) == _core(reference)
    assert not any(r["skipped"] for r in out)
    assert sorted(s["name"] for s in seen) == sorted(r["name"] for r in RUNS)
    for r in RUNS:
        assert (tmp_path / r["name"] / "run.json").is_file()
        assert not (tmp_path / r["name"] / "evolve.ckpt.npz").exists()
    # a re-run skips complete runs (nothing is submitted) and returns the stored summaries
    again = []
    rerun = farm.run_batch(client, RUNS, tmp_path, stages=selftest, progress=False,
                           on_result=again.append)
    assert _core(rerun) == _core(reference) and all(r["skipped"] for r in rerun)
    assert again == []


def test_task_keys_are_deterministic(tmp_path):
    a = farm.task_keys(RUNS[0], str(tmp_path), False, 3)
    assert a == farm.task_keys(dict(RUNS[0]), str(tmp_path), False, 3)
    assert a["evolve"].startswith("evolve-r6-") and len(a["render"]) == 3
    assert a["render"][0].startswith("render-r6-1of3-")
    assert farm.task_keys(RUNS[0], str(tmp_path), True, 3)["evolve"] != a["evolve"]


def test_raising_task_reported_others_finish(client, reference, tmp_path):
    runs = [RUNS[0], _run("bad", 6.0, 3, 4, fault="raise"), RUNS[1]]
    out = farm.run_batch(client, runs, tmp_path, stages=selftest, progress=False)
    assert _core([out[0], out[2]]) == _core(reference[:2])
    bad = out[1]
    assert bad["name"] == "bad" and bad["status"] == "failed" and bad["stage"] == "evolve"
    assert bad["final"] is False and bad["run"]["name"] == "bad"  # retried by the next run
    assert bad["reason"] == "evolve: ValueError: run bad: fault injected for a test"
    assert "selftest.py" in bad["traceback"] and "evolve_stage" in bad["traceback"]
    assert bad["worker"] in client.scheduler_info()["workers"]
    assert any("Compute Failed" in line for line in bad["log"])  # the worker's own log
    assert not (tmp_path / "bad" / "run.json").exists()


def test_killed_worker_tasks_rerun_nothing_lost(client, reference, tmp_path):
    before = _pids(client)
    folder = tmp_path / RUNS[0]["name"]
    killed = []

    def kill_mid_evolve():  # once r6's evolution has checkpointed a generation, kill its worker
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            marks = list(folder.glob("worker-*.pid"))
            if marks and (folder / "evolve.ckpt.npz").exists():
                pid = int(marks[0].read_text())
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            time.sleep(0.02)

    t = threading.Thread(target=kill_mid_evolve)
    t.start()
    try:
        out = farm.run_batch(client, RUNS, tmp_path, stages=selftest, progress=False)
    finally:
        t.join()
    assert killed and killed[0] in before
    # the evolution resumed from its checkpoint on another worker, bit for bit
    assert _core(out) == _core(reference)
    ran_on = {int(p.read_text()) for p in folder.glob("worker-*.pid")}
    assert killed[0] in ran_on and len(ran_on) == 2  # started on the victim, rerun on another
    client.wait_for_workers(2, timeout=60)
    after = farm.check_workers(client)  # the replacement got the setup too
    assert killed[0] not in {s["pid"] for s in after.values()}
    assert all(s["setup"] and s["schema"] for s in after.values())


def test_task_killing_every_worker_fails_after_allowed_failures(client, reference, tmp_path):
    runs = [_run("killer", 6.0, 3, 4, fault="kill"), RUNS[1]]
    out = farm.run_batch(client, runs, tmp_path, stages=selftest, progress=False)
    assert _core(out[1:]) == _core(reference[1:2])
    k = out[0]
    assert k["status"] == "failed" and k["stage"] == "evolve"
    assert k["reason"].startswith("evolve: the worker running it died on every try")
    assert "allowed-failures" in k["reason"]
    tries = list((tmp_path / "killer").glob("worker-*.pid"))
    assert len(tries) == ALLOWED_FAILURES + 1  # Dask's allowed-failures, respected
    client.wait_for_workers(2, timeout=60)


def test_interrupt_keeps_finished_runs_and_resumes(client, reference, tmp_path):
    def stop(summary):
        raise KeyboardInterrupt  # as Ctrl-C in the client while the batch runs

    with pytest.raises(KeyboardInterrupt):
        farm.run_batch(client, RUNS, tmp_path, stages=selftest, progress=False, on_result=stop)
    # at least the run that finished before the interrupt (tasks already running when it came
    # may still finish on their workers: Dask cannot stop a running Python function)
    done = [r["name"] for r in RUNS if selftest.is_complete(r, str(tmp_path))]
    assert len(done) >= 1
    for name in done:
        assert _core([selftest.read_run({"name": name}, str(tmp_path))]) == \
            _core([reference[[r["name"] for r in RUNS].index(name)]])
    resumed = []
    out = farm.run_batch(client, RUNS, tmp_path, stages=selftest, progress=False,
                         on_result=lambda s: resumed.append(s["name"]))
    assert _core(out) == _core(reference)
    assert not set(resumed) & set(done)  # finished runs were skipped


def test_daskmap_is_bit_identical(client):
    spec = EvolveSpec(speed=6.0, population=32, generations=4)
    here = evolve(spec, seed=3, progress=False)
    there = evolve(spec, seed=3, map=farm.DaskMap(client), chunks=4, progress=False)
    assert here.feasible
    assert np.array_equal(here.gene, there.gene)
    assert here.history == there.history
    assert farm.DaskMap(client).threads == 2


def test_daskmap_runs_the_model_the_caller_runs(client):
    # the workers' own default is the natural model; the evaluation carries the caller's
    spec = EvolveSpec(speed=5.0, population=32, generations=3)
    with variant.using(variant.PAPER):
        here = evolve(spec, seed=2, progress=False)
        there = evolve(spec, seed=2, map=farm.DaskMap(client), chunks=4, progress=False)
    assert here.feasible and np.array_equal(here.gene, there.gene)
    assert here.history == there.history
    assert not np.array_equal(evolve(spec, seed=2, progress=False).gene, here.gene)


def _evolve_in_task(spec_dict, seed):  # runs on a worker, splitting its own population
    res = evolve(EvolveSpec.from_dict(spec_dict), seed=seed, map=farm.DaskMap(), chunks=3,
                 progress=False)
    return res.gene


def test_daskmap_from_inside_a_task(client):
    spec = EvolveSpec(speed=7.0, population=32, generations=3)
    gene = client.submit(_evolve_in_task, spec.to_dict(), 5, pure=False).result()
    assert np.array_equal(gene, evolve(spec, seed=5, progress=False).gene)


def test_bad_arguments():
    with pytest.raises(ParameterError, match="--workers"):
        with farm.connect(workers=0):
            pass
    with pytest.raises(ParameterError, match="allowed-failures"):
        with farm.connect(allowed_failures=-1):
            pass
    with pytest.raises(InputError, match="tcp://127.0.0.1:9: cannot connect"):
        with farm.connect("tcp://127.0.0.1:9", timeout=2):
            pass


def test_duplicate_names_rejected(client, tmp_path):
    with pytest.raises(ParameterError, match="unique"):
        farm.run_batch(client, [RUNS[0], RUNS[0]], tmp_path, stages=selftest)
    with pytest.raises(ParameterError, match="render_chunks"):
        farm.run_batch(client, RUNS, tmp_path, stages=selftest, render_chunks=0)


def test_evolve_cli_hooks():
    import argparse

    p = argparse.ArgumentParser()
    p.add_argument("--chunks", type=int, default=1)
    farm.add_cluster_arguments(p, retries=False)
    p.add_argument("-v", dest="verbose", action="count", default=0)
    with farm.evolve_map(p.parse_args([])) as (m, chunks):
        assert m is None and chunks == 1  # no Dask options: the in-process run
    with farm.evolve_map(p.parse_args(["--workers", "2"])) as (m, chunks):
        assert isinstance(m, farm.DaskMap) and chunks == 2  # a chunk per worker thread
        assert m(abs, [-1, -2, 3]) == [1, 2, 3]
    with pytest.raises(ParameterError, match="--workers"):
        with farm.evolve_map(p.parse_args(["--workers", "0"])):
            pass
