"""The rate-distortion curve against ACL: bytes per frame of pose data (stored latents plus the
decompressor amortised over the frames it serves) against mean / p99 / max joint error, for the
ways lmm can store a database's latents, on the four LaFAN1 takes ACL was measured on and on the
whole demo database, beside ACL's seven points (../shared/ANCHORS.md) and the time per pose.

The schemes (each a line of the curve):
  z per frame       the compressor's latent of every frame, int8 or int4 (export --compact);
  keys              latents at key frames, interpolated, bits per dimension by importance, from
                    the float fit as it is (export --key-stride --key-bits);
  keys, fine-tuned  the compressor and int8 decompressor fine-tuned on interpolated, quantised
                    keys (finetune-keys), exported at their keys;
  ... + refined     and the stored keys optimised against the exported decompressor
                    (export --refine-keys);
  ..., max 4 cm     and the poses of the frames still further than 4 cm off corrected
                    (export --max-error 4), so that no frame is;
  keys placed adaptively   where the latent strays from the line between keys (export
                    --adaptive-keys), instead of every k frames.
Every model is exported by the trainer's own verbs and measured by the C++ runtime (`lmm
compare`, `lmm_bench_models`), each step a child process, two at a time; a step is done when its
row.json exists, so a killed run resumes where it stopped."""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import UserError
from .study import _verb

# ACL 2.1.99 (variable bit rate, qvvf error metric, shell distance 3 cm, root excluded) on the four
# takes, measured on this machine kind on 2026-12-14 with our error metric (../shared/ANCHORS.md):
# (precision, bytes per frame, mean, p99, max joint error cm, ns per pose or None).
ACL = (("0.01 cm", 95.7, 0.003, 0.008, 0.043, 387), ("0.1 cm", 45.2, 0.028, 0.073, 0.138, 388),
       ("0.5 cm", 33.4, 0.125, 0.360, 0.566, 382), ("1 cm", 28.4, 0.248, 0.725, 1.113, 386),
       ("2 cm", 23.5, 0.382, 1.219, 2.017, 369), ("4 cm", 17.5, 0.866, 2.569, 4.532, 375),
       ("8 cm", 13.8, 1.618, 5.026, 8.811, None))
# The targets: (bytes per frame at most, mean cm at most, max cm at most or None).
TARGETS = ((17.0, 0.87, 5.0), (10.0, 1.5, None))
DATASETS = {"acl4": "ACL's four LaFAN1 takes (60 Hz, not mirrored)", "demo": "the demo database (9 takes, mirrored)"}
BASE_SCHEDULE = (40000, 200)   # the demo's fit: iterations, lr decay 0.99 every N
REFINE_STEPS = 30
BOUND = 4.0  # cm: the bounded variants correct every frame whose worst joint is further off
ADAPTIVE = (1.5, 3.0)  # cm: the adaptive variants' tolerances (export --adaptive-keys)


@dataclass(frozen=True)
class Tune:
    """A finetune-keys run of the base fit."""
    name: str
    stride: int
    bits: int
    interpolation: str = "linear"
    all_int8: bool = False

    def args(self) -> list:
        return (["--stride", self.stride, "--bits", self.bits, "--interpolation", self.interpolation]
                + (["--all-int8"] if self.all_int8 else []))


TUNES = (Tune("k2-b128", 2, 128), Tune("k4-b192", 4, 192), Tune("k4-b128", 4, 128), Tune("k8-b192", 8, 192),
         Tune("k4-b192-hermite", 4, 192, "hermite"), Tune("k4-b128-all", 4, 128, all_int8=True),
         Tune("k8-b128-all", 8, 128, all_int8=True))


@dataclass(frozen=True)
class Variant:
    """One exported model: a point of a scheme's line."""
    name: str
    scheme: str
    fit: str           # "base" or a Tune's name
    flags: tuple
    datasets: tuple = tuple(DATASETS)

    def describe(self, tunes: dict) -> dict:
        """stride, bits per key, interpolation, weights and refinement steps, for the table."""
        f = list(self.flags)

        def value(flag, default=None):
            return f[f.index(flag) + 1] if flag in f else default
        t = tunes.get(self.fit)
        stride = int(value("--key-stride", t.stride if t else 0))
        return {"stride": stride, "bits_per_key": int(value("--key-bits", t.bits if t else 0)) if stride else None,
                "interpolation": value("--interpolation", t.interpolation if t else "linear") if stride else None,
                "weights": "all int8" if "--all-int8" in f or (t and t.all_int8) else "int8, layer 1 float32",
                "refine_steps": int(value("--refine-keys", 0)),
                "adaptive_tolerance_cm": float(value("--adaptive-keys")) if "--adaptive-keys" in f else None,
                "max_error_bound_cm": float(value("--max-error")) if "--max-error" in f else None,
                "z": value("--z-dtype", "i8") if not stride else "keys"}


def variants() -> list:
    out = [Variant("z-i8", "z per frame", "base", ("--compact",)),
           Variant("z-i4", "z per frame", "base", ("--int8", "--x-dtype", "i8", "--z-dtype", "i4"))]
    for stride, bits in ((2, 128), (4, 192), (4, 128), (8, 192), (8, 128)):
        out.append(Variant(f"base-k{stride}-b{bits}", "keys", "base",
                           ("--int8", "--x-dtype", "i8", "--key-stride", str(stride), "--key-bits", str(bits))))
    refine = ("--refine-keys", str(REFINE_STEPS))
    out.append(Variant("base-k4-b192-refined", "keys, refined", "base",
                       ("--int8", "--x-dtype", "i8", "--key-stride", "4", "--key-bits", "192", *refine)))
    # Fewer keys with more bits each, and all-int8 weights, refined: on ACL's takes only.
    for stride, bits, all_int8 in ((8, 192, False), (8, 256, False), (4, 192, True), (8, 192, True)):
        weights = ("--all-int8",) if all_int8 else ()
        out.append(Variant(f"base{'-all' if all_int8 else ''}-k{stride}-b{bits}-refined",
                           "keys, refined" + (" (all int8)" if all_int8 else ""), "base",
                           ("--int8", *weights, "--x-dtype", "i8", "--key-stride", str(stride), "--key-bits",
                            str(bits), *refine), datasets=("acl4",)))
    for t in TUNES:
        scheme = ("keys, fine-tuned" + (" (all int8)" if t.all_int8 else "")
                  + (", hermite" if t.interpolation == "hermite" else ""))
        out.append(Variant(f"ft-{t.name}", scheme, t.name, ()))
        out.append(Variant(f"ft-{t.name}-refined", scheme + ", refined", t.name, refine))
        out.append(Variant(f"ft-{t.name}-refined-max{BOUND:g}", scheme + f", refined, max {BOUND:g} cm", t.name,
                           (*refine, "--max-error", str(BOUND)), datasets=("acl4",)))
    for tol in ADAPTIVE:
        out.append(Variant(f"ft-k4-b192-adaptive{tol:g}-refined", "keys placed adaptively, fine-tuned, refined",
                           "k4-b192", ("--adaptive-keys", str(tol), *refine)))
    return out


def selected(patterns: list) -> list:
    """The variants whose names match any of the shell-style patterns (all without patterns)."""
    import fnmatch
    out = [v for v in variants() if not patterns or any(fnmatch.fnmatchcase(v.name, p) for p in patterns)]
    if not out:
        raise UserError(f"--only {' '.join(patterns)}: no variant matches (variants: "
                        f"{', '.join(v.name for v in variants())})")
    return out


def find(name: str) -> Variant:
    for v in variants():
        if v.name == name:
            return v
    raise UserError(f"no rate-distortion variant '{name}' (variants: {', '.join(v.name for v in variants())})")


# -- the steps --------------------------------------------------------------------------------

def fit_folder(work: Path, fit: str, base: Path) -> Path:
    return base if fit == "base" else work / "tunes" / fit


def run_tune(database: Path, base: Path, work: Path, tune: Tune, iterations: int) -> None:
    """finetune-keys of the base fit into WORK/tunes/NAME (row.json once done)."""
    out = work / "tunes" / tune.name
    if (out / "row.json").exists():
        return
    if not (out / "fit.json").exists():
        _verb(["finetune-keys", database, base, "--out", out, "--iterations", iterations, *tune.args()])
    _write_json(out / "row.json", {"tune": tune.name, **json.loads((out / "fit.json").read_text())})


def run_export(dataset: str, database: Path, raw: Path, base: Path, work: Path, variant: Variant, lmm: str) -> dict:
    """Export one variant for one data set into WORK/DATASET/NAME and measure it with `lmm compare`."""
    out = work / dataset / variant.name
    if (out / "row.json").exists():
        return json.loads((out / "row.json").read_text())
    if not (out / "model.lmm").exists():
        _verb(["export", database, fit_folder(work, variant.fit, base), "--out", out, "--no-raw", *variant.flags])
    r = subprocess.run([lmm, "compare", str(out / "model.lmm"), str(raw), "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        raise UserError(f"lmm compare {out / 'model.lmm'}: {r.stderr.strip()}")
    c = json.loads(r.stdout)
    tunes = {t.name: t for t in TUNES}
    frames = c["frames"]
    row = {"dataset": dataset, "variant": variant.name, "scheme": variant.scheme, **variant.describe(tunes),
           "frames": frames,
           "pose_bytes_per_frame": (c["model_bytes"] + c["latent_bytes"] + c["correction_bytes"]) / frames,
           "x_bytes_per_frame": (c["database_bytes"] - c["latent_bytes"] - c["correction_bytes"]) / frames,
           "latent_bytes_per_frame": c["latent_bytes"] / frames, "network_bytes": c["model_bytes"],
           "correction_bytes_per_frame": c["correction_bytes"] / frames, "corrected_frames": c["corrected_frames"],
           "mean_joint_error_cm": c["mean_joint_error_cm"], "p99_joint_error_cm": c["p99_joint_error_cm"],
           "max_joint_error_cm": c["max_joint_error_cm"], "model": str(out / "model.lmm")}
    if variant.describe(tunes)["stride"]:
        row["entropy_coding"] = entropy_baseline(out / "model.lmm")
    _write_json(out / "row.json", row)
    return row


def entropy_baseline(model: Path) -> dict:
    """What entropy coding would take off the stored keys, measured, not used: zstd -19 of the packed
    values and of the key-to-key differences (one byte per value), and the order-0 entropy of those
    differences per dimension (what a static range coder would approach). Neither can decode one
    frame without decoding its clip, so the runtime keeps the fixed-width fields."""
    import numpy as np
    from . import keys, lmmfile
    m = lmmfile.read(model)
    k, db = m.database.z_keys, m.database
    kf = keys.key_positions(k, db.clips, db.frames)
    q = keys.unpack(k.data, k.bits, len(kf))
    starts = np.isin(kf, [c[1] for c in db.clips])
    delta = np.where(starts[:, None], q, q - np.vstack([q[:1], q[:-1]]))
    bits = 0.0
    for d in range(q.shape[1]):
        _, counts = np.unique(delta[:, d], return_counts=True)
        p = counts / counts.sum()
        bits += float(-(p * np.log2(p)).sum()) * len(q)
    return {"packed_bytes": int(k.data.size), "zstd19_packed_bytes": _zstd(k.data.tobytes()),
            "zstd19_delta_bytes": _zstd((delta & 0xFF).astype(np.uint8).tobytes()),
            "order0_delta_bytes": int(round(bits / 8))}


def _zstd(data: bytes) -> int | None:
    try:
        r = subprocess.run(["zstd", "-19", "-c", "-q"], input=data, capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return len(r.stdout)


def _write_json(path: Path, value) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=1) + "\n")
    tmp.replace(path)


# -- the whole run ----------------------------------------------------------------------------

def prepare(args, work: Path, log) -> dict:
    """The data sets' databases and raw files, and the base fit (trained unless --fit names one)."""
    from . import data
    sets = {"demo": Path(args.database)}
    if not sets["demo"].exists():
        raise UserError(f"{sets['demo']}: no such database (./run rate-distortion builds the demo's)")
    acl = work / "acl4.npz"
    if not acl.exists():
        _verb(["database", *data.demo_files(args.data, data.ACL_TAKES), "--out", acl,
               *(["--max-frames", args.max_frames] if args.max_frames else [])])
    sets["acl4"] = acl
    raws = {}
    for name, db in sets.items():
        raws[name] = work / name / "raw.lmm"
        if not raws[name].exists():
            _verb(["export", db, "--raw-only", "--out", work / name])
    base = Path(args.fit) if args.fit else work / "base"
    if not args.fit and not (base / "fit.json").exists():
        log(f"rate-distortion: training the base fit ({BASE_SCHEDULE[0]} iterations) in {base}")
        argv = ["fit", sets["demo"], "--out", base, "--iterations", BASE_SCHEDULE[0], "--decay-every",
                BASE_SCHEDULE[1]]
        if (base / "checkpoint.pt").exists():
            argv += ["--resume", base / "checkpoint.pt"]
        _verb(argv)
    return {"sets": sets, "raws": raws, "base": base}


def cmd_rate_distortion(args) -> int:
    from .study import Runner
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    p = prepare(args, work, log)
    tunes = {t.name: t for t in TUNES}
    if args.step:
        kind, _, rest = args.step.partition(":")
        if kind == "tune":
            run_tune(p["sets"]["demo"], p["base"], work, tunes[rest], args.iterations)
        else:
            dataset, _, name = rest.partition(":")
            run_export(dataset, p["sets"][dataset], p["raws"][dataset], p["base"], work, find(name), args.lmm)
        return 0
    child = [sys.executable, "-m", "lmm_train", "rate-distortion", args.database, "--work", str(work), "--lmm",
             args.lmm, "--iterations", str(args.iterations)] + (["--fit", args.fit] if args.fit else []) + \
        (["--data", args.data] if args.data else [])
    chosen = selected(args.only)

    def folder(step):
        kind, _, rest = step.partition(":")
        return work / "tunes" / rest if kind == "tune" else work / Path(*rest.split(":"))
    runner = Runner(folder, lambda step: [*child, "--step", step], args.jobs, log, label="rate-distortion")
    runner.run([f"tune:{t}" for t in tunes if any(v.fit == t for v in chosen)])
    chosen = [v for v in chosen if f"tune:{v.fit}" not in runner.failed]  # a failed tune's are not exported
    runner.run([f"export:{d}:{v.name}" for d in DATASETS for v in chosen if d in v.datasets])
    if runner.failed:
        raise UserError(f"steps failed: {', '.join(runner.failed)} (their log.txt in {work}); rerun to retry them")
    rows = [json.loads((work / d / v.name / "row.json").read_text()) for d in DATASETS for v in chosen
            if d in v.datasets]
    times = None
    if args.bench:
        times = bench(args.bench, work, chosen, p["raws"]["demo"], args.bench_time, args.rebench, log)
    from . import ratedist_report
    ratedist_report.write(Path(args.out), rows, times, p, args, log)
    return 0


def bench(binary: str, work: Path, chosen: list, raw: Path, seconds: float, rerun: bool, log) -> dict:
    """Every model timed in one lmm_bench_models run (single pose, batch 256, the latent alone),
    medians of 3 repetitions, labelled DATASET.VARIANT; kept in WORK/bench.json."""
    from .study_report import parse_bench
    out = work / "bench.json"
    labels = {f"{d}.{v.name}" for d in DATASETS for v in chosen if d in v.datasets}
    if not rerun and out.exists() and not labels <= set(parse_bench(json.loads(out.read_text()))["times"]):
        rerun = True  # other variants than the cached run's
    if rerun or not out.exists():
        models = [f"{d}.{v.name}={work / d / v.name / 'model.lmm'}" for d in DATASETS for v in chosen
                  if d in v.datasets]
        log(f"rate-distortion: timing {len(models)} models")
        subprocess.run([binary, "--raw", str(raw), *models, f"--benchmark_min_time={seconds}",
                        "--benchmark_repetitions=3", "--benchmark_report_aggregates_only=true",
                        f"--benchmark_out={out}", "--benchmark_out_format=json"], check=True,
                       stdout=subprocess.DEVNULL)
    return parse_bench(json.loads(out.read_text()))


def add_verb(sub) -> None:
    import argparse
    from . import argtypes
    s = sub.add_parser("rate-distortion", help="bytes per frame against joint error, beside ACL",
                       description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    s.add_argument("database", help="the demo's .npz (./run rate-distortion builds it)")
    s.add_argument("--work", default="build/rate-distortion", help="fits, models and measurements")
    s.add_argument("--out", default="bench/results", help="rate_distortion.{md,json,png}")
    s.add_argument("--fit", help="the base float fit's folder (default: train one in WORK/base, the demo's schedule)")
    s.add_argument("--data", help="data folder (default $LMM_DATA or ../shared/mocap)")
    s.add_argument("--iterations", type=argtypes.positive_int, default=10000, help="finetune-keys iterations")
    s.add_argument("--jobs", type=argtypes.positive_int, default=2, help="steps at a time (one torch thread each)")
    s.add_argument("--lmm", required=True, help="the lmm tool (lmm compare measures every model)")
    s.add_argument("--bench", help="lmm_bench_models: time every model (else the table has no times)")
    s.add_argument("--bench-time", type=argtypes.positive, default=0.2, help="seconds per case and repetition")
    s.add_argument("--rebench", action="store_true", help="time again even where the work folder has times")
    s.add_argument("--only", action="append", default=[], metavar="PATTERN",
                   help="the variants whose names match (shell-style, repeatable; default all)")
    s.add_argument("--max-frames", type=argtypes.positive_int, help="read at most this many frames of each of ACL's "
                   "takes (tests)")
    s.add_argument("--step", help="run one step in this process (tune:NAME or export:DATASET:VARIANT), then stop")
    s.set_defaults(func=cmd_rate_distortion)
