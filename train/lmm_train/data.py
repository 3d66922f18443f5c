"""Where the motion capture lives: --data DIR, else $LMM_DATA, else ../shared/mocap beside the
checkout (an installed trainer, with no checkout: the working folder). A clear error when LaFAN1 is
missing says where to get it."""
from __future__ import annotations

import os
from pathlib import Path

from . import resources
from .errors import UserError

REPO = resources.TREE   # None when installed
DEFAULT = REPO.parent / "shared" / "mocap" if REPO is not None else Path(".")
LAFAN1_URL = "https://github.com/ubisoft/ubisoft-laforge-animation-dataset"

# The demo's locomotion takes (the reference trains on walk4/obstacles/multipleActions).
DEMO_TAKES = ("walk4_subject1", "obstacles1_subject1", "obstacles1_subject2", "obstacles3_subject3",
              "obstacles3_subject4", "multipleActions1_subject1", "multipleActions1_subject2",
              "multipleActions1_subject3", "multipleActions1_subject4")


def data_dir(flag: str | None = None) -> Path:
    if flag:
        return Path(flag)
    if os.environ.get("LMM_DATA"):
        return Path(os.environ["LMM_DATA"])
    return DEFAULT


def lafan1_dir(flag: str | None = None) -> Path:
    d = data_dir(flag) / "lafan1"
    if not d.is_dir() or not any(d.glob("*.bvh")):
        raise UserError(f"LaFAN1 not found in {d}. Get it from {LAFAN1_URL} (lafan1.zip, CC BY-NC-ND 4.0), "
                        f"unzip the .bvh files into {d}, or point --data / LMM_DATA at a folder that has lafan1/")
    return d


def resolve_inputs(items: list, data: str | None) -> list:
    """BVH paths from files, folders (all *.bvh inside) and glob patterns relative to the data dir."""
    root = data_dir(data)
    out = []
    for item in items:
        p = Path(item)
        if not p.exists() and not p.is_absolute():
            q = root / item
            if q.exists() or any(ch in item for ch in "*?["):
                p = q
        if p.is_dir():
            out.extend(sorted(p.glob("*.bvh")))
        elif any(ch in str(p) for ch in "*?["):
            if p.is_absolute():
                matches = sorted(Path(p.anchor or ".").glob(str(p.relative_to(p.anchor))))
            else:
                matches = sorted(Path(".").glob(str(p)))
            if not matches:
                raise UserError(f"no BVH files match {item}")
            out.extend(matches)
        elif p.exists():
            out.append(p)
        else:
            raise UserError(f"{item}: no such file or folder (data folder: {root})")
    return out


# The four takes ACL was measured on (../shared/ANCHORS.md), for the rate-distortion curve.
ACL_TAKES = ("walk4_subject1", "obstacles1_subject1", "obstacles1_subject2", "multipleActions1_subject1")


def demo_files(data: str | None, takes: tuple = DEMO_TAKES) -> list:
    """The BVH files of LaFAN1 `takes` (default the demo's) in the data folder."""
    d = lafan1_dir(data)
    files = [d / f"{t}.bvh" for t in takes]
    missing = [f.name for f in files if not f.exists()]
    if missing:
        raise UserError(f"LaFAN1 in {d} lacks {', '.join(missing)}; get the full set from {LAFAN1_URL}")
    return files
