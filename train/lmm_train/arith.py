"""The networks' arithmetic, in one place: the forward pass of a .lmm network in numpy, the int8
constants and the quantise / dequantise rules. Every other module calls these.

Modes of `forward`:
  "float64"  every layer in float64 (weights dequantised), as the C++ reference's float network
             (lib/format/reference.cpp, float_network) and torch.nn.Linear in double;
  "float32"  every layer in float32 (weights dequantised), activations rounded as the runtime's;
  "int8"     the runtime's int8 arithmetic (reference.cpp, int8_network), bit for bit for int8
             layers; float32 layers among them run as in "float32", which agrees with the runtime
             to float rounding (it may move an input of the next int8 layer by one step).

The int8 rules, every float operation rounded to float32 in this order:
    q   = clamp(rint(v * (1 / s_in)), qmin, qmax)     round half to even
    acc = sum_i q_i w_oi                               exact (float64 holds integers < 2^53)
    out = float(acc) * (s_w[o] * s_in) + bias[o]       a float32 product, then a float32 sum
"""
from __future__ import annotations

import numpy as np

INT8_MAX = 127                      # every runtime path takes |q| <= 127 (symmetric: -127 .. 127)
INT4_MIN, INT4_MAX = -8, 7          # a packed nibble's range
STORAGE_LEVELS = {"i8": INT8_MAX, "i4": INT4_MAX}   # database columns: q in [-levels, levels]
# The smallest scale the runtime takes (lib/format/bounds.h kMinScale; test_format holds the two
# equal): every scale this module makes is floored at it.
MIN_SCALE = 1e-12
MODES = ("float64", "float32", "int8")

f32 = np.float32


# -- quantise / dequantise ------------------------------------------------------------------

def quantise_weights(w: np.ndarray) -> tuple:
    """int8 [outputs, inputs] and float32 scales [outputs] (symmetric, per output channel); an
    all-zero row gets scale 1."""
    w = np.asarray(w, f32)
    amax = np.abs(w).max(axis=1)
    scales = np.where(amax > 0, np.maximum(amax / INT8_MAX, MIN_SCALE), 1.0).astype(f32)
    q = np.clip(np.rint(w / scales[:, None]), -INT8_MAX, INT8_MAX).astype(np.int8)
    return q, scales


def quantise_activations(v: np.ndarray, scale, qmin: int, qmax: int) -> np.ndarray:
    """A layer's input as the runtime quantises it: clamp(rint(v * (1 / s)), qmin, qmax), float32
    (integer values)."""
    s = f32(scale)
    inv = f32(1.0) / s
    return np.clip(np.rint((np.asarray(v, f32) * inv).astype(f32)), f32(qmin), f32(qmax))


def quantise_columns(v: np.ndarray, levels: int) -> tuple:
    """Per column, an offset (the middle of its range) and a scale so that q in [-levels, levels]
    spans it: (int8 q, float32 scales, float32 offsets); a constant column gets scale 1."""
    v = np.asarray(v, f32)
    lo, hi = v.min(axis=0), v.max(axis=0)
    offset = ((lo + hi) / 2).astype(f32)
    scale = np.where(hi > lo, np.maximum((hi - lo) / (2 * levels), MIN_SCALE), 1.0).astype(f32)
    q = np.clip(np.rint((v - offset) / scale), -levels, levels).astype(np.int8)
    return q, scale, offset


def dequantise(q: np.ndarray, scales: np.ndarray, offsets: np.ndarray | None, axis: str) -> np.ndarray:
    """offset + scale * q in float32, one scale (and offset) per row or per column."""
    shape = (-1, 1) if axis == "row" else (1, -1)
    s = np.asarray(scales, f32).reshape(shape)
    o = 0.0 if offsets is None else np.asarray(offsets, f32).reshape(shape)
    return (o + s * q.astype(f32)).astype(f32)


def input_is_signed(layers: list, i: int) -> bool:
    """Whether layer i's input can be negative (it is not the output of a ReLU): its activation
    quantisation then spans [-127, 127], otherwise [0, 127]."""
    return i == 0 or layers[i - 1].activation != "relu"


# -- the forward pass -----------------------------------------------------------------------

def activate(v: np.ndarray, activation: str, mode: str) -> np.ndarray:
    if mode == "float64":
        if activation == "relu":
            return np.maximum(v, 0.0)
        if activation == "elu":
            return np.where(v > 0.0, v, np.expm1(v))
        return v
    if activation == "relu":  # float32 as activate_f32: v > 0 ? v : 0
        return np.where(v > f32(0), v, f32(0)).astype(f32)
    if activation == "elu":   # v > 0 ? v : exp(v) - 1, each step in float32
        return np.where(v > 0, v, (np.exp(np.minimum(v, 0)) - f32(1)).astype(f32)).astype(f32)
    return v


def dense(layer, v: np.ndarray, mode: str) -> np.ndarray:
    """One layer before its activation: in float64 or float32 with the weights dequantised, or (mode
    "int8", for an int8 layer) as the runtime's integer kernels compute it."""
    if mode == "float64":
        return v @ layer.weight.dequantised().astype(np.float64).T + layer.bias
    if mode == "float32" or layer.weight.dtype != "i8":
        return (v.astype(f32) @ layer.weight.dequantised().T + layer.bias.astype(f32)).astype(f32)
    qz = layer.input_quant
    s_in = f32(qz.scale)
    q = quantise_activations(v, s_in, qz.qmin, qz.qmax)
    acc = q.astype(np.float64) @ layer.weight.data.astype(np.float64).T
    combined = (layer.weight.scales.astype(f32) * s_in).astype(f32)
    scaled = (acc.astype(f32) * combined).astype(f32)
    return (scaled + layer.bias.astype(f32)).astype(f32)


def normalise(net, inputs: np.ndarray, mode: str) -> np.ndarray:
    if mode == "float64":
        return (inputs.astype(np.float64) - net.input_mean) / net.input_std
    return ((inputs.astype(f32) - net.input_mean.astype(f32)) / net.input_std.astype(f32)).astype(f32)


def denormalise(net, v: np.ndarray, mode: str) -> np.ndarray:
    if mode == "float64":
        return v * net.output_std + net.output_mean
    scaled = (v * net.output_std.astype(f32)).astype(f32)
    return (scaled + net.output_mean.astype(f32)).astype(f32)


def _check(mode: str) -> None:
    if mode not in MODES:
        raise ValueError(f"arithmetic mode '{mode}': expected one of {', '.join(MODES)}")


def forward(net, inputs: np.ndarray, mode: str, chunk: int = 8192) -> np.ndarray:
    """The network's outputs [rows, outputs] for inputs [rows, inputs] (float64 in mode "float64",
    float32 otherwise), `chunk` rows at a time."""
    _check(mode)
    out = []
    for start in range(0, len(inputs), chunk):
        v = normalise(net, inputs[start:start + chunk], mode)
        for layer in net.layers:
            v = activate(dense(layer, v, mode), layer.activation, mode)
        out.append(denormalise(net, v, mode))
    if not out:
        dtype = np.float64 if mode == "float64" else f32
        return np.zeros((0, net.layers[-1].weight.rows), dtype)
    return np.concatenate(out)


def layer_inputs(net, inputs: np.ndarray, mode: str = "float32") -> list:
    """The input of every layer (layer 0: the normalised input), as `forward` computes them."""
    _check(mode)
    v = normalise(net, inputs, mode)
    out = []
    for layer in net.layers:
        out.append(v)
        v = activate(dense(layer, v, mode), layer.activation, mode)
    return out


def runtime_mode(net) -> str:
    """The arithmetic the runtime uses for a network: int8 if any layer is int8, else float32."""
    return "int8" if any(l.weight.dtype == "i8" for l in net.layers) else "float32"


def evaluate(net, inputs: np.ndarray) -> np.ndarray:
    """The network as the runtime computes it (float32 outputs)."""
    return forward(net, inputs, runtime_mode(net))
