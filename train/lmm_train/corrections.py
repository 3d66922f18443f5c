"""Pose corrections (schemas/lmm.fbs, Corrections): for the frames whose worst joint the
decompressor leaves further than a bound from the data, the file stores the difference of the pose
vectors (int8, one scale per frame), and the runtime adds it after decompressing. A few frames that
the network cannot reach (a rare pose) then cost their correction's bytes, not a larger network:
the error bound holds for every frame, as a classic codec's does."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import arith


COLUMN_FLOOR = 1e-3  # the smallest column scale: a constant value (a bone offset) needs no finer step
ROUNDS = 4           # export --max-error corrects a frame at most this many times


@dataclass
class Corrections:
    frames: np.ndarray          # [n] uint32, ascending; a frame listed again is corrected again, in order
    scales: np.ndarray          # [n] float32
    column_scales: np.ndarray   # [y_size] float32
    values: np.ndarray          # [n, y_size] int8

    def stored_bytes(self) -> int:
        return int(self.frames.size * 4 + self.scales.size * 4 + self.column_scales.size * 4 + self.values.size)


def correct(y: np.ndarray, true: np.ndarray, frames: np.ndarray) -> Corrections:
    """The corrections that move pose vectors y [frames, y_size] of `frames` towards the data's
    (true, same shape): per frame, the difference over each value's standard deviation in the data
    (the column scales, floored), quantised to int8 with one symmetric scale per frame."""
    frames = np.asarray(frames, np.int64)
    true = np.asarray(true, np.float32)
    columns = np.maximum(true.astype(np.float64).std(axis=0), COLUMN_FLOOR).astype(np.float32)
    diff = (true[frames] - np.asarray(y, np.float32)[frames]).astype(np.float32)
    top = np.abs(diff / columns).max(axis=1, initial=0.0)
    scales = np.where(top > 0, top / arith.INT8_MAX, 1.0).astype(np.float32)
    step = (scales[:, None] * columns[None, :]).astype(np.float32)
    q = np.clip(np.rint(diff / step), -arith.INT8_MAX, arith.INT8_MAX).astype(np.int8)
    return Corrections(frames=frames.astype(np.uint32), scales=scales, column_scales=columns, values=q)


def merge(rounds: list, y_size: int) -> Corrections:
    """One Corrections of several rounds (each correcting what the ones before left), a frame's
    entries in round order."""
    if not rounds:
        return Corrections(frames=np.zeros(0, np.uint32), scales=np.zeros(0, np.float32),
                           column_scales=np.ones(y_size, np.float32), values=np.zeros((0, y_size), np.int8))
    frames = np.concatenate([r.frames for r in rounds])
    order = np.argsort(frames, kind="stable")
    return Corrections(frames=frames[order], scales=np.concatenate([r.scales for r in rounds])[order],
                       column_scales=rounds[0].column_scales,
                       values=np.concatenate([r.values for r in rounds])[order])


def apply(y: np.ndarray, c: Corrections | None) -> np.ndarray:
    """y with the corrections added, as the runtime adds them (a float32 product, then a sum; a
    frame's entries one after another)."""
    if c is None or c.frames.size == 0:
        return y
    y = np.array(y, np.float32, copy=True)
    step = (c.scales[:, None] * c.column_scales[None, :]).astype(np.float32)
    np.add.at(y, c.frames.astype(np.int64), (step * c.values.astype(np.float32)).astype(np.float32))
    return y
