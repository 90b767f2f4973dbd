"""Bodies to run with: named presets, body files, and the one way a ``--character`` is read.

A body is a :class:`runner_usd.character.Character`. It comes from

* a **preset** name (:data:`PRESETS`): ``adult`` (the default), ``child`` (about 8 years),
  ``heavy``, ``tall`` and ``long_legs`` (the cartoon-long legs of the paper's Figures 6–9);
* a **body file**, TOML or JSON::

      name = "hero"        # optional (default: the file's stem)
      preset = "adult"     # optional base body (default adult)
      height = 1.82        # m, head top over the ground
      mass = 78.0          # kg
      leg_scale = 1.0      # optional: legs against the rest of the body (1 = the preset's)

      [segments]           # optional lengths, m: override what the height gives
      thigh = 0.45         # hip to knee
      shank = 0.43         # knee to ankle
      foot = 0.27          # heel to toe tip

      [mass_fractions]     # optional, by segment (l_/r_ pairs by their common name); the
      head = 0.08          # others are rescaled so that all still sum to 1

      [joint_names]        # optional: what files call the joints, by role
      l_knee = "calf_l"    # (runner_usd.roles; the others keep their role's name)

  or a ``body.json`` written by :meth:`Character.to_dict` (what gene assets store);
* a **UsdSkel rig** (``.usd``, ``.usda``, ``.usdc``): its leg proportions through a bone map
  (:func:`runner_usd.usd.retarget.rig_body`);
* or, in Python, a Character itself.

Anthropometric scaling: segment lengths are Winter's (2009) fractions of height, masses his
fractions of body mass, unless the file says otherwise. Presets:

* ``child``: 1.28 m, 25.6 kg, the 50th percentiles at 8 years (CDC 2000 growth charts,
  Kuczmarski et al. 2002, Vital Health Stat 11(246)); legs 2 % shorter against height than an
  adult's (sitting height 53 % of stature at 8 years against 52 % in adults, Fredriks et al.
  2005, Arch Dis Child 90:807–812); the head 12 % of body mass (Jensen 1986, J Biomech
  19:359–368, at 8 years; adults 8.1 %), the trunk lighter by as much.
* ``heavy``: 1.75 m, 100 kg (BMI 33) with Winter's mass fractions (an approximation: obese
  bodies carry more of their mass in the trunk and thighs).
* ``tall``: 1.95 m, 88 kg.
* ``long_legs``: Winter's adult above the hips on legs 2.07 times as long (spring rest length
  l = 1.75 m, within the paper's 1.5–2 m), 50 kg as in the paper's parameter sets.

Errors are one line naming the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np

from .character import (
    ANKLE_SHARE,
    HIP_HEIGHT,
    JOINTS,
    SEGMENTS,
    SPRING_RATIO,
    Character,
    default_character,
    human,
)
from .errors import InputError, ParameterError
from .roles import ROLES, check_names

__all__ = ["PRESETS", "preset", "load_body", "from_data", "resolve", "describe"]

_CHILD_HEAD = 0.12  # 1, head mass fraction at 8 years (Jensen 1986)
# Adult legs 1 − 0.52 of stature, a child's of 8 years 1 − 0.53: legs 0.47 / 0.48 as long.
_CHILD_LEGS = 0.47 / 0.48  # 1


def _child_segments() -> tuple:
    more = _CHILD_HEAD - next(s.mass_fraction for s in SEGMENTS if s.name == "head")
    return tuple(replace(s, mass_fraction=_CHILD_HEAD) if s.name == "head" else
                 replace(s, mass_fraction=s.mass_fraction - more) if s.name == "trunk" else s
                 for s in SEGMENTS)


# The paper's legs: spring rest length l = 1.75 m on the adult's upper body.
_LONG = 1.75 / default_character().spring_length  # 1

# name -> (height m, mass kg, leg scale, segment table)
_PRESET_ARGS = {
    "adult": (1.75, 70.0, 1.0, SEGMENTS),
    "child": (1.28, 25.6, _CHILD_LEGS, _child_segments()),
    "heavy": (1.75, 100.0, 1.0, SEGMENTS),
    "tall": (1.95, 88.0, 1.0, SEGMENTS),
    "long_legs": (1.75 * (1 + HIP_HEIGHT * (_LONG - 1)), 50.0, _LONG, SEGMENTS),
}
PRESETS = tuple(_PRESET_ARGS)


def _build(name: str, height=None, mass=None, leg_scale: float = 1.0, segments=None):
    h, m, k, segs = _PRESET_ARGS[name]
    return human(h if height is None else height, m if mass is None else mass, name=name,
                 leg_scale=k * leg_scale, segments=segs if segments is None else segments)


def preset(name: str, where: str = "", key: str = "character") -> Character:
    """The preset body ``name`` (one of :data:`PRESETS`)."""
    if name not in _PRESET_ARGS:
        raise ParameterError(key, name, "a preset (" + ", ".join(PRESETS) + ") or a body file "
                             "(.toml or .json)", where)
    return _build(name)


def _number(d: dict, key: str, where: str, low: float, high: float, unit: str) -> float | None:
    if key not in d:
        return None
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or not (low <= v <= high):
        raise ParameterError(key, v, f"a number in [{low:g}, {high:g}] {unit}".rstrip(), where)
    return float(v)


_LENGTHS = {"thigh": ("hip", "knee"), "shank": ("knee", "ankle")}
_BODY_KEYS = ("name", "preset", "height", "mass", "leg_scale", "segments", "mass_fractions",
              "joint_names")


def from_data(d, where: str = "", default_name: str = "body") -> Character:
    """A body from parsed file data: the keys of the module docstring, or a
    :meth:`Character.to_dict` dictionary (it has ``joints``)."""
    if not isinstance(d, dict):
        raise InputError(f"{where}: a body must be a table of keys; allowed: "
                         + ", ".join(_BODY_KEYS))
    if "joints" in d:
        return _from_full(d, where)
    unknown = sorted(set(d) - set(_BODY_KEYS))
    if unknown:
        raise InputError(f"{where}: {unknown[0]}: unknown key; allowed: " + ", ".join(_BODY_KEYS))
    base = str(d.get("preset", "adult"))
    preset(base, where, "preset")  # checks the name
    name = d.get("name", default_name)
    if not isinstance(name, str) or not name:
        raise ParameterError("name", name, "a non-empty string", where)
    k = _number(d, "leg_scale", where, 0.5, 3.0, "")
    segs = _mass_fractions(d.get("mass_fractions"), _PRESET_ARGS[base][3], where)
    body = _build(base, _number(d, "height", where, 0.5, 3.5, "m"),
                  _number(d, "mass", where, 10.0, 300.0, "kg"), 1.0 if k is None else k,
                  segs).renamed(name)
    lengths = d.get("segments")
    if lengths is not None:
        body = _with_lengths(body, lengths, where)
    if "joint_names" in d:
        body = body.with_joint_names(_joint_names(d["joint_names"], where))
    return body


def _joint_names(table, where: str) -> tuple:
    """One name per role from ``table`` (role -> name; other roles keep their own), checked."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: joint_names: must be a table of role = joint name")
    for role in table:
        if role not in ROLES:
            raise ParameterError(f"joint_names.{role}", table[role], "a role: "
                                 + ", ".join(ROLES), where)
    names = tuple(table.get(r, r) for r in ROLES)
    why = check_names(names, f"{where}: joint_names")
    if why:
        raise InputError(why)
    return names


def _mass_fractions(table, segments, where: str) -> tuple:
    if table is None:
        return tuple(segments)
    if not isinstance(table, dict):
        raise InputError(f"{where}: mass_fractions: must be a table of segment = fraction")
    names = {s.name.removeprefix("l_").removeprefix("r_") for s in segments}
    given: dict[str, float] = {}
    for k, v in table.items():
        if k not in names:
            raise ParameterError(f"mass_fractions.{k}", v, "a segment: "
                                 + ", ".join(sorted(names)), where)
        given[k] = _number(table, k, where, 1e-4, 0.9, "")
    fixed = sum(v * (2 if any(s.name == f"l_{k}" for s in segments) else 1)
                for k, v in given.items())
    rest = sum(s.mass_fraction for s in segments
               if s.name.removeprefix("l_").removeprefix("r_") not in given)
    if fixed >= 1.0 or rest <= 0:
        raise ParameterError("mass_fractions", fixed, "fractions summing to under 1", where)
    scale = (1.0 - fixed) / rest
    return tuple(replace(s, mass_fraction=given.get(s.name.removeprefix("l_").removeprefix("r_"),
                                                    s.mass_fraction * scale))
                 for s in segments)


def _with_lengths(body: Character, table, where: str) -> Character:
    if not isinstance(table, dict):
        raise InputError(f"{where}: segments: must be a table of thigh, shank, foot lengths (m)")
    unknown = sorted(set(table) - {"thigh", "shank", "foot"})
    if unknown:
        raise ParameterError(f"segments.{unknown[0]}", table[unknown[0]],
                             "one of thigh, shank, foot", where)
    p = body.rest_positions.copy()
    ix = body.joint
    for side in ("l", "r"):
        hip, knee, ankle, toe = (ix(f"{side}_{n}") for n in ("hip", "knee", "ankle", "toe"))
        thigh = _number(table, "thigh", where, 0.05, 2.0, "m")
        shank = _number(table, "shank", where, 0.05, 2.0, "m")
        foot = _number(table, "foot", where, 0.03, 0.6, "m")
        t = thigh if thigh is not None else p[hip, 1] - p[knee, 1]
        s = shank if shank is not None else p[knee, 1] - p[ankle, 1]
        ah = p[ankle, 1]
        if foot is not None:
            p[toe, 0] = foot * (1 - ANKLE_SHARE)
        lift = (t + s + ah) - p[hip, 1]
        p[knee, 1], p[hip, 1] = ah + s, ah + s + t
    legs = np.array([n.split("_", 1)[-1] in ("hip", "knee", "ankle", "toe") for n in JOINTS])
    p[~legs, 1] += lift
    height = float(p[ix("head"), 1])
    return Character(name=body.name, height=height, mass=body.mass, rest_positions=p,
                     segments=body.segments)


def _from_full(d: dict, where: str) -> Character:
    if "joint_names" in d:
        _joint_names(d["joint_names"], where)
    try:
        body = Character.from_dict(d)
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"{where}: not a body (missing or malformed {e}); allowed: the keys "
                         "of runner_usd.bodies or Character.to_dict") from None
    if not np.all(np.isfinite(body.rest_positions)) or body.mass <= 0 or body.height <= 0:
        raise ParameterError("joints", "non-finite or non-positive", "finite positions, "
                             "positive height and mass", where)
    total = sum(s.mass_fraction for s in body.segments)
    if abs(total - 1.0) > 1e-6:
        raise ParameterError("segments.mass_fraction", total, "fractions summing to 1", where)
    return body


def load_body(path) -> Character:
    """A body file (``.toml`` or ``.json``), see the module docstring."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such body file; allowed: a preset ("
                         + ", ".join(PRESETS) + ") or an existing .toml or .json file")
    text = p.read_text(encoding="utf-8")
    if p.suffix == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise InputError(f"{p}: line {e.lineno} column {e.colno}: {e.msg}") from None
    elif p.suffix == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise InputError(f"{p}: {e}") from None
    else:
        raise InputError(f"{p}: unknown body file type; allowed: .toml or .json")
    return from_data(data, str(p), default_name=p.stem.removesuffix(".body"))


def resolve(character, where: str = "", base: Path | None = None) -> Character:
    """The body a ``--character`` value (or a batch key) names.

    Parameters
    ----------
    character : None, str, mapping or Character
        None: the default adult; a preset name; a path to a body file (relative to ``base``
        if given); a body table; a Character (returned as is).
    """
    if character is None:
        return default_character()
    if isinstance(character, Character):
        return character
    if isinstance(character, dict):
        return from_data(character, where)
    if isinstance(character, str):
        if character in _PRESET_ARGS:
            return _build(character)
        p = Path(character)
        if base is not None and not p.is_absolute():
            p = Path(base) / p
        if p.suffix in (".usd", ".usda", ".usdc"):  # a rig: its proportions (needs usd-core,
            # deferred: usd-core (pxr), loaded on first use
            from .usd.retarget import rig_body  # imported only for a USD file)

            if not p.is_file():
                raise InputError(f"{p}: no such rig file")
            return from_data(rig_body(p), str(p))
        if p.suffix in (".toml", ".json") or p.exists():
            return load_body(p)
        return preset(character, where)
    raise ParameterError("character", character, "a preset name, a body file or a table", where)


def describe(body: Character) -> dict:
    """A short summary for reports: name, hash, height, mass, leg (hip–ankle) and spring l."""
    return {"name": body.name, "hash": body.content_hash(), "height": round(body.height, 4),
            "mass": round(body.mass, 3), "leg_length": round(body.leg_length, 4),
            "spring_length": round(SPRING_RATIO * body.leg_length, 4)}
