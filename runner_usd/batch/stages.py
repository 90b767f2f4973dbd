"""The stages of one batch run: evolve, render (in frame chunks), finish; and the completeness test.

Each stage is a top-level function of plain JSON arguments (picklable, so Dask can ship it to
any worker) that writes its files atomically and returns a JSON-able dict. The dicts flow::

    run  --evolve_stage-->  evolved  --render_stage(k of n)-->  renders[k]
                            evolved + renders  --finish_stage-->  summary (also DIR/NAME/run.json)

Files of run NAME, all under ``OUT/NAME/``::

    NAME.gene.usda, NAME.usda (or .usdc), NAME.loop.usda (+ .loop.clip.usdc, .loop.manifest.usda)
    NAME.evolve.json         the evolution (spec, seed, history, best gene, metrics)
    NAME.checkpoint.npz      while evolving (an interrupted run resumes from it; removed after)
    evolved.json             the evolve stage's result (a re-run after a render crash skips it)
    frames/NAME.NNNN.EXT     review frames
    NAME.sheet.png, NAME.strobe.png (+ NAME.cm.png, NAME.angles.png, NAME.fitness.png)
    run.json                 written last: the run's summary; its presence marks the run done

A stage never raises for a run that fails (no feasible gene, a render error): it returns
``status: "failed"`` with a ``reason``, so the other runs of the batch finish. ``final`` tells
whether that failure is the run's deterministic outcome (no feasible gene: a re-run would find
the same, so the run counts as complete) or an error worth retrying on the next batch run.
Only KeyboardInterrupt (and a killed process) stops a stage midway; what it leaves is either
absent or resumable. Paths inside the dicts are relative to the run folder ``dir``.
"""

from __future__ import annotations

import json
import logging
import os
import time
import traceback
from pathlib import Path

import numpy as np
from pxr import Tf, Usd

from .. import genes as gt
from .. import variant
from ..character import Character, default_character
from ..errors import InputError, ParameterError, RunnerError
from ..evolve import EvolveSpec, evolve, load_evaluate
from ..evolve.result import delivered_effort_parts
from ..files import plain, write_json
from ..model import REASONS, simulate
from ..review.clip import parse_frames, read_clip
from ..review.frames import DISPLAY_GAMMA, frame_path, thumbnail
from ..review.render import render_clip
from ..review.sheet import MAX_TILES, SHEET_TILE_W, contact_sheet
from ..usd import delivery as dlv
from ..usd import schema
from ..usd.delivery import Delivery

__all__ = ["evolve_stage", "render_stage", "finish_stage", "is_complete", "read_run",
           "run_dir", "chunk_range", "evolve_into", "stale", "RUN_FILE", "RUN_FORMAT"]

log = logging.getLogger(__name__)

RUN_FILE = "run.json"
EVOLVED_FILE = "evolved.json"
RUN_FORMAT = "runner_usd.batch.run"
FRAMES_DIR = "frames"


# --- small helpers ------------------------------------------------------------------------------

def run_dir(run: dict, out_dir) -> Path:
    """The folder of a run: ``out_dir / run["name"]``."""
    return Path(out_dir) / run["name"]


def _finite(d: dict | None) -> dict:
    """Scores / metrics with non-finite values as None (JSON has no NaN or inf)."""
    out = {}
    for k, v in (d or {}).items():
        if isinstance(v, float | np.floating) and not np.isfinite(v):
            out[k] = None
        elif isinstance(v, np.generic):
            out[k] = plain(v)
        else:
            out[k] = v
    return out


def _read_json(path: Path) -> dict | None:
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def _rel(path, base: Path) -> str:
    return Path(os.path.relpath(path, base)).as_posix()


def _error_reason(stage: str, e: BaseException) -> str:
    msg = " ".join(str(e).split()) or type(e).__name__
    if isinstance(e, RunnerError):
        return f"{stage}: {msg}"
    return f"{stage}: {type(e).__name__}: {msg}"


def _failed(base: dict, stage: str, e: BaseException) -> dict:
    log.error("run %s, %s stage failed:\n%s", base.get("name"), stage, traceback.format_exc())
    return {**base, "status": "failed", "final": False, "reason": _error_reason(stage, e)}


def stale(run: dict, out_dir) -> Path | None:
    """The run.json of a *different* spec in this run's folder (None if absent or the same).

    The batch refuses to overwrite such a run without ``force`` (it may be someone's finished
    work); outputs of an unfinished run of the same name are the batch's own and are replaced.
    """
    return _stale_in(run_dir(run, out_dir), run)


def _stale_in(d: Path, run: dict) -> Path | None:
    p = d / RUN_FILE
    data = _read_json(p)
    if data is None:
        return None
    return None if data.get("run") == run else p


# --- evolve -------------------------------------------------------------------------------------

def evolve_stage(run: dict, out_dir: str, force: bool = False, *, progress: bool = False) -> dict:
    """Evolve a run and write its gene asset, animation and looping run into ``out_dir/NAME/``.

    Parameters
    ----------
    run : dict
        A resolved run (:func:`runner_usd.batch.batch_spec.resolve`).
    out_dir : str
        The batch folder.
    force : bool
        Start over: ignore a checkpoint or earlier stage result; replace a different spec's run.
    progress : bool
        The evolution's tqdm bar (off in batches: the batch shows its own).

    Returns
    -------
    dict
        ``name``, ``status`` ("ok" or "failed"), ``reason`` and ``final`` (on failure), ``run``,
        ``dir`` (absolute), ``seed``, ``files`` (relative to ``dir``: gene, animation, loop, clip,
        manifest, evolve), ``gene``, ``scores`` (eval, gamma, effort, feasible), ``metrics``
        (gait metrics, :data:`runner_usd.gait.METRIC_UNITS`), ``frames`` ([first, last] time
        codes of the animation), ``generations``, ``evaluations``, ``seconds``.
    """
    return evolve_into(run, run_dir(run, out_dir), force, progress=progress)


def evolve_into(run: dict, directory, force: bool = False, *, progress: bool = False) -> dict:
    """:func:`evolve_stage` writing into ``directory`` itself (the demo's flat folder), on the
    run's model (:mod:`runner_usd.variant`; runs resolved before it had one: the
    paper's)."""
    with variant.using(run.get("model", variant.PAPER)):
        return _evolve_into(run, directory, force, progress=progress)


def _evolve_into(run: dict, directory, force: bool = False, *, progress: bool = False) -> dict:
    d = Path(directory).absolute()
    name = run["name"]
    base = {"name": name, "run": run, "dir": str(d), "seed": int(run["seed"])}
    t0 = time.perf_counter()
    try:
        # (only in a batch's own layout, OUT/NAME/: the demo writes runs flat into one folder)
        other = _stale_in(d, run) if d.name == name else None
        if other is not None and not force:
            return {**base, "status": "failed", "final": False,
                    "reason": f"{other} holds a run of a different spec; pass --force to "
                              "replace it"}
        d.mkdir(parents=True, exist_ok=True)
        if not force:
            prior = _read_json(d / EVOLVED_FILE)
            if prior is not None and _same_evolution(prior.get("run"), run) \
                    and _files_exist(d, prior):
                log.info("run %s: evolve stage already done", name)
                return {**prior, "run": run, "dir": str(d)}
        out = _evolve(run, d, force, progress)
    except KeyboardInterrupt:
        raise
    except Exception as e:  # the batch goes on; the reason goes in the summary
        return _failed(base, "evolve", e)
    out = {**base, **out}
    out["seconds"] = {"evolve": round(time.perf_counter() - t0, 3)}
    if out["status"] == "ok" or out.get("final"):
        write_json(d / EVOLVED_FILE, {k: v for k, v in out.items() if k != "dir"})
        (d / f"{name}.checkpoint.npz").unlink(missing_ok=True)
    return out


def _same_evolution(a: dict | None, b: dict) -> bool:
    """Two runs evolve and deliver the same files (they may differ in render options)."""
    return isinstance(a, dict) and {k: v for k, v in a.items() if k != "render"} == \
        {k: v for k, v in b.items() if k != "render"}


def _files_exist(d: Path, result: dict) -> bool:
    return all((d / p).is_file() for p in result.get("files", {}).values())


def _delivery(run: dict):
    dl = run["delivery"]
    return Delivery(fps=dl["fps"], cycles=dl["cycles"], up_axis=dl["up_axis"],
                    meters_per_unit=dl["meters_per_unit"], root_motion="travel",
                    format=dl["format"], loop_cycles=dl["loop_cycles"]).check()


def run_body(run: dict):
    """The body a resolved run names (the default adult for runs resolved without one)."""
    data = (run.get("character") or {}).get("body")
    return default_character() if data is None else Character.from_dict(data)


def _no_gene_reason(result) -> str:
    counts: dict[str, int] = {}
    for h in result.history:
        for code, n in (h.get("eliminated") or {}).items():
            r = REASONS[int(code)] if str(code).isdigit() and int(code) < len(REASONS) else code
            counts[str(r)] = counts.get(str(r), 0) + int(n)
    top = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[:2]
    why = ", ".join(f"{k} {v}" for k, v in top)
    spec = result.spec
    return (f"no feasible gene in {result.evaluations} evaluations at {spec.speed:g} m/s"
            + (f" (rejected: {why})" if why else "")
            + "; raise population/generations or change the speed")


def _evolve(run: dict, d: Path, force: bool, progress: bool) -> dict:
    name = run["name"]
    ev = run["evolve"]
    spec = EvolveSpec(speed=ev["speed"], beta=ev["beta"], population=ev["population"],
                      generations=ev["generations"], fixed=ev["fixed"], free=tuple(ev["free"]))
    delivery = _delivery(run)
    ckpt = d / f"{name}.checkpoint.npz"
    evaluate = load_evaluate(run.get("fitness"))  # the run's fitness = "MODULE:FUNCTION"
    body = run_body(run)
    try:
        result = evolve(spec, seed=run["seed"], evaluate=evaluate, checkpoint=ckpt,
                        resume=not force, force=force, progress=progress, character=body)
    except InputError as e:  # a checkpoint of another spec: ours to replace (no run.json yet)
        log.warning("run %s: %s; starting over", name, e)
        result = evolve(spec, seed=run["seed"], evaluate=evaluate, checkpoint=ckpt, force=True,
                        progress=progress, character=body)
    result.describe(fps=delivery.fps)
    files = {"evolve": d / f"{name}.evolve.json"}
    result.save(files["evolve"], force=True)
    out = {"generations": int(result.generations), "evaluations": int(result.evaluations),
           "scores": _finite(result.scores)}
    if result.gene is None:
        return {**out, "status": "failed", "final": True, "reason": _no_gene_reason(result),
                "files": {k: _rel(v, d) for k, v in files.items()}}
    sim = simulate(result.gene, character=body)
    if not sim.feasible[0]:
        return {**out, "status": "failed", "final": True, "gene": gt.to_dict(result.gene),
                "files": {k: _rel(v, d) for k, v in files.items()},
                "reason": f"the model rejects the best gene ({REASONS[int(sim.reason[0])]})"}
    motion = sim.motion(0, fps=delivery.fps, cycles=delivery.cycles)
    met = dict(result.extra.get("metrics") or {})
    prov = schema.provenance(seed=run["seed"], generation=result.generations,
                             spec=f"batch run {name}")
    scores = {k: result.scores[k] for k in ("gamma", "effort", "eval", "feasible")}
    scores.update(delivered_effort_parts(result))
    # force: an unfinished run's files are the batch's own (a complete one is never redone
    # without force; another spec's run was refused above)
    written = dlv.write_delivery(d, name, motion, beta=run["beta"], scores=scores,
                                 provenance=prov, metrics=met, delivery=delivery,
                                 character=body, force=True)
    files.update(written)
    return {**out, "status": "ok", "gene": gt.to_dict(result.gene), "metrics": _finite(met),
            "files": {k: _rel(v, d) for k, v in sorted(files.items())},
            "frames": [0, int(motion.num_frames - 1)],
            "fps": float(delivery.fps)}


# --- render -------------------------------------------------------------------------------------

def chunk_range(first: int, last: int, chunk: int, chunks: int) -> tuple[int, int] | None:
    """Frames of chunk ``chunk`` (0-based) of ``chunks`` contiguous parts of first..last.

    The parts differ in length by at most one frame and cover the range exactly once; with more
    chunks than frames, some chunks are empty (None).
    """
    if not (isinstance(chunks, int) and chunks >= 1 and 0 <= chunk < chunks):
        raise ParameterError("chunk", f"{chunk} of {chunks}", "0 <= chunk < chunks, chunks >= 1")
    n = last - first + 1
    if n <= 0:
        return None
    a = first + (n * chunk) // chunks
    b = first + (n * (chunk + 1)) // chunks - 1
    return None if b < a else (a, b)


def _render_range(evolved: dict) -> tuple[int, int]:
    """The frames to render: the animation's time codes, cut to the run's ``frames`` option."""
    first, last = evolved["frames"]
    a, b = parse_frames(evolved["run"]["render"]["frames"])
    lo = first if a is None else max(first, int(np.ceil(a)))
    hi = last if b is None else min(last, int(np.floor(b)))
    if hi < lo:
        raise ParameterError("frames", evolved["run"]["render"]["frames"],
                             f"a range that meets the clip's time codes {first}:{last}")
    return lo, hi


def render_stage(evolved: dict, chunk: int, chunks: int, *, progress: bool = False) -> dict:
    """Render chunk ``chunk`` of ``chunks`` of the run's review frames (no sheets here).

    Returns
    -------
    dict
        ``name``, ``chunk``, ``chunks``, ``status`` ("ok", "skipped": the run failed before, or
        "failed" with ``reason``), ``frames`` ([first, last] rendered or None), ``count``,
        ``seconds``.
    """
    base = {"name": evolved["name"], "chunk": int(chunk), "chunks": int(chunks)}
    if evolved.get("status") != "ok":
        return {**base, "status": "skipped", "frames": None, "count": 0}
    t0 = time.perf_counter()
    try:
        r = evolved["run"]["render"]
        rng = chunk_range(*_render_range(evolved), chunk, chunks)
        if rng is None or not r["formats"]:
            return {**base, "status": "ok", "frames": None, "count": 0, "seconds": 0.0}

        d = Path(evolved["dir"])
        s = render_clip(str(d / evolved["files"]["animation"]), str(d / FRAMES_DIR),
                        frames=f"{rng[0]}:{rng[1]}", size=tuple(r["size"]), camera=r["camera"],
                        follow=r["follow"], formats=tuple(r["formats"]), burn_in=r["burn_in"],
                        force=True, progress=progress)
    except KeyboardInterrupt:
        raise
    except Exception as e:
        return _failed(base, f"render chunk {chunk + 1}/{chunks}", e)
    return {**base, "status": "ok", "frames": [s["first_frame"], s["last_frame"]],
            "count": int(s["frames"]), "seconds": round(time.perf_counter() - t0, 3),
            "gl": s.get("gl", {}).get("platform")}


# --- finish -------------------------------------------------------------------------------------

def _thumb(path: str, fmt: str, width: int) -> np.ndarray:
    # deferred: OpenImageIO, loaded on first use
    from OpenImageIO import ImageBuf


    buf = ImageBuf(path)
    if buf.has_error:
        raise InputError(f"{path}: cannot read the frame ({buf.geterror()})")
    if fmt == "exr":  # linear half float -> display code values, as pyrender encodes them

        lin = np.asarray(buf.get_pixels("float"))[..., :3]
        pix = (np.clip(lin, 0.0, 1.0) ** (1.0 / DISPLAY_GAMMA) * 255.0 + 0.5).astype(np.uint8)
    else:
        pix = np.asarray(buf.get_pixels("uint8"))[..., :3]
    return thumbnail(np.ascontiguousarray(pix), width)


def _sheet_from_frames(anim: str, frames_dir: Path, rng: tuple[int, int], fmt: str,
                       path: Path) -> dict:
    """A contact sheet from the frames the render chunks wrote (no second render)."""
    clip = read_clip(anim, f"{rng[0]}:{rng[1]}")
    numbers = np.round(clip.times).astype(np.int64)
    keys = range(len(numbers))
    if len(numbers) > MAX_TILES:  # read only the frames the sheet shows
        keys = np.unique(np.round(np.linspace(0, len(numbers) - 1, MAX_TILES)).astype(int))
    thumbs = {int(k): _thumb(frame_path(str(frames_dir), clip.name, int(numbers[k]), fmt), fmt,
                             SHEET_TILE_W) for k in keys}
    return contact_sheet(clip, thumbs, numbers, str(path))


def finish_stage(evolved: dict, renders: list[dict], *, progress: bool = False) -> dict:
    """Contact sheet, strobe and plots from the USD file, then ``run.json`` (written last).

    Returns
    -------
    dict
        The run's summary, as written to ``dir/run.json`` (plus ``dir``): ``format``,
        ``name``, ``status``, ``reason``/``final`` on failure, ``run``, ``seed``, ``scores``,
        ``metrics``, ``gene``, ``files`` (relative to ``dir``), ``frames`` ([first, last] time
        codes of the animation), ``rendered`` (the review frames: ``pattern``, ``first``,
        ``last``, ``count``, ``formats``), ``seconds`` per stage.
    """
    d = Path(evolved["dir"])
    keep = ("name", "status", "reason", "final", "run", "seed", "scores", "metrics", "gene",
            "generations", "evaluations", "fps", "frames")
    out = {"format": RUN_FORMAT, **{k: evolved[k] for k in keep if k in evolved}}
    out["files"] = dict(evolved.get("files", {}))
    out["seconds"] = dict(evolved.get("seconds", {}))
    t0 = time.perf_counter()
    try:
        if evolved.get("status") == "ok":
            out.update(_finish(evolved, renders, d, out["files"], progress))
    except KeyboardInterrupt:
        raise
    except Exception as e:
        out.update(_failed({}, "finish", e))
    out["seconds"]["render"] = round(sum(r.get("seconds") or 0.0 for r in renders), 3)
    out["seconds"]["finish"] = round(time.perf_counter() - t0, 3)
    out["seconds"]["total"] = round(sum(v for k, v in out["seconds"].items() if k != "total"), 3)
    out["files"] = dict(sorted(out["files"].items()))
    try:
        d.mkdir(parents=True, exist_ok=True)
        write_json(d / RUN_FILE, out)
    except OSError as e:
        out.update(_failed({}, "finish", e))
    return {**out, "dir": str(d)}


def _finish(evolved: dict, renders: list[dict], d: Path, files: dict, progress: bool) -> dict:
    bad = [r for r in renders if r.get("status") == "failed"]
    if bad:
        return {"status": "failed", "final": False,
                "reason": "; ".join(r.get("reason", "render failed") for r in bad)}
    r = evolved["run"]["render"]
    name = evolved["name"]
    anim = str(d / evolved["files"]["animation"])
    info: dict = {}
    done = sorted((tuple(x["frames"]) for x in renders if x.get("frames")), key=lambda t: t[0])
    if r["formats"]:
        rng = _render_range(evolved)
        # the chunks must tile the range exactly (a lost chunk is an error, never a gap)
        want, at = rng[0], []
        for a, b in done:
            at.append(a == want)
            want = b + 1
        if not done or not all(at) or want != rng[1] + 1:
            return {"status": "failed", "final": False,
                    "reason": f"render: chunks {done} do not cover frames {rng[0]}:{rng[1]}"}
        fmt = next(f for f in ("png", "jpg", "exr") if f in r["formats"])

        pattern = _rel(frame_path(str(d / FRAMES_DIR), name, 0, "EXT"), d).replace(
            "0000.EXT", "####.{" + ",".join(r["formats"]) + "}")
        info["rendered"] = {"pattern": pattern, "first": rng[0], "last": rng[1],
                          "count": rng[1] - rng[0] + 1, "formats": list(r["formats"])}
        files["frames_first"] = _rel(frame_path(str(d / FRAMES_DIR), name, rng[0], fmt), d)
        files["frames_last"] = _rel(frame_path(str(d / FRAMES_DIR), name, rng[1], fmt), d)
        if r["sheet"]:
            sheet = d / f"{name}.sheet.png"
            _sheet_from_frames(anim, d / FRAMES_DIR, rng, fmt, sheet)
            files["sheet"] = _rel(sheet, d)
    need_sheet = r["sheet"] and not r["formats"]
    movie = bool(r.get("movie"))
    if need_sheet or r["strobe"] or r["plots"] or movie:
        s = {"files": {}}
        if need_sheet or r["strobe"] or r["plots"]:
            s = render_clip(anim, str(d), frames=r["frames"], size=tuple(r["size"]),
                            camera=r["camera"], follow=r["follow"], formats=(),
                            sheet=need_sheet, strobe=r["strobe"], plots=r["plots"],
                            history=str(d / files["evolve"]) if r["plots"] else None,
                            force=True, progress=progress)
        if movie:
            # every frame in order at the movie's own size: one pass here, not in chunks
            mv = render_clip(anim, str(d), frames=r["frames"],
                             size=tuple(r.get("movie_size", (1280, 720))), camera=r["camera"],
                             follow=r["follow"], formats=(), force=True, progress=progress,
                             movie=True, cycles=int(r.get("movie_cycles", 4)))
            s["files"]["movie"] = mv["files"]["movie"]
            info["movie_frames"] = int(mv["movie_frames"])
        for k in ("sheet", "strobe", "cm_plot", "angles_plot", "fitness_plot", "movie"):
            if s["files"].get(k):
                files[k] = _rel(s["files"][k], d)
        if s.get("strobe_info"):
            info["strobe"] = s["strobe_info"]
    return info


# --- completeness -------------------------------------------------------------------------------

def read_run(run: dict, out_dir) -> dict | None:
    """The run.json of ``run`` (with ``dir``), or None if missing or unreadable."""
    d = run_dir(run, out_dir).absolute()
    data = _read_json(d / RUN_FILE)
    if data is None or data.get("format") != RUN_FORMAT:
        return None
    return {**data, "dir": str(d)}


def is_complete(run: dict, out_dir: str) -> bool:
    """True when ``out_dir/NAME/run.json`` is for this very run and everything it lists is there.

    That is: run.json parses, its ``run`` equals ``run`` (the same resolved spec), its status is
    "ok" (or a final failure: no feasible gene, which a re-run would find again), every file it
    lists exists, every frame of its frame range exists in every format, and the animation
    opens as a USD stage with its default prim.
    """
    data = read_run(run, out_dir)
    if data is None or data.get("run") != run:
        return False
    if data.get("status") != "ok":
        return data.get("status") == "failed" and bool(data.get("final"))
    d = Path(data["dir"])
    files = data.get("files") or {}
    if "animation" not in files or not all((d / p).is_file() for p in files.values()):
        return False
    fr = data.get("rendered")
    if fr:
        for n in range(int(fr["first"]), int(fr["last"]) + 1):
            for f in fr["formats"]:
                if not os.path.isfile(frame_path(str(d / FRAMES_DIR), run["name"], n, f)):
                    return False
    return _opens(d / files["animation"])


def _opens(path: Path) -> bool:
    try:
        st = Usd.Stage.Open(str(path), Usd.Stage.LoadNone)
    except Tf.ErrorException:
        return False
    return bool(st) and st.GetDefaultPrim().IsValid()
