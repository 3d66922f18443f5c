"""BVH parsing on the three real data sets and on malformed files."""
import numpy as np
import pytest

from lmm_train import bvh, quat

import synth

MOCAP = pytest.importorskip("lmm_train.data").data_dir()


@pytest.mark.parametrize("rel,joints,fps,root", [
    ("lafan1/walk4_subject1.bvh", 22, 30, "Hips"),
    ("bandai-namco/dataset-2_walk_normal_001.bvh", 22, 30, "joint_Root"),
    ("cmu/131_01.bvh", 31, 120, "Hips"),
])
def test_real_data_sets_parse(rel, joints, fps, root):
    path = MOCAP / rel
    if not path.exists():
        pytest.fail(f"{path} missing: the tests read ../shared/mocap (or LMM_DATA)")
    b = bvh.load(path, max_frames=200)
    assert len(b.names) == joints and b.names[0] == root
    assert round(b.fps) == fps
    assert b.positions.shape == (200, joints, 3) and b.rotations.shape == (200, joints, 4)
    np.testing.assert_allclose(np.linalg.norm(b.rotations, axis=-1), 1.0, atol=1e-9)
    assert b.parents[0] == -1 and all(0 <= b.parents[j] < j for j in range(1, joints))


def test_channel_orders_and_positions_follow_the_file(tmp_path):
    # One joint rotated 90 degrees about Z: its child's offset (0, -42, 0) turns to (42, 0, 0).
    p = tmp_path / "t.bvh"
    synth.write(p, frames=2)
    text = p.read_text().splitlines()
    idx = [i for i, l in enumerate(text) if l.startswith("Frame Time")][0] + 1
    vals = text[idx].split()
    # channel layout: Hips 6, then LeftUpLeg's Z Y X
    vals[6] = "90"
    text[idx] = " ".join(vals)
    p.write_text("\n".join(text) + "\n")
    b = bvh.load(p)
    _, gpos = quat.fk(b.rotations, b.positions, b.parents)
    j = b.names.index("LeftLeg")
    up = b.names.index("LeftUpLeg")
    np.testing.assert_allclose(gpos[0, j] - gpos[0, up], [42.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(gpos[1, j] - gpos[1, up], [0.0, -42.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(gpos[0, 0], [0.0, 90.0, 0.0])


@pytest.mark.parametrize("defect,message", [
    ("brace", "missing '}'"),
    ("channels", "unknown channel 'Wrotation'"),
    ("short", "'Frames: 10' but only 7 motion lines"),
    ("nan", "value 8 is nan"),
])
def test_malformed_files_give_a_clear_error(tmp_path, defect, message):
    p = tmp_path / "bad.bvh"
    synth.write(p, frames=10, bad=defect)
    with pytest.raises(bvh.BVHError) as e:
        bvh.load(p)
    assert str(p) in str(e.value) and message in str(e.value)


def test_missing_file_and_empty_file(tmp_path):
    with pytest.raises(bvh.BVHError, match="cannot read"):
        bvh.load(tmp_path / "none.bvh")
    (tmp_path / "empty.bvh").write_text("")
    with pytest.raises(bvh.BVHError, match="no MOTION"):
        bvh.load(tmp_path / "empty.bvh")
