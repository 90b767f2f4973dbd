"""The review scene: a capsule figure, a marked ground, lights and a following camera.

Built once per clip; per frame only node poses change (:meth:`ReviewScene.pose`). Every pose of
every frame is computed up front from the clip's joint world transforms, batched in numpy:
one capsule per bone (parent joint → child joint), placed at the bone's midpoint and aligned
with it (a capsule is symmetric about its axis, so the joints' own orientation conventions do not
matter and any UsdSkel rig works).

Conventions (those of :class:`~runner_usd.review.clip.Clip`): metres, y up. The runner's heading
is the direction of the root's horizontal travel (x when it does not travel). Left limbs are
blue, right limbs orange, the mid-line grey, so crossing legs read in a side view.

pyrender is imported lazily, after :func:`runner_usd.review.gl.select`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from . import gl
from .clip import Clip

__all__ = ["Bone", "bones", "ReviewScene", "CAMERAS", "cycle_frames", "COLORS"]

CAMERAS = ("side", "three-quarter")
# Base colours, linear RGB.
COLORS = {-1: (0.10, 0.28, 0.80), 1: (0.85, 0.30, 0.08), 0: (0.72, 0.72, 0.70)}
_BG = (0.80, 0.84, 0.88)  # background (sky), linear
_SKIN = (0.62, 0.55, 0.50)  # a skinned mesh's colour, linear
_YFOV = math.radians(30.0)  # camera vertical field of view
_GROUND_TILE = 60.0  # m, ground mesh length; moved in whole 10 m steps to follow the runner
_GROUND_WIDTH = (-12.0, 8.0)  # m, lateral extent (camera side is +)
_KEY = 1.8  # key light, lux (pyrender units)
_SPOT = 55.0  # shadow-casting spot light, candela (about 5 m above the runner)
# Soft shadows: the spot's shadow map filtered over a disk this wide seen from the light (the
# renderer's mesh.frag), so the shadow's edge is a penumbra at the cost of one shadow-map pass;
# for the hips' shadow, about the penumbra of a light 0.4 figure heights across.
SOFT_SHADOW_RADIUS = 0.010  # rad
_AMBIENT = (0.22, 0.22, 0.24)


@dataclass(frozen=True)
class Bone:
    """One capsule of the figure.

    Attributes
    ----------
    parent, child : int
        Joint indices of its ends.
    radius : float
        m.
    length : float
        Median joint-to-joint distance over the clip, m.
    side : int
        -1 left, +1 right, 0 mid-line.
    """

    parent: int
    child: int
    radius: float
    length: float
    side: int


# Radius as a fraction of figure height, by a word in the child joint's name (first match).
_RADII = (("head", 0.060), ("neck", 0.070), ("chest", 0.070), ("spine", 0.065),
          ("hip", 0.050), ("thigh", 0.042), ("upleg", 0.042), ("knee", 0.042),
          ("shoulder", 0.034), ("ankle", 0.030), ("foot", 0.024), ("toe", 0.024),
          ("elbow", 0.030), ("wrist", 0.025), ("hand", 0.025), ("forearm", 0.025))


def figure_height(clip: Clip) -> float:
    """Median vertical extent of the joints over the clip, m (at least 0.1)."""
    y = clip.positions[..., 1]
    return float(max(np.median(y.max(1) - y.min(1)), 0.1))


def bones(clip: Clip) -> list[Bone]:
    """One bone per joint that has a parent.

    Returns
    -------
    list of Bone
    """
    H = figure_height(clip)
    pos = clip.positions
    out = []
    for c, p in enumerate(clip.parents):
        if p < 0:
            continue
        length = float(np.median(np.linalg.norm(pos[:, c] - pos[:, p], axis=-1)))
        name = (clip.joint_roles or clip.joint_names)[c].lower()
        frac = next((f for w, f in _RADII if w in name), 0.030)
        side = clip.side(c) or clip.side(int(p))
        # The bone from the trunk to a limb's first joint (hip, shoulder) belongs to the trunk.
        if clip.side(int(p)) == 0 and any(w in name for w in ("hip", "shoulder", "clav")):
            side = 0
        out.append(Bone(int(p), c, frac * H, length, side))
    return out


def _align_z(d: np.ndarray) -> np.ndarray:
    """Rotations taking +z to unit vectors d, (..., 3) → (..., 3, 3) (Rodrigues)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    c = z  # cos of the angle to +z
    k = 1.0 / np.maximum(1.0 + c, 1e-9)
    R = np.empty(d.shape[:-1] + (3, 3))
    # v = z × d = (-y, x, 0); R = I + [v]x + [v]x² / (1 + c)
    R[..., 0, 0] = 1 - x * x * k
    R[..., 0, 1] = -x * y * k
    R[..., 0, 2] = x
    R[..., 1, 0] = -x * y * k
    R[..., 1, 1] = 1 - y * y * k
    R[..., 1, 2] = y
    R[..., 2, 0] = -x
    R[..., 2, 1] = -y
    R[..., 2, 2] = 1 - (x * x + y * y) * k
    flip = c < -1 + 1e-9  # pointing down -z: rotate by pi about x
    R[flip] = np.diag([1.0, -1.0, -1.0])
    return R


def bone_poses(positions: np.ndarray, bone_list: list[Bone]) -> np.ndarray:
    """Capsule node poses for all frames.

    Parameters
    ----------
    positions : (F, J, 3) float64, m
    bone_list : list of Bone, length B

    Returns
    -------
    (F, B, 4, 4) float64, column-vector convention
    """
    par = np.array([b.parent for b in bone_list], dtype=np.int64)
    chi = np.array([b.child for b in bone_list], dtype=np.int64)
    a, b = positions[:, par], positions[:, chi]
    d = b - a
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    u = np.where(n > 1e-9, d / np.maximum(n, 1e-12), np.array([0.0, 1.0, 0.0]))
    out = np.zeros(a.shape[:2] + (4, 4))
    out[..., :3, :3] = _align_z(u)
    out[..., :3, 3] = 0.5 * (a + b)
    out[..., 3, 3] = 1.0
    return out


def heading(clip: Clip) -> np.ndarray:
    """Unit horizontal travel direction of the root, (3,); +x when it travels < 0.2 m."""
    r = clip.root_positions
    d = r[-1] - r[0]
    d[1] = 0.0
    n = float(np.linalg.norm(d))
    return d / n if n > 0.2 else np.array([1.0, 0.0, 0.0])


def _track(clip: Clip, f: np.ndarray) -> np.ndarray:
    """Where the camera aims along the heading per frame: a straight-line fit of the root's
    travel (a steady dolly, so the figure's own bob and sway stay visible), (F,) m."""
    s = clip.root_positions @ f
    t = clip.times
    if len(t) < 2 or np.ptp(t) == 0:
        return s.copy()
    A = np.stack([t, np.ones_like(t)], 1)
    coef, *_ = np.linalg.lstsq(A, s, rcond=None)
    return A @ coef


def _look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Camera poses (..., 4, 4) looking from eye to target (camera looks down its -z)."""
    fwd = target - eye
    fwd = fwd / np.linalg.norm(fwd, axis=-1, keepdims=True)
    right = np.cross(fwd, np.broadcast_to(np.asarray(up, float), fwd.shape))
    right = right / np.linalg.norm(right, axis=-1, keepdims=True)
    true_up = np.cross(right, fwd)
    m = np.zeros(eye.shape[:-1] + (4, 4))
    m[..., :3, 0], m[..., :3, 1], m[..., :3, 2] = right, true_up, -fwd
    m[..., :3, 3] = eye
    m[..., 3, 3] = 1.0
    return m


def _capsule(length: float, radius: float):
    # deferred: trimesh, loaded on first use
    import trimesh

    # Ends reach a little past the joints (by radius/2), so limbs join without gaps.
    return trimesh.creation.capsule(height=max(length - radius, 1e-3), radius=radius,
                                    count=[12, 12])


def _ground_mesh():
    """A ground tile with 1 m bands along x, a bright line each metre and a red one each 5 m."""
    # deferred: trimesh, loaded on first use
    import trimesh

    x0, x1 = -_GROUND_TILE / 2, _GROUND_TILE / 2
    z0, z1 = _GROUND_WIDTH
    verts, faces, cols = [], [], []

    def quad(xa, xb, za, zb, y, col):
        k = len(verts)
        verts.extend([(xa, y, za), (xb, y, za), (xb, y, zb), (xa, y, zb)])
        faces.extend([(k, k + 2, k + 1), (k, k + 3, k + 2)])  # facing +y
        cols.extend([col] * 4)

    for i, x in enumerate(np.arange(x0, x1, 1.0)):
        shade = (0.26, 0.27, 0.25) if i % 2 else (0.40, 0.41, 0.38)
        quad(x, x + 1.0, z0, z1, 0.0, shade)
    for x in np.arange(x0, x1 + 0.5, 1.0):
        major = int(round(x)) % 5 == 0
        w = 0.05 if major else 0.02
        col = (0.75, 0.05, 0.03) if major else (0.95, 0.95, 0.92)
        quad(x - w, x + w, z0, z1, 0.001, col)
    # a lane line along the run, so the ground reads in a three-quarter view
    quad(x0, x1, -0.02, 0.02, 0.002, (0.95, 0.95, 0.92))
    tm = trimesh.Trimesh(np.array(verts), np.array(faces), process=False)
    c = np.clip(np.array(cols) ** (1 / 2.2) * 255, 0, 255).astype(np.uint8)  # vertex colours sRGB
    tm.visual = trimesh.visual.ColorVisuals(tm, vertex_colors=np.c_[c, np.full(len(c), 255)])
    return tm


def cycle_frames(clip: Clip) -> int:
    """Length of one gait cycle in frames.

    From the file's ``customData["runner"]["period"]`` when present, else from the pose's own
    periodicity: the lag (≥ 4 frames) where the root-relative pose best repeats; the whole clip
    when it does not repeat within half of it.

    Returns
    -------
    int
    """
    F = clip.num_frames
    period = clip.meta.get("period")
    if period and F > 1:  # the file says: period (s) × time codes/s ÷ time codes per frame
        n = int(round(period * clip.fps / (clip.times[1] - clip.times[0])))
        if 2 <= n <= F:
            return n
    rel = clip.positions - clip.root_positions[:, None]
    scale = float(np.mean(np.var(rel, axis=0).sum(-1))) + 1e-12
    best, lag_best = np.inf, F
    for lag in range(4, F // 2 + 1):
        e = float(np.mean(np.sum((rel[lag:] - rel[:-lag]) ** 2, -1))) / scale
        if e < best - 1e-9:
            best, lag_best = e, lag
    return lag_best if best < 0.05 else F


class ReviewScene:
    """The pyrender scene for one clip; build once, then :meth:`pose` per frame.

    Parameters
    ----------
    clip : Clip
    camera : {"side", "three-quarter"}
    aspect : float
        Image width / height.
    follow : bool
        The camera dollies with the runner (default); False: it stays at the clip's middle,
        so the figure crosses the frame.
    soft_shadows : bool
        Soft shadows (default: the shadow map filtered over :data:`SOFT_SHADOW_RADIUS`) or hard
        ones (pyrender's own 3x3 filter); one shadow-casting light either way.

    Attributes
    ----------
    shadow_radius : float
        The soft-shadow filter's radius seen from the light, rad (0: hard shadows).
    """

    def __init__(self, clip: Clip, camera: str = "side", aspect: float = 16 / 9,
                 follow: bool = True, soft_shadows: bool = True):
        if camera not in CAMERAS:
            raise ParameterError("--camera", camera, ", ".join(CAMERAS))
        gl.select()
        # deferred: pyrender, loaded on first use
        import pyrender

        self.clip, self.camera_kind, self.follow = clip, camera, bool(follow)
        self.shadow_radius = SOFT_SHADOW_RADIUS if soft_shadows else 0.0
        self.bones = bones(clip)
        self.height = figure_height(clip)
        self.scene = pyrender.Scene(bg_color=(*_BG, 1.0), ambient_light=_AMBIENT)
        mats = {s: pyrender.MetallicRoughnessMaterial(baseColorFactor=(*c, 1.0), metallicFactor=0.0,
                                                      roughnessFactor=0.6)
                for s, c in COLORS.items()}
        self.bone_nodes = []
        for b in self.bones:
            mesh = pyrender.Mesh.from_trimesh(_capsule(b.length, b.radius), material=mats[b.side])
            self.bone_nodes.append(self.scene.add(mesh, name=f"bone_{b.child}"))
        # A rig's own skinned meshes, deformed as the file says, replace the mannequin.
        self.skin = list(getattr(clip, "meshes", []) or [])
        self.skin_nodes: list = [None] * len(self.skin)
        self._skin_material = pyrender.MetallicRoughnessMaterial(
            baseColorFactor=(*_SKIN, 1.0), metallicFactor=0.0, roughnessFactor=0.7)
        if self.skin:
            for node in self.bone_nodes:
                node.mesh.is_visible = False
        self.ground_node = self.scene.add(pyrender.Mesh.from_trimesh(_ground_mesh(), smooth=False),
                                          name="ground")
        cam = pyrender.PerspectiveCamera(yfov=_YFOV, aspectRatio=aspect, znear=0.05, zfar=200.0)
        self.camera_node = self.scene.add(cam, name="camera")
        key = pyrender.DirectionalLight(color=(1.0, 0.98, 0.95), intensity=_KEY)
        self.key_node = self.scene.add(key, name="key")
        spot = pyrender.SpotLight(color=(1.0, 1.0, 1.0), intensity=_SPOT,
                                  innerConeAngle=math.radians(15), outerConeAngle=math.radians(35))
        self.spot_node = self.scene.add(spot, name="shadow")
        self._precompute(aspect)

    def _precompute(self, aspect: float) -> None:
        clip, H = self.clip, self.height
        f = heading(clip)
        up = np.array([0.0, 1.0, 0.0])
        r = np.cross(f, up)  # the runner's right
        self.bone_poses = bone_poses(clip.positions, self.bones)
        s = _track(clip, f)
        if not self.follow:
            s = np.full_like(s, 0.5 * (s.min() + s.max()))
        root = clip.root_positions
        lateral = root @ r
        lat = np.full_like(s, float(np.median(lateral)))
        aim = s[:, None] * f + lat[:, None] * r + (0.48 * H) * up
        # Distance that fits 1.5 figure heights vertically (and the stride horizontally).
        d = max(0.75 * H / math.tan(_YFOV / 2), 1.2 / (math.tan(_YFOV / 2) * aspect))
        if self.camera_kind == "side":
            offset = d * r + 0.12 * d * up  # on the runner's right, a little above the hips
        else:
            az = math.radians(40)
            offset = d * (math.cos(az) * r + math.sin(az) * f) + 0.35 * d * up
        self.camera_poses = _look_at(aim + offset, aim)
        # Key light: from above, behind the camera's shoulder.
        key_dir = -(0.5 * r + 0.3 * f + 1.0 * up)
        self.key_pose = _look_at(np.zeros((1, 3)) - key_dir, np.zeros((1, 3)))[0]
        # Shadow light: above the runner, slightly toward the camera and ahead, following it.
        light_at = s[:, None] * f + lat[:, None] * r
        self.spot_poses = _look_at(light_at + 3.2 * H * up + 1.2 * H * r + 0.6 * H * f
                                   + 1e-3 * f, light_at + 0.3 * H * up)
        # Ground: its 1 m marks stay put in the world; the tile jumps by whole 10 m.
        step = np.round(s / 10.0) * 10.0
        g = np.zeros((len(s), 4, 4))
        g[:, :3, 0], g[:, :3, 1], g[:, :3, 2] = f, up, np.cross(f, up)
        g[:, :3, 3] = step[:, None] * f
        g[:, 3, 3] = 1.0
        self.ground_poses = g
        self.scene.set_pose(self.key_node, self.key_pose)

    @property
    def num_frames(self) -> int:
        return self.clip.num_frames

    def set_figure_visible(self, visible: bool) -> None:
        """Show or hide the figure (hidden: a clean plate of ground and shadow-free set)."""
        for node in self.bone_nodes:
            node.mesh.is_visible = bool(visible) and not self.skin
        self._skin_visible = bool(visible)
        for node in self.skin_nodes:
            if node is not None:
                node.mesh.is_visible = bool(visible)

    def _pose_skin(self, i: int) -> None:
        """Each skinned mesh at frame ``i``: a new mesh node (its points change every frame)."""
        # deferred: pyrender, trimesh, loaded on first use
        import pyrender
        import trimesh

        for k, m in enumerate(self.skin):
            if self.skin_nodes[k] is not None:
                self.scene.remove_node(self.skin_nodes[k])
            tm = trimesh.Trimesh(m["points"][i], m["faces"], process=False)
            mesh = pyrender.Mesh.from_trimesh(tm, material=self._skin_material, smooth=True)
            mesh.is_visible = getattr(self, "_skin_visible", True)
            self.skin_nodes[k] = self.scene.add(mesh, name=f"skin_{k}")

    def pose(self, i: int) -> None:
        """Move the figure, camera, shadow light and ground to frame ``i``."""
        sp = self.scene.set_pose
        for node, m in zip(self.bone_nodes, self.bone_poses[i], strict=True):
            sp(node, m)
        sp(self.camera_node, self.camera_poses[i])
        sp(self.spot_node, self.spot_poses[i])
        sp(self.ground_node, self.ground_poses[i])
        if self.skin:
            self._pose_skin(i)


def strobe_poses(clip: Clip, count: int = 8, travel: bool = False):
    """Successive poses of one cycle laid out side by side (the paper's Figures 6–9, 14–18).

    Parameters
    ----------
    clip : Clip
    count : int
        Poses over one cycle (:func:`cycle_frames`), evenly spaced in time.
    travel : bool
        Keep the real forward travel (poses may overlap); otherwise each pose is moved to a
        slot 0.65 figure heights after the previous one.

    Returns
    -------
    frames : (K,) int
        Frame indices shown.
    positions : (K, J, 3) float64
        Joint positions as laid out, m.
    """
    n = cycle_frames(clip)
    count = max(1, min(int(count), n))
    idx = np.unique(np.round(np.linspace(0, n, count, endpoint=False)).astype(int))
    idx = np.clip(idx, 0, clip.num_frames - 1)
    pos = clip.positions[idx].copy()
    f = heading(clip)
    if not travel:
        s = clip.root_positions[idx] @ f
        slot = 0.65 * figure_height(clip) * np.arange(len(idx))
        pos += (slot - s + s[0])[:, None, None] * f
    return idx, pos


def strobe_scene(clip: Clip, count: int = 8, travel: bool = False, height_px: int = 360):
    """A scene with K copies of the figure and an orthographic side camera that frames them all.

    Returns
    -------
    scene : pyrender.Scene
    size : (int, int)
        Image width, height in px (height ``height_px``).
    frames : (K,) int
        Frame indices shown.
    """
    gl.select()
    # deferred: pyrender, loaded on first use
    import pyrender

    idx, pos = strobe_poses(clip, count, travel)
    bl = bones(clip)
    H = figure_height(clip)
    poses = bone_poses(pos, bl)  # (K, B, 4, 4)
    scene = pyrender.Scene(bg_color=(*_BG, 1.0), ambient_light=_AMBIENT)
    for b_i, b in enumerate(bl):
        mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=(*COLORS[b.side], 1.0),
                                                 metallicFactor=0.0, roughnessFactor=0.6)
        mesh = pyrender.Mesh.from_trimesh(_capsule(b.length, b.radius), material=mat)
        for k in range(len(idx)):
            scene.add(mesh, pose=poses[k, b_i])
    f = heading(clip)
    up = np.array([0.0, 1.0, 0.0])
    r = np.cross(f, up)
    flat = pos.reshape(-1, 3)
    along = flat @ f
    lo, hi = float(along.min()) - 0.25 * H, float(along.max()) + 0.25 * H
    top = max(float(flat[:, 1].max()), H) + 0.15 * H
    bottom = -0.1 * H
    mid_s, mid_y = 0.5 * (lo + hi), 0.5 * (top + bottom)
    lat = float(np.median(flat @ r))
    ymag = 0.5 * (top - bottom)
    xmag = 0.5 * (hi - lo)
    width_px = int(round(height_px * xmag / ymag / 2)) * 2
    centre = mid_s * f + lat * r + mid_y * up
    cam = pyrender.OrthographicCamera(xmag=xmag, ymag=ymag, znear=0.05, zfar=100.0)
    scene.add(cam, pose=_look_at(centre + 10.0 * r + 0.5 * up, centre)[None][0])
    g = np.eye(4)
    g[:3, 0], g[:3, 1], g[:3, 2] = f, up, r
    g[:3, 3] = np.round(mid_s / 10.0) * 10.0 * f
    scene.add(pyrender.Mesh.from_trimesh(_ground_mesh(), smooth=False), pose=g)
    key_dir = -(0.5 * r + 0.3 * f + 1.0 * up)
    scene.add(pyrender.DirectionalLight(color=(1.0, 0.98, 0.95), intensity=_KEY),
              pose=_look_at(-key_dir[None], np.zeros((1, 3)))[0])
    span = hi - lo
    light_h = max(3.2 * H, 0.9 * span)
    cone = float(np.arctan2(0.6 * span + H, light_h))
    spot = pyrender.SpotLight(intensity=_SPOT * (light_h / (3.0 * H)) ** 2,
                              innerConeAngle=0.8 * cone, outerConeAngle=min(cone * 1.1, 1.4))
    base = mid_s * f + lat * r
    scene.add(spot, pose=_look_at((base + light_h * up + 1.2 * H * r + 1e-3 * f)[None],
                                  (base + 0.3 * H * up)[None])[0])
    return scene, (max(width_px, 16), int(height_px)), idx
