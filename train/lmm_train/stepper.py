"""Training the Stepper: (x, z) of a frame -> the per-frame delta (dx, dz) to the next, so that
x_{i+1} = x_i + dx and z_{i+1} = z_i + dz (no dt anywhere). As the reference implementation's
train_stepper.py: windows of frames inside one clip, rolled out from each window's first (x, z)
with the network's deltas, L1 losses on x and z (in normalised units) and on their per-frame
velocities. The loop, checkpoints, AdamW and the lr schedule are fit.py's."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import distributed, fit, layouts
from .database import Database
from .errors import UserError

# Loss weights of the reference implementation (train_stepper.py).
WEIGHTS = {"xval": 2.0, "zval": 7.5, "xvel": 0.2, "zvel": 0.5}


@dataclass
class StepperConfig(fit.LoopConfig):
    window: int = 20
    hidden: list = field(default_factory=lambda: [512, 512])


def latent_fingerprint(z: np.ndarray) -> list:
    """A few numbers that tell the latents a stepper or projector was trained on from others
    (export checks them against the decompressor fit's)."""
    z = np.asarray(z, np.float64)
    return [int(z.shape[0]), int(z.shape[1]), float(z.sum()), float(np.abs(z).sum())]


def check_latents(ck: dict, z: np.ndarray, path) -> None:
    if ck["frames"] != len(z):
        raise UserError(f"{path}: trained on a database of {ck['frames']} frames, this one has {len(z)}")
    if not np.allclose(ck["latents"], latent_fingerprint(z), rtol=1e-6, atol=1e-6):
        raise UserError(f"{path}: trained on the latents of another decompressor fit")


def in_clip_windows(db: Database, w: int) -> np.ndarray:
    """The first frames of every run of w consecutive frames inside one clip."""
    clip = db.clip_of_frame()
    if len(clip) < w:
        return np.array([], np.int64)
    return np.nonzero(clip[:len(clip) - w + 1] == clip[w - 1:])[0]


def x_std(x: np.ndarray) -> np.ndarray:
    """The x normalisation of the stepper and projector: one std per feature segment."""
    return fit.group_std(x, layouts.groups(layouts.feature_layout()))


def z_std(z: np.ndarray) -> np.ndarray:
    """One std over all latent dimensions (as the reference): their relative sizes are kept."""
    return fit.group_std(z, [slice(0, z.shape[1])])


class _Job:
    """What the stepper and projector trainers share: the database tensors, a network, the
    optimiser, checkpoints (with the networks' normalisation and the latents' fingerprint)."""
    name = ""
    keys: list = []

    def _setup(self, db: Database, z: np.ndarray, cfg, out_dir: Path, log, make_net, place) -> None:
        import torch
        fit.configure_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.place = place = place or distributed.local()
        net = make_net().to(place.device)
        self.torch = torch
        self.db, self.cfg, self.out, self.log = db, cfg, Path(out_dir), log
        if place.main:
            self.out.mkdir(parents=True, exist_ok=True)
        if len(z) != db.frames:
            raise UserError(f"{len(z)} latents for {db.frames} database frames")
        self.z = np.asarray(z, np.float32)
        self.X = place.tensor(db.x, torch.float32)
        self.Z = place.tensor(self.z)
        self.net = net
        self.optimizer, self.scheduler = fit.optimiser(net.parameters(), cfg.lr, cfg.weight_decay, cfg.lr_decay)
        self.rng = np.random.default_rng(cfg.seed)
        self.iteration, self.elapsed = 0, 0.0
        self.t_norm = {k: place.tensor(v) for k, v in self.norm.items()}

    def networks(self) -> list:
        return [self.net]

    def state(self) -> dict:
        return {**fit.loop_state(self), "role": self.name, "net": self.net.state_dict(), "norm": self.norm,
                "names": self.db.names, "frames": self.db.frames, "latents": latent_fingerprint(self.z)}

    def save_checkpoint(self, path: Path | None = None) -> Path:
        return fit.save_state(self.state(), path or self.out / "checkpoint.pt")

    def resume(self, path: Path) -> None:
        s = fit.load_checkpoint(path)
        if s.get("role") != self.name:
            raise UserError(f"{path}: not a {self.name} checkpoint")
        if s["names"] != self.db.names:
            raise UserError(f"{path}: the checkpoint was trained on another skeleton")
        check_latents(s, self.z, path)
        if s["config"]["hidden"] != self.cfg.hidden:
            raise UserError(f"{path}: the checkpoint has hidden={s['config']['hidden']}, this run {self.cfg.hidden}")
        self.net.load_state_dict(s["net"])
        fit.restore_loop_state(self, s)
        self.norm = s["norm"]
        self.t_norm = {k: self.place.tensor(v) for k, v in self.norm.items()}

    def run(self, iterations: int | None = None) -> dict:
        self.net.train()
        return fit.train_loop(self, iterations or self.cfg.iterations, ["total", *self.keys], self.name,
                              self.describe)


class StepperTrainer(_Job):
    name = "stepper"
    keys = list(WEIGHTS)

    def __init__(self, db: Database, z: np.ndarray, cfg: StepperConfig, out_dir: Path, log=print, place=None):
        from . import nets
        if cfg.window < 2:
            raise UserError(f"--window {cfg.window}: expected at least 2 frames")
        x = db.x.astype(np.float64)
        zz = np.asarray(z, np.float64)
        self.starts = in_clip_windows(db, cfg.window)
        if len(self.starts) == 0:
            raise UserError(f"the database has no run of {cfg.window} consecutive frames inside one clip")
        pairs = in_clip_windows(db, 2)
        dx, dz = x[pairs + 1] - x[pairs], zz[pairs + 1] - zz[pairs]
        F, Lz = x.shape[1], zz.shape[1]
        self.norm = {
            "x_mean": x.mean(0).astype(np.float32), "x_std": x_std(x),
            "z_mean": zz.mean(0).astype(np.float32), "z_std": z_std(zz),
            "d_mean": np.concatenate([dx.mean(0), dz.mean(0)]).astype(np.float32),
            "d_std": np.concatenate([x_std(dx), z_std(dz)]),
        }
        self.F = F
        self._setup(db, z, cfg, out_dir, log, lambda: nets.stepper(F, Lz, cfg.hidden), place)

    def step(self, x, z):
        """One frame on: (x, z) + the network's deltas (tensors [..., F] and [..., L])."""
        n = self.t_norm
        v = self.torch.cat([(x - n["x_mean"]) / n["x_std"], (z - n["z_mean"]) / n["z_std"]], dim=-1)
        d = self.net(v) * n["d_std"] + n["d_mean"]
        return x + d[..., :self.F], z + d[..., self.F:]

    def sample(self) -> np.ndarray:
        s = self.rng.choice(self.starts, size=self.cfg.batch)
        return s[:, None] + np.arange(self.cfg.window)[None, :]

    def losses(self, idx: np.ndarray) -> dict:
        torch = self.torch
        n = self.t_norm
        flat = self.place.tensor(idx)
        Xg, Zg = self.X[flat], self.Z[flat]
        x, z = Xg[:, 0], Zg[:, 0]
        xs, zs = [x], [z]
        for _ in range(1, idx.shape[1]):
            x, z = self.step(x, z)
            xs.append(x)
            zs.append(z)
        Xt = (torch.stack(xs, dim=1) - n["x_mean"]) / n["x_std"]
        Zt = (torch.stack(zs, dim=1) - n["z_mean"]) / n["z_std"]
        Xg = (Xg - n["x_mean"]) / n["x_std"]
        Zg = (Zg - n["z_mean"]) / n["z_std"]

        def vel(v):
            return v[:, 1:] - v[:, :-1]
        L = {"xval": fit.l1(Xg, Xt), "zval": fit.l1(Zg, Zt), "xvel": fit.l1(vel(Xg), vel(Xt)),
             "zvel": fit.l1(vel(Zg), vel(Zt))}
        L["total"] = sum(WEIGHTS[k] * v for k, v in L.items())
        return L

    @staticmethod
    def describe(L) -> str:
        return f"x {float(L['xval']):.4f} z {float(L['zval']):.4f} (normalised L1)"


def network(ck: dict):
    """The .lmm Network of a stepper checkpoint: input (x, z), output the per-frame (dx, dz)."""
    from . import export, nets
    n = ck["norm"]
    return export.checkpoint_network(ck, "stepper", nets.STEPPER_ACTIVATION,
                                     inputs=([n["x_mean"], n["z_mean"]], [n["x_std"], n["z_std"]]),
                                     outputs=([n["d_mean"]], [n["d_std"]]))
