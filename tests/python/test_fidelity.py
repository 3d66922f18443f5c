"""Database fidelity on the shared motion capture: the simulation bone in falls and on the floor,
T-pose trimming, and mirroring through the database build's own path on every skeleton."""
import numpy as np
import pytest

from lmm_train import bvh as bvhio
from lmm_train import data, database, layouts, mirror, quat, simbone, skeleton
from lmm_train.tpose import arm_chains, tpose_frames, tpose_trim

CFG = skeleton.SkeletonConfig()


def lafan1_takes():
    takes = sorted((data.data_dir() / "lafan1").glob("*.bvh"))
    if not takes:
        pytest.fail(f"no LaFAN1 takes in {data.data_dir() / 'lafan1'}")
    return takes


def root_angular_speed(clip, joints: int) -> np.ndarray:
    """|root angular velocity| (rad/s) per frame, from the pose vectors as the network sees it."""
    L = layouts.pose_layout(joints)
    return np.linalg.norm(clip.y[:, L.segment("root_angular_velocity")], axis=-1)


def test_root_turns_slowly_and_faces_forward_on_every_lafan1_take_and_its_mirror():
    # Falls, floor work, pushes and dance included: the facing of the pelvis once degenerated
    # on its side and spun the root at up to 90 rad/s (the reference peaks near 5); a facing
    # that followed its own previous sign came out of a fall facing backwards.
    worst, backwards = {}, {}
    for path in lafan1_takes():
        clips, skel = database.process_file(str(path), CFG, 60.0, True, True, None)
        names = ["Simulation"] + skel["names"]
        parents = np.concatenate([[-1], skel["parents"] + 1])
        for c in clips:
            worst[c.name] = float(root_angular_speed(c, len(names)).max())
            # standing (the chest above the hips), the root faces across the legs, forwards
            _, g = _world(c, parents)
            i = {n: names.index(n) for n in ("Hips", "Spine2", "LeftUpLeg", "RightUpLeg")}
            trunk = g[:, i["Spine2"]] - g[:, i["Hips"]]
            upright = trunk[:, 1] > 0.9 * np.linalg.norm(trunk, axis=-1)
            legs = np.cross(g[:, i["LeftUpLeg"]] - g[:, i["RightUpLeg"]], [0.0, 1.0, 0.0])
            facing = quat.mul_vec(c.root_rotation.astype(np.float64), np.broadcast_to([0.0, 0.0, 1.0], legs.shape))
            cos = np.sum(legs * facing, axis=-1) / np.maximum(np.linalg.norm(legs, axis=-1), 1e-9)
            if np.any(cos[upright] < 0.5):
                backwards[c.name] = int(np.sum(cos[upright] < 0.5))
    bad = {k: round(v, 1) for k, v in worst.items() if v >= 10.0}
    assert not bad, f"root angular velocity >= 10 rad/s: {bad}"
    assert not backwards, f"standing frames facing more than 60 degrees off the legs' front: {backwards}"
    assert len(worst) == 2 * len(lafan1_takes())


def _pelvis(yaw, pitch, roll):
    """Hips rotations [F, 4] (yaw about Y, then pitch about the lateral X, then roll about the
    forward Z, all in the pelvis' frame) and the world positions of hips and the two leg roots."""
    q = quat.mul(quat.mul(quat.from_angle_axis(yaw, np.array([0.0, 1.0, 0.0])),
                          quat.from_angle_axis(pitch, np.array([1.0, 0.0, 0.0]))),
                 quat.from_angle_axis(roll, np.array([0.0, 0.0, 1.0])))
    F = len(q)
    hips = np.tile([0.0, 0.9, 0.0], (F, 1))
    left = hips + quat.mul_vec(q, np.tile([0.1, 0.0, 0.0], (F, 1)))
    right = hips + quat.mul_vec(q, np.tile([-0.1, 0.0, 0.0], (F, 1)))
    grot = np.stack([q, q, q], axis=1)
    gpos = np.stack([hips, left, right], axis=1)
    return grot, gpos


@pytest.mark.parametrize("axis", ["roll", "pitch"])
def test_facing_stays_defined_on_the_side_on_the_back_and_on_the_belly(axis):
    # Upright, then about one pelvis axis: a whole roll (on each side, upside down: the leg line
    # turns vertical), or a pitch onto the back and beyond, up again, onto the belly and up
    # (the hips' forward axis turns vertical), then upright again, facing where it started.
    F = 800
    t = np.linspace(0.0, 1.0, F)
    if axis == "roll":
        turn = np.where(t < 0.25, 0.0, np.where(t > 0.75, 2.0 * np.pi, (t - 0.25) * 4.0 * np.pi))
    else:
        turn = np.radians(110.0) * np.sin(np.clip((t - 0.25) * 2.0, 0.0, 1.0) * 2.0 * np.pi)
    yaw = 0.3 + 0.5 * t
    grot, gpos = _pelvis(yaw, turn if axis == "pitch" else 0.0 * t, turn if axis == "roll" else 0.0 * t)
    parents = np.array([-1, 0, 0])
    roles = {"hips": 0, "left_foot": 1, "right_foot": 2}
    offsets = np.array([[0, 0.9, 0], [0.1, 0, 0], [-0.1, 0, 0]])
    f = simbone.facing(grot, gpos, offsets, parents, roles)
    np.testing.assert_allclose(np.linalg.norm(f, axis=-1), 1.0, atol=1e-9)
    step = np.degrees(np.arccos(np.clip(np.sum(f[1:] * f[:-1], axis=-1), -1.0, 1.0)))
    assert step.max() < 5.0, f"the facing jumps {step.max():.1f} degrees in one frame"
    # it always faces ahead of the pelvis' yaw (never backwards), and exactly so upright
    expect = np.stack([np.sin(yaw), 0 * yaw, np.cos(yaw)], axis=-1)
    assert np.sum(f * expect, axis=-1).min() > 0.7
    upright = (t < 0.25) | (t > 0.75)
    np.testing.assert_allclose(f[upright], expect[upright], atol=1e-6)


def _full_take(path):
    b = bvhio.load(str(path))
    roles = skeleton.detect_roles(b.names, CFG, str(path))
    scale, _ = skeleton.detect_units(b.offsets, b.parents, roles, CFG, str(path))
    _, gpos = quat.fk(b.rotations, b.positions * scale, b.parents)
    return b, roles, gpos


def test_no_kept_frame_is_a_tpose_and_no_walking_is_trimmed():
    for path in lafan1_takes():
        b, roles, gpos = _full_take(path)
        start, end = tpose_trim(gpos, b.parents, roles, b.fps)
        tpose = tpose_frames(gpos, b.parents, roles, b.fps)
        assert not tpose[start:end].any(), f"{path.name}: frames {np.nonzero(tpose[start:end])[0][:5] + start} kept"
        # every LaFAN1 take opens with a held T-pose (multipleActions1_subject1/2 once kept theirs)
        assert tpose[:int(b.fps)].all() and start > 0, f"{path.name}: the opening T-pose is not trimmed"
        assert end - start >= 0.9 * len(gpos), f"{path.name}: kept only [{start}, {end}) of {len(gpos)}"
        # Trimmed: the T-pose and the arms going up or down, not the motion around it. A walk's
        # hands hang less than half the arms' span apart; at most a quarter second of such
        # frames is trimmed at either end.
        lh, rh = roles["left_hand"], roles["right_hand"]
        left, right, _ = arm_chains(b.parents, roles)
        span = sum(np.linalg.norm(b.offsets[j]) * 0.01 for j in left + right)
        down = np.linalg.norm(gpos[:, lh] - gpos[:, rh], axis=-1) < 0.5 * span
        quarter = int(round(0.25 * b.fps)) + 1
        assert down[:start].sum() <= quarter and down[end:].sum() <= quarter, \
            f"{path.name}: {down[:start].sum()} + {down[end:].sum()} frames with the arms down trimmed"


def test_arms_spread_in_action_are_not_a_tpose():
    # multipleActions1_subject2 spreads its arms to 0.79 of their span mid-take, moving.
    path = data.data_dir() / "lafan1" / "multipleActions1_subject2.bvh"
    b, roles, gpos = _full_take(path)
    tpose = tpose_frames(gpos, b.parents, roles, b.fps)
    mid = slice(int(10 * b.fps), len(gpos) - int(10 * b.fps))
    assert not tpose[mid].any()


MIRROR_SETS = {
    "lafan1": (["lafan1/walk4_subject1.bvh", "lafan1/multipleActions1_subject1.bvh"], 900),
    "bandai-namco": ([f"bandai-namco/dataset-2_{m}_normal_{i:03d}.bvh" for m, i in
                      (("walk", 1), ("walk", 2), ("run", 1), ("walk-turn-left", 1), ("walk-turn-right", 1))], None),
    "cmu": (["cmu/131_01.bvh", "cmu/131_03.bvh"], 1200),
}


def _world(clip, parents):
    """Per frame, world rotations and positions of every joint below the simulation bone."""
    J = len(parents)
    L, y = layouts.pose_layout(J), clip.y.astype(np.float64)
    F = len(clip.y)
    lrot = np.concatenate([clip.root_rotation[:, None].astype(np.float64), quat.from_xform_xy(layouts.rotations(y, L))],
                          axis=1)
    lpos = np.concatenate([clip.root_position[:, None].astype(np.float64), layouts.segment(y, L, "local_position")],
                          axis=1)
    assert lrot.shape[:2] == (F, J)
    return quat.fk(lrot, lpos, parents)


@pytest.mark.parametrize("name", sorted(MIRROR_SETS))
def test_mirroring_through_the_database_build(name):
    files, max_frames = MIRROR_SETS[name]
    paths = [data.data_dir() / f for f in files]
    missing = [str(p) for p in paths if not p.exists()]
    assert not missing, f"shared motion capture missing: {missing}"
    ref, originals, mirrors = None, [], []
    for p in paths:
        clips, skel = database.process_file(str(p), CFG, 30.0, True, True, ref, max_frames)
        ref = ref or skel
        originals.append(clips[0])
        mirrors.append(clips[1])
    names = ["Simulation"] + ref["names"]
    parents = np.concatenate([[-1], ref["parents"] + 1])
    mm = skeleton.mirror_map(ref["names"], CFG)
    S = ref["mirror_S"]
    flip = np.array([-1.0, 1.0, 1.0])
    angle = {"orig": [], "mirr": []}
    for o, m in zip(originals, mirrors):
        # the root and every joint are exact mirror images in position
        np.testing.assert_allclose(m.root_position, o.root_position * flip, atol=1e-4)
        go_r, go_p = _world(o, parents)
        gm_r, gm_p = _world(m, parents)
        np.testing.assert_allclose(gm_p[:, 1:], go_p[:, 1:][:, mm] * flip, atol=1e-4)
        # mirroring twice, with the reflections the build chose, gives the clip back
        sub = np.concatenate([[-1], ref["parents"][1:]])
        lrot, lpos = quat.ik(go_r[:, 1:], go_p[:, 1:], sub)
        r1, p1 = mirror.mirror_clip(lrot, lpos, sub, mm, S)
        r2, p2 = mirror.mirror_clip(r1, p1, sub, mm, S)
        np.testing.assert_allclose(quat.abs(r2), quat.abs(lrot), atol=1e-5)
        np.testing.assert_allclose(p2, lpos, atol=1e-5)
        # and the build's mirror is that mirror
        mrot, _ = quat.ik(gm_r[:, 1:], gm_p[:, 1:], sub)
        np.testing.assert_allclose(quat.abs(quat.unroll(r1))[:, 1:], quat.abs(mrot)[:, 1:], atol=1e-4)
        for key, clip in (("orig", o), ("mirr", m)):
            txy = layouts.rotations(clip.y.astype(np.float64), layouts.pose_layout(len(parents)))
            w = quat.from_xform_xy(txy)[..., 0]
            angle[key].append(np.degrees(2.0 * np.arccos(np.clip(np.abs(w), 0.0, 1.0))))
    orig, mirr = np.concatenate(angle["orig"]), np.concatenate(angle["mirr"])
    # Per joint, the mirror's rotations are the same kind as the counterpart's (a Head turned
    # round, 176 degrees from rest against 6, once passed every position check).
    bad = {}
    for j in range(1, len(ref["names"])):  # below the hips, whose rotation carries the heading
        k = int(mm[j])
        a, b = orig[:, k].mean(), mirr[:, j].mean()
        if abs(a - b) > 10.0:
            bad[names[j + 1]] = (round(float(a), 1), round(float(b), 1))
    assert not bad, f"{name}: mean rotation angle (original counterpart, mirror) differs by > 10 degrees: {bad}"


def test_foot_sliding_is_zero_for_the_data_and_the_speed_of_a_drifting_toe(tmp_path):
    import synth
    from lmm_train import evaluate
    p = tmp_path / "stand.bvh"
    synth.write(p, frames=90, speed_cm_s=0.0)
    db = database.build([str(p)], CFG, target_fps=60.0, log=lambda m: None)
    toes = [db.roles["left_toe"], db.roles["right_toe"]]
    y = db.y.astype(np.float64)
    assert evaluate.foot_sliding(y, y, db.parents, toes, db.fps, db.clips) < 1e-6
    # the left toe drifts at 0.5 m/s along its parent's x (the parent is still: standing)
    L = layouts.pose_layout(db.joints)
    drift = y.copy()
    k = L.segment("local_position").start + 3 * (db.roles["left_toe"] - 1)
    drift[:, k] += 0.5 * np.arange(len(y)) / db.fps
    got = evaluate.foot_sliding(drift, y, db.parents, toes, db.fps, db.clips)
    np.testing.assert_allclose(got, 0.5 * 100.0 / 2, rtol=1e-3)  # one of the two toes slides
