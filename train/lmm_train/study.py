"""The study ("A study of Motion-Data Compression in Motion-Matching Systems", Wang 2022) rerun
where a user feels it: the nine Compressor x Decompressor layer combinations, forward kinematics
in the loss on and off, two narrower decompressors, and three seeds where the spread matters,
each row trained, exported (float32, int8, all-int8), evaluated in centimetres and timed by the
C++ runtime. Each row is one `fit` and three `export`s (the trainer's own verbs), run as a child
process, two at a time; a row is done when its row.json exists, so a killed study resumes at the
first unfinished row (and a killed fit at its last checkpoint)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .errors import UserError

# Layers are counted as the study counts them: with the input and the output layer, so a network
# of L layers has L - 2 hidden layers. Ours by default: Compressor 5, Decompressor 3.
WIDTH = 512
COMBINATIONS = [(c, d) for c in (5, 4, 3) for d in (3, 4, 5)]
BASE = (5, 3)
NARROW = (2, 4)  # the narrower decompressors: WIDTH / 2 and WIDTH / 4 (256 and 128)
SEEDS = (1234, 1235, 1236)
SEEDED = ("c5d3", "c3d3", "c5d3-nofk")  # the rows trained with every seed
# (iterations, lr decay 0.99 every N): the same total decay (0.99^200) as the demo's schedules.
SCHEDULES = {"default": (16000, 80), "long": (40000, 200)}
# The model variants every row exports: name -> export flags.
VARIANTS = {"f32": [], "int8": ["--compact"], "int8all": ["--compact", "--all-int8"]}
MB = 1e6  # the study's megabytes; ours are 10^6 bytes


@dataclass(frozen=True)
class Row:
    name: str
    compressor: int      # layers, the study's count
    decompressor: int
    width: int = WIDTH   # the decompressor's hidden width
    compressor_width: int = WIDTH
    fk: bool = True
    seed: int = SEEDS[0]
    group: str = "combination"  # combination, fk, narrow, seed

    def fit_args(self) -> list:
        args = ["--compressor", ",".join([str(self.compressor_width)] * (self.compressor - 2)),
                "--decompressor", ",".join([str(self.width)] * (self.decompressor - 2)), "--seed", str(self.seed)]
        return args + ([] if self.fk else ["--no-fk"])

    @property
    def base(self) -> str:
        """The name of this row without its seed (rows of one base differ by seed only)."""
        return self.name.split("-seed")[0]


def combination_name(c: int, d: int) -> str:
    return f"c{c}d{d}"


def rows(best: tuple | None = None, width: int = WIDTH) -> list:
    """Every row in the order it runs; the FK-off row of the best combination only once `best`
    (the nine's lowest float32 mean error) is known, and not at all when the best is (5, 3).
    `width`: the hidden width of every network but the narrower decompressors (tests: tiny)."""
    w = dict(width=width, compressor_width=width)
    out = [Row(combination_name(c, d), c, d, **w) for c, d in COMBINATIONS]
    out.append(Row("c5d3-nofk", *BASE, fk=False, group="fk", **w))
    out += [Row(f"c5d3-w{width // k}", *BASE, width=width // k, compressor_width=width, group="narrow")
            for k in NARROW]
    by_name = {r.name: r for r in out}
    for name in SEEDED:
        r = by_name[name]
        out += [Row(f"{name}-seed{i + 1}", r.compressor, r.decompressor, r.width, r.compressor_width, r.fk, s, "seed")
                for i, s in enumerate(SEEDS[1:], start=1)]
    if best is not None and tuple(best) != BASE:
        out.append(Row(combination_name(*best) + "-nofk", *best, fk=False, group="fk", **w))
    return out


def find_row(name: str, width: int = WIDTH) -> Row:
    for r in rows(width=width):
        if r.name == name:
            return r
    if name.endswith("-nofk"):  # the best combination's FK-off row
        for c, d in COMBINATIONS:
            if name == combination_name(c, d) + "-nofk":
                return rows((c, d), width)[-1]
    raise UserError(f"no study row '{name}' (rows: {', '.join(r.name for r in rows(width=width))}, cCdD-nofk)")


# -- one row ----------------------------------------------------------------------------------

def _verb(argv: list) -> None:
    """One of the trainer's verbs, as its command line runs it."""
    from . import cli
    args = cli.build_parser().parse_args([str(a) for a in argv])
    if args.func(args) != 0:
        raise UserError(f"{argv[0]} failed")


def final_loss(loss_csv: Path, share: float = 0.1) -> float:
    """The total training loss (the study's units: the sum of its weighted terms), averaged over
    the last `share` of the logged iterations (one batch's loss is noisy)."""
    import csv
    totals = [float(r["total"]) for r in csv.DictReader(open(loss_csv))]
    if not totals:
        raise UserError(f"{loss_csv}: no logged iterations")
    n = max(1, int(len(totals) * share))
    return float(np.mean(totals[-n:]))


def int8_bytes(net) -> int:
    """What a network's layers take with int8 weights as the runtime stores them: a byte per
    weight, a float32 scale and bias per output, and its float32 normalisation."""
    n = sum(l.weight.rows * l.weight.cols + 8 * l.weight.rows for l in net.layers)
    return n + 4 * (net.input_mean.size + net.input_std.size + net.output_mean.size + net.output_std.size)


def fidelity(summary: dict) -> dict:
    keep = ("mean_joint_error_cm", "p99_joint_error_cm", "max_joint_error_cm", "mean_rotation_error_deg",
            "foot_sliding_cm_s", "data_foot_sliding_cm_s", "end_effectors", "other_joints", "model_bytes",
            "database_bytes", "raw_bytes", "compression_ratio", "weights_dtype", "x_dtype", "z_dtype", "per_joint")
    return {k: summary[k] for k in keep if k in summary}


def run_row(database: Path, row: Row, work: Path, iterations: int, decay_every: int, log=print) -> dict:
    """Train, export and evaluate one row in WORK/NAME; returns (and writes) its row.json."""
    from . import evaluate, export, fit, lmmfile
    d = work / row.name
    done = d / "row.json"
    if done.exists():
        return json.loads(done.read_text())
    d.mkdir(parents=True, exist_ok=True)
    raw_path = ensure_raw(database, work)
    fit_dir = d / "fit"
    if not (fit_dir / "fit.json").exists():
        argv = ["fit", database, "--out", fit_dir, "--iterations", iterations, "--decay-every", decay_every,
                *row.fit_args()]
        if (fit_dir / "checkpoint.pt").exists():
            argv += ["--resume", fit_dir / "checkpoint.pt"]
        log(f"study {row.name}: fit {' '.join(str(a) for a in argv[4:])}")
        _verb(argv)
    fit_info = json.loads((fit_dir / "fit.json").read_text())
    raw = lmmfile.read(raw_path)
    result = {"row": asdict(row), "iterations": fit_info["iterations"], "fit_seconds": fit_info["seconds"],
              "decay_every": decay_every, "final_loss": final_loss(fit_dir / "loss.csv")}
    ck = fit.load_checkpoint(fit_dir / "checkpoint.pt")
    nets = export.networks_from_checkpoint(ck, ck["config"]["latent"])
    result["compressor_bytes_f32"] = nets["compressor"].parameter_bytes()
    result["compressor_bytes_int8"] = int8_bytes(nets["compressor"])
    for variant, flags in VARIANTS.items():
        out = d / variant
        if not (out / "model.lmm").exists():
            _verb(["export", database, fit_dir, "--out", out, "--no-raw", *flags])
        t = time.time()
        model = lmmfile.read(out / "model.lmm")
        result[variant] = fidelity(evaluate.summary(model, raw, sliding=True))
        result[variant]["model"] = str(out / "model.lmm")
        log(f"study {row.name}: {variant} mean {result[variant]['mean_joint_error_cm']:.3f} cm, max "
            f"{result[variant]['max_joint_error_cm']:.2f} ({time.time() - t:.0f} s to evaluate)")
    tmp = done.with_name("row.json.tmp")
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(done)
    return result


def ensure_raw(database: Path, work: Path) -> Path:
    """WORK/raw.lmm, the database's raw x, y, written once (export --raw-only)."""
    path = work / "raw.lmm"
    if not path.exists():
        _verb(["export", database, "--out", work, "--raw-only"])
    return path


# -- the whole study --------------------------------------------------------------------------

class Runner:
    """Runs jobs as child processes, `jobs` at a time, with a progress line every minute; a job is
    done when its folder holds row.json, and a failed job is reported while the others go on.
    folder(name) is a job's folder (it gets log.txt), command(name) its command line."""

    def __init__(self, folder, command, jobs: int, log, label: str = "study"):
        self.folder, self.command, self.jobs, self.log, self.label = folder, command, jobs, log, label
        self.failed = []

    def run(self, todo: list) -> None:
        todo = [n for n in todo if not (self.folder(n) / "row.json").exists()]
        running = {}
        t_print = time.time()
        t0 = time.time()
        total = len(todo)
        while todo or running:
            while todo and len(running) < self.jobs:
                name = todo.pop(0)
                self.folder(name).mkdir(parents=True, exist_ok=True)
                log_path = self.folder(name) / "log.txt"
                logf = open(log_path, "a")
                running[name] = (subprocess.Popen(self.command(name), stdout=logf, stderr=subprocess.STDOUT,
                                                  env=os.environ.copy()), logf, time.time())
                self.log(f"{self.label}: {name} started ({total - len(todo)}/{total}; log {log_path})")
            time.sleep(2)
            for name, (p, logf, t) in list(running.items()):
                if p.poll() is None:
                    continue
                logf.close()
                del running[name]
                if p.returncode == 0:
                    self.log(f"{self.label}: {name} done in {(time.time() - t) / 60:.1f} min")
                else:
                    self.failed.append(name)
                    tail = (self.folder(name) / "log.txt").read_text().splitlines()[-5:]
                    self.log(f"{self.label}: {name} failed (exit {p.returncode}):\n  " + "\n  ".join(tail))
            if running and time.time() - t_print > 60:
                t_print = time.time()
                lines = []
                for name in running:
                    tail = [ln for ln in (self.folder(name) / "log.txt").read_text().splitlines() if ln.strip()]
                    lines.append(f"{name}: {tail[-1][:110] if tail else 'starting'}")
                self.log(f"{self.label}: {(time.time() - t0) / 60:.0f} min, {len(todo)} waiting; " + "; ".join(lines))


def load_rows(work: Path, names: list) -> dict:
    out = {}
    for n in names:
        p = work / n / "row.json"
        if p.exists():
            out[n] = json.loads(p.read_text())
    return out


def best_combination(results: dict) -> tuple | None:
    names = [combination_name(c, d) for c, d in COMBINATIONS]
    if not all(n in results for n in names):
        return None
    best = min(names, key=lambda n: results[n]["f32"]["mean_joint_error_cm"])
    return int(best[1]), int(best[3])


def schedule_of(args) -> tuple:
    """(name, (iterations, decay every), the flags that give it to a child)."""
    if args.iterations:
        decay = args.decay_every or max(1, args.iterations // 200)
        return "custom", (args.iterations, decay), ["--iterations", str(args.iterations), "--decay-every", str(decay)]
    name = "long" if args.long else "default"
    return name, SCHEDULES[name], ["--long"] if args.long else []


def cmd_study(args) -> int:
    database = Path(args.database)
    if not database.exists():
        raise UserError(f"{database}: no such database (build it with: lmm_train database --demo-takes --mirror "
                        f"--out {database})")
    if args.width < max(NARROW):
        raise UserError(f"--width {args.width}: at least {max(NARROW)} (the narrowest decompressor is a "
                        f"{max(NARROW)}th of it)")
    name, schedule, flags = schedule_of(args)
    folder = name if name != "custom" else f"custom-{schedule[0]}"
    work = Path(args.work) / (folder if args.width == WIDTH else f"{folder}-w{args.width}")
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    if args.row:
        run_row(database, find_row(args.row, args.width), work, schedule[0], schedule[1], log=log)
        return 0
    work.mkdir(parents=True, exist_ok=True)
    ensure_raw(database, work)
    log(f"study: schedule '{name}' ({schedule[0]} iterations, lr x0.99 every {schedule[1]}), {args.jobs} at a time, "
        f"work in {work}")
    child = [*flags, "--width", str(args.width)]
    runner = Runner(lambda name: work / name, lambda name: [sys.executable, "-m", "lmm_train", "study", str(database),
                                                            "--work", str(work.parent), "--row", name, *child],
                    args.jobs, log)
    t = time.time()
    runner.run([r.name for r in rows(width=args.width)])
    results = load_rows(work, [r.name for r in rows(width=args.width)])
    best = best_combination(results)
    if best is not None:
        runner.run([r.name for r in rows(best, args.width)])
    all_rows = rows(best, args.width)
    results = load_rows(work, [r.name for r in all_rows])
    log(f"study: {len(results)}/{len(all_rows)} rows done ({(time.time() - t) / 60:.1f} min this run)")
    if runner.failed:
        raise UserError(f"rows failed: {', '.join(runner.failed)} (their log.txt in {work}); rerun to retry them")
    from . import study_report
    timings = None
    if args.bench:
        timings = study_report.bench(args.bench, work, all_rows, results, holden=args.holden, lmm=args.lmm, log=log,
                                     rerun=args.rebench, seconds=args.bench_time)
    study_report.write(Path(args.out), work, database, name, schedule, all_rows, results, best, timings, log=log)
    return 0


def add_verb(sub) -> None:
    import argparse
    from . import argtypes
    s = sub.add_parser("study", help="the study's layer and FK experiments, in cm, bytes and microseconds",
                       description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    s.add_argument("database", help=".npz from 'database' (./run study uses the demo's)")
    s.add_argument("--work", default="build/study", help="checkpoints and models, one folder per schedule and row")
    s.add_argument("--out", default="train/results/study", help="the table (markdown, JSON) and the figures")
    s.add_argument("--long", action="store_true",
                   help=f"the schedule for the record: {SCHEDULES['long'][0]} iterations per row (default "
                        f"{SCHEDULES['default'][0]})")
    s.add_argument("--iterations", type=argtypes.count, default=0, help="a custom schedule instead (tests)")
    s.add_argument("--decay-every", type=argtypes.count, default=0, help="with --iterations: lr decay interval "
                   "(0: iterations / 200)")
    s.add_argument("--width", type=argtypes.positive_int, default=WIDTH,
                   help="hidden width of the networks (tests: tiny); the "
                   "narrower decompressors are a half and a quarter of it")
    s.add_argument("--jobs", type=argtypes.positive_int, default=2,
                   help="rows trained at a time (one torch thread each)")
    s.add_argument("--row", help="train, export and evaluate this one row in this process, then stop")
    s.add_argument("--bench", help="lmm_bench_models: time every model (else the table has no times)")
    s.add_argument("--bench-time", type=argtypes.positive, default=0.2,
                   help="seconds per case and repetition (3 repetitions)")
    s.add_argument("--rebench", action="store_true", help="time again even where the work folder has times")
    s.add_argument("--lmm", help="the lmm tool (imports the reference decompressor for the Pareto plot)")
    s.add_argument("--holden", help="the reference implementation's decompressor.bin (Pareto plot)")
    s.set_defaults(func=cmd_study)
