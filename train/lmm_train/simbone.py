"""The simulation bone: the character's root on the ground. The one deliberate difference from the
reference implementation's generate_database.py: the reference places it under Spine2 and turns
it with the hips' forward axis; lmm places it under the hips (a role every skeleton has) and turns
it with a facing that stays defined when the pelvis lies on its side or faces the floor (see
simulation_bone)."""
from __future__ import annotations

import numpy as np

from . import quat
from .errors import UserError
from .signals import smooth

UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, 1.0])
POSITION_SIGMA_S = 0.1   # Gaussian smoothing of the position on the ground
HEADING_SIGMA_S = 0.2    # and of the heading angle


def leg_root(parents, offsets: np.ndarray, foot: int, hips: int) -> int:
    """The first joint on the way from the hips down to `foot` that sits away from the hips
    (CMU's LHipJoint has a zero offset, the next joint is the hip)."""
    path = [foot]
    while parents[path[-1]] != hips:
        path.append(parents[path[-1]])
        if path[-1] < 0:
            raise UserError("the feet are not below the hips in the hierarchy")
    reach = np.zeros(3)
    for j in reversed(path):
        reach = reach + offsets[j]
        if np.linalg.norm(reach) > 0.01:
            return j
    return path[-1]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def facing(grot: np.ndarray, gpos: np.ndarray, offsets: np.ndarray, parents, roles: dict) -> np.ndarray:
    """Per frame, the horizontal facing of the pelvis [F, 3], a unit vector: f_h - f_y u_h, from
    the pelvis' forward axis f and up axis u (f_h, u_h: their horizontal parts; f_y: the
    vertical part of f). Standing or on its side, the pelvis faces along f (the reference's
    choice, which fails as f turns vertical: lying on the back or the belly). Tipping backward,
    f turns up and the head falls behind, so -u_h points where the pelvis faced; tipping
    forward, f turns down and u_h points ahead: -f_y u_h follows both, and the sum stays along
    the original facing however far the pelvis pitches or rolls, short of a pitch of 128
    degrees (a back bend to the floor). No frame depends on another, so an upright pelvis always
    faces its front (a facing that followed the previous frame's sign once came out of a fall
    facing backwards and stayed so). The axes are not named by any rig convention, so they are
    found in the hips' frame from the data: the line across the upper legs, the hips' usual up
    direction (two passes, the second over the frames nearest it) and their cross product."""
    hips = roles["hips"]
    left = leg_root(parents, offsets, roles["left_foot"], hips)
    right = leg_root(parents, offsets, roles["right_foot"], hips)
    shape = gpos[:, hips].shape
    across = _unit(quat.inv_mul_vec(grot[:, hips], gpos[:, left] - gpos[:, right]).mean(axis=0))
    up_local = quat.inv_mul_vec(grot[:, hips], np.broadcast_to(UP, shape))
    up = _unit(up_local.mean(axis=0))
    weight = np.maximum(up_local @ up, 0.0) ** 4
    if weight.sum() > 0.0:
        up = _unit((weight[:, None] * up_local).sum(axis=0))
    up = _unit(up - np.dot(up, across) * across)  # square to the leg line
    forward_local = _unit(np.cross(across, up))
    f = quat.mul_vec(grot[:, hips], np.broadcast_to(forward_local, shape))
    u = quat.mul_vec(grot[:, hips], np.broadcast_to(up, shape))
    ground = np.array([1.0, 0.0, 1.0])
    v = f * ground - f[:, 1:2] * (u * ground)
    # Only at the singular pitch is v too short to say: hold the last facing that was defined.
    ok = np.linalg.norm(v, axis=-1) > 1e-6
    if not ok.any():
        return np.broadcast_to(FORWARD, shape).copy()
    last = np.maximum.accumulate(np.where(ok, np.arange(len(v)), -1))
    return _unit(v[np.where(last >= 0, last, np.argmax(ok))])


def simulation_bone(grot: np.ndarray, gpos: np.ndarray, offsets: np.ndarray, parents, roles: dict,
                    fps: float) -> tuple:
    """World position (the hips projected on the ground, smoothed over 0.1 s) and rotation (the
    pelvis' facing, smoothed over 0.2 s) of the simulation bone.

    The reference implementation (generate_database.py) takes the position from Spine2 and the
    direction from the hips' forward axis, Savitzky-Golay filtered over about a second. lmm uses
    the hips, which every skeleton has by role (a chest joint is not named alike in any two rigs),
    and a facing that stays defined in every pose (see facing), turned about the vertical by its
    smoothed heading: the reference's axis alone is degenerate when the pelvis faces the floor or
    the sky, and a leg line alone when the pelvis is on its side, which took the root to 90 rad/s
    in LaFAN1's falls."""
    pos = smooth(gpos[:, roles["hips"]] * np.array([1.0, 0.0, 1.0]), POSITION_SIGMA_S * fps)
    f = facing(grot, gpos, offsets, parents, roles)
    # Smooth the heading angle, not the direction vector: in a spin (LaFAN1's dance1 turns 384
    # degrees in a second) the average of a turning vector shrinks and its direction races.
    heading = smooth(np.unwrap(np.arctan2(f[:, 0], f[:, 2])), HEADING_SIGMA_S * fps)
    rot = np.zeros((len(heading), 4))
    rot[:, 0], rot[:, 2] = np.cos(0.5 * heading), np.sin(0.5 * heading)
    return pos, quat.unroll(rot)
