"""Batch specs: a TOML file of defaults and runs, checked completely before any work starts.

::

    [batch]                    # the batch seed and defaults for every run
    seed = 7
    population = 64
    generations = 20
    size = "320x180"

    [[run]]
    name = "jog_economical"    # letters, digits, '_', '-', '.'; names the run's folder
    speed = 3.0                # m/s
    beta = 0.0

    [[run]]
    name = "sprint_brisk"
    speed = 7.0
    beta = 0.45
    character = { leg_length = 0.95, mass = 80.0 }

    [[run]]
    name = "jog_paper"
    speed = 3.0
    model = "paper"            # the paper's model (runner_usd.variant); default "natural"

    [[run]]
    name = "kid_jog"
    speed = 3.0
    character = "child"        # a preset, a body file (relative to this file), or a table
                               # { body = "child", leg_length = ..., mass = ... }

Every key of a run (except ``name`` and ``seed``) may be given in ``[batch]`` as a default; a
``character`` or ``fixed`` table given in both is merged key by key. :func:`load` returns
:class:`Batch` with one *resolved run* per ``[[run]]``: a plain JSON dict (picklable, the
argument of every batch stage) with every value filled in.

Seeds: a run without ``seed`` gets one derived from the batch seed and its *name* only
(:func:`derive_seed`), so adding, removing or reordering runs never changes another run.

Errors are one line naming the file, the key path (``run[3].speed``: 0-based, as in the file),
the value and what is allowed: :class:`~runner_usd.errors.InputError` (malformed TOML with its
line and column, unknown keys with a did-you-mean, duplicate or unsafe names) or
:class:`~runner_usd.errors.ParameterError` (wrong type, out of range).
"""

from __future__ import annotations

import difflib
import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import bodies, variant
from .. import genes as gt
from ..errors import InputError, ParameterError
from ..evolve.evaluation import load_evaluate
from ..evolve.evolve_spec import DEFAULT_FIXED, Encoding, EvolveSpec
from ..fitness import check_beta
from ..review.clip import parse_frames
from ..review.frames import parse_formats
from ..review.render import parse_size
from ..usd.library import emotion_label, speed_label

__all__ = ["Batch", "load", "loads", "resolve", "derive_seed", "emotion_label", "speed_label",
           "RUN_KEYS", "BATCH_KEYS", "RENDER_KEYS", "SPEC_VERSION", "NAME_PATTERN"]

SPEC_VERSION = 1  # bumped when the meaning of a resolved run changes (old run.json are redone)

# Names become folder and file names: portable characters only, no leading dot (hidden files,
# "." and ".."), no path separators.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,99}")
_RESERVED = {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(10)),
             *(f"lpt{i}" for i in range(10))}  # Windows device names: not usable as folders
_SEED_MAX = 2**31 - 1  # provenance seeds are USD ints (32-bit signed)
_POP_MAX, _GEN_MAX = 1_000_000, 100_000

RENDER_KEYS = ("size", "camera", "follow", "formats", "frames", "burn_in", "sheet", "strobe",
               "plots", "movie", "movie_cycles", "movie_size")
# Keys of a [[run]] that [batch] may also give as defaults, with their defaults.
RUN_DEFAULTS: dict[str, object] = {
    "speed": 5.0, "beta": 0.0, "eta": gt.DEFAULT[gt.INDEX["eta"]],
    "population": 64, "generations": 20,
    "character": None, "fixed": None, "free": None, "emotion": None, "fitness": None,
    "model": variant.NATURAL,  # runner_usd.variant: "natural" or "paper"
    "fps": 24.0, "cycles": 1, "loop_cycles": 4, "format": "usda", "up_axis": "Y",
    "meters_per_unit": 1.0,
    "size": "320x180", "camera": "side", "follow": True, "formats": "png", "frames": None,
    "burn_in": False, "sheet": True, "strobe": True, "plots": False, "movie": False,
    "movie_cycles": 4, "movie_size": "1280x720",
}
RUN_KEYS = ("name", "seed", *RUN_DEFAULTS)
BATCH_KEYS = ("seed", "out", "description", *RUN_DEFAULTS)
TOP_KEYS = ("batch", "run")
CHARACTER_KEYS = ("body", "leg_length", "mass")


@dataclass
class Batch:
    """A loaded batch spec.

    Attributes
    ----------
    path : str
        The spec file (or ``"<string>"``).
    seed : int
        The batch seed every derived run seed comes from.
    out : str or None
        ``[batch] out``, resolved against the spec file's folder; the CLI's ``--out`` wins.
    description : str
    runs : list of dict
        The resolved runs (see :func:`resolve`), in file order.
    """

    path: str
    seed: int
    out: str | None
    description: str
    runs: list[dict]

    def names(self) -> list[str]:
        return [r["name"] for r in self.runs]


# --- seeds ---------------------------------------------------------------------------

def derive_seed(batch_seed: int, name: str) -> int:
    """A run's seed from the batch seed and the run's name, in [0, 2**31 - 1].

    numpy's ``SeedSequence`` over (batch seed, the first 8 bytes of SHA-256 of the name as two
    32-bit words): a stable hash (Python's ``hash`` of a str changes per process), and no
    dependence on the run's position or on any global state.
    """
    h = hashlib.sha256(name.encode("utf-8")).digest()
    words = [int.from_bytes(h[0:4], "little"), int.from_bytes(h[4:8], "little")]
    ss = np.random.SeedSequence([int(batch_seed), *words])
    return int(ss.generate_state(1, np.uint32)[0]) & _SEED_MAX


# --- reading ------------------------------------------------------------------------------------

def load(path) -> Batch:
    """Read and check a batch spec file; every error is one line (see the module docstring)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{p}: is a folder, not a batch spec (.toml)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{p}: cannot read ({type(e).__name__})") from None
    return loads(text, str(p), base=p.parent)


def loads(text: str, path: str = "<string>", base=None) -> Batch:
    """Parse and check spec text; ``path`` names it in messages, ``base`` resolves ``out``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:  # the message carries "(at line L, column C)"
        raise InputError(f"{path}: not valid TOML: {e}") from None
    return resolve(data, path, base)


def _unknown(path: str, where: str, key: str, allowed) -> InputError:
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    at = f"{where}." if where else ""
    return InputError(f"{path}: {at}{key}: unknown key{hint}; allowed: "
                      + ", ".join(sorted(allowed)))


def _check_keys(path, where, table, allowed) -> None:
    for k in table:
        if k not in allowed:
            raise _unknown(path, where, k, allowed)


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _real(path, key, v, low=None, high=None, unit="", low_open=False, high_open=False) -> float:
    rng = _range_text(low, high, unit, low_open, high_open)
    if not _is_number(v):
        raise ParameterError(key, v, "a number" + (f" in {rng}" if rng else ""), path)
    f = float(v)
    if not math.isfinite(f):
        raise ParameterError(key, v, "a finite number" + (f" in {rng}" if rng else ""), path)
    if (low is not None and (f < low or (low_open and f == low))) or (
            high is not None and (f > high or (high_open and f == high))):
        raise ParameterError(key, v, rng, path)
    return f


def _range_text(low, high, unit, low_open, high_open) -> str:
    if low is None and high is None:
        return ""
    if high is None:
        return f"{'>' if low_open else '>='} {low:g}{' ' + unit if unit else ''}"
    lo = "(" if low_open else "["
    hi = ")" if high_open else "]"
    return f"{lo}{low:g}, {high:g}{hi}{' ' + unit if unit else ''}"


def _int(path, key, v, low, high) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
        raise ParameterError(key, v, f"an integer in [{low}, {high}]", path)
    return int(v)


def _bool(path, key, v) -> bool:
    if not isinstance(v, bool):
        raise ParameterError(key, v, "true or false", path)
    return v


def _choice(path, key, v, choices) -> str:
    if not isinstance(v, str) or v not in choices:
        raise ParameterError(key, v, " or ".join(repr(c) for c in choices), path)
    return v


def _gene_value(path, key, name, v) -> float:
    g = gt.GENES[gt.INDEX[name]]
    return _real(path, key, v, g.low, g.high, g.unit)


def _check_name(path, key, v) -> str:
    if not isinstance(v, str) or not NAME_PATTERN.fullmatch(v) or v.lower() in _RESERVED \
            or v.endswith("."):
        raise ParameterError(key, v, "1-100 characters from A-Z a-z 0-9 _ - . (a file name; "
                             "not starting or ending with '.', no path separators)", path)
    return v


def _table(path, key, v, allowed) -> dict:
    if not isinstance(v, dict):
        raise ParameterError(key, v, "a table, e.g. { " + " = ..., ".join(allowed) + " = ... }",
                             path)
    _check_keys(path, key, v, allowed)
    return v


def _merged(defaults: dict, run: dict, key: str):
    """A table key given in [batch] and in a run: merge key by key (the run wins)."""
    a, b = defaults.get(key), run.get(key)
    if isinstance(a, dict) and isinstance(b, dict):
        return {**a, **b}
    return b if key in run else a


def resolve(data: dict, path: str = "<string>", base=None) -> Batch:
    """Check a parsed spec (a dict as ``tomllib`` returns it) and resolve every run."""
    if not isinstance(data, dict):
        raise InputError(f"{path}: a batch spec is a TOML table with [batch] and [[run]]")
    _check_keys(path, "", data, TOP_KEYS)
    batch = data.get("batch", {})
    if not isinstance(batch, dict):
        raise ParameterError("batch", batch, "a table: [batch]", path)
    _check_keys(path, "batch", batch, BATCH_KEYS)
    seed = _int(path, "batch.seed", batch.get("seed", 0), 0, _SEED_MAX)
    out = batch.get("out")
    if out is not None:
        if not isinstance(out, str) or not out.strip():
            raise ParameterError("batch.out", out, "a folder path (a string)", path)
        out = str(Path(base) / out) if base is not None and not Path(out).is_absolute() else out
    desc = batch.get("description", "")
    if not isinstance(desc, str):
        raise ParameterError("batch.description", desc, "a string", path)
    runs = data.get("run")
    if runs is None:
        raise InputError(f"{path}: no runs; add at least one [[run]] table with a name and speed")
    if not isinstance(runs, list) or not all(isinstance(r, dict) for r in runs):
        raise ParameterError("run", "a plain table" if isinstance(runs, dict) else runs,
                             "an array of tables: [[run]] (double brackets)", path)
    if not runs:
        raise InputError(f"{path}: no runs; add at least one [[run]] table")
    defaults = {k: v for k, v in batch.items() if k in RUN_DEFAULTS}
    # defaults are checked once, under their own key path, even if every run overrides them
    _resolve_run(path, "batch", {**defaults, "name": "batch_defaults"}, {}, seed)
    resolved, seen = [], {}
    for i, r in enumerate(runs):
        where = f"run[{i}]"
        _check_keys(path, where, r, RUN_KEYS)
        if "name" not in r:
            raise InputError(f"{path}: {where}: no name; every run needs a unique name "
                             "(letters, digits, '_', '-', '.')")
        name = _check_name(path, f"{where}.name", r["name"])
        low = name.lower()  # case-insensitive file systems would merge "Run" and "run"
        if low in seen:
            j, other = seen[low]
            raise InputError(f"{path}: {where}.name = {name!r} duplicates run[{j}].name = "
                             f"{other!r}; names must be unique (case-insensitively)")
        seen[low] = (i, name)
        resolved.append(_resolve_run(path, where, r, defaults, seed))
    return Batch(path=path, seed=seed, out=out, description=desc, runs=resolved)


def _resolve_run(path: str, where: str, r: dict, defaults: dict, batch_seed: int) -> dict:
    def get(k):
        if k in ("character", "fixed"):
            v = _merged(defaults, r, k)
            return RUN_DEFAULTS[k] if v is None else v
        return r.get(k, defaults.get(k, RUN_DEFAULTS[k]))

    def key(k):  # the key path where the value came from
        return f"{where}.{k}" if k in r or where == "batch" else f"batch.{k}"

    name = r["name"]
    speed = _gene_value(path, key("speed"), "speed", get("speed"))
    # a TOML number (not a bool), then eq 16's range from its one home
    beta = check_beta(_real(path, key("beta"), get("beta")), path, key("beta"))
    eta = _gene_value(path, key("eta"), "eta", get("eta"))
    population = _int(path, key("population"), get("population"), 4, _POP_MAX)
    generations = _int(path, key("generations"), get("generations"), 1, _GEN_MAX)
    if "seed" in r:
        seed = _int(path, f"{where}.seed", r["seed"], 0, _SEED_MAX)
    else:
        seed = derive_seed(batch_seed, name)

    char_in = get("character")
    if isinstance(char_in, str):  # character = "child" or "bodies/hero.toml"
        char_in = {"body": char_in}
    char_in = {} if char_in is None else _table(path, key("character"), char_in, CHARACTER_KEYS)
    body_in = char_in.get("body")
    if body_in is not None and not isinstance(body_in, str):
        raise ParameterError(key("character") + ".body", body_in, "a preset name or a body "
                             "file (.toml or .json, relative to the spec)", path)
    dc = bodies.resolve(body_in, f"{path}: {key('character')}.body", base=Path(path).parent)
    character = {
        "leg_length": _gene_value(path, key("character") + ".leg_length", "leg_length",
                                  char_in.get("leg_length", dc.spring_length)),
        "mass": _gene_value(path, key("character") + ".mass", "mass",
                            char_in.get("mass", dc.mass)),
        "body": dc.to_dict(),
    }
    fixed_in = get("fixed")
    fixed_in = {} if fixed_in is None else _table(path, key("fixed"), fixed_in,
                                                  [n for n in gt.NAMES if n != "speed"])
    fixed = {n: _gene_value(path, f"{key('fixed')}.{n}", n, fixed_in[n])
             for n in gt.NAMES if n in fixed_in}
    free_in = get("free")
    free_in = [] if free_in is None else free_in
    if not isinstance(free_in, list) or not all(isinstance(x, str) for x in free_in):
        raise ParameterError(key("free"), free_in, "a list of gene names, e.g. [\"eta\"]", path)
    for n in free_in:
        if n not in DEFAULT_FIXED:
            close = difflib.get_close_matches(n, DEFAULT_FIXED, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterError(key("free"), n, "genes fixed by default that may be evolved "
                                 f"instead: {', '.join(DEFAULT_FIXED)}{hint}", path)
    free = sorted(set(free_in), key=gt.INDEX.__getitem__)
    for n in fixed:
        if n in free:
            raise ParameterError(f"{key('fixed')}.{n}", fixed[n],
                                 f"a gene either fixed or in free, not both ({key('free')})",
                                 path)
    # The evolution's fixed genes: the character's leg and mass and η unless freed, then any
    # gene the spec fixes explicitly (it wins over the character).
    evolve_fixed = {}
    for n, v in (("leg_length", character["leg_length"]), ("mass", character["mass"]),
                 ("eta", eta)):
        if n not in free:
            evolve_fixed[n] = v
    evolve_fixed.update(fixed)
    try:
        es = EvolveSpec(speed=speed, beta=beta, population=population,
                        generations=generations, fixed=evolve_fixed, free=tuple(free))
        Encoding(es.fixed_values())  # at least one gene left to evolve
    except ParameterError as e:  # e.g. alpha in eq 8's singular band, or every gene fixed
        at = (f"{key('fixed')}.{e.name}" if e.name in fixed else
              f"{key('character')}.{e.name}" if e.name in CHARACTER_KEYS else
              f"{where}.{e.name}")
        raise ParameterError(at, e.value, e.allowed, path) from None

    emotion = get("emotion")
    if emotion is None:
        emotion = emotion_label(beta)
    else:
        if not isinstance(emotion, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,63}",
                                                            emotion):
            raise ParameterError(key("emotion"), emotion, "a variant name: a letter or '_' "
                                 "then letters, digits, '_' (at most 64)", path)

    fitness = get("fitness")
    if fitness is not None:
        if not isinstance(fitness, str):
            raise ParameterError(key("fitness"), fitness, "a string MODULE:FUNCTION", path)
        try:
            load_evaluate(fitness)
        except ParameterError as e:
            raise ParameterError(key("fitness"), fitness, e.allowed, path) from None
    model = _choice(path, key("model"), get("model"), variant.NAMES)
    fps = _real(path, key("fps"), get("fps"), 1.0, 1000.0, "frames per second")
    cycles = _int(path, key("cycles"), get("cycles"), 1, 1000)
    loop_cycles = _int(path, key("loop_cycles"), get("loop_cycles"), 0, 10000)
    fmt = _choice(path, key("format"), get("format"), ("usda", "usdc"))
    up = _choice(path, key("up_axis"), get("up_axis"), ("Y", "Z"))
    mpu = _real(path, key("meters_per_unit"), get("meters_per_unit"), 0.0, None,
                "(1: metres, 0.01: centimetres)", low_open=True)
    render = _render(path, key, get)
    return {
        "name": name, "version": SPEC_VERSION,
        "speed": speed, "beta": beta, "eta": eta, "emotion": emotion,
        "seed": seed, "population": population, "generations": generations,
        "character": character, "fixed": fixed, "free": free,
        "evolve": {"speed": speed, "beta": beta, "population": population,
                   "generations": generations, "fixed": dict(sorted(evolve_fixed.items())),
                   "free": list(free)},
        "fitness": fitness, "model": model,
        "delivery": {"fps": fps, "cycles": cycles, "loop_cycles": loop_cycles, "format": fmt,
                     "up_axis": up, "meters_per_unit": mpu},
        "render": render,
    }


def _render(path, key, get) -> dict:
    size_in = get("size")
    try:
        if isinstance(size_in, list):
            if len(size_in) != 2 or not all(isinstance(v, int) and not isinstance(v, bool)
                                            for v in size_in):
                raise ParameterError("size", size_in, "")
            w, h = parse_size(tuple(size_in))
        elif isinstance(size_in, str):
            w, h = parse_size(size_in)
        else:
            raise ParameterError("size", size_in, "")
    except ParameterError:
        raise ParameterError(key("size"), size_in, "\"WIDTHxHEIGHT\" or [W, H] in pixels, each "
                             "16..8192, e.g. \"640x360\"", path) from None
    camera = _choice(path, key("camera"), get("camera"), ("side", "three-quarter"))
    follow = _bool(path, key("follow"), get("follow"))
    f_in = get("formats")
    try:
        if isinstance(f_in, str) and f_in.strip().lower() in ("", "none"):
            formats = []
        elif isinstance(f_in, list) and not f_in:
            formats = []
        elif isinstance(f_in, str | list) and all(isinstance(x, str) for x in
                                                 ([f_in] if isinstance(f_in, str) else f_in)):
            formats = list(parse_formats(f_in))
        else:
            raise ParameterError("formats", f_in, "")
    except ParameterError:
        raise ParameterError(key("formats"), f_in, "\"png\", \"exr,png\", [\"exr\", \"jpg\"] "
                             "or \"none\" (formats: exr, png, jpg)", path) from None
    frames = get("frames")
    if frames is not None:
        if isinstance(frames, list) and len(frames) == 2 and all(_is_number(v) for v in frames):
            frames = f"{frames[0]:g}:{frames[1]:g}"
        if not isinstance(frames, str):
            raise ParameterError(key("frames"), frames, "\"A:B\" time codes (inclusive), "
                                 "\"A:\", \":B\" or [A, B]", path)
        try:
            a, b = parse_frames(frames)
        except ParameterError as e:
            raise ParameterError(key("frames"), frames, e.allowed, path) from None
        frames = None if (a, b) == (None, None) else \
            f"{'' if a is None else f'{a:g}'}:{'' if b is None else f'{b:g}'}"
    out = {"size": [int(w), int(h)], "camera": camera, "follow": follow, "formats": formats,
           "frames": frames}
    for k in ("burn_in", "sheet", "strobe", "plots", "movie"):
        out[k] = _bool(path, key(k), get(k))
    out["movie_cycles"] = _int(path, key("movie_cycles"), get("movie_cycles"), 1, 1000)
    ms = get("movie_size")
    try:
        mw, mh = parse_size(tuple(ms) if isinstance(ms, list) else ms)
        if mw % 2 or mh % 2:
            raise ParameterError("movie_size", ms, "")
    except (ParameterError, TypeError):
        raise ParameterError(key("movie_size"), ms, "\"WIDTHxHEIGHT\" or [W, H], even, each "
                             "16..8192 px, e.g. \"1280x720\"", path) from None
    out["movie_size"] = [int(mw), int(mh)]
    return out
