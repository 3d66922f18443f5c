"""Training for latents at key frames (keys.py holds the format's rules): the bits each latent
dimension gets, the fine-tuning of the Compressor and the int8 Decompressor on interpolated,
quantised keys (so the decompressor learns to decode them), and the refinement of the keys a
database stores against the exported decompressor itself (analysis by synthesis: the keys are
free values, the compressor only their first guess)."""
from __future__ import annotations

import time

import numpy as np

from . import fit, keys, layouts
from .distributed import to_numpy

# The refinement's loss, in metres: the mean joint error plus the mean excess of each frame's
# worst joint over a tail threshold (export --refine-tail; the tail is what an animator sees),
# plus a little of the L1 on y so the parts of the pose that forward kinematics does not see
# (velocities, contacts) stay put.
TAIL_WEIGHT = 1.0
Y_WEIGHT = 0.05
CHUNK = 8192


def fake_quant(torch, z, bits, scales, offsets):
    """z on the keys' grid (straight-through); a 0-bit dimension is its offset."""
    levels = (2.0 ** bits.to(z.dtype)) - 1
    q = torch.minimum(torch.clamp(torch.round((z - offsets) / scales), min=0), levels)
    zq = z + (offsets + q * scales - z).detach()
    return torch.where(bits > 0, zq, offsets.expand_as(z))


class KeyedTrainer(fit.Trainer):
    """fit.Trainer on windows whose latents are the compressor's at key frames only, on the keys'
    grid, interpolated in between as the runtime does."""

    def setup_keys(self, state: dict) -> None:
        """state: stride, interpolation, bits, scales, offsets (the checkpoint's "keys")."""
        self.key_state = state
        self.key_pos, m = keys.window_matrix(state["stride"], state["interpolation"])
        self.M = self.place.tensor(m)
        self.cfg.window = m.shape[0]
        self.starts = self.window_starts(self.cfg.window)
        self.k_bits, self.k_scales, self.k_offsets = (self.place.tensor(np.asarray(state[k], np.float32))
                                                      for k in ("bits", "scales", "offsets"))
        self.hard_p = None  # the base fit's were for other windows
        if self.cfg.hard_fraction > 0:
            self.refresh_hard()

    def state(self) -> dict:
        return {**super().state(), "keys": getattr(self, "key_state", None)}

    def quantise_keys(self, z):
        return fake_quant(self.torch, z, self.k_bits, self.k_scales, self.k_offsets)

    def latents(self, B, W, Yg, Qg):
        nk = len(self.key_pos)
        pick = lambda v: v.reshape(B, W, -1)[:, self.key_pos].reshape(B * nk, -1)
        Z = self.encode(pick(Yg), pick(Qg)).reshape(B, nk, -1)
        spread = lambda v: self.torch.einsum("wk,bkd->bwd", self.M, v).reshape(B * W, -1)
        return spread(self.quantise_keys(Z)), spread(Z)

    def frame_errors(self) -> np.ndarray:
        """Each frame's worst joint error (m) with the database's own keys, as exported."""
        if getattr(self, "key_state", None) is None:
            return super().frame_errors()
        z = self.encode_all()
        k = keys.key_frames(self.db.clips, self.key_state["stride"])
        idx, w = keys.weights(self.db.frames, k, self.db.clips, self.key_state["interpolation"])
        with self.torch.no_grad():
            values = to_numpy(self.quantise_keys(self.place.tensor(z[k])))
        target = layouts.segment(self.Q, self.q_layout, "character_position")
        err = frame_worst(lambda X, Z: decoded_positions(self, X, Z), self.X, keys.interpolate(values, idx, w), target)
        self.compressor.train()
        self.decompressor.train()
        return err


def decoded_positions(trainer, X, Z):
    """Character-space joint positions [frames, J - 1, 3] of the decompressor (through the fake int8
    quantisation when the trainer has one) on features X and latents Z."""
    fq = trainer.fake_quant
    return trainer.fk(trainer.decode(X, Z, fq.decompress if fq else None))["pos"]


class RuntimeNetwork:
    """An exported network (lmmfile.Network) in torch with the runtime's arithmetic (arith.py's
    rules: int8 layers quantise their input, sum exactly, then scale), differentiable in its input
    through straight-through rounding: what the refinement of the keys optimises against."""

    def __init__(self, net):
        import torch
        self.torch = torch
        t = lambda v: torch.as_tensor(np.asarray(v, np.float32))
        self.mean, self.std = t(net.input_mean), t(net.input_std)
        self.out_mean, self.out_std = t(net.output_mean), t(net.output_std)
        self.layers = []
        for layer in net.layers:
            q = layer.input_quant
            if layer.weight.dtype == "i8":
                w = t(layer.weight.data.astype(np.float32))
                scale = t(layer.weight.scales.astype(np.float32) * np.float32(q.scale))
                self.layers.append((w, scale, t(layer.bias), (float(q.scale), q.qmin, q.qmax), layer.activation))
            else:
                self.layers.append((t(layer.weight.dequantised()), None, t(layer.bias), None, layer.activation))

    def __call__(self, v):
        torch = self.torch
        v = (v - self.mean) / self.std
        for w, scale, bias, quant, activation in self.layers:
            if quant is None:
                v = v @ w.T + bias
            else:
                s, lo, hi = quant
                q = torch.clamp(v * (1.0 / s), lo, hi)
                q = q + (torch.round(q) - q).detach()
                v = (q @ w.T) * scale + bias
            if activation == "relu":
                v = torch.relu(v)
            elif activation == "elu":
                v = torch.nn.functional.elu(v)
        return v * self.out_std + self.out_mean


def frame_worst(positions, X, z: np.ndarray, target) -> np.ndarray:
    """Each frame's worst joint position error (m) of latents z [frames, latent]; positions(X, Z)
    decodes, target holds the true positions [frames, J - 1, 3]."""
    import torch
    out = []
    with torch.no_grad():
        for i in range(0, len(z), CHUNK):
            sl = slice(i, i + CHUNK)
            p = positions(X[sl], torch.as_tensor(z[sl], device=X.device))
            out.append(to_numpy(torch.linalg.norm(p - target[sl], dim=-1).max(dim=-1).values))
    return np.concatenate(out)


def sensitivity(positions, X, z: np.ndarray, frames: int = 4096, seed: int = 0) -> np.ndarray:
    """Per latent dimension d, g_d: the mean squared joint displacement (m^2) per unit of z_d
    squared, measured by moving z_d by 1% of its range on a fixed sample of frames."""
    import torch
    rows = np.random.default_rng(seed).choice(len(z), size=min(len(z), frames), replace=False)
    Xs, Z = X[rows], torch.as_tensor(z[rows], device=X.device)
    span = np.maximum(z.max(0) - z.min(0), 1e-6)
    out = np.zeros(z.shape[1])
    with torch.no_grad():
        base = positions(Xs, Z)
        for d in range(z.shape[1]):
            step = 0.01 * span[d]
            moved = Z.clone()
            moved[:, d] += float(step)
            dp = positions(Xs, moved) - base
            out[d] = float(dp.square().sum(-1).mean()) / step ** 2
    return out


def importance(positions, X, z: np.ndarray) -> np.ndarray:
    """Per latent dimension, how much a quantisation step over its range moves the pose: the
    sensitivity times the range squared (so importance_d 4^-b is the distortion of b bits)."""
    return sensitivity(positions, X, z) * np.square(np.maximum(z.max(0) - z.min(0), 1e-6))


def key_state(positions, X, z: np.ndarray, clips: list, stride: int, interpolation: str, bits_per_key: int) -> dict:
    """The keys' layout for a database with latents z: bits allocated by importance, the grid
    over the key frames' values."""
    k = keys.key_frames(clips, stride)
    bits = keys.allocate_bits(importance(positions, X, z), bits_per_key)
    scales, offsets = keys.grid(z[k], bits)
    return {"stride": int(stride), "interpolation": interpolation, "bits": bits.tolist(),
            "scales": scales.tolist(), "offsets": offsets.tolist()}


def refine(decode, fk, X, Y, target, y_scale, values: np.ndarray, idx: np.ndarray, w: np.ndarray, state: dict,
           steps: int, lr: float, tail: float, log=print) -> np.ndarray:
    """Key values [keys, latent] that the decompressor decodes better: `steps` full passes over the
    frames, Adam (learning rate `lr` in steps of the keys' grid) on the values through the grid
    (straight-through), the loss of the module's constants with `tail` (m) the threshold of a frame's
    worst joint. decode(X, Z) gives pose vectors, fk their forward kinematics; X, Y, target (the true
    positions [frames, J - 1, 3]) and y_scale (per pose value) are tensors. Returns the best
    values seen (by the loss)."""
    import torch
    grid = [torch.as_tensor(np.asarray(state[k], np.float32)) for k in ("bits", "scales", "offsets")]
    # Optimised in steps of each dimension's grid, so one learning rate (in steps) suits all.
    U = torch.nn.Parameter((torch.as_tensor(values.copy()) - grid[2]) / grid[1])
    opt = torch.optim.Adam([U], lr=lr)
    I, Wt = torch.as_tensor(idx), torch.as_tensor(w)
    n = len(idx)
    best, best_loss = values.copy(), float("inf")
    t0 = time.time()
    for step in range(steps + 1):
        opt.zero_grad(set_to_none=True)
        total, worst, mean = 0.0, 0.0, 0.0
        for i in range(0, n, CHUNK):
            sl = slice(i, i + CHUNK)
            Vq = fake_quant(torch, grid[2] + grid[1] * U, *grid)
            Z = sum(Wt[sl, j:j + 1] * Vq[I[sl, j]] for j in range(4))
            Yt = decode(X[sl], Z)
            e = torch.linalg.norm(fk(Yt)["pos"] - target[sl], dim=-1)
            fmax = e.max(dim=-1).values
            loss = (e.mean(dim=-1).sum() + TAIL_WEIGHT * torch.relu(fmax - tail).sum()
                    + Y_WEIGHT * ((Yt - Y[sl]).abs() / y_scale).mean(dim=-1).sum()) / n
            if step < steps:
                loss.backward()
            total += float(loss)
            worst = max(worst, float(fmax.max()))
            mean += float(e.sum()) / (n * e.shape[1])
        if total < best_loss:
            best_loss, best = total, (grid[2] + grid[1] * U).detach().numpy().copy()
        if step % 5 == 0 or step == steps:
            log(f"refine keys: step {step}/{steps} loss {total:.5f} mean {mean * 100:.3f} cm max {worst * 100:.2f} cm "
                f"({time.time() - t0:.0f} s)")
        if step < steps:
            opt.step()
    return best
