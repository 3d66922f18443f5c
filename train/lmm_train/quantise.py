"""int8: weights (symmetric, per output channel), activations (per layer input, calibrated on
the database), quantisation-aware fine-tuning and database storage (float16, int8, int4). The
arithmetic itself (the runtime's int8 rules, emulated bit for bit) is arith.py's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import arith, distributed, lmmfile
from .errors import UserError


def calibrate_scale(values: np.ndarray, percentile: float, signed: bool) -> float:
    a = np.abs(values.reshape(-1)) if signed else np.maximum(values.reshape(-1), 0.0)
    top = float(np.percentile(a, percentile)) if percentile < 100 else float(a.max())
    return max(top, 1e-8) / arith.INT8_MAX


def calibration_frames(x: lmmfile.Tensor, z: lmmfile.Tensor, count: int = 50000) -> np.ndarray:
    """What the runtime will see, on a fixed random subset of frames: the stored (dequantised) x
    and z side by side."""
    rows = np.random.default_rng(0).choice(x.rows, size=min(x.rows, count), replace=False)
    return np.concatenate([x.dequantised()[rows], z.dequantised()[rows]], axis=1)


def input_equalisation(net: lmmfile.Network, calibration_inputs: np.ndarray, percentile: float = 99.99) -> np.ndarray:
    """Per input dimension, the factor e_i by which to divide the normalised input so that every
    dimension spans the same range: one int8 scale serves features of any spread (the latent's
    dimensions, small after its regulariser, would otherwise get a few levels each)."""
    v = arith.layer_inputs(net, calibration_inputs)[0]
    r = np.percentile(np.abs(v), percentile, axis=0) if percentile < 100 else np.abs(v).max(axis=0)
    r = np.maximum(r, 1e-6)
    return (r / r.max()).astype(np.float32)


def equalise(net: lmmfile.Network, e: np.ndarray) -> lmmfile.Network:
    """The same float function with input i normalised by std_i * e_i and layer 1's column i
    multiplied by e_i."""
    first = net.layers[0]
    w = (first.weight.data * e[None, :]).astype(np.float32)
    layers = [lmmfile.Dense(weight=lmmfile.Tensor(w), bias=first.bias, activation=first.activation),
              *net.layers[1:]]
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
        h = arith.layer_inputs(net, calibration_inputs)[l + 1]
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
    acts = arith.layer_inputs(net, calibration_inputs) if scales is None else None
    layers = []
    for i, layer in enumerate(net.layers):
        if float_first and i == 0:
            layers.append(lmmfile.Dense(weight=lmmfile.Tensor(layer.weight.data.astype(np.float32)),
                                        bias=layer.bias.astype(np.float32), activation=layer.activation))
            continue
        signed = arith.input_is_signed(net.layers, i)
        if scales is None:
            s = calibrate_scale(acts[i], percentile, signed)
            how = f"percentile {percentile:g} of |input| over {len(calibration_inputs)} frames"
        else:
            s = float(scales[i])
            how = "quantisation-aware training (fixed calibrated scale)"
        q, ws = arith.quantise_weights(layer.weight.data)
        layers.append(lmmfile.Dense(
            weight=lmmfile.Tensor(q, "i8", scales=ws, scale_axis="row"), bias=layer.bias.astype(np.float32),
            activation=layer.activation,
            input_quant=lmmfile.ActivationQuant(scale=np.float32(s), qmin=-arith.INT8_MAX if signed else 0,
                                                qmax=arith.INT8_MAX,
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
    float_inputs = arith.layer_inputs(fnet, calibration_inputs)
    layers = list(qnet.layers)
    v = arith.normalise(qnet, calibration_inputs, "int8")
    for l, layer in enumerate(layers):
        pre = arith.dense(layer, v, "int8")
        if layer.weight.dtype == "i8":
            float_pre = arith.dense(fnet.layers[l], float_inputs[l], "float32")
            bias = (layer.bias - (pre - float_pre).mean(axis=0)).astype(np.float32)
            layer = lmmfile.Dense(weight=layer.weight, bias=bias, activation=layer.activation,
                                  input_quant=layer.input_quant)
            layers[l] = layer
            pre = arith.dense(layer, v, "int8")
        v = arith.activate(pre, layer.activation, "int8")
    return lmmfile.Network(role=qnet.role, layers=layers, input_mean=qnet.input_mean, input_std=qnet.input_std,
                           output_mean=qnet.output_mean, output_std=qnet.output_std)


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
    q, scale, offset = arith.quantise_columns(v, arith.STORAGE_LEVELS[dtype])
    return lmmfile.Tensor(q, dtype, scales=scale, offsets=offset, scale_axis="col")


@dataclass
class QuantOptions:
    """How export quantises (its --int8, --x-dtype, --z-dtype, --calibration, --all-int8), and
    what a quantisation-aware fine-tuning trains against."""
    int8: bool = False            # int8 decompressor weights
    x_dtype: str = "f32"          # storage of x and z in the database: f32, f16, i8 (z: i4 too)
    z_dtype: str = "f32"
    calibration: float = 99.99    # an activation scale is this percentile of |input|
    float_first: bool = True      # layer 1 stays float32 (False: --all-int8)
    qat: dict | None = None       # a finetune checkpoint's scales and equalisation (QAT.state)


def export_options(networks: list, db, z: np.ndarray, opts: QuantOptions) -> tuple:
    """Applies the options; returns (networks, x, z, metadata notes)."""
    notes = {}
    x_t = store(db.x, opts.x_dtype)
    z_t = store(z, opts.z_dtype)
    notes["x_storage"], notes["z_storage"] = opts.x_dtype, opts.z_dtype
    if opts.int8:
        dec = networks[0]
        # Calibrate on what the runtime will see: the stored (dequantised) x and z.
        calib = calibration_frames(x_t, z_t)
        qat = opts.qat
        float_first = qat.get("float_first", False) if qat else opts.float_first
        networks = [quantise_network(dec, calib, percentile=opts.calibration,
                                     scales=qat["scales"] if qat else None,
                                     equalisation=np.asarray(qat["equalisation"]) if qat else None,
                                     float_first=float_first)] + networks[1:]
        notes["weights"] = weights_note(networks[0])
    return networks, x_t, z_t, notes


# The networks PTQ quantises besides the decompressor, each calibrated on what it will see.
CALIBRATED_ROLES = ("stepper", "projector")


def role_calibration(role: str, x: lmmfile.Tensor, z: lmmfile.Tensor, count: int = 50000) -> np.ndarray:
    """The calibration inputs of a stepper (the stored x and z of a fixed random subset of frames,
    as the decompressor's) or of a projector (those frames' x with the training queries' noise)."""
    if role == "stepper":
        return calibration_frames(x, z, count)
    if role == "projector":
        from .projector import noisy_queries
        v = x.dequantised()
        rng = np.random.default_rng(0)
        rows = rng.choice(x.rows, size=min(x.rows, count), replace=False)
        return noisy_queries(v[rows], v.astype(np.float64).std(0).astype(np.float32), rng)
    raise ValueError(f"no calibration rule for a {role} network")


def quantise_role(net: lmmfile.Network, x: lmmfile.Tensor, z: lmmfile.Tensor, percentile: float,
                  float_first: bool) -> lmmfile.Network:
    """PTQ of a stepper or projector network, calibrated on the database's stored x (and z)."""
    return quantise_network(net, role_calibration(net.role, x, z), percentile=percentile, float_first=float_first)


def weights_note(net: lmmfile.Network) -> str:
    """For the file's metadata: which layers are int8 and how their input scales were chosen."""
    kinds = ", ".join(f"layer {i + 1} {'int8' if l.weight.dtype == 'i8' else 'float32'}"
                      for i, l in enumerate(net.layers))
    calibrated = [l.input_quant.calibration for l in net.layers if l.input_quant is not None]
    return f"int8 per-channel ({kinds}); " + (calibrated[0] if calibrated else "")


# -- quantisation-aware fine-tuning ----------------------------------------------------------

class QAT:
    """Fine-tunes a float Decompressor with fake quantisation of its weights (per output channel,
    symmetric, as exported) and of each layer's input (fixed scales, calibrated on the database
    as export does), and optionally of the stored x and z. The Compressor is frozen, so the
    latents of the database do not move under the quantisation fitted to them.

    Give it to the trainer with `Trainer.use_fake_quant`: it trains through `decompress` and
    `latent`, on `features` (the stored x, or None), and checkpoints `state`."""

    def __init__(self, trainer, opts: QuantOptions):
        import torch
        from . import export
        self.torch = torch
        self.decompressor = trainer.decompressor
        for p in trainer.compressor.parameters():
            p.requires_grad_(False)
        z = trainer.encode_all()
        self.z = z
        ck = distributed.as_cpu(trainer.state())  # the networks' weights as numpy reads them, from any device
        net = export.networks_from_checkpoint(ck, z.shape[1])["decompressor"]
        x_t, z_t = store(trainer.db.x, opts.x_dtype), store(z, opts.z_dtype)
        calib = calibration_frames(x_t, z_t)
        percentile = opts.calibration
        self.equalisation = input_equalisation(net, calib, percentile)
        net = equalise(net, self.equalisation)
        place = trainer.place
        self.e = place.tensor(self.equalisation)
        # Cross-layer equalisation, done to the trainable weights themselves (the same function).
        with torch.no_grad():
            for l, f in enumerate(hidden_equalisation(net, calib, percentile)):
                if f is None:
                    continue
                net = rescale_hidden(net, l, f)
                ft = place.tensor(f)
                a, b = self.decompressor.layers[l], self.decompressor.layers[l + 1]
                a.weight.div_(ft[:, None])
                a.bias.div_(ft)
                b.weight.mul_(ft[None, :])
        acts = arith.layer_inputs(net, calib)
        self.signed = [arith.input_is_signed(net.layers, i) for i in range(len(acts))]
        self.scales = [calibrate_scale(a, percentile, signed) for a, signed in zip(acts, self.signed)]
        self.z_quant = self._column_quant(z_t, place) if opts.z_dtype in arith.STORAGE_LEVELS else None
        # the network sees the stored features
        self.features = place.tensor(x_t.dequantised()) if opts.x_dtype in arith.STORAGE_LEVELS else None
        self.float_first = opts.float_first
        self.state = {"scales": self.scales, "equalisation": self.equalisation.tolist(), "percentile": percentile,
                      "x_dtype": opts.x_dtype, "z_dtype": opts.z_dtype, "float_first": opts.float_first}

    @staticmethod
    def _column_quant(t: lmmfile.Tensor, place):
        return place.tensor(t.scales), place.tensor(t.offsets), arith.STORAGE_LEVELS[t.dtype]

    def latent(self, z):
        """z as the database will store it (straight-through), or z itself for float storage."""
        if self.z_quant is None:
            return z
        scale, offset, levels = self.z_quant
        q = self.torch.clamp(self.torch.round((z - offset) / scale), -levels, levels)
        return z + ((offset + q * scale) - z).detach()  # straight-through

    def decompress(self, v):
        from . import nets
        torch = self.torch
        dec = self.decompressor
        n = len(dec.layers)
        top = arith.INT8_MAX
        v = v / self.e  # the exported network's equalised input (see equalise)
        for i, layer in enumerate(dec.layers):
            w = layer.weight * self.e if i == 0 else layer.weight
            if i == 0 and self.float_first:
                v = torch.nn.functional.linear(v, w, layer.bias)
            else:
                qmin = -top if self.signed[i] else 0
                v = torch.fake_quantize_per_tensor_affine(v, float(self.scales[i]), 0, qmin, top)
                ws = (w.detach().abs().amax(dim=1) / top).clamp_min(1e-12)
                zero = torch.zeros(w.shape[0], dtype=torch.int32, device=w.device)
                wq = torch.fake_quantize_per_channel_affine(w, ws, zero, 0, -top, top)
                v = torch.nn.functional.linear(v, wq, layer.bias)
            if i + 1 < n:
                v = nets.activate(v, dec.activation)
        return v
