"""The feature vector x and pose vector y layouts shared by the trainer and the runtime.

y stores joints 1..J-1 (joint 0 is the simulation bone, at the character's origin):
  local_position (3 each), local_rotation_xform_xy (6 each: the first two columns of the
  rotation matrix, row-major 3x2), local_velocity (3), local_angular_velocity (3), then
  root_velocity (3) and root_angular_velocity (3) in the root's frame, and contacts (2: left,
  right foot). 22 joints + the simulation bone give the reference implementation's 338 values.
"""
from __future__ import annotations

from .lmmfile import Layout

FEATURE_SEGMENTS = [
    ("left_foot_position", 3),
    ("right_foot_position", 3),
    ("left_foot_velocity", 3),
    ("right_foot_velocity", 3),
    ("hip_velocity", 3),
    ("trajectory_position", 6),   # (x, z) at 20, 40, 60 frames ahead (60 Hz), root frame
    ("trajectory_direction", 6),  # (x, z) facing at the same points
]


def _layout(segments) -> Layout:
    out, offset = [], 0
    for name, size in segments:
        out.append((name, offset, size))
        offset += size
    return Layout(size=offset, segments=out)


def feature_layout() -> Layout:
    return _layout(FEATURE_SEGMENTS)


def pose_layout(joints: int, rotation: str = "xform_xy") -> Layout:
    stored = joints - 1
    rot = ("local_rotation_xform_xy", 6 * stored) if rotation == "xform_xy" else ("local_rotation_quat", 4 * stored)
    return _layout([
        ("local_position", 3 * stored),
        rot,
        ("local_velocity", 3 * stored),
        ("local_angular_velocity", 3 * stored),
        ("root_velocity", 3),
        ("root_angular_velocity", 3),
        ("contacts", 2),
    ])


def split_pose(y, joints: int) -> dict:
    """The parts of pose vectors y [..., D] (numpy arrays or torch tensors alike): per joint
    1..J-1 "pos" [.., J-1, 3], "txy" [.., J-1, 3, 2], "vel", "ang", and "rvel", "rang", "contacts"."""
    s = joints - 1
    lead = tuple(y.shape[:-1])
    o = 0
    out = {}
    for name, size in (("pos", 3), ("txy", 6), ("vel", 3), ("ang", 3)):
        out[name] = y[..., o:o + size * s].reshape(lead + (s, size))
        o += size * s
    out["txy"] = out["txy"].reshape(lead + (s, 3, 2))
    out["rvel"] = y[..., o:o + 3]
    out["rang"] = y[..., o + 3:o + 6]
    out["contacts"] = y[..., o + 6:o + 8]
    return out
