"""Training, checkpoints, export, evaluation, and agreement with the C++ runtime."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import walk4

from lmm_train import evaluate, fit, layouts, lmmfile

TINY = dict(latent=8, compressor_hidden=[32, 32], decompressor_hidden=[48], batch=16, log_every=10,
            checkpoint_every=1000)


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    return walk4(400)


def test_tiny_fit_lowers_the_loss(db, tmp_path):
    t = fit.Trainer(db, fit.FitConfig(iterations=250, **TINY), tmp_path, log=lambda m: None)
    first = float(t.losses(t.sample())["total"])
    t.run()
    rows = [l.split(",") for l in (tmp_path / "loss.csv").read_text().splitlines()[1:]]
    losses = [float(r[3]) for r in rows]
    assert np.mean(losses[-5:]) < 0.6 * np.mean(losses[:3]) and np.mean(losses[-5:]) < first


def test_no_fk_switch_drops_the_fk_terms(db, tmp_path):
    t = fit.Trainer(db, fit.FitConfig(iterations=5, fk_loss=False, **TINY), tmp_path, log=lambda m: None)
    L = t.losses(t.sample())
    assert "chr_pos" not in L and all(t.weights[k] == 0 for k in fit.FK_TERMS)


@pytest.mark.parametrize("hard_every", [10, 2000])  # hard windows measured at 10, 20 and 30, or never
def test_resume_reproduces_an_uninterrupted_run(db, tmp_path, hard_every):
    a = fit.Trainer(db, fit.FitConfig(iterations=40, seed=5, hard_every=hard_every, **TINY), tmp_path / "a",
                    log=lambda m: None)
    a.run()
    b = fit.Trainer(db, fit.FitConfig(iterations=25, seed=5, hard_every=hard_every, **TINY), tmp_path / "b",
                    log=lambda m: None)
    b.run()
    c = fit.Trainer(db, fit.FitConfig(iterations=40, seed=5, hard_every=hard_every, **TINY), tmp_path / "b",
                    log=lambda m: None)
    c.resume(tmp_path / "b" / "checkpoint.pt")
    assert c.iteration == 25
    c.run()
    for k, v in a.decompressor.state_dict().items():
        np.testing.assert_array_equal(v.numpy(), c.decompressor.state_dict()[k].numpy())


@pytest.fixture(scope="module")
def exported(db, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    t = fit.Trainer(db, fit.FitConfig(iterations=150, **TINY), out / "fit", log=lambda m: None)
    t.run()
    np.save(out / "fit" / "latent.npy", t.encode_all())
    db_path = out / "db.npz"
    db.save(db_path)
    from lmm_train.cli import main
    assert main(["export", str(db_path), str(out / "fit"), "--out", str(out), "--with-compressor"]) == 0
    return out


def test_export_round_trip_through_the_runtime(exported, run_lmm):
    run_lmm("verify", exported / "model.lmm")
    run_lmm("verify", exported / "raw.lmm")
    info = json.loads(run_lmm("info", "--json", exported / "model.lmm").stdout)
    roles = {n["role"]: n for n in info["networks"]}
    assert set(roles) == {"decompressor", "compressor"}
    assert [l["outputs"] for l in roles["decompressor"]["layers"]] == [48, info["pose_size"]]
    assert info["latent_size"] == 8 and info["database"]["z"]["cols"] == 8
    raw = json.loads(run_lmm("info", "--json", exported / "raw.lmm").stdout)
    assert raw["database"]["y"]["present"] and not raw["networks"]


def test_raw_only_and_networks_only_exports(exported, tmp_path, run_lmm, capsys):
    """raw.lmm from the database alone (basic motion matching needs no fit), and model.lmm with
    the networks and no per-frame data (learned motion matching needs no database)."""
    from lmm_train.cli import main
    assert main(["export", str(exported / "db.npz"), "--raw-only", "--out", str(tmp_path / "basic")]) == 0
    assert not (tmp_path / "basic" / "model.lmm").exists()
    assert (tmp_path / "basic" / "raw.lmm").read_bytes() != b""
    raw = json.loads(run_lmm("info", "--json", tmp_path / "basic" / "raw.lmm").stdout)
    want = json.loads(run_lmm("info", "--json", exported / "raw.lmm").stdout)
    assert raw["database"] == want["database"] and not raw["networks"]
    assert main(["export", str(exported / "db.npz"), str(exported / "fit"), "--networks-only", "--no-raw",
                 "--out", str(tmp_path / "learned")]) == 0
    nets = json.loads(run_lmm("info", "--json", tmp_path / "learned" / "model.lmm").stdout)
    assert not nets["database"]["present"] and [n["role"] for n in nets["networks"]] == ["decompressor"]
    assert (tmp_path / "learned" / "model.lmm").stat().st_size < (exported / "model.lmm").stat().st_size
    assert main(["export", str(exported / "db.npz"), "--out", str(tmp_path / "x")]) != 0
    assert "give the fit folder (or --raw-only" in capsys.readouterr().err


def test_evaluate_json_and_cpp_compare_agree(exported, run_lmm):
    r = subprocess.run([sys.executable, "-m", "lmm_train", "evaluate", str(exported / "model.lmm"),
                        str(exported / "raw.lmm"), "--json"], capture_output=True, text=True, check=True)
    py = json.loads(r.stdout)
    for key in ("frames", "mean_joint_error_cm", "p95_joint_error_cm", "p99_joint_error_cm", "max_joint_error_cm",
                "mean_rotation_error_deg", "raw_bytes", "compressed_bytes", "compression_ratio"):
        assert key in py
    cpp = json.loads(run_lmm("compare", exported / "model.lmm", exported / "raw.lmm", "--json").stdout)
    for key in ("mean_joint_error_cm", "p95_joint_error_cm", "p99_joint_error_cm", "max_joint_error_cm"):
        assert abs(py[key] - cpp[key]) < 0.01, key
    for key in ("frames", "raw_bytes", "compressed_bytes"):
        assert py[key] == cpp[key], key
    assert abs(py["compression_ratio"] - cpp["compression_ratio"]) < 1e-6


def test_a_perfect_decoder_scores_zero(exported):
    model = lmmfile.read(exported / "model.lmm")
    raw = lmmfile.read(exported / "raw.lmm")
    s = evaluate.summary(model, raw, y_pred=raw.database.y.dequantised())
    assert s["mean_joint_error_cm"] == 0 and s["max_joint_error_cm"] == 0 and s["mean_rotation_error_deg"] < 1e-3
    frames = raw.database.frames
    x_size = model.x_layout.size
    expected = (x_size + model.y_layout.size) * 4 * frames / \
        (model.network("decompressor").parameter_bytes() + (x_size + 8) * 4 * frames)
    assert abs(s["compression_ratio"] - expected) < 1e-9


def test_bvh_of_a_reconstruction_is_the_trainers_reconstruction(exported, tmp_path, run_lmm):
    """lmm decompress (the one BVH writer) writes the poses the trainer's float network gives."""
    from lmm_train import arith, bvh, layouts, lmmfile, quat
    model = lmmfile.read(exported / "model.lmm")
    run_lmm("decompress", exported / "model.lmm", "--clip", "0", "--end", "50", "--out", tmp_path / "c.bvh")
    c = bvh.load(tmp_path / "c.bvh")
    assert c.frames == 50 and c.names[0] == "Simulation"
    order = [c.names.index(n) for n in model.skeleton.names]  # BVH lists joints depth first
    db = model.database
    y = arith.evaluate(model.network("decompressor"), np.concatenate([db.x.dequantised()[:50],
                                                                      db.z.dequantised()[:50]], 1))
    rot = quat.from_xform_xy(layouts.rotations(y.astype(np.float64), model.y_layout))
    # Joints below the root (the root is integrated), to the float32 and 6-decimal degree precision.
    np.testing.assert_allclose(quat_abs(c.rotations[:, order][:, 1:]), quat_abs(rot), atol=2e-3)
    r = run_lmm("decompress", exported / "model.lmm", "--clip", "7", "--out", tmp_path / "x.bvh", check=False)
    assert r.returncode == 1 and "has 1 clips" in r.stderr


def quat_abs(q):
    from lmm_train import quat
    return quat.abs(q)


def test_cli_errors_are_one_clear_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "lmm_train", "fit", str(tmp_path / "none.npz"), "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "none.npz" in r.stderr and "Traceback" not in r.stderr
    for verb in ("database", "fit", "export", "evaluate", "plot", "random-model", "golden"):
        h = subprocess.run([sys.executable, "-m", "lmm_train", verb, "--help"], capture_output=True, text=True)
        assert h.returncode == 0 and "usage" in h.stdout


@pytest.mark.parametrize("option", [dict(contact_weight=2.0), dict(rotation_loss="full"), dict(fk_root="data"),
                                    dict(x_norm="group"), dict(cross_clips=True), dict(hard_fraction=0.0)])
def test_reference_training_choices_train(db, tmp_path, option):
    t = fit.Trainer(db, fit.FitConfig(iterations=30, **TINY, **option), tmp_path, log=lambda m: None)
    L = t.losses(t.sample())
    assert all(np.isfinite(float(v)) for v in L.values())
    t.run()
    if "contact_weight" in option:
        assert t.weights["contacts"] == 2.0
    L_x = t.x_layout
    plain = fit.group_std(db.x, layouts.groups(L_x), floor=1e-8)
    d = L_x.segment("trajectory_direction")
    if option.get("x_norm") == "group":
        np.testing.assert_allclose(t.norm["x_std"][d], plain[d], rtol=1e-2)
    else:  # x scaled by the matcher's weights: trajectory directions count 1.5x
        np.testing.assert_allclose(t.norm["x_std"][d], plain[d] / 1.5, rtol=1e-3)
    if option.get("cross_clips"):
        assert len(t.starts) == db.frames - t.cfg.window + 1


def test_unknown_training_choice_is_refused(db, tmp_path):
    with pytest.raises(fit.UserError, match="rotation-loss 'quat'"):
        fit.Trainer(db, fit.FitConfig(iterations=1, rotation_loss="quat", **TINY), tmp_path, log=lambda m: None)


def test_per_dimension_output_scale_makes_constants_exact(db, tmp_path, run_lmm):
    # Bone offsets never change: with one scale per output, 0 for a constant, the decompressor
    # emits them exactly (the format reads an output std of 0 as "the mean"), untrained or not.
    out = tmp_path / "dim"
    t = fit.Trainer(db, fit.FitConfig(iterations=20, output_norm="dim", **TINY), out / "fit", log=lambda m: None)
    t.run()
    np.save(out / "fit" / "latent.npy", t.encode_all())
    db.save(out / "db.npz")
    from lmm_train.cli import main
    assert main(["export", str(out / "db.npz"), str(out / "fit"), "--out", str(out)]) == 0
    m = lmmfile.read(out / "model.lmm")
    net = m.network("decompressor")
    const = np.nonzero(db.y.std(axis=0) == 0)[0]
    assert len(const) > 0 and np.all(net.output_std[const] == 0)
    run_lmm("verify", out / "model.lmm")
    y = evaluate.decompress_all(m)
    np.testing.assert_array_equal(y[:, const], np.broadcast_to(db.y[0, const], (len(y), len(const))))
    # the runtime agrees
    r = run_lmm("compare", out / "model.lmm", out / "raw.lmm", "--json")
    assert json.loads(r.stdout)["frames"] == db.frames


def test_hard_windows_are_drawn_by_their_error(db, tmp_path):
    t = fit.Trainer(db, fit.FitConfig(iterations=10, hard_every=5, hard_fraction=0.5, **TINY), tmp_path,
                    log=lambda m: None)
    assert t.hard_p is None  # uniform until the first measurement
    t.run()
    err = t.frame_errors()
    assert t.hard_p is not None and np.isclose(t.hard_p.sum(), 1.0)
    hard = np.concatenate([t.sample()[TINY["batch"] // 2:, 0] for _ in range(200)])
    assert err[hard].mean() > 1.5 * err.mean()
    with pytest.raises(fit.UserError, match="hard-fraction"):
        fit.Trainer(db, fit.FitConfig(iterations=1, hard_fraction=1.0, **TINY), tmp_path, log=lambda m: None)


def test_latents_of_a_killed_resumed_fit_come_from_its_checkpoint(db, tmp_path):
    # A finished fit (latent.npy, fit.json at 20 iterations), then a resumed run killed after its
    # checkpoint at 30: the latents must be the checkpoint's, not the first run's latent.npy.
    out = tmp_path / "fit"
    a = fit.Trainer(db, fit.FitConfig(iterations=20, **TINY), out, log=lambda m: None)
    a.run()
    np.save(out / "latent.npy", a.encode_all())
    fit.write_summary(out, {"iterations": a.iteration})
    ck, z = fit.fit_latents(db, out)
    np.testing.assert_array_equal(z, np.load(out / "latent.npy"))
    b = fit.Trainer(db, fit.FitConfig(iterations=30, **TINY), out, log=lambda m: None)
    b.resume(out / "checkpoint.pt")
    b.run()  # checkpoint at 30; "killed" before latent.npy and fit.json are rewritten
    logs = []
    ck, z = fit.fit_latents(db, out, log=logs.append)
    assert ck["iteration"] == 30 and "from another run" in logs[0]
    np.testing.assert_allclose(z, b.encode_all(), rtol=0, atol=1e-6)
    assert not np.allclose(z, np.load(out / "latent.npy"))


def test_a_model_file_given_as_a_checkpoint_is_a_clear_error(tmp_path):
    from lmm_train import testmodel
    from lmm_train.errors import UserError
    path = tmp_path / "m.lmm"
    lmmfile.write(path, testmodel.random_model(joints=4, z_size=3, hidden=(8,), seed=1))
    with pytest.raises(UserError, match="m.lmm: not a checkpoint of the trainer"):
        fit.load_checkpoint(path)
    with pytest.raises(UserError, match="cannot read checkpoint"):
        fit.load_checkpoint(tmp_path / "none.pt")
