"""Joint roles: what each joint of a runner does, whatever a skeleton calls it.

The model reads joints by role (:meth:`runner_usd.character.Character.joint`), never by a
skeleton's literal joint names, so a character whose joints are called ``thigh_l`` or
``LeftUpLeg`` runs through the same code. A role's name is also our default joint name. The
order of :data:`ROLES` is the order of the character's joints (parents before children)::

    pelvis ─ spine ─ neck ─ head
           │       ├ l_shoulder ─ l_elbow ─ l_wrist
           │       └ r_shoulder ─ r_elbow ─ r_wrist
           ├ l_hip ─ l_knee ─ l_ankle ─ l_toe
           └ r_hip ─ r_knee ─ r_ankle ─ r_toe

Retargeting onto a studio's rig (:mod:`runner_usd.usd.bonemap`) requires the pelvis and both
hips, knees and ankles; the spine chain, neck and head, the arms and the toes are optional.
"""

from __future__ import annotations

import re

__all__ = ["ROLES", "REQUIRED", "OPTIONAL", "PARENT_ROLE", "index", "of", "check_names"]

ROLES: tuple[str, ...] = (
    "pelvis", "spine", "neck", "head",
    "l_shoulder", "l_elbow", "l_wrist",
    "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "l_toe",
    "r_hip", "r_knee", "r_ankle", "r_toe",
)
REQUIRED: tuple[str, ...] = ("pelvis", "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle",
                             "r_ankle")
OPTIONAL: tuple[str, ...] = tuple(r for r in ROLES if r not in REQUIRED)
# A role's joint lies below the joint of this role.
PARENT_ROLE: dict[str, str] = {
    "spine": "pelvis", "neck": "spine", "head": "neck",
    "l_shoulder": "spine", "l_elbow": "l_shoulder", "l_wrist": "l_elbow",
    "r_shoulder": "spine", "r_elbow": "r_shoulder", "r_wrist": "r_elbow",
    "l_hip": "pelvis", "l_knee": "l_hip", "l_ankle": "l_knee", "l_toe": "l_ankle",
    "r_hip": "pelvis", "r_knee": "r_hip", "r_ankle": "r_knee", "r_toe": "r_ankle",
}
_INDEX = {r: i for i, r in enumerate(ROLES)}
# A joint name as USD accepts it in a Skeleton's joint paths (an SdfPath prim name).
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def index(role: str) -> int:
    """The place of ``role`` in :data:`ROLES` (and in every character's joints)."""
    return _INDEX[role]


def of(side: str, part: str) -> str:
    """The role of a limb joint: ``of("l", "knee") == "l_knee"``."""
    return f"{side}_{part}"


def check_names(names, where: str = "joint_names") -> str | None:
    """Why ``names`` cannot name a character's joints (one per role, in role order, unique,
    valid USD identifiers), or None when they can."""
    names = tuple(names)
    if len(names) != len(ROLES):
        return f"{where}: {len(names)} names for {len(ROLES)} roles; allowed: one per role"
    for role, n in zip(ROLES, names, strict=True):
        if not isinstance(n, str) or not _IDENTIFIER.match(n):
            return (f"{where}: {role} = {n!r}: not a USD identifier; allowed: letters, digits "
                    "and _, not starting with a digit")
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        return f"{where}: {dup!r} names two roles; allowed: one name per joint"
    return None
