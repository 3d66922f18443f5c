"""Quaternions (w, x, y, z) in numpy: Hamilton product, rotating column vectors. The runtime's
lib/pose/pose.cpp implements the same conversions; golden vectors pin the two together."""
from __future__ import annotations

import numpy as np


def normalize(q: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    return q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), eps)


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def inv(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype)


def mul_vec(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + q[..., :1] * t + np.cross(u, t)


def inv_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return mul(inv(a), b)


def inv_mul_vec(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return mul_vec(inv(q), v)


def abs(q: np.ndarray) -> np.ndarray:  # noqa: A001 - the antipode with w >= 0
    return np.where(q[..., :1] < 0.0, -q, q)


def unroll(q: np.ndarray) -> np.ndarray:
    """Flips signs along axis 0 (time) so consecutive quaternions are in the same hemisphere."""
    q = q.copy()
    for t in range(1, len(q)):
        d = np.sum(q[t] * q[t - 1], axis=-1)
        q[t][d < 0.0] *= -1.0
    return q


def from_angle_axis(angle: np.ndarray, axis: np.ndarray) -> np.ndarray:
    c = np.cos(angle / 2.0)[..., None]
    s = np.sin(angle / 2.0)[..., None]
    return np.concatenate([c, s * axis], axis=-1)


_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}


def from_euler(angles: np.ndarray, order: str) -> np.ndarray:
    """angles[..., i] in radians about axis order[i]; the rotation is R(order[0]) R(order[1]) R(order[2])
    (BVH's channel order)."""
    q = from_angle_axis(angles[..., 0], _AXES[order[0]])
    for i in (1, 2):
        q = mul(q, from_angle_axis(angles[..., i], _AXES[order[i]]))
    return q


def to_xform(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    x2, y2, z2 = x + x, y + y, z + z
    xx, yy, zz = x * x2, y * y2, z * z2
    wx, wy, wz = w * x2, w * y2, w * z2
    xy, yz, xz = x * y2, y * z2, x * z2
    return np.stack([
        np.stack([1.0 - (yy + zz), xy - wz, xz + wy], axis=-1),
        np.stack([xy + wz, 1.0 - (xx + zz), yz - wx], axis=-1),
        np.stack([xz - wy, yz + wx, 1.0 - (xx + yy)], axis=-1)], axis=-2)


def to_xform_xy(q: np.ndarray) -> np.ndarray:
    """The first two columns of the rotation matrix, [..., 3, 2]; flattened row-major into 6 values
    (m00 m01 m10 m11 m20 m21) in the pose vector."""
    return to_xform(q)[..., :2]


def from_xform(m: np.ndarray) -> np.ndarray:
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    a = np.stack([m21 - m12, 1.0 + m00 - m11 - m22, m10 + m01, m02 + m20], axis=-1)
    b = np.stack([m02 - m20, m10 + m01, 1.0 - m00 + m11 - m22, m21 + m12], axis=-1)
    c = np.stack([m10 - m01, m02 + m20, m21 + m12, 1.0 - m00 - m11 + m22], axis=-1)
    d = np.stack([1.0 + m00 + m11 + m22, m21 - m12, m02 - m20, m10 - m01], axis=-1)
    q = np.where((m22 < 0.0)[..., None], np.where((m00 > m11)[..., None], a, b),
                 np.where((m00 < -m11)[..., None], c, d))
    return normalize(q)


def from_xform_xy(m: np.ndarray) -> np.ndarray:
    """Inverse of to_xform_xy, re-orthonormalising (Gram-Schmidt) like lmm::quat_from_xform_xy."""
    c0 = m[..., :, 0]
    c1 = m[..., :, 1]
    c2 = np.cross(c0, c1)
    c2 = c2 / np.maximum(np.linalg.norm(c2, axis=-1, keepdims=True), 1e-12)
    c1 = np.cross(c2, c0)
    c1 = c1 / np.maximum(np.linalg.norm(c1, axis=-1, keepdims=True), 1e-12)
    c0 = c0 / np.maximum(np.linalg.norm(c0, axis=-1, keepdims=True), 1e-12)
    return from_xform(np.stack([c0, c1, c2], axis=-1))


def to_scaled_angle_axis(q: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """Rotation vector (axis * angle) of a unit quaternion; expects w >= 0 for the short way."""
    length = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2.0 * np.arctan2(length, q[..., 0])
    scale = np.where(length < eps, 2.0, angle / np.maximum(length, eps))
    return q[..., 1:] * scale[..., None]


def from_scaled_angle_axis(v: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    angle = np.linalg.norm(v, axis=-1)
    axis = v / np.maximum(angle, eps)[..., None]
    q = from_angle_axis(angle, axis)
    return np.where((angle < eps)[..., None], normalize(np.concatenate([np.ones_like(v[..., :1]), v / 2.0], -1)), q)


def between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking direction a to direction b."""
    c = np.cross(a, b)
    w = np.sqrt(np.sum(a * a, -1) * np.sum(b * b, -1))[..., None] + np.sum(a * b, -1)[..., None]
    return normalize(np.concatenate([w, c], axis=-1))


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0.0, -b, b)
    d = np.abs(d)
    t = np.asarray(t)[..., None] if np.ndim(t) == a.ndim - 1 else t
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(theta)
    small = s < 1e-6
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, s))
    wb = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, s))
    return normalize(wa * a + wb * b)


def fk(rotations: np.ndarray, positions: np.ndarray, parents) -> tuple:
    """Global rotations and positions from local ones, [..., J, 4] and [..., J, 3]."""
    grot = np.empty_like(rotations)
    gpos = np.empty_like(positions)
    for j, p in enumerate(parents):
        if p < 0:
            grot[..., j, :] = rotations[..., j, :]
            gpos[..., j, :] = positions[..., j, :]
        else:
            gpos[..., j, :] = gpos[..., p, :] + mul_vec(grot[..., p, :], positions[..., j, :])
            grot[..., j, :] = mul(grot[..., p, :], rotations[..., j, :])
    return grot, gpos


def ik(grot: np.ndarray, gpos: np.ndarray, parents) -> tuple:
    """Local rotations and positions from global ones (inverse of fk)."""
    lrot = np.empty_like(grot)
    lpos = np.empty_like(gpos)
    for j, p in enumerate(parents):
        if p < 0:
            lrot[..., j, :] = grot[..., j, :]
            lpos[..., j, :] = gpos[..., j, :]
        else:
            lrot[..., j, :] = inv_mul(grot[..., p, :], grot[..., j, :])
            lpos[..., j, :] = inv_mul_vec(grot[..., p, :], gpos[..., j, :] - gpos[..., p, :])
    return lrot, lpos
