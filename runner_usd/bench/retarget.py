"""Benchmark: retargeting a long clip onto a 60-joint rig, against our own writer, side by side.

A 10,000-frame clip of the default skeleton (:func:`runner_usd.bench.usd_write.sample_motion`,
two feet planted in turn) is written by our writer (the baseline: the time a clip of those
frames takes to reach a file), then retargeted onto a generated 60-joint rig (our 18 joints plus
twists, fingers and a ground root, Z up in centimetres): read back, mapped, rotations
transferred, feet pinned by IK, written as a layer over the rig. Reported: both times, their
ratio (the goal is ≤ 3×) and the peak memory of the retarget (numpy's, by tracemalloc, and the
process's resident peak).

Both are timed alternately in one run, best of three each (the usual reading of a timing: the
least disturbed). The retarget is the command's own path
(:func:`runner_usd.usd.retarget.retarget_file`), with its steps timed inside.

Run: ``runner-usd bench retarget [--frames 10000] [--quick] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from ..character import JOINTS, PARENTS, default_character
from .usd_write import sample_motion

__all__ = ["run", "report", "main", "build_rig"]


def build_rig(path, extra: int = 42) -> int:
    """A rig of the default body with ``extra`` more joints (a ground root, twists, fingers),
    Z up in centimetres, at ``path``; returns its joint count."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd.rig import write_rig

    ch = default_character()
    names, parents, pos = ["root"], [-1], [np.zeros(3)]
    for j, n in enumerate(JOINTS):
        names.append(n)
        parents.append(PARENTS[j] + 1 if PARENTS[j] >= 0 else 0)
        pos.append(ch.rest_positions[j])
    hosts = ["l_wrist", "r_wrist", "l_hip", "r_hip", "l_shoulder", "r_shoulder", "spine", "neck"]
    for k in range(extra - 1):  # chains of three under each host: fingers and twists
        host = hosts[k % len(hosts)]
        par = names.index(host) if k < len(hosts) else len(names) - len(hosts)
        names.append(f"extra_{k:02d}")
        parents.append(par)
        pos.append(pos[par] + np.array([0.02, -0.02, 0.0]))
    write_rig(path, names, parents, np.array(pos), up_axis="Z", meters_per_unit=0.01)
    return len(names)


def _retarget_once(d: Path) -> dict:
    """The retarget command's path (:func:`runner_usd.usd.retarget.retarget_file`): read the
    clip, map by name, retarget, write the layer; seconds per step and in all."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import retarget

    steps: dict = {}
    t0 = time.perf_counter()
    retarget.retarget_file(d / "clip.usdc", d / "rig.usda", d / "out.usdc", force=True,
                           timings=steps)
    return {**steps, "total": time.perf_counter() - t0}


def run(frames: int = 10000, repeats: int = 3) -> dict:
    """Measure our writer and the retarget of the same frames, alternately, best of
    ``repeats`` each."""
    # deferred: usd-core (pxr), loaded on first use
    from ..usd import animation

    m = sample_motion(frames)
    m.contact[:] = False
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        joints = build_rig(d / "rig.usda")

        def ours() -> float:
            t0 = time.perf_counter()
            animation.write_animation(m, d / "clip.usdc", force=True)
            return time.perf_counter() - t0

        ours_s, rt = [], []
        for _ in range(repeats):  # alternate, so that both see the same machine
            ours_s.append(ours())
            rt.append(_retarget_once(d))
        best = min(rt, key=lambda r: r["total"])
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        tracemalloc.start()  # a separate pass for memory: tracemalloc slows numpy down
        _retarget_once(d)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    ours_best = min(ours_s)
    return {"frames": int(frames), "rig_joints": int(joints), "source_joints": m.num_joints,
            "repeats": int(repeats), "ours_write_s": ours_best, "retarget_s": best["total"],
            "read_s": best["read"], "map_ik_s": best["map_ik"], "write_s": best["write"],
            "ratio": best["total"] / ours_best, "numpy_peak_mib": peak / 2**20,
            "rss_peak_mib": max(rss0, rss1) / 1024, "rss_growth_mib": (rss1 - rss0) / 1024}


def report(r: dict) -> str:
    return "\n".join([
        f"retarget: {r['frames']} frames of {r['source_joints']} joints onto a "
        f"{r['rig_joints']}-joint rig (Z up, cm)",
        f"  our writer, the same frames: {r['ours_write_s']:.3f} s (best of {r['repeats']})",
        f"  retarget (the command's path, best of {r['repeats']}): {r['retarget_s']:.3f} s "
        f"(read {r['read_s']:.3f}, map + IK {r['map_ik_s']:.3f}, write {r['write_s']:.3f}) "
        f"= {r['ratio']:.2f}x ours (goal <= 3x)",
        f"  peak memory: numpy {r['numpy_peak_mib']:.0f} MiB (tracemalloc), process "
        f"{r['rss_peak_mib']:.0f} MiB resident"])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="runner-usd bench retarget",
                                description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=10000, help="clip length (default 10000)")
    p.add_argument("--quick", action="store_true", help="500 frames")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    a = p.parse_args(argv)
    r = run(500 if a.quick else a.frames)
    print(json.dumps(r, indent=2) if a.json else report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
