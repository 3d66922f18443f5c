import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "train"))


def walk4(max_frames: int):
    """A tiny database: the first max_frames frames of LaFAN1's walk4_subject1 at its own rate."""
    from lmm_train import data, database, skeleton
    return database.build([str(data.data_dir() / "lafan1/walk4_subject1.bvh")], skeleton.SkeletonConfig(),
                          target_fps=None, max_frames=max_frames, log=lambda m: None)


def lmm_bin() -> str:
    path = os.environ.get("LMM_BIN", str(REPO / "build" / "tools" / "lmm"))
    if not Path(path).exists():
        pytest.fail(f"the lmm tool is not built at {path}: run ./run build (or set LMM_BIN)")
    return path


def run_timed_verb(*argv):
    """`python -m lmm_train ARGV`, timed by lmm_bench_models where it is built (a verb that takes
    --bench): (the completed process, whether it was timed). A failure fails the test."""
    bench = Path(lmm_bin()).parents[1] / "bench" / "lmm_bench_models"
    cmd = [sys.executable, "-m", "lmm_train", *map(str, argv)]
    if bench.exists():
        cmd += ["--bench", str(bench)]
    env = {**os.environ, "PYTHONPATH": str(REPO / "train"), "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    return r, bench.exists()


@pytest.fixture
def run_lmm():
    def run(*args, check=True):
        r = subprocess.run([lmm_bin(), *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"lmm {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
        return r
    return run
