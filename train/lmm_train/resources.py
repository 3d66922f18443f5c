"""The files the trainer reads besides its own code, installed or run from the source tree.

Run from the tree (./run train, PYTHONPATH=train), they are the repository's: VERSION, schemas/lmm.fbs,
schemas/layouts.json, and the schema's FlatBuffers module under build/ ($LMM_FBS_PY, see fbs.py). The
package build (train/setup.py) copies the two schema files into lmm_train/schemas/ and generates the
module into lmm_train/_generated/, so an installed lmm_train needs no tree: it uses those copies, and
its version is the installed distribution's (which the build read from VERSION).
"""
from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
SCHEMAS = PACKAGE / "schemas"          # the installed copies (written by the package build only)
GENERATED = PACKAGE / "_generated"     # the installed lmm.fb module (likewise)
INSTALLED = (SCHEMAS / "lmm.fbs").is_file()
TREE = None if INSTALLED else PACKAGE.parents[1]   # the repository this package sits in (train/lmm_train)
DISTRIBUTION = "lmm-train"


def schema() -> Path:
    """The model format, schemas/lmm.fbs."""
    return SCHEMAS / "lmm.fbs" if INSTALLED else TREE / "schemas" / "lmm.fbs"


def layouts_table() -> Path:
    """The x and y layouts, schemas/layouts.json."""
    return SCHEMAS / "layouts.json" if INSTALLED else TREE / "schemas" / "layouts.json"


def version() -> str:
    """The repository's VERSION (the one source of it), or the installed distribution's."""
    if not INSTALLED:
        return (TREE / "VERSION").read_text().strip()
    from importlib.metadata import PackageNotFoundError, version as dist_version
    try:
        return dist_version(DISTRIBUTION)
    except PackageNotFoundError:   # the package's files copied somewhere without its metadata
        return "unknown"
