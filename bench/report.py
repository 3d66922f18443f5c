#!/usr/bin/env python3
"""Runs the benchmark suite and the memory program, and writes bench/results/: the raw Google
Benchmark JSON (machine, flags, date), memory.json, report.md (one table per topic) and
latency.png (time per pose against batch size, one line per path and peer).

    report.py --bench build/bench/lmm_bench --memory build/bench/lmm_memory \
              --model model.lmm --raw raw.lmm [--holden holden.lmm] [--quick] [--out bench/results]
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path


def limit_of_path(ctx: dict) -> dict:
    """"lmm/<path>" or "lmm_int8/<path>" -> the limit case of the instruction that path's kernels are
    built on, as the suite recorded it (context kernel_path_limits); paths without one are absent."""
    pairs = (item.split("=", 1) for item in ctx.get("kernel_path_limits", "").split())
    return {cases: limit for cases, limit in pairs}


def run_bench(args, out: Path) -> dict:
    json_path = out / ("bench_quick.json" if args.quick else "bench.json")
    cmd = [args.bench, "--model", args.model, "--raw", args.raw, f"--benchmark_out={json_path}",
           "--benchmark_out_format=json", "--benchmark_counters_tabular=false"]
    if args.holden:
        cmd += ["--holden", args.holden]
    if args.int8:
        cmd += ["--int8", args.int8]
    if args.quick:
        cmd += ["--quick", "--benchmark_min_time=0.05"]
    else:
        # Repetitions interleaved in random order: drift of this shared machine's speed during the
        # run then spreads over every case instead of favouring the ones that ran first.
        # Every repetition goes into the JSON: the limits take their best (see cases).
        cmd += ["--benchmark_min_time=0.5", "--benchmark_repetitions=5", "--benchmark_display_aggregates_only=true",
                "--benchmark_enable_random_interleaving=true"]
    if args.filter:
        cmd += [f"--benchmark_filter={args.filter}"]
    print("running:", " ".join(cmd), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=sys.stderr)
    bench = json.loads(json_path.read_text())
    add_registration_order(bench, cmd, json_path)
    return bench


def add_registration_order(bench: dict, cmd: list, json_path: Path) -> None:
    """Interleaved repetitions come out in random order: the table follows the suite's own."""
    listed = subprocess.run([c for c in cmd if not c.startswith("--benchmark_out")] + ["--benchmark_list_tests=true"],
                            check=True, capture_output=True, text=True).stdout.split()
    bench["registration_order"] = listed
    json_path.write_text(json.dumps(bench, indent=1))


def run_memory(args, out: Path) -> dict:
    r = subprocess.run([args.memory, "--model", args.model, "--raw", args.raw, "--json"], check=True,
                       capture_output=True, text=True)
    m = json.loads(r.stdout)
    (out / "memory.json").write_text(json.dumps(m, indent=2))
    return m


def cases(bench: dict) -> dict:
    """name -> {ns_per_pose, batch, macs, ...}: the median of the repetitions for timed cases; for
    the machine's limits (limit/...), the best repetition, since a limit is what the machine can
    do and a slow repetition only measured a neighbour on this shared host."""
    out = {}
    best_limit = {}
    repeated = any(b.get("run_type") == "aggregate" for b in bench["benchmarks"])
    for b in bench["benchmarks"]:
        if b.get("error_occurred"):
            continue
        run_name = b.get("run_name", b["name"])
        if run_name.startswith("limit/"):
            if b.get("run_type") == "aggregate":
                if b.get("aggregate_name") == "median" and run_name not in out:
                    out[run_name] = entry(b)  # a JSON with aggregates only; a repetition replaces it
                continue
            rate = b.get("macs_per_second") or b.get("bytes_per_second") or 0.0
            if run_name in best_limit and best_limit[run_name] >= rate:
                continue
            best_limit[run_name] = rate
            name = run_name
        elif b.get("run_type") == "aggregate":
            if b.get("aggregate_name") != "median":
                continue
            name = run_name
        elif repeated:
            continue  # repetitions: the median stands for them
        else:
            name = b["name"]
        out[name] = entry(b)
    return out


def entry(b: dict) -> dict:
    unit = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
    t = b["real_time"] * unit
    batch = b.get("batch", 1.0) or 1.0
    return {"ns_per_iteration": t, "batch": batch, "ns_per_pose": t / batch, "macs": b.get("macs_per_pose"),
            "counters": b}


def fmt(v, digits=0):
    if v is None:
        return "-"
    return f"{v:,.{digits}f}"


def report(bench: dict, mem: dict, args, out: Path) -> str:
    c = cases(bench)
    order = {n: i for i, n in enumerate(bench.get("registration_order", []))}
    c = dict(sorted(c.items(), key=lambda kv: order.get(kv[0], len(order))))
    ctx = bench["context"]
    fma = {k.split("/")[-1]: v["counters"]["macs_per_second"] for k, v in c.items() if k.startswith("limit/fma/")}
    dot = {k.split("/")[-1]: v["counters"]["macs_per_second"] for k, v in c.items() if k.startswith("limit/int8/")}
    limits = limit_of_path(ctx)
    bw = {int(k.split("/")[-1]): v["counters"]["bytes_per_second"] for k, v in c.items()
          if k.startswith("limit/read_bandwidth/")}
    raw_ns = c.get("raw_lookup/random", {}).get("ns_per_pose")
    peer_ns = c.get("peer/holden_loop/single", {}).get("ns_per_pose")

    def limit_ns(name, v):
        """(arithmetic limit, weight-stream limit) in ns per pose."""
        if not v["macs"]:
            return None, None
        parts = name.split("/")
        if parts[0] == "lmm_int8":
            limit = limits.get(f"lmm_int8/{parts[1]}")
            peak = c[limit]["counters"]["macs_per_second"] if limit in c else None
            bytes_per_weight = 1
        elif "lmm" in parts:
            limit = limits.get(f"lmm/{parts[parts.index('lmm') + 1]}")
            peak = c[limit]["counters"]["macs_per_second"] if limit in c else None
            bytes_per_weight = 4
        else:
            peak = max(fma.values(), default=None)  # peers are built -march=native: the widest FMA
            bytes_per_weight = 4
        arith = v["macs"] / peak * 1e9 if peak else None
        bw_case = bw.get(min(bw, key=lambda b: abs(b - v["macs"] * bytes_per_weight))) if bw else None
        stream = v["macs"] * bytes_per_weight / bw_case * 1e9 if bw_case and v["batch"] == 1 else None
        return arith, stream

    lines = []
    lines.append("# lmm benchmark report\n")
    quick = " (quick run)" if args.quick else ""
    lines.append(f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `bench/report.py`{quick}.\n")
    caches = ", ".join(f"{x['size'] // 1024} KiB L{x['level']}{'d' if x['type'] == 'Data' else ''}"
                       for x in ctx.get("caches", []))
    lines.append(f"- machine: {ctx.get('host_name', '?')}, {ctx.get('num_cpus')} CPUs at {ctx.get('mhz_per_cpu')} MHz "
                 f"(nominal), caches {caches}")
    lines.append(f"- date: {ctx.get('date')}; build: {ctx.get('lmm_flags')}")
    lines.append(f"- kernel paths on this CPU: {ctx.get('kernel_paths')}")
    lines.append(f"- model: `{ctx.get('model')}`, raw: `{ctx.get('raw')}`")
    lines.append("- times are medians of 5 repetitions, run in random interleaved order; limits are the best "
                 "repetition. This is a shared 2-vCPU VM: the same case moves by 10-25% between runs, so compare "
                 "within one run" if not args.quick else "- quick run: single repetitions, short")
    lines.append("")
    lines.append("## Latency (one core)\n")
    lines.append("lmm/<path>/stepper/... and .../projector/... time those networks (per row; no ratios: the raw "
                 "lookup and the peer decompress); "
                 "ratio to raw lookup = this case / raw_lookup/random (what decompressing costs over reading y); "
                 "speed-up over the scalar peer = peer/holden_loop/single / this case; % of FMA limit = "
                 "(multiply-adds actually done / measured FMA or int8 dot-product peak of the path's instructions) "
                 "/ time; % of weight-stream limit = (weight bytes read / measured read bandwidth for a buffer of "
                 "that size) / time.\n")
    lines.append("| case | ns per pose | poses/s | ratio to raw lookup | speed-up over scalar peer | % of FMA limit "
                 "| % of weight-stream limit |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|")
    for name, v in c.items():
        if name.startswith("limit/"):
            continue
        ns = v["ns_per_pose"]
        arith, stream = limit_ns(name, v)
        # The raw lookup and the peer stand for the decompressor: no ratio for the other networks.
        other_net = "/stepper/" in name or "/projector/" in name
        speed_up = fmt(peer_ns / ns, 2) if peer_ns and name.startswith(("lmm", "peer")) and not other_net else "-"
        to_raw = fmt(ns / raw_ns, 2) if raw_ns and not other_net else "-"
        lines.append(f"| {name} | {fmt(ns)} | {fmt(1e9 / ns)} | {to_raw} | {speed_up} | "
                     f"{fmt(100 * arith / ns, 0) + '%' if arith else '-'} | "
                     f"{fmt(100 * stream / ns, 0) + '%' if stream else '-'} |")
    lines.append("")
    lines.append("## The machine's limits (measured by the suite, one core)\n")
    lines.append("| limit | measured |")
    lines.append("|---|---:|")
    for k, v in fma.items():
        lines.append(f"| float32 FMA, {k} | {v / 1e9:.1f} GMAC/s ({2 * v / 1e9:.1f} GFLOP/s) |")
    for k, v in dot.items():
        lines.append(f"| int8 dot product, {k} | {v / 1e9:.1f} GMAC/s |")
    for k, v in sorted(bw.items()):
        lines.append(f"| read bandwidth, {k:,} byte buffer | {v / 1e9:.1f} GB/s |")
    lines.append("")
    lines.append("## Memory\n")
    lines.append("| | bytes | bytes per frame | peak RSS above an empty process |")
    lines.append("|---|---:|---:|---:|")
    lines.append(f"| raw pose database (x + y) | {fmt(mem['raw_database_bytes'])} | {mem['raw_bytes_per_frame']:.1f} | "
                 f"{mem['raw_peak_rss_bytes'] / 2**20:.1f} MiB |")
    lines.append(f"| lmm: model weights + compressed database (x + z) | {fmt(mem['model_bytes'])} + "
                 f"{fmt(mem['compressed_database_bytes'])} | {mem['compressed_bytes_per_frame']:.1f} | "
                 f"{mem['model_peak_rss_bytes'] / 2**20:.1f} MiB |")
    lines.append("")
    lines.append(f"{mem['frames']:,} frames; compression ratio by the study's formula "
                 f"((x + y) * frames / (model + (x + z) * frames)): **{mem['compression_ratio']:.2f}x**; "
                 f"resident memory ratio {mem['rss_ratio']:.2f}x.")
    lines.append("")
    lines.append("![time per pose against batch size](latency.png)")
    return "\n".join(lines) + "\n"


def plot(bench: dict, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    c = cases(bench)
    series = {}
    for name, v in c.items():
        m = re.match(r"^(lmm/[^/]+|lmm_int8/[^/]+|peer/eigen)/(batch/(\d+)|single)$", name)
        if not m:
            continue
        n = int(m.group(3)) if m.group(3) else 1
        if m.group(2) == "single" and name.startswith("lmm"):
            continue  # batch/1 is the same path; single is in the table
        series.setdefault(m.group(1), []).append((n, v["ns_per_pose"]))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, pts in sorted(series.items()):
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=label)
    for name, style in (("peer/holden_loop/single", "--"), ("raw_lookup/random", ":")):
        if name in c:
            ax.axhline(c[name]["ns_per_pose"], ls=style, color="gray", label=name)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("characters per call (batch)")
    ax.set_ylabel("ns per pose")
    ax.set_title("decompression time per pose")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "latency.png", dpi=110)
    plt.close(fig)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", required=True)
    p.add_argument("--memory", required=True)
    p.add_argument("--model", required=True)
    p.add_argument("--raw", required=True)
    p.add_argument("--holden")
    p.add_argument("--int8", help="the same network quantised (int8 cases)")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--filter")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    p.add_argument("--from-results", action="store_true",
                   help="rewrite the report from the JSON of the last run in --out instead of running")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t = time.time()
    if args.from_results:
        json_path = out / ("bench_quick.json" if args.quick else "bench.json")
        bench = json.loads(json_path.read_text())
        if "registration_order" not in bench:
            cmd = [args.bench, "--model", args.model, "--raw", args.raw] \
                + (["--holden", args.holden] if args.holden else []) + (["--int8", args.int8] if args.int8 else [])
            add_registration_order(bench, cmd, json_path)
        mem = json.loads((out / "memory.json").read_text())
    else:
        bench = run_bench(args, out)
        mem = run_memory(args, out)
    text = report(bench, mem, args, out)
    name = "report_quick.md" if args.quick else "report.md"
    (out / name).write_text(text)
    plot(bench, out)
    print(text)
    print(f"report: {out / name} ({time.time() - t:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
