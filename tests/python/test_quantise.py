"""Quantisation: weights, activations, database storage, QAT, and the emulation's agreement
with the C++ runtime."""
import json
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import walk4

from lmm_train import arith, evaluate, lmmfile, quantise, testmodel


def test_weight_quantisation_scale_choice_and_zero_channels():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(6, 40)).astype(np.float32)
    w[2] = 0.0
    q, s = arith.quantise_weights(w)
    assert q.dtype == np.int8 and np.abs(q).max() == 127 and q.min() >= -127
    np.testing.assert_allclose(s[[0, 1, 3]], np.abs(w[[0, 1, 3]]).max(axis=1) / 127, rtol=1e-6)
    assert s[2] == 1.0 and np.all(q[2] == 0)
    err = np.abs(q * s[:, None] - w)
    assert np.all(err <= s[:, None] / 2 + 1e-7)


def test_scales_are_floored_at_the_runtimes_bound():
    text = (Path(__file__).resolve().parents[2] / "lib/format/bounds.h").read_text()
    m = re.search(r"kMinScale = ([\d.e+-]+)f, kMaxScale = ([\d.e+-]+)f", text)
    assert m and float(m.group(1)) == arith.MIN_SCALE
    w = np.array([[1e-20, -1e-21], [1.0, 0.5]], np.float32)  # a row of tiny weights: its scale floored
    q, s = arith.quantise_weights(w)
    assert s[0] == np.float32(arith.MIN_SCALE) and s[1] == np.float32(1 / 127) and np.all(q[0] == 0)
    v = np.array([[0.0, 1.0], [1e-30, 2.0]], np.float32)  # a column spanning 1e-30
    _, cs, _ = arith.quantise_columns(v, 127)
    assert cs[0] == np.float32(arith.MIN_SCALE)
    assert arith.MIN_SCALE <= quantise.calibrate_scale(np.zeros(10, np.float32), 100, signed=True)


def test_activation_calibration_and_clipping():
    v = np.concatenate([np.linspace(-1, 1, 10001), [50.0]]).astype(np.float32)
    s = quantise.calibrate_scale(v, 99.9, signed=True)
    assert abs(s * 127 - 1.0) < 0.01  # the outlier does not set the scale
    assert quantise.calibrate_scale(v, 100, signed=True) * 127 == pytest.approx(50.0)
    relu = quantise.calibrate_scale(np.array([-5.0, 0.0, 1.0, 2.0], np.float32), 100, signed=False)
    assert relu * 127 == pytest.approx(2.0)


@pytest.mark.parametrize("dtype,levels", [("i8", 127), ("i4", 7)])
def test_database_storage_round_trips(dtype, levels):
    rng = np.random.default_rng(1)
    v = (rng.normal(size=(500, 9)) * np.arange(1, 10) + np.arange(9)).astype(np.float32)
    v[:, 4] = 3.0  # a constant column
    t = quantise.store(v, dtype)
    assert t.dtype == dtype and t.scale_axis == "col" and np.abs(t.data).max() <= levels
    err = np.abs(t.dequantised() - v)
    assert np.all(err <= t.scales / 2 + 1e-5)
    assert np.all(err[:, 4] < 1e-6)
    h = quantise.store(v, "f16")
    np.testing.assert_allclose(h.dequantised(), v, rtol=1e-3)


def test_ptq_emulation_is_close_to_float_and_matches_the_runtime(tmp_path, run_lmm):
    m = testmodel.random_model(joints=23, z_size=32, hidden=(512,), frames=400, seed=3, with_y=True)
    net = m.network("decompressor")
    inputs = np.concatenate([m.database.x.data, m.database.z.data], axis=1)
    q = quantise.quantise_network(net, inputs)
    assert [l.input_quant.qmin for l in q.layers] == [-127, 0]
    y_float = arith.evaluate(net, inputs)
    y_int8 = arith.forward(q, inputs, "int8")
    rel = np.abs(y_int8 - y_float).mean() / np.abs(y_float).mean()
    assert rel < 0.05
    # The runtime computes the same bits: compare both against y stored as the "raw" database.
    m8 = lmmfile.ModelFile(**{**m.__dict__, "networks": [q]})
    m8.database.y = lmmfile.Tensor(y_int8)
    lmmfile.write(tmp_path / "m8.lmm", m8)
    out = json.loads(run_lmm("compare", tmp_path / "m8.lmm", tmp_path / "m8.lmm", "--json").stdout)
    assert out["max_joint_error_cm"] == 0.0 and out["weights_dtype"] == "int8"


def test_float_first_layer_and_bias_correction(tmp_path, run_lmm):
    m = testmodel.random_model(joints=23, z_size=32, hidden=(512,), frames=400, seed=4, with_y=True)
    net = m.network("decompressor")
    inputs = np.concatenate([m.database.x.data, m.database.z.data], axis=1)
    y_float = arith.evaluate(net, inputs)

    def error(q):
        return np.abs(arith.forward(q, inputs, "int8") - y_float).mean()

    plain = quantise.quantise_network(net, inputs, bias_correction=False)
    corrected = quantise.quantise_network(net, inputs)
    mixed = quantise.quantise_network(net, inputs, float_first=True)
    assert [l.weight.dtype for l in mixed.layers] == ["f32", "i8"] and mixed.layers[0].input_quant is None
    assert error(corrected) < error(plain)
    assert error(mixed) < error(corrected)
    assert evaluate.weights_dtype(mixed) == "float32+int8" and evaluate.weights_dtype(plain) == "int8"
    # The runtime agrees up to the float layer's rounding, which may move a next-layer input by one
    # step (here 1 of 204,800, in one frame: each kernel path sums in its own order).
    m8 = lmmfile.ModelFile(**{**m.__dict__, "networks": [mixed]})
    m8.database.y = lmmfile.Tensor(arith.forward(mixed, inputs, "int8"))
    lmmfile.write(tmp_path / "m8.lmm", m8)
    out = json.loads(run_lmm("compare", tmp_path / "m8.lmm", tmp_path / "m8.lmm", "--json").stdout)
    assert out["weights_dtype"] == "float32+int8"
    assert out["mean_joint_error_cm"] < 0.02


@pytest.mark.parametrize("all_int8", [False, True])
def test_qat_finetune_and_int8_export(tmp_path, run_lmm, all_int8):
    from lmm_train import fit
    from lmm_train.cli import main
    db = walk4(300)
    db.save(tmp_path / "db.npz")
    cfg = fit.FitConfig(iterations=60, latent=8, compressor_hidden=[32], decompressor_hidden=[48], batch=16,
                        log_every=10, checkpoint_every=1000)
    t = fit.Trainer(db, cfg, tmp_path / "fit", log=lambda m: None)
    t.run()
    np.save(tmp_path / "fit" / "latent.npy", t.encode_all())
    flag = ["--all-int8"] if all_int8 else []
    assert main(["finetune", str(tmp_path / "db.npz"), str(tmp_path / "fit"), "--out", str(tmp_path / "qat"),
                 "--iterations", "40", "--x-dtype", "i8", "--z-dtype", "i4"] + flag) == 0
    assert main(["export", str(tmp_path / "db.npz"), str(tmp_path / "qat"), "--out", str(tmp_path / "out"),
                 "--x-dtype", "i8", "--z-dtype", "i4"]) == 0
    m = lmmfile.read(tmp_path / "out" / "model.lmm")
    dec = m.network("decompressor")
    assert [l.weight.dtype for l in dec.layers] == (["i8", "i8"] if all_int8 else ["f32", "i8"])
    assert "quantisation-aware" in dec.layers[-1].input_quant.calibration
    assert m.database.x.dtype == "i8" and m.database.z.dtype == "i4"
    py = evaluate.summary(m, lmmfile.read(tmp_path / "out" / "raw.lmm"))
    cpp = json.loads(run_lmm("compare", tmp_path / "out" / "model.lmm", tmp_path / "out" / "raw.lmm", "--json").stdout)
    for k in ("mean_joint_error_cm", "p99_joint_error_cm", "max_joint_error_cm"):
        assert abs(py[k] - cpp[k]) < 1e-4, k  # the same bits; only the error statistics' summation differs
    assert py["compressed_bytes"] == cpp["compressed_bytes"]
