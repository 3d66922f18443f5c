"""The x and y layouts come from schemas/layouts.json, and every slice goes through a name."""
import json

import numpy as np
import pytest

from lmm_train import layouts


def test_layouts_follow_the_table():
    table = json.loads(layouts.TABLE.read_text())
    x = layouts.feature_layout()
    assert [n for n, _, _ in x.segments] == [e["name"] for e in table["feature"]]
    assert x.size == sum(e["size"] for e in table["feature"]) == 27
    # Every feature has its matching weight (the reference's: feet 0.75, trajectory directions 1.5).
    weights = layouts.matcher_weights()
    assert set(weights) == {n for n, _, _ in x.segments} and all(w > 0 for w in weights.values())
    assert weights["left_foot_position"] == 0.75 and weights["trajectory_direction"] == 1.5
    y = layouts.pose_layout(23)
    assert [n for n, _, _ in y.segments] == [e["name"] for e in table["pose"]]
    assert y.size == 338  # the reference implementation's pose vector
    offsets = [o for _, o, _ in y.segments]
    sizes = [s for _, _, s in y.segments]
    assert offsets == list(np.cumsum([0] + sizes[:-1]))
    assert layouts.character_layout(23).size == 15 * 22


@pytest.mark.parametrize("joints", [1, 2, 5, 23])
def test_joints_from_pose_size(joints):
    assert layouts.joints_from_pose_size(layouts.pose_layout(joints).size) == joints


def test_joints_from_pose_size_refuses_other_sizes():
    with pytest.raises(ValueError):
        layouts.joints_from_pose_size(layouts.pose_layout(5).size + 1)
    with pytest.raises(ValueError):
        layouts.joints_from_pose_size(3)


def test_pack_then_segment_gives_the_parts_back():
    rng = np.random.default_rng(0)
    joints, frames = 6, 4
    L = layouts.pose_layout(joints)
    per_joint = {e["name"]: e["per_joint"] for e in layouts.table()["pose"] if "per_joint" in e}
    parts = {}
    for name, _, size in L.segments:
        shape = (frames, joints - 1, per_joint[name]) if name in per_joint else (frames, size)
        parts[name] = rng.normal(size=shape)
    y = layouts.pack(parts, L)
    assert y.shape == (frames, L.size)
    for name, part in parts.items():
        np.testing.assert_array_equal(layouts.segment(y, L, name), part)
    np.testing.assert_array_equal(layouts.rotations(y, L).reshape(frames, joints - 1, -1), parts[layouts.ROTATION])
    # a view: writing through it writes y
    layouts.segment(y, L, "contacts")[:] = 7.0
    assert np.all(y[:, L.segment("contacts")] == 7.0)


def test_pack_works_on_torch_tensors_and_checks_its_parts():
    torch = pytest.importorskip("torch")
    X = layouts.feature_layout()
    parts = {n: torch.full((2, s), float(i)) for i, (n, _, s) in enumerate(X.segments)}
    x = layouts.pack(parts, X)
    assert isinstance(x, torch.Tensor) and x.shape == (2, X.size)
    assert torch.equal(layouts.segment(x, X, "hip_velocity"), parts["hip_velocity"])
    with pytest.raises(KeyError):
        layouts.pack({k: v for k, v in parts.items() if k != "hip_velocity"}, X)
    with pytest.raises(ValueError):
        layouts.pack({**parts, "hip_velocity": torch.zeros(2, 4)}, X)
    with pytest.raises(ValueError):
        layouts.segment(torch.zeros(2, X.size + 1), X, "hip_velocity")
