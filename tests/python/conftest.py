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


@pytest.fixture
def run_lmm():
    def run(*args, check=True):
        r = subprocess.run([lmm_bin(), *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"lmm {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
        return r
    return run
