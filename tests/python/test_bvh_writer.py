"""lmm decompress, the project's one BVH writer: the raw poses it writes read back as the pose
vectors they came from, the frame range options, and no partial file on failure."""
import numpy as np
import pytest

from lmm_train import bvh, layouts, lmmfile, quat, testmodel


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    m = testmodel.random_model(joints=6, z_size=4, hidden=(16,), frames=60, seed=5, with_y=True)
    m.database.clips = [("first", 0, 25), ("second", 25, 60)]
    path = tmp_path_factory.mktemp("bvh") / "m.lmm"
    lmmfile.write(path, m)
    return m, path


def test_raw_poses_read_back_as_the_pose_vectors(model, tmp_path, run_lmm):
    m, path = model
    out = tmp_path / "raw.bvh"
    run_lmm("decompress", path, "--clip", "1", "--raw", path, "--out", out)
    b = bvh.load(out)
    assert sorted(b.names) == sorted(m.skeleton.names) and b.frames == 35
    order = [b.names.index(n) for n in m.skeleton.names]  # BVH lists joints depth first
    rotations, positions = b.rotations[:, order], b.positions[:, order]
    y = m.database.y.dequantised()[25:60].astype(np.float64)
    local = quat.from_xform_xy(layouts.rotations(y, m.y_layout))
    # Joints below the root: the stored rotations (Z Y X Euler in degrees, 6 decimals) and positions.
    np.testing.assert_allclose(quat.abs(rotations[:, 1:]), quat.abs(local), atol=1e-4)
    np.testing.assert_allclose(positions[:, 1] / 100.0, layouts.segment(y, m.y_layout, "local_position")[:, 0],
                               atol=1e-5)
    # The root starts at the origin and moves by the first frame's velocity in the root's frame.
    np.testing.assert_allclose(positions[0, 0], 0.0, atol=1e-6)
    root_velocity = layouts.segment(y, m.y_layout, "root_velocity")
    np.testing.assert_allclose(positions[1, 0] / 100.0, root_velocity[0] / m.skeleton.fps, atol=1e-5)


def test_frame_range_and_reconstruction(model, tmp_path, run_lmm):
    _, path = model
    run_lmm("decompress", path, "--clip", "0", "--start", "5", "--end", "15", "--out", tmp_path / "part.bvh")
    assert bvh.load(tmp_path / "part.bvh").frames == 10
    run_lmm("decompress", path, "--clip", "0", "--out", tmp_path / "all.bvh")
    assert bvh.load(tmp_path / "all.bvh").frames == 25


@pytest.mark.parametrize("args, message", [
    (["--clip", "2"], "has 2 clips; --clip 2"),
    (["--clip", "0", "--start", "30"], "are not inside clip 0"),
    (["--clip", "0", "--start", "-1"], "--start needs a non-negative integer"),
    (["--clip", "x"], "--clip needs a non-negative integer"),
])
def test_bad_arguments_are_one_clear_line(model, tmp_path, run_lmm, args, message):
    _, path = model
    r = run_lmm("decompress", path, *args, "--out", tmp_path / "x.bvh", check=False)
    assert r.returncode in (1, 2) and message in r.stderr
    assert not (tmp_path / "x.bvh").exists()


def test_a_raw_file_of_other_frames_is_refused(model, tmp_path, run_lmm):
    _, path = model
    other = testmodel.random_model(joints=6, z_size=4, hidden=(16,), frames=10, seed=6, with_y=True)
    lmmfile.write(tmp_path / "other.lmm", other)
    r = run_lmm("decompress", path, "--clip", "0", "--raw", tmp_path / "other.lmm", "--out", tmp_path / "x.bvh",
                check=False)
    assert r.returncode == 1 and "has no pose vectors y of" in r.stderr


def test_an_unwritable_output_leaves_nothing(model, tmp_path, run_lmm):
    _, path = model
    r = run_lmm("decompress", path, "--clip", "0", "--out", tmp_path / "missing" / "x.bvh", check=False)
    assert r.returncode == 1 and "cannot write" in r.stderr
    assert not (tmp_path / "missing").exists()


def test_a_deep_chain_writes_a_header_of_its_own_size(tmp_path, run_lmm):
    # One chain of the runtime's most joints: the header's indentation once grew with the square
    # of the depth (515 MB for 32,000 joints); capped, the BVH stays of the order of the model.
    m = testmodel.random_model(joints=4096, z_size=4, hidden=(8,), frames=2, seed=1, with_y=True)
    m.skeleton.parents = np.arange(-1, 4095).astype(m.skeleton.parents.dtype)
    path, out = tmp_path / "chain.lmm", tmp_path / "chain.bvh"
    lmmfile.write(path, m)
    run_lmm("decompress", path, "--clip", "0", "--raw", path, "--out", out)
    assert out.stat().st_size < path.stat().st_size
    b = bvh.load(out)
    assert b.names == list(m.skeleton.names) and list(b.parents) == list(m.skeleton.parents)
