"""The character: the 11 joints of the paper's Figure 1 plus end joints, with human proportions.

Axes follow the project convention: x forward (running direction), y up, z lateral (+z is the
runner's right, so that x, y, z is right-handed). Lengths in metres, masses in kilograms.

The 11 joints of Figure 1 are named as a rigger expects (these names are the joints' roles,
:mod:`runner_usd.roles`; a character may call its joints otherwise, ``joint_names``)::

    pelvis ─ spine ─ neck ─ (head)                 trunk, neck
           │       ├ l_shoulder ─ l_elbow ─ (l_wrist)
           │       └ r_shoulder ─ r_elbow ─ (r_wrist)
           ├ l_hip ─ l_knee ─ (l_ankle ─ l_toe)
           └ r_hip ─ r_knee ─ (r_ankle ─ r_toe)

Joints in parentheses are *end joints*: they carry no degree of freedom of the model, but make
the hands, head top, ankles and toes readable (contacts can be pinned and retargeted in a DCC).
The ankle is the hopper's FOOT point; the toe lies on the ground when the foot is flat.

Proportions, segment masses, centre-of-mass positions and radii of gyration come from
D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed. (Wiley 2009),
Fig. 4.1 (segment lengths as fractions of height H, after Drillis & Contini) and Table 4.1
(segment mass / total mass, centre of mass and radius of gyration as fractions of segment length,
after Dempster 1955). Where the table lumps segments (forearm and hand) we use its lumped row.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace

import numpy as np

from . import roles
from .roles import PARENT_ROLE, ROLES

__all__ = ["Segment", "Character", "human", "default_character", "JOINTS", "PARENTS",
           "SPRING_RATIO", "ANKLE_SHARE", "HIP_HEIGHT"]

# Hopper spring rest length l / anatomical leg (thigh + shank). With l equal to the leg, eq 5
# makes the knee straighten completely at every touchdown and takeoff, where its angular
# velocity is infinite (dθ/dt ∝ 1/√(l − d)). At 0.985 the knee keeps about 20° of flexion at
# contact, as runners' knees do (Novacheck, Gait & Posture 7, 1998).
SPRING_RATIO = 0.985
# The hip joints' height as a share of stature (Winter Fig. 4.1).
HIP_HEIGHT = 0.530  # 1
# The ankle's place along the foot, heel to toe tip, as a share of its length (Winter Fig. 4.1).
ANKLE_SHARE = 0.25  # 1

# The default joint names are the roles (runner_usd.roles), in role order.
JOINTS: tuple[str, ...] = ROLES
_P = {n: roles.index(n) for n in ROLES}
PARENTS: tuple[int, ...] = tuple(-1 if r == "pelvis" else _P[PARENT_ROLE[r]] for r in ROLES)
# The 11 joints of Figure 1 (the ones the model drives).
MODEL_JOINTS: tuple[str, ...] = (
    "pelvis", "spine", "neck", "l_shoulder", "l_elbow", "r_shoulder", "r_elbow",
    "l_hip", "l_knee", "r_hip", "r_knee",
)


@dataclass(frozen=True)
class Segment:
    """A rigid body segment between two joints, one mass point of eq 10.

    Attributes
    ----------
    name : str
    proximal, distal : int
        Joint indices; the segment's centre of mass lies on the line between them.
    mass_fraction : float
        Segment mass / body mass (Winter Table 4.1).
    com_fraction : float
        Centre of mass position from the proximal joint, as a fraction of segment length.
    gyration : float
        Radius of gyration about the centre of mass, as a fraction of segment length.
    """

    name: str
    proximal: int
    distal: int
    mass_fraction: float
    com_fraction: float
    gyration: float


# Winter (2009) Table 4.1: mass fraction, COM from proximal, radius of gyration about COM.
# The trunk's radius of gyration is not tabulated alone; the "trunk-head-neck" row's 0.503 is used.
SEGMENTS: tuple[Segment, ...] = (
    Segment("trunk", _P["spine"], _P["neck"], 0.497, 0.50, 0.503),
    Segment("head", _P["neck"], _P["head"], 0.081, 0.55, 0.495),
    Segment("l_upper_arm", _P["l_shoulder"], _P["l_elbow"], 0.028, 0.436, 0.322),
    Segment("l_forearm", _P["l_elbow"], _P["l_wrist"], 0.022, 0.682, 0.468),
    Segment("r_upper_arm", _P["r_shoulder"], _P["r_elbow"], 0.028, 0.436, 0.322),
    Segment("r_forearm", _P["r_elbow"], _P["r_wrist"], 0.022, 0.682, 0.468),
    Segment("l_thigh", _P["l_hip"], _P["l_knee"], 0.100, 0.433, 0.323),
    Segment("l_shank", _P["l_knee"], _P["l_ankle"], 0.0465, 0.433, 0.302),
    Segment("l_foot", _P["l_ankle"], _P["l_toe"], 0.0145, 0.50, 0.475),
    Segment("r_thigh", _P["r_hip"], _P["r_knee"], 0.100, 0.433, 0.323),
    Segment("r_shank", _P["r_knee"], _P["r_ankle"], 0.0465, 0.433, 0.302),
    Segment("r_foot", _P["r_ankle"], _P["r_toe"], 0.0145, 0.50, 0.475),
)


def _rest_positions(height: float, leg_scale: float = 1.0) -> np.ndarray:
    """World rest pose (standing, arms down), (J, 3) float64 metres, from Winter Fig. 4.1.

    ``leg_scale`` lengthens (> 1) or shortens the legs (feet included) against the rest of the
    body, keeping the head's top at ``height``.
    """
    k = float(leg_scale)
    H = height / (1.0 + HIP_HEIGHT * (k - 1.0))  # the Winter body whose legs are then scaled
    p = _winter_positions(H)
    legs = np.array([n.split("_", 1)[-1] in ("hip", "knee", "ankle", "toe") for n in JOINTS])
    lift = (k - 1.0) * HIP_HEIGHT * H
    p[~legs, 1] += lift
    p[legs, :2] *= k  # lengths and heights; the hips' lateral spacing is the pelvis's
    return p


def _winter_positions(H: float) -> np.ndarray:
    hip_y, knee_y, ankle_y = HIP_HEIGHT * H, 0.285 * H, 0.039 * H
    shoulder_y, elbow_y, wrist_y = 0.818 * H, 0.632 * H, 0.486 * H  # upper arm .186H, forearm .146H
    half_shoulder = 0.259 * H / 2  # shoulder width 0.259H
    half_hip = 0.05 * H  # hip joint centres (narrower than the 0.191H trochanter width)
    toe_x = 0.152 * H * (1 - ANKLE_SHARE)  # foot length 0.152H
    side = {"l": -1.0, "r": 1.0}  # +z is the runner's right
    pos = {
        "pelvis": (0, hip_y, 0),
        "spine": (0, hip_y + 0.03 * H, 0),
        "neck": (0, 0.840 * H, 0),
        "head": (0, 1.0 * H, 0),
    }
    for s, sz in side.items():
        pos[f"{s}_shoulder"] = (0, shoulder_y, sz * half_shoulder)
        pos[f"{s}_elbow"] = (0, elbow_y, sz * half_shoulder)
        pos[f"{s}_wrist"] = (0, wrist_y, sz * half_shoulder)
        pos[f"{s}_hip"] = (0, hip_y, sz * half_hip)
        pos[f"{s}_knee"] = (0, knee_y, sz * half_hip)
        pos[f"{s}_ankle"] = (0, ankle_y, sz * half_hip)
        pos[f"{s}_toe"] = (toe_x, 0.0, sz * half_hip)
    return np.array([pos[n] for n in JOINTS], dtype=np.float64)


@dataclass(frozen=True)
class Character:
    """A skeleton with its mass distribution.

    Attributes
    ----------
    name : str
    height : float
        Standing height, m.
    mass : float
        Body mass, kg.
    rest_positions : (J, 3) float64
        World joint positions in the rest pose (standing, arms down), m. Joint frames are aligned
        with the world at rest, so the bind/rest rotations are identities.
    joint_names : tuple of str, length J
        What the joints are called (default: their roles). Joint j plays role
        ``runner_usd.roles.ROLES[j]``; the model finds joints by role (:meth:`joint`), so other
        names change what files call the joints, not the motion.
    """

    name: str
    height: float
    mass: float
    rest_positions: np.ndarray
    segments: tuple = SEGMENTS
    joint_names: tuple = JOINTS

    parents = PARENTS

    @property
    def num_joints(self) -> int:
        return len(JOINTS)

    def to_dict(self) -> dict:
        """The body as plain JSON data: name, height (m), mass (kg), rest joint positions (m)
        by joint name, the segment table (mass fraction, centre of mass and radius of gyration
        as fractions of segment length) and, when the joints are not called by their roles,
        ``joint_names`` (role -> name). :meth:`from_dict` inverts it exactly."""
        names = self.joint_names
        d = {
            "name": self.name, "height": float(self.height), "mass": float(self.mass),
            "joints": {n: [float(v) for v in self.rest_positions[i]]
                       for i, n in enumerate(names)},
            "segments": [{"name": g.name, "proximal": names[g.proximal],
                          "distal": names[g.distal], "mass_fraction": float(g.mass_fraction),
                          "com": float(g.com_fraction), "gyration": float(g.gyration)}
                         for g in self.segments],
        }
        if names != JOINTS:
            d["joint_names"] = dict(zip(ROLES, names, strict=True))
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Character:
        """The body of :meth:`to_dict` (no checks: :func:`runner_usd.bodies.from_data` checks)."""
        names = tuple(d["joint_names"][r] for r in ROLES) if "joint_names" in d else JOINTS
        at = {n: i for i, n in enumerate(names)}
        pos = np.array([d["joints"][n] for n in names], dtype=np.float64)
        segs = tuple(Segment(g["name"], at[g["proximal"]], at[g["distal"]],
                             float(g["mass_fraction"]), float(g["com"]), float(g["gyration"]))
                     for g in d["segments"])
        return cls(name=str(d["name"]), height=float(d["height"]), mass=float(d["mass"]),
                   rest_positions=pos, segments=segs, joint_names=names)

    def to_json(self) -> str:
        """:meth:`to_dict` as canonical JSON (sorted keys, shortest float repr): the bytes that
        gene assets store and :meth:`content_hash` hashes."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def content_hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the body without its name: equal bodies, equal
        hash, whatever they are called."""
        d = self.to_dict()
        d.pop("name")
        text = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def renamed(self, name: str) -> Character:
        return replace(self, name=name)

    def __eq__(self, other) -> bool:
        return isinstance(other, Character) and self.to_json() == other.to_json()

    def __hash__(self) -> int:
        return hash(self.to_json())

    def joint(self, role: str) -> int:
        """The index of the joint that plays ``role`` (a name of :data:`runner_usd.roles.ROLES`)."""
        return _P[role]

    def index(self, name: str) -> int:
        """The index of the joint called ``name`` in this character."""
        return self.joint_names.index(name)

    @property
    def roles(self) -> dict[str, str]:
        """Role -> this character's joint name."""
        return dict(zip(ROLES, self.joint_names, strict=True))

    def with_joint_names(self, names) -> Character:
        """The same body with its joints called ``names`` (a role -> name mapping, or one name
        per role in role order); the motion it runs is the same."""
        if isinstance(names, dict):
            names = tuple(names.get(r, r) for r in ROLES)
        why = roles.check_names(names)
        if why:
            raise ValueError(why)
        return replace(self, joint_names=tuple(names))

    @property
    def local_offsets(self) -> np.ndarray:
        """Rest translation of each joint from its parent, (J, 3) float64 m (root: world)."""
        p = self.rest_positions
        out = p.copy()
        par = np.array(self.parents)
        out[1:] = p[1:] - p[par[1:]]
        return out

    def _length(self, a: str, b: str) -> float:
        return float(np.linalg.norm(self.rest_positions[_P[a]] - self.rest_positions[_P[b]]))

    @property
    def thigh(self) -> float:
        """Hip-to-knee length, m."""
        return self._length("l_hip", "l_knee")

    @property
    def shank(self) -> float:
        """Knee-to-ankle length, m."""
        return self._length("l_knee", "l_ankle")

    @property
    def leg_length(self) -> float:
        """Hip-to-ankle length of the straight leg (the hopper's l), m."""
        return self.thigh + self.shank

    @property
    def ankle_height(self) -> float:
        """Height of the ankle above the ground when the foot is flat, m."""
        return float(self.rest_positions[_P["l_ankle"], 1])

    @property
    def hip_half_width(self) -> float:
        """Lateral distance of each hip joint (and foot) from the mid-plane, m."""
        return float(abs(self.rest_positions[_P["l_hip"], 2]))

    @property
    def spring_length(self) -> float:
        """The hopper's rest length l for this body (the leg-length gene's default), m."""
        return SPRING_RATIO * self.leg_length

    def scaled_to_leg(self, leg_length) -> np.ndarray:
        """Uniform scale factors that give the spring rest length(s) l asked for.

        Parameters
        ----------
        leg_length : float or (B,) array
            The leg-length gene l, m.

        Returns
        -------
        float or (B,) float64
        """
        return np.asarray(leg_length, dtype=np.float64) / self.spring_length

    def segment_arrays(self) -> dict[str, np.ndarray]:
        """The segment table as (S,) arrays: proximal, distal, mass_fraction, com, gyration."""
        s = self.segments
        return {
            "proximal": np.array([x.proximal for x in s]),
            "distal": np.array([x.distal for x in s]),
            "mass_fraction": np.array([x.mass_fraction for x in s]),
            "com": np.array([x.com_fraction for x in s]),
            "gyration": np.array([x.gyration for x in s]),
        }

    def segment_com(self, joint_positions: np.ndarray) -> np.ndarray:
        """Segment centres of mass for posed joints.

        Parameters
        ----------
        joint_positions : (..., J, 3) float64, m

        Returns
        -------
        (..., S, 3) float64, m
        """
        a = self.segment_arrays()
        p0 = joint_positions[..., a["proximal"], :]
        p1 = joint_positions[..., a["distal"], :]
        return p0 + (p1 - p0) * a["com"][:, None]

    def _once(self, key, compute):
        """A value derived from this character, computed on first use: a character is frozen,
        and the model asks for its inertias on every call."""
        memo = self.__dict__.setdefault("_derived", {})  # beside the fields, not one of them
        if key not in memo:
            memo[key] = compute()
        return memo[key]

    def inertia_about(self, joint: str, axis: int) -> float:
        """Moment of inertia of everything distal to the joint of role ``joint`` about an axis
        through it, at rest.

        Used as I_i in E_r (eq 14). Point masses at the segment centres plus each segment's own
        inertia m·(ρ·L)² (parallel-axis theorem), for this character's mass.

        Parameters
        ----------
        joint : str
            A role (:data:`runner_usd.roles.ROLES`).
        axis : int
            0, 1 or 2 for the world x, y or z axis through the joint.

        Returns
        -------
        float, kg·m²
        """
        return self._once(("inertia_about", joint, axis), lambda: self._inertia(joint, axis))

    def _inertia(self, joint: str, axis: int) -> float:
        j = _P[joint]
        desc = self._descendants(j)
        a = self.segment_arrays()
        com = self.segment_com(self.rest_positions)
        total = 0.0
        for k in range(len(self.segments)):
            if a["proximal"][k] not in desc:
                continue
            m = a["mass_fraction"][k] * self.mass
            seg_len = np.linalg.norm(self.rest_positions[a["distal"][k]]
                                     - self.rest_positions[a["proximal"][k]])
            r = com[k] - self.rest_positions[j]
            perp2 = float(np.sum(np.delete(r, axis) ** 2))
            total += m * ((a["gyration"][k] * seg_len) ** 2 + perp2)
        return total

    def swing_inertia(self) -> tuple[float, float]:
        """The leg's moment of inertia about the hip (sagittal axis) as the knee folds:
        I(θ_k) = A + B·cos θ_k, θ_k the knee flexion (0 straight).

        The shank and foot are taken as one body whose centre of mass lies on the shank's line
        at its rest distance from the knee (the foot's small forward offset is left out).

        Returns
        -------
        A, B : float, kg·m²
        """
        return self._once("swing_inertia", self._swing_inertia)

    def _swing_inertia(self) -> tuple[float, float]:
        P = self.rest_positions
        a = self.segment_arrays()
        com = self.segment_com(P)
        seg = {s.name: k for k, s in enumerate(self.segments)}

        def own(k):  # mass and inertia about its own centre, kg and kg·m²
            m = a["mass_fraction"][k] * self.mass
            L = np.linalg.norm(P[a["distal"][k]] - P[a["proximal"][k]])
            return m, m * (a["gyration"][k] * L) ** 2

        hip, knee = P[_P["l_hip"]], P[_P["l_knee"]]
        m_t, i_t = own(seg["l_thigh"])
        i_t += m_t * float(np.sum((com[seg["l_thigh"]] - hip)[:2] ** 2))
        parts = [seg["l_shank"], seg["l_foot"]]
        m = np.array([own(k)[0] for k in parts])
        r = np.array([(com[k] - knee)[:2] for k in parts])
        c = (m[:, None] * r).sum(axis=0) / m.sum()
        i_own = sum(own(k)[1] for k in parts) + float(np.sum(m * np.sum((r - c) ** 2, axis=1)))
        t, dc = float(np.linalg.norm((knee - hip)[:2])), float(np.linalg.norm(c))
        return i_t + i_own + m.sum() * (t * t + dc * dc), 2.0 * m.sum() * t * dc

    def _descendants(self, j: int) -> set[int]:
        out = {j}
        for i, p in enumerate(self.parents):  # parents precede children in JOINTS
            if p in out:
                out.add(i)
        return out


def human(height: float = 1.75, mass: float = 70.0, name: str = "human",
          leg_scale: float = 1.0, segments: tuple = SEGMENTS) -> Character:
    """A human of the given height (m) and mass (kg), proportions from Winter (2009).

    ``leg_scale`` scales the legs against the rest of the body (1: Winter's adult);
    ``segments`` replaces the segment table (mass fractions must sum to 1).
    """
    return Character(name=name, height=float(height), mass=float(mass),
                     rest_positions=_rest_positions(float(height), leg_scale),
                     segments=tuple(segments))


def default_character() -> Character:
    """The default runner ("adult"): 1.75 m, 70 kg, leg (hip to ankle) 0.859 m, spring
    l = 0.846 m."""
    return human(name="adult")
