"""Latents at key frames: the format's rules (keys.py), the loader's checks, and the chain
finetune-keys -> export -> lmm compare on a tiny model."""
import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import walk4

from lmm_train import fit, keys, lmmfile, testmodel

CLIPS = [("a", 0, 23), ("b", 23, 24), ("c", 24, 61)]


def test_packed_fields_read_back_exactly():
    rng = np.random.default_rng(1)
    bits = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 3, 8], np.uint8)
    q = np.stack([rng.integers(0, 1 << int(b), size=37) for b in bits], axis=1)
    packed = keys.pack(q, bits)
    assert packed.size == (37 * int(bits.sum()) + 7) // 8
    np.testing.assert_array_equal(keys.unpack(packed, bits, 37), q)


@pytest.mark.parametrize("interpolation", list(keys.INTERPOLATIONS))
def test_keys_are_hit_exactly_and_straight_lines_stay_straight(interpolation):
    kf = keys.key_frames(CLIPS, 4)
    assert {0, 22, 23, 24, 60} <= set(kf.tolist())
    idx, w = keys.weights(61, kf, CLIPS, interpolation)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-6)
    on = np.isin(np.arange(61), kf)
    np.testing.assert_array_equal(w[on, 1], 1.0)
    # A latent moving at constant speed inside each clip is reproduced between the keys, by the
    # linear rule and by Catmull-Rom tangents (they are exact for straight lines).
    line = np.stack([np.arange(61) * 0.5, 3.0 - np.arange(61) * 0.25], axis=1).astype(np.float32)
    np.testing.assert_allclose(keys.interpolate(line[kf], idx, w), line, atol=1e-5)


def test_hermite_uses_neighbouring_keys_inside_a_clip_only():
    kf = keys.key_frames(CLIPS, 4)
    idx, w = keys.weights(61, kf, CLIPS, "hermite")
    f = 25  # just after clip c's first key: no key of clip b, a one-sided tangent from that key itself
    assert kf[idx[f, 0]] == kf[idx[f, 1]] == 24
    f = 30  # inside clip c: all four keys are clip c's
    assert all(24 <= kf[i] < 61 for i in idx[f]) and w[f, 0] != 0.0


def test_bits_go_where_they_lower_the_error_most():
    imp = np.array([1.0, 100.0, 1e-4, 10.0])
    bits = keys.allocate_bits(imp, 14)
    assert bits.sum() == 14 and bits.max() <= keys.MAX_BITS
    assert bits[1] >= bits[3] >= bits[0] >= bits[2]
    with pytest.raises(Exception, match="bits per key"):
        keys.allocate_bits(imp, 33)


def test_adaptive_keys_go_where_the_latent_bends_and_respect_the_gap():
    z = np.zeros((61, 2))
    z[:, 0] = np.arange(61) * 0.1      # a straight line: no key needed but for the gap
    z[40, 1] = 1.0                     # a spike in clip c
    kf = keys.adaptive_key_frames(z, CLIPS, np.array([1.0, 1.0]), tolerance=0.1, max_gap=16)
    assert {0, 22, 23, 24, 40, 60} <= set(kf.tolist())
    assert np.diff(kf).max() <= 16
    loose = keys.adaptive_key_frames(z, CLIPS, np.array([1.0, 1.0]), tolerance=2.0, max_gap=100)
    assert 40 not in loose and set(loose.tolist()) == {0, 22, 23, 24, 60}


def test_window_matrix_is_the_runtime_rule_on_one_clip():
    pos, m = keys.window_matrix(4, "hermite")
    assert m.shape == (13, 4) and list(pos) == [0, 4, 8, 12]
    np.testing.assert_allclose(m.sum(axis=1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(m[pos], np.eye(4))


def keyed_model(stride=4, interpolation="linear", bits=None, frames=61):
    m = testmodel.random_model(joints=4, z_size=5, hidden=(8,), frames=frames, seed=3)
    rng = np.random.default_rng(0)
    kf = keys.key_frames(CLIPS, stride) if stride else np.array([0, 10, 22, 23, 24, 40, 60])
    bits = np.array([8, 4, 0, 2, 5], np.uint8) if bits is None else bits
    values = rng.normal(size=(len(kf), 5)).astype(np.float32)
    scales, offsets = keys.grid(values, bits)
    m.database.clips, m.database.z = CLIPS, None
    m.database.z_keys = keys.encode(values, kf, CLIPS, stride, interpolation, bits, scales, offsets, frames)
    return m


def test_a_keyed_model_verifies_and_reports_its_keys(tmp_path, run_lmm):
    path = tmp_path / "m.lmm"
    lmmfile.write(path, keyed_model())
    run_lmm("verify", path)
    info = json.loads(run_lmm("info", path, "--json").stdout)
    k = info["database"]["z_keys"]
    assert info["format_version"] == lmmfile.KEYS_FORMAT_VERSION
    assert (k["stride"], k["interpolation"], k["bits_per_key"]) == (4, "linear", 19)
    assert k["bytes"] == lmmfile.read(path).database.z_keys.stored_bytes()


def _broken(m, **changes):
    m.database.z_keys = dataclasses.replace(m.database.z_keys, **changes)
    return m


BROKEN = {
    "9 bits": (lambda: _broken(keyed_model(), bits=np.array([9, 4, 0, 2, 5], np.uint8)), "has 9 bits"),
    "short data": (lambda: _broken(keyed_model(), data=keyed_model().database.z_keys.data[:-1]), "bytes of values"),
    "scale 0": (lambda: _broken(keyed_model(), scales=np.array([1, 0, 1, 1, 1], np.float32)), "scale 1 is 0"),
    "huge range": (lambda: _broken(keyed_model(), offsets=np.array([0, 0, 0, 0, 3e7], np.float32)), "spans"),
    "bit widths": (lambda: _broken(keyed_model(), bits=np.array([8, 4], np.uint8)), "bit widths, expected 5"),
    "mask size": (lambda: _broken(keyed_model(stride=0), mask=np.zeros(3, np.uint8)), "one bit per frame"),
    "clip edge": (lambda: _broken(keyed_model(stride=0), mask=np.packbits(
        np.isin(np.arange(61), [0, 10, 23, 24, 40, 60]).astype(np.uint8), bitorder="little")), "clip 0's first"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_broken_keys_are_refused_naming_the_field(case, tmp_path, run_lmm):
    make, message = BROKEN[case]
    path = tmp_path / "m.lmm"
    lmmfile.write(path, make())
    r = run_lmm("verify", path, check=False)
    assert r.returncode != 0 and "z_keys" in r.stderr and message in r.stderr, r.stderr


def test_keys_and_z_together_or_stride_keys_with_gaps_are_refused(tmp_path, run_lmm):
    m = keyed_model()
    m.database.z = lmmfile.Tensor(np.zeros((61, 5), np.float32))
    lmmfile.write(tmp_path / "both.lmm", m)
    r = run_lmm("verify", tmp_path / "both.lmm", check=False)
    assert r.returncode != 0 and "both z and z_keys" in r.stderr
    m = keyed_model()
    m.database.clips = [("a", 0, 23), ("c", 24, 61)]
    m.database.z_keys = keys.encode(np.zeros((len(keys.key_frames(m.database.clips, 4)), 5), np.float32),
                                    keys.key_frames(m.database.clips, 4), m.database.clips, 4, "linear",
                                    m.database.z_keys.bits, m.database.z_keys.scales, m.database.z_keys.offsets, 61)
    lmmfile.write(tmp_path / "gap.lmm", m)
    r = run_lmm("verify", tmp_path / "gap.lmm", check=False)
    assert r.returncode != 0 and "cover every frame in order" in r.stderr


TINY = dict(latent=8, compressor_hidden=[32, 32], decompressor_hidden=[48], batch=16, log_every=10,
            checkpoint_every=1000)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("keys")
    db = walk4(400)
    db.save(out / "db.npz")
    t = fit.Trainer(db, fit.FitConfig(iterations=150, **TINY), out / "fit", log=lambda m: None)
    t.run()
    from lmm_train.cli import main
    assert main(["export", str(out / "db.npz"), "--raw-only", "--out", str(out)]) == 0
    assert main(["finetune-keys", str(out / "db.npz"), str(out / "fit"), "--out", str(out / "ft"), "--iterations",
                 "40", "--stride", "4", "--bits", "24", "--interpolation", "hermite"]) == 0
    return out


def _export(tiny, name, *extra):
    from lmm_train.cli import main
    assert main(["export", str(tiny / "db.npz"), str(tiny / "ft"), "--out", str(tiny / name), "--no-raw", *extra]) == 0
    return tiny / name / "model.lmm"


def test_finetuned_keys_export_and_the_runtime_agrees_with_the_trainer(tiny, run_lmm):
    ck = fit.load_checkpoint(tiny / "ft" / "checkpoint.pt")
    assert ck["keys"]["stride"] == 4 and sum(ck["keys"]["bits"]) == 24 and ck["qat"]["x_dtype"] == "i8"
    model = _export(tiny, "plain")
    m = lmmfile.read(model)
    assert m.database.z is None and m.database.z_keys.interpolation == "hermite" and m.database.x.dtype == "i8"
    np.testing.assert_array_equal(m.database.z_keys.bits, ck["keys"]["bits"])
    cpp = json.loads(run_lmm("compare", model, tiny / "raw.lmm", "--json").stdout)
    r = subprocess.run([sys.executable, "-m", "lmm_train", "evaluate", str(model), str(tiny / "raw.lmm"), "--json"],
                       capture_output=True, text=True, check=True)
    py = json.loads(r.stdout)
    assert cpp["z_dtype"] == py["z_dtype"] == "keys"
    for key in ("latent_bytes", "database_bytes", "compressed_bytes"):
        assert cpp[key] == py[key], key
    assert cpp["latent_bytes"] == m.database.z_keys.stored_bytes()
    for key in ("mean_joint_error_cm", "max_joint_error_cm"):
        assert abs(py[key] - cpp[key]) < 0.01, key


def test_refining_the_keys_lowers_the_error_the_runtime_measures(tiny, run_lmm):
    plain = json.loads(run_lmm("compare", _export(tiny, "plain"), tiny / "raw.lmm", "--json").stdout)
    # The tail threshold above every error: the loss is the mean error (and a little of y's).
    refined = json.loads(run_lmm("compare", _export(tiny, "refined", "--refine-keys", "15", "--refine-tail", "1000"),
                                 tiny / "raw.lmm", "--json").stdout)
    assert refined["mean_joint_error_cm"] < plain["mean_joint_error_cm"]
    assert refined["latent_bytes"] == plain["latent_bytes"]


def test_adaptive_keys_export_as_a_mask_the_runtime_reads(tiny, run_lmm):
    model = _export(tiny, "adaptive", "--adaptive-keys", "0.5")
    k = lmmfile.read(model).database.z_keys
    assert k.stride == 0 and k.mask is not None
    info = json.loads(run_lmm("info", model, "--json").stdout)["database"]["z_keys"]
    assert info["stride"] == 0 and info["keys"] == int(np.unpackbits(k.mask).sum())
    cpp = json.loads(run_lmm("compare", model, tiny / "raw.lmm", "--json").stdout)
    r = subprocess.run([sys.executable, "-m", "lmm_train", "evaluate", str(model), str(tiny / "raw.lmm"), "--json"],
                       capture_output=True, text=True, check=True)
    assert abs(json.loads(r.stdout)["mean_joint_error_cm"] - cpp["mean_joint_error_cm"]) < 0.01


def test_other_keys_than_the_trained_ones_are_allocated_at_export(tiny):
    m = lmmfile.read(_export(tiny, "other", "--key-stride", "8", "--key-bits", "16", "--interpolation", "linear"))
    k = m.database.z_keys
    assert (k.stride, k.interpolation, int(k.bits.sum())) == (8, "linear", 16)
    assert m.metadata["z_storage"].endswith("refined 0 steps") and "allocated at export" in m.metadata["z_storage"]


def test_corrections_bound_every_frame_and_the_runtime_agrees(tiny, run_lmm):
    plain = json.loads(run_lmm("compare", _export(tiny, "plain"), tiny / "raw.lmm", "--json").stdout)
    bound = plain["p99_joint_error_cm"]  # some frames are further off than this
    model = _export(tiny, "bounded", "--max-error", str(bound))
    cpp = json.loads(run_lmm("compare", model, tiny / "raw.lmm", "--json").stdout)
    assert cpp["max_joint_error_cm"] <= bound + 1e-3 < plain["max_joint_error_cm"]
    m = lmmfile.read(model)
    c = m.database.y_corrections
    assert cpp["corrected_frames"] == c.frames.size > 0 and cpp["correction_bytes"] == c.stored_bytes()
    assert cpp["latent_bytes"] == plain["latent_bytes"]
    r = subprocess.run([sys.executable, "-m", "lmm_train", "evaluate", str(model), str(tiny / "raw.lmm"), "--json"],
                       capture_output=True, text=True, check=True)
    py = json.loads(r.stdout)
    assert py["correction_bytes"] == cpp["correction_bytes"] and py["compressed_bytes"] == cpp["compressed_bytes"]
    assert abs(py["max_joint_error_cm"] - cpp["max_joint_error_cm"]) < 0.01


def corrected_model():
    from lmm_train import corrections
    m = keyed_model()
    y_size = m.y_layout.size
    rng = np.random.default_rng(2)
    y = rng.normal(size=(61, y_size)).astype(np.float32)
    m.database.y_corrections = corrections.correct(y, y + 0.01 * rng.normal(size=y.shape), np.array([3, 7, 40]))
    return m


def _broken_fix(**changes):
    m = corrected_model()
    m.database.y_corrections = dataclasses.replace(m.database.y_corrections, **changes)
    return m


BROKEN_FIXES = {
    "order": (lambda: _broken_fix(frames=np.array([3, 40, 7], np.uint32)), "frames must ascend"),
    "past the end": (lambda: _broken_fix(frames=np.array([3, 7, 61], np.uint32)), "frame 61 is past"),
    "scale": (lambda: _broken_fix(scales=np.array([1, -1, 1], np.float32)), "scale 1 is -1"),
    "columns": (lambda: _broken_fix(column_scales=np.ones(3, np.float32)), "column scales, expected"),
    "-128": (lambda: _broken_fix(values=np.full_like(corrected_model().database.y_corrections.values, -128)),
             "expected -127 to 127"),
}


@pytest.mark.parametrize("case", list(BROKEN_FIXES))
def test_broken_corrections_are_refused_naming_the_field(case, tmp_path, run_lmm):
    make, message = BROKEN_FIXES[case]
    lmmfile.write(tmp_path / "m.lmm", make())
    r = run_lmm("verify", tmp_path / "m.lmm", check=False)
    assert r.returncode != 0 and "y_corrections" in r.stderr and message in r.stderr, r.stderr
    lmmfile.write(tmp_path / "ok.lmm", corrected_model())
    run_lmm("verify", tmp_path / "ok.lmm")


def test_the_trainers_bit_limit_is_the_loaders():
    import re
    from conftest import REPO
    text = (REPO / "lib/format/bounds.h").read_text()
    assert int(re.search(r"kMaxKeyBits = (\d+);", text).group(1)) == keys.MAX_BITS
    with pytest.raises(Exception, match="bits per key"):
        keys.allocate_bits(np.ones(4), 4 * keys.MAX_BITS + 1)


def test_export_compresses_another_database_than_the_fits(tiny, tmp_path, run_lmm):
    from lmm_train.cli import main
    other = walk4(150)
    other.save(tmp_path / "other.npz")
    assert main(["export", str(tmp_path / "other.npz"), str(tiny / "fit"), "--out", str(tmp_path), "--compact"]) == 0
    m = lmmfile.read(tmp_path / "model.lmm")
    assert m.database.frames == other.frames and m.database.z.rows == other.frames
    run_lmm("compare", tmp_path / "model.lmm", tmp_path / "raw.lmm")
