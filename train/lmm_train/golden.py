"""Golden vectors for the C++ tests: models written by this package, inputs, and the outputs
the trainer side computes for them. `python -m lmm_train golden DIR` writes, per case NAME:
  NAME.lmm, NAME.in.f32 (rows x inputs), NAME.out.f32 (rows x outputs), and NAME.json.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import lmmfile, testmodel

# name: (role, layer sizes, hidden activation)
FLOAT_CASES = {
    "decompressor_59_512_338": ("decompressor", [59, 512, 338], "relu"),
    "odd_sizes_relu": ("decompressor", [30, 37, 19, 68], "relu"),
    "compressor_elu": ("compressor", [68, 48, 48, 3], "elu"),
}


def _model_for(role: str, sizes: list, activation: str, seed: int) -> lmmfile.ModelFile:
    rng = np.random.default_rng(seed)
    net = testmodel.random_network(role, sizes, rng, activation)
    if role == "decompressor":
        y = sizes[-1]
        joints = (y - 8) // 15 + 1
        z = sizes[0] - 27
    else:  # compressor: y in, z out
        joints = (sizes[0] - 8) // 15 + 1
        z = sizes[-1]
    m = testmodel.random_model(joints=joints, z_size=z, hidden=(), seed=seed)
    m.networks = [net]
    return m


def write_float_case(out: Path, name: str, role: str, sizes: list, activation: str, seed: int, rows: int = 16) -> None:
    m = _model_for(role, sizes, activation, seed)
    rng = np.random.default_rng(seed + 1000)
    net = m.networks[0]
    inputs = (net.input_mean + net.input_std * rng.normal(size=(rows, sizes[0]))).astype(np.float32)
    outputs = testmodel.numpy_evaluate(net, inputs).astype(np.float32)
    lmmfile.write(out / f"{name}.lmm", m)
    inputs.tofile(out / f"{name}.in.f32")
    outputs.tofile(out / f"{name}.out.f32")
    (out / f"{name}.json").write_text(json.dumps({
        "role": role, "rows": rows, "inputs": sizes[0], "outputs": sizes[-1], "sizes": sizes,
        "activation": activation, "seed": seed, "computed_by": "numpy float64"}))


def write_all(out) -> list:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for i, (name, (role, sizes, act)) in enumerate(FLOAT_CASES.items()):
        write_float_case(out, name, role, sizes, act, seed=100 + i)
        names.append(name)
    from . import golden_torch  # trained-model golden vectors (PyTorch outputs)
    names += golden_torch.write_all(out)
    (out / "index.json").write_text(json.dumps(names))
    # One line per case for the C++ tests: name role rows inputs outputs
    lines = []
    for name in names:
        meta = json.loads((out / f"{name}.json").read_text())
        lines.append(f"{name} {meta['role']} {meta['rows']} {meta['inputs']} {meta['outputs']}")
    (out / "index.txt").write_text("\n".join(lines) + "\n")
    return names
