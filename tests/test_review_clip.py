"""Review renders read USD files: what UsdSkel evaluation of a file gives (runner_usd.review.clip).

Fixtures (tests/data, made by tests/data/review_fixtures.py): review_run.usda (18-joint skeleton,
33 frames, travelling SkelRoot, runner:* attributes, CM), review_noskel.usda (no Skeleton),
review_truncated.usda (the first 600 bytes of review_run.usda).
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

from runner_usd.character import JOINTS, PARENTS
from runner_usd.errors import InputError, ParameterError
from runner_usd.review.clip import derive_cm, parse_frames, read_clip
from runner_usd.review.scene import bone_poses, bones, cycle_frames

DATA = os.path.join(os.path.dirname(__file__), "data")
RUN = os.path.join(DATA, "review_run.usda")
NOSKEL = os.path.join(DATA, "review_noskel.usda")
TRUNCATED = os.path.join(DATA, "review_truncated.usda")


def fixtures():
    spec = importlib.util.spec_from_file_location("review_fixtures",
                                                  os.path.join(DATA, "review_fixtures.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def synthetic_motion():
    """The fixture's synthetic run as a Motion (travel in the root translation)."""
    from runner_usd import genes
    from runner_usd.motion import Motion

    rf = fixtures()
    m = rf.motion()
    F = m["rot"].shape[0]
    ch = m["character"]
    return Motion(
        fps=rf.FPS, times=np.arange(F) / rf.FPS, joint_names=ch.joint_names,
        parents=ch.parents, joint_offsets=m["offsets"], root_translation=m["root"] + m["travel"],
        joint_rotations=m["rot"], feet=np.zeros((F, 2, 3)), contact=np.zeros((F, 2), bool),
        mode=np.zeros(F, np.int8), phase=(np.arange(F) % rf.PERIOD) / rf.PERIOD,
        cm_target=np.zeros((F, 3)), cm_current=np.zeros((F, 3)),
        gene=genes.default_gene(speed=rf.SPEED), period=rf.PERIOD / rf.FPS,
        stride_length=rf.SPEED * rf.PERIOD / rf.FPS, looped=True, cycles=2, mass=70.0)


def test_fixture_file_reads_as_the_character():
    # review_run.usda
    clip = read_clip(RUN)
    assert clip.joint_names == JOINTS
    assert tuple(clip.parents) == PARENTS
    assert clip.num_frames == 33 and clip.fps == 24.0
    assert clip.times[0] == 0 and clip.times[-1] == 32
    assert clip.world.shape == (33, 18, 4, 4)
    # rotations stay orthonormal
    R = clip.world[..., :3, :3]
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-5)


def test_metadata_from_runner_attributes():
    # review_run.usda
    m = read_clip(RUN).meta
    assert m["speed"] == 4.0 and m["beta"] == 0.2 and m["eta"] == 5.0
    assert m["effort"] == 0.8125 and m["gamma"] == 0.015625 and m["eval"] == 0.5
    assert m["gene_hash"] == "0123456789abcdef"  # from customLayerData["runner"]
    assert m["gene"]["leg_length"] == 0.86


def test_root_motion_on_the_skelroot_is_included():
    # review_run.usda: the pelvis stays in place, xformOp:translate carries 4 m/s
    clip = read_clip(RUN)
    x = clip.root_positions[:, 0]
    assert np.allclose(np.diff(x), 4.0 / 24.0, atol=1e-6)


def test_writer_file_reproduces_the_motion():
    """The USD writer's file (runner_usd.usd) evaluates to the Motion's forward kinematics."""
    from runner_usd.usd.animation import write_animation

    motion = synthetic_motion()
    layer_path = write_animation(motion, os.path.join(os.environ.get("TMPDIR", "/tmp"),
                                                      f"review_writer_{os.getpid()}.usda"),
                                 force=True, beta=0.2)
    try:
        clip = read_clip(str(layer_path))
        assert np.abs(clip.positions - motion.joint_positions()).max() < 1e-5
        assert clip.meta["speed"] == pytest.approx(4.0) and clip.meta["beta"] == 0.2
        from runner_usd import genes

        assert clip.meta["gene_hash"] == genes.gene_hash(motion.gene)
        assert cycle_frames(clip) == 16  # the period the writer stores in customData
    finally:
        os.remove(layer_path)


@pytest.mark.parametrize("up, mpu", [("Z", 0.01), ("Y", 0.01), ("Z", 1.0)])
def test_units_and_up_axis_are_converted(up, mpu):
    """In-memory stages in other units give the same figure in metres, y up."""
    rf = fixtures()
    ref = read_clip(rf.build())
    other = read_clip(rf.build(up_axis=up, meters_per_unit=mpu))
    assert np.abs(other.world - ref.world).max() < 1e-5
    assert np.abs(other.cm_current - ref.cm_current).max() < 1e-5


def test_cm_from_file_is_in_skeleton_space_and_matches_the_joints():
    # review_run.usda stores runner:cm:* without the travel; read back they include it
    clip = read_clip(RUN)
    assert clip.cm_source == "file"
    cur, tar = derive_cm(clip)
    assert np.abs(clip.cm_current - cur).max() < 1e-5
    assert np.abs(clip.cm_target - tar).max() < 1e-5
    derived = read_clip(fixtures().build(cm=False))
    assert derived.cm_source == "joints"
    assert np.abs(derived.cm_current - clip.cm_current).max() < 1e-5


def test_frame_range_and_fps():
    # review_run.usda
    clip = read_clip(RUN, frames="4:12", fps=12)
    assert list(clip.times) == [4, 6, 8, 10, 12]
    assert read_clip(RUN, frames="30:").num_frames == 3
    assert parse_frames(None) == (None, None) and parse_frames("7") == (7.0, 7.0)
    for bad in ("5:2", "a:b", "nan:3"):
        with pytest.raises(ParameterError, match="--frames"):
            parse_frames(bad)
    with pytest.raises(ParameterError, match="within the file's time codes 0:32"):
        read_clip(RUN, frames="20:40")
    with pytest.raises(ParameterError, match="--fps"):
        read_clip(RUN, fps=-1)


def test_no_skeleton_is_one_clear_error():
    # review_noskel.usda
    with pytest.raises(InputError, match=r"review_noskel\.usda: no UsdSkel Skeleton prim"):
        read_clip(NOSKEL)


def test_unreadable_and_missing_files_are_clear_errors():
    # review_truncated.usda
    with pytest.raises(InputError, match=r"review_truncated\.usda: cannot be read as USD") as e:
        read_clip(TRUNCATED)
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="no such file"):
        read_clip(os.path.join(DATA, "review_missing.usda"))


def test_non_finite_animation_is_rejected():
    from pxr import Gf, UsdSkel

    stage = fixtures().build()
    anim = UsdSkel.Animation(stage.GetPrimAtPath("/Runner/Skel/Anim"))
    tr = anim.GetTranslationsAttr()
    v = tr.Get(5)
    v[3] = Gf.Vec3f(float("nan"), 0, 0)
    tr.Set(v, 5)
    with pytest.raises(InputError, match="time 5 are not finite"):
        read_clip(stage)


def test_cycle_and_bones():
    clip = read_clip(RUN)
    assert cycle_frames(clip) == 16  # from the pose's periodicity (no period in the file)
    bl = bones(clip)
    assert len(bl) == 17  # one per non-root joint
    sides = {clip.joint_names[b.child]: b.side for b in bl}
    assert sides["l_knee"] == -1 and sides["r_knee"] == 1 and sides["l_hip"] == 0
    poses = bone_poses(clip.positions, bl)
    # each capsule's axis (+z) points from its parent joint to its child joint
    for k, b in enumerate(bl):
        d = clip.positions[:, b.child] - clip.positions[:, b.parent]
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        assert np.allclose(poses[:, k, :3, 2], d, atol=1e-9)
        mid = 0.5 * (clip.positions[:, b.child] + clip.positions[:, b.parent])
        assert np.allclose(poses[:, k, :3, 3], mid)
