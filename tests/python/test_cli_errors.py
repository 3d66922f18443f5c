"""Bad command lines and bad input files give the trainer's one-line error, never a traceback:
argparse's exit code 2 for a bad value, 1 for an input that is not what the verb needs."""
import os
import shutil
import subprocess
import sys

import pytest

from conftest import REPO
from lmm_train import cli, lmmfile, testmodel


def _run(*argv, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(REPO / "train"), "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "lmm_train", *map(str, argv)], capture_output=True, text=True,
                          env=env, cwd=cwd)


@pytest.mark.parametrize("argv,message", [
    (["database", "--demo-takes", "--out", "o.npz", "--fps", "0"], "expected 'native' or 1 to 10000"),
    (["database", "--demo-takes", "--out", "o.npz", "--fps", "-30"], "expected 'native' or 1 to 10000"),
    (["database", "--demo-takes", "--out", "o.npz", "--fps", "abc"], "'abc' is not a number"),
    (["database", "--demo-takes", "--out", "o.npz", "--max-frames", "0"], "expected a positive integer"),
    (["database", "--demo-takes", "--out", "o.npz", "--max-frames", "-5"], "expected a positive integer"),
    (["fit", "db.npz", "--out", "f", "--decay-every", "0"], "expected a positive integer"),
    (["fit", "db.npz", "--out", "f", "--checkpoint-every", "0"], "expected a positive integer"),
    (["fit", "db.npz", "--out", "f", "--lr", "nan"], "'nan' is not a finite number"),
    (["fit", "db.npz", "--out", "f", "--lr-decay", "1.5"], "expected a factor in (0, 1]"),
    (["fit", "db.npz", "--out", "f", "--hard-fraction", "1"], "expected a share in [0, 1)"),
    (["random-model", "m.lmm", "--joints", "0"], "expected a positive integer"),
    (["random-model", "m.lmm", "--z", "0"], "expected a positive integer"),
    (["export", "db.npz", "fit", "--out", "o", "--calibration", "0"], "expected a percentile in (50, 100]"),
    (["export", "db.npz", "fit", "--out", "o", "--calibration", "200"], "expected a percentile in (50, 100]"),
    (["fit-stepper", "db.npz", "fit", "--out", "o", "--window", "-1"], "expected a positive integer"),
    (["evaluate", "m.lmm", "r.lmm", "--worst", "-1"], "expected 0 or more"),
])
def test_bad_values_are_argparse_errors(tmp_path, argv, message):
    r = _run(*argv, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_bad_inputs_are_one_line_errors(tmp_path):
    model = tmp_path / "m.lmm"
    lmmfile.write(model, testmodel.random_model(joints=5, z_size=4, hidden=(8,), frames=10, seed=1, with_y=True))
    folder, a_file, loss = tmp_path / "folder", tmp_path / "notes.txt", tmp_path / "loss.csv"
    folder.mkdir()
    a_file.write_text("not a model\n")
    loss.write_text("iteration,seconds,lr,total\n1,0.1,0.001,1.5\n")
    cases = [
        (["database", "--demo-takes", "--out", folder], "is a folder"),
        (["quantise", tmp_path / "none.lmm", tmp_path / "q.lmm"], "none.lmm"),
        (["evaluate", folder, model], "folder"),
        (["evaluate", a_file, model], "notes.txt: not a readable lmm model"),
        (["plot", model], "m.lmm"),
        # An output that is a folder (a file to write) or a file (a folder to write into): these failed at the
        # end with a traceback, or wrote folder.png beside the folder.
        (["random-model", folder, "--joints", "5", "--z", "4", "--hidden", "8"], "folder is a folder"),
        (["quantise", model, folder], "folder is a folder"),
        (["plot", loss, "--out", folder], "--out " + str(folder) + " is a folder"),
        (["evaluate", model, model, "--figure", folder], "--figure " + str(folder) + " is a folder"),
        (["fit", tmp_path / "db.npz", "--out", a_file], "notes.txt is a file"),
        (["fit-stepper", tmp_path / "db.npz", tmp_path / "fit", "--out", a_file], "notes.txt is a file"),
        (["finetune", tmp_path / "db.npz", tmp_path / "fit", "--out", a_file], "notes.txt is a file"),
        (["export", tmp_path / "db.npz", tmp_path / "fit", "--out", a_file], "notes.txt is a file"),
    ]
    for argv, message in cases:
        r = _run(*argv)
        assert r.returncode == 1 and message in r.stderr and "Traceback" not in r.stderr, (argv, r.stderr)
        assert len([ln for ln in r.stderr.splitlines() if ln.strip()]) == 1, r.stderr
    assert not (tmp_path / "folder.png").exists()


SMALL_FIT = ["--compressor", "16", "--decompressor", "16", "--latent", "4"]


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """A small database and a 110-iteration fit of it."""
    from conftest import walk4
    d = tmp_path_factory.mktemp("fit")
    walk4(100).save(d / "db.npz")
    assert cli.main(["fit", str(d / "db.npz"), "--out", str(d / "fit"), *SMALL_FIT, "--iterations", "110",
                     "--no-plot"]) == 0
    return d


def _fit(capsys, d, *argv):
    """fit, in this process (torch is loaded once): (exit status, stderr)."""
    capsys.readouterr()
    status = cli.main(["fit", str(d / "db.npz"), *SMALL_FIT, *map(str, argv)])
    return status, capsys.readouterr().err


def test_a_run_shorter_than_the_loss_log_interval_plots(fitted, capsys):
    # 20 iterations (log rows every 100) and, resumed at 110, 40 more: loss.csv has a row to plot ("has no
    # rows" was a traceback after the resumed run).
    status, err = _fit(capsys, fitted, "--out", fitted / "short", "--iterations", "20")
    assert status == 0 and (fitted / "short" / "loss.png").exists(), err
    status, err = _fit(capsys, fitted, "--out", fitted / "more", "--iterations", "150",
                       "--resume", fitted / "fit" / "checkpoint.pt")
    assert status == 0 and "resumed at iteration 110" in err and (fitted / "more" / "loss.png").exists(), err
    assert (fitted / "more" / "loss.csv").read_text().count("\n") == 2  # the header and one row


@pytest.mark.parametrize("resume,iterations,message", [
    ("m.lmm", 200, "m.lmm: not a checkpoint of the trainer"),              # a model file, not a checkpoint
    ("fit/checkpoint.pt", 100, "the checkpoint is at iteration 110 already"),  # nothing left to train
    ("fit/checkpoint.pt", 110, "the checkpoint is at iteration 110 already"),
])
def test_a_bad_resume_is_one_line(fitted, capsys, resume, iterations, message):
    if resume == "m.lmm":
        lmmfile.write(fitted / resume, testmodel.random_model(joints=5, z_size=4, hidden=(8,), seed=1))
    status, err = _fit(capsys, fitted, "--out", fitted / "r", "--iterations", iterations, "--resume", fitted / resume)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert status == 1 and len(lines) == 1 and message in lines[0], err


def test_resuming_a_finished_run_in_its_own_folder_trains_nothing(fitted, capsys):
    # What the study does after a kill during export: the checkpoint is at --iterations already, and
    # the folder has its loss log.
    shutil.copytree(fitted / "fit", fitted / "again")
    status, err = _fit(capsys, fitted, "--out", fitted / "again", "--iterations", "110", "--no-plot",
                       "--resume", fitted / "again" / "checkpoint.pt")
    assert status == 0 and "nothing left to train" in err, err
