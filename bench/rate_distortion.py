#!/usr/bin/env python3
"""The rate-distortion table of the int8 work: every combination of weights (float32, int8
post-training, int8 quantisation-aware) and database storage (float32, float16, int8), with
bytes, the study's compression ratio, joint error (measured by the C++ runtime, `lmm compare`)
and time per pose (single and batch 256, `lmm_bench`, all in one benchmark run); and the
latent study (latent size x z storage) for the compression target.

    rate_distortion.py --db db.npz --raw raw.lmm --float FIT --qat FIT --qat-all-int8 FIT
                       [--latent N=FIT:QATFIT ...]
                       --lmm build/tools/lmm --bench build/bench/lmm_bench --out bench/results

int8 rows come in two kinds: the first layer kept float32 (export's default) and all layers int8
(--all-int8; QAT fits are made one way or the other by `finetune [--all-int8]`).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

TRAIN = Path(__file__).resolve().parents[1] / "train"


def sh(cmd, **kw):
    print("+", " ".join(map(str, cmd)), file=sys.stderr, flush=True)
    return subprocess.run([str(c) for c in cmd], check=True, **kw)


def export(args, fit, out: Path, int8: bool, x: str, z: str, extra=()) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    if not (out / "model.lmm").exists():
        cmd = [sys.executable, "-m", "lmm_train", "export", args.db, fit, "--out", out, "--no-raw",
               "--x-dtype", x, "--z-dtype", z, *extra]
        if int8:
            cmd.append("--int8")
        sh(cmd, cwd=TRAIN)
    return out / "model.lmm"


def compare(args, model: Path) -> dict:
    r = sh([args.lmm, "compare", model, args.raw, "--json"], capture_output=True, text=True)
    return json.loads(r.stdout)


def timings(args, rows: list, work: Path) -> dict:
    """One benchmark process per model (the suite takes one float and one int8 model at a time),
    run back to back on a quiet machine; each one's Google Benchmark JSON stays in the work folder."""
    result = {}
    float_model = next(r["model"] for r in rows if r["weights"] == "float32")
    for r in rows:
        is_int8 = r["weights"] != "float32"  # int8 rows with a float32 first layer run int8 cases too
        path = "avx512vnni" if is_int8 else "avx512"
        prefix = "lmm_int8" if is_int8 else "lmm"
        json_path = work / r["name"] / "bench.json"
        cmd = [args.bench, "--model", r["model"] if not is_int8 else float_model, "--raw", args.raw,
               f"--benchmark_filter=^{prefix}/{path}/(single|batch/256)$", "--benchmark_min_time=0.5",
               "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true",
               "--benchmark_enable_random_interleaving=true",
               f"--benchmark_out={json_path}", "--benchmark_out_format=json"]
        if is_int8:
            cmd[cmd.index("--raw"):cmd.index("--raw")] = ["--int8", r["model"]]
        sh(cmd, stdout=subprocess.DEVNULL)
        data = json.loads(json_path.read_text())
        t = {}
        for b in data["benchmarks"]:
            if b.get("aggregate_name") != "median":
                continue
            name = b["run_name"]
            t["single" if name.endswith("single") else "batch256"] = b["real_time"] / (b.get("batch", 1) or 1)
        result[r["name"]] = t
    return result


def row(*cells) -> str:
    """One Markdown table row."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def size_and_error(r: dict) -> tuple:
    """The columns every table shares: bytes per frame, compression ratio, mean and p99 error."""
    return (f"{r['compressed_bytes'] / r['frames']:.1f}", f"{r['compression_ratio']:.2f}x",
            f"{r['mean_joint_error_cm']:.3f}", f"{r['p99_joint_error_cm']:.3f}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--db", required=True)
    p.add_argument("--raw", required=True)
    p.add_argument("--float", required=True, help="float fit folder (latent 32)")
    p.add_argument("--qat", required=True, help="finetune folder of that fit (float32 first layer)")
    p.add_argument("--qat-all-int8", required=True, help="finetune --all-int8 folder of that fit")
    p.add_argument("--latent", action="append", default=[], help="N=FLOATFIT:QATFIT for the latent study")
    p.add_argument("--lmm", required=True)
    p.add_argument("--bench", required=True)
    p.add_argument("--work", default="build/rate-distortion")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    p.add_argument("--no-timing", action="store_true")
    args = p.parse_args()
    for key in ("db", "raw", "float", "qat", "qat_all_int8", "lmm", "bench", "work", "out"):
        setattr(args, key, str(Path(getattr(args, key)).resolve()))
    args.latent = [f"{n}={Path(a).resolve()}:{Path(b).resolve()}" for n, (a, b) in
                   ((s.split("=", 1)[0], s.split("=", 1)[1].split(":", 1)) for s in args.latent)]
    work, out = Path(args.work), Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    variants = (("float32", "float32", args.float, False, ()),
                ("int8_PTQ_float1", "int8 PTQ, layer 1 float32", args.float, True, ()),
                ("int8_PTQ_all", "int8 PTQ, all int8", args.float, True, ("--all-int8",)),
                ("int8_QAT_float1", "int8 QAT, layer 1 float32", args.qat, True, ()),
                ("int8_QAT_all", "int8 QAT, all int8", args.qat_all_int8, True, ()))
    for key, weights, fit, int8, extra in variants:
        for db in ("f32", "f16", "i8"):
            name = f"{key}_{db}"
            model = export(args, fit, work / name, int8, db, db, extra)
            rows.append({"name": name, "weights": weights, "db": db, "model": str(model), **compare(args, model)})
    latent_rows = []
    for spec in args.latent:
        n, dirs = spec.split("=", 1)
        float_fit, qat = dirs.split(":", 1)
        for z in ("i8", "i4"):
            name = f"latent{n}_int8_x_i8_z_{z}"
            model = export(args, qat, work / name, True, "i8", z)
            latent_rows.append({"name": name, "latent": int(n), "z": z, "weights": "int8 QAT, all int8",
                                "model": str(model), **compare(args, model)})
        name = f"latent{n}_float1_x_i8_z_i8"
        model = export(args, float_fit, work / name, True, "i8", "i8")
        latent_rows.append({"name": name, "latent": int(n), "z": "i8", "weights": "int8 PTQ, layer 1 float32",
                            "model": str(model), **compare(args, model)})
    times = {} if args.no_timing else timings(args, rows, work)
    labels = {"f32": "float32", "f16": "float16", "i8": "int8", "i4": "int4"}
    lines = ["# Rate-distortion on the LaFAN1 demo data\n",
             f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `bench/rate_distortion.py`; errors by `lmm compare` "
             f"(C++ runtime) over all {rows[0]['frames']:,} frames; times: `lmm_bench` medians, AVX-512 (float) and "
             "AVX-512 VNNI (int8) paths, one core.\n",
             row("weights", "database x, z", "model bytes", "bytes per frame", "compression ratio",
                 "mean error (cm)", "p99 error (cm)", "single pose (ns)", "batch 256 (ns per pose)"),
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        t = times.get(r["name"], {})
        lines.append(row(r["weights"], labels[r["db"]], f"{r['model_bytes']:,}", *size_and_error(r),
                         f"{t.get('single', float('nan')):,.0f}", f"{t.get('batch256', float('nan')):,.0f}"))
    if latent_rows:
        lines += ["", "## Latent size and bits per latent value (int8 weights, int8 x)\n",
                  row("latent", "weights", "z storage", "bytes per frame", "compression ratio", "mean error (cm)",
                      "p99 error (cm)"),
                  "|---:|---|---|---:|---:|---:|---:|"]
        for r in latent_rows:
            lines.append(row(r["latent"], r["weights"], labels[r["z"]], *size_and_error(r)))
    text = "\n".join(lines) + "\n"
    (out / "rate_distortion.md").write_text(text)
    (out / "rate_distortion.json").write_text(
        json.dumps({"rows": rows, "latent": latent_rows, "times": times}, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
