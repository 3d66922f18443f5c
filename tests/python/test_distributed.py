"""--device and --distributed: CPU trainings unchanged by them, and DistributedDataParallel under
torchrun with the gloo backend, 2 processes on the loopback interface, a tiny model: the same loss
curve as one process with the same global batch, rank 0 alone writing, a killed rank ending the run
with a clear error and a usable checkpoint, a resume with another number of ranks."""
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, walk4

from lmm_train import fit, projector, stepper

ENV = {**os.environ, "PYTHONPATH": str(REPO / "train"), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
TINY = ["--batch", "16", "--latent", "8", "--compressor", "32,32", "--decompressor", "48", "--hard-every", "20",
        "--seed", "3", "--log-every", "10", "--no-plot"]
# Floats summed in another order drift apart over the steps (AdamW divides by the gradients' size):
# measured 2e-5 at iteration 60 between 1 and 2 ranks; 1e-3 leaves room, and a wrong share of the
# batch (a rank's half alone, or the whole batch on each) is off by far more at the first row.
CURVE_RTOL = 1e-3


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def trainer(*argv, ranks: int = 1, **kw) -> subprocess.Popen:
    """`lmm_train ARGV` in one process, or in `ranks` launched by torchrun (lmm_train.torchrun) with --distributed."""
    cmd = [sys.executable, "-m", "lmm_train", *map(str, argv)]
    if ranks > 1:
        cmd = [sys.executable, "-m", "lmm_train.torchrun", f"--nproc_per_node={ranks}", "--master_addr=127.0.0.1",
               f"--master_port={free_port()}", "--monitor_interval=1", *cmd[1:], "--distributed"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV, **kw)


def run(*argv, ranks: int = 1, ok: bool = True):
    p = trainer(*argv, ranks=ranks)
    out, err = p.communicate(timeout=300)
    if ok:
        assert p.returncode == 0, err[-3000:]
    return p.returncode, out, err


def curve(folder: Path) -> dict:
    rows = [line.split(",") for line in (Path(folder) / "loss.csv").read_text().splitlines()[1:]]
    return {int(r[0]): float(r[3]) for r in rows}


def weights(folder: Path) -> dict:
    ck = fit.load_checkpoint(Path(folder) / "checkpoint.pt")
    return {f"{n}.{k}": v.numpy() for n in ("compressor", "decompressor") for k, v in ck[n].items()}


@pytest.fixture(scope="module")
def db_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("dist") / "db.npz"
    walk4(600).save(path)
    return path


@pytest.fixture(scope="module")
def one(db_path):
    """One process, 60 iterations of the global batch 16."""
    out = db_path.parent / "one"
    run("fit", db_path, "--out", out, "--iterations", 60, *TINY)
    return out


def test_two_ranks_follow_the_curve_of_one_process(db_path, one):
    out = db_path.parent / "two"
    _, _, err = run("fit", db_path, "--out", out, "--iterations", 60, *TINY, ranks=2)
    a, b = curve(one), curve(out)
    assert list(a) == list(b) == [10, 20, 30, 40, 50, 60]
    np.testing.assert_allclose([b[k] for k in b], [a[k] for k in a], rtol=CURVE_RTOL)
    wa, wb = weights(one), weights(out)
    for k in wa:
        np.testing.assert_allclose(wb[k], wa[k], rtol=0, atol=1e-3, err_msg=k)
    # Rank 0 alone writes: its files, no second copy, no temporary left, one progress log.
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.pt", "fit.json", "latent.npy", "loss.csv"]
    assert err.count("fit: 60 iterations in") == 1


def test_resume_with_another_number_of_ranks(db_path, one, tmp_path):
    """30 iterations on 2 ranks then 30 on 1, and 30 on 1 then 30 on 2: each the curve of one run of 60."""
    for first, then in ((2, 1), (1, 2)):
        out = tmp_path / f"{first}-{then}"
        run("fit", db_path, "--out", out, "--iterations", 30, *TINY, ranks=first)
        _, _, err = run("fit", db_path, "--out", out, "--iterations", 60, *TINY, "--resume", out / "checkpoint.pt",
                        ranks=then)
        assert "resumed at iteration 30" in err
        a, b = curve(one), curve(out)
        assert list(b) == list(a)
        np.testing.assert_allclose([b[k] for k in b], [a[k] for k in a], rtol=CURVE_RTOL, err_msg=f"{first}-{then}")


def rank_pid(launcher: subprocess.Popen, rank: int, timeout: float = 60):
    """The process id of the worker of `rank` under a torchrun launcher (by its RANK variable)."""
    end = time.time() + timeout
    while time.time() < end:
        for proc in Path("/proc").iterdir():
            try:
                if not proc.name.isdigit() or int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1]) \
                        != launcher.pid:
                    continue
                env = (proc / "environ").read_bytes().split(b"\0")
            except (OSError, ValueError, IndexError):
                continue
            if f"RANK={rank}".encode() in env:
                return int(proc.name)
        time.sleep(0.2)
    raise AssertionError(f"no worker of rank {rank} under {launcher.pid}")


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="finds the ranks' processes in /proc")
def test_a_killed_rank_ends_the_run_with_a_clear_error_and_a_usable_checkpoint(db_path, tmp_path):
    out = tmp_path / "killed"
    p = trainer("fit", db_path, "--out", out, "--iterations", 100000, "--checkpoint-every", 20, *TINY, ranks=2)
    try:
        victim = rank_pid(p, 1)
        end = time.time() + 120
        while not (out / "checkpoint.pt").exists() and time.time() < end and p.poll() is None:
            time.sleep(0.2)
        assert (out / "checkpoint.pt").exists(), "no checkpoint within 2 minutes"
        os.kill(victim, signal.SIGKILL)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode != 0
    line = next((l for l in err.splitlines() if l.startswith("lmm_train fit: error: rank 0 of 2")), None)
    assert line is not None, err[-3000:]
    assert f"the last checkpoint, {out / 'checkpoint.pt'}, is at iteration" in line and "--resume" in line
    assert "Traceback" not in err  # the launcher's table of the failed rank, not its traceback
    saved = fit.load_checkpoint(out / "checkpoint.pt")["iteration"]
    assert saved > 0 and saved % 20 == 0 and f"is at iteration {saved}:" in line
    _, _, err = run("fit", db_path, "--out", out, "--iterations", saved + 10, *TINY, "--resume", out / "checkpoint.pt")
    assert f"resumed at iteration {saved}" in err
    assert fit.load_checkpoint(out / "checkpoint.pt")["iteration"] == saved + 10


def test_distributed_refusals(db_path, tmp_path):
    code, _, err = run("fit", db_path, "--out", tmp_path / "a", "--distributed", ok=False)
    assert code == 1 and "--distributed: launch with torchrun" in err
    code, _, err = run("fit", db_path, "--out", tmp_path / "b", "--iterations", 5, *TINY, "--batch", "15", ranks=2,
                       ok=False)
    assert code != 0 and "--batch 15 is not a multiple of the 2 ranks" in err
    p = subprocess.run([sys.executable, "-m", "lmm_train.torchrun", "--nproc_per_node=2", "--master_addr=127.0.0.1",
                        f"--master_port={free_port()}", "-m", "lmm_train", "fit", str(db_path), "--out",
                        str(tmp_path / "c")], capture_output=True, text=True, env=ENV, timeout=300)
    assert p.returncode != 0 and "without --distributed" in p.stderr


@pytest.mark.parametrize("verb", ["fit-stepper", "fit-projector"])
def test_the_other_networks_train_on_two_ranks_as_on_one(db_path, one, verb):
    argv = [verb, db_path, one, "--iterations", 30, "--batch", 8, "--hidden", 32, "--log-every", 10, "--no-plot"]
    run(*argv, "--out", db_path.parent / f"{verb}-1")
    run(*argv, "--out", db_path.parent / f"{verb}-2", ranks=2)
    a, b = curve(db_path.parent / f"{verb}-1"), curve(db_path.parent / f"{verb}-2")
    assert list(a) == list(b) == [10, 20, 30]
    np.testing.assert_allclose(list(b.values()), list(a.values()), rtol=CURVE_RTOL)


def test_device_cuda_without_a_gpu_is_a_clear_error(db_path, tmp_path):
    import torch
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    code, _, err = run("fit", db_path, "--out", tmp_path / "g", "--device", "cuda", ok=False)
    assert code == 1 and "--device cuda:" in err and "--device cpu" in err


def fingerprint(modules: dict) -> dict:
    out = {}
    for name, m in modules.items():
        for k, v in m.state_dict().items():
            a = v.detach().cpu().numpy().astype(np.float64)
            out[f"{name}.{k}"] = [float(a.sum()), float(np.abs(a).sum()), float(a.reshape(-1)[0])]
    return out


def losses(folder: Path) -> list:
    return list(curve(folder).values())


def test_cpu_trainings_are_those_of_before_the_device_option(tmp_path):
    """The same seed gives the same networks as the trainer before --device and --distributed
    (data/cpu_reference.json, made by commit d4fa02f): the CPU path is unchanged."""
    ref = json.loads((Path(__file__).parent / "data" / "cpu_reference.json").read_text())
    db = walk4(400)
    tiny = dict(latent=8, compressor_hidden=[32, 32], decompressor_hidden=[48], batch=16, log_every=10,
                checkpoint_every=1000, hard_every=20)
    t = fit.Trainer(db, fit.FitConfig(iterations=60, seed=7, **tiny), tmp_path / "fit", log=lambda m: None)
    t.run()
    got = {"fit": (losses(tmp_path / "fit"), fingerprint({"compressor": t.compressor, "decompressor": t.decompressor}))}
    z = t.encode_all()
    small = dict(iterations=40, batch=8, hidden=[32], seed=7, log_every=10, checkpoint_every=1000)
    s = stepper.StepperTrainer(db, z, stepper.StepperConfig(window=6, **small), tmp_path / "st", log=lambda m: None)
    s.run()
    got["stepper"] = (losses(tmp_path / "st"), fingerprint({"net": s.net}))
    p = projector.ProjectorTrainer(db, z, projector.ProjectorConfig(**small), tmp_path / "pr", log=lambda m: None)
    p.run()
    got["projector"] = (losses(tmp_path / "pr"), fingerprint({"net": p.net}))
    for name, (loss, params) in got.items():
        np.testing.assert_allclose(loss, ref[name]["loss"], rtol=1e-5, err_msg=name)
        assert set(params) == set(ref[name]["params"])
        for k, v in params.items():
            np.testing.assert_allclose(v, ref[name]["params"][k], rtol=1e-5, atol=1e-6, err_msg=f"{name} {k}")


def test_each_rank_takes_its_own_share_of_the_batch():
    import torch
    from lmm_train import distributed
    from lmm_train.errors import UserError
    batch = np.arange(24).reshape(12, 2)
    shares = [distributed.Placement(torch.device("cpu"), rank=r, world=3, distributed=True).shard((batch, batch[:, 0]))
              for r in range(3)]
    np.testing.assert_array_equal(np.concatenate([s[0] for s in shares]), batch)
    np.testing.assert_array_equal(shares[2][1], batch[8:, 0])
    assert all(len(s[0]) == 4 for s in shares)
    assert distributed.local().shard(batch) is batch
    with pytest.raises(UserError, match="not a multiple of the 3 ranks"):
        distributed.Placement(torch.device("cpu"), world=3, distributed=True).check_batch(16)
