"""Pose vectors -> BVH (the simulation bone as the root, moving by the integrated root velocity),
for Blender or any BVH viewer. Units: centimetres, as most tools expect."""
from __future__ import annotations

import numpy as np

from . import bvh, quat
from .database import decode_y


def integrate_root(y: np.ndarray, joints: int, fps: float) -> tuple:
    """World trajectory of the simulation bone from the root velocities stored in y."""
    d = decode_y(y, joints)
    n = len(y)
    pos = np.zeros((n, 3))
    rot = np.zeros((n, 4))
    rot[0] = [1.0, 0.0, 0.0, 0.0]
    for t in range(1, n):
        rot[t] = quat.normalize(quat.mul(quat.from_scaled_angle_axis(quat.mul_vec(rot[t - 1], d["rang"][t - 1]) / fps), rot[t - 1]))
        pos[t] = pos[t - 1] + quat.mul_vec(rot[t - 1], d["rvel"][t - 1]) / fps
    return pos, rot


def write(path, skeleton, y: np.ndarray, centimetres: bool = True) -> None:
    J = len(skeleton.names)
    d = decode_y(y.astype(np.float64), J)
    n = len(y)
    lrot = np.zeros((n, J, 4))
    lpos = np.zeros((n, J, 3))
    lrot[:, 1:] = quat.from_xform_xy(d["txy"])
    lpos[:, 1:] = d["pos"]
    lpos[:, 0], lrot[:, 0] = integrate_root(y.astype(np.float64), J, skeleton.fps)
    s = 100.0 if centimetres else 1.0
    offsets = np.asarray(skeleton.offsets, np.float64) * s
    bvh.save(path, skeleton.names, skeleton.parents, offsets, lpos * s, lrot, 1.0 / skeleton.fps,
             position_joints=(0, 1))
