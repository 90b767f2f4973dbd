"""Bone maps: which joint of a studio's rig plays which role of our runner.

A bone map is a JSON object ``{"role": "joint name", ...}`` (a file a studio can version and
edit). Roles are those of :mod:`runner_usd.roles` (our default joint names): the pelvis, both
hips, knees and ankles are required; the spine chain, neck and head, the arms and the toes are
optional. :func:`auto_map`
maps a rig by joint names for the common conventions — our own, Unreal's Mannequin, Mixamo as
exported to USD (``mixamorig:`` prefixes), Blender Rigify's deform bones (``DEF-``) and Maya
HumanIK — and reports what it mapped, what it could not, and where two names compete.
:func:`check` refuses a bad map with one line: an unknown joint, a joint given two roles, a
missing required role, or a joint that is not below the joint of its parent role.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import InputError
from ..files import write_json
from ..roles import PARENT_ROLE, REQUIRED, ROLES

__all__ = ["ROLES", "REQUIRED", "PARENT_ROLE", "auto_map", "check", "load", "save"]

# role -> candidate names (lower case, namespace stripped), by convention: ours, Unreal
# Mannequin, Mixamo / HumanIK (the same names), Rigify deform bones.
_SIDE = {"l": ("left", "l", "L"), "r": ("right", "r", "R")}


def _candidates(role: str) -> list[str]:
    side, _, base = role.partition("_") if role[:2] in ("l_", "r_") else ("", "", role)
    if not side:
        return {
            "pelvis": ["pelvis", "hips", "def-spine", "def-pelvis"],
            "spine": ["spine", "spine_02", "spine_01", "spine1", "def-spine.002", "def-spine.001"],
            "neck": ["neck", "neck_01", "neck1", "def-spine.004", "def-neck"],
            "head": ["head", "def-spine.006", "def-head"],
        }[role]
    word = "left" if side == "l" else "right"
    s = side
    return {
        "shoulder": [f"{s}_shoulder", f"upperarm_{s}", f"{word}arm", f"def-upper_arm.{s}"],
        "elbow": [f"{s}_elbow", f"lowerarm_{s}", f"{word}forearm", f"def-forearm.{s}"],
        "wrist": [f"{s}_wrist", f"hand_{s}", f"{word}hand", f"def-hand.{s}"],
        "hip": [f"{s}_hip", f"thigh_{s}", f"{word}upleg", f"def-thigh.{s}"],
        "knee": [f"{s}_knee", f"calf_{s}", f"{word}leg", f"def-shin.{s}"],
        "ankle": [f"{s}_ankle", f"foot_{s}", f"{word}foot", f"def-foot.{s}"],
        "toe": [f"{s}_toe", f"ball_{s}", f"{word}toebase", f"def-toe.{s}"],
    }[base]


def _key(name: str) -> str:
    """A name as compared: lower case, the namespace gone, ``-`` and ``.`` as ``_`` (USD's
    exporters make "mixamorig:LeftUpLeg" "mixamorig_LeftUpLeg", "DEF-thigh.L" "DEF_thigh_L")."""
    n = name.rsplit(":", 1)[-1].lower().replace("-", "_").replace(".", "_")
    return n.removeprefix("mixamorig_")


def auto_map(joint_names) -> tuple[dict[str, str], dict]:
    """Map roles to a rig's joints by name.

    Parameters
    ----------
    joint_names : sequence of str
        The rig's joint names (last path elements).

    Returns
    -------
    mapping : dict role -> joint name
    report : dict
        ``mapped`` (role -> joint), ``unmapped`` (roles without a joint), ``ambiguous``
        (role -> the competing joints; the first candidate in convention order is taken).
    """
    by_key: dict[str, list[str]] = {}
    for n in joint_names:
        by_key.setdefault(_key(n), []).append(n)
    mapping, ambiguous = {}, {}
    for role in ROLES:
        found = [n for c in _candidates(role) for n in by_key.get(_key(c), [])]
        if found:
            mapping[role] = found[0]
            if len(set(found)) > 1:
                ambiguous[role] = found
    return mapping, {"mapped": dict(mapping),
                     "unmapped": [r for r in ROLES if r not in mapping],
                     "ambiguous": ambiguous}


def check(mapping: dict, joint_names, parents, where: str = "bone map") -> dict[str, int]:
    """A map checked against a rig; role -> joint index.

    Raises
    ------
    InputError
        One line: an unknown role or joint, a joint given two roles, a missing required role,
        or a joint that is not below the joint of its parent role.
    """
    if not isinstance(mapping, dict):
        raise InputError(f"{where}: a bone map is a JSON object of role: joint name")
    index = {n: i for i, n in enumerate(joint_names)}
    out, seen = {}, {}
    for role, joint in mapping.items():
        if role not in ROLES:
            raise InputError(f"{where}: {role!r}: unknown role; allowed: " + ", ".join(ROLES))
        if not isinstance(joint, str) or joint not in index:
            raise InputError(f"{where}: {role} = {joint!r}: no such joint in the rig; allowed: "
                             "one of its joint names")
        if joint in seen:
            raise InputError(f"{where}: {joint!r} is mapped twice ({seen[joint]} and {role}); "
                             "allowed: one role per joint")
        seen[joint] = role
        out[role] = index[joint]
    missing = [r for r in REQUIRED if r not in out]
    if missing:
        raise InputError(f"{where}: required role {missing[0]} is not mapped; required: "
                         + ", ".join(REQUIRED))
    for role, j in out.items():
        up = PARENT_ROLE.get(role)
        while up is not None and up not in out:  # skip unmapped optional roles
            up = PARENT_ROLE.get(up)
        if up is None:
            continue
        a, k = out[up], int(parents[j])
        while k >= 0 and k != a:
            k = int(parents[k])
        if k != a:
            raise InputError(f"{where}: {role} = {mapping[role]!r} is not below {up} = "
                             f"{mapping[up]!r} in the rig; allowed: a descendant of it")
    return out


def load(path) -> dict[str, str]:
    """A bone map file (JSON)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: no such bone map") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{p}: line {e.lineno} column {e.colno}: {e.msg}") from None
    return data


def save(path, mapping: dict[str, str]) -> Path:
    """Write a bone map as sorted, indented JSON, atomically."""
    return write_json(path, {r: mapping[r] for r in ROLES if r in mapping})
