"""The fuzzers' seed corpus: one small model of every kind the runtime reads (float and int8
networks of every role, x and z stored as f32, f16, i8 and i4, latent keys by stride and by mask,
linear and Catmull-Rom, pose corrections, a raw pose database), so that mutations start from files
that reach past the verifier into every part of the loader and the calls.

    PYTHONPATH=train python3 tests/fuzz/seeds.py OUT
"""
import sys
from pathlib import Path

import numpy as np

from lmm_train import corrections, keys, layouts, lmmfile, quantise, testmodel


def _base(seed: int, frames: int = 6, z_size: int = 2):
    return testmodel.random_model(joints=3, z_size=z_size, hidden=(4,), frames=frames, seed=seed)


def _int8(m):
    x, z = m.database.x.dequantised(), m.database.z.dequantised()
    inputs = {"decompressor": np.concatenate([x, z], axis=1), "stepper": np.concatenate([x, z], axis=1),
              "projector": x}
    m.networks = [quantise.quantise_network(n, inputs[n.role], float_first=False) for n in m.networks]
    return m


def _stored(m, dtype):
    m.database.x = quantise.store(m.database.x.dequantised(), dtype)
    m.database.z = quantise.store(m.database.z.dequantised(), dtype)
    return m


def _matching(m, seed):
    rng = np.random.default_rng(seed)
    xs, zs = m.x_layout.size, m.z_size
    m.networks += [testmodel.random_network("stepper", [xs + zs, 4, xs + zs], rng),
                   testmodel.random_network("projector", [xs, 4, xs + zs], rng)]
    return m


def _keyed(m, stride, interpolation, seed):
    rng = np.random.default_rng(seed)
    frames, clips = m.database.frames, [("a", 0, 4), ("b", 4, m.database.frames)]
    kf = keys.key_frames(clips, stride) if stride else np.array([0, 2, 3, 4, frames - 1])
    bits = np.array([3, 8][:m.z_size], np.uint8)
    values = m.database.z.dequantised()[kf]
    scales, offsets = keys.grid(values, bits)
    m.database.clips, m.database.z = clips, None
    m.database.z_keys = keys.encode(values, kf, clips, stride, interpolation, bits, scales, offsets, frames)
    y = rng.normal(size=(frames, m.y_layout.size)).astype(np.float32)
    m.database.y_corrections = corrections.correct(y, y + rng.normal(size=y.shape).astype(np.float32),
                                                   np.array([1, 1, frames - 1]))
    return m


def _raw(seed):
    m = testmodel.random_model(joints=3, z_size=2, hidden=(4,), frames=6, seed=seed, with_y=True)
    m.networks, m.z_size, m.database.z = [], 0, None
    return m


def models() -> dict:
    return {
        "float": _base(1),
        "int8": _int8(_base(2)),
        "f16": _stored(_base(3), "f16"),
        "i8": _stored(_base(4), "i8"),
        "i4": _stored(_base(5), "i4"),
        "matching": _matching(_base(6), 6),
        "int8_matching": _int8(_matching(_base(7), 7)),
        "keys_linear": _keyed(_base(8), 2, "linear", 8),
        "keys_mask_hermite": _keyed(_base(9), 0, "hermite", 9),
        "raw": _raw(10),
        "no_database": testmodel.random_model(joints=2, z_size=1, hidden=(3,), seed=11),
    }


def main(out: str) -> None:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    for name, m in models().items():
        lmmfile.write(folder / f"{name}.lmm", m)
    print(f"seeds: {len(models())} models in {folder}")


if __name__ == "__main__":
    assert layouts  # the layouts the models are written in
    main(sys.argv[1])
