"""Training the Compressor and Decompressor together, with the loss of the reference study:
L1 on y, on the forward-kinematics character-space pose q, and on their finite-difference
velocities over consecutive frames, plus the L1 + L2 + velocity regulariser on z."""
from __future__ import annotations

import csv
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import distributed, layouts
from .database import Database
from .distributed import to_numpy
from .errors import UserError

# Loss weights of the reference implementation (train_decompressor.py).
WEIGHTS = {
    "loc_pos": 75.0, "loc_txy": 10.0, "loc_vel": 10.0, "loc_ang": 1.25, "loc_rvel": 2.0, "loc_rang": 2.0,
    "contacts": 1.0,
    "chr_pos": 15.0, "chr_txy": 5.0, "chr_vel": 2.0, "chr_ang": 0.75,
    "lvel_pos": 10.0, "lvel_rot": 1.75, "cvel_pos": 2.0, "cvel_rot": 0.75,
    "sreg": 0.1, "lreg": 0.1, "vreg": 0.01,
}
FK_TERMS = ("chr_pos", "chr_txy", "chr_vel", "chr_ang", "cvel_pos", "cvel_rot")
# The L1 terms on y itself: the pose segment each compares.
LOCAL_TERMS = {"loc_pos": "local_position", "loc_txy": layouts.ROTATION, "loc_vel": "local_velocity",
               "loc_ang": "local_angular_velocity", "loc_rvel": "root_velocity",
               "loc_rang": "root_angular_velocity", "contacts": "contacts"}
ROOT_SEGMENTS = ("root_velocity", "root_angular_velocity")  # taken from the data with fk_root="data"
# The matcher's feature weights (the reference's controller.cpp defaults), per x segment.
CHOICES = {"rotation_loss": ("xy", "full"), "fk_root": ("predicted", "data"), "output_norm": ("group", "dim"),
           "x_norm": ("matcher", "group")}


@dataclass
class LoopConfig:
    """What every training loop takes (fit, fit-stepper, fit-projector)."""
    iterations: int = 40000
    batch: int = 32
    lr: float = 1e-3
    weight_decay: float = 1e-3
    lr_decay: float = 0.99
    decay_every: int = 1000
    seed: int = 1234
    threads: int = 1  # measured: 54 it/s on 1 thread, 25 on 2 (small matrices)
    checkpoint_every: int = 5000
    log_every: int = 100


@dataclass
class FitConfig(LoopConfig):
    window: int = 2
    latent: int = 32
    compressor_hidden: list = field(default_factory=lambda: [512, 512, 512])
    decompressor_hidden: list = field(default_factory=lambda: [512])
    fk_loss: bool = True
    # The reference implementation's training choices (train_decompressor.py), each an option
    # measured against ours (README, "Training choices"):
    contact_weight: float = 1.0       # reference 2.0
    rotation_loss: str = "xy"         # "full": character-space rotations as whole 3x3 matrices
    fk_root: str = "predicted"        # "data": forward kinematics from the data's root motion
    output_norm: str = "group"        # "dim": one scale per output, none floored (constants exact)
    # x as the matcher normalises it (per-segment std / weight), or "group": per-segment std alone
    # (before: mean 0.809 -> 0.768 cm).
    x_norm: str = "matcher"
    cross_clips: bool = False         # batch windows may span two clips
    # Ours, for the tail: this share of each batch drawn in proportion to each window's squared
    # worst joint error, measured over the whole database every hard_every iterations (demo
    # schedule: max 23.0 -> 12.0 cm, p99 3.54 -> 3.11, mean 0.809 -> 0.798; README).
    hard_fraction: float = 0.25
    hard_every: int = 2000


def l1(a, b):
    """The mean absolute difference: every training loss here is one."""
    return (a - b).abs().mean()


def configure_threads(threads: int) -> None:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import torch
    torch.set_num_threads(max(1, threads))


def column_moments(v: np.ndarray, chunk: int = 1 << 16) -> tuple:
    """(mean, variance) of each column of v [n, d] in float64, `chunk` rows at a time: a database
    of millions of frames is never copied whole into float64 (two passes, the variance about the
    mean found by the first)."""
    n = len(v)
    total = np.zeros(v.shape[1], np.float64)
    for i in range(0, n, chunk):
        total += v[i:i + chunk].sum(axis=0, dtype=np.float64)
    mean = total / n
    square = np.zeros(v.shape[1], np.float64)
    for i in range(0, n, chunk):
        d = v[i:i + chunk].astype(np.float64) - mean
        square += np.einsum("ij,ij->j", d, d)
    return mean, square / n


def group_std(v: np.ndarray, groups: list, floor: float = 1e-3) -> np.ndarray:
    """One standard deviation per group of dimensions (the reference normalises each kind of
    value together, so near-constant dimensions such as bone lengths are not blown up): the root
    of the group's mean variance."""
    _, var = column_moments(v)
    std = np.empty(v.shape[1], np.float64)
    for s in groups:
        std[s] = math.sqrt(float(np.mean(var[s]))) + floor
    return std.astype(np.float32)


def matcher_scale(x: np.ndarray, x_layout) -> np.ndarray:
    """The matcher's normalisation of x as one scale per dimension: each segment's standard
    deviation (one per segment, as the reference's database.h) divided by its weight."""
    std = group_std(x, layouts.groups(x_layout), floor=1e-8).astype(np.float64)
    weights = layouts.matcher_weights()
    for name, o, n in x_layout.segments:
        std[o:o + n] /= weights[name]
    return std.astype(np.float32)


def dim_std(v: np.ndarray) -> np.ndarray:
    """One standard deviation per dimension, 0 for a constant one: the decompressor then emits
    exactly its mean (the format reads an output scale of 0 so)."""
    return np.sqrt(column_moments(v)[1]).astype(np.float32)


def optimiser(parameters, lr: float, weight_decay: float, lr_decay: float) -> tuple:
    """AdamW (amsgrad, as the reference) over `parameters` and its exponential lr schedule."""
    import torch
    opt = torch.optim.AdamW(parameters, lr=lr, amsgrad=True, weight_decay=weight_decay)
    return opt, torch.optim.lr_scheduler.ExponentialLR(opt, gamma=lr_decay)


def save_state(state: dict, path: Path) -> Path:
    """torch.save through a temporary file renamed into place (a crash leaves the old checkpoint)."""
    import torch
    tmp = path.with_name(path.name + ".tmp")
    torch.save(distributed.as_cpu(state), tmp)
    tmp.replace(path)
    return path


def loop_state(job) -> dict:
    """What every training loop checkpoints besides its networks: the iteration count, the time
    spent, the optimiser and schedule, and both random generators."""
    return {"iteration": job.iteration, "elapsed": job.elapsed, "config": asdict(job.cfg),
            "optimizer": job.optimizer.state_dict(), "scheduler": job.scheduler.state_dict(),
            "rng": job.rng.bit_generator.state, "torch_rng": job.torch.get_rng_state()}


def restore_loop_state(job, s: dict) -> None:
    job.optimizer.load_state_dict(s["optimizer"])
    job.scheduler.load_state_dict(s["scheduler"])
    job.rng.bit_generator.state = s["rng"]
    job.torch.set_rng_state(s["torch_rng"])
    job.iteration = int(s["iteration"])
    job.elapsed = float(s["elapsed"])


def train_loop(job, total: int, keys: list, name: str, describe, after_step=None) -> dict:
    """The training loop of every network: up to `total` iterations of job.losses(a share of
    job.sample()) (a dict of tensors with "total"), AdamW steps, the lr decayed every
    cfg.decay_every, loss.csv (the `keys`, the global batch's) every cfg.log_every, a progress line
    "NAME: ..." every 10 s (ending with describe(L)), a checkpoint every cfg.checkpoint_every and
    at the end. `after_step()` runs after each step, before the schedule's. The job has cfg, out,
    log, place, iteration, elapsed, optimizer, scheduler, sample, losses, networks and
    save_checkpoint, its networks in training mode. Distributed (job.place), each rank trains on
    its share of the batch through DistributedDataParallel, and rank 0 alone writes files."""
    cfg, place = job.cfg, job.place
    place.check_batch(cfg.batch)
    loss_of = place.wrap(job, job.networks())
    if place.distributed:
        job.log(f"{name}: {place.world} ranks on {place.describe()}, {cfg.batch // place.world} windows of each "
                f"batch of {cfg.batch} per rank")
    elif place.device.type != "cpu":
        job.log(f"{name}: on {place.describe()}")
    log_path = job.out / "loss.csv"
    f = writer = None
    if place.main:
        new_log = job.iteration == 0 or not log_path.exists()
        f = open(log_path, "w" if new_log else "a", newline="")
        writer = csv.writer(f)
        if new_log:
            writer.writerow(["iteration", "seconds", "lr", *keys])
    t_start = time.time() - job.elapsed
    t_print = 0.0
    running = None
    saved = None  # the iteration of this run's last checkpoint, which a failure leaves
    try:
        while job.iteration < total:
            T = loss_of(place.shard(job.sample()))
            job.optimizer.zero_grad(set_to_none=True)
            if place.distributed:  # DistributedDataParallel's all-reduce of the gradients runs in backward
                distributed.collective(T["total"].backward)
            else:
                T["total"].backward()
            job.optimizer.step()
            job.iteration += 1
            if after_step is not None:
                after_step()
            if job.iteration % cfg.decay_every == 0:
                job.scheduler.step()
            L = place.mean(T)
            value = L["total"]
            if not math.isfinite(value):
                raise UserError(f"the loss became {value} at iteration {job.iteration}; lower --lr")
            running = value if running is None else 0.98 * running + 0.02 * value
            job.elapsed = time.time() - t_start
            if writer and job.iteration % cfg.log_every == 0:
                writer.writerow([job.iteration, f"{job.elapsed:.2f}", f"{job.scheduler.get_last_lr()[0]:.6g}",
                                 *[f"{L[k]:.6g}" if k in L else "" for k in keys]])
            if time.time() - t_print > 10 or job.iteration == total:
                t_print = time.time()
                rate = job.iteration / max(job.elapsed, 1e-9)
                eta = (total - job.iteration) / max(rate, 1e-9)
                job.log(f"{name}: {job.iteration}/{total} ({rate:.1f} it/s, {job.elapsed / 60:.1f} min, "
                        f"eta {eta / 60:.1f} min) loss {running:.4f} {describe(L)}")
            if job.iteration % cfg.checkpoint_every == 0:
                if place.main:
                    job.save_checkpoint()
                    f.flush()
                saved = job.iteration
    except distributed.RankLost as e:
        where = job.out / "checkpoint.pt"
        last = (f"the last checkpoint, {where}, is at iteration {saved}: continue with --resume {where}, on any "
                "number of ranks" if saved else "this run wrote no checkpoint yet")
        raise UserError(f"rank {place.rank} of {place.world}: {e} (at iteration {job.iteration}); {last}") from None
    finally:
        if f:
            f.close()
    if place.main:
        job.save_checkpoint()
    return {"iterations": job.iteration, "seconds": job.elapsed}


class Trainer:
    def __init__(self, db: Database, cfg: FitConfig, out_dir: Path, log=print, place=None):
        import torch
        from . import nets, torchfk
        configure_threads(cfg.threads)
        torch.manual_seed(cfg.seed)
        self.torch = torch
        self.place = place = place or distributed.local()
        self.db, self.cfg, self.out, self.log = db, cfg, Path(out_dir), log
        if place.main:
            self.out.mkdir(parents=True, exist_ok=True)
        self.fk = torchfk.PoseFK(db.parents, place.device)
        self.x_layout = layouts.feature_layout()
        J = db.joints
        self.y_layout = layouts.pose_layout(J)
        self.q_layout = layouts.character_layout(J)
        root = np.zeros(self.y_layout.size, bool)
        for name in ROOT_SEGMENTS:
            root[self.y_layout.segment(name)] = True
        self.root_mask = place.tensor(root)
        if db.y.shape[1] != self.y_layout.size:
            raise UserError(f"the database's pose vectors have {db.y.shape[1]} values, expected "
                            f"{self.y_layout.size} for {J} joints")
        self.Y = place.tensor(db.y, torch.float32)
        self.X = place.tensor(db.x, torch.float32)
        with torch.no_grad():
            self.Q = torch.cat([self.fk.character_vector(self.Y[i:i + 8192]) for i in range(0, len(self.Y), 8192)])
        q_np = to_numpy(self.Q)  # the CPU's tensor itself, a GPU's copied
        for key, allowed in CHOICES.items():
            if getattr(cfg, key) not in allowed:
                raise UserError(f"{key.replace('_', '-')} '{getattr(cfg, key)}': expected one of {', '.join(allowed)}")
        self.norm = {
            "x_mean": db.x.mean(0).astype(np.float32),
            "x_std": matcher_scale(db.x, self.x_layout) if cfg.x_norm == "matcher" else
            group_std(db.x, layouts.groups(self.x_layout)),
            "y_mean": db.y.mean(0).astype(np.float32), "y_std": group_std(db.y, layouts.groups(self.y_layout)),
            "q_mean": column_moments(q_np)[0].astype(np.float32),
            "q_std": group_std(q_np, layouts.groups(self.q_layout)),
        }
        # The decompressor's output scale; the compressor's input keeps y_std (it divides by it).
        self.norm["out_std"] = dim_std(db.y) if cfg.output_norm == "dim" else self.norm["y_std"]
        self.starts = self.window_starts(cfg.window)
        self.compressor = nets.compressor(db.y.shape[1] + self.Q.shape[1], cfg.latent,
                                          cfg.compressor_hidden).to(place.device)
        self.decompressor = nets.decompressor(db.x.shape[1], cfg.latent, db.y.shape[1],
                                              cfg.decompressor_hidden).to(place.device)
        params = list(self.compressor.parameters()) + list(self.decompressor.parameters())
        self.optimizer, self.scheduler = optimiser(params, cfg.lr, cfg.weight_decay, cfg.lr_decay)
        self.rng = np.random.default_rng(cfg.seed)
        self.hard_p = None  # refresh_hard
        if not 0.0 <= cfg.hard_fraction < 1.0:
            raise UserError(f"--hard-fraction {cfg.hard_fraction}: expected a share in [0, 1)")
        self.iteration = 0
        self.elapsed = 0.0
        self.t_norm = {k: place.tensor(v) for k, v in self.norm.items()}
        self.fake_quant = None  # use_fake_quant
        self.weights = dict(WEIGHTS)
        self.weights["contacts"] = cfg.contact_weight
        if not cfg.fk_loss:
            for k in FK_TERMS:
                self.weights[k] = 0.0

    def window_starts(self, w: int) -> np.ndarray:
        """The first frames of the windows of `w` consecutive frames a batch may hold."""
        clip = self.db.clip_of_frame()
        if self.cfg.cross_clips:
            ok = np.arange(max(len(clip) - w + 1, 0))
        else:
            ok = np.nonzero(clip[:len(clip) - w + 1] == clip[w - 1:])[0] if len(clip) >= w else np.array([], np.int64)
        if len(ok) == 0:
            raise UserError(f"the database has no run of {w} consecutive frames inside one clip")
        return ok

    # -- checkpoints ---------------------------------------------------------------------------
    def networks(self) -> list:
        """The networks a training step changes (those DistributedDataParallel wraps)."""
        return [n for n in (self.compressor, self.decompressor) if any(p.requires_grad for p in n.parameters())]

    def state(self) -> dict:
        return {**loop_state(self),
                "compressor": self.compressor.state_dict(), "decompressor": self.decompressor.state_dict(),
                "norm": self.norm, "names": self.db.names, "parents": np.asarray(self.db.parents).tolist(),
                "qat": self.fake_quant.state if self.fake_quant else None, "hard_p": self.hard_p}

    def use_fake_quant(self, fake_quant) -> None:
        """Train through `fake_quant` (quantise.QAT): its decompress(v) in place of the float
        decompressor's forward, its latent(z) on the latents, its features (the stored x, or None)
        as X; checkpoints keep its state."""
        self.fake_quant = fake_quant
        if fake_quant.features is not None:
            self.X = fake_quant.features

    def restart(self, parameters, lr: float) -> None:
        """A new optimiser over `parameters` at `lr`, with the schedule and the iteration count
        from zero (fine-tuning a resumed fit)."""
        self.optimizer, self.scheduler = optimiser(parameters, lr, self.cfg.weight_decay, self.cfg.lr_decay)
        self.iteration, self.elapsed = 0, 0.0

    def save_checkpoint(self, path: Path | None = None) -> Path:
        return save_state(self.state(), path or self.out / "checkpoint.pt")

    def resume(self, path: Path) -> None:
        s = load_checkpoint(path)
        if s["names"] != self.db.names:
            raise UserError(f"{path}: the checkpoint was trained on another skeleton")
        for key in ("latent", "compressor_hidden", "decompressor_hidden", "window"):
            if s["config"][key] != getattr(self.cfg, key):
                raise UserError(f"{path}: the checkpoint has {key}={s['config'][key]}, "
                                f"this run {getattr(self.cfg, key)}")
        self.compressor.load_state_dict(s["compressor"])
        self.decompressor.load_state_dict(s["decompressor"])
        restore_loop_state(self, s)
        self.norm = s["norm"]
        self.norm.setdefault("out_std", self.norm["y_std"])  # checkpoints from before the option
        self.t_norm = {k: self.place.tensor(v) for k, v in self.norm.items()}
        self.hard_p = s.get("hard_p")
        if self.hard_p is None and self.cfg.hard_fraction > 0 and self.iteration >= self.cfg.hard_every:
            self.refresh_hard()  # a checkpoint from before the option

    # -- the loss ------------------------------------------------------------------------------
    def losses(self, idx: np.ndarray) -> dict:
        from . import torchfk
        torch = self.torch
        B, W = idx.shape
        flat = self.place.tensor(idx.reshape(-1))
        Yg, Qg, Xg = self.Y[flat], self.Q[flat], self.X[flat]
        Zd, Z = self.latents(B, W, Yg, Qg)
        fq = self.fake_quant
        Yt = self.decode(Xg, Zd, fq.decompress if fq else None)
        dt = self.db.fps
        L = {}

        def local(Y, name):
            return layouts.segment(Y, self.y_layout, name)
        for term, name in LOCAL_TERMS.items():
            L[term] = l1(local(Yg, name), local(Yt, name))

        def frames(v):
            return v.reshape((B, W) + v.shape[1:])

        def dvel(v):
            v = frames(v)
            return (v[:, 1:] - v[:, :-1]) * dt
        L["lvel_pos"] = l1(dvel(local(Yg, "local_position")), dvel(local(Yt, "local_position")))
        L["lvel_rot"] = l1(dvel(local(Yg, layouts.ROTATION)), dvel(local(Yt, layouts.ROTATION)))
        if self.cfg.fk_loss:
            Ql = self.q_layout
            gg = {"pos": layouts.segment(Qg, Ql, "character_position"),
                  "txy": layouts.rotations(Qg, Ql, "character_rotation_xform_xy"),
                  "vel": layouts.segment(Qg, Ql, "character_velocity"),
                  "ang": layouts.segment(Qg, Ql, "character_angular_velocity")}
            if self.cfg.fk_root == "data":  # the root's motion from the data, as the reference
                Yt = torch.where(self.root_mask, Yg, Yt)
            gt = self.fk(Yt)
            if self.cfg.rotation_loss == "full":
                g_rot, t_rot = torchfk.xform_from_xy(gg["txy"]), gt["rot"]
            else:
                g_rot, t_rot = gg["txy"], gt["rot"][..., :2]
            L["chr_pos"] = l1(gg["pos"], gt["pos"])
            L["chr_txy"] = l1(g_rot, t_rot)
            L["chr_vel"] = l1(gg["vel"], gt["vel"])
            L["chr_ang"] = l1(gg["ang"], gt["ang"])
            L["cvel_pos"] = l1(dvel(gg["pos"]), dvel(gt["pos"]))
            L["cvel_rot"] = l1(dvel(g_rot), dvel(t_rot))
        L["sreg"] = torch.mean(torch.abs(Z))
        L["lreg"] = torch.mean(torch.square(Z))
        L["vreg"] = torch.mean(torch.abs(dvel(Z)))
        L["total"] = sum(self.weights[k] * v for k, v in L.items())
        return L

    def latents(self, B: int, W: int, Yg, Qg) -> tuple:
        """(the latents the decompressor sees, those the regulariser sees) for the B windows of W
        frames of poses Yg and character-space poses Qg: the compressor's, through the fake
        quantisation of the stored z if any (keytrain.KeyedTrainer interpolates keys instead)."""
        Z = self.encode(Yg, Qg)
        return (self.fake_quant.latent(Z) if self.fake_quant else Z), Z

    def sample(self) -> np.ndarray:
        hard = int(round(self.cfg.batch * self.cfg.hard_fraction)) if self.hard_p is not None else 0
        s = self.rng.choice(self.starts, size=self.cfg.batch - hard)
        if hard:
            s = np.concatenate([s, self.rng.choice(self.starts, size=hard, p=self.hard_p)])
        return s[:, None] + np.arange(self.cfg.window)[None, :]

    def encode(self, Y, Q):
        """z of pose vectors Y and their character-space poses Q (tensors)."""
        return self.compressor(compressor_input(self.t_norm, Y, Q))

    def decode(self, X, Z, decompress=None):
        """Pose vectors of features X and latents Z (tensors), through `decompress` (default the
        float decompressor)."""
        n = self.t_norm
        net = decompress or self.decompressor
        return net(self.torch.cat([(X - n["x_mean"]) / n["x_std"], Z], dim=-1)) * n["out_std"] + n["y_mean"]

    def frame_errors(self) -> np.ndarray:
        """Per database frame, the largest character-space joint position error (m) of the
        current networks."""
        torch = self.torch
        out = []
        self.compressor.eval()
        self.decompressor.eval()
        with torch.no_grad():
            for i in range(0, len(self.Y), 8192):
                Yg, Qg, Xg = self.Y[i:i + 8192], self.Q[i:i + 8192], self.X[i:i + 8192]
                Yt = self.decode(Xg, self.encode(Yg, Qg))
                d = torch.linalg.norm(self.fk(Yt)["pos"] - layouts.segment(Qg, self.q_layout, "character_position"),
                                      dim=-1)
                out.append(to_numpy(d.max(dim=-1).values))
        self.compressor.train()
        self.decompressor.train()
        return np.concatenate(out)

    def refresh_hard(self) -> None:
        err = self.frame_errors()
        w = err[self.starts]
        for k in range(1, self.cfg.window):
            w = np.maximum(w, err[self.starts + k])
        w = np.square(w.astype(np.float64))
        self.hard_p = w / w.sum() if w.sum() > 0 else None

    # -- the loop ------------------------------------------------------------------------------
    def run(self, iterations: int | None = None) -> dict:
        self.compressor.train()
        self.decompressor.train()

        def after_step():
            if self.cfg.hard_fraction > 0 and self.iteration % self.cfg.hard_every == 0:
                self.refresh_hard()
        return train_loop(self, iterations or self.cfg.iterations, ["total", *WEIGHTS.keys()], "fit",
                          lambda L: f"fk pos {float(L.get('chr_pos', L['loc_pos'])) * 100:.2f} cm", after_step)

    def encode_all(self) -> np.ndarray:
        """z for every frame of the database."""
        self.compressor.eval()
        out = []
        with self.torch.no_grad():
            for i in range(0, len(self.Y), 8192):
                out.append(to_numpy(self.encode(self.Y[i:i + 8192], self.Q[i:i + 8192])))
        return np.concatenate(out).astype(np.float32)


def compressor_input(norm: dict, Y, Q):
    """The compressor's input: pose vectors Y and their character-space poses Q, normalised
    (tensors; norm holds y_mean, y_std, q_mean, q_std as tensors)."""
    import torch
    return torch.cat([(Y - norm["y_mean"]) / norm["y_std"], (Q - norm["q_mean"]) / norm["q_std"]], dim=-1)


def checkpoint_latents(db: Database, ck: dict, chunk: int = 8192) -> np.ndarray:
    """z of every frame of any database on the checkpoint's skeleton, by the checkpoint's compressor
    (with the normalisation it was trained with)."""
    import torch
    from . import nets, torchfk
    if ck["names"] != db.names:
        raise UserError("the fit was trained on another skeleton than the database")
    cfg = ck["config"]
    comp = nets.compressor(db.y.shape[1] + layouts.character_layout(db.joints).size, cfg["latent"],
                           cfg["compressor_hidden"])
    comp.load_state_dict(ck["compressor"])
    comp.eval()
    fk = torchfk.PoseFK(db.parents)
    norm = {k: torch.as_tensor(np.asarray(ck["norm"][k], np.float32)) for k in ("y_mean", "y_std", "q_mean", "q_std")}
    out = []
    with torch.no_grad():
        for i in range(0, db.frames, chunk):
            Y = torch.as_tensor(db.y[i:i + chunk], dtype=torch.float32)
            out.append(comp(compressor_input(norm, Y, fk.character_vector(Y))).numpy())
    return np.concatenate(out).astype(np.float32) if out else np.zeros((0, cfg["latent"]), np.float32)


def load_checkpoint(path):
    import torch
    try:
        ck = torch.load(path, map_location="cpu")  # a GPU's checkpoint loads anywhere
    except OSError as e:
        raise UserError(f"{path}: cannot read checkpoint ({e.strerror})") from None
    except Exception as e:  # torch raises many kinds (pickle, zip, runtime) for a file that is not one
        raise UserError(f"{path}: not a checkpoint of the trainer ({type(e).__name__}: "
                        f"{str(e).splitlines()[0] if str(e) else ''})") from None
    if not isinstance(ck, dict) or "iteration" not in ck:
        raise UserError(f"{path}: not a checkpoint of the trainer")
    return ck


def checkpoint_path(fit) -> Path:
    """A fit's checkpoint: FIT/checkpoint.pt for a folder, else FIT itself."""
    return Path(fit) / "checkpoint.pt" if Path(fit).is_dir() else Path(fit)


def fit_latents(db: Database, fit, log=print, any_database: bool = False) -> tuple:
    """(checkpoint, z of every database frame) of a decompressor fit (its folder or checkpoint):
    its latent.npy, or the checkpoint's compressor run over the database when there is none, or
    (any_database: export, which may compress another database than the fit's) when latent.npy
    is of another database."""
    path = checkpoint_path(fit)
    ck = load_checkpoint(path)
    if "compressor" not in ck or "decompressor" not in ck:
        raise UserError(f"{path}: not a decompressor fit's checkpoint (no compressor / decompressor)")
    if ck["names"] != db.names:
        raise UserError(f"{fit} was trained on another skeleton than the database")
    latent_path = path.parent / "latent.npy"
    if latents_match(path.parent, ck):
        z = np.load(latent_path)
        if any_database and z.shape[0] != db.frames:
            log(f"{latent_path} holds {z.shape[0]} latents, the database {db.frames} frames: computing its latents "
                "with the checkpoint's compressor")
            z = checkpoint_latents(db, ck)
    else:
        if ck.get("qat"):
            raise UserError(f"{latent_path}: missing, or from another run than {path} (iteration {ck['iteration']}); "
                            "run finetune again")
        if latent_path.exists():
            log(f"{latent_path} is from another run than {path} (iteration {ck['iteration']}, a killed or resumed "
                "fit?): computing the latents from the checkpoint's compressor")
        trainer = Trainer(db, FitConfig(**ck["config"]), path.parent, log=log)
        trainer.resume(path)
        z = trainer.encode_all()
    if z.shape[0] != db.frames:
        raise UserError(f"{latent_path} has {z.shape[0]} latents for {db.frames} frames of the database")
    return ck, z.astype(np.float32)


def latents_match(folder: Path, ck: dict) -> bool:
    """Whether FOLDER/latent.npy came from this checkpoint: fit and finetune write it, then
    fit.json with the same iteration count, once training ends; a later (resumed, killed) run's
    checkpoint has another count. A latent.npy without a fit.json (written by hand) is taken."""
    folder = Path(folder)
    if not (folder / "latent.npy").exists():
        return False
    if not (folder / "fit.json").exists():
        return True
    try:
        return json.loads((folder / "fit.json").read_text()).get("iterations") == ck["iteration"]
    except (OSError, ValueError):
        return False


def write_summary(out: Path, info: dict) -> None:
    (Path(out) / "fit.json").write_text(json.dumps(info, indent=2))
