"""``runner-usd batch --scheduler``: a batch on an existing cluster (a `dask scheduler` and a
`dask worker` started as their own processes, as on a farm) writes the bytes of a serial run.

Fixture: tests/data/batch_tiny.toml.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

TINY = Path(__file__).parent / "data" / "batch_tiny.toml"
BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _run(*argv):
    return subprocess.run([str(BIN / "runner-usd"), *argv], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture
def cluster(tmp_path):
    addr = f"tcp://127.0.0.1:{_free_port()}"
    logs = open(tmp_path / "cluster.log", "w")  # noqa: SIM115 (closed below)
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                               addr.rsplit(":", 1)[1], "--dashboard-address", ":0"],
                              stdout=logs, stderr=logs)]
    procs.append(subprocess.Popen([str(BIN / "dask"), "worker", addr, "--nworkers", "1",
                                   "--nthreads", "1", "--dashboard-address", ":0"],
                                  stdout=logs, stderr=logs))
    try:
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        logs.close()


def test_batch_on_an_existing_cluster_matches_serial(tmp_path, cluster):
    serial, farm = tmp_path / "serial", tmp_path / "farm"
    assert _run("batch", str(TINY), "--out", str(serial), "--serial", "-q").returncode == 1
    t0 = time.time()
    p = _run("batch", str(TINY), "--out", str(farm), "--scheduler", cluster, "--workers", "1",
             "-q")
    assert p.returncode == 1, p.stderr  # stiff_fail fails, the others finish
    assert time.time() - t0 < 240
    files = sorted(q.relative_to(serial) for q in serial.rglob("*.usd*"))
    assert len(files) >= 8
    for rel in files:
        assert (farm / rel).read_bytes() == (serial / rel).read_bytes(), rel
    assert sorted(os.listdir(farm)) == sorted(os.listdir(serial))

