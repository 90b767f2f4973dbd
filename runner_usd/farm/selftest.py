"""Small stand-in batch stages with the signatures of :mod:`runner_usd.batch.stages`.

For the farm's tests and ``runner-usd bench farm --stages selftest``: real CPU work (a real
evolution, a real simulation of the chosen gene) written as small JSON files, without USD or
GL, so a graph of many runs is cheap. Top-level functions of their arguments only, importable
by every worker.

A run is a resolved batch run (``name``, ``seed``, ``evolve`` = an EvolveSpec dict). Two
optional keys make faults for the tests: ``"fault": "raise"`` (the evolve stage raises) and
``"fault": "kill"`` (the evolve stage kills the worker process running it, every time).
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
from pathlib import Path

import numpy as np

from ..evolve import EvolveSpec, evolve
from ..files import write_json
from ..model import simulate

__all__ = ["evolve_stage", "render_stage", "finish_stage", "is_complete", "read_run",
           "serial"]


def _write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, data, indent=1)


def evolve_stage(run: dict, out_dir: str, force: bool = False) -> dict:
    """Evolve the run (resuming its checkpoint), write ``evolved.json``; return its summary."""
    folder = Path(out_dir) / run["name"]
    folder.mkdir(parents=True, exist_ok=True)
    # Who is running it: lets a test kill exactly this worker mid-task.
    (folder / f"worker-{os.getpid()}.pid").write_text(str(os.getpid()))
    fault = run.get("fault")
    if fault == "raise":
        raise ValueError(f"run {run['name']}: fault injected for a test")
    if fault == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    ckpt = folder / "evolve.ckpt.npz"
    result = evolve(EvolveSpec.from_dict(run["evolve"]), seed=int(run["seed"]),
                    checkpoint=ckpt, resume=not force, force=force, progress=False)
    out = {"name": run["name"], "out_dir": str(out_dir), "seed": int(run["seed"]),
           "status": "ok" if result.feasible else "failed",
           "reason": "" if result.feasible else "no feasible gene",
           "gene": [float(v) for v in result.gene] if result.feasible else None,
           "scores": {k: float(result.scores[k]) for k in ("eval", "gamma", "effort")}
           if result.feasible else None,
           # the whole path of the evolution, so that infeasible runs compare too
           "history_sha256": hashlib.sha256(json.dumps(result.history, sort_keys=True)
                                            .encode()).hexdigest()}
    _write_json(folder / "evolved.json", out)
    ckpt.unlink(missing_ok=True)
    return out


def render_stage(evolved: dict, chunk: int, chunks: int) -> dict:
    """"Render" chunk ``chunk`` of ``chunks``: simulate the gene, keep its frames' hip heights."""
    if evolved["status"] != "ok":
        return {"name": evolved["name"], "chunk": chunk, "status": "skipped", "frames": 0}


    sim = simulate(np.asarray([evolved["gene"]], dtype=np.float64))
    motion = sim.motion(0, fps=24, cycles=2)
    idx = np.array_split(np.arange(len(motion.times)), chunks)[chunk]
    y = [float(v) for v in motion.root_translation[idx, 1]]
    path = Path(evolved["out_dir"]) / evolved["name"] / f"frames-{chunk + 1}of{chunks}.json"
    _write_json(path, {"frames": [int(i) for i in idx], "hip_y": y})
    return {"name": evolved["name"], "chunk": chunk, "status": "ok", "frames": len(idx),
            "file": path.name}


def finish_stage(evolved: dict, renders: list[dict]) -> dict:
    """Write ``run.json`` (last) and return the run's summary."""
    summary = {"name": evolved["name"], "status": evolved["status"], "reason": evolved["reason"],
               "seed": evolved["seed"], "gene": evolved["gene"], "scores": evolved["scores"],
               "history_sha256": evolved["history_sha256"],
               "frames": sum(r["frames"] for r in renders),
               "chunks": [r["file"] for r in renders if r["status"] == "ok"]}
    _write_json(Path(evolved["out_dir"]) / evolved["name"] / "run.json", summary)
    return summary


def is_complete(run: dict, out_dir: str) -> bool:
    return (Path(out_dir) / run["name"] / "run.json").is_file()


def read_run(run: dict, out_dir: str) -> dict:
    return json.loads((Path(out_dir) / run["name"] / "run.json").read_text())


def serial(runs: list[dict], out_dir: str, render_chunks: int = 2) -> list[dict]:
    """The same stages called in-process, one run after another (the reference)."""
    out = []
    for run in runs:
        ev = evolve_stage(run, out_dir)
        out.append(finish_stage(ev, [render_stage(ev, k, render_chunks)
                                     for k in range(render_chunks)]))
    return out
