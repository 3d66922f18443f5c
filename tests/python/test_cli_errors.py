"""Bad command lines and bad input files give the trainer's one-line error, never a traceback:
argparse's exit code 2 for a bad value, 1 for an input that is not what the verb needs."""
import os
import subprocess
import sys

import pytest

from conftest import REPO
from lmm_train import lmmfile, testmodel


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
    (tmp_path / "folder").mkdir()
    cases = [
        (["database", "--demo-takes", "--out", tmp_path / "folder"], "is a folder"),
        (["quantise", tmp_path / "none.lmm", tmp_path / "q.lmm"], "none.lmm"),
        (["evaluate", tmp_path / "folder", model], "folder"),
        (["plot", model], "m.lmm"),
    ]
    for argv, message in cases:
        r = _run(*argv)
        assert r.returncode == 1 and message in r.stderr and "Traceback" not in r.stderr, (argv, r.stderr)
        assert len([ln for ln in r.stderr.splitlines() if ln.strip()]) == 1, r.stderr
