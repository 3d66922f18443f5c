"""Pose vectors -> BVH (the simulation bone as the root, moving by the integrated root velocity),
for Blender or any BVH viewer. Units: centimetres, as most tools expect."""
from __future__ import annotations

import numpy as np

from . import bvh, layouts, quat


def integrate_root(y: np.ndarray, joints: int, fps: float) -> tuple:
    """World trajectory of the simulation bone from the root velocities stored in y."""
    L = layouts.pose_layout(joints)
    rvel, rang = layouts.segment(y, L, "root_velocity"), layouts.segment(y, L, "root_angular_velocity")
    n = len(y)
    pos = np.zeros((n, 3))
    rot = np.zeros((n, 4))
    rot[0] = [1.0, 0.0, 0.0, 0.0]
    for t in range(1, n):
        turn = quat.from_scaled_angle_axis(quat.mul_vec(rot[t - 1], rang[t - 1]) / fps)
        rot[t] = quat.normalize(quat.mul(turn, rot[t - 1]))
        pos[t] = pos[t - 1] + quat.mul_vec(rot[t - 1], rvel[t - 1]) / fps
    return pos, rot


def write(path, skeleton, y: np.ndarray, centimetres: bool = True) -> None:
    J = len(skeleton.names)
    L = layouts.pose_layout(J)
    y = y.astype(np.float64)
    n = len(y)
    lrot = np.zeros((n, J, 4))
    lpos = np.zeros((n, J, 3))
    lrot[:, 1:] = quat.from_xform_xy(layouts.rotations(y, L))
    lpos[:, 1:] = layouts.segment(y, L, "local_position")
    lpos[:, 0], lrot[:, 0] = integrate_root(y, J, skeleton.fps)
    s = 100.0 if centimetres else 1.0
    offsets = np.asarray(skeleton.offsets, np.float64) * s
    bvh.save(path, skeleton.names, skeleton.parents, offsets, lpos * s, lrot, 1.0 / skeleton.fps,
             position_joints=(0, 1))
