#!/usr/bin/env python3
"""The full learned motion matching's section of the benchmark report: the Stepper's rollouts,
the Projector's accuracy, each network's time per call and the memory of the whole set, for a
float32 model and its int8 twin that hold a decompressor, a stepper and a projector.

    full_lmm.py --model model.lmm --int8 model_int8.lmm --raw raw.lmm --lmm build/tools/lmm
                [--bench bench.json] [--every 30] [--out bench/results]

Errors come from `lmm_train evaluate-full` (the trainer's numpy emulation: bit for bit the
runtime's int8 arithmetic) and the decompressor's own error from `lmm compare` (the runtime);
times from the benchmark JSON of the same run (`./run bench`), when given. Writes full_lmm.md and
full_lmm.json into --out and prints the Markdown.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROLES = ("decompressor", "stepper", "projector")  # the networks the runtime needs: no compressor
TARGET_BYTES = 2_000_000
TARGET_RATIO = 100.0
TARGET_STEPPER_FACTOR = 2.0  # stepper error at N = 20 within this factor of the decompressor's
MiB = 1024.0 * 1024.0


def run_json(cmd: list) -> dict:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"full_lmm: {' '.join(map(str, cmd))} failed: {r.stderr.strip()}")
    return json.loads(r.stdout)


def trainer(*args) -> list:
    return [sys.executable, "-m", "lmm_train", *args]


def measure(args) -> dict:
    """Every figure of the section, for the float model and the int8 one."""
    out = {"every": args.every, "models": {}}
    for kind, path in (("float32", args.model), ("int8", args.int8)):
        info = run_json([args.lmm, "info", "--json", path])
        missing = [r for r in ROLES if r not in {n["role"] for n in info["networks"]}]
        if missing:
            raise SystemExit(f"full_lmm: {path} has no {', '.join(missing)}")
        out["models"][kind] = {
            "path": str(path),
            "info": info,
            "compare": run_json([args.lmm, "compare", path, args.raw, "--json"]),
            "full": run_json(trainer("evaluate-full", path, args.raw, "--every", args.every, "--json")),
        }
    out["raw"] = run_json([args.lmm, "info", "--json", args.raw])["database"]
    return out


def row(*cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def fmt(v, digits: int = 2) -> str:
    return "-" if v is None else f"{v:,.{digits}f}"


def stepper_table(m: dict) -> list:
    lines = [row("weights", "frames rolled (N)", "rollouts", "mean (cm)", "p99 (cm)", "max (cm)",
                 "mean / decompressor's"), "|---|---:|---:|---:|---:|---:|---:|"]
    for kind, v in m["models"].items():
        own = v["compare"]["mean_joint_error_cm"]
        lines.append(row(kind, "0 (decompressor alone)", v["compare"]["frames"], fmt(own, 3),
                         fmt(v["compare"]["p99_joint_error_cm"]), fmt(v["compare"]["max_joint_error_cm"]), "1.00"))
        for s in v["full"]["stepper"]:
            ratio = s["mean_cm"] / own if s["mean_cm"] is not None else None
            lines.append(row(kind, s["frames_ahead"], s["starts"], fmt(s["mean_cm"], 3), fmt(s["p99_cm"]),
                             fmt(s["max_cm"]), fmt(ratio)))
    return lines


def projector_table(m: dict) -> list:
    lines = [row("weights", "query noise (x std)", "queries", "hit rate (< 1 cm)", "misses' mean (cm)",
                 "mean (cm)", "p99 (cm)", "mean against the raw pose (cm)", "projection's distance",
                 "nearest's distance"),
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for kind, v in m["models"].items():
        for p in v["full"]["projector"]:
            lines.append(row(kind, p["noise_std"], p["queries"], f"{100 * p['hit_rate']:.1f}%",
                             fmt(p["miss_mean_cm"]), fmt(p["mean_cm"]), fmt(p["p99_cm"]), fmt(p["raw_mean_cm"]),
                             fmt(p["projected_distance"], 3), fmt(p["nearest_distance"], 3)))
    return lines


def timing_table(m: dict, bench: dict | None) -> list:
    """ns per call from the benchmark JSON: `lmm[_int8]/<path>/<role>/single` and `.../batch/256`
    (the decompressor's cases have no role in their names)."""
    if bench is None:
        return ["(no benchmark JSON given: run `./run bench` with this model for the times)"]
    medians = {}
    for b in bench["benchmarks"]:
        if b.get("aggregate_name", "median") == "median":
            unit = {"ns": 1.0, "us": 1e3, "ms": 1e6}[b["time_unit"]]
            medians[b.get("run_name", b["name"])] = b["real_time"] * unit
    paths = bench["context"].get("kernel_paths", "scalar").split()  # worst first
    # The best path with cases of its own: float32 and int8 differ (AVX-512 VNNI has no float kernels).
    path = next((p for p in reversed(paths) if f"lmm/{p}/single" in medians), paths[0])
    int8_path = next((p for p in reversed(paths) if f"lmm_int8/{p}/single" in medians), paths[0])
    lines = [row("network", "multiply-adds", f"float32 single (ns, {path})", "float32 batch 256 (ns per row)",
                 f"int8 single (ns, {int8_path})", "int8 batch 256 (ns per row)"), "|---|---:|---:|---:|---:|---:|"]
    for role in ROLES:
        suffix = "" if role == "decompressor" else f"/{role}"
        single = medians.get(f"lmm/{path}{suffix}/single")
        batch = medians.get(f"lmm/{path}{suffix}/batch/256")
        single8 = medians.get(f"lmm_int8/{int8_path}{suffix}/single")
        batch8 = medians.get(f"lmm_int8/{int8_path}{suffix}/batch/256")
        macs = next(n["multiply_adds"] for n in m["models"]["float32"]["info"]["networks"] if n["role"] == role)
        lines.append(row(role, f"{macs:,}", fmt(single, 0), fmt(batch / 256 if batch else None, 0),
                         fmt(single8, 0), fmt(batch8 / 256 if batch8 else None, 0)))
    return lines


def memory_table(m: dict) -> tuple:
    raw = m["raw"]
    raw_bytes = raw["x"]["bytes"] + raw["y"]["bytes"]
    lines = [row("what", "bytes", "MiB", "raw database / this"), "|---|---:|---:|---:|",
             row(f"raw database (x + y, {raw['frames']:,} frames)", f"{raw_bytes:,}", fmt(raw_bytes / MiB), "1.00")]
    verdict = {}
    for kind, v in m["models"].items():
        nets = {n["role"]: n["parameter_bytes"] for n in v["info"]["networks"]}
        db = v["info"]["database"]
        compressed = nets["decompressor"] + db["x"]["bytes"] + db["z"]["bytes"]
        full = sum(nets[r] for r in ROLES)
        lines.append(row(f"{kind}: decompressor + database x, z (today's compressed)", f"{compressed:,}",
                         fmt(compressed / MiB), fmt(raw_bytes / compressed)))
        lines.append(row(f"{kind}: decompressor + stepper + projector (no per-frame data)", f"{full:,}",
                         fmt(full / MiB), fmt(raw_bytes / full)))
        verdict[kind] = {"networks_bytes": full, "ratio_to_raw": raw_bytes / full, "compressed_bytes": compressed}
    return lines, verdict


def targets(m: dict, verdict: dict) -> list:
    i8 = m["models"]["int8"]
    n20 = next(s for s in i8["full"]["stepper"] if s["frames_ahead"] == 20)
    own = i8["compare"]["mean_joint_error_cm"]
    v = verdict["int8"]

    def mark(ok: bool) -> str:
        return "met" if ok else "**missed**"

    factor = n20["mean_cm"] / own if n20["mean_cm"] is not None else float("inf")
    return [
        f"- int8 networks {v['networks_bytes']:,} bytes against the target {TARGET_BYTES:,}: "
        f"{mark(v['networks_bytes'] <= TARGET_BYTES)}",
        f"- {v['ratio_to_raw']:.1f}x smaller than the raw database against the target {TARGET_RATIO:.0f}x: "
        f"{mark(v['ratio_to_raw'] >= TARGET_RATIO)}",
        f"- int8 stepper mean error at N = 20 {n20['mean_cm']:.3f} cm, {factor:.2f}x the decompressor's own "
        f"{own:.3f} cm, against the target {TARGET_STEPPER_FACTOR:.0f}x: {mark(factor <= TARGET_STEPPER_FACTOR)}",
    ]


def markdown(m: dict, bench: dict | None) -> str:
    memory, verdict = memory_table(m)
    lines = ["# Full learned motion matching: stepper, projector, memory\n",
             f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `bench/full_lmm.py` from "
             f"`{m['models']['float32']['path']}` and `{m['models']['int8']['path']}`; errors over every joint "
             f"(character space) by `lmm_train evaluate-full --every {m['every']}` and `lmm compare`.\n",
             "## Targets\n", *targets(m, verdict), "",
             "## Stepper: roll N frames from every k-th database frame, decompress, compare\n",
             *stepper_table(m), "",
             "## Projector: noisy database queries against the exact nearest frame\n",
             "A hit: the projection decodes within 1 cm mean joint error of the nearest frame's decoded pose "
             "(its stored x, z); distances in the matcher's units.\n",
             *projector_table(m), "",
             "## Time per call (the benchmark run's medians)\n", *timing_table(m, bench), "",
             "## Memory\n", *memory, ""]
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True, help="float32 model.lmm with decompressor, stepper and projector")
    p.add_argument("--int8", required=True, help="the same networks quantised (lmm_train quantise)")
    p.add_argument("--raw", required=True, help="raw.lmm (x, y) of the same database")
    p.add_argument("--lmm", default=str(ROOT / "build" / "tools" / "lmm"), help="the lmm tool (default: %(default)s)")
    p.add_argument("--bench", help="benchmark JSON of the same run for the times (default: none)")
    p.add_argument("--every", type=int, default=30, help="a rollout / a query every K frames (default: %(default)s)")
    p.add_argument("--out", default=str(ROOT / "bench" / "results"), help="output folder (default: %(default)s)")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    m = measure(args)
    bench = json.loads(Path(args.bench).read_text()) if args.bench else None
    text = markdown(m, bench)
    for name, content in (("full_lmm.md", text), ("full_lmm.json", json.dumps(m, indent=1) + "\n")):
        tmp = out / (name + ".tmp")
        tmp.write_text(content)
        tmp.replace(out / name)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
