"""Python writer -> C++ loader round trip, and the Python reader."""
import json

import numpy as np
import pytest

from lmm_train import arith, lmmfile, testmodel


def test_info_json_reports_what_python_wrote(tmp_path, run_lmm):
    m = testmodel.random_model(joints=23, z_size=32, hidden=(512,), frames=321, seed=7)
    path = tmp_path / "m.lmm"
    size = lmmfile.write(path, m)
    info = json.loads(run_lmm("info", "--json", path).stdout)
    assert info["file_bytes"] == size == path.stat().st_size
    assert info["feature_size"] == 27 and info["pose_size"] == 338 and info["latent_size"] == 32
    assert info["skeleton"]["joints"] == 23
    assert info["skeleton"]["names"] == m.skeleton.names
    (net,) = info["networks"]
    assert net["role"] == "decompressor"
    layers = [(l["inputs"], l["outputs"], l["activation"]) for l in net["layers"]]
    assert layers == [(59, 512, "relu"), (512, 338, "none")]
    assert net["parameter_bytes"] == m.networks[0].parameter_bytes()
    assert net["multiply_adds"] == 59 * 512 + 512 * 338
    assert info["database"]["frames"] == 321
    assert info["database"]["x"]["bytes"] == 321 * 27 * 4
    assert info["database"]["z"]["bytes"] == 321 * 32 * 4
    assert info["database"]["y"]["present"] is False
    assert {d["key"]: d["value"] for d in info["metadata"]}["seed"] == "7"


def test_verify_accepts_good_and_names_the_problem_in_bad(tmp_path, run_lmm):
    m = testmodel.random_model(joints=4, z_size=3, hidden=(8,), frames=4, seed=1)
    good = tmp_path / "good.lmm"
    lmmfile.write(good, m)
    assert "ok" in run_lmm("verify", good).stdout
    m.networks[0].layers[0].bias = m.networks[0].layers[0].bias[:-1]
    bad = tmp_path / "bad.lmm"
    lmmfile.write(bad, m)
    r = run_lmm("verify", bad, check=False)
    assert r.returncode == 1
    assert "decompressor layer 1: bias has 7 values, expected 8" in r.stderr
    data = good.read_bytes()
    (tmp_path / "cut.lmm").write_bytes(data[: len(data) // 2])
    r = run_lmm("verify", tmp_path / "cut.lmm", check=False)
    assert r.returncode == 1 and "truncated" in r.stderr


def test_vectors_are_64_byte_aligned(tmp_path):
    m = testmodel.random_model(joints=5, z_size=4, hidden=(16,), frames=9, seed=2)
    data = lmmfile.to_bytes(m)
    view = lmmfile.from_bytes(data)
    assert len(data) % 64 == 0
    # Find the weight bytes of layer 2 in the buffer: they must start at 0 mod 64.
    w = m.networks[0].layers[1].weight.data.astype("<f4").tobytes()
    at = data.find(w)
    assert at > 0 and at % 64 == 0
    x = m.database.x.data.astype("<f4").tobytes()
    assert data.find(x) % 64 == 0
    np.testing.assert_array_equal(view.networks[0].layers[1].weight.data, m.networks[0].layers[1].weight.data)


def test_python_reader_round_trips_every_dtype(tmp_path):
    rng = np.random.default_rng(0)
    m = testmodel.random_model(joints=4, z_size=3, hidden=(8,), frames=6, seed=3)
    q = rng.integers(-127, 128, size=(6, 27)).astype(np.int8)
    m.database.x = lmmfile.Tensor(q, "i8", scales=rng.uniform(0.1, 1, 27).astype(np.float32),
                                  offsets=rng.normal(size=27).astype(np.float32), scale_axis="col")
    q4 = rng.integers(-8, 8, size=(6, 3)).astype(np.int8)
    m.database.z = lmmfile.Tensor(q4, "i4", scales=np.ones(3, np.float32), scale_axis="col")
    y = rng.normal(size=(6, m.y_layout.size)).astype(np.float16)
    m.database.y = lmmfile.Tensor(y, "f16")
    lmmfile.write(tmp_path / "m.lmm", m)
    back = lmmfile.read(tmp_path / "m.lmm")
    np.testing.assert_array_equal(back.database.x.data, q)
    np.testing.assert_array_equal(back.database.z.data, q4)
    np.testing.assert_array_equal(back.database.y.data, y)
    np.testing.assert_allclose(back.database.x.dequantised(), m.database.x.dequantised())
    assert back.skeleton.names == m.skeleton.names
    np.testing.assert_array_equal(back.skeleton.parents, m.skeleton.parents)


def test_write_is_atomic(tmp_path, monkeypatch):
    m = testmodel.random_model(joints=4, z_size=3, hidden=(8,), seed=4)
    path = tmp_path / "m.lmm"
    lmmfile.write(path, m)
    before = path.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")
    monkeypatch.setattr(lmmfile.os, "fsync", boom)
    with pytest.raises(OSError):
        lmmfile.write(path, testmodel.random_model(joints=4, z_size=3, hidden=(8,), seed=5))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.lmm"]


def test_an_output_std_of_zero_is_the_mean_an_input_std_of_zero_is_refused(tmp_path, run_lmm):
    m = testmodel.random_model(joints=4, z_size=3, hidden=(8,), frames=4, seed=1)
    net = m.networks[0]
    net.output_std[[0, 5]] = 0.0
    ok = tmp_path / "zero_out.lmm"
    lmmfile.write(ok, m)
    assert "ok" in run_lmm("verify", ok).stdout
    inputs = np.random.default_rng(0).normal(size=(6, net.layers[0].weight.data.shape[1])).astype(np.float32)
    (tmp_path / "in.f32").write_bytes(inputs.tobytes())
    run_lmm("eval", ok, tmp_path / "in.f32", tmp_path / "out.f32")
    out = np.fromfile(tmp_path / "out.f32", np.float32).reshape(6, -1)
    np.testing.assert_array_equal(out[:, [0, 5]], np.broadcast_to(net.output_mean[[0, 5]], (6, 2)))
    np.testing.assert_allclose(out, arith.evaluate(lmmfile.read(ok).networks[0], inputs), atol=1e-5)
    net.output_std[0], net.input_std[2] = 1.0, 0.0
    bad = tmp_path / "zero_in.lmm"
    lmmfile.write(bad, m)
    r = run_lmm("verify", bad, check=False)
    assert r.returncode == 1 and "decompressor input std 2 is 0, expected a number in [1e-12, 1e+12]" in r.stderr
