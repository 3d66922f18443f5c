"""The lmm runtime from Python, through its C API (include/lmm/lmm_c.h) and ctypes.

A small binding for the trainer's tests and tools: they can run a model file through the very
runtime an engine links, instead of a re-implementation. It needs the shared library: $LMM_LIB
names it; otherwise the build folder's (build/shared/liblmm.so, made with the tests, or
build/lib/liblmm.so in a BUILD_SHARED_LIBS build) or the system's (ctypes.util.find_library("lmm"))
is used.

    with runtime.Model.load("model.lmm") as m:
        y = m.decompress(x, z)
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
from pathlib import Path

import numpy as np

from .errors import UserError

_REPO = Path(__file__).resolve().parents[2]


class RuntimeCallError(UserError):
    """A call into the runtime failed: `code` is the C API's error name ("truncated", ...)."""

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code


class Transform(ctypes.Structure):
    _fields_ = [("rotation", ctypes.c_float * 4), ("position", ctypes.c_float * 3)]


def _candidates() -> list[str]:
    env = os.environ.get("LMM_LIB")
    if env:
        return [env]
    out = []
    for build in (os.environ.get("LMM_BUILD_DIR"), str(_REPO / "build")):
        if build:
            # shared/: the binding's copy beside a static lmm; lib/: lmm itself when BUILD_SHARED_LIBS=ON
            for sub in ("shared", "lib"):
                for name in ("liblmm.so", "liblmm.dylib", "lmm.dll"):
                    p = Path(build) / sub / name
                    if p.exists():
                        out.append(str(p))
    found = ctypes.util.find_library("lmm")
    if found:
        out.append(found)
    return out


_lib = None


def library() -> ctypes.CDLL:
    """The loaded runtime (loaded once)."""
    global _lib
    if _lib is not None:
        return _lib
    paths = _candidates()
    if not paths:
        raise UserError("the lmm shared library was not found: build it (./run build makes build/shared/liblmm.so) "
                        "or set LMM_LIB to its path")
    try:
        lib = ctypes.CDLL(paths[0])
    except OSError as e:
        raise UserError(f"{paths[0]}: cannot load the lmm shared library: {e}") from e
    f, u32, sz, i32 = ctypes.c_float, ctypes.c_uint32, ctypes.c_size_t, ctypes.c_int
    fp, vp = ctypes.POINTER(f), ctypes.c_void_p
    sigs = {
        "lmm_version": (ctypes.c_char_p, [ctypes.POINTER(i32)] * 3),
        "lmm_format_version": (u32, []),
        "lmm_error_name": (ctypes.c_char_p, [i32]),
        "lmm_last_error_message": (ctypes.c_char_p, []),
        "lmm_model_load_file": (i32, [ctypes.c_char_p, ctypes.POINTER(vp)]),
        "lmm_model_load_memory": (i32, [ctypes.c_char_p, sz, ctypes.POINTER(vp)]),
        "lmm_model_free": (None, [vp]),
        "lmm_model_feature_size": (u32, [vp]),
        "lmm_model_latent_size": (u32, [vp]),
        "lmm_model_pose_size": (u32, [vp]),
        "lmm_model_joint_count": (u32, [vp]),
        "lmm_model_frame_count": (u32, [vp]),
        "lmm_model_fps": (f, [vp]),
        "lmm_model_has_network": (i32, [vp, i32]),
        "lmm_model_joint": (i32, [vp, u32, ctypes.POINTER(ctypes.c_char_p), ctypes.POINTER(ctypes.c_int32), fp]),
        "lmm_workspace_create": (i32, [vp, sz, ctypes.POINTER(vp)]),
        "lmm_workspace_free": (None, [vp]),
        "lmm_decompress": (i32, [vp, vp, fp, sz, fp, sz, fp, sz]),
        "lmm_decompress_frame": (i32, [vp, vp, u32, fp, sz]),
        "lmm_decompress_batch": (i32, [vp, vp, sz, fp, sz, fp, sz, fp, sz]),
        "lmm_decompress_frames": (i32, [vp, vp, ctypes.POINTER(u32), sz, fp, sz]),
        "lmm_step": (i32, [vp, vp, fp, sz, fp, sz, fp, sz, fp, sz]),
        "lmm_project": (i32, [vp, vp, fp, sz, fp, sz, fp, sz]),
        "lmm_decode_pose": (i32, [vp, vp, fp, sz, ctypes.POINTER(Transform), ctypes.POINTER(Transform), sz]),
    }
    for name, (res, args) in sigs.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    _lib = lib
    return lib


def version() -> str:
    """The runtime library's version, "major.minor.patch"."""
    return library().lmm_version(None, None, None).decode()


def format_version() -> int:
    """The newest .lmm format version the runtime reads."""
    return int(library().lmm_format_version())


def _check(code: int) -> None:
    if code != 0:
        lib = library()
        raise RuntimeCallError(lib.lmm_error_name(code).decode(), lib.lmm_last_error_message().decode())


def _floats(a, rows_cols: tuple[int, ...] | None = None) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float32)
    return a if rows_cols is None else a.reshape(rows_cols)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_float))


class Model:
    """A loaded model and one workspace for it (one thread at a time, as in C)."""

    def __init__(self, handle: ctypes.c_void_p, max_batch: int):
        lib = library()
        self._model = handle
        self._ws = ctypes.c_void_p()
        self.feature_size = int(lib.lmm_model_feature_size(handle))
        self.latent_size = int(lib.lmm_model_latent_size(handle))
        self.pose_size = int(lib.lmm_model_pose_size(handle))
        self.joint_count = int(lib.lmm_model_joint_count(handle))
        self.frame_count = int(lib.lmm_model_frame_count(handle))
        self.fps = float(lib.lmm_model_fps(handle))
        try:
            _check(lib.lmm_workspace_create(handle, max_batch, ctypes.byref(self._ws)))
        except RuntimeCallError:
            lib.lmm_model_free(handle)
            raise

    @classmethod
    def load(cls, path, max_batch: int = 64) -> "Model":
        handle = ctypes.c_void_p()
        _check(library().lmm_model_load_file(os.fsencode(str(path)), ctypes.byref(handle)))
        return cls(handle, max_batch)

    @classmethod
    def from_bytes(cls, data: bytes, max_batch: int = 64) -> "Model":
        handle = ctypes.c_void_p()
        _check(library().lmm_model_load_memory(data, len(data), ctypes.byref(handle)))
        return cls(handle, max_batch)

    def close(self) -> None:
        lib = library()
        if self._ws:
            lib.lmm_workspace_free(self._ws)
            self._ws = ctypes.c_void_p()
        if self._model:
            lib.lmm_model_free(self._model)
            self._model = ctypes.c_void_p()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        if getattr(self, "_model", None):
            self.close()

    def has_network(self, role: str) -> bool:
        roles = {"compressor": 0, "decompressor": 1, "stepper": 2, "projector": 3}
        return bool(library().lmm_model_has_network(self._model, roles[role]))

    def skeleton(self) -> tuple[list[str], list[int], np.ndarray]:
        """(names, parents, offsets (joints x 3, metres))."""
        names, parents, offsets = [], [], np.zeros((self.joint_count, 3), np.float32)
        for j in range(self.joint_count):
            name, parent = ctypes.c_char_p(), ctypes.c_int32()
            _check(library().lmm_model_joint(self._model, j, ctypes.byref(name), ctypes.byref(parent),
                                             _ptr(offsets[j])))
            names.append(name.value.decode())
            parents.append(parent.value)
        return names, parents, offsets

    def decompress(self, x, z) -> np.ndarray:
        """y = Decompressor(x, z), for one row (1-D) or rows (2-D, rows x size)."""
        x, z = _floats(x), _floats(z)
        rows = 1 if x.ndim == 1 else x.shape[0]
        y = np.empty((rows, self.pose_size), np.float32)
        _check(library().lmm_decompress_batch(self._model, self._ws, rows, _ptr(x), x.size, _ptr(z), z.size,
                                              _ptr(y), y.size))
        return y[0] if x.ndim == 1 else y

    def decompress_frames(self, frames) -> np.ndarray:
        """The decompressed poses of database frames (frames x pose_size)."""
        f = np.ascontiguousarray(frames, dtype=np.uint32)
        y = np.empty((f.size, self.pose_size), np.float32)
        _check(library().lmm_decompress_frames(self._model, self._ws, f.ctypes.data_as(ctypes.POINTER(ctypes.c_uint32)),
                                               f.size, _ptr(y), y.size))
        return y

    def step(self, x, z) -> tuple[np.ndarray, np.ndarray]:
        x, z = _floats(x), _floats(z)
        xn, zn = np.empty_like(x), np.empty_like(z)
        _check(library().lmm_step(self._model, self._ws, _ptr(x), x.size, _ptr(z), z.size, _ptr(xn), xn.size,
                                  _ptr(zn), zn.size))
        return xn, zn

    def project(self, query) -> tuple[np.ndarray, np.ndarray]:
        q = _floats(query)
        xo, zo = np.empty(self.feature_size, np.float32), np.empty(self.latent_size, np.float32)
        _check(library().lmm_project(self._model, self._ws, _ptr(q), q.size, _ptr(xo), xo.size, _ptr(zo), zo.size))
        return xo, zo

    def decode_pose(self, y) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(local rotations (w, x, y, z), local positions, global rotations, global positions) of y."""
        y = _floats(y)
        local, glob = (Transform * self.joint_count)(), (Transform * self.joint_count)()
        _check(library().lmm_decode_pose(self._model, self._ws, _ptr(y), y.size, local, glob, self.joint_count))

        def arrays(ts):
            return (np.array([t.rotation[:] for t in ts], np.float32),
                    np.array([t.position[:] for t in ts], np.float32))

        lr, lp = arrays(local)
        gr, gp = arrays(glob)
        return lr, lp, gr, gp
