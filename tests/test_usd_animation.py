"""The UsdSkel animation file: validators, UsdSkel queries against the Motion's FK, skinning,
metadata, root motion, determinism and safe output."""

from __future__ import annotations

import numpy as np
import pytest
from usd_fixtures import METRICS, SCORES, synthetic_motion

from runner_usd import genes
from runner_usd.errors import OutputExistsError, ParameterError
from runner_usd.usd import animation, stage
from runner_usd.usd.validate import usd_validators, validate


def _skel_world(path):
    """Joint world transforms from UsdSkel on the file, (F, J, 4, 4) column vectors."""
    from pxr import Usd, UsdGeom, UsdSkel

    st = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    root = UsdSkel.Root(st.GetDefaultPrim())
    cache.Populate(root, Usd.PrimDefaultPredicate)
    sq = cache.GetSkelQuery(UsdSkel.Skeleton(st.GetPrimAtPath("/Runner/Skel")))
    assert sq.GetAnimQuery(), "animation not bound"
    F = int(st.GetEndTimeCode()) + 1
    out = [np.array(sq.ComputeJointWorldTransforms(UsdGeom.XformCache(f))).reshape(-1, 4, 4)
           for f in range(F)]
    return np.swapaxes(np.array(out), -1, -2)


@pytest.mark.parametrize("ext", ["usda", "usdc"])
def test_zero_validator_errors_and_fk_matches(tmp_path, motion2, ext):
    path = animation.write_animation(motion2, tmp_path / f"run.{ext}", beta=0.2, scores=SCORES,
                                     metrics=METRICS, provenance={"seed": 3, "generation": 7})
    from pxr import Usd

    st = Usd.Stage.Open(str(path))
    errors = usd_validators(st)
    assert errors == [], [e.line(path) for e in errors]
    assert validate(path) == []
    w = _skel_world(path)
    assert w.shape == (motion2.num_frames, motion2.num_joints, 4, 4)
    np.testing.assert_allclose(w, motion2.world_matrices(), atol=1e-5)


def test_layout_metadata_and_schema_values(tmp_path, motion):
    from pxr import Usd, UsdGeom, UsdSkel

    path = animation.write_animation(motion, tmp_path / "run.usda", beta=0.2, scores=SCORES,
                                     metrics=METRICS, provenance={"seed": 3, "spec": "t"})
    st = Usd.Stage.Open(str(path))
    assert st.GetDefaultPrim().GetPath() == "/Runner"
    assert st.GetDefaultPrim().IsA(UsdSkel.Root)
    assert Usd.ModelAPI(st.GetDefaultPrim()).GetKind() == "component"
    assert UsdGeom.GetStageUpAxis(st) == "Y" and UsdGeom.GetStageMetersPerUnit(st) == 1.0
    assert st.GetTimeCodesPerSecond() == st.GetFramesPerSecond() == 24.0
    assert (st.GetStartTimeCode(), st.GetEndTimeCode()) == (0, motion.num_frames - 1)
    assert sum(p.IsA(UsdSkel.Root) for p in st.Traverse()) == 1
    skel = UsdSkel.Skeleton(st.GetPrimAtPath("/Runner/Skel"))
    anim = UsdSkel.Animation(st.GetPrimAtPath("/Runner/Skel/Anim"))
    body = st.GetPrimAtPath("/Runner/Body")
    joints = list(skel.GetJointsAttr().Get())
    assert joints[:3] == ["pelvis", "pelvis/spine", "pelvis/spine/neck"]
    assert list(anim.GetJointsAttr().Get()) == joints
    assert len(skel.GetBindTransformsAttr().Get()) == len(skel.GetRestTransformsAttr().Get()) \
        == len(joints)
    assert skel.GetPrim().HasAPI(UsdSkel.BindingAPI) and body.HasAPI(UsdSkel.BindingAPI)
    for a in (anim.GetTranslationsAttr(), anim.GetRotationsAttr(), anim.GetScalesAttr()):
        times = a.GetTimeSamples()
        assert times == list(range(motion.num_frames))  # every joint at every frame
        assert all(len(a.Get(t)) == len(joints) for t in times)
    prim = anim.GetPrim()
    assert prim.HasAPI("RunnerGeneAPI")
    for g in genes.GENES:
        assert prim.GetAttribute(f"runner:gene:{g.usd_name}").Get() == motion.gene[
            genes.INDEX[g.name]]
    assert prim.GetAttribute("runner:beta").Get() == 0.2
    assert prim.GetAttribute("runner:score:feasible").Get() is True
    assert prim.GetAttribute("runner:provenance:seed").Get() == 3
    info = prim.GetCustomDataByKey("runner")
    assert info["metrics"]["duty_factor"] == METRICS["duty_factor"]
    assert info["rootMotion"] == "travel" and info["looped"] is True
    prov = st.GetRootLayer().customLayerData["runner"]
    assert prov["seed"] == 3 and prov["geneHash"] == genes.gene_hash(motion.gene)
    assert prov["usdVersion"] == ".".join(map(str, Usd.GetVersion()))
    skin = UsdSkel.BindingAPI(body)
    n_pts = len(UsdGeom.Mesh(body).GetPointsAttr().Get())
    assert len(skin.GetJointIndicesPrimvar().Get()) == n_pts
    assert skin.GetJointIndicesPrimvar().GetInterpolation() == "vertex"


def test_in_place_root_motion(tmp_path, motion):
    from pxr import Usd, UsdGeom

    path = animation.write_animation(motion, tmp_path / "inplace.usda", root_motion="in_place")
    assert validate(path) == []
    np.testing.assert_allclose(_skel_world(path), motion.in_place().world_matrices(), atol=1e-5)
    st = Usd.Stage.Open(str(path))
    assert UsdGeom.Xformable(st.GetPrimAtPath("/Runner")).GetTimeSamples() == []
    info = st.GetPrimAtPath("/Runner/Skel/Anim").GetCustomDataByKey("runner")
    assert info["rootMotion"] == "in_place"
    np.testing.assert_allclose(info["averageVelocity"], [5.0, 0, 0])
    pelvis_x = _skel_world(path)[:, 0, 0, 3]
    assert abs(pelvis_x.mean()) < 0.05  # the hips stay over the origin


@pytest.mark.parametrize("up,mpu", [("Z", 1.0), ("Y", 0.01), ("Z", 0.01)])
def test_up_axis_and_units_applied_consistently(tmp_path, motion, up, mpu):
    from pxr import Usd, UsdGeom

    path = animation.write_animation(motion, tmp_path / "run.usdc", up_axis=up,
                                     meters_per_unit=mpu)
    st = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(st) == up and UsdGeom.GetStageMetersPerUnit(st) == mpu
    assert validate(path) == []
    r, s = stage.basis(up, mpu)
    c = np.eye(4)
    c[:3, :3] = s * r
    expect = c @ motion.world_matrices() @ np.linalg.inv(c)
    np.testing.assert_allclose(_skel_world(path), expect, atol=1e-5 * s)
    head = _skel_world(path)[0, motion.joint_names.index("head"), :3, 3]
    assert head[{"Y": 1, "Z": 2}[up]] == pytest.approx(1.75 / mpu, rel=0.05)  # head is up


def test_quaternion_hemisphere_continuity_including_seam(tmp_path):
    from pxr import Usd

    m = synthetic_motion(cycles=1)
    q = m.joint_rotations.copy()
    q[1::2] *= -1  # same rotations, alternate signs: what a naive resampler can produce
    q[-1] *= -1 if np.sum(q[-1] * q[0]) > 0 else 1
    m.joint_rotations = q
    path = animation.write_animation(m, tmp_path / "run.usda")
    st = Usd.Stage.Open(str(path))
    a = st.GetPrimAtPath("/Runner/Skel/Anim").GetAttribute("rotations")
    rots = np.array([np.array(a.Get(t)) for t in a.GetTimeSamples()])  # (F, J, 4)
    assert (np.sum(rots[1:] * rots[:-1], axis=-1) >= 0).all()
    assert (np.sum(rots[0] * rots[-1], axis=-1) > 0).all()  # seam
    np.testing.assert_allclose(_skel_world(path), m.world_matrices(), atol=1e-5)


def test_bake_skinning_on_separate_layer(tmp_path, motion):
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel

    path = animation.write_animation(motion, tmp_path / "run.usdc")
    before = path.read_bytes()
    layer = Sdf.Layer.CreateAnonymous(".usda")
    layer.subLayerPaths.append(str(path))
    st = Usd.Stage.Open(layer)
    F = motion.num_frames
    assert UsdSkel.BakeSkinning(UsdSkel.Root(st.GetPrimAtPath("/Runner")), Gf.Interval(0, F - 1))
    mesh = UsdGeom.Mesh(st.GetPrimAtPath("/Runner/Body"))
    assert len(mesh.GetPointsAttr().GetTimeSamples()) == F
    src = Usd.Stage.Open(str(path))
    rest = np.array(UsdGeom.Mesh(src.GetPrimAtPath("/Runner/Body")).GetPointsAttr().Get())
    jidx = np.array(UsdSkel.BindingAPI(src.GetPrimAtPath("/Runner/Body"))
                    .GetJointIndicesPrimvar().Get())
    bind = np.swapaxes(np.array(src.GetPrimAtPath("/Runner/Skel")
                                .GetAttribute("bindTransforms").Get()), -1, -2)
    f = F // 3  # rigid skinning: p' = W_j · B_j⁻¹ · p (the skel root's travel included)
    w = motion.world_matrices()[f] @ np.linalg.inv(bind)
    expect = np.einsum("pij,pj->pi", w[jidx], np.c_[rest, np.ones(len(rest))])[:, :3]
    baked = np.array(mesh.GetPointsAttr().Get(f))
    root_t = np.array(UsdGeom.Xformable(st.GetPrimAtPath("/Runner"))
                      .ComputeLocalToWorldTransform(f)).T
    baked_world = (np.c_[baked, np.ones(len(baked))] @ root_t.T)[:, :3]
    np.testing.assert_allclose(baked_world, expect, atol=1e-4)
    assert path.read_bytes() == before  # baking never touched the file


@pytest.mark.parametrize("ext", ["usda", "usdc"])
def test_byte_identical_for_same_motion(tmp_path, ext):
    a = animation.write_animation(synthetic_motion(2), tmp_path / f"a.{ext}", beta=0.1)
    b = animation.write_animation(synthetic_motion(2), tmp_path / f"b.{ext}", beta=0.1)
    assert a.read_bytes() == b.read_bytes()


def test_the_benchmarks_reference_writers_write_the_same_file(tmp_path, motion):
    """The reference paths (attr.Set of numpy-built arrays, attr.Set of Gf values) author the
    very file our writer does, travel samples included."""
    fast = animation.build_layer(motion).ExportToString()
    for way in ("numpy", "gf"):
        assert animation.build_layer(motion, authoring=way).ExportToString() == fast


def test_refuses_to_overwrite_without_force(tmp_path, motion):
    path = animation.write_animation(motion, tmp_path / "run.usda")
    path.write_text("#usda 1.0\n")
    with pytest.raises(OutputExistsError, match="exists"):
        animation.write_animation(motion, path)
    assert path.read_text() == "#usda 1.0\n"
    animation.write_animation(motion, path, force=True)
    assert validate(path) == []


def test_bad_motion_is_one_error_and_nothing_written(tmp_path, motion):
    import dataclasses

    bad = dataclasses.replace(motion, joint_rotations=motion.joint_rotations.copy())
    bad.joint_rotations[3, 2] = np.nan
    with pytest.raises(ParameterError, match="joint_rotations"):
        animation.write_animation(bad, tmp_path / "bad.usda")
    with pytest.raises(ParameterError, match="up_axis"):
        animation.write_animation(motion, tmp_path / "bad.usda", up_axis="X")
    with pytest.raises(ParameterError, match="output"):
        animation.write_animation(motion, tmp_path / "bad.fbx")
    assert list(tmp_path.iterdir()) == []


def test_read_animation_round_trip(tmp_path, motion2):
    path = animation.write_animation(motion2, tmp_path / "run.usdc", up_axis="Z",
                                     meters_per_unit=0.01)
    m = animation.read_animation(path)
    assert m.joint_names == motion2.joint_names and m.parents == motion2.parents
    assert m.fps == motion2.fps and m.looped and m.cycles == 2
    np.testing.assert_allclose(m.world_matrices(), motion2.world_matrices(), atol=1e-5)
    np.testing.assert_allclose(m.joint_offsets, motion2.joint_offsets, atol=1e-6)
    np.testing.assert_allclose(m.stride_length, motion2.stride_length)
    np.testing.assert_array_equal(m.gene, motion2.gene)


def test_benchmark_runs_and_reports(tmp_path):
    from runner_usd.bench import usd_write

    r = usd_write.run(frames=50, repeat=1)
    assert r["frames"] == 50 and r["usdc_bytes"] > 0 and r["usda_bytes"] > r["usdc_bytes"]
    assert r["numpy_ratio"] > 0 and r["gf_ratio"] > 0 and "numpy/ours" in usd_write.report(r)


def _cm_motion(cycles=2):
    """The synthetic runner with a target CM that differs from the current one (on the ground,
    lagging) so that a swap or a dropped series shows."""
    m = synthetic_motion(cycles)
    m.cm_target = m.cm_current.copy()
    m.cm_target[:, 1] = 0.0
    m.cm_target[:, 0] -= 0.1 * np.sin(2 * np.pi * m.phase)
    return m


@pytest.mark.parametrize("up,mpu,root_motion", [("Y", 1.0, "travel"), ("Z", 0.01, "travel"),
                                                ("Z", 1.0, "in_place"), ("Y", 0.01, "in_place")])
def test_cm_attributes_in_skeleton_space_and_read_back(tmp_path, up, mpu, root_motion):
    from pxr import Sdf, Usd, UsdGeom

    m = _cm_motion()
    path = animation.write_animation(m, tmp_path / "cm.usda", up_axis=up, meters_per_unit=mpu,
                                     root_motion=root_motion)
    st = Usd.Stage.Open(str(path))
    assert usd_validators(st) == [] and validate(path) == []
    prim = st.GetPrimAtPath("/Runner/Skel")
    r, s = stage.basis(up, mpu)
    base = animation.in_place(m)  # Skeleton space: the travel is on the SkelRoot
    root = UsdGeom.Xformable(st.GetPrimAtPath("/Runner"))
    for name, want, world in ((animation.CM_CURRENT, base.cm_current, m.cm_current),
                              (animation.CM_TARGET, base.cm_target, m.cm_target)):
        attr = prim.GetAttribute(name)
        assert attr.IsCustom() and attr.GetTypeName() == Sdf.ValueTypeNames.Double3
        assert attr.GetTimeSamples() == list(range(m.num_frames))
        assert "Skeleton" in attr.GetDocumentation()
        got = np.array([attr.Get(f) for f in range(m.num_frames)])
        np.testing.assert_allclose(got, s * want @ r.T, atol=1e-9 * s)
        # world = SkelRoot transform · value, back in y up metres = the Motion's CM
        w = np.array([np.array(root.ComputeLocalToWorldTransform(f)).T @ np.r_[got[f], 1]
                      for f in range(m.num_frames)])[:, :3]
        expect = world if root_motion == "travel" else want
        np.testing.assert_allclose(w @ r / s, expect, atol=1e-9)
    back = animation.read_animation(path)
    ref = m if root_motion == "travel" else base
    assert bool(back.extra["cm_in_file"])
    np.testing.assert_allclose(back.cm_current, ref.cm_current, atol=1e-9)
    np.testing.assert_allclose(back.cm_target, ref.cm_target, atol=1e-9)


def test_cm_attributes_are_plain_values_without_the_plugin(tmp_path):
    """Read with Sdf alone (no schema, no composition): custom double3 specs with samples."""
    from pxr import Sdf

    m = _cm_motion(1)
    path = animation.write_animation(m, tmp_path / "cm.usdc")
    layer = Sdf.Layer.FindOrOpen(str(path))
    for name in (animation.CM_CURRENT, animation.CM_TARGET):
        spec = layer.GetAttributeAtPath(f"/Runner/Skel.{name}")
        assert spec and spec.custom and spec.typeName == Sdf.ValueTypeNames.Double3
        assert layer.GetNumTimeSamplesForPath(spec.path) == m.num_frames


def test_file_without_cm_reads_zeros_and_says_so(tmp_path):
    from pxr import Sdf

    path = animation.write_animation(_cm_motion(1), tmp_path / "cm.usda")
    layer = Sdf.Layer.FindOrOpen(str(path))
    skel = layer.GetPrimAtPath("/Runner/Skel")
    for name in (animation.CM_CURRENT, animation.CM_TARGET):
        skel.RemoveProperty(skel.properties[name])
    layer.Save()
    back = animation.read_animation(path)
    assert not bool(back.extra["cm_in_file"]) and not back.cm_current.any()


def test_non_finite_cm_is_one_error_and_nothing_written(tmp_path):
    m = _cm_motion(1)
    m.cm_target[2, 0] = np.inf
    with pytest.raises(ParameterError, match="cm_target"):
        animation.write_animation(m, tmp_path / "bad.usda")
    assert list(tmp_path.iterdir()) == []


def test_the_review_and_read_animation_see_the_same_figure(tmp_path, motion2):
    """One read path (runner_usd.usd.skel_read): a Z-up centimetre file read by the review and
    by read_animation gives the same joint positions, in metres and Y up."""
    from runner_usd.review.clip import read_clip
    from runner_usd.usd.skel_read import read_skel

    path = animation.write_animation(motion2, tmp_path / "run.usda", up_axis="Z",
                                     meters_per_unit=0.01)
    clip = read_clip(str(path))
    back = animation.read_animation(path)
    np.testing.assert_allclose(clip.positions, back.joint_positions(), atol=1e-6)
    np.testing.assert_allclose(clip.positions, motion2.joint_positions(), atol=1e-5)
    sk = read_skel(str(path))
    assert sk.up_axis == "Z" and sk.meters_per_unit == 0.01
    np.testing.assert_allclose(sk.axes @ [0, 0, 1], [0, 1, 0], atol=1e-12)  # file z is up
