"""lmm import-holden: the reference implementation's network files as lmm models."""
import struct

import numpy as np
import pytest

from lmm_train import data, lmmfile

HOLDEN = data.REPO.parent / "shared" / "anchors" / "holden-lmm"
REFERENCE_FPS = 60.0  # the reference database (LaFAN1 at 60 Hz): its stepper steps 1/60 s


def read_bin(path):
    b = path.read_bytes()
    o = 0

    def arr():
        nonlocal o
        n = struct.unpack_from("<I", b, o)[0]
        o += 4
        a = np.frombuffer(b, np.float32, n, o)
        o += 4 * n
        return a
    means = [arr() for _ in range(4)]
    layers = []
    count = struct.unpack_from("<I", b, o)[0]
    o += 4
    for _ in range(count):
        r, c = struct.unpack_from("<II", b, o)
        o += 8
        w = np.frombuffer(b, np.float32, r * c, o).reshape(r, c)
        o += 4 * r * c
        layers.append((w, arr()))
    return means, layers


@pytest.mark.parametrize("name,role", [("decompressor", "decompressor"), ("stepper", "stepper"),
                                       ("projector", "projector")])
def test_import_keeps_every_weight(tmp_path, run_lmm, name, role):
    src = HOLDEN / f"{name}.bin"
    if not src.exists():
        pytest.fail(f"{src} missing")
    out = tmp_path / f"{name}.lmm"
    run_lmm("import-holden", src, out)
    m = lmmfile.read(out)
    net = m.network(role)
    means, layers = read_bin(src)
    assert len(net.layers) == len(layers)
    for got, (w, b) in zip(net.layers, layers):
        np.testing.assert_array_equal(got.weight.data, w.T)   # input-major -> [outputs, inputs]
        np.testing.assert_array_equal(got.bias, b)
    np.testing.assert_array_equal(net.input_mean, means[0])
    assert [l.activation for l in net.layers] == ["relu"] * (len(layers) - 1) + ["none"]


def test_truncated_reference_file_is_refused(tmp_path, run_lmm):
    cut = tmp_path / "cut.bin"
    cut.write_bytes((HOLDEN / "decompressor.bin").read_bytes()[:5000])
    r = run_lmm("import-holden", cut, tmp_path / "o.lmm", check=False)
    assert r.returncode == 1 and "truncated" in r.stderr and not (tmp_path / "o.lmm").exists()


def reference_evaluate(means, layers, x):
    """The reference implementation's arithmetic, in float64 from the raw .bin: normalise the input
    (dividing only where the std is non-zero, as the reference does), x @ W + b per layer (W is
    input-major) with ReLU between layers, then output * std + mean (std 0: always the mean)."""
    in_mean, in_std, out_mean, out_std = (m.astype(np.float64) for m in means)
    v = x.astype(np.float64) - in_mean
    v = np.divide(v, in_std, out=v, where=in_std != 0)
    for i, (w, b) in enumerate(layers):
        v = v @ w.astype(np.float64) + b
        if i + 1 < len(layers):
            v = np.maximum(v, 0.0)
    return v * out_std + out_mean


@pytest.mark.parametrize("name", ["decompressor", "stepper", "projector"])
def test_imported_network_evaluates_as_the_reference(tmp_path, run_lmm, name):
    """The runtime, run through `lmm eval` on the imported model, computes what the reference
    computes from its own file, on random rows and on rows near the input mean. Outputs of std 0
    (the decompressor's 331, 333, 335, and 100 more of std near 1e-15) are exactly their
    mean: import-holden used to store std 1 there, which gave the untrained raw network output
    instead."""
    src = HOLDEN / f"{name}.bin"
    model = tmp_path / f"{name}.lmm"
    run_lmm("import-holden", src, model)
    means, layers = read_bin(src)
    in_mean, in_std, out_mean, out_std = means
    scale = np.where(in_std > 0, in_std, 1.0)
    rng = np.random.default_rng(1234)
    # Plausible inputs: the file's own normalisation says where the data lies.
    rows = np.concatenate([in_mean + scale * rng.normal(size=(64, len(in_mean))),
                           in_mean + 0.05 * scale * rng.normal(size=(16, len(in_mean)))]).astype("<f4")
    inp, out = tmp_path / "in.f32", tmp_path / "out.f32"
    rows.tofile(inp)
    r = run_lmm("eval", model, inp, out, "--role", name)
    assert f"eval: {len(rows)} rows" in r.stderr
    got = np.fromfile(out, "<f4").reshape(len(rows), -1)
    want = reference_evaluate(means, layers, rows)
    if name == "stepper":  # the reference's controller adds dt * output (per-second velocities); lmm
        want = want / REFERENCE_FPS  # stores the per-frame delta
    assert got.shape == want.shape == (len(rows), len(out_mean))
    # float32 runtime against float64: 1e-4 absolute, or relative where |value| > 1.
    err = np.abs(got - want) / np.maximum(1.0, np.abs(want))
    assert err.max() < 1e-4, f"worst {err.max():.3g} at {np.unravel_index(err.argmax(), err.shape)}"
    if name == "decompressor":
        assert list(np.flatnonzero(out_std == 0)) == [331, 333, 335]
    # 0, or a rounding error of it (the decompressor's bone offsets: 1.3e-15 and up), is below the
    # loader's smallest scale (lib/format/bounds.h kMinScale): stored as 0, the output is its mean.
    zero = np.flatnonzero(out_std < 1e-12)
    for c in zero:
        assert np.all(got[:, c] == out_mean[c]), f"output {c} (std 0) is not its mean {out_mean[c]}"


def test_zero_length_arrays_are_refused(tmp_path, run_lmm):
    # Every array empty and one 0 x 0 layer: a clear error (an empty array once memcpy'd from null).
    empty = tmp_path / "empty.bin"
    empty.write_bytes(struct.pack("<IIII", 0, 0, 0, 0) + struct.pack("<III", 1, 0, 0) + struct.pack("<I", 0))
    r = run_lmm("import-holden", empty, tmp_path / "o.lmm", check=False)
    assert r.returncode == 1 and "empty.bin" in r.stderr and not (tmp_path / "o.lmm").exists(), r.stderr
