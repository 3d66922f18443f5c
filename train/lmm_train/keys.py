"""Latents at key frames: the compressed database stores z only at key frames, each latent
dimension with its own bit width, scale and offset, and the runtime interpolates between the keys
(schemas/lmm.fbs, LatentKeys; lib/format/keys.cpp reads them). This module holds the rules the
runtime follows (where the keys are, how a frame's z is interpolated, how the bits are packed),
the bit allocation, the fine-tuning of the networks on interpolated, quantised latents, and the
refinement of the stored keys against the exported decompressor.

The rules, in the order the runtime applies them:
  keys      with stride k > 0: every clip's frames start, start + k, ... and its last frame; with
            stride 0 the file's mask marks them. Every clip's first and last frame is a key.
  values    key i, dimension d: q = the bits[d]-bit unsigned integer at bit
            i * sum(bits) + sum(bits[:d]) of the data (least significant bit first);
            value = offset[d] + scale[d] * q (bits[d] = 0: the offset).
  a frame   f between keys k1 <= f <= k2 (the two keys around it), s = (f - k1) / (k2 - k1):
            linear:  z = (1 - s) p1 + s p2;
            hermite: cubic Hermite with Catmull-Rom tangents from the neighbouring keys k0 < k1 and
            k3 > k2 of the same clip, m1 = (p2 - p0) (k2 - k1) / (k2 - k0), m2 = (p3 - p1) (k2 - k1) /
            (k3 - k1); at a clip's first (last) key the tangent is one-sided, m = p2 - p1.
            Both as four weights on p0..p3 (`weights`), summed in that order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import UserError

INTERPOLATIONS = {"linear": 0, "hermite": 1}
MAX_BITS = 8     # bits per latent value (lib/format/bounds.h, kMaxKeyBits)
MARGIN = 0.02    # the quantisation grid spans the keys' range widened by this share each side


@dataclass
class LatentKeys:
    """What the file stores (schemas/lmm.fbs LatentKeys): key positions (a stride, or a mask), the
    interpolation, and the keys' values as packed per-dimension bit fields."""
    stride: int
    interpolation: str
    bits: np.ndarray       # [latent] uint8
    scales: np.ndarray     # [latent] float32
    offsets: np.ndarray    # [latent] float32
    data: np.ndarray       # packed uint8
    mask: np.ndarray | None = None   # stride 0: one bit per frame, least significant first

    def stored_bytes(self) -> int:
        """Bytes of pose data these keys cost in the file (values, per-dimension grid, mask)."""
        mask = 0 if self.mask is None else self.mask.size
        return int(self.data.size + self.bits.size + 4 * (self.scales.size + self.offsets.size) + mask)


# -- where the keys are, and a frame's weights -------------------------------------------------

def key_frames(clips: list, stride: int) -> np.ndarray:
    """The key frames of uniform keys: each clip's start, every stride-th frame after it, its last."""
    if stride < 1:
        raise UserError(f"key stride {stride}: expected at least 1")
    out = []
    for _, start, end in clips:
        out.append(np.arange(start, end, stride))
        out.append([end - 1])
    return np.unique(np.concatenate(out).astype(np.int64)) if out else np.zeros(0, np.int64)


def adaptive_key_frames(z: np.ndarray, clips: list, gain: np.ndarray, tolerance: float, max_gap: int) -> np.ndarray:
    """Keys placed where the latent needs them, as a codec drops keys: per clip, from its first and
    last frame, the interval whose worst frame is furthest from the straight line between its keys
    is split at that frame (Douglas-Peucker) while that distance exceeds `tolerance` or the
    interval is longer than `max_gap`. The distance of a frame is its estimated joint displacement
    sqrt(sum_d gain_d (z_d - line_d)^2), gain the sensitivity of the pose to each dimension."""
    g = np.asarray(gain, np.float64)
    z = np.asarray(z, np.float64)
    out = []
    for _, start, end in clips:
        todo, chosen = [(start, end - 1)], {start, end - 1}
        while todo:
            a, b = todo.pop()
            if b - a < 2:
                continue
            t = (np.arange(a + 1, b) - a) / (b - a)
            line = z[a] + t[:, None] * (z[b] - z[a])
            d = np.sqrt((np.square(z[a + 1:b] - line) * g).sum(axis=1))
            i = int(np.argmax(d))
            if d[i] > tolerance or b - a > max_gap:
                m = a + 1 + i if d[i] > tolerance else (a + b) // 2
                chosen.add(m)
                todo += [(a, m), (m, b)]
        out.append(sorted(chosen))
    return np.array(sorted({f for c in out for f in c}), np.int64)


def clip_bounds(keys: np.ndarray, clips: list) -> tuple:
    """Per key, (is a clip's first frame, is a clip's last frame)."""
    first = np.isin(keys, [c[1] for c in clips])
    last = np.isin(keys, [c[2] - 1 for c in clips])
    return first, last


def weights(frames: int, keys: np.ndarray, clips: list, interpolation: str) -> tuple:
    """(index [frames, 4] of the keys p0..p3 around each frame, float32 weights [frames, 4]) so that
    z_f = sum_j w_fj value[index_fj], by the module's rules."""
    if interpolation not in INTERPOLATIONS:
        raise UserError(f"interpolation '{interpolation}': expected one of {', '.join(INTERPOLATIONS)}")
    f = np.arange(frames)
    i1 = np.searchsorted(keys, f, side="right") - 1
    if frames and (i1.min() < 0 or keys[-1] != frames - 1):
        raise UserError("the keys must include the first and the last frame")
    on_key = keys[i1] == f
    i2 = np.where(on_key, i1, np.minimum(i1 + 1, len(keys) - 1))
    k1, k2 = keys[i1].astype(np.float64), keys[i2].astype(np.float64)
    h = k2 - k1
    s = np.where(h > 0, (f - k1) / np.where(h > 0, h, 1), 0.0)
    idx = np.stack([i1, i1, i2, i2], axis=1)
    w = np.zeros((frames, 4), np.float64)
    if interpolation == "linear":
        w[:, 1], w[:, 2] = 1 - s, s
        return idx, w.astype(np.float32)
    first, last = clip_bounds(keys, clips)
    has0 = ~first[i1] & (i1 > 0)
    has3 = ~last[i2] & (i2 + 1 < len(keys))
    i0 = np.where(has0, i1 - 1, i1)
    i3 = np.where(has3, i2 + 1, i2)
    k0, k3 = keys[i0].astype(np.float64), keys[i3].astype(np.float64)
    a1 = np.where(has0, h / np.where(has0, k2 - k0, 1), 1.0)
    a2 = np.where(has3, h / np.where(has3, k3 - k1, 1), 1.0)
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    w[:, 0] = -h10 * a1
    w[:, 1] = h00 - h11 * a2
    w[:, 2] = h10 * a1 + h01
    w[:, 3] = h11 * a2
    idx[:, 0], idx[:, 3] = i0, i3
    return idx, w.astype(np.float32)


def interpolate(values: np.ndarray, idx: np.ndarray, w: np.ndarray) -> np.ndarray:
    """z of every frame from the keys' values (float32, the weights summed p0 to p3)."""
    v = np.asarray(values, np.float32)
    out = w[:, 0:1] * v[idx[:, 0]]
    for j in range(1, 4):
        out = out + w[:, j:j + 1] * v[idx[:, j]]
    return out.astype(np.float32)


def window_matrix(stride: int, interpolation: str) -> tuple:
    """For training: a window of consecutive frames inside one clip, its key positions and the
    [frames, keys] matrix that interpolates them (linear: 2 keys, stride + 1 frames; hermite:
    4 keys, 3 stride + 1 frames, the outer keys ends of a clip)."""
    n_keys = 2 if interpolation == "linear" else 4
    frames = (n_keys - 1) * stride + 1
    keys = np.arange(n_keys) * stride
    idx, w = weights(frames, keys, [("window", 0, frames)], interpolation)
    m = np.zeros((frames, n_keys), np.float32)
    for j in range(4):
        np.add.at(m, (np.arange(frames), idx[:, j]), w[:, j])
    return keys, m


# -- bits ------------------------------------------------------------------------------------

def allocate_bits(importance: np.ndarray, total: int, max_bits: int = MAX_BITS) -> np.ndarray:
    """Bits per dimension summing to `total`, one at a time to the dimension whose quantisation
    error would fall most: importance_d 4^-bits_d (the high-rate distortion of a uniform quantiser,
    weighted by how much the dimension moves the pose)."""
    imp = np.maximum(np.asarray(importance, np.float64), 1e-30)
    if not 0 <= total <= max_bits * imp.size:
        raise UserError(f"{total} bits per key: expected 0 to {max_bits * imp.size} for a latent of {imp.size}")
    bits = np.zeros(imp.size, np.int64)
    for _ in range(total):
        gain = np.where(bits < max_bits, imp * 4.0 ** -bits, -1.0)
        bits[int(np.argmax(gain))] += 1
    return bits.astype(np.uint8)


def grid(values: np.ndarray, bits: np.ndarray, margin: float = MARGIN) -> tuple:
    """(scales, offsets) of a uniform grid over each dimension's range (widened by `margin`) with
    2^bits levels; a 0-bit dimension is its mean."""
    v = np.asarray(values, np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    pad = (hi - lo) * margin
    lo, hi = lo - pad, hi + pad
    levels = (1 << bits.astype(np.int64)) - 1
    scales = np.where((levels > 0) & (hi > lo), (hi - lo) / np.maximum(levels, 1), 1.0)
    offsets = np.where(levels > 0, lo, v.mean(axis=0))
    return scales.astype(np.float32), offsets.astype(np.float32)


def quantise(values: np.ndarray, bits: np.ndarray, scales: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The unsigned integers q in [0, 2^bits - 1] nearest each value (int64)."""
    levels = (1 << bits.astype(np.int64)) - 1
    q = np.rint((np.asarray(values, np.float32) - offsets) / scales)
    return np.clip(q, 0, levels).astype(np.int64)


def dequantise(q: np.ndarray, scales: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    return (offsets + scales * q.astype(np.float32)).astype(np.float32)


def pack(q: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """Keys after keys, each its dimensions' bit fields, least significant bit first."""
    bits = bits.astype(np.int64)
    per_key = int(bits.sum())
    q = np.asarray(q, np.int64)
    flat = np.zeros(q.shape[0] * per_key, np.uint8)
    offset = np.concatenate([[0], np.cumsum(bits)[:-1]])
    base = np.arange(q.shape[0])[:, None] * per_key + offset[None, :]
    for b in range(int(bits.max(initial=0))):
        on = bits > b
        flat[(base[:, on] + b).reshape(-1)] = ((q[:, on] >> b) & 1).reshape(-1)
    return np.packbits(flat, bitorder="little")


def unpack(data: np.ndarray, bits: np.ndarray, keys: int) -> np.ndarray:
    bits = bits.astype(np.int64)
    per_key = int(bits.sum())
    flat = np.unpackbits(np.asarray(data, np.uint8), bitorder="little")[:keys * per_key].astype(np.int64)
    offset = np.concatenate([[0], np.cumsum(bits)[:-1]])
    base = np.arange(keys)[:, None] * per_key + offset[None, :]
    q = np.zeros((keys, bits.size), np.int64)
    for b in range(int(bits.max(initial=0))):
        on = bits > b
        q[:, on] |= flat[base[:, on] + b] << b
    return q


def encode(values: np.ndarray, keys: np.ndarray, clips: list, stride: int, interpolation: str, bits: np.ndarray,
           scales: np.ndarray, offsets: np.ndarray, frames: int) -> LatentKeys:
    """The file's LatentKeys of key values [keys, latent] (uniform stride, or a mask with stride 0)."""
    q = quantise(values, bits, scales, offsets)
    mask = None
    if stride == 0:
        m = np.zeros(frames, np.uint8)
        m[keys] = 1
        mask = np.packbits(m, bitorder="little")
    return LatentKeys(stride=stride, interpolation=interpolation, bits=bits.astype(np.uint8),
                      scales=scales.astype(np.float32), offsets=offsets.astype(np.float32), data=pack(q, bits),
                      mask=mask)


def key_positions(k: LatentKeys, clips: list, frames: int) -> np.ndarray:
    if k.stride > 0:
        return key_frames(clips, k.stride)
    return np.nonzero(np.unpackbits(k.mask, bitorder="little")[:frames])[0].astype(np.int64)


def decode(k: LatentKeys, clips: list, frames: int) -> np.ndarray:
    """z of every frame, as the runtime computes it."""
    keys = key_positions(k, clips, frames)
    values = dequantise(unpack(k.data, k.bits, len(keys)), k.scales, k.offsets)
    idx, w = weights(frames, keys, clips, k.interpolation)
    return interpolate(values, idx, w)
