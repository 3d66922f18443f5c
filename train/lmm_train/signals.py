"""Signal helpers for motion sampled per frame: smoothing, central-difference velocities and angular
velocities, resampling to another frame rate."""
from __future__ import annotations

import math

import numpy as np

from . import quat


def smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 with edge padding (the reference uses Savitzky-Golay)."""
    if sigma_frames <= 0:
        return x
    radius = int(math.ceil(3 * sigma_frames))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_frames) ** 2)
    k /= k.sum()
    pad = np.concatenate([np.repeat(x[:1], radius, 0), x, np.repeat(x[-1:], radius, 0)], 0)
    out = np.zeros_like(x)
    for i, w in enumerate(k):
        out += w * pad[i:i + len(x)]
    return out


def central_difference(x: np.ndarray, fps: float) -> np.ndarray:
    v = np.empty_like(x)
    if len(x) < 4:
        v[:] = 0.0
        if len(x) > 1:
            v[:] = (x[-1] - x[0]) * fps / (len(x) - 1)
        return v
    v[1:-1] = 0.5 * (x[2:] - x[:-2]) * fps
    v[0] = v[1] - (v[3] - v[2])
    v[-1] = v[-2] + (v[-2] - v[-3])
    return v


def angular_velocity(rot: np.ndarray, fps: float) -> np.ndarray:
    w = np.zeros(rot.shape[:-1] + (3,))
    if len(rot) < 4:
        return w
    fwd = quat.to_scaled_angle_axis(quat.abs(quat.mul(rot[2:], quat.inv(rot[1:-1])))) * fps
    bwd = quat.to_scaled_angle_axis(quat.abs(quat.mul(rot[1:-1], quat.inv(rot[:-2])))) * fps
    w[1:-1] = 0.5 * (fwd + bwd)
    w[0] = w[1] - (w[3] - w[2])
    w[-1] = w[-2] + (w[-2] - w[-3])
    return w


def resample(rot: np.ndarray, pos: np.ndarray, fps: float, target: float) -> tuple:
    """Linear positions and slerped rotations at the target rate."""
    n = rot.shape[0]
    duration = (n - 1) / fps
    m = int(math.floor(duration * target + 1e-6)) + 1
    t = np.arange(m) * (fps / target)
    i0 = np.minimum(np.floor(t).astype(np.int64), n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    a = (t - i0)[:, None, None]
    pos_r = pos[i0] * (1 - a) + pos[i1] * a
    rot_r = quat.slerp(rot[i0], rot[i1], np.broadcast_to(a, rot[i0].shape[:-1] + (1,)))
    return quat.unroll(rot_r), pos_r
