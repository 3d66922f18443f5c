"""Golden vectors for the C++ tests: models written by this package, inputs, and the outputs
the trainer side computes for them. `python -m lmm_train golden DIR` writes, per case NAME:
  NAME.lmm, NAME.in.f32 (rows x inputs), NAME.out.f32 (rows x outputs), and NAME.json (with the
  x and y layouts' segments: name, offset, size); index.txt lists the cases, layouts.txt every
  case's segments (case x|y name offset size, pose_fk's too); keys.txt the models with latents at
  key frames (name stride interpolation keys), each with NAME.z.f32 (every frame's z).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import arith, layouts, lmmfile, testmodel

# name: (role, layer sizes, hidden activation)
FLOAT_CASES = {
    "decompressor_59_512_338": ("decompressor", [59, 512, 338], "relu"),
    "odd_sizes_relu": ("decompressor", [30, 37, 19, 68], "relu"),
    "compressor_elu": ("compressor", [68, 48, 48, 3], "elu"),
    # (x, z) -> (dx, dz) with a latent of 5, and x -> (x, z) with a latent of 7
    "stepper_32_40_24_32": ("stepper", [32, 40, 24, 32], "relu"),
    "projector_27_36_20_28_34": ("projector", [27, 36, 20, 28, 34], "relu"),
}


def _model_for(role: str, sizes: list, activation: str, seed: int) -> lmmfile.ModelFile:
    rng = np.random.default_rng(seed)
    net = testmodel.random_network(role, sizes, rng, activation)
    features = layouts.feature_layout().size
    if role == "decompressor":
        joints = layouts.joints_from_pose_size(sizes[-1])
        z = sizes[0] - features
    elif role in ("stepper", "projector"):  # (x, z) or x in, (x, z) out; any skeleton
        joints, z = 5, sizes[-1] - features
    else:  # compressor: y in, z out
        joints = layouts.joints_from_pose_size(sizes[0])
        z = sizes[-1]
    m = testmodel.random_model(joints=joints, z_size=z, hidden=(), seed=seed)
    m.networks = [net]
    return m


def _segments(layout: lmmfile.Layout) -> list:
    return [{"name": n, "offset": o, "size": s} for n, o, s in layout.segments]


def write_meta(out: Path, name: str, m: lmmfile.ModelFile, fields: dict) -> None:
    """NAME.json: the case's fields, and the x and y layouts of its model file (segments by name)."""
    meta = {**fields, "x_layout": _segments(m.x_layout), "y_layout": _segments(m.y_layout)}
    (out / f"{name}.json").write_text(json.dumps(meta))


def write_float_case(out: Path, name: str, role: str, sizes: list, activation: str, seed: int, rows: int = 16) -> None:
    m = _model_for(role, sizes, activation, seed)
    rng = np.random.default_rng(seed + 1000)
    net = m.networks[0]
    inputs = (net.input_mean + net.input_std * rng.normal(size=(rows, sizes[0]))).astype(np.float32)
    outputs = arith.forward(net, inputs, "float64").astype(np.float32)
    lmmfile.write(out / f"{name}.lmm", m)
    inputs.tofile(out / f"{name}.in.f32")
    outputs.tofile(out / f"{name}.out.f32")
    write_meta(out, name, m, {"role": role, "rows": rows, "inputs": sizes[0], "outputs": sizes[-1], "sizes": sizes,
                              "activation": activation, "seed": seed, "computed_by": "numpy float64"})


def write_int8_case(out: Path, name: str, sizes: list, seed: int, rows: int = 32, role: str = "decompressor") -> None:
    """A post-training-quantised network and the trainer's exact emulation of the runtime."""
    from . import quantise
    m = _model_for(role, sizes, "relu", seed)
    rng = np.random.default_rng(seed + 2000)
    net = m.networks[0]
    calib = (net.input_mean + net.input_std * rng.normal(size=(2000, sizes[0]))).astype(np.float32)
    m.networks = [quantise.quantise_network(net, calib)]
    inputs = (net.input_mean + net.input_std * rng.normal(size=(rows, sizes[0]))).astype(np.float32)
    inputs[:4] *= 40.0  # far out of range: exercises the clamps
    outputs = arith.forward(m.networks[0], inputs, "int8")
    lmmfile.write(out / f"{name}.lmm", m)
    inputs.tofile(out / f"{name}.in.f32")
    outputs.tofile(out / f"{name}.out.f32")
    write_meta(out, name, m, {"role": role, "rows": rows, "inputs": sizes[0], "outputs": sizes[-1],
                              "computed_by": "numpy int8 emulation"})


INT8_CASES = {"int8_decompressor_59_512_338": ("decompressor", [59, 512, 338]),
              "int8_odd_30_37_19_68": ("decompressor", [30, 37, 19, 68]),
              "int8_stepper_32_40_24_32": ("stepper", [32, 40, 24, 32]),
              "int8_projector_27_36_20_28_34": ("projector", [27, 36, 20, 28, 34])}


# Latents at key frames: name -> (stride (0: a mask of irregular keys), interpolation).
KEY_CASES = {"keys_linear": (3, "linear"), "keys_hermite": (4, "hermite"), "keys_mask_hermite": (0, "hermite")}


def write_keys_case(out: Path, name: str, stride: int, interpolation: str, seed: int) -> int:
    """A model whose latents are keys (three clips, one of a single frame; bit widths 0 to 8), with
    every frame's z as the trainer decodes it (NAME.z.f32), which the runtime must reproduce bit
    for bit (integer fields, then the same float operations in the same order), and pose
    corrections (NAME.fix.f32: per entry, the frame and what its pose gains). Returns the keys."""
    from . import corrections, keys
    z_size, clips = 9, [("a", 0, 23), ("b", 23, 24), ("c", 24, 61)]
    frames = clips[-1][2]
    m = testmodel.random_model(joints=4, z_size=z_size, hidden=(8,), frames=frames, seed=seed)
    rng = np.random.default_rng(seed)
    if stride:
        kf = keys.key_frames(clips, stride)
    else:
        edges = [f for _, s, e in clips for f in (s, e - 1)]
        kf = np.unique(np.concatenate([edges, rng.choice(frames, size=frames // 4, replace=False)]))
    bits = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8], np.uint8)
    values = rng.normal(size=(len(kf), z_size)).astype(np.float32)
    scales, offsets = keys.grid(values, bits)
    k = keys.encode(values, kf, clips, stride, interpolation, bits, scales, offsets, frames)
    m.database.clips, m.database.z, m.database.z_keys = clips, None, k
    # Pose corrections, frame 7 corrected twice: NAME.fix.f32 holds one row per entry, in order: the
    # frame, then what each pose value gains.
    y_size = m.y_layout.size
    y = rng.normal(size=(frames, y_size)).astype(np.float32)
    fixes = corrections.correct(y, y + rng.normal(size=y.shape).astype(np.float32), np.array([0, 7, 7, frames - 1]))
    m.database.y_corrections = fixes
    lmmfile.write(out / f"{name}.lmm", m)
    keys.decode(k, clips, frames).tofile(out / f"{name}.z.f32")
    gains = (fixes.scales[:, None] * fixes.column_scales[None, :]).astype(np.float32) * fixes.values.astype(np.float32)
    np.concatenate([fixes.frames[:, None].astype(np.float32), gains], axis=1).astype(np.float32).tofile(
        out / f"{name}.fix.f32")
    return len(kf)


def write_all(out) -> list:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for i, (name, (role, sizes, act)) in enumerate(FLOAT_CASES.items()):
        write_float_case(out, name, role, sizes, act, seed=100 + i)
        names.append(name)
    for i, (name, (role, sizes)) in enumerate(INT8_CASES.items()):
        write_int8_case(out, name, sizes, seed=200 + i, role=role)
        names.append(name)
    from . import golden_torch  # trained-model golden vectors (PyTorch outputs)
    names += golden_torch.write_all(out)
    # One line per keys case: name stride interpolation keys
    lines = [f"{n} {s} {i} {write_keys_case(out, n, s, i, seed=300 + c)}"
             for c, (n, (s, i)) in enumerate(KEY_CASES.items())]
    (out / "keys.txt").write_text("\n".join(lines) + "\n")
    (out / "index.json").write_text(json.dumps(names))
    # One line per case for the C++ tests: name role rows inputs outputs
    lines = []
    for name in names:
        meta = json.loads((out / f"{name}.json").read_text())
        lines.append(f"{name} {meta['role']} {meta['rows']} {meta['inputs']} {meta['outputs']}")
    (out / "index.txt").write_text("\n".join(lines) + "\n")
    # One line per layout segment, for C++ tests that read them: case x|y name offset size
    segs = []
    for name in names + ["pose_fk"]:
        meta = json.loads((out / f"{name}.json").read_text())
        segs += [f"{name} {axis} {g['name']} {g['offset']} {g['size']}"
                 for axis in ("x", "y") for g in meta[f"{axis}_layout"]]
    (out / "layouts.txt").write_text("\n".join(segs) + "\n")
    return names
