"""model.lmm (networks, skeleton, layouts, normalisation, the compressed database x + z) and
raw.lmm (the raw pose database x + y: the baseline the runtime and benchmarks compare with)."""
from __future__ import annotations

import numpy as np

from . import layouts, lmmfile, nets
from .database import Database


def skeleton_of(db: Database) -> lmmfile.Skeleton:
    r = db.roles
    return lmmfile.Skeleton(names=db.names, parents=np.asarray(db.parents), offsets=np.asarray(db.offsets),
                            fps=db.fps, source_fps=db.source_fps, hips=r.get("hips", -1),
                            left_foot=r.get("left_foot", -1), right_foot=r.get("right_foot", -1),
                            left_toe=r.get("left_toe", -1), right_toe=r.get("right_toe", -1))


def dense_layers(state: dict, prefix: str, count: int, hidden_activation: str) -> list:
    out = []
    for i in range(count):
        w = state[f"{prefix}layers.{i}.weight"].numpy().astype(np.float32)
        b = state[f"{prefix}layers.{i}.bias"].numpy().astype(np.float32)
        out.append(lmmfile.Dense(weight=lmmfile.Tensor(w), bias=b,
                                 activation=hidden_activation if i + 1 < count else "none"))
    return out


def checkpoint_network(ck: dict, role: str, activation: str, inputs: tuple, outputs: tuple) -> lmmfile.Network:
    """The .lmm Network of a stepper or projector checkpoint (its MLP's layers under no prefix);
    inputs and outputs: (mean, std) lists of the parts they concatenate."""
    layers = dense_layers(ck["net"], "", len(ck["config"]["hidden"]) + 1, activation)
    return lmmfile.Network(role=role, layers=layers, input_mean=np.concatenate(inputs[0]),
                           input_std=np.concatenate(inputs[1]), output_mean=np.concatenate(outputs[0]),
                           output_std=np.concatenate(outputs[1]))


def networks_from_checkpoint(ck: dict, latent: int) -> dict:
    norm = ck["norm"]
    cfg = ck["config"]
    dec = dense_layers(ck["decompressor"], "", len(cfg["decompressor_hidden"]) + 1, nets.DECOMPRESSOR_ACTIVATION)
    comp = dense_layers(ck["compressor"], "", len(cfg["compressor_hidden"]) + 1, nets.COMPRESSOR_ACTIVATION)
    decompressor = lmmfile.Network(
        role="decompressor", layers=dec,
        input_mean=np.concatenate([norm["x_mean"], np.zeros(latent, np.float32)]),
        input_std=np.concatenate([norm["x_std"], np.ones(latent, np.float32)]),
        output_mean=norm["y_mean"], output_std=norm.get("out_std", norm["y_std"]))
    compressor = lmmfile.Network(
        role="compressor", layers=comp,
        input_mean=np.concatenate([norm["y_mean"], norm["q_mean"]]),
        input_std=np.concatenate([norm["y_std"], norm["q_std"]]),
        output_mean=np.zeros(latent, np.float32), output_std=np.ones(latent, np.float32))
    return {"decompressor": decompressor, "compressor": compressor}


def model_file(db: Database, networks: list, z: np.ndarray, metadata: dict, x_tensor=None,
               z_tensor=None) -> lmmfile.ModelFile:
    return lmmfile.ModelFile(
        skeleton=skeleton_of(db), x_layout=layouts.feature_layout(), y_layout=layouts.pose_layout(db.joints),
        z_size=int(z.shape[1]), networks=networks,
        database=lmmfile.Database(frames=db.frames, clips=db.clips,
                                  x=x_tensor or lmmfile.Tensor(db.x.astype(np.float32)),
                                  z=z_tensor or lmmfile.Tensor(z.astype(np.float32))),
        producer="lmm_train", metadata=metadata)


def raw_file(db: Database, metadata: dict) -> lmmfile.ModelFile:
    return lmmfile.ModelFile(
        skeleton=skeleton_of(db), x_layout=layouts.feature_layout(), y_layout=layouts.pose_layout(db.joints),
        z_size=0, networks=[],
        database=lmmfile.Database(frames=db.frames, clips=db.clips, x=lmmfile.Tensor(db.x.astype(np.float32)),
                                  y=lmmfile.Tensor(db.y.astype(np.float32))),
        producer="lmm_train (raw pose database)", metadata=metadata)
