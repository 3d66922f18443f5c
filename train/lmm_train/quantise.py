"""int8: weights (symmetric, per output channel), activations (per layer input, calibrated on
the database), quantisation-aware fine-tuning, database storage (float16, int8, int4), and an
exact emulation of the runtime's integer arithmetic (lib/format/reference.cpp):

    q   = clamp(rint(v * (1 / s_in)), qmin, qmax)     float32, round half to even
    acc = sum_i q_i w_oi                               exact
    out = float(acc) * (s_w[o] * s_in) + bias[o]       a float32 product, then a float32 sum
"""
from __future__ import annotations

import numpy as np

from . import lmmfile
from .errors import UserError

QMAX = 127  # every runtime path takes |q| <= 127


def quantise_weights(w: np.ndarray) -> tuple:
    """int8 [outputs, inputs] and float32 scales [outputs]; an all-zero row gets scale 1."""
    w = np.asarray(w, np.float32)
    amax = np.abs(w).max(axis=1)
    scales = np.where(amax > 0, amax / QMAX, 1.0).astype(np.float32)
    q = np.clip(np.rint(w / scales[:, None]), -QMAX, QMAX).astype(np.int8)
    return q, scales


def calibrate_scale(values: np.ndarray, percentile: float, signed: bool) -> float:
    a = np.abs(values.reshape(-1)) if signed else np.maximum(values.reshape(-1), 0.0)
    top = float(np.percentile(a, percentile)) if percentile < 100 else float(a.max())
    return max(top, 1e-8) / QMAX


def calibration_frames(x: lmmfile.Tensor, z: lmmfile.Tensor, count: int = 50000) -> np.ndarray:
    """What the runtime will see, on a fixed random subset of frames: the stored (dequantised) x
    and z side by side."""
    rows = np.random.default_rng(0).choice(x.rows, size=min(x.rows, count), replace=False)
    return np.concatenate([x.dequantised()[rows], z.dequantised()[rows]], axis=1)


def float_layer_inputs(net: lmmfile.Network, inputs: np.ndarray) -> list:
    """The input of every layer of a float network (layer 0: the normalised input)."""
    v = ((inputs.astype(np.float32) - net.input_mean) / net.input_std).astype(np.float32)
    out = []
    for layer in net.layers:
        out.append(v)
        v = v @ layer.weight.data.T + layer.bias
        if layer.activation == "relu":
            v = np.maximum(v, 0.0)
        elif layer.activation == "elu":
            v = np.where(v > 0.0, v, np.expm1(np.minimum(v, 0.0)))
    return out


def input_equalisation(net: lmmfile.Network, calibration_inputs: np.ndarray, percentile: float = 99.99) -> np.ndarray:
    """Per input dimension, the factor e_i by which to divide the normalised input so that every
    dimension spans the same range: one int8 scale serves features of any spread (the latent's
    dimensions, small after its regulariser, would otherwise get a few levels each)."""
    v = float_layer_inputs(net, calibration_inputs)[0]
    r = np.percentile(np.abs(v), percentile, axis=0) if percentile < 100 else np.abs(v).max(axis=0)
    r = np.maximum(r, 1e-6)
    return (r / r.max()).astype(np.float32)


def equalise(net: lmmfile.Network, e: np.ndarray) -> lmmfile.Network:
    """The same float function with input i normalised by std_i * e_i and layer 1's column i
    multiplied by e_i."""
    first = net.layers[0]
    w = (first.weight.data * e[None, :]).astype(np.float32)
    layers = [lmmfile.Dense(weight=lmmfile.Tensor(w), bias=first.bias, activation=first.activation)] + list(net.layers[1:])
    return lmmfile.Network(role=net.role, layers=layers, input_mean=net.input_mean,
                           input_std=(net.input_std * e).astype(np.float32),
                           output_mean=net.output_mean, output_std=net.output_std)


def hidden_equalisation(net: lmmfile.Network, calibration_inputs: np.ndarray, percentile: float = 99.99) -> list:
    """Per ReLU layer l, the factor s_j for each of its outputs so that, with row j of layer l
    divided by s_j and column j of layer l + 1 multiplied by it (the same function: ReLU commutes
    with positive scales), every hidden unit spans the same range and one int8 scale serves all
    (cross-layer equalisation). Measured on the demo model: int8 error 1.01 -> 0.93 cm."""
    factors = []
    for l in range(len(net.layers) - 1):
        if net.layers[l].activation != "relu":
            factors.append(None)
            continue
        h = float_layer_inputs(net, calibration_inputs)[l + 1]
        r = np.maximum(np.percentile(h, percentile, axis=0), 1e-6)
        s = (r / r.max()).astype(np.float32)
        factors.append(s)
        net = rescale_hidden(net, l, s)
    return factors


def rescale_hidden(net: lmmfile.Network, l: int, s: np.ndarray) -> lmmfile.Network:
    layers = list(net.layers)
    a, b = layers[l], layers[l + 1]
    layers[l] = lmmfile.Dense(weight=lmmfile.Tensor((a.weight.data / s[:, None]).astype(np.float32)),
                              bias=(a.bias / s).astype(np.float32), activation=a.activation)
    layers[l + 1] = lmmfile.Dense(weight=lmmfile.Tensor((b.weight.data * s[None, :]).astype(np.float32)),
                                  bias=b.bias, activation=b.activation)
    return lmmfile.Network(role=net.role, layers=layers, input_mean=net.input_mean, input_std=net.input_std,
                           output_mean=net.output_mean, output_std=net.output_std)


def quantise_network(net: lmmfile.Network, calibration_inputs: np.ndarray, percentile: float = 99.99,
                     scales: list | None = None, equalisation: np.ndarray | None = None,
                     float_first: bool = False, bias_correction: bool = True) -> lmmfile.Network:
    """Post-training quantisation (or, with `scales` and `equalisation`, what a QAT run used; its
    hidden layers are equalised already). `float_first` keeps layer 1 in float32: its input, the
    features and latent, is where 8 bits cost the most (demo model: 0.93 -> 0.85 cm, float 0.82),
    for 4 bytes instead of 1 per weight of its 59 x 512. PTQ then corrects each int8 layer's bias
    by the mean error it makes on the calibration frames."""
    if equalisation is None and scales is None:
        equalisation = input_equalisation(net, calibration_inputs, percentile)
        net = equalise(net, equalisation)
        for l, f in enumerate(hidden_equalisation(net, calibration_inputs, percentile)):
            if f is not None:
                net = rescale_hidden(net, l, f)
    elif equalisation is not None:
        net = equalise(net, np.asarray(equalisation, np.float32))
    acts = float_layer_inputs(net, calibration_inputs) if scales is None else None
    layers = []
    for i, layer in enumerate(net.layers):
        if float_first and i == 0:
            layers.append(lmmfile.Dense(weight=lmmfile.Tensor(layer.weight.data.astype(np.float32)),
                                        bias=layer.bias.astype(np.float32), activation=layer.activation))
            continue
        signed = i == 0 or net.layers[i - 1].activation != "relu"
        if scales is None:
            s = calibrate_scale(acts[i], percentile, signed)
            how = f"percentile {percentile:g} of |input| over {len(calibration_inputs)} frames"
        else:
            s = float(scales[i])
            how = "quantisation-aware training (fixed calibrated scale)"
        q, ws = quantise_weights(layer.weight.data)
        layers.append(lmmfile.Dense(
            weight=lmmfile.Tensor(q, "i8", scales=ws, scale_axis="row"), bias=layer.bias.astype(np.float32),
            activation=layer.activation,
            input_quant=lmmfile.ActivationQuant(scale=np.float32(s), qmin=-QMAX if signed else 0, qmax=QMAX,
                                                calibration=how)))
    qnet = lmmfile.Network(role=net.role, layers=layers, input_mean=net.input_mean, input_std=net.input_std,
                           output_mean=net.output_mean, output_std=net.output_std)
    if bias_correction and scales is None:
        qnet = correct_biases(qnet, net, calibration_inputs)
    return qnet


def correct_biases(qnet: lmmfile.Network, fnet: lmmfile.Network, calibration_inputs: np.ndarray) -> lmmfile.Network:
    """Layer by layer, subtracts from each int8 layer's bias the mean, over the calibration frames,
    of its pre-activation error against the float network (given the quantised layers before it):
    rounding weights and inputs biases each output, and that bias is the part a constant removes
    (demo model: 0.95 -> 0.93 cm all int8)."""
    f32 = np.float32
    float_inputs = float_layer_inputs(fnet, calibration_inputs)
    layers = list(qnet.layers)
    v = ((calibration_inputs.astype(f32) - qnet.input_mean) / qnet.input_std).astype(f32)
    for l, layer in enumerate(layers):
        pre = _layer_pre_activation(layer, v)
        if layer.weight.dtype == "i8":
            float_pre = float_inputs[l] @ fnet.layers[l].weight.data.T + fnet.layers[l].bias
            bias = (layer.bias - (pre - float_pre).mean(axis=0)).astype(f32)
            layer = lmmfile.Dense(weight=layer.weight, bias=bias, activation=layer.activation, input_quant=layer.input_quant)
            layers[l] = layer
            pre = _layer_pre_activation(layer, v)
        v = _activate(pre, layer.activation)
    return lmmfile.Network(role=qnet.role, layers=layers, input_mean=qnet.input_mean, input_std=qnet.input_std,
                           output_mean=qnet.output_mean, output_std=qnet.output_std)


def _activate(v: np.ndarray, activation: str) -> np.ndarray:
    f32 = np.float32
    if activation == "relu":
        return np.where(v > f32(0), v, f32(0)).astype(f32)
    if activation == "elu":
        return np.where(v > 0, v, (np.exp(np.minimum(v, 0)) - f32(1)).astype(f32)).astype(f32)
    return v


def _layer_pre_activation(layer: lmmfile.Dense, v: np.ndarray) -> np.ndarray:
    """One layer of the runtime's arithmetic before its activation: a float32 layer in float, an
    int8 one as the integer kernels compute it (bit for bit)."""
    f32 = np.float32
    if layer.weight.dtype == "f32":
        return (v.astype(f32) @ layer.weight.data.astype(f32).T + layer.bias.astype(f32)).astype(f32)
    qz = layer.input_quant
    s_in = f32(qz.scale)
    inv = f32(1.0) / s_in
    q = np.clip(np.rint((v * inv).astype(f32)), f32(qz.qmin), f32(qz.qmax))
    acc = q.astype(np.float64) @ layer.weight.data.astype(np.float64).T   # exact: integers < 2^53
    combined = (layer.weight.scales.astype(f32) * s_in).astype(f32)
    scaled = (acc.astype(f32) * combined).astype(f32)
    return (scaled + layer.bias.astype(f32)).astype(f32)


def emulate_network(net: lmmfile.Network, inputs: np.ndarray, chunk: int = 8192) -> np.ndarray:
    """The runtime's int8 arithmetic, bit for bit for int8 layers (integer sums are exact in float64
    here); a float32 layer among them agrees to float rounding, which may move an input of the
    next int8 layer by one step."""
    f32 = np.float32
    out = []
    for start in range(0, len(inputs), chunk):
        v = (inputs[start:start + chunk].astype(f32) - net.input_mean.astype(f32)) / net.input_std.astype(f32)
        for layer in net.layers:
            v = _activate(_layer_pre_activation(layer, v), layer.activation)
        scaled = (v * net.output_std.astype(f32)).astype(f32)
        out.append((scaled + net.output_mean.astype(f32)).astype(f32))
    return np.concatenate(out)


# -- database storage ------------------------------------------------------------------------

def store(values: np.ndarray, dtype: str) -> lmmfile.Tensor:
    """A [frames, dims] database tensor in f32, f16, i8 or i4 (per-column scale and offset)."""
    v = np.asarray(values, np.float32)
    if dtype == "f32":
        return lmmfile.Tensor(v)
    if dtype == "f16":
        if np.abs(v).max(initial=0) > 65504:
            raise UserError("values exceed float16's range")
        return lmmfile.Tensor(v.astype(np.float16), "f16")
    levels = {"i8": 127, "i4": 7}[dtype]
    lo, hi = v.min(axis=0), v.max(axis=0)
    offset = ((lo + hi) / 2).astype(np.float32)
    scale = np.where(hi > lo, (hi - lo) / (2 * levels), 1.0).astype(np.float32)
    q = np.clip(np.rint((v - offset) / scale), -levels, levels).astype(np.int8)
    return lmmfile.Tensor(q, dtype, scales=scale, offsets=offset, scale_axis="col")


def export_options(networks: list, db, z: np.ndarray, args) -> tuple:
    """Applies export's --int8 / --x-dtype / --z-dtype; returns (networks, x, z, metadata notes)."""
    notes = {}
    x_t = store(db.x, args.x_dtype)
    z_t = store(z, args.z_dtype)
    notes["x_storage"], notes["z_storage"] = args.x_dtype, args.z_dtype
    if args.int8:
        dec = networks[0]
        # Calibrate on what the runtime will see: the stored (dequantised) x and z.
        calib = calibration_frames(x_t, z_t)
        qat = getattr(args, "qat_state", None)
        float_first = qat.get("float_first", False) if qat else not getattr(args, "all_int8", False)
        networks = [quantise_network(dec, calib, percentile=getattr(args, "calibration", 99.99),
                                     scales=qat["scales"] if qat else None,
                                     equalisation=np.asarray(qat["equalisation"]) if qat else None,
                                     float_first=float_first)] + networks[1:]
        notes["weights"] = weights_note(networks[0])
    return networks, x_t, z_t, notes


def weights_note(net: lmmfile.Network) -> str:
    """For the file's metadata: which layers are int8 and how their input scales were chosen."""
    kinds = ", ".join(f"layer {i + 1} {'int8' if l.weight.dtype == 'i8' else 'float32'}" for i, l in enumerate(net.layers))
    calibrated = [l.input_quant.calibration for l in net.layers if l.input_quant is not None]
    return f"int8 per-channel ({kinds}); " + (calibrated[0] if calibrated else "")


# -- quantisation-aware fine-tuning ----------------------------------------------------------

class QAT:
    """Fine-tunes a float Decompressor with fake quantisation of its weights (per output channel,
    symmetric, as exported) and of each layer's input (fixed scales, calibrated on the database
    as export does), and optionally of the stored x and z. The Compressor is frozen, so the
    latents of the database do not move under the quantisation fitted to them."""

    def __init__(self, trainer, percentile: float = 99.99, x_dtype: str = "f32", z_dtype: str = "f32",
                 float_first: bool = False):
        import torch
        from . import export
        self.torch = torch
        self.trainer = trainer
        for p in trainer.compressor.parameters():
            p.requires_grad_(False)
        z = trainer.encode_all()
        self.z = z
        ck = trainer.state()
        net = export.networks_from_checkpoint(ck, z.shape[1])["decompressor"]
        db = trainer.db
        x_t, z_t = store(db.x, x_dtype), store(z, z_dtype)
        calib = calibration_frames(x_t, z_t)
        self.equalisation = input_equalisation(net, calib, percentile)
        net = equalise(net, self.equalisation)
        self.e = torch.as_tensor(self.equalisation)
        # Cross-layer equalisation, done to the trainable weights themselves (the same function).
        with torch.no_grad():
            for l, f in enumerate(hidden_equalisation(net, calib, percentile)):
                if f is None:
                    continue
                net = rescale_hidden(net, l, f)
                ft = torch.as_tensor(f)
                a, b = trainer.decompressor.layers[l], trainer.decompressor.layers[l + 1]
                a.weight.div_(ft[:, None])
                a.bias.div_(ft)
                b.weight.mul_(ft[None, :])
        acts = float_layer_inputs(net, calib)
        self.scales = []
        for i, a in enumerate(acts):
            signed = i == 0 or net.layers[i - 1].activation != "relu"
            self.scales.append(calibrate_scale(a, percentile, signed))
        self.signed = [i == 0 or net.layers[i - 1].activation != "relu" for i in range(len(acts))]
        self.x_dtype, self.z_dtype = x_dtype, z_dtype
        self.x_quant = self._column_quant(x_t) if x_dtype in ("i8", "i4") else None
        self.z_quant = self._column_quant(z_t) if z_dtype in ("i8", "i4") else None
        trainer.decompress_fn = self.forward
        if self.z_quant is not None:
            trainer.latent_fn = self.quantise_latent
        if self.x_quant is not None:
            xq = torch.as_tensor(x_t.dequantised())
            trainer.X = xq  # the network sees the stored features
        self.float_first = float_first
        trainer.qat_state = {"scales": self.scales, "equalisation": self.equalisation.tolist(), "percentile": percentile,
                             "x_dtype": x_dtype, "z_dtype": z_dtype, "float_first": float_first}

    def _column_quant(self, t: lmmfile.Tensor):
        levels = 127 if t.dtype == "i8" else 7
        return (self.torch.as_tensor(t.scales), self.torch.as_tensor(t.offsets), levels)

    def quantise_latent(self, z):
        scale, offset, levels = self.z_quant
        q = self.torch.clamp(self.torch.round((z - offset) / scale), -levels, levels)
        return z + ((offset + q * scale) - z).detach()  # straight-through

    def forward(self, v):
        torch = self.torch
        dec = self.trainer.decompressor
        n = len(dec.layers)
        v = v / self.e  # the exported network's equalised input (see equalise)
        for i, layer in enumerate(dec.layers):
            w = layer.weight * self.e if i == 0 else layer.weight
            if i == 0 and self.float_first:
                v = torch.nn.functional.linear(v, w, layer.bias)
            else:
                qmin = -QMAX if self.signed[i] else 0
                v = torch.fake_quantize_per_tensor_affine(v, float(self.scales[i]), 0, qmin, QMAX)
                ws = (w.detach().abs().amax(dim=1) / QMAX).clamp_min(1e-12)
                wq = torch.fake_quantize_per_channel_affine(w, ws, torch.zeros(w.shape[0], dtype=torch.int32), 0, -QMAX, QMAX)
                v = torch.nn.functional.linear(v, wq, layer.bias)
            if i + 1 < n:
                v = torch.relu(v)
        return v
