"""Golden vectors computed by the trainer's own code paths: a tiny Decompressor trained a few
steps in PyTorch and written by the real exporter, with PyTorch's outputs; and pose vectors
with the trainer's forward kinematics. The C++ tests must reproduce both."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import golden, layouts, lmmfile, quat, testmodel
from .posefk import pose_fk


def _torch_decompressor(out: Path, rows: int = 24) -> str:
    import torch
    from . import export, nets
    torch.manual_seed(7)
    joints, latent, hidden = 5, 4, [24, 20]
    x_size, y_size = layouts.feature_layout().size, layouts.pose_layout(joints).size
    comp = nets.compressor(y_size + layouts.character_layout(joints).size, latent, [16])
    dec = nets.decompressor(x_size, latent, y_size, hidden)
    opt = torch.optim.AdamW(dec.parameters(), lr=1e-2)
    g = torch.Generator().manual_seed(3)
    for _ in range(30):  # a few steps, so the weights are not just their initialisation
        inp = torch.randn(64, x_size + latent, generator=g)
        loss = torch.mean(torch.abs(dec(inp) - torch.tanh(inp[:, :1]) * torch.ones(1, y_size)))
        opt.zero_grad()
        loss.backward()
        opt.step()
    rng = np.random.default_rng(11)
    q_size = layouts.character_layout(joints).size
    norm = {"x_mean": rng.normal(0, 0.3, x_size).astype(np.float32),
            "x_std": rng.uniform(0.2, 2, x_size).astype(np.float32),
            "y_mean": rng.normal(0, 0.3, y_size).astype(np.float32),
            "y_std": rng.uniform(0.2, 2, y_size).astype(np.float32),
            "q_mean": np.zeros(q_size, np.float32), "q_std": np.ones(q_size, np.float32)}
    ck = {"norm": norm, "config": {"decompressor_hidden": hidden, "compressor_hidden": [16]},
          "decompressor": dec.state_dict(), "compressor": comp.state_dict()}
    decompressor = export.networks_from_checkpoint(ck, latent)["decompressor"]
    m = testmodel.random_model(joints=joints, z_size=latent, hidden=(), seed=5)
    m.networks = [decompressor]
    x = (norm["x_mean"] + norm["x_std"] * rng.normal(size=(rows, x_size))).astype(np.float32)
    z = rng.normal(size=(rows, latent)).astype(np.float32)
    with torch.no_grad():
        xn = (torch.as_tensor(x) - torch.as_tensor(norm["x_mean"])) / torch.as_tensor(norm["x_std"])
        yn = dec(torch.cat([xn, torch.as_tensor(z)], dim=-1)).numpy()
    y = (yn * norm["y_std"] + norm["y_mean"]).astype(np.float32)
    name = "torch_decompressor"
    lmmfile.write(out / f"{name}.lmm", m)
    np.concatenate([x, z], axis=1).tofile(out / f"{name}.in.f32")
    y.tofile(out / f"{name}.out.f32")
    yn.astype(np.float32).tofile(out / f"{name}.outnorm.f32")
    norm["y_std"].tofile(out / f"{name}.ystd.f32")
    golden.write_meta(out, name, m, {"role": "decompressor", "rows": rows, "inputs": x_size + latent,
                                     "outputs": y_size, "computed_by": f"torch {torch.__version__}"})
    return name


def _pose_fk(out: Path, rows: int = 16) -> None:
    """Pose vectors with branching skeleton and the trainer's FK of them."""
    rng = np.random.default_rng(21)
    joints = 9
    m = testmodel.random_model(joints=joints, z_size=3, hidden=(8,), seed=9)
    s = joints - 1
    q = quat.normalize(rng.normal(size=(rows, s, 4)))
    # Drawn in this order (the golden files depend on it); rotations scaled off unit length.
    parts = {"local_position": rng.normal(0, 0.2, (rows, s, 3)),
             layouts.ROTATION: (quat.to_xform_xy(q) * rng.uniform(0.8, 1.2, (rows, 1, 1, 1))).reshape(rows, s, -1),
             "local_velocity": rng.normal(size=(rows, s, 3)), "local_angular_velocity": rng.normal(size=(rows, s, 3)),
             "root_velocity": rng.normal(size=(rows, 3)), "root_angular_velocity": rng.normal(size=(rows, 3)),
             "contacts": rng.uniform(0, 1, (rows, 2))}
    y = layouts.pack(parts, layouts.pose_layout(joints)).astype(np.float32)
    grot, gpos = pose_fk(y.astype(np.float64), m.skeleton.parents)
    lmmfile.write(out / "pose_fk.lmm", m)
    y.tofile(out / "pose_fk.y.f32")
    gpos.astype(np.float32).tofile(out / "pose_fk.gpos.f32")
    quat.abs(grot).astype(np.float32).tofile(out / "pose_fk.grot.f32")
    golden.write_meta(out, "pose_fk", m, {"rows": rows, "joints": joints})


def write_all(out) -> list:
    out = Path(out)
    names = [_torch_decompressor(out)]
    _pose_fk(out)
    return names
