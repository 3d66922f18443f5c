"""lmm compare's tail figures (p99.9, per joint, worst frames, per clip) and lmm eval."""
import json

import numpy as np
import pytest

from lmm_train import arith, evaluate, lmmfile, testmodel

CLIPS = [("walk", 0, 40), ("run", 40, 75), ("idle", 75, 90)]


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    """A random decompressor whose database y is random too: large, uneven errors, three clips."""
    m = testmodel.random_model(joints=7, z_size=4, hidden=(16,), frames=90, seed=11, with_y=True)
    m.database.clips = list(CLIPS)
    path = tmp_path_factory.mktemp("compare") / "m.lmm"
    lmmfile.write(path, m)
    return m, path


def test_compare_reports_the_tail(model, run_lmm):
    m, path = model
    out = json.loads(run_lmm("compare", path, path, "--json", "--worst", "5").stdout)
    for key in ("p999_joint_error_cm", "per_joint", "worst_frames", "per_clip"):
        assert key in out
    names = m.skeleton.names
    assert [p["joint"] for p in out["per_joint"]] == names[1:]
    for p in out["per_joint"]:
        assert set(p) == {"joint", "mean_cm", "p99_cm", "max_cm", "mean_deg", "p99_deg"}
        assert 0 <= p["mean_cm"] <= p["max_cm"] and p["p99_cm"] <= p["max_cm"]
    assert max(p["max_cm"] for p in out["per_joint"]) == pytest.approx(out["max_joint_error_cm"])

    worst = out["worst_frames"]
    assert len(worst) == 5
    errors = [w["error_cm"] for w in worst]
    assert errors == sorted(errors, reverse=True)
    assert errors[0] == out["max_joint_error_cm"]
    starts = {n: s for n, s, _ in CLIPS}
    for w in worst:
        assert set(w) == {"clip", "frame", "database_frame", "joint", "error_cm"}
        assert w["clip"] in starts and w["frame"] + starts[w["clip"]] == w["database_frame"]
        assert w["joint"] in names[1:]

    clips = out["per_clip"]
    assert [(c["clip"], c["frames"]) for c in clips] == [(n, e - s) for n, s, e in CLIPS]
    assert max(c["max_cm"] for c in clips) == out["max_joint_error_cm"]
    assert all(c["p999_cm"] <= c["max_cm"] for c in clips)
    assert out["p99_joint_error_cm"] <= out["p999_joint_error_cm"] <= out["max_joint_error_cm"]


def test_compare_agrees_with_the_trainer(model, run_lmm):
    """The trainer's evaluate emits the same keys; every figure agrees within 0.01 cm (degrees)."""
    m, path = model
    cpp = json.loads(run_lmm("compare", path, path, "--json", "--worst", "5").stdout)
    py = evaluate.summary(m, m, worst=5)

    def same(a, b, where):
        if isinstance(a, dict):
            for k in a:
                assert k in b, f"{where}{k} missing from lmm compare"
                same(a[k], b[k], f"{where}{k}.")
        elif isinstance(a, list):
            assert len(a) == len(b), where
            for i, (u, v) in enumerate(zip(a, b)):
                same(u, v, f"{where}{i}.")
        elif isinstance(a, float):
            assert abs(a - b) < 0.01, f"{where}: {a} != {b}"
        else:
            assert a == b, f"{where}: {a} != {b}"
    same(py, cpp, "")


def test_compare_without_worst_and_as_text(model, run_lmm):
    _, path = model
    out = json.loads(run_lmm("compare", path, path, "--json").stdout)
    assert "per_joint" in out and "worst_frames" not in out and "per_clip" not in out
    text = run_lmm("compare", path, path, "--worst", "2").stdout
    assert "p99.9" in text and "joint6" in text and "worst frames" in text and "run:" in text


@pytest.mark.parametrize("bad", ["-1", "x", "1.5", ""])
def test_compare_refuses_a_bad_worst(model, run_lmm, bad):
    _, path = model
    r = run_lmm("compare", path, path, "--worst", bad, check=False)
    assert r.returncode == 2 and "--worst" in r.stderr


def test_compare_refuses_nothing_to_compare(tmp_path, run_lmm):
    one = tmp_path / "one_joint.lmm"
    lmmfile.write(one, testmodel.random_model(joints=1, z_size=4, hidden=(8,), frames=5, seed=1, with_y=True))
    r = run_lmm("compare", one, one, check=False)
    assert r.returncode == 1 and str(one) in r.stderr and "simulation bone" in r.stderr
    m = testmodel.random_model(joints=4, z_size=4, hidden=(8,), frames=1, seed=1, with_y=True)
    m.database.frames, m.database.clips = 0, []
    for t in (m.database.x, m.database.z, m.database.y):
        t.data = t.data[:0]
    empty = tmp_path / "empty.lmm"
    lmmfile.write(empty, m)
    r = run_lmm("compare", empty, empty, check=False)
    assert r.returncode == 1 and str(empty) in r.stderr and "no database frames" in r.stderr


def test_eval_matches_numpy(model, tmp_path, run_lmm):
    m, path = model
    net = m.network("decompressor")
    rows = np.random.default_rng(3).normal(size=(37, net.layers[0].weight.data.shape[1])).astype("<f4")
    rows.tofile(tmp_path / "in.f32")
    r = run_lmm("eval", path, tmp_path / "in.f32", tmp_path / "out.f32")
    assert r.stderr.strip() == f"eval: 37 rows -> {tmp_path / 'out.f32'}"
    got = np.fromfile(tmp_path / "out.f32", "<f4").reshape(37, -1)
    want = arith.forward(net, rows, "float64")
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)
    assert not list(tmp_path.glob("out.f32.tmp*"))


def test_eval_errors(model, tmp_path, run_lmm):
    m, path = model
    inputs = m.network("decompressor").layers[0].weight.data.shape[1]
    bad = tmp_path / "bad.f32"
    np.zeros(inputs * 2 + 1, "<f4").tofile(bad)
    r = run_lmm("eval", path, bad, tmp_path / "out.f32", check=False)
    assert r.returncode == 1 and str(bad) in r.stderr and not (tmp_path / "out.f32").exists()
    good = tmp_path / "good.f32"
    np.zeros(inputs, "<f4").tofile(good)
    r = run_lmm("eval", path, good, tmp_path / "out.f32", "--role", "stepper", check=False)
    assert r.returncode == 1 and str(path) in r.stderr and "stepper" in r.stderr
    before = good.read_bytes()
    for target in (good, path):
        r = run_lmm("eval", path, good, target, check=False)
        assert r.returncode == 2 and str(target) in r.stderr
    assert good.read_bytes() == before
    assert run_lmm("eval", path, good, tmp_path / "o.f32", "--role", "walker", check=False).returncode == 2
    assert "--role" in run_lmm("eval", "--help").stdout
