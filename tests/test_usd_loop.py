"""Looping runs: one cycle as a value clip, played N times, equals the directly repeated motion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from usd_fixtures import synthetic_motion

from runner_usd.errors import OutputExistsError, ParameterError
from runner_usd.usd import animation, loop
from runner_usd.usd.validate import usd_validators, validate


def _query(path):
    from pxr import Usd, UsdSkel

    st = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    cache.Populate(UsdSkel.Root(st.GetDefaultPrim()), Usd.PrimDefaultPredicate)
    return st, cache.GetSkelQuery(UsdSkel.Skeleton(st.GetPrimAtPath("/Runner/Skel")))


def _world(sq, t):
    from pxr import UsdGeom

    m = np.array(sq.ComputeJointWorldTransforms(UsdGeom.XformCache(float(t)))).reshape(-1, 4, 4)
    return np.swapaxes(m, -1, -2)


@pytest.mark.parametrize("cycles", [1, 5])
def test_looped_run_equals_directly_repeated_motion(tmp_path, motion, cycles):
    out = loop.write_loop(motion, tmp_path / "run.usda", cycles=cycles, beta=0.2)
    assert set(out) == {"run", "clip", "manifest"} and all(p.is_file() for p in out.values())
    direct = synthetic_motion(cycles=cycles)  # the same run, not looped through clips
    st, sq = _query(out["run"])
    assert st.GetEndTimeCode() == direct.num_frames - 1
    assert st.GetTimeCodesPerSecond() == st.GetFramesPerSecond() == direct.fps
    want = direct.world_matrices()
    got = np.array([_world(sq, f) for f in range(direct.num_frames)])
    np.testing.assert_allclose(got, want, atol=1e-4)
    # between frames too, across every seam (k·n − ½ interpolates clip frames n−1 → n)
    ref = animation.write_animation(direct, tmp_path / "direct.usdc")
    _, sq_direct = _query(ref)
    n = motion.num_frames - 1
    for k in range(1, cycles + 1):
        for t in (k * n - 0.5, k * n - 1e-3, k * n + 0.5 if k < cycles else k * n):
            np.testing.assert_allclose(_world(sq, t), _world(sq_direct, t), atol=1e-4)
    for p in out.values():
        assert validate(p) == [], [x.line(p) for x in validate(p)]


def test_seam_is_continuous_in_pose_and_velocity(tmp_path, motion):
    out = loop.write_loop(motion, tmp_path / "run.usda", cycles=3)
    _, sq = _query(out["run"])
    n = motion.num_frames - 1
    pos = np.array([_world(sq, t)[:, :3, 3] for t in np.arange(0, 3 * n + 1)])  # (T, J, 3)
    vel = np.diff(pos, axis=0)  # per frame
    acc = np.abs(np.diff(vel, axis=0)).max(axis=(1, 2))  # a jump at a seam would spike here
    seams = [k * n - 1 for k in (1, 2)]
    assert acc[seams].max() <= 1.5 * np.delete(acc, seams).max()


def test_clip_is_in_place_and_run_carries_travel_and_genes(tmp_path, motion):
    from pxr import Usd, UsdGeom

    out = loop.write_loop(motion, tmp_path / "run.usda", cycles=2, beta=0.3)
    clip = Usd.Stage.Open(str(out["clip"]))
    assert UsdGeom.Xformable(clip.GetDefaultPrim()).GetTimeSamples() == []
    run = Usd.Stage.Open(str(out["run"]))
    root = run.GetDefaultPrim()
    assert not Usd.ClipsAPI(root).GetClipAssetPaths()  # travel is never clipped
    travel = UsdGeom.Xformable(root).ComputeLocalToWorldTransform(2 * (motion.num_frames - 1))
    assert travel.ExtractTranslation()[0] == pytest.approx(2 * motion.stride_length)
    anim = run.GetPrimAtPath("/Runner/Skel/Anim")
    assert anim.HasAPI("RunnerGeneAPI") and anim.GetAttribute("runner:beta").Get() == 0.3
    assert anim.GetCustomDataByKey("runner")["cycles"] == 2
    skel = run.GetPrimAtPath("/Runner/Skel")  # one clip set for the skeleton's subtree
    assert [str(p.path) for p in Usd.ClipsAPI(skel).GetClipAssetPaths()] == ["./run.clip.usdc"]
    assert usd_validators(run) == []


def test_clip_times():
    assert loop.clip_times(18, 3) == [(0, 0), (18, 18), (18, 0), (36, 18), (36, 0), (54, 18)]


def test_rejects_non_loop_and_existing_outputs(tmp_path, motion):
    with pytest.raises(ParameterError, match="looped"):
        loop.write_loop(dataclasses.replace(motion, looped=False), tmp_path / "a.usda")
    broken = dataclasses.replace(motion, joint_rotations=motion.joint_rotations.copy())
    broken.joint_rotations[-1] = broken.joint_rotations[-2]  # seam frame no longer frame 0
    with pytest.raises(ParameterError, match="seam"):
        loop.write_loop(broken, tmp_path / "a.usda")
    assert list(tmp_path.iterdir()) == []
    out = loop.write_loop(motion, tmp_path / "a.usda", cycles=2)
    with pytest.raises(OutputExistsError):
        loop.write_loop(motion, tmp_path / "a.usda", cycles=2)
    before = {k: p.read_bytes() for k, p in out.items()}
    again = loop.write_loop(motion, tmp_path / "a.usda", cycles=2, force=True)
    assert {k: p.read_bytes() for k, p in again.items()} == before  # deterministic


def test_looped_run_carries_the_centre_of_mass(tmp_path, motion):
    """The clip layer has runner:cm:* on its Skeleton (in place); the composed run adds the
    travel above it and gives the directly written run's CM at every frame and between frames
    across seams."""
    from pxr import Usd

    m = dataclasses.replace(motion, cm_target=motion.cm_current.copy())
    m.cm_target[:, 1] = 0.0  # distinct from the current CM
    out = loop.write_loop(m, tmp_path / "run.usda", cycles=3)
    clip_stage = Usd.Stage.Open(str(out["clip"]))
    clip = clip_stage.GetPrimAtPath("/Runner/Skel")
    n = motion.num_frames - 1
    for name in (animation.CM_CURRENT, animation.CM_TARGET):
        assert len(clip.GetAttribute(name).GetTimeSamples()) == n + 1
        assert name in out["manifest"].read_text()
    direct = synthetic_motion(cycles=3)
    direct.cm_target = direct.cm_current.copy()
    direct.cm_target[:, 1] = 0.0
    run = animation.read_animation(out["run"])
    assert bool(run.extra["cm_in_file"])
    np.testing.assert_allclose(run.cm_current, direct.cm_current, atol=1e-4)
    np.testing.assert_allclose(run.cm_target, direct.cm_target, atol=1e-4)
    ref = animation.write_animation(direct, tmp_path / "direct.usdc")
    sts = [Usd.Stage.Open(str(p)) for p in (out["run"], ref)]
    attrs = [st.GetPrimAtPath("/Runner/Skel").GetAttribute(animation.CM_CURRENT)
             for st in sts]
    for k in (1, 2):  # Skeleton-space (in place) values are continuous across the seams
        for t in (k * n - 0.5, k * n - 1e-3, k * n + 0.5):
            np.testing.assert_allclose(attrs[0].Get(t), attrs[1].Get(t), atol=1e-4)
    assert usd_validators(sts[0]) == []
