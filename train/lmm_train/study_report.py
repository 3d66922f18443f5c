"""The study's outputs from its rows (study.py): the C++ runtime's times of every model in one
benchmark run, then the tables (markdown + JSON) with the seed spread and what exceeds it, the
study's Figure 2 for FK on and off, the per-joint errors of both, and the Pareto plot."""
from __future__ import annotations

import json
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from . import study
from .errors import UserError

# ../shared/ANCHORS.md: the reference implementation's decompressor, float32, on its own database
# (not ours): mean joint error in cm. Its time comes from our runtime, in the same benchmark run.
REFERENCE_MEAN_CM = 0.96
MOONSHOT_NS, MOONSHOT_CM = 1000.0, 1.0
# The study's Table 1 (Wang 2022): (compressor, decompressor) -> (loss, model MB, ratio).
PAPER = {(5, 3): (2.698, 4.353, 4.261), (5, 4): (2.734, 5.404, 4.011), (5, 5): (3.201, 6.454, 3.791),
         (4, 3): (2.696, 3.303, 4.541), (4, 4): (2.695, 4.353, 4.260), (4, 5): (3.114, 5.404, 4.181),
         (3, 3): (2.727, 2.252, 4.862), (3, 4): (2.667, 3.303, 4.541), (3, 5): (2.963, 4.355, 4.261)}


def label(row: str, variant: str) -> str:
    return f"{row}:{variant}"


# -- times ------------------------------------------------------------------------------------

def bench(binary, work: Path, rows: list, results: dict, holden=None, lmm=None, log=print, rerun=False,
          seconds: float = 0.2) -> dict:
    """Every model of the rows with the first seed (seeds share a shape, so a time) and the raw
    lookup, timed in one run of lmm_bench_models (3 repetitions, the median); WORK/bench.json
    keeps the run, reused unless `rerun` or a model is missing from it."""
    timed = [r for r in rows if r.group != "seed" and r.name in results]
    models = {label(r.name, v): results[r.name][v]["model"] for r in timed for v in study.VARIANTS}
    if holden and lmm and Path(holden).exists():
        ref = work / "holden.lmm"
        if not ref.exists():
            subprocess.run([lmm, "import-holden", holden, ref], check=True, stdout=subprocess.DEVNULL)
        models["reference:f32"] = str(ref)
    out = work / "bench.json"
    if out.exists() and not rerun:
        cached = parse_bench(json.loads(out.read_text()))
        if all(k in cached["times"] for k in models):
            log(f"study: times from {out} (--rebench to measure again)")
            return cached
    if not Path(binary).exists():
        raise UserError(f"{binary}: no benchmark binary (./run build)")
    tmp = out.with_name("bench.json.tmp")
    cmd = [str(binary), "--raw", str(work / "raw.lmm"), *[f"{k}={v}" for k, v in models.items()],
           "--benchmark_repetitions=3", "--benchmark_report_aggregates_only=true", f"--benchmark_min_time={seconds}",
           f"--benchmark_out={tmp}", "--benchmark_out_format=json"]
    log(f"study: timing {len(models)} models in one run ({binary})")
    t = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    tmp.replace(out)
    log(f"study: timed in {time.time() - t:.0f} s -> {out}")
    return parse_bench(json.loads(out.read_text()))


def parse_bench(data: dict) -> dict:
    """{times: {label: {single_ns, batch256_ns (per pose), latent_ns}}, raw_lookup_ns, context} from the
    benchmark's JSON (the medians of its repetitions)."""
    times, raw = {}, None
    for b in data["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        name = b["run_name"]
        ns = b["real_time"] * {"ns": 1.0, "us": 1e3, "ms": 1e6}[b["time_unit"]]
        if name == "raw_lookup/random":
            raw = ns
            continue
        key, case = name.split("/", 1)
        t = times.setdefault(key, {})
        if case == "single":
            t["single_ns"] = ns
        elif case == "latent":
            t["latent_ns"] = ns
        else:
            t["batch256_ns"] = ns / float(b.get("batch", 256))
    return {"times": times, "raw_lookup_ns": raw, "context": data.get("context", {})}


# -- numbers ----------------------------------------------------------------------------------

METRICS = {  # name -> (how to read it from a row's result, unit, format)
    "loss": (lambda r: r["final_loss"], "", "{:.3f}"),
    "mean cm": (lambda r: r["f32"]["mean_joint_error_cm"], "cm", "{:.3f}"),
    "p99 cm": (lambda r: r["f32"]["p99_joint_error_cm"], "cm", "{:.2f}"),
    "max cm": (lambda r: r["f32"]["max_joint_error_cm"], "cm", "{:.1f}"),
    "rotation deg": (lambda r: r["f32"]["mean_rotation_error_deg"], "deg", "{:.2f}"),
    "sliding cm/s": (lambda r: r["f32"]["foot_sliding_cm_s"], "cm/s", "{:.2f}"),
    "end effectors cm": (lambda r: r["f32"]["end_effectors"]["mean_cm"], "cm", "{:.3f}"),
    "int8 mean cm": (lambda r: r["int8"]["mean_joint_error_cm"], "cm", "{:.3f}"),
}


def seed_spread(rows: list, results: dict) -> dict:
    """Per seeded base row: each metric's value per seed and its spread (max - min); and per
    metric the largest spread of any base (what a difference must exceed to mean something)."""
    bases = {}
    for r in rows:
        if r.base in study.SEEDED and r.name in results:
            bases.setdefault(r.base, []).append(results[r.name])
    out = {"bases": {}, "largest": {}}
    for base, rs in bases.items():
        out["bases"][base] = {}
        for m, (get, _, _) in METRICS.items():
            v = [get(x) for x in rs]
            out["bases"][base][m] = {"values": v, "mean": float(np.mean(v)), "spread": float(max(v) - min(v)),
                                     "seeds": len(v)}
    for m in METRICS:
        s = [b[m]["spread"] for b in out["bases"].values() if b[m]["seeds"] > 1]
        out["largest"][m] = max(s) if s else None
    return out


def mean_of(base: str, metric: str, spread: dict, results: dict) -> float:
    """A metric of a row, averaged over its seeds where it has several."""
    b = spread["bases"].get(base)
    return b[metric]["mean"] if b else METRICS[metric][0](results[base])


def beyond(a: float, b: float, limit) -> str:
    if limit is None:
        return "no seed spread measured"
    return "beyond" if abs(a - b) > limit else "within"


def study_mb(r: dict, variant: str) -> float:
    comp = r["compressor_bytes_f32" if variant == "f32" else "compressor_bytes_int8"]
    return (comp + r[variant]["model_bytes"]) / study.MB


def ratios(r: dict, variant: str) -> tuple:
    """The study's ratio (size(x) + size(y)) * frames / (model + (size(x) + size(z)) * frames),
    with the model as the study counts it (Compressor + Decompressor) and as the runtime ships it."""
    v = r[variant]
    comp = r["compressor_bytes_f32" if variant == "f32" else "compressor_bytes_int8"]
    shipped = v["model_bytes"] + v["database_bytes"]
    return v["raw_bytes"] / (shipped + comp), v["raw_bytes"] / shipped


# -- the report -------------------------------------------------------------------------------

def _fmt(v, f="{:.3f}"):
    return "-" if v is None else f.format(v)


def tables(rows: list, results: dict, timings, spread: dict) -> str:
    main = [r for r in rows if r.group != "seed" and r.name in results]
    t = (timings or {}).get("times", {})
    lines = ["| row | C | D | hidden | FK | loss | study MB f32 / int8 | shipped MB f32 / int8 | "
             "ratio (study) f32 / int8 | ratio (shipped) f32 / int8 | the study's loss / MB / ratio |",
             "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in main:
        x = results[r.name]
        p = PAPER.get((r.compressor, r.decompressor)) if r.group == "combination" else None
        rs32, rh32 = ratios(x, "f32")
        rs8, rh8 = ratios(x, "int8")
        lines.append(f"| {r.name} | {r.compressor} | {r.decompressor} | {r.width} | {'on' if r.fk else 'off'} | "
                     f"{x['final_loss']:.3f} | {study_mb(x, 'f32'):.3f} / {study_mb(x, 'int8'):.3f} | "
                     f"{x['f32']['model_bytes'] / study.MB:.3f} / {x['int8']['model_bytes'] / study.MB:.3f} | "
                     f"{rs32:.2f} / {rs8:.2f} | {rh32:.2f} / {rh8:.2f} | "
                     f"{'%.3f / %.3f / %.3f' % p if p else '-'} |")
    lines += ["", "| row | f32 mean / p99 / max cm | int8 mean / p99 / max cm | all-int8 mean / max cm | "
              "rotation deg | foot sliding cm/s | end effectors mean / p99 / max cm | "
              "other joints mean / p99 / max cm | "
              "f32 single / batch ns | int8 single / batch ns | all-int8 single / batch ns |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in main:
        x = results[r.name]
        f, q, a = x["f32"], x["int8"], x["int8all"]
        ee, ot = f["end_effectors"], f["other_joints"]

        def times(v):
            tt = t.get(label(r.name, v), {})
            return f"{_fmt(tt.get('single_ns'), '{:,.0f}')} / {_fmt(tt.get('batch256_ns'), '{:,.0f}')}"
        lines.append(
            f"| {r.name} | {f['mean_joint_error_cm']:.3f} / {f['p99_joint_error_cm']:.2f} / "
            f"{f['max_joint_error_cm']:.1f} | {q['mean_joint_error_cm']:.3f} / {q['p99_joint_error_cm']:.2f} / "
            f"{q['max_joint_error_cm']:.1f} | {a['mean_joint_error_cm']:.3f} / {a['max_joint_error_cm']:.1f} | "
            f"{f['mean_rotation_error_deg']:.2f} | {f['foot_sliding_cm_s']:.2f} | "
            f"{ee['mean_cm']:.3f} / {ee['p99_cm']:.2f} / {ee['max_cm']:.1f} | "
            f"{ot['mean_cm']:.3f} / {ot['p99_cm']:.2f} / {ot['max_cm']:.1f} | "
            f"{times('f32')} | {times('int8')} | {times('int8all')} |")
    lines += ["", "Seeds (" + ", ".join(str(s) for s in study.SEEDS) + "):", "",
              "| row | " + " | ".join(METRICS) + " |", "|---|" + "---:|" * len(METRICS)]
    for base, b in spread["bases"].items():
        cells = []
        for m, (_, _, f) in METRICS.items():
            vals = " / ".join(f.format(v) for v in b[m]["values"])
            cells.append(f"{vals} (spread {f.format(b[m]['spread'])})")
        lines.append(f"| {base} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def findings(rows: list, results: dict, timings, spread: dict, best, cost: dict | None) -> list:
    """The caption: what the rows say, each difference set against the seed spread."""
    out = []
    lim = spread["largest"]
    combos = [study.combination_name(c, d) for c, d in study.COMBINATIONS if study.combination_name(c, d) in results]
    if "c5d3" in results and combos:
        base = mean_of("c5d3", "mean cm", spread, results)
        parts = []
        for n in combos:
            if n == "c5d3":
                continue
            v = mean_of(n, "mean cm", spread, results)
            parts.append(f"{n} {v - base:+.3f} cm ({beyond(v, base, lim['mean cm'])})")
        out.append(f"**Layers.** Mean joint error against c5d3 ({base:.3f} cm; largest seed spread "
                   f"{_fmt(lim['mean cm'])} cm): " + ", ".join(parts) + ".")
        losses = [results[n]["final_loss"] for n in combos]
        out.append(f"**Loss against centimetres.** The final losses of the nine span {min(losses):.3f}-"
                   f"{max(losses):.3f} ({(max(losses) / min(losses) - 1) * 100:.1f}%; the study's span "
                   f"{(3.201 / 2.667 - 1) * 100:.0f}%), their mean errors "
                   f"{min(results[n]['f32']['mean_joint_error_cm'] for n in combos):.3f}-"
                   f"{max(results[n]['f32']['mean_joint_error_cm'] for n in combos):.3f} cm and max errors "
                   f"{min(results[n]['f32']['max_joint_error_cm'] for n in combos):.1f}-"
                   f"{max(results[n]['f32']['max_joint_error_cm'] for n in combos):.1f} cm.")
    if best:
        out.append(f"**Best combination** (lowest float32 mean error, seed {study.SEEDS[0]}): "
                   f"{study.combination_name(*best)}.")
    pairs = [("c5d3", "c5d3-nofk")]
    if best and tuple(best) != study.BASE:
        pairs.append((study.combination_name(*best), study.combination_name(*best) + "-nofk"))
    for on, off in pairs:
        if on not in results or off not in results:
            continue
        parts = []
        for m in ("mean cm", "p99 cm", "max cm", "rotation deg", "sliding cm/s", "end effectors cm"):
            a, b = mean_of(on, m, spread, results), mean_of(off, m, spread, results)
            parts.append(f"{m} {a:{METRICS[m][2][2:-1]}} on, {b:{METRICS[m][2][2:-1]}} off "
                         f"({beyond(a, b, lim[m])} the seed spread)")

        def seeds(n):
            k = spread["bases"][n]["mean cm"]["seeds"] if n in spread["bases"] else 1
            return f"{n}: {k} seeds" if k > 1 else f"{n}: one seed"
        out.append(f"**Forward kinematics in the loss, {on}** ({seeds(on)}, {seeds(off)}; the loss without FK "
                   "lacks the FK terms, so the losses do not compare): " + "; ".join(parts) + ".")
    t = (timings or {}).get("times", {})
    narrow = [r for r in rows if r.group == "narrow" and r.name in results]
    if narrow and "c5d3" in results:
        parts = []
        for r in narrow + [r for r in rows if r.name == "c5d3"]:
            x = results[r.name]
            tt = t.get(label(r.name, "int8all"), {})
            parts.append(f"{r.name} (hidden {r.width}): int8 mean {x['int8']['mean_joint_error_cm']:.3f} cm, "
                         f"all-int8 mean {x['int8all']['mean_joint_error_cm']:.3f} cm"
                         + (f" at {tt['single_ns']:,.0f} ns" if 'single_ns' in tt else ""))
        out.append("**Narrower decompressors.** " + "; ".join(parts) + ".")
    if t:
        cands = []
        for r in rows:
            if r.group == "seed" or r.name not in results:
                continue
            for v in ("int8", "int8all"):
                tt = t.get(label(r.name, v), {})
                if "single_ns" in tt:
                    cands.append((tt["single_ns"], results[r.name][v]["mean_joint_error_cm"], r.name, v))
        if cost:
            out.append("**What a pose costs besides the layers.** A line through the single-pose times of "
                       + ", ".join(cost["rows"]) + " against their multiply-adds: "
                       + "; ".join(f"{v}: {c['fixed_ns']:,.0f} ns fixed + {c['ns_per_kmac']:.2f} ns per 1,000 "
                                   f"multiply-adds" for v, c in cost["variants"].items())
                       + ". The fixed part (fetching and dequantising x and z, normalising, scaling 338 outputs, "
                         "the calls) is what a narrower network cannot remove.")
        hits = [c for c in cands if c[0] <= MOONSHOT_NS and c[1] <= MOONSHOT_CM]
        if hits:
            h = min(hits)
            out.append(f"**Moonshot met:** {h[2]} ({h[3]}) decodes a pose in {h[0]:,.0f} ns at {h[1]:.3f} cm mean.")
        elif cands:
            fast = min(cands)
            good = min([c for c in cands if c[1] <= MOONSHOT_CM], default=None)
            msg = (f"**Moonshot missed** (<= {MOONSHOT_NS:,.0f} ns at <= {MOONSHOT_CM} cm): the fastest row, "
                   f"{fast[2]} ({fast[3]}), takes {fast[0]:,.0f} ns at {fast[1]:.3f} cm")
            if good:
                msg += f"; the fastest under {MOONSHOT_CM} cm, {good[2]} ({good[3]}), {good[0]:,.0f} ns"
            out.append(msg + ".")
    return out


def macs(model_path: str) -> int:
    """The decompressor's multiply-adds per pose (every layer's inputs x outputs)."""
    from . import lmmfile
    net = lmmfile.read(model_path).network("decompressor")
    return int(sum(l.weight.rows * l.weight.cols for l in net.layers))


def fixed_cost(rows: list, results: dict, times: dict) -> dict | None:
    """Least squares of single-pose time against multiply-adds over the rows that differ only in
    the decompressor's width (the narrow rows and c5d3): the intercept is the cost per pose that
    does not shrink with the network."""
    same = [r for r in rows if r.name in results and (r.group == "narrow" or r.name == "c5d3")]
    if len(same) < 2:
        return None
    out = {"rows": [r.name for r in same], "variants": {}}
    for v in study.VARIANTS:
        pts = [(macs(results[r.name][v]["model"]), times.get(label(r.name, v), {}).get("single_ns")) for r in same]
        pts = [(m, ns) for m, ns in pts if ns is not None]
        if len(pts) < 2:
            continue
        slope, intercept = np.polyfit([m for m, _ in pts], [ns for _, ns in pts], 1)
        out["variants"][v] = {"fixed_ns": float(intercept), "ns_per_kmac": float(slope * 1000.0),
                              "points": [{"macs": m, "ns": ns} for m, ns in pts]}
    return out if out["variants"] else None


def _fk_frames(y_true: np.ndarray, joints: int, clips: list) -> list:
    """(frame, why) for Figure 2: the fastest turn, the fastest foot plant (a toe's contact
    starting), and frames spread over the database."""
    from . import layouts
    L = layouts.pose_layout(joints)
    ang = np.abs(layouts.segment(y_true, L, "root_angular_velocity")[:, 1])
    speed = np.linalg.norm(layouts.segment(y_true, L, "root_velocity"), axis=-1)
    contact = layouts.segment(y_true, L, "contacts") > 0.5
    onset = np.zeros(len(y_true), bool)
    for _, s, e in clips:
        onset[s + 1:e] = np.any(contact[s + 1:e] & ~contact[s:e - 1], axis=-1)
    turn = int(np.argmax(ang))
    plant = int(np.argmax(np.where(onset, speed, -1.0)))
    return [(turn, f"fastest turn ({np.degrees(ang[turn]):.0f} deg/s)"),
            (plant, f"foot plant at {speed[plant]:.1f} m/s")]


def figures(out: Path, raw, results: dict) -> list:
    """The FK figures (the study's Figure 2, per-joint errors) against `raw` (raw.lmm, read);
    returns the PNG names written."""
    from . import evaluate, lmmfile, plots
    written = []
    if "c5d3" in results and "c5d3-nofk" in results:
        on = lmmfile.read(results["c5d3"]["f32"]["model"])
        off = lmmfile.read(results["c5d3-nofk"]["f32"]["model"])
        y_true = raw.database.y.dequantised()
        y_on, y_off = evaluate.decompress_all(on), evaluate.decompress_all(off)
        parents = on.skeleton.parents
        pos_on, _ = evaluate.pose_errors(y_on, y_true, parents)
        pos_off, _ = evaluate.pose_errors(y_off, y_true, parents)
        frames = len(y_true)
        per_on, per_off = pos_on.reshape(frames, -1).max(1), pos_off.reshape(frames, -1).max(1)
        picks = _fk_frames(y_true, len(parents), raw.database.clips)
        picks += [(int(np.argmax(per_on)), "FK on's worst frame"), (int(np.argmax(per_off)), "FK off's worst frame")]
        cols = [(f, f"{why}\nframe {f}: on {per_on[f]:.1f} cm, off {per_off[f]:.1f} cm") for f, why in picks]
        plots.skeleton_rows([("original", y_true), ("FK on (c5d3)", y_on), ("FK off (c5d3-nofk)", y_off)], parents,
                            cols, out / "fk_figure2.png",
                            title="The study's Figure 2 on our data: original, and the reconstructions trained with "
                                  "and without forward kinematics in the loss (side view; grey: the original)")
        plots.joint_errors_pair(results["c5d3"]["f32"]["per_joint"], results["c5d3-nofk"]["f32"]["per_joint"],
                                ("FK on", "FK off"), set(results["c5d3"]["f32"]["end_effectors"]["joints"]),
                                out / "fk_joints.png", title="c5d3, float32: error per joint with and without FK in "
                                                             "the loss (* end effectors)")
        written += ["fk_figure2.png", "fk_joints.png"]
    return written


def pareto(out: Path, rows: list, results: dict, timings) -> bool:
    from . import plots
    if not timings:
        return False
    t = timings["times"]
    points = []
    for r in rows:
        if r.group == "seed" or r.name not in results:
            continue
        for v in study.VARIANTS:
            tt = t.get(label(r.name, v), {})
            if "single_ns" in tt:
                points.append({"row": r.name, "variant": v, "ns": tt["single_ns"],
                               "cm": results[r.name][v]["mean_joint_error_cm"]})
    ref = t.get("reference:f32", {}).get("single_ns")
    plots.pareto(points, timings.get("raw_lookup_ns"), (ref, REFERENCE_MEAN_CM) if ref else None,
                 (MOONSHOT_NS, MOONSHOT_CM), out / "pareto.png")
    return True


def machine() -> str:
    cpu = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os
    return f"{cpu or platform.processor()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def write(out: Path, work: Path, database: Path, schedule_name: str, schedule: tuple, rows: list, results: dict,
          best, timings, log=print) -> None:
    out.mkdir(parents=True, exist_ok=True)
    from . import lmmfile
    raw = lmmfile.read(work / "raw.lmm")
    spread = seed_spread(rows, results)
    pngs = figures(out, raw, results)
    if pareto(out, rows, results, timings):
        pngs.append("pareto.png")
    cost = fixed_cost(rows, results, timings["times"]) if timings else None
    table = tables(rows, results, timings, spread)
    caption = findings(rows, results, timings, spread, best, cost)
    ctx = (timings or {}).get("context", {})
    frames = raw.database.frames
    head = [
        "# The study, rerun (train/lmm_train/study.py; `./run study`)", "",
        f"Schedule **{schedule_name}**: {schedule[0]} iterations per row, lr x0.99 every {schedule[1]} "
        f"(AdamW, lr 1e-3, weight decay 1e-3, batch 32: the study's optimiser), latent 32, on `{database.name}` "
        f"({frames:,} frames). "
        f"Machine: {machine()}.",
        f"Times: the C++ runtime, {ctx.get('kernel_path', '-')} path, median of 3 repetitions in one run of "
        "lmm_bench_models; single = one pose (`decompress_frame`), batch = per pose in batches of 256. "
        "Errors: every joint of every database frame, in character space; rotation, foot sliding (toes' "
        "speed while the data says they are in contact) and the end effectors (the skeleton's leaves: hands, "
        "toes, head) from the float32 model.",
        "Layers counted as the study counts them (with the input and the output layer): C = Compressor, "
        "D = Decompressor; hidden = the Decompressor's hidden width (the Compressor's: the combinations' width). "
        "MB = 10^6 bytes; "
        "study MB = Compressor + Decompressor (the study's definition; int8: a byte per weight), shipped MB = "
        "the Decompressor the runtime loads. int8 = int8 weights with the first layer float32 and x, z stored as "
        "int8 (`export --compact`); all-int8 = every layer int8 too (`--all-int8`). The ratio is the study's "
        "formula, (size(x) + size(y)) * frames / (model + (size(x) + size(z)) * frames).", ""]
    text = "\n".join(head) + "\n" + table + "\n\n" + "\n\n".join(caption) + "\n\n" + \
        "\n".join(f"![{p}]({p})" for p in pngs) + "\n"
    _atomic(out / "study.md", text)
    slim = {}
    for n, r in results.items():
        keep = n in ("c5d3", "c5d3-nofk")
        slim[n] = {k: ({kk: vv for kk, vv in v.items() if keep or kk != "per_joint"} if isinstance(v, dict) else v)
                   for k, v in r.items()}
    _atomic(out / "study.json", json.dumps({"schedule": {"name": schedule_name, "iterations": schedule[0],
                                                         "decay_every": schedule[1]},
                                            "database": database.name, "machine": machine(),
                                            "date": time.strftime("%Y-%m-%d"), "best": best, "rows": slim,
                                            "seed_spread": spread, "timings": timings, "findings": caption,
                                            "fixed_cost": cost},
                                           indent=1) + "\n")
    log(f"study: {out / 'study.md'}, study.json, " + ", ".join(pngs))


def _atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
