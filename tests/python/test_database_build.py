"""The database build at scale: files in worker processes, clips streamed through a folder instead
of held twice, and the parse cache (lmm_train/bvhcache.py)."""
import os

import numpy as np
import pytest

from lmm_train import bvhcache, data, database, skeleton
from lmm_train.errors import UserError

import synth

CFG = skeleton.SkeletonConfig()


def build(paths, **kw):
    return database.build([str(p) for p in paths], CFG, log=lambda m: None, **kw)


def takes(tmp_path, n=4):
    paths = []
    for i in range(n):
        p = tmp_path / f"take{i}.bvh"
        synth.write(p, frames=40 + 7 * i)
        paths.append(p)
    return paths


def same(a, b):
    """The same database. Values may differ in float32's last bit: numpy's SIMD loops round by the
    alignment of the arrays they get, which differs between a parsed and a cached take or another
    process (seen: 2e-10 on the demo's 162,542 frames)."""
    assert a.names == b.names and a.clips == b.clips and a.fps == b.fps and a.info == b.info
    np.testing.assert_array_equal(a.parents, b.parents)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a.y, b.y, rtol=1e-6, atol=1e-6)


def test_workers_and_cache_build_the_serial_database(tmp_path):
    paths = takes(tmp_path)
    serial = build(paths, mirror=True)
    cache = tmp_path / "cache"
    parallel = build(paths, mirror=True, jobs=2, cache=cache)
    same(serial, parallel)
    assert [c[0] for c in parallel.clips] == [f"take{i}{m}" for i in range(4) for m in ("", " (mirrored)")]
    assert len(list(cache.glob("*.npz"))) == 4
    # A rebuild with other options reads every take from the cache.
    for p in paths:
        assert bvhcache.load(p, cache=cache)[1] == "hit"
    rebuilt = build(paths, mirror=False, target_fps=30.0, jobs=2, cache=cache)
    assert rebuilt.frames < serial.frames and rebuilt.fps == 30.0
    same(rebuilt, build(paths, mirror=False, target_fps=30.0))


def test_the_cache_follows_the_file_and_survives_a_bad_entry(tmp_path):
    p = takes(tmp_path, 1)[0]
    cache = tmp_path / "cache"
    b, how = bvhcache.load(p, cache=cache)
    assert how == "miss"
    assert bvhcache.load(p, cache=cache)[1] == "hit"
    assert bvhcache.load(p, max_frames=10, cache=cache)[1] == "miss"  # another max_frames, another entry
    synth.write(p, frames=25)  # the file changes: parsed again
    os.utime(p, ns=(1, 1))
    b2, how = bvhcache.load(p, cache=cache)
    assert how == "miss" and b2.frames == 25
    entry = bvhcache.entry_path(cache, p, None)
    entry.write_bytes(b"not an npz")  # cut short or from an older layout: parsed again and rewritten
    b3, how = bvhcache.load(p, cache=cache)
    assert how == "miss" and b3.frames == 25
    np.testing.assert_array_equal(b3.rotations, bvhcache.load(p, cache=cache)[0].rotations)
    assert bvhcache.load(p, cache=None)[1] == "off"


def test_a_worker_refusing_a_file_names_it(tmp_path):
    paths = takes(tmp_path, 3)
    synth.write(paths[2], frames=10, names=[n.replace("Head", "Skull") for n, _, _ in synth.JOINTS])
    with pytest.raises(UserError, match="take2.bvh.*a different skeleton|a different skeleton.*take2"):
        build(paths, jobs=2)
    with pytest.raises(UserError, match="jobs must be at least 1"):
        build(paths, jobs=0)


def test_the_cache_default_is_the_user_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("LMM_CACHE", str(tmp_path / "c"))
    assert bvhcache.default_dir() == tmp_path / "c"
    monkeypatch.delenv("LMM_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert bvhcache.default_dir() == tmp_path / "x" / "lmm" / "bvh"
    assert database.default_jobs() >= 1


def test_real_takes_in_workers(tmp_path):
    files = [data.data_dir() / "lafan1/walk4_subject1.bvh", data.data_dir() / "lafan1/obstacles1_subject1.bvh"]
    a = build(files, max_frames=300, jobs=2, cache=tmp_path / "cache")
    same(a, build(files, max_frames=300))
