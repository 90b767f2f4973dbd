"""The farm with the real batch stages (runner_usd.batch.stages) on a 2-worker LocalCluster:
the same summaries and byte-identical USD files as the serial executor."""

from __future__ import annotations

import hashlib

import pytest

from runner_usd import farm
from runner_usd.batch import is_complete, loads, run_serial

# Small but real: evolve, write USD (gene asset, animation, loop), render 12 frames of 64x36 in
# two chunks on the workers, contact sheet.
SPEC = """
[batch]
seed = 5
population = 32
generations = 4
size = "64x36"
frames = "0:11"
strobe = false

[[run]]
name = "run6"
speed = 6.0
seed = 3

[[run]]
name = "run7_brisk"
speed = 7.0
seed = 3
beta = 0.3
"""


def _core(results):
    return [{k: v for k, v in r.items() if k not in ("skipped", "seconds", "dir")}
            for r in results]


def _usd(folder):
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.suffix in (".usda", ".usdc")}


@pytest.mark.slow
def test_real_stages_match_serial(tmp_path):
    runs = loads(SPEC).runs
    serial = run_serial(runs, str(tmp_path / "serial"), render_chunks=2, progress=False)
    assert any(r["status"] == "ok" for r in serial), [r.get("reason") for r in serial]
    with farm.connect(workers=2) as client:
        states = farm.check_workers(client)
        assert all(s["setup"] and s["schema"] for s in states.values())
        out = farm.run_batch(client, runs, tmp_path / "farm", render_chunks=2, progress=False)
    assert _core(out) == _core(serial)
    usd = _usd(tmp_path / "farm")
    assert usd and usd == _usd(tmp_path / "serial")  # byte-identical USD files
    for r, s in zip(runs, out, strict=True):
        assert is_complete(r, str(tmp_path / "farm")) == (s["status"] == "ok" or s["final"])
        if s["status"] == "ok":  # both chunks rendered, on whichever worker: every frame
            frames = {p.name for p in (tmp_path / "farm" / r["name"]).rglob("*.png")}
            assert len(frames) > 2
            assert frames == {p.name for p in (tmp_path / "serial" / r["name"]).rglob("*.png")}


# One run long enough to be caught mid-evolution (64 x 16 generations), the real stages.
KILL_SPEC = """
[batch]
seed = 5
population = 64
generations = 16
size = "64x36"
frames = "0:5"
strobe = false
sheet = false

[[run]]
name = "victim"
speed = 5.0
seed = 2
"""


@pytest.mark.slow
def test_a_worker_killed_mid_evolution_with_the_real_stages_changes_no_byte(tmp_path):
    import os
    import signal
    import threading
    import time

    from runner_usd.errors import InputError
    from runner_usd.evolve import checkpoint

    runs = loads(KILL_SPEC).runs
    serial = run_serial(runs, str(tmp_path / "serial"), render_chunks=1, progress=False)
    assert serial[0]["status"] == "ok"
    out_dir = tmp_path / "farm"
    ckpt = out_dir / "victim" / "victim.checkpoint.npz"
    key = farm.task_keys(runs[0], str(out_dir), False, 1)["evolve"]
    killed, seen_after, finished = [], [], threading.Event()
    with farm.connect(workers=2, allowed_failures=2) as client:
        pids = client.run(os.getpid)  # worker address -> pid

        def kill_mid_evolution():  # once a generation is checkpointed, kill the worker on it
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and not finished.is_set():
                try:
                    done = checkpoint.load(ckpt)[1]["generation"] if ckpt.exists() else None
                except InputError:  # removed as the evolution finished, after exists()
                    done = None
                if killed and done is not None:
                    seen_after.append(done)  # the generations the retry checkpoints
                elif done is not None and done >= 1:
                    for addr, keys in client.processing().items():
                        if key in keys:
                            os.kill(pids[addr], signal.SIGKILL)
                            killed.append((pids[addr], done))
                time.sleep(0.01)

        t = threading.Thread(target=kill_mid_evolution)
        t.start()
        try:
            out = farm.run_batch(client, runs, out_dir, render_chunks=1, progress=False)
        finally:
            finished.set()
            t.join()
    assert killed, "the evolution finished before it could be interrupted"
    assert 1 <= killed[0][1] < 16  # interrupted after checkpointing, before the end
    # the retry resumed from the checkpoint: starting over would have written generation 0
    assert seen_after and min(seen_after) >= killed[0][1], (killed, sorted(set(seen_after)))
    assert _core(out) == _core(serial)
    usd = _usd(out_dir)
    assert usd and usd == _usd(tmp_path / "serial")  # resumed bit for bit on another worker
