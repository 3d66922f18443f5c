"""The Stepper and the Projector: training, resume, export and quantisation by role, the exact
nearest-neighbour search, evaluate-full, and the errors of bad inputs."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import walk4

from lmm_train import (arith, evaluate_full, fit, lmmfile, projector, quantise,
                       stepper)
from lmm_train.cli import main

TINY_FIT = dict(latent=8, compressor_hidden=[32, 32], decompressor_hidden=[48], batch=16, log_every=10,
                checkpoint_every=1000)
TINY = dict(hidden=[32, 32], batch=16, log_every=10, checkpoint_every=1000)


def quiet(_msg):
    pass


def build_db(frames):
    return walk4(frames)


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """A database, a tiny decompressor fit (with latent.npy) and tiny stepper and projector fits."""
    out = tmp_path_factory.mktemp("sp")
    db = build_db(400)
    db.save(out / "db.npz")
    t = fit.Trainer(db, fit.FitConfig(iterations=150, **TINY_FIT), out / "fit", log=quiet)
    t.run()
    z = t.encode_all()
    np.save(out / "fit" / "latent.npy", z)
    s = stepper.StepperTrainer(db, z, stepper.StepperConfig(iterations=300, lr=3e-3, **TINY), out / "stepper",
                               log=quiet)
    s.run()
    p = projector.ProjectorTrainer(db, z, projector.ProjectorConfig(iterations=300, lr=3e-3, **TINY),
                                   out / "projector", log=quiet)
    p.run()
    return {"out": out, "db": db, "z": z}


def loss_column(path, key):
    lines = path.read_text().splitlines()
    col = lines[0].split(",").index(key)
    return np.array([float(l.split(",")[col]) for l in lines[1:]])


@pytest.mark.parametrize("name", ["stepper", "projector"])
def test_tiny_fits_lower_their_loss(work, name):
    total = loss_column(work["out"] / name / "loss.csv", "total")
    assert len(total) == 30
    assert total[-5:].mean() < 0.7 * total[:3].mean()


@pytest.mark.parametrize("name", ["stepper", "projector"])
def test_resume_reproduces_an_uninterrupted_run(work, tmp_path, name):
    module = {"stepper": stepper, "projector": projector}[name]
    cls = {"stepper": stepper.StepperTrainer, "projector": projector.ProjectorTrainer}[name]
    cfg = {"stepper": stepper.StepperConfig, "projector": projector.ProjectorConfig}[name]
    db, z = work["db"], work["z"]
    a = cls(db, z, cfg(iterations=30, seed=5, **TINY), tmp_path / "a", log=quiet)
    a.run()
    b = cls(db, z, cfg(iterations=18, seed=5, **TINY), tmp_path / "b", log=quiet)
    b.run()
    c = cls(db, z, cfg(iterations=30, seed=5, **TINY), tmp_path / "b", log=quiet)
    c.resume(tmp_path / "b" / "checkpoint.pt")
    assert c.iteration == 18
    c.run()
    for k, v in a.net.state_dict().items():
        np.testing.assert_array_equal(v.numpy(), c.net.state_dict()[k].numpy())
    assert len(loss_column(tmp_path / "b" / "loss.csv", "total")) == 3
    assert module.network(fit.load_checkpoint(tmp_path / "b" / "checkpoint.pt")).role == name


def brute_force(points, queries):
    d = np.square(queries.astype(np.float64)[:, None, :] - points.astype(np.float64)[None]).sum(-1)
    return np.argmin(d, axis=1)


def test_exact_search_equals_a_brute_force_argmin(work):
    rng = np.random.default_rng(3)
    points = rng.normal(size=(3000, 27)).astype(np.float32) * 5 + 40  # far from the origin: rounding matters
    points[1500:1600] = points[1400:1500]                               # exact duplicates: the lower index wins
    queries = np.concatenate([points[[5, 1450, 1550]] + 0, points[:200] + rng.normal(0, 1e-3, (200, 27)),
                              rng.normal(size=(100, 27)) * 5 + 40]).astype(np.float32)
    search = projector.NearestSearch(points, chunk=700)
    found = search(queries)
    np.testing.assert_array_equal(found, brute_force(points, queries))
    np.testing.assert_array_equal(search(queries, cells=50 * 3000), found)  # 50 queries at a time
    # Far from the origin with neighbours 1e-3 apart: float32 distances alone would pick at random.
    far, far_q = points * 2e-4 + 1000, queries * 2e-4 + 1000
    np.testing.assert_array_equal(projector.NearestSearch(far)(far_q), brute_force(far, far_q))
    assert list(found[:3]) == [5, 1450, 1450]
    db = work["db"]
    mean, scale = projector.matcher_space(db.x)
    pts = (db.x - mean) / scale
    q = (projector.noisy_queries(db.x[::7], db.x.std(0), rng) - mean) / scale
    np.testing.assert_array_equal(projector.NearestSearch(pts)(q), brute_force(pts, q))


def test_time_search_reports_both_searches(work):
    r = projector.time_search(work["db"], batch=32, batches=3)
    assert r["frames"] == work["db"].frames and r["same_answer_share"] == 1.0
    assert r["exact_torch_ms_per_batch"] > 0 and r["tree_ms_per_batch"] > 0


@pytest.fixture(scope="module")
def exported(work):
    out = work["out"]
    args = [str(out / "db.npz"), str(out / "fit"), "--stepper", str(out / "stepper"),
            "--projector", str(out / "projector"), "--with-compressor"]
    assert main(["export", *args, "--out", str(out / "float")]) == 0
    assert main(["export", *args, "--out", str(out / "int8"), "--int8", "--no-raw"]) == 0
    assert main(["quantise", str(out / "float" / "model.lmm"), str(out / "quantised.lmm")]) == 0
    return out


def test_export_stores_the_networks_by_role(exported, work, run_lmm):
    m = lmmfile.read(exported / "float" / "model.lmm")
    F, L = work["db"].x.shape[1], work["z"].shape[1]
    sizes = {n.role: [l.inputs for l in n.layers] + [n.outputs] for n in m.networks}
    assert sizes["stepper"] == [F + L, 32, 32, F + L]
    assert sizes["projector"] == [F, 32, 32, F + L]
    assert set(sizes) == {"decompressor", "compressor", "stepper", "projector"}
    # The file's stepper is the trained one: its deltas from database frames.
    ck = fit.load_checkpoint(exported / "stepper" / "checkpoint.pt")
    s = stepper.StepperTrainer(work["db"], work["z"], stepper.StepperConfig(**TINY), exported / "tmp", log=quiet)
    s.net.load_state_dict(ck["net"])
    s.norm = ck["norm"]
    s.t_norm = {k: s.torch.as_tensor(v) for k, v in s.norm.items()}
    x, z = work["db"].x[:50], work["z"][:50]
    with s.torch.no_grad():
        nx, nz = s.step(s.torch.as_tensor(x), s.torch.as_tensor(z))
    d = arith.forward(m.network("stepper"), np.concatenate([x, z], 1), "float64")
    np.testing.assert_allclose(np.concatenate([x, z], 1) + d, np.concatenate([nx.numpy(), nz.numpy()], 1),
                               rtol=1e-4, atol=1e-4)
    run_lmm("verify", exported / "float" / "model.lmm")


@pytest.mark.parametrize("name", ["int8/model.lmm", "quantised.lmm"])
def test_int8_export_and_quantise_cover_every_network(exported, work, name):
    m = lmmfile.read(exported / name)
    f = lmmfile.read(exported / "float" / "model.lmm")
    dtypes = {n.role: [l.weight.dtype for l in n.layers] for n in m.networks}
    assert dtypes["compressor"] == ["f32"] * 3
    for role in ("decompressor", "stepper", "projector"):
        assert dtypes[role][0] == "f32" and set(dtypes[role][1:]) == {"i8"}, role
        assert role == "decompressor" or f"{role}_weights" in m.metadata
    db = m.database
    for role in ("stepper", "projector"):
        inputs = quantise.role_calibration(role, db.x, db.z, count=300)
        q, ref = arith.evaluate(m.network(role), inputs), arith.evaluate(f.network(role), inputs)
        assert np.abs(q - ref).mean() < 0.1 * np.abs(ref).mean() + 1e-6, role


def run_evaluate_full(exported, *extra):
    r = subprocess.run([sys.executable, "-m", "lmm_train", "evaluate-full", str(exported / "float" / "model.lmm"),
                        str(exported / "float" / "raw.lmm"), *extra], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_evaluate_full_figures_are_sane(exported, work):
    e = json.loads(run_evaluate_full(exported, "--every", "5", "--json"))
    frames = work["db"].frames
    assert e["frames"] == frames and e["every"] == 5
    assert [r["frames_ahead"] for r in e["stepper"]] == [10, 20, 60]
    for r in e["stepper"]:
        assert r["starts"] > 0 and 0 < r["mean_cm"] <= r["p99_cm"] <= r["max_cm"] < 1e4
    # A stepper that drifts (a constant added to its deltas): the error grows with the horizon.
    m = lmmfile.read(exported / "float" / "model.lmm")
    raw = lmmfile.read(exported / "float" / "raw.lmm")
    net = m.network("stepper")
    net.output_mean = net.output_mean + 0.05 * np.concatenate([m.database.x.data.std(0), m.database.z.data.std(0)])
    drift = evaluate_full.stepper_rollout(m, raw.database.y.data, every=5)
    assert drift[0]["mean_cm"] < drift[1]["mean_cm"] < drift[2]["mean_cm"]
    assert drift[0]["mean_cm"] > e["stepper"][0]["mean_cm"]
    assert [r["noise_std"] for r in e["projector"]] == [0.0, 0.5, 1.0]
    for r in e["projector"]:
        assert r["queries"] == len(range(0, frames, 5)) and 0.0 <= r["hit_rate"] <= 1.0
        assert r["miss_mean_cm"] >= (1.0 if r["hit_rate"] < 1 else 0.0)
        assert r["projected_distance"] > 0
    near = [r["nearest_distance"] for r in e["projector"]]
    assert near[0] == 0.0 and near[0] < near[1] < near[2]
    assert "stepper rollout" in run_evaluate_full(exported, "--every", "50")


def test_evaluate_full_needs_the_networks(exported, tmp_path):
    r = subprocess.run([sys.executable, "-m", "lmm_train", "evaluate-full", str(exported / "float" / "raw.lmm"),
                        str(exported / "float" / "raw.lmm")], capture_output=True, text=True)
    assert r.returncode == 1 and "no decompressor and no stepper and no projector" in r.stderr


def one_error_line(args):
    r = subprocess.run([sys.executable, "-m", "lmm_train", *map(str, args)], capture_output=True, text=True)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1, r.stderr
    return lines[0]


def test_a_fit_folder_without_a_checkpoint(work, tmp_path):
    (tmp_path / "empty").mkdir()
    line = one_error_line(["fit-stepper", work["out"] / "db.npz", tmp_path / "empty", "--out", tmp_path / "s"])
    assert str(tmp_path / "empty" / "checkpoint.pt") in line and "cannot read checkpoint" in line
    line = one_error_line(["export", work["out"] / "db.npz", work["out"] / "fit", "--out", tmp_path,
                           "--projector", tmp_path / "empty"])
    assert str(tmp_path / "empty" / "checkpoint.pt") in line


def test_a_database_of_another_size(work, tmp_path):
    small = build_db(300)
    small.save(tmp_path / "small.npz")
    n, m = work["db"].frames, small.frames
    assert n != m
    line = one_error_line(["fit-projector", tmp_path / "small.npz", work["out"] / "fit", "--out", tmp_path / "p"])
    assert str(work["out"] / "fit" / "latent.npy") in line and f"{n} latents for {m} frames" in line
    # A stepper trained on the larger database's latents, exported with a fit of another database.
    t = fit.Trainer(small, fit.FitConfig(iterations=2, **TINY_FIT), tmp_path / "fit", log=quiet)
    t.run()
    np.save(tmp_path / "fit" / "latent.npy", t.encode_all())
    line = one_error_line(["export", tmp_path / "small.npz", tmp_path / "fit", "--out", tmp_path / "e",
                           "--stepper", work["out"] / "stepper"])
    assert str(work["out"] / "stepper" / "checkpoint.pt") in line and f"{n} frames, this one has {m}" in line


def test_the_latents_of_another_fit(work, tmp_path):
    t = fit.Trainer(work["db"], fit.FitConfig(iterations=2, seed=9, **TINY_FIT), tmp_path / "fit", log=quiet)
    t.run()
    np.save(tmp_path / "fit" / "latent.npy", t.encode_all())
    line = one_error_line(["export", work["out"] / "db.npz", tmp_path / "fit", "--out", tmp_path / "e",
                           "--projector", work["out"] / "projector"])
    assert "latents of another decompressor fit" in line
    line = one_error_line(["export", work["out"] / "db.npz", work["out"] / "fit", "--out", tmp_path / "e",
                           "--projector", work["out"] / "stepper"])
    assert "not a projector checkpoint" in line


def test_the_verbs_train_and_resume(work, tmp_path):
    out = work["out"]
    base = ["fit-stepper", str(out / "db.npz"), str(out / "fit"), "--out", str(tmp_path / "s"), "--hidden", "16",
            "--batch", "8", "--window", "5", "--no-plot"]
    assert main([*base, "--iterations", "6"]) == 0
    assert main([*base, "--iterations", "10", "--resume", str(tmp_path / "s" / "checkpoint.pt")]) == 0
    info = json.loads((tmp_path / "s" / "fit.json").read_text())
    assert info["iterations"] == 10 and info["config"]["window"] == 5
    assert main(["fit-projector", str(out / "db.npz"), str(out / "fit"), "--out", str(tmp_path / "p"),
                 "--hidden", "16", "--iterations", "100", "--checkpoint-every", "50"]) == 0
    assert (tmp_path / "p" / "loss.png").stat().st_size > 0
    assert len(loss_column(tmp_path / "p" / "loss.csv", "dist")) == 1


@pytest.mark.parametrize("verb", ["fit-stepper", "fit-projector", "evaluate-full"])
def test_help_shows_the_defaults(verb):
    r = subprocess.run([sys.executable, "-m", "lmm_train", verb, "--help"], capture_output=True, text=True, check=True)
    text = " ".join(r.stdout.split())
    if verb == "evaluate-full":
        assert "(default 30)" in text and "hit_rate" in text and "frames_ahead" in text
    else:
        for default in ("40000", "0.001", "1234", "5000", "(default: 32)"):
            assert default in text, default
        assert ("512,512,512,512" in text) == (verb == "fit-projector")
