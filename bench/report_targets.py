"""The kernels' targets against the suite's own limits, and the experiments behind the ones missed
(bench/experiments.cpp): report.py's "Kernel targets" section. Every figure comes from the same
run's cases (report.cases()); a target whose case did not run is left out."""
from __future__ import annotations

import re

# (label, case pattern, kind, bound): kind "arith" compares the case with its arithmetic limit
# (share of the peak, at least `bound`), "stream" with its weight stream (time over the stream
# limit, at most `bound`). The patterns take {best}: the fastest path of that family in the run.
TARGETS = (
    ("int8 batch 256, all-int8 network, avx512vnni", "lmm_int8_all/avx512vnni/batch/256", "arith", 0.70),
    ("int8 batch 256, float32-first-layer network, avx512vnni", "lmm_int8/avx512vnni/batch/256", "arith", 0.70),
    ("int8 batch 256, all-int8 network, avxvnni", "lmm_int8_all/avxvnni/batch/256", "arith", 0.70),
    ("int8 batch 256, float32-first-layer network, avxvnni", "lmm_int8/avxvnni/batch/256", "arith", 0.70),
    ("int8 batch 256, all-int8 network, avx2 (maddubs)", "lmm_int8_all/avx2/batch/256", "arith", 0.70),
    ("int8 batch 256, float32-first-layer network, avx2 (maddubs)", "lmm_int8/avx2/batch/256", "arith", 0.70),
    ("float32 batch 256, avx512", "lmm/avx512/batch/256", "arith", 0.75),
    ("float32 batch 256, avx2", "lmm/avx2/batch/256", "arith", 0.75),
    ("int8 single pose, all-int8 network, best path", r"lmm_int8_all/{best}/single", "stream", 1.2),
    ("int8 single pose, float32-first-layer network, best path", r"lmm_int8/{best}/single", "stream", 1.2),
    ("float32 single pose (zero inputs skipped), best path", r"lmm/{best}/single", "stream", 1.2),
)


def _case(c: dict, pattern: str, best_of) -> str | None:
    if "{best}" not in pattern:
        return pattern if pattern in c else None
    return best_of(c, "^" + pattern.replace("{best}", "[^/]+") + "$")


def _per_call(c: dict, name: str) -> float | None:
    return c[name]["ns_per_iteration"] if name in c else None


def _counter(c: dict, name: str, key: str) -> float | None:
    return c[name]["counters"].get(key) if name in c else None


def _int8_batch_reason(c: dict, name: str, peak: float | None, fmt) -> str | None:
    """Where a batch's time goes, layer by layer (experiment/int8_layer/<path>/batch/<l>/256)."""
    path = name.split("/")[1]
    layers = sorted((n for n in c if re.match(rf"^experiment/int8_layer/{re.escape(path)}/batch/\d+/256$", n)),
                    key=lambda n: int(n.split("/")[4]))
    if not layers or not peak:
        return None
    parts, total = [], 0.0
    for n in layers:
        ns = c[n]["ns_per_iteration"] / 256
        total += ns
        share = _counter(c, n, "macs_per_second") / peak
        parts.append(f"layer {n.split('/')[4]} ({fmt(_counter(c, n, 'weight_bytes'))} weight bytes) {fmt(ns)} ns "
                     f"per pose at {100 * share:.0f}% of the peak")
    cut = f"experiment/int8_layer/{path}/batch/{layers[-1].split('/')[4]}/inputs64/12"
    cut_text = (f"; on its first 64 inputs only (the weights in L1, 12 rows) the last layer reaches "
                f"{100 * _counter(c, cut, 'macs_per_second') / peak:.0f}%" if cut in c else "")
    rest = c[name]["ns_per_pose"] - total if name in c else None  # the all-int8 twin ran: its pose less its layers
    rest_text = (f"; the rest of the pose (input normalisation, staging the database rows, the result check) "
                 f"{fmt(rest)} ns" if rest is not None else "")
    return "the all-int8 network's layers alone (`experiment/int8_layer/...`): " + "; ".join(parts) + cut_text + \
        rest_text + ". A layer with few inputs (the first: 15 groups of four per output) spends as long on its " \
        "epilogue (scale, bias, activation, store) and on quantising as on its dot products"


def _int8_single_reason(c: dict, name: str, fmt) -> str | None:
    # The single-pose experiments run on the widest path only: the case's path, else that one.
    single = [n for n in c if re.match(r"^experiment/int8_layer/[^/]+/single/\d+$", n)]
    path = name.split("/")[1]
    layers = [n for n in single if n.split("/")[2] == path] or single
    streams = {int(n.split("/")[-1]): n for n in c if n.startswith("experiment/read_streams/")}
    if not layers or 1 not in streams:
        return None
    big = max(layers, key=lambda n: _counter(c, n, "weight_bytes"))
    gbs = _counter(c, big, "bytes_per_second") / 1e9
    other = "" if big.split("/")[2] == path else f"; {big.split('/')[2]}, the experiments' path"
    text = (f"its largest layer alone (`{big}`, {fmt(_counter(c, big, 'weight_bytes'))} weight bytes{other}) "
            f"streams its weights at {gbs:.0f} GB/s; reading a buffer of that size as one run goes at "
            f"{_counter(c, streams[1], 'bytes_per_second') / 1e9:.0f} GB/s")
    if max(streams) > 1:
        n = max(streams)
        text += (f", as {n} runs side by side (how the kernel's first pass reads its {n} blocks of 64 outputs) at "
                 f"{_counter(c, streams[n], 'bytes_per_second') / 1e9:.0f} GB/s")
    cut = big + "/inputs64"
    if cut in c:
        text += (f"; cut to 64 inputs (the weights in L1) the layer takes {fmt(_per_call(c, cut))} ns, "
                 f"{100 * _per_call(c, cut) / _per_call(c, big):.0f}% of its whole time for "
                 f"{100 * _counter(c, cut, 'weight_bytes') / _counter(c, big, 'weight_bytes'):.0f}% of its weights "
                 "(quantising the input, the epilogues and the passes' set-up cost the same at any input count)")
    same = name.replace("/single", "/single_same_frame")
    if same not in c:  # registered on the widest path only, like the experiments
        same = f"{name.split('/')[0]}/{big.split('/')[2]}/single_same_frame"
    if same in c and same.split("/")[1] == path:
        text += (f"; the same pose of one frame every call (`{same}`, the database row in cache) takes "
                 f"{fmt(c[same]['ns_per_pose'])} ns: the random row's fetch is "
                 f"{fmt(c[name]['ns_per_pose'] - c[same]['ns_per_pose'])} ns of it")
    return text


def _float_single_reason(c: dict, name: str, fmt) -> str | None:
    path = name.split("/")[1]
    base = [n for n in c if re.match(rf"^experiment/float_layer/{re.escape(path)}/single/\d+/no_zeros$", n)]
    if not base:
        return None
    stem = base[0].rsplit("/", 1)[0]
    got = {k: _counter(c, f"{stem}/{k}", "bytes_per_second") for k in ("no_zeros", "zeros_random", "zeros_last")}
    if None in got.values():
        return None
    rows = _counter(c, f"{stem}/zeros_random", "nonzero_inputs")
    return (f"the layer after the ReLU (`{stem}/...`) reads its weights at {got['no_zeros'] / 1e9:.0f} GB/s with no "
            f"zero input, at {got['zeros_last'] / 1e9:.0f} GB/s when its {fmt(rows)} non-zero rows are the first ones "
            f"(one run), and at {got['zeros_random'] / 1e9:.0f} GB/s when they lie where the network puts them "
            "(at random): the skipped rows break the run the hardware prefetchers follow (software prefetch of the "
            "rows to come measured slower)")


def section(c: dict, limits, best_of, fmt) -> list:
    """limits: report.Limits of the run; best_of, fmt: report.py's."""
    rows, reasons = [], []
    for label, pattern, kind, bound in TARGETS:
        name = _case(c, pattern, best_of)
        if not name:
            continue
        v = c[name]
        arith, stream = limits.pose(name, v)
        limit = arith if kind == "arith" else stream
        if not limit:
            continue
        ns, lo = v["ns_per_pose"], v.get("lo") or v["ns_per_pose"]
        if kind == "arith":
            value, met, want = limit / ns, limit / ns >= bound, f">= {100 * bound:.0f}% of the peak"
            shown, best = f"{100 * value:.0f}% of the peak", f"{100 * limit / lo:.0f}%"
        else:
            value, met, want = ns / limit, ns / limit <= bound, f"<= {bound:.1f}x the stream"
            shown, best = f"{value:.2f}x the stream", f"{lo / limit:.2f}x"
        rows.append(f"| {label} | {name} | {fmt(ns)} | {fmt(limit)} | {shown} | {best} | {want} | "
                    f"{'**met**' if met else 'missed'} |")
        if met:
            continue
        if kind == "arith" and name.startswith("lmm_int8"):
            peak = limits.int8_peak(name)
            why = _int8_batch_reason(c, name.replace("lmm_int8/", "lmm_int8_all/", 1), peak, fmt)
        elif name.startswith("lmm_int8"):
            why = _int8_single_reason(c, name, fmt)
        elif kind == "stream":
            why = _float_single_reason(c, name, fmt)
        else:
            why = None
        if why:
            reasons.append(f"- **{label}** ({shown}): {why}.")
    if not rows:
        return []
    lines = ["## Kernel targets\n",
             "Each target against the suite's own limits in this run: a batch against the arithmetic peak of its "
             "path's instructions (a float32 layer of an int8 network at the FMA peak, its int8 layers at the dot "
             "product's), a single pose against streaming the weights it reads at the measured read bandwidth of "
             "a buffer that size (the limits' table below). Measured: the median repetition, which decides; best: "
             "the fastest repetition (this shared VM moves a case by 10-25% within a run).\n",
             "| target | case | ns per pose | limit (ns) | measured | best | target | |",
             "|---|---|---:|---:|---:|---:|---|---|"]
    lines += rows
    if reasons:
        lines += ["", "What stops the ones missed, measured by the experiments of the same run "
                      "(`experiment/...` in the table below):\n"]
        lines += reasons
    lines.append("")
    lines += experiments_table(c, fmt)
    return lines


def experiments_table(c: dict, fmt) -> list:
    names = [n for n in c if n.startswith("experiment/")]
    if not names:
        return []
    lines = ["### The kernel experiments (bench/experiments.cpp)\n",
             "| case | ns per call | weight bytes | GB/s of weights | GMAC/s |", "|---|---:|---:|---:|---:|"]
    for n in names:
        v = c[n]
        bps, mps = v["counters"].get("bytes_per_second"), v["counters"].get("macs_per_second")
        size = v["counters"].get("weight_bytes") or v["counters"].get("buffer_bytes")
        lines.append(f"| {n} | {fmt(v['ns_per_iteration'])} | {fmt(size)} | "
                     f"{f'{bps / 1e9:.1f}' if bps else '-'} | {f'{mps / 1e9:.1f}' if mps else '-'} |")
    lines.append("")
    return lines
