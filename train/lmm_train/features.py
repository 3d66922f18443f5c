"""One clip's feature vectors x and pose vectors y (layouts.feature_layout, layouts.pose_layout),
as the reference implementation's generate_database.py computes them: central-difference
velocities, toe-speed contacts, trajectory features 20/40/60 frames ahead at 60 Hz."""
from __future__ import annotations

import numpy as np

from . import layouts, quat
from .signals import angular_velocity, central_difference
from .simbone import FORWARD

CONTACT_SPEED = 0.15          # m/s: a toe slower than this is on the ground
CONTACT_MAJORITY = 5          # frames: a contact is the majority over this many, so flickers do not count
TRAJECTORY_FRAMES_60HZ = (20, 40, 60)
TRAJECTORY_FPS = 60.0         # the rate TRAJECTORY_FRAMES_60HZ count in


def toe_contacts(gvel: np.ndarray, toes: list) -> np.ndarray:
    """[F, len(toes)] 1.0 where a toe is on the ground (slower than CONTACT_SPEED for most of the
    CONTACT_MAJORITY frames around), else 0.0."""
    F = len(gvel)
    contact = (np.linalg.norm(gvel[:, toes], axis=-1) < CONTACT_SPEED).astype(np.float64)
    r = CONTACT_MAJORITY // 2
    padded = np.concatenate([np.repeat(contact[:1], r, 0), contact, np.repeat(contact[-1:], r, 0)], 0)
    return (sum(padded[i:i + F] for i in range(CONTACT_MAJORITY)) > r).astype(np.float64)


def clip_features_and_pose(lrot, lpos, parents, roles, fps) -> tuple:
    """x [F, X] (layouts.feature_layout) and y [F, D] (layouts.pose_layout) of one clip whose joint 0
    is the simulation bone (world space)."""
    F, J = lrot.shape[:2]
    lvel = central_difference(lpos, fps)
    lang = angular_velocity(lrot, fps)
    grot, gpos = quat.fk(lrot, lpos, parents)
    gvel = central_difference(gpos, fps)
    r0, p0 = grot[:, 0], gpos[:, 0]

    def local(v):
        return quat.inv_mul_vec(r0, v)
    lf, rf, hips = roles["left_foot"], roles["right_foot"], roles["hips"]
    traj_pos, traj_dir = [], []
    for k60 in TRAJECTORY_FRAMES_60HZ:
        k = max(1, int(round(k60 * fps / TRAJECTORY_FPS)))
        idx = np.minimum(np.arange(F) + k, F - 1)
        traj_pos.append(local(p0[idx] - p0)[:, [0, 2]])
        traj_dir.append(local(quat.mul_vec(r0[idx], np.broadcast_to(FORWARD, p0.shape)))[:, [0, 2]])
    x = layouts.pack({
        "left_foot_position": local(gpos[:, lf] - p0), "right_foot_position": local(gpos[:, rf] - p0),
        "left_foot_velocity": local(gvel[:, lf]), "right_foot_velocity": local(gvel[:, rf]),
        "hip_velocity": local(gvel[:, hips]),
        "trajectory_position": np.concatenate(traj_pos, axis=-1),
        "trajectory_direction": np.concatenate(traj_dir, axis=-1)}, layouts.feature_layout())

    contact = toe_contacts(gvel, [roles.get("left_toe", lf), roles.get("right_toe", rf)])

    y = layouts.pack({
        "local_position": lpos[:, 1:],
        layouts.ROTATION: quat.to_xform_xy(lrot[:, 1:]).reshape(F, J - 1, -1),
        "local_velocity": lvel[:, 1:],
        "local_angular_velocity": lang[:, 1:],
        "root_velocity": quat.inv_mul_vec(lrot[:, 0], lvel[:, 0]),
        "root_angular_velocity": quat.inv_mul_vec(lrot[:, 0], lang[:, 0]),
        "contacts": contact}, layouts.pose_layout(J))
    return x, y, gpos
