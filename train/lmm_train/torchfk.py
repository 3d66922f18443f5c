"""Forward kinematics in PyTorch for the training losses: from pose vectors y (the layout of
layouts.pose_layout) to character-space positions, rotation matrices, velocities and angular
velocities. Joints at the same depth are processed together, so the cost is the tree's depth,
not its joint count."""
from __future__ import annotations

import numpy as np
import torch

from . import layouts


def xform_from_xy(txy: torch.Tensor) -> torch.Tensor:
    """[..., 3, 2] first two columns -> [..., 3, 3] rotation matrix (Gram-Schmidt, as
    quat.from_xform_xy and lmm::quat_from_xform_xy)."""
    c0 = txy[..., 0]
    c1 = txy[..., 1]
    c2 = torch.cross(c0, c1, dim=-1)
    c2 = c2 / torch.clamp(torch.linalg.norm(c2, dim=-1, keepdim=True), min=1e-8)
    c1 = torch.cross(c2, c0, dim=-1)
    c1 = c1 / torch.clamp(torch.linalg.norm(c1, dim=-1, keepdim=True), min=1e-8)
    c0 = c0 / torch.clamp(torch.linalg.norm(c0, dim=-1, keepdim=True), min=1e-8)
    return torch.stack([c0, c1, c2], dim=-1)


class PoseFK:
    def __init__(self, parents, device=None):
        self.parents = np.asarray(parents)
        J = len(self.parents)
        depth = np.zeros(J, np.int64)
        for j in range(1, J):
            depth[j] = depth[self.parents[j]] + 1
        self.levels = []
        for d in range(1, int(depth.max()) + 1):
            js = np.nonzero(depth == d)[0]
            self.levels.append((torch.as_tensor(js, device=device), torch.as_tensor(self.parents[js], device=device)))
        self.joints = J
        self.layout = layouts.pose_layout(J)
        self.q_layout = layouts.character_layout(J)

    def __call__(self, y: torch.Tensor) -> dict:
        """Character space (the simulation bone at the origin, moving with its root velocities):
        per joint 1..J-1 positions [.., J-1, 3], rotations [.., J-1, 3, 3], velocities and angular
        velocities."""
        L = self.layout
        lead = y.shape[:-1]
        lrot = xform_from_xy(layouts.rotations(y, L))
        eye = torch.eye(3, dtype=y.dtype, device=y.device).expand(lead + (1, 3, 3))
        zero = torch.zeros(lead + (1, 3), dtype=y.dtype, device=y.device)
        lrot = torch.cat([eye, lrot], dim=-3)
        lpos = torch.cat([zero, layouts.segment(y, L, "local_position")], dim=-2)
        lvel = torch.cat([layouts.segment(y, L, "root_velocity").unsqueeze(-2),
                          layouts.segment(y, L, "local_velocity")], dim=-2)
        lang = torch.cat([layouts.segment(y, L, "root_angular_velocity").unsqueeze(-2),
                          layouts.segment(y, L, "local_angular_velocity")], dim=-2)
        R = lrot.clone()
        P = lpos.clone()
        V = lvel.clone()
        W = lang.clone()
        for js, ps in self.levels:
            Rp, Pp, Vp, Wp = R[..., ps, :, :], P[..., ps, :], V[..., ps, :], W[..., ps, :]
            off = torch.einsum("...ij,...j->...i", Rp, lpos[..., js, :])
            Pj = Pp + off
            Rj = Rp @ lrot[..., js, :, :]
            Vj = Vp + torch.einsum("...ij,...j->...i", Rp, lvel[..., js, :]) + torch.cross(Wp, off, dim=-1)
            Wj = Wp + torch.einsum("...ij,...j->...i", Rp, lang[..., js, :])
            R = R.index_copy(-3, js, Rj)
            P = P.index_copy(-2, js, Pj)
            V = V.index_copy(-2, js, Vj)
            W = W.index_copy(-2, js, Wj)
        return {"pos": P[..., 1:, :], "rot": R[..., 1:, :, :], "vel": V[..., 1:, :], "ang": W[..., 1:, :]}

    def character_vector(self, y: torch.Tensor) -> torch.Tensor:
        """q (layouts.character_layout): the character-space pose the Compressor sees besides y:
        positions, rotation 2-column matrices, velocities, angular velocities of joints 1..J-1."""
        g = self(y)
        rot_xy = g["rot"][..., :2]
        return layouts.pack({"character_position": g["pos"],
                             "character_rotation_xform_xy": rot_xy.reshape(tuple(rot_xy.shape[:-2]) + (-1,)),
                             "character_velocity": g["vel"], "character_angular_velocity": g["ang"]}, self.q_layout)
