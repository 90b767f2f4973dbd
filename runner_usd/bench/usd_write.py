"""Benchmark: writing a long UsdSkel animation, our writer against naive per-sample authoring.

Both paths build the same file (a test checks the bytes agree); they differ only in how the
per-frame joint arrays reach the layer:

- ours: numpy → ``Vt.*Array.FromNumpy`` → ``Sdf.Layer.SetTimeSample`` in one ``Sdf.ChangeBlock``;
- naive: a list of ``Gf.Vec3f`` / ``Gf.Quatf`` / ``Gf.Vec3h`` per sample and ``attr.Set(v, t)``.

Run: ``python -m runner_usd.bench.usd_write [--frames 10000] [--json]`` (or, once wired,
``runner-usd bench usd-write``). The goal of issue 4 is a ratio naive / ours ≥ 10.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["run", "main", "sample_motion"]


def sample_motion(frames: int, fps: float = 24.0):
    """A Motion of the default character with smooth rotations on every joint, ``frames`` long.

    The content does not matter to the writer's speed; it is valid (unit quaternions, finite).
    """
    from ..character import default_character
    from ..genes import DEFAULT
    from ..motion import Motion
    from ..rotation import axis_angle, quat_multiply

    ch = default_character()
    J = ch.num_joints
    t = np.arange(frames) / fps  # s
    phase = np.linspace(0, np.pi, J)[None, :]
    w = 2 * np.pi / 0.75  # rad/s, a 0.75 s cycle
    q = quat_multiply(axis_angle(2, 0.5 * np.sin(w * t[:, None] + phase)),
                      axis_angle(0, 0.05 * np.cos(w * t[:, None] + phase)))  # (F, J, 4)
    root = np.c_[5.0 * t, np.full(frames, ch.local_offsets[0, 1]), np.zeros(frames)]
    z3 = np.zeros((frames, 3))
    return Motion(
        fps=fps, times=t, joint_names=ch.joint_names, parents=ch.parents,
        joint_offsets=ch.local_offsets, root_translation=root, joint_rotations=q,
        feet=np.zeros((frames, 2, 3)), contact=np.zeros((frames, 2), bool),
        mode=np.zeros(frames, np.int8), phase=(t / 0.75) % 1, cm_target=z3, cm_current=z3,
        gene=DEFAULT.copy(), period=0.75, stride_length=3.75, looped=False,
        cycles=max(1, int(frames / 18)), mass=ch.mass)


_REPEAT = [3]  # best of N runs of each measurement (a loaded machine only adds time)


def _timed(fn):
    best, out = float("inf"), None
    for _ in range(_REPEAT[0]):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def run(frames: int = 10000, repeat: int = 3) -> dict:
    """Measure, side by side in one process: build+write time of both paths, file sizes.

    Each time is the best of ``repeat`` runs.

    Returns
    -------
    dict
        ``frames``, ``joints``, ``ours_s``, ``naive_s``, ``ratio`` (naive / ours, whole write),
        ``ours_samples_s`` / ``naive_samples_s`` / ``samples_ratio`` (the per-frame authoring
        alone), ``usdc_bytes``, ``usda_bytes``, ``usdc_export_s``, ``usda_export_s``.
    """
    from pxr import Sdf

    from ..usd import animation

    _REPEAT[0] = max(1, int(repeat))
    m = sample_motion(frames)
    F, J = m.num_frames, m.num_joints
    arrays = animation.file_arrays(m, "travel", "Y", 1.0)
    ones = np.ones((F, J, 3))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        _, ours = _timed(lambda: animation.write_animation(m, out / "ours.usdc", force=True))
        layer, naive_build = _timed(lambda: animation.build_layer(m, _naive=True))
        _, naive_export = _timed(lambda: layer.Export(str(out / "naive.usdc")))
        ours_layer, ours_build = _timed(lambda: animation.build_layer(m))
        _, usda_export = _timed(lambda: ours_layer.Export(str(out / "ours.usda")))
        _, usdc_export = _timed(lambda: ours_layer.Export(str(out / "again.usdc")))
        sizes = {"usdc_bytes": (out / "ours.usdc").stat().st_size,
                 "usda_bytes": (out / "ours.usda").stat().st_size}
        # the sample authoring alone, on identical empty animations
        samples = {}
        for naive in (False, True):
            lay = animation.build_layer(sample_motion(2))  # typed attributes, no long samples
            path = Sdf.Path(f"/{animation.ROOT}/{animation.SKEL}/{animation.ANIM}")
            def author(lay=lay, naive=naive, path=path):
                animation.author_samples(lay, path, F, arrays["translations"],
                                          arrays["rotations"], ones, naive=naive)

            _, samples[naive] = _timed(author)
    naive_total = naive_build + naive_export
    return {
        "frames": F, "joints": J,
        "ours_s": ours, "naive_s": naive_total, "ratio": naive_total / ours,
        "ours_samples_s": samples[False], "naive_samples_s": samples[True],
        "samples_ratio": samples[True] / samples[False],
        "ours_build_s": ours_build, "usdc_export_s": usdc_export, "usda_export_s": usda_export,
        **sizes,
    }


def report(r: dict) -> str:
    """The measurements as a small table."""
    mb = 1024 * 1024
    return "\n".join([
        f"usd-write: {r['frames']} frames x {r['joints']} joints "
        "(translations, rotations, scales at every frame)",
        f"  {'':28s}{'ours':>10s}{'naive':>10s}{'naive/ours':>12s}",
        f"  {'whole file (build + .usdc)':28s}{r['ours_s']:9.3f}s{r['naive_s']:9.3f}s"
        f"{r['ratio']:11.1f}x",
        f"  {'joint samples only':28s}{r['ours_samples_s']:9.3f}s{r['naive_samples_s']:9.3f}s"
        f"{r['samples_ratio']:11.1f}x",
        f"  file size: .usdc {r['usdc_bytes'] / mb:.1f} MiB (export {r['usdc_export_s']:.3f}s), "
        f".usda {r['usda_bytes'] / mb:.1f} MiB (export {r['usda_export_s']:.3f}s)",
    ])


def main(argv=None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m runner_usd.bench.usd_write",
                                description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=10000, help="animation length (default 10000)")
    p.add_argument("--repeat", type=int, default=3, help="best of N runs (default 3)")
    p.add_argument("--quick", action="store_true", help="1,000 frames, one run")
    p.add_argument("--json", action="store_true", help="print the measurements as JSON")
    args = p.parse_args(argv)
    if args.quick:
        args.frames, args.repeat = 1000, 1
    r = run(args.frames, args.repeat)
    print(json.dumps(r, indent=2) if args.json else report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
