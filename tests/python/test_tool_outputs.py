"""Tools never destroy their inputs or what their --out names: an output that is an input is
refused, and one that exists but is not a regular file (a device, a FIFO) is left untouched."""
import os
import stat

from lmm_train import testmodel, lmmfile


def _model(tmp_path):
    m = testmodel.random_model(joints=5, z_size=4, hidden=(8,), frames=20, seed=3, with_y=True)
    path = tmp_path / "m.lmm"
    lmmfile.write(path, m)
    return path


def test_decompress_refuses_to_write_over_its_inputs(tmp_path, run_lmm):
    model = _model(tmp_path)
    before = model.read_bytes()
    for extra in ([], ["--raw", str(model)]):
        r = run_lmm("decompress", model, "--clip", "0", "--out", model, *extra, check=False)
        assert r.returncode == 2 and "is one of the inputs" in r.stderr, r.stderr
    link = tmp_path / "link.lmm"
    link.symlink_to(model)
    r = run_lmm("decompress", model, "--clip", "0", "--out", link, check=False)
    assert r.returncode == 2 and model.read_bytes() == before and link.is_symlink()


def test_an_output_that_is_not_a_regular_file_is_left_alone(tmp_path, run_lmm):
    model = _model(tmp_path)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    r = run_lmm("decompress", model, "--clip", "0", "--out", fifo, check=False)
    assert r.returncode != 0 and "not a regular file" in r.stderr, r.stderr
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and not list(tmp_path.glob("fifo.tmp*"))


def test_import_holden_refuses_to_write_over_its_input(tmp_path, run_lmm):
    src = tmp_path / "net.bin"
    src.write_bytes(b"\0" * 64)
    r = run_lmm("import-holden", src, src, check=False)
    assert r.returncode == 2 and "refusing to overwrite" in r.stderr and src.read_bytes() == b"\0" * 64


def test_info_json_escapes_names_that_are_not_utf8(tmp_path, run_lmm):
    import json
    path = _model(tmp_path)
    m = lmmfile.read(path)
    name = m.skeleton.names[1].encode()
    data = bytearray(path.read_bytes())
    k = data.find(name)
    assert k > 0
    data[k] = 0xFF  # a byte no UTF-8 text holds
    data[k + 1:k + 3] = b"\xe2\x82"  # and a truncated three-byte sequence
    bad = tmp_path / "bad.lmm"
    bad.write_bytes(bytes(data))
    r = run_lmm("info", "--json", bad)
    names = json.loads(r.stdout)["skeleton"]["names"]  # valid JSON, each bad byte as U+FFFD
    assert names[1] == "\ufffd\ufffd\ufffd" + m.skeleton.names[1][3:] and names[2] == m.skeleton.names[2]
