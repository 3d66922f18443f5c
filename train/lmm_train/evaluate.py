"""Decompress every frame, run forward kinematics, and compare the character-space joints with
the raw database: errors in centimetres (over every joint of every frame, the simulation bone
excluded), rotation error in degrees, bytes and the study's compression ratio."""
from __future__ import annotations

import numpy as np

from . import lmmfile, quat
from .database import pose_fk
from .errors import UserError


DTYPE_NAMES = {"f32": "float32", "f16": "float16", "i8": "int8", "i4": "int4"}  # as lmm::dtype_name


def evaluate_network(net: lmmfile.Network, inputs: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """Float network, float32 like the runtime (int8 networks: see quantise.emulate)."""
    if any(l.weight.dtype != "f32" for l in net.layers):
        from . import quantise
        return quantise.emulate_network(net, inputs)
    out = []
    for i in range(0, len(inputs), chunk):
        v = (inputs[i:i + chunk].astype(np.float32) - net.input_mean) / net.input_std
        for layer in net.layers:
            v = v @ layer.weight.data.T + layer.bias
            if layer.activation == "relu":
                v = np.maximum(v, 0.0)
            elif layer.activation == "elu":
                v = np.where(v > 0.0, v, np.expm1(np.minimum(v, 0.0)))
        out.append(v * net.output_std + net.output_mean)
    return np.concatenate(out).astype(np.float32)


def decompress_all(model: lmmfile.ModelFile) -> np.ndarray:
    net = model.network("decompressor")
    if net is None:
        raise UserError("the model has no decompressor")
    db = model.database
    if db is None or db.x is None or db.z is None:
        raise UserError("the model has no compressed database (x and z)")
    inputs = np.concatenate([db.x.dequantised(), db.z.dequantised()], axis=1)
    return evaluate_network(net, inputs)


def pose_errors(y_pred: np.ndarray, y_true: np.ndarray, parents, chunk: int = 8192) -> tuple:
    """Per (frame, joint) position error in cm and rotation error in degrees, joints 1..J-1."""
    pos_err, rot_err = [], []
    for i in range(0, len(y_true), chunk):
        gr_p, gp_p = pose_fk(y_pred[i:i + chunk].astype(np.float64), parents)
        gr_t, gp_t = pose_fk(y_true[i:i + chunk].astype(np.float64), parents)
        pos_err.append(np.linalg.norm(gp_p[:, 1:] - gp_t[:, 1:], axis=-1) * 100.0)
        d = np.abs(np.sum(gr_p[:, 1:] * gr_t[:, 1:], axis=-1))
        rot_err.append(np.degrees(2.0 * np.arccos(np.clip(d, 0.0, 1.0))))
    return np.concatenate(pos_err), np.concatenate(rot_err)


def weights_dtype(net: lmmfile.Network) -> str:
    """"int8", or per layer joined by '+' when the layers differ ("float32+int8"), as `lmm compare`."""
    names = [DTYPE_NAMES[l.weight.dtype] for l in net.layers]
    return names[0] if len(set(names)) == 1 else "+".join(names)


def _value_bytes(t: lmmfile.Tensor) -> float:
    return t.stored_bytes() / max(t.rows, 1)


def summary(model: lmmfile.ModelFile, raw: lmmfile.ModelFile, y_pred: np.ndarray | None = None) -> dict:
    if raw.database is None or raw.database.y is None:
        raise UserError("the raw file has no pose vectors y (is it a raw.lmm?)")
    if model.skeleton.names != raw.skeleton.names:
        raise UserError("the model and the raw database have different skeletons")
    if model.database.frames != raw.database.frames:
        raise UserError(f"the model has {model.database.frames} frames, the raw database {raw.database.frames}")
    y_true = raw.database.y.dequantised()
    if y_pred is None:
        y_pred = decompress_all(model)
    pos, rot = pose_errors(y_pred, y_true, model.skeleton.parents)
    frames = int(raw.database.frames)
    net = model.network("decompressor")
    x_row = _value_bytes(raw.database.x)
    y_row = _value_bytes(raw.database.y)
    zx_row = _value_bytes(model.database.x) + _value_bytes(model.database.z)
    raw_bytes = (x_row + y_row) * frames
    model_bytes = net.parameter_bytes()
    compressed = model_bytes + zx_row * frames
    per_frame = pos.reshape(frames, -1)
    return {
        "frames": frames,
        "joints": int(per_frame.shape[1]),
        "mean_joint_error_cm": float(pos.mean()),
        "p95_joint_error_cm": float(np.percentile(pos, 95)),
        "p99_joint_error_cm": float(np.percentile(pos, 99)),
        "max_joint_error_cm": float(pos.max()),
        "mean_frame_max_error_cm": float(per_frame.max(axis=1).mean()),
        "mean_rotation_error_deg": float(rot.mean()),
        "p99_rotation_error_deg": float(np.percentile(rot, 99)),
        "raw_bytes": int(round(raw_bytes)),
        "compressed_bytes": int(round(compressed)),
        "model_bytes": int(model_bytes),
        "database_bytes": int(round(zx_row * frames)),
        "compression_ratio": float(raw_bytes / compressed),
        "x_dtype": DTYPE_NAMES[model.database.x.dtype], "z_dtype": DTYPE_NAMES[model.database.z.dtype],
        "weights_dtype": weights_dtype(net),
    }
