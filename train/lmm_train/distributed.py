"""Where a training runs: its torch device (--device auto|cpu|cuda) and, launched by torchrun
with --distributed, its rank in a PyTorch DistributedDataParallel group.

The data-parallel rule of every training loop: each rank holds the whole database and draws the
same global batch from the same generator state, then trains on its own 1/N share of the
batch's windows; DDP averages the gradients, so every step is the one-process step of the same
global batch (up to the order of float sums), the generator state in a checkpoint is the same on
every rank, and a run resumes with any number of ranks. Rank 0 alone writes checkpoints, logs
and plots."""
from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from datetime import timedelta

import numpy as np

from .errors import UserError

DEVICES = ("auto", "cpu", "cuda")
# The variables torchrun sets for each worker (torch.distributed.run, "env://" initialisation).
TORCHRUN_ENV = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")
# How long a rank waits in a collective for the others before it gives up: a rank that dies
# closes its sockets and the others fail at once; this bounds a rank that hangs instead.
TIMEOUT = timedelta(minutes=10)


class RankLost(UserError):
    """A collective failed or the launcher stopped this rank: another rank died."""


@dataclass
class Placement:
    """The device of a training and its place in the process group (rank 0 of 1 alone)."""
    device: object  # torch.device
    rank: int = 0
    world: int = 1
    distributed: bool = False

    @property
    def main(self) -> bool:
        """Whether this process writes the files (checkpoints, loss.csv, plots, summaries)."""
        return self.rank == 0

    def describe(self) -> str:
        """The device in words, with the process group's backend: "cuda:0 (nccl)", "cpu (gloo)", "cpu"."""
        if not self.distributed:
            return str(self.device)
        import torch.distributed as dist
        return f"{self.device} ({dist.get_backend()})"

    def tensor(self, value, dtype=None):
        """`value` (an array or tensor) as a tensor on this placement's device."""
        import torch
        return torch.as_tensor(value, dtype=dtype, device=self.device)

    def shard(self, batch):
        """This rank's share of a global batch: an array's rows (axis 0), or each array's of a tuple."""
        if not self.distributed:
            return batch
        if isinstance(batch, tuple):
            return tuple(self.shard(b) for b in batch)
        n = len(batch) // self.world
        return batch[self.rank * n:(self.rank + 1) * n]

    def check_batch(self, batch: int) -> None:
        if batch % self.world:
            raise UserError(f"--batch {batch} is not a multiple of the {self.world} ranks (each rank trains on an "
                            "equal share of every batch)")

    def mean(self, values: dict) -> dict:
        """The global batch's losses: each rank's (the means over its share) averaged over the ranks,
        as floats (one all-reduce of a short vector)."""
        import torch
        keys = list(values)
        v = torch.stack([values[k].detach().float() for k in keys])  # one copy from the device, not one per key
        if self.distributed:
            import torch.distributed as dist
            collective(dist.all_reduce, v)
            v = v / self.world
        return dict(zip(keys, v.cpu().tolist()))

    def wrap(self, job, networks: list):
        """The loss of `job` as a function of a batch share: job.losses itself on one process, or
        through DistributedDataParallel over `networks` (those with trainable parameters), which
        averages their gradients over the ranks in backward."""
        if not self.distributed:
            return job.losses
        import torch
        from torch.nn.parallel import DistributedDataParallel

        class Losses(torch.nn.Module):
            def __init__(self):
                super().__init__()
                self.nets = torch.nn.ModuleList(networks)

            def forward(self, batch):
                return job.losses(batch)
        ids = [self.device.index] if self.device.type == "cuda" else None
        return DistributedDataParallel(Losses(), device_ids=ids, output_device=ids[0] if ids else None)


def collective(fn, *args):
    """A torch.distributed collective; its failure (another rank died) raised as RankLost."""
    try:
        return fn(*args)
    except RuntimeError as e:
        raise RankLost(first_line(e)) from None


def first_line(e: BaseException) -> str:
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0] if text else ''}"


def device(name: str):
    """The torch device of --device NAME (auto: the first CUDA device when PyTorch sees one)."""
    import torch
    if name not in DEVICES:
        raise UserError(f"--device {name}: expected one of {', '.join(DEVICES)}")
    if name == "cpu" or (name == "auto" and not torch.cuda.is_available()):
        return torch.device("cpu")
    if not torch.cuda.is_available():
        why = ("this PyTorch is built without CUDA (Debian's python3-torch is CPU-only: install a CUDA build of "
               "PyTorch)" if torch.version.cuda is None else "PyTorch sees no CUDA device")
        raise UserError(f"--device cuda: {why}; or give --device cpu")
    return torch.device("cuda")


def local() -> Placement:
    """One process on the CPU: the placement of a trainer built without one (the library's default)."""
    import torch
    return Placement(torch.device("cpu"))


def setup(device_name: str = "auto", distributed: bool = False) -> Placement:
    """The placement of this process: its device, and under torchrun with `distributed` its rank in
    a new process group (NCCL on CUDA, gloo on the CPU)."""
    world = int(os.environ.get("WORLD_SIZE", "1") or 1)
    if not distributed:
        if world > 1:
            raise UserError(f"launched by torchrun with {world} processes but without --distributed: every process "
                            "would train alone and write the same files (give --distributed)")
        return Placement(device(device_name))
    missing = [k for k in TORCHRUN_ENV if k not in os.environ]
    if missing:
        raise UserError(f"--distributed: launch with torchrun (the variables {', '.join(missing)} are not set), "
                        "e.g. torchrun --nproc_per_node=2 -m lmm_train fit ... --distributed")
    import torch
    import torch.distributed as dist
    rank, local = int(os.environ["RANK"]), int(os.environ["LOCAL_RANK"])
    dev = device(device_name)
    if dev.type == "cuda":
        if local >= torch.cuda.device_count():
            raise UserError(f"rank {rank}: local rank {local}, but this machine has {torch.cuda.device_count()} "
                            "CUDA devices (give torchrun --nproc_per_node at most that)")
        dev = torch.device("cuda", local)
        torch.cuda.set_device(dev)
    backend = "nccl" if dev.type == "cuda" else "gloo"
    try:
        dist.init_process_group(backend, timeout=TIMEOUT)
    except (RuntimeError, ValueError) as e:
        raise UserError(f"rank {rank}: cannot join the process group ({backend}, "
                        f"{os.environ['MASTER_ADDR']}:{os.environ['MASTER_PORT']}): {first_line(e)}") from None

    # torchrun stops the other workers with SIGTERM when one fails: raised here as RankLost, so
    # that each says so instead of dying without a word.
    def stopped(signum, frame):
        raise RankLost(f"stopped by the launcher ({signal.Signals(signum).name}): another rank failed")
    signal.signal(signal.SIGTERM, stopped)
    return Placement(dev, rank=rank, world=dist.get_world_size(), distributed=True)


def finish(place: Placement) -> None:
    """Leaves the process group (after the last collective)."""
    if place.distributed:
        import torch.distributed as dist
        if dist.is_initialized():
            dist.destroy_process_group()


def as_cpu(obj):
    """A checkpoint's state with every tensor on the CPU (a GPU's checkpoint loads anywhere)."""
    import torch
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: as_cpu(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(as_cpu(v) for v in obj)
    return obj


def to_numpy(t) -> np.ndarray:
    """A tensor's values as a numpy array, wherever it lives."""
    return t.detach().cpu().numpy()
