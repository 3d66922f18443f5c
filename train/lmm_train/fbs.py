"""The FlatBuffers Python module generated from schemas/lmm.fbs (by `flatc --python`).

The generated code is a build product, not a source: it is written to build/generated/python
(or $LMM_FBS_PY) and regenerated whenever the schema is newer than it.
"""
from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCHEMA = REPO / "schemas" / "lmm.fbs"


def _generated_dir() -> Path:
    env = os.environ.get("LMM_FBS_PY")
    return Path(env) if env else REPO / "build" / "generated" / "python"


def ensure_generated() -> Path:
    out = _generated_dir()
    marker = out / "lmm" / "fb" / "Model.py"
    if not marker.exists() or marker.stat().st_mtime < SCHEMA.stat().st_mtime:
        flatc = shutil.which("flatc")
        if flatc is None:
            raise RuntimeError("flatc not found: install flatbuffers-compiler (./run setup)")
        out.mkdir(parents=True, exist_ok=True)
        subprocess.run([flatc, "--python", "-o", str(out), str(SCHEMA)], check=True)
    if str(out) not in sys.path:
        sys.path.insert(0, str(out))
    return out


def module(name: str):
    """lmm.fb.<name>, e.g. module('Model')."""
    ensure_generated()
    return importlib.import_module(f"lmm.fb.{name}")
