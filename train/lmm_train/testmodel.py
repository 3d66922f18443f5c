"""Models with random weights of given sizes, so tests can round-trip Python -> C++ without a
trained network (and without any licensed data)."""
from __future__ import annotations

import numpy as np

from . import layouts
from .lmmfile import Database, Dense, ModelFile, Network, Skeleton, Tensor


def random_skeleton(joints: int, rng: np.random.Generator, fps: float = 60.0) -> Skeleton:
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, joints)], np.int64)
    offsets = rng.normal(0.0, 0.1, size=(joints, 3)).astype(np.float32)
    offsets[0] = 0.0
    names = ["Simulation"] + [f"joint{j}" for j in range(1, joints)]
    return Skeleton(names=names, parents=parents, offsets=offsets, fps=fps, source_fps=fps,
                    hips=1 if joints > 1 else -1)


def random_network(role: str, sizes: list, rng: np.random.Generator, hidden_activation: str = "relu") -> Network:
    layers = []
    for i in range(len(sizes) - 1):
        fan_in, fan_out = sizes[i], sizes[i + 1]
        w = rng.normal(0.0, np.sqrt(2.0 / fan_in), size=(fan_out, fan_in)).astype(np.float32)
        b = rng.normal(0.0, 0.1, size=fan_out).astype(np.float32)
        act = hidden_activation if i + 2 < len(sizes) else "none"
        layers.append(Dense(weight=Tensor(w), bias=b, activation=act))
    return Network(role=role, layers=layers,
                   input_mean=rng.normal(0.0, 1.0, sizes[0]).astype(np.float32),
                   input_std=rng.uniform(0.5, 2.0, sizes[0]).astype(np.float32),
                   output_mean=rng.normal(0.0, 1.0, sizes[-1]).astype(np.float32),
                   output_std=rng.uniform(0.5, 2.0, sizes[-1]).astype(np.float32))


def random_model(joints: int = 23, z_size: int = 32, hidden: tuple = (512,), frames: int = 0,
                 seed: int = 0, with_y: bool = False, hidden_activation: str = "relu") -> ModelFile:
    """A decompressor x + z -> y with random weights (and optionally a random database)."""
    rng = np.random.default_rng(seed)
    x_layout = layouts.feature_layout()
    y_layout = layouts.pose_layout(joints)
    sizes = [x_layout.size + z_size, *hidden, y_layout.size]
    net = random_network("decompressor", sizes, rng, hidden_activation)
    db = None
    if frames > 0:
        db = Database(frames=frames, clips=[("random", 0, frames)],
                      x=Tensor(rng.normal(size=(frames, x_layout.size)).astype(np.float32)),
                      z=Tensor(rng.normal(size=(frames, z_size)).astype(np.float32)))
        if with_y:
            db.y = Tensor(rng.normal(size=(frames, y_layout.size)).astype(np.float32))
    return ModelFile(skeleton=random_skeleton(joints, rng), x_layout=x_layout, y_layout=y_layout, z_size=z_size,
                     networks=[net], database=db, producer=f"lmm_train.testmodel seed={seed}",
                     metadata={"seed": str(seed), "kind": "random"})
