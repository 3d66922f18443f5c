"""The trainer installs (README, "Installing the trainer"): pip builds lmm-train from train/ into a fresh
virtual environment and its lmm-train console script works from a folder outside the repository with
neither LMM_FBS_PY nor PYTHONPATH, on the packaged schema, layouts and FlatBuffers module. PyPI is not
needed: --no-index --no-build-isolation --no-deps, with Debian's setuptools, wheel, numpy, torch and
flatbuffers through --system-site-packages."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, lmm_bin
from lmm_train import cli, lmmfile


def _check(cmd, **kw):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))}: exit {r.returncode}\n{r.stdout[-2000:]}{r.stderr[-3000:]}"
    return r


def test_the_installed_trainer_needs_no_source_tree(tmp_path):
    if shutil.which("flatc") is None:
        pytest.fail("flatc not found: the package build generates lmm.fb with it (Debian's flatbuffers-compiler, "
                    "./run setup)")
    # What the package build reads, copied so that setuptools' work folders stay out of the checkout (and two
    # runs never share them): train/, and ../VERSION and ../schemas beside it.
    src = tmp_path / "src"
    shutil.copytree(REPO / "train", src / "train", ignore=shutil.ignore_patterns("results", "__pycache__", "*.pyc"))
    shutil.copytree(REPO / "schemas", src / "schemas")
    shutil.copyfile(REPO / "VERSION", src / "VERSION")
    venv = tmp_path / "venv"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LMM_FBS_PY", "PYTHONHOME")}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1", OPENBLAS_NUM_THREADS="1")
    _check([sys.executable, "-m", "venv", "--system-site-packages", venv], env=env)
    _check([venv / "bin" / "python", "-m", "pip", "install", "-q", "--no-index", "--no-cache-dir",
            "--no-build-isolation", "--no-deps", src / "train"], env=env)
    shutil.rmtree(src)   # nothing of the sources left to fall back on

    work = tmp_path / "work"
    work.mkdir()
    assert REPO not in work.resolve().parents
    r = _check([venv / "bin" / "lmm-train", "--version"], env=env, cwd=work)
    assert r.stdout == cli.version_line() + "\n"

    _check([venv / "bin" / "lmm-train", "random-model", "m.lmm", "--joints", "5", "--z", "4", "--hidden", "8",
            "--frames", "50", "--with-y"], env=env, cwd=work)
    model = work / "m.lmm"
    assert model.read_bytes()[8:12] == lmmfile.IDENTIFIER   # after the size prefix and the root offset

    # Read back by the installed package: every file it used is its own.
    probe = """
import json, sys
import lmm_train
from lmm_train import fbs, layouts, lmmfile, resources
m = lmmfile.read("m.lmm")
print(json.dumps({"package": lmm_train.__file__, "installed": resources.INSTALLED, "version": lmm_train.__version__,
                  "schema": str(fbs.SCHEMA), "layouts": str(layouts.TABLE), "frames": m.database.frames,
                  "generated": sys.modules["lmm.fb.Model"].__file__, "joints": len(m.skeleton.names)}))
"""
    got = json.loads(_check([venv / "bin" / "python", "-c", probe], env=env, cwd=work).stdout)
    site = (venv / "lib").resolve()
    for key in ("package", "schema", "layouts", "generated"):
        assert site in Path(got[key]).resolve().parents, (key, got[key])
    assert got["installed"] and got["version"] == (REPO / "VERSION").read_text().strip()
    assert got["frames"] == 50 and got["joints"] == 5
    # ... and by the tree's trainer and the runtime.
    assert lmmfile.read(model).database.frames == 50
    _check([lmm_bin(), "verify", model])
