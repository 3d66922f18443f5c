"""The matching database: features, pose vectors, roles, units, mirroring, trimming."""
import numpy as np
import pytest

from lmm_train import data, database, layouts, mirror, posefk, quat, skeleton
from lmm_train.errors import UserError

import synth

CFG = skeleton.SkeletonConfig()


def build(paths, **kw):
    return database.build([str(p) for p in paths], kw.pop("cfg", CFG), log=lambda m: None, **kw)


def test_straight_walk_features(tmp_path):
    p = tmp_path / "walk.bvh"
    synth.write(p, frames=150, fps=30, speed_cm_s=100.0, heading_deg=90.0)  # 1 m/s toward +X
    db = build([p], target_fps=60.0)
    L = layouts.feature_layout()
    x = db.x
    assert db.fps == 60 and db.frames == 299
    mid = slice(40, 200)  # away from the clip's end, where the future is clamped
    traj = x[mid, L.segment("trajectory_position")].reshape(-1, 3, 2)
    np.testing.assert_allclose(traj[:, :, 0], 0.0, atol=2e-3)
    np.testing.assert_allclose(traj[:, :, 1], np.broadcast_to([1 / 3, 2 / 3, 1.0], traj[:, :, 1].shape), atol=5e-3)
    dirs = x[mid, L.segment("trajectory_direction")].reshape(-1, 3, 2)
    np.testing.assert_allclose(dirs, np.broadcast_to([0.0, 1.0], dirs.shape), atol=1e-3)
    np.testing.assert_allclose(x[mid, L.segment("hip_velocity")], np.broadcast_to([0, 0, 1.0], (160, 3)), atol=5e-3)
    # The left foot is on the character's left (+x in the root frame), near the ground.
    lf = x[mid, L.segment("left_foot_position")]
    assert np.all(lf[:, 0] > 0.05) and np.all(np.abs(lf[:, 1] - 0.06) < 0.02)
    # Future frames never cross the clip's end: the last frame's trajectory is zero.
    np.testing.assert_allclose(x[-1, L.segment("trajectory_position")], 0.0, atol=1e-6)


def test_standing_feet_are_still_and_in_contact(tmp_path):
    p = tmp_path / "stand.bvh"
    synth.write(p, frames=60, speed_cm_s=0.0)
    db = build([p], target_fps=None)
    L = layouts.feature_layout()
    np.testing.assert_allclose(db.x[:, L.segment("left_foot_velocity")], 0.0, atol=1e-9)
    assert np.all(db.y[:, layouts.pose_layout(db.joints).segment("contacts")] == 1.0)


def test_pose_vector_layout_and_fk(tmp_path):
    p = tmp_path / "walk.bvh"
    synth.write(p, frames=40, heading_deg=30.0)
    db = build([p], target_fps=None)
    assert db.names[0] == "Simulation" and db.y.shape[1] == layouts.pose_layout(db.joints).size
    # FK of y reproduces the source skeleton's bone lengths (in metres).
    _, gpos = posefk.pose_fk(db.y.astype(np.float64), db.parents)
    j, k = db.names.index("LeftLeg"), db.names.index("LeftFoot")
    np.testing.assert_allclose(np.linalg.norm(gpos[:, k] - gpos[:, j], axis=-1), 0.42, atol=1e-5)
    # Rotations in y are valid 2-column matrices.
    txy = layouts.rotations(db.y.astype(np.float64), layouts.pose_layout(db.joints))
    np.testing.assert_allclose(np.linalg.norm(txy[..., 0], axis=-1), 1.0, atol=1e-5)
    np.testing.assert_allclose(np.sum(txy[..., 0] * txy[..., 1], axis=-1), 0.0, atol=1e-5)


def test_mirroring_twice_is_identity():
    b = pytest.importorskip("lmm_train.bvh").load(data.data_dir() / "bandai-namco/dataset-2_walk_normal_001.bvh",
                                                  max_frames=60)
    mm = skeleton.mirror_map(b.names, CFG)
    roles = skeleton.detect_roles(b.names, CFG, "x")
    assert b.names[mm[roles["left_foot"]]] == "Foot_R"
    S = mirror.mirror_reflections(b.parents, mm, b.offsets, b.end_sites, np.array([0.0, 1.0, 0.0]), b.rotations)
    r1, p1 = mirror.mirror_clip(b.rotations, b.positions, b.parents, mm, S)
    r2, p2 = mirror.mirror_clip(r1, p1, b.parents, mm, S)
    np.testing.assert_allclose(quat.abs(r2), quat.abs(b.rotations), atol=1e-6)
    np.testing.assert_allclose(p2, b.positions, atol=1e-6)
    # and the mirror image is exact in position
    _, g0 = quat.fk(b.rotations, b.positions, b.parents)
    _, g1 = quat.fk(r1, p1, b.parents)
    np.testing.assert_allclose(g1, g0[:, mm] * [-1, 1, 1], atol=1e-6)
    # and its joint rotations are the same kind of rotations as the original's (no half turns
    # about the bones): mirrored left leg against original left leg, say.
    X0, X1 = quat.to_xform(b.rotations), quat.to_xform(r1)
    for j in range(2, len(b.names)):  # below joint_Root and Hips, whose rotations carry the heading
        assert mirror.mean_angle(X1[:, j], X0[:, j]) < np.radians(60), b.names[j]


def test_missing_joint_is_named(tmp_path):
    names = [n.replace("LeftFoot", "LeftPaw") for n, _, _ in synth.JOINTS]
    p = tmp_path / "nofoot.bvh"
    synth.write(p, frames=10, names=names)
    with pytest.raises(UserError) as e:
        build([p])
    assert "no left foot joint" in str(e.value) and str(p) in str(e.value) and "--skeleton" in str(e.value)
    # A skeleton file names it.
    toml = tmp_path / "skel.toml"
    toml.write_text('[joints]\nleft_foot = "LeftPaw"\n')
    db = build([p], cfg=skeleton.load_config(toml))
    assert db.names[db.roles["left_foot"]] == "LeftPaw"
    toml.write_text('[joints]\nleft_foot = "Tail"\n')
    with pytest.raises(UserError, match="no such joint"):
        build([p], cfg=skeleton.load_config(toml))


def test_units_are_detected_and_can_be_set(tmp_path):
    p = tmp_path / "w.bvh"
    synth.write(p, frames=10)
    db = build([p])
    assert "centimetres" in db.info["units"]
    toml = tmp_path / "m.toml"
    toml.write_text("[units]\nmetres_per_unit = 0.02\n")
    db2 = build([p], cfg=skeleton.load_config(toml))
    np.testing.assert_allclose(db2.offsets[2:], db.offsets[2:] * 2, rtol=1e-6)


def test_different_skeletons_are_refused(tmp_path):
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    synth.write(a, frames=10)
    synth.write(b, frames=10, names=[n.replace("Head", "Skull") for n, _, _ in synth.JOINTS])
    with pytest.raises(UserError, match="a different skeleton"):
        build([a, b])


@pytest.mark.parametrize("rel,joints", [("bandai-namco/dataset-2_run_normal_001.bvh", 22), ("cmu/131_01.bvh", 32)])
def test_other_skeletons_build(rel, joints):
    db = build([data.data_dir() / rel], target_fps=60.0, mirror=True, max_frames=300)
    assert db.joints == joints and db.fps == 60.0 and len(db.clips) == 2
    assert np.all(np.isfinite(db.x)) and np.all(np.isfinite(db.y))


def test_lafan1_tposes_are_trimmed():
    db = build([data.data_dir() / "lafan1/walk4_subject1.bvh"], target_fps=None, max_frames=600)
    (_, start, end), = db.clips
    assert 60 <= 600 - (end - start) <= 200  # about 100 frames at 30 fps, as the reference skips


def test_missing_lafan1_says_where_to_get_it(tmp_path):
    with pytest.raises(UserError) as e:
        data.lafan1_dir(str(tmp_path))
    assert "ubisoft-laforge-animation-dataset" in str(e.value) and "LMM_DATA" in str(e.value)


def test_a_mirror_pair_naming_a_missing_joint_is_a_clear_error():
    cfg = skeleton.SkeletonConfig(source="hero.toml", mirror_pairs=[["LeftHand", "NoSuchJoint"]])
    with pytest.raises(UserError, match=r"hero.toml: \[mirror\] pairs names joint 'NoSuchJoint'"):
        skeleton.mirror_map(["Simulation", "Hips", "LeftHand", "RightHand"], cfg)
