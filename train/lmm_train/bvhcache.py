"""Parsed BVH takes cached on disk, so that rebuilding a database with other options (frame rate,
mirroring, trimming, a skeleton file) does not parse its files again: parsing is most of a build.

A take is cached as the parser gave it (bvh.BVH: local positions and rotations in file units, the
hierarchy, the frame time), keyed by the file's absolute path, size and modification time and by
max_frames; a file that changes is parsed again. Entries are .npz files (no pickle), written to a
temporary name and renamed. An entry that cannot be read is parsed again and rewritten.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from . import bvh as bvhio

VERSION = 1  # of the entry layout: a new one makes every old entry a miss


def default_dir() -> Path:
    """$LMM_CACHE, else $XDG_CACHE_HOME/lmm/bvh, else ~/.cache/lmm/bvh."""
    if os.environ.get("LMM_CACHE"):
        return Path(os.environ["LMM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "lmm" / "bvh"


def entry_path(cache: Path, path, max_frames: int | None) -> Path:
    p = Path(path).resolve()
    st = p.stat()
    key = f"{VERSION}|{p}|{st.st_size}|{st.st_mtime_ns}|{max_frames}"
    return Path(cache) / f"{p.stem}-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"


def _write(entry: Path, b: bvhio.BVH) -> None:
    entry.parent.mkdir(parents=True, exist_ok=True)
    tmp = entry.with_name(f"{entry.name}.{os.getpid()}.tmp.npz")
    end_sites = {str(j): [float(v) for v in e] for j, e in b.end_sites.items()}
    hierarchy = {"names": b.names, "channels": b.channels, "end_sites": end_sites}
    np.savez(tmp, hierarchy=np.array(json.dumps(hierarchy)), parents=b.parents, offsets=b.offsets,
             frame_time=np.float64(b.frame_time), positions=b.positions, rotations=b.rotations)
    tmp.replace(entry)


def _read(entry: Path, path) -> bvhio.BVH:
    with np.load(entry, allow_pickle=False) as d:
        h = json.loads(str(d["hierarchy"]))
        return bvhio.BVH(path=str(path), names=h["names"], parents=d["parents"], offsets=d["offsets"],
                         channels=h["channels"], frame_time=float(d["frame_time"]), positions=d["positions"],
                         rotations=d["rotations"],
                         end_sites={int(j): np.array(e) for j, e in h["end_sites"].items()})


def load(path, max_frames: int | None = None, cache: Path | None = None) -> tuple:
    """(bvh.BVH, 'hit' | 'miss' | 'off'): from the cache when it holds this file, else parsed (and
    stored when there is a cache)."""
    if cache is None:
        return bvhio.load(path, max_frames=max_frames), "off"
    entry = entry_path(cache, path, max_frames)
    if entry.exists():
        try:
            return _read(entry, path), "hit"
        except (OSError, ValueError, KeyError):
            pass  # unreadable (cut short, an older layout): parse again and rewrite it
    b = bvhio.load(path, max_frames=max_frames)
    try:
        _write(entry, b)
    except OSError:
        pass  # a read-only or full cache only costs the next build a parse
    return b, "miss"
