"""Forward kinematics of pose vectors y in numpy (the runtime's lmm::decode_pose; torchfk is the
training losses' PyTorch version)."""
from __future__ import annotations

import numpy as np

from . import layouts, quat


def pose_fk(y: np.ndarray, parents) -> tuple:
    """Character-space global rotations [..., J, 4] and positions [..., J, 3] of pose vectors
    (the simulation bone at the origin), as lmm::decode_pose computes them."""
    J = len(parents)
    L = layouts.pose_layout(J)
    lead = y.shape[:-1]
    rot = np.zeros(lead + (J, 4))
    rot[..., 0] = 1.0
    pos = np.zeros(lead + (J, 3))
    rot[..., 1:, :] = quat.from_xform_xy(layouts.rotations(y, L))
    pos[..., 1:, :] = layouts.segment(y, L, "local_position")
    return quat.fk(rot, pos, parents)
