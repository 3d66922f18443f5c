"""lmm import-holden: the reference implementation's network files as lmm models."""
import struct

import numpy as np
import pytest

from lmm_train import data, lmmfile

HOLDEN = data.REPO.parent / "shared" / "anchors" / "holden-lmm"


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
    for _ in range(struct.unpack_from("<I", b, o)[0] if (o := o + 4) else 0):
        pass
    o -= 4
    count = struct.unpack_from("<I", b, o)[0]
    o += 4
    for _ in range(count):
        r, c = struct.unpack_from("<II", b, o)
        o += 8
        w = np.frombuffer(b, np.float32, r * c, o).reshape(r, c)
        o += 4 * r * c
        layers.append((w, arr()))
    return means, layers


@pytest.mark.parametrize("name,role", [("decompressor", "decompressor"), ("stepper", "stepper"), ("projector", "projector")])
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
