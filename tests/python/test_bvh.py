"""BVH parsing on the three real data sets and on malformed files."""
import re
from pathlib import Path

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


def _edited(tmp_path, edit, name="e.bvh"):
    """synth's valid file with `edit(lines) -> lines` applied."""
    p = tmp_path / name
    synth.write(p, frames=4)
    p.write_text("\n".join(edit(p.read_text().splitlines())) + "\n")
    return p


def _motion_start(lines):
    return [i for i, l in enumerate(lines) if l.startswith("Frame Time")][0] + 1


def _shift_one_value(lines):  # line 1 one value short, line 2 one long: the same total
    i = _motion_start(lines)
    a, b = lines[i].split(), lines[i + 1].split()
    lines[i], lines[i + 1] = " ".join(a[:-1]), " ".join(b + a[-1:])
    return lines


def _insert_after(pattern, new):
    def edit(lines):
        k = next(i for i, l in enumerate(lines) if pattern in l)
        return lines[:k + 1] + new + lines[k + 1:]
    return edit


def _frame_time(t):
    return lambda lines: [f"Frame Time: {t}" if l.startswith("Frame Time") else l for l in lines]


def _second_channels(lines):
    k = next(i for i, l in enumerate(lines) if "CHANNELS 3" in l)
    return lines[:k + 1] + [lines[k]] + lines[k + 1:]


def _twice(lines):
    k = next(i for i, l in enumerate(lines) if "CHANNELS 3" in l)
    t = lines[k].split()
    lines[k] = " ".join(t[:3] + [t[2]] + t[4:])  # CHANNELS 3 A A C
    return lines


@pytest.mark.parametrize("edit,message", [
    (_shift_one_value, "values, the HIERARCHY declares"),
    (_insert_after("End Site", ["{", "JOINT Extra", "{", "OFFSET 0 0 0", "}"]), "JOINT inside an End Site"),
    (_second_channels, "has a second CHANNELS line"),
    (_twice, "twice"),
    (_frame_time("1e-9"), "Frame Time: 1e-09, expected 0.0001 to 1 s"),
    (_frame_time("1e6"), "Frame Time: 1e+06, expected"),
])
def test_misreadings_are_errors_with_the_file(tmp_path, edit, message):
    p = _edited(tmp_path, edit)
    with pytest.raises(bvh.BVHError) as e:
        bvh.load(p)
    assert str(p) in str(e.value) and message in str(e.value), str(e.value)


def test_a_motion_joint_name_and_a_byte_order_mark_read_correctly(tmp_path):
    plain = bvh.load(_edited(tmp_path, lambda lines: lines, "plain.bvh"))
    renamed = _edited(tmp_path, lambda lines: [l.replace("LeftUpLeg", "LeftUpLegMOTION") for l in lines], "m.bvh")
    renamed.write_bytes(b"\xef\xbb\xbf" + renamed.read_bytes())
    b = bvh.load(renamed)
    assert "LeftUpLegMOTION" in b.names and b.frames == plain.frames
    np.testing.assert_array_equal(b.rotations, plain.rotations)


def test_the_frame_rate_bounds_are_the_runtimes():
    text = (Path(__file__).resolve().parents[2] / "lib/format/bounds.h").read_text()
    m = re.search(r"kMinFps = ([\d.]+)f, kMaxFps = ([\d.]+)f", text)
    assert m and (float(m.group(1)), float(m.group(2))) == (bvh.MIN_FPS, bvh.MAX_FPS)
