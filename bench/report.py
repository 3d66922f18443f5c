#!/usr/bin/env python3
"""Runs the benchmark suite and the memory program and writes, into --out: the raw Google Benchmark
JSON (bench.json: every repetition, the machine, the flags, the date), memory.json, report.md (a
headline table, then every case with its spread, the machine's limits, the memory, the plots),
latency.png (time per pose against batch size) and rate_distortion_mean.png (bytes per frame
against mean joint error, lmm's rows beside ACL's points).

    report.py --bench build/bench/lmm_bench --memory build/bench/lmm_memory \\
              --model model.lmm --raw raw.lmm [--int8 model_int8.lmm] [--int8-all model_all_int8.lmm] \\
              [--holden holden.lmm] [--quick] [--out DIR]
    report.py --from-results [DIR] [--out DIR]     rewrite the report from a run's bench.json and memory.json

--out defaults to build/bench-results (./run bench); ./run bench --record writes bench/results.
--from-results reads DIR (default: --out) and writes into --out (default: DIR).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = Path(os.environ.get("LMM_BUILD_DIR", ROOT / "build")) / "bench-results"
RECORDED = ROOT / "bench" / "results"
FILE_ROLES = ("model", "raw", "int8", "int8_all", "holden")
FILE_LABELS = {"model": "model (float32)", "raw": "raw database", "int8": "int8 twin",
               "int8_all": "all-int8 twin (lmm_int8_all/... and experiment/int8_layer/... cases)",
               "holden": "reference LMM decompressor (holden_net/... cases)"}


def limit_of_path(ctx: dict) -> dict:
    """"lmm/<path>" or "lmm_int8/<path>" -> the limit case of the instruction that path's kernels are
    built on, as the suite recorded it (context kernel_path_limits); paths without one are absent."""
    pairs = (item.split("=", 1) for item in ctx.get("kernel_path_limits", "").split())
    return {cases: limit for cases, limit in pairs}


# ---- running -------------------------------------------------------------------------------

def run_bench(args, out: Path) -> dict:
    json_path = out / ("bench_quick.json" if args.quick else "bench.json")
    cmd = [args.bench, "--model", args.model, "--raw", args.raw, f"--benchmark_out={json_path}",
           "--benchmark_out_format=json", "--benchmark_counters_tabular=false"]
    if args.holden:
        cmd += ["--holden", args.holden]
    if args.int8:
        cmd += ["--int8", args.int8]
    if args.int8_all:
        cmd += ["--int8-all", args.int8_all]
    if args.quick:
        cmd += ["--quick", "--benchmark_min_time=0.05"]
    else:
        # Repetitions interleaved in random order: drift of this shared machine's speed during the
        # run then spreads over every case instead of favouring the ones that ran first.
        # Every repetition goes into the JSON: the limits take their best, every case its spread.
        cmd += ["--benchmark_min_time=0.5", "--benchmark_repetitions=5", "--benchmark_display_aggregates_only=true",
                "--benchmark_enable_random_interleaving=true"]
    if args.filter:
        cmd += [f"--benchmark_filter={args.filter}"]
    print("running:", " ".join(cmd), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=sys.stderr)
    bench = json.loads(json_path.read_text())
    bench["report_machine"] = machine_facts(args.bench)
    bench["report_files"] = describe_files(file_paths(bench, args), args.lmm)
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


def machine_facts(bench_binary: str) -> dict:
    """What Google Benchmark's context leaves out: the CPU's name and the build's compiler flags."""
    facts = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                facts["cpu_model"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cache = Path(bench_binary).resolve().parents[1] / "CMakeCache.txt"
    if cache.exists():
        values = dict(re.findall(r"^(CMAKE_[A-Z_]+):[A-Z]+=(.*)$", cache.read_text(), re.M))
        build_type = values.get("CMAKE_BUILD_TYPE", "")
        flags = " ".join(f for f in (values.get("CMAKE_CXX_FLAGS", ""),
                                     values.get(f"CMAKE_CXX_FLAGS_{build_type.upper()}", "")) if f)
        facts["cxx_flags"] = flags or "none"
    return facts


def file_paths(bench: dict, args) -> dict:
    ctx = bench.get("context", {})
    return {role: p for role, p in (("model", args.model or ctx.get("model")), ("raw", args.raw or ctx.get("raw")),
                                    ("int8", args.int8), ("int8_all", args.int8_all), ("holden", args.holden)) if p}


def describe_files(paths: dict, lmm: str | None, before: float | None = None) -> dict:
    """role -> {name, bytes, about}: a data file by its name, size and shape, never its path (the
    report is read on other machines). `before`: describe only files not modified since (a run's
    date), so that a later file at the same path is not taken for the one measured."""
    out = {}
    for role, p in paths.items():
        path = Path(p)
        d = {"name": path.name}
        if path.is_file() and (before is None or path.stat().st_mtime <= before):
            d["bytes"] = path.stat().st_size
            about = describe_model(path, lmm)
            if about:
                d["about"] = about
        out[role] = d
    return out


def describe_model(path: Path, lmm: str | None) -> str | None:
    if not lmm or not Path(lmm).exists():
        return None
    r = subprocess.run([lmm, "info", "--json", str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        return None
    info = json.loads(r.stdout)
    parts = []
    for n in info.get("networks", []):
        dims = [str(n["layers"][0]["inputs"])] + [str(layer["outputs"]) for layer in n["layers"]] if n.get("layers") \
            else [str(n["inputs"]), str(n["outputs"])]
        dtypes = sorted({layer["dtype"] for layer in n.get("layers", [])})
        parts.append(f"{n['role']} {'-'.join(dims)} ({'/'.join(dtypes) or '?'}, {n['multiply_adds']:,} multiply-adds)")
    db = info.get("database", {})
    if db.get("present"):
        held = [k for k in ("x", "y", "z", "z_keys") if db.get(k, {}).get("present")]
        parts.append(f"database {db['frames']:,} frames ({', '.join(held)})")
    return "; ".join(parts) or None


# ---- reading the results -------------------------------------------------------------------

def rate(b: dict) -> float:
    return b.get("macs_per_second") or b.get("bytes_per_second") or 0.0


def cases(bench: dict) -> dict:
    """name -> {ns_per_pose, batch, macs, counters, reps, lo, hi, cv}: the median of the repetitions
    for timed cases (lo, hi: the fastest and slowest repetition in ns per pose); for the machine's
    limits (limit/...), the best repetition, since a limit is what the machine can do and a slow
    repetition only measured a neighbour on this shared host (lo, hi: the repetitions' rates)."""
    groups = {}
    for b in bench["benchmarks"]:
        if b.get("error_occurred"):
            continue
        g = groups.setdefault(b.get("run_name", b["name"]), {"reps": [], "agg": {}})
        if b.get("run_type") == "aggregate":
            g["agg"][b.get("aggregate_name")] = b
        else:
            g["reps"].append(b)
    out = {}
    for name, g in groups.items():
        reps, agg = g["reps"], g["agg"]
        if name.startswith("limit/"):
            e = entry(max(reps, key=rate)) if reps else entry(agg.get("median") or next(iter(agg.values())))
            values = [rate(b) for b in reps]
        else:
            if "median" in agg:
                e = entry(agg["median"])
            elif reps:
                e = entry(sorted(reps, key=lambda b: b["real_time"])[(len(reps) - 1) // 2])
            else:
                continue
            values = [entry(b)["ns_per_pose"] for b in reps]
        e["reps"] = len(values) or int(agg.get("median", {}).get("repetitions", 1))
        e["lo"], e["hi"] = (min(values), max(values)) if len(values) > 1 else (None, None)
        if "cv" in agg:
            e["cv"] = agg["cv"]["real_time"] if not name.startswith("limit/") else spread_cv(values)
        else:
            e["cv"] = spread_cv(values)
        out[name] = e
    return out


def in_suite_order(bench: dict, c: dict) -> dict:
    """The suite's own order (interleaved repetitions come out shuffled): the list the run recorded,
    else Google Benchmark's family indices, which follow the registration."""
    if bench.get("registration_order"):
        order = {n: i for i, n in enumerate(bench["registration_order"])}
    else:
        order = {}
        key = lambda b: (b.get("family_index", 0), b.get("per_family_instance_index", 0))  # noqa: E731
        for b in sorted(bench["benchmarks"], key=key):
            order.setdefault(b.get("run_name", b["name"]), len(order))
    return dict(sorted(c.items(), key=lambda kv: order.get(kv[0], len(order))))


def spread_cv(values: list) -> float | None:
    return statistics.stdev(values) / statistics.mean(values) if len(values) > 1 else None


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


def spread_ns(v: dict) -> str:
    return f"{fmt(v['lo'])}-{fmt(v['hi'])}" if v.get("lo") is not None else "-"


def cv_text(v: dict) -> str:
    return f"{100 * v['cv']:.1f}%" if v.get("cv") is not None else "-"


def best_of(c: dict, pattern: str) -> str | None:
    """The case matching `pattern` with the lowest median time per pose."""
    names = [n for n in c if re.match(pattern, n)]
    return min(names, key=lambda n: c[n]["ns_per_pose"]) if names else None


def widest(c: dict, prefix: str) -> str | None:
    names = [n for n in c if n.startswith(prefix)]
    return max(names, key=lambda n: rate(c[n]["counters"])) if names else None


def bandwidth_case(c: dict, size: float) -> str | None:
    """The read-bandwidth limit whose buffer is closest to `size` bytes, if within 1.5x of it."""
    names = [n for n in c if n.startswith("limit/read_bandwidth/")
             if size / 1.5 <= int(n.split("/")[-1]) <= size * 1.5]
    return min(names, key=lambda n: abs(int(n.split("/")[-1]) - size)) if names else None


def acl_points():
    """ACL's points, as ../shared/ANCHORS.md gives them (held once, in the trainer's rate-distortion run)."""
    sys.path.insert(0, str(ROOT / "train"))
    from lmm_train import ratedist
    return ratedist


def display_path(path: Path) -> str:
    """A path as the report may show it: relative to the repository, else the file's name."""
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return path.name


# The path whose float32 kernels an int8-only path runs for a network's float32 layers.
FLOAT_KERNELS_OF = {"avx512vnni": "avx512", "avxvnni": "avx2", "neondot": "neon"}


class Limits:
    """A case's bounds from the run's own limits: the arithmetic (multiply-adds over the peak of the
    path's instructions: float32 layers at the FMA peak, int8 layers, counted by the suite's
    int8_macs_per_pose, at the dot product's) and, for a single pose, the weight stream (4 bytes a
    float32 multiply-add, 1 an int8 one, at the read bandwidth of the buffer closest in size)."""

    def __init__(self, c: dict, limits: dict):
        self.c, self.limits = c, limits
        self.bw = {int(k.split("/")[-1]): v["counters"]["bytes_per_second"] for k, v in c.items()
                   if k.startswith("limit/read_bandwidth/")}
        # peers are built -march=native: the widest FMA
        self.widest_fma = max((v["counters"]["macs_per_second"] for k, v in c.items() if k.startswith("limit/fma/")),
                              default=None)

    def _peak(self, key: str) -> float | None:
        limit = self.limits.get(key)
        return self.c[limit]["counters"]["macs_per_second"] if limit in self.c else None

    def int8_peak(self, name: str) -> float | None:
        return self._peak(f"lmm_int8/{name.split('/')[1]}")

    def pose(self, name: str, v: dict) -> tuple:
        """(arithmetic limit, weight-stream limit) in ns per pose; None where unknown."""
        if not v["macs"]:
            return None, None
        parts = name.split("/")
        if parts[0] in ("lmm_int8", "lmm_int8_all"):
            i8 = v["counters"].get("int8_macs_per_pose", v["macs"])
            f32 = v["macs"] - i8
            path = parts[1]
            peaks = (self._peak(f"lmm/{FLOAT_KERNELS_OF.get(path, path)}") if f32 else 1.0, self.int8_peak(name))
        elif "lmm" in parts:
            i8, f32 = 0.0, v["macs"]
            peaks = (self._peak(f"lmm/{parts[parts.index('lmm') + 1]}"), 1.0)
        else:
            i8, f32 = 0.0, v["macs"]
            peaks = (self.widest_fma, 1.0)
        arith = (f32 / peaks[0] + i8 / peaks[1]) * 1e9 if all(peaks) else None
        weight_bytes = f32 * 4 + i8
        bw_case = self.bw.get(min(self.bw, key=lambda b: abs(b - weight_bytes))) if self.bw else None
        stream = weight_bytes / bw_case * 1e9 if bw_case and v["batch"] == 1 else None
        return arith, stream


# ---- the report ----------------------------------------------------------------------------

def report(bench: dict, mem: dict, args, out: Path, rd: dict | None, rd_path: Path | None) -> str:
    c = in_suite_order(bench, cases(bench))
    ctx = bench["context"]
    limits = limit_of_path(ctx)
    raw_ns = c.get("raw_lookup/random", {}).get("ns_per_pose")
    peer_ns = c.get("peer/holden_loop/single", {}).get("ns_per_pose")

    lim = Limits(c, limits)
    timed = [v for k, v in c.items() if not k.startswith(("limit/", "experiment/"))]
    reps = max((v["reps"] for v in timed), default=1)
    lines = ["# lmm benchmark report\n"]
    source = "" if args.from_results is None else f", from the results of the run of {ctx.get('date', 'unknown date')}"
    json_name = "bench_quick.json" if args.quick else "bench.json"
    lines.append(f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `bench/report.py`"
                 f"{' (quick run)' if args.quick else ''}{source}. One core; times in nanoseconds per pose "
                 f"(one character's pose decompressed). Every figure is in `{json_name}` beside this file.\n")
    lines += metadata(bench, reps, args)
    lines.append("")
    lines += headline(c, raw_ns, peer_ns, reps)
    lines.append("")
    import report_targets
    lines += report_targets.section(c, lim, best_of, fmt)

    lines.append("## Every case\n")
    lines.append("| case | ns per pose | min-max | cv | poses/s | x raw lookup | x reference loop's speed "
                 "| % of FMA limit | % of weight-stream limit |")
    lines.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, v in c.items():
        if name.startswith(("limit/", "experiment/")):
            continue
        ns = v["ns_per_pose"]
        arith, stream = lim.pose(name, v)
        # The raw lookup and the peer stand for the decompressor: no ratio for the other networks.
        other_net = "/stepper/" in name or "/projector/" in name
        speed_up = fmt(peer_ns / ns, 2) if peer_ns and name.startswith(("lmm", "peer")) and not other_net else "-"
        to_raw = fmt(ns / raw_ns, 2) if raw_ns and not other_net else "-"
        lines.append(f"| {name} | {fmt(ns)} | {spread_ns(v)} | {cv_text(v)} | {fmt(1e9 / ns)} | {to_raw} | "
                     f"{speed_up} | {fmt(100 * arith / ns, 0) + '%' if arith else '-'} | "
                     f"{fmt(100 * stream / ns, 0) + '%' if stream else '-'} |")
    lines.append("")
    lines += legend(reps)
    lines.append("")

    lines.append("## The machine's limits (measured by the suite, one core)\n")
    lines.append(f"| limit | case | best of {reps} | min-max | cv |")
    lines.append("|---|---|---:|---:|---:|")
    for k, v in c.items():
        if not k.startswith("limit/"):
            continue
        kind, what = k.split("/")[1], k.split("/")[-1]
        if kind == "read_bandwidth":
            label, unit, scale = f"read bandwidth, {int(what):,} byte buffer", "GB/s", 1e9
        else:
            label, unit, scale = (f"float32 FMA, {what}" if kind == "fma" else f"int8 dot product, {what}"), \
                "GMAC/s", 1e9
        best = rate(v["counters"]) / scale
        extra = f" ({2 * best:.1f} GFLOP/s)" if kind == "fma" else ""
        lo_hi = f"{v['lo'] / scale:.1f}-{v['hi'] / scale:.1f}" if v["lo"] is not None else "-"
        lines.append(f"| {label} | {k} | {best:.1f} {unit}{extra} | {lo_hi} | {cv_text(v)} |")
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

    lines.append("## Time per pose against batch size\n")
    lines.append("One colour per kernel path, one line style per precision (float32 solid, int8 dashed); the band "
                 f"around each line spans the fastest to the slowest of the {reps} repetitions. Grey lines: the "
                 "reference loop and the raw lookup of this run, and ACL's decompression from `../shared/ANCHORS.md` "
                 "(not this run).\n")
    lines.append("![time per pose against batch size](latency.png)")
    lines.append("")
    lines += rate_distortion_section(rd, rd_path, out)
    return "\n".join(lines) + "\n"


def metadata(bench: dict, reps: int, args) -> list:
    ctx, facts = bench["context"], bench.get("report_machine", {})
    machine = [ctx.get("host_name") or "host name unknown"]
    machine.append(facts.get("cpu_model", "CPU model not recorded by this run"))
    if ctx.get("num_cpus"):
        machine.append(f"{ctx['num_cpus']} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz (nominal)")
    caches = ", ".join(f"{x['size'] // 1024} KiB L{x['level']}{'d' if x['type'] == 'Data' else ''}"
                       for x in ctx.get("caches", []))
    machine.append(f"caches {caches}" if caches else
                   "caches unknown (this VM reports none to Google Benchmark; ../shared/ANCHORS.md gives 1 MB L2)")
    if "cpu_scaling_enabled" in ctx:
        machine.append(f"frequency scaling {'on' if ctx['cpu_scaling_enabled'] else 'off'}")
    if ctx.get("load_avg"):
        machine.append("load average at the start " + " / ".join(f"{x:.2f}" for x in ctx["load_avg"]))
    lines = [f"- machine: {', '.join(machine)}"]
    if args.quick or reps <= 1:
        lines.append(f"- run: {ctx.get('date', 'date unknown')}; quick run: one short repetition per case, so no "
                     "spread (min-max and cv are '-')")
    else:
        lines.append(f"- run: {ctx.get('date', 'date unknown')}; times are medians of {reps} repetitions run in "
                     "random interleaved order, each shown with its spread; limits are the best repetition. This is "
                     "a shared 2-vCPU VM: the same case moves by 10-25% between runs, so compare within one run")
    m = re.match(r"^(.*?), (\w*): (.*?); peers: (.*)$", ctx.get("lmm_flags", ""))
    if m:
        compiler, build_type, flags, peers = m.groups()
        flags = flags or facts.get("cxx_flags") or (
            "not recorded (bench/CMakeLists.txt looks up CMAKE_CXX_FLAGS_" + build_type + ", CMake's variable is "
            "CMAKE_CXX_FLAGS_" + build_type.upper() + "; CMake's default for " + build_type + " is -O3 -DNDEBUG)")
        build = f"{compiler}, {build_type or 'build type unknown'}, flags {flags}; peers {peers or 'unknown'}"
    else:
        build = ctx.get("lmm_flags") or "not recorded"
    if ctx.get("library_build_type"):
        build += (f"; Google Benchmark's own library reports a {ctx['library_build_type']} build (its timing loop, "
                  "not the code timed)")
    lines.append(f"- build: {build}")
    if ctx.get("kernel_paths"):
        lines.append(f"- kernel paths on this CPU: {ctx['kernel_paths']}")
    files = bench.get("report_files") or {r: {"name": Path(ctx[r]).name} for r in ("model", "raw") if ctx.get(r)}
    for role in FILE_ROLES:
        f = files.get(role)
        if not f:
            continue
        if "bytes" in f:
            about = f" ({f['bytes']:,} bytes" + (f"; {f['about']})" if f.get("about") else ")")
        else:
            about = " (size and shape not recorded: the file was not at hand when the report was written)"
        lines.append(f"- {FILE_LABELS[role]}: `{f['name']}`{about}")
    return lines


def headline(c: dict, raw_ns, peer_ns, reps: int) -> list:
    """The rows a reader compares: the raw lookup, lmm's best paths, the peers and the limits."""
    spread = f"spread over {reps} repetitions" if reps > 1 else "spread (one repetition: none)"
    lines = ["## Headline\n",
             f"| row | case | median (limits: best) | {spread} | in other terms |",
             "|---|---|---:|---|---|"]

    def timed(label, name):
        if not name or name not in c:
            return
        v = c[name]
        ns = v["ns_per_pose"]
        spread = f"{spread_ns(v)} ns, cv {cv_text(v)}" if v.get("lo") is not None else "-"
        terms = [f"{1e9 / ns / 1e3:,.0f} k poses/s"]
        if raw_ns and name != "raw_lookup/random":
            terms.append(f"{ns / raw_ns:.2f}x the raw lookup's time")
        if peer_ns and name.startswith(("lmm", "peer/")) and name != "peer/holden_loop/single":
            terms.append(f"{peer_ns / ns:.2f}x the reference loop's speed")
        lines.append(f"| {label} | {name} | {fmt(ns)} ns | {spread} | {'; '.join(terms)} |")

    timed("raw lookup: one random frame of y, decoded", "raw_lookup/random")
    timed("lmm float32, best path, one pose", best_of(c, r"^lmm/[^/]+/single$"))
    timed("lmm float32, best path, batch of 256", best_of(c, r"^lmm/[^/]+/batch/256$"))
    timed("lmm int8, best path, one pose", best_of(c, r"^lmm_int8/[^/]+/single$"))
    timed("lmm int8, best path, batch of 256", best_of(c, r"^lmm_int8/[^/]+/batch/256$"))
    timed("peer: the reference LMM loop (-O3 -march=native), one pose", "peer/holden_loop/single")
    timed("peer: Eigen matrix-vector, one pose", "peer/eigen/single")
    timed("peer: Eigen, batch of 256", "peer/eigen/batch/256")
    acl = [a[5] for a in acl_points().ACL if a[5]]
    lines.append(f"| peer: ACL decompress_tracks, 22 joints, warm | ../shared/ANCHORS.md | {min(acl)}-{max(acl)} ns "
                 f"| over {len(acl)} precisions | not this run: an anchor measured on this machine kind |")

    # The decompressor's dense multiply-adds: what the dense cases and the batches count.
    dense = max((v["macs"] or 0 for n, v in c.items()
                 if re.match(r"^(lmm/[^/]+/single_dense|(lmm|lmm_int8)/[^/]+/batch/\d+|peer/eigen/.+)$", n)), default=0)

    def limit(label, name, unit, what):
        if not name:
            return
        v = c[name]
        best = rate(v["counters"])
        spread = f"{v['lo'] / 1e9:.1f}-{v['hi'] / 1e9:.1f} {unit}, cv {cv_text(v)}" if v["lo"] is not None else "-"
        lines.append(f"| {label} | {name} | {best / 1e9:.1f} {unit} | {spread} | {what(best) if dense else '-'} |")

    fma, dot = widest(c, "limit/fma/"), widest(c, "limit/int8/")
    limit(f"limit: float32 FMA, widest ({fma.split('/')[-1] if fma else ''})", fma, "GMAC/s",
          lambda r: f"a dense float32 pose ({dense:,.0f} multiply-adds) >= {fmt(dense / r * 1e9)} ns")
    limit(f"limit: int8 dot product, widest ({dot.split('/')[-1] if dot else ''})", dot, "GMAC/s",
          lambda r: f"a dense int8 pose >= {fmt(dense / r * 1e9)} ns")
    for precision, width in (("float32", 4), ("int8", 1)):
        bw = bandwidth_case(c, dense * width) if dense else None
        if bw:
            limit(f"limit: read bandwidth, {int(bw.split('/')[-1]):,} byte buffer (the {precision} weights)", bw,
                  "GB/s", lambda r, w=width, p=precision: f"streaming the {p} weights >= {fmt(dense * w / r * 1e9)} ns")
    lines.append("")
    lines.append("Best path: the kernel path with the lowest median among those this CPU runs. The reference loop is "
                 "the scalar C++ loop of the reference LMM implementation on the same network. A pose is bound by "
                 "the slower of its arithmetic and its weight stream (the limits' last column).")
    return lines


def legend(reps: int) -> list:
    spread = (f"the fastest and the slowest of the {reps} repetitions, in ns per pose" if reps > 1
              else "'-': a single repetition")
    return [
        "Cases: `lmm/<path>/...` float32 kernels, `lmm_int8/<path>/...` int8 kernels (the int8 twin: its first "
        "layer float32), `lmm_int8_all/<path>/...` the all-int8 twin, `peer/...` other "
        "implementations of the same network, `holden_net/...` the reference network; `single` one pose "
        "(skipping zero inputs), `single_dense` without skipping, `single+decode` with the local pose decoded, "
        "`batch/N` N characters per call; `.../stepper/...` and `.../projector/...` time those networks (no ratios: "
        "the raw lookup and the peers decompress).\n",
        "Columns:\n",
        f"- **ns per pose**: the median of the {reps} repetitions' real time per call, divided by the characters per "
        "call (batch)." if reps > 1 else "- **ns per pose**: real time per call divided by the characters per call.",
        f"- **min-max**: {spread}.",
        "- **cv**: the repetitions' standard deviation over their mean.",
        "- **poses/s**: 1e9 / ns per pose.",
        "- **x raw lookup**: ns per pose / raw_lookup/random's (what decompressing costs over reading y).",
        "- **x reference loop's speed**: peer/holden_loop/single's ns per pose / this case's (above 1: faster).",
        "- **% of FMA limit**: (multiply-adds actually done / the measured FMA or int8 dot-product peak of the path's "
        "instructions; an int8 network's float32 layers at the FMA peak) / ns per pose.",
        "- **% of weight-stream limit**: (weight bytes read, 4 per float32 and 1 per int8 multiply-add / the measured "
        "read bandwidth for a buffer of that size) / ns per pose; single poses only.",
    ]


def rate_distortion_section(rd: dict | None, rd_path: Path | None, out: Path) -> list:
    lines = ["## Rate-distortion: bytes per frame against mean error\n"]
    if not rd:
        lines.append("No rate-distortion results (`./run rate-distortion` writes bench/results/rate_distortion.json).")
        return lines
    rows = [r for r in rd["rows"] if r["dataset"] == "acl4"]
    md = rd_path.with_name("rate_distortion.md")
    link = os.path.relpath(md, out.resolve()) if md.exists() else None
    where = f"[`{display_path(md)}`]({link})" if link else f"`{display_path(rd_path)}`"
    lines.append(f"lmm's {len(rows)} rows (ways of storing the latents) on ACL's four LaFAN1 takes (from "
                 f"`{display_path(rd_path)}`, written by `./run rate-distortion`; every table in {where}) beside "
                 "ACL's seven precisions (`../shared/ANCHORS.md`). Pose bytes per frame: the stored latents plus the "
                 "decompressor amortised over the frames; error: global joint positions, every joint of every frame. "
                 "Green: the targets (bytes per frame and mean error at most).\n")
    for t in rd.get("targets", []):
        r = t["row"]
        cond = f"<= {t['bytes']:g} B/frame, mean <= {t['mean_cm']:g} cm" + (
            f", max <= {t['max_cm']:g} cm" if t.get("max_cm") else "")
        lines.append(f"- target {cond}: **{'met' if t['met'] else 'missed'}** by `{r['variant']}` "
                     f"({r['pose_bytes_per_frame']:.1f} B/frame, mean {r['mean_joint_error_cm']:.2f} cm, "
                     f"max {r['max_joint_error_cm']:.1f} cm)")
    if rd.get("targets"):
        lines.append("")
    lines.append("![bytes per frame against mean joint error](rate_distortion_mean.png)")
    return lines


# ---- main ----------------------------------------------------------------------------------

def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", default=str(ROOT / "build" / "bench" / "lmm_bench"),
                   help="lmm_bench (default: %(default)s)")
    p.add_argument("--memory", default=str(ROOT / "build" / "bench" / "lmm_memory"),
                   help="lmm_memory (default: %(default)s)")
    p.add_argument("--lmm", help="the lmm tool, to describe the data files (default: tools/lmm in --bench's build)")
    p.add_argument("--model", help="the float32 model (needed to run)")
    p.add_argument("--raw", help="the raw pose database (needed to run)")
    p.add_argument("--holden")
    p.add_argument("--int8", help="the same network quantised (int8 cases)")
    p.add_argument("--int8-all", help="the same network with every layer int8 (lmm_int8_all cases, the experiments)")
    p.add_argument("--quick", action="store_true", help="short single repetitions (bench_quick.json, report_quick.md)")
    p.add_argument("--filter")
    p.add_argument("--out", help=f"output folder (default: {display_path(DEFAULT_OUT)}; with --from-results DIR, DIR)")
    p.add_argument("--from-results", nargs="?", const="", metavar="DIR",
                   help="rewrite the report from the bench.json and memory.json of a run in DIR (default: --out) "
                        "instead of running")
    p.add_argument("--rate-distortion", default=str(RECORDED / "rate_distortion.json"),
                   help="lmm's rate-distortion rows (default: %(default)s, written by ./run rate-distortion)")
    args = p.parse_args()
    if args.from_results is not None:
        src = Path(args.from_results or args.out or DEFAULT_OUT)
        out = Path(args.out) if args.out else src
    else:
        if not args.model or not args.raw:
            p.error("running the suite needs --model and --raw (or --from-results)")
        out = Path(args.out) if args.out else DEFAULT_OUT
    if args.from_results is not None and not (src / ("bench_quick.json" if args.quick else "bench.json")).exists():
        p.error(f"--from-results: no {'bench_quick.json' if args.quick else 'bench.json'} in {display_path(src)}")
    if args.lmm is None:
        args.lmm = str(Path(args.bench).resolve().parents[1] / "tools" / "lmm")
    out.mkdir(parents=True, exist_ok=True)
    t = time.time()
    if args.from_results is not None:
        json_path = src / ("bench_quick.json" if args.quick else "bench.json")
        bench = json.loads(json_path.read_text())
        changed = False
        if "report_files" not in bench:
            # The files as they are now, where not modified since the run; kept with the results.
            date = bench["context"].get("date")
            before = datetime.datetime.fromisoformat(date).timestamp() if date else None
            bench["report_files"] = describe_files(file_paths(bench, args), args.lmm, before)
            changed = any("bytes" in f for f in bench["report_files"].values())
        if changed:
            json_path.write_text(json.dumps(bench, indent=1))
        mem = json.loads((src / "memory.json").read_text())
    else:
        bench = run_bench(args, out)
        mem = run_memory(args, out)
    rd_path = Path(args.rate_distortion)
    rd = json.loads(rd_path.read_text()) if rd_path.exists() else None
    text = report(bench, mem, args, out, rd, rd_path)
    name = "report_quick.md" if args.quick else "report.md"
    (out / name).write_text(text)
    import report_plots
    report_plots.latency(cases(bench), acl_points().ACL, out / "latency.png")
    if rd:
        report_plots.rate_distortion(rd["rows"], acl_points(), out / "rate_distortion_mean.png")
    print(text)
    print(f"report: {display_path(out / name)} ({time.time() - t:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
