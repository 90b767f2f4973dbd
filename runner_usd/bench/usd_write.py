"""Benchmark: writing a long UsdSkel animation, our writer against two reference writers.

All three build the same file, sample for sample (a test checks the bytes agree: the same two
travel samples, the same per-frame joint and CM samples); they differ only in how the
per-frame arrays reach the layer (:func:`runner_usd.usd.animation.author_samples`):

- ours: numpy → ``Vt.*Array.FromNumpy`` → ``Sdf.Layer.SetTimeSample`` in one ``Sdf.ChangeBlock``;
- numpy: what a numpy user writes, ``attr.Set(Vt.QuatfArray.FromNumpy(q[f]), f)`` per frame;
- gf: a list of ``Gf.Vec3f`` / ``Gf.Quatf`` / ``Gf.Vec3h`` per sample and ``attr.Set(v, t)``.

Run: ``runner-usd bench usd-write [--frames 10000] [--json]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..character import default_character
from ..genes import DEFAULT
from ..motion import Motion
from ..rotation import axis_angle, quat_multiply

__all__ = ["run", "main", "sample_motion"]


def sample_motion(frames: int, fps: float = 24.0):
    """A Motion of the default character with smooth rotations on every joint, ``frames`` long.

    The content does not matter to the writer's speed; it is valid (unit quaternions, finite).
    """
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


def _load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


_REPEAT = [3]  # best of N runs of each measurement (a loaded machine only adds time)


def _timed(fn):
    best, out = float("inf"), None
    for _ in range(_REPEAT[0]):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def run(frames: int = 10000, repeat: int = 3) -> dict:
    """Measure, side by side in one process: build+write time of the three ways, file sizes.

    Each time is the best of ``repeat`` runs.

    Returns
    -------
    dict
        ``frames``, ``joints``, ``travel_samples`` (ours: 2), ``same_samples`` (the three
        layers' text is identical, travel samples included), ``load_before`` /
        ``load_after`` (1, 5, 15 min load averages); per way (``ours``, ``numpy``, ``gf``):
        ``{way}_s`` (build and ``.usdc`` export) and ``{way}_samples_s`` (the per-frame joint
        authoring alone); ``numpy_ratio``, ``gf_ratio`` (whole write / ours) and
        ``numpy_samples_ratio``, ``gf_samples_ratio``; ``usdc_bytes``, ``usda_bytes``,
        ``usdc_export_s``, ``usda_export_s``.
    """
    # deferred: usd-core (pxr), loaded on first use
    from pxr import Sdf

    from ..usd import animation

    _REPEAT[0] = max(1, int(repeat))
    m = sample_motion(frames)
    F, J = m.num_frames, m.num_joints
    arrays = animation.file_arrays(m, "travel", "Y", 1.0)
    ones = np.ones((F, J, 3))
    ways = {"ours": "layer", "numpy": "numpy", "gf": "gf"}
    out_r: dict = {"frames": F, "joints": J, "load_before": _load()}
    files: dict[str, str] = {}  # way -> SHA-256 of its layer as text
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for name, way in ways.items():
            def whole(way=way, name=name):
                layer = animation.build_layer(m, authoring=way)
                layer.Export(str(out / f"{name}.usdc"))
                return layer

            layer, out_r[f"{name}_s"] = _timed(whole)
            files[name] = hashlib.sha256(layer.ExportToString().encode()).hexdigest()
            if name == "ours":  # the SkelRoot's travel: linear in time, its two end samples
                op = layer.GetPrimAtPath(f"/{animation.ROOT}").properties.get(
                    "xformOp:translate")
                out_r["travel_samples"] = layer.GetNumTimeSamplesForPath(op.path)
            if name == "ours":
                _, out_r["usda_export_s"] = _timed(
                    lambda lay=layer: lay.Export(str(out / "ours.usda")))
                _, out_r["usdc_export_s"] = _timed(
                    lambda lay=layer: lay.Export(str(out / "o2.usdc")))
            # the joint samples alone, on identical animations without long samples
            lay = animation.build_layer(sample_motion(2))
            path = Sdf.Path(f"/{animation.ROOT}/{animation.SKEL}/{animation.ANIM}")

            def author(lay=lay, way=way, path=path):
                animation.author_samples(lay, path, F, arrays["translations"],
                                         arrays["rotations"], ones, way)

            _, out_r[f"{name}_samples_s"] = _timed(author)
        out_r["usdc_bytes"] = (out / "ours.usdc").stat().st_size
        out_r["usda_bytes"] = (out / "ours.usda").stat().st_size
    # every way authors the very same layer (travel, joint and CM samples): a fair race
    out_r["same_samples"] = len(set(files.values())) == 1
    out_r["load_after"] = _load()
    for name in ("numpy", "gf"):
        out_r[f"{name}_ratio"] = out_r[f"{name}_s"] / out_r["ours_s"]
        out_r[f"{name}_samples_ratio"] = out_r[f"{name}_samples_s"] / out_r["ours_samples_s"]
    return out_r


def report(r: dict) -> str:
    """The measurements as a small table."""
    mb = 1024 * 1024
    rows = [f"usd-write: {r['frames']} frames x {r['joints']} joints (translations, rotations, "
            "scales and the CM at every frame; the same samples every way)",
            f"  {'':30s}{'ours':>9s}{'numpy':>9s}{'gf':>9s}{'numpy/ours':>12s}{'gf/ours':>9s}"]
    for label, k in (("whole file (build + .usdc)", ""), ("joint samples only", "_samples")):
        rows.append(f"  {label:30s}" + "".join(f"{r[f'{w}{k}_s']:8.3f}s"
                                                for w in ("ours", "numpy", "gf"))
                    + f"{r[f'numpy{k}_ratio']:11.1f}x{r[f'gf{k}_ratio']:8.1f}x")
    rows.append(f"  file size: .usdc {r['usdc_bytes'] / mb:.1f} MiB (export "
                f"{r['usdc_export_s']:.3f}s), .usda {r['usda_bytes'] / mb:.1f} MiB (export "
                f"{r['usda_export_s']:.3f}s)")
    rows.append(f"  same samples every way (layers identical, {r['travel_samples']} travel "
                f"samples): {'yes' if r['same_samples'] else 'NO'}")
    rows.append(f"  load average (1/5/15 min): before {r['load_before']}, after "
                f"{r['load_after']}")
    return "\n".join(rows)


def main(argv=None) -> int:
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
