"""The rate-distortion report: bench/results/rate_distortion.md (the tables and the targets),
rate_distortion.json (one object per row) and rate_distortion.png (the curves with ACL's points)."""
from __future__ import annotations

import json
import time
from pathlib import Path

from . import ratedist

ERRORS = (("mean", "mean_joint_error_cm"), ("p99", "p99_joint_error_cm"), ("max", "max_joint_error_cm"))


def _f(v, fmt="{:.2f}"):
    return "-" if v is None else fmt.format(v)


def with_times(rows: list, times: dict | None) -> list:
    """Each row with ns_per_pose (single pose, decompress_frame), batch256_ns_per_pose and
    latent_ns (the latent alone) of its own model."""
    t = (times or {}).get("times", {})
    out = []
    for r in rows:
        tt = t.get(f"{r['dataset']}.{r['variant']}", {})
        out.append({**r, "ns_per_pose": tt.get("single_ns"), "batch256_ns_per_pose": tt.get("batch256_ns"),
                    "latent_ns": tt.get("latent_ns")})
    return out


def targets(rows: list) -> list:
    """Per target (bytes, mean, max): the best row that meets it, else the closest miss."""
    out = []
    for bytes_max, mean_max, max_max in ratedist.TARGETS:
        fits = [r for r in rows if r["pose_bytes_per_frame"] <= bytes_max]
        ok = [r for r in fits if r["mean_joint_error_cm"] <= mean_max and
              (max_max is None or r["max_joint_error_cm"] <= max_max)]
        pick = min(ok or fits or rows, key=lambda r: (r["max_joint_error_cm"] if max_max else
                                                      r["mean_joint_error_cm"]))
        out.append({"bytes": bytes_max, "mean_cm": mean_max, "max_cm": max_max, "met": bool(ok), "row": pick})
    return out


def table(rows: list) -> list:
    lines = ["| scheme | variant | keys every | bits per key | weights | pose B/frame | x B/frame | mean cm | "
             "p99 cm | max cm | ns per pose | batch 256 ns | latent ns |",
             "|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(rows, key=lambda r: (r["scheme"], r["pose_bytes_per_frame"])):
        every = (f"adaptive, {r['adaptive_tolerance_cm']:g} cm" if r.get("adaptive_tolerance_cm") else
                 r["stride"] or "every frame")
        lines.append(f"| {r['scheme']} | {r['variant']} | {every} | "
                     f"{_f(r['bits_per_key'], '{}')} | {r['weights']} | {r['pose_bytes_per_frame']:.2f} | "
                     f"{r['x_bytes_per_frame']:.2f} | {r['mean_joint_error_cm']:.3f} | {r['p99_joint_error_cm']:.2f} | "
                     f"{r['max_joint_error_cm']:.2f} | {_f(r['ns_per_pose'], '{:,.0f}')} | "
                     f"{_f(r['batch256_ns_per_pose'], '{:,.0f}')} | {_f(r['latent_ns'], '{:,.0f}')} |")
    return lines


def acl_table() -> list:
    lines = ["| ACL precision | pose B/frame | mean cm | p99 cm | max cm | ns per pose |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, b, mean, p99, mx, ns in ratedist.ACL:
        lines.append(f"| {name} | {b} | {mean} | {p99} | {mx} | {_f(ns, '{:,}')} |")
    return lines


def entropy_lines(rows: list) -> list:
    lines = ["| data set | variant | packed keys B | zstd -19 of them | zstd -19 of key deltas | order-0 entropy "
             "of deltas |", "|---|---|---:|---:|---:|---:|"]
    for r in rows:
        e = r.get("entropy_coding")
        if e and r["variant"].endswith("refined"):
            lines.append(f"| {r['dataset']} | {r['variant']} | {e['packed_bytes']:,} | "
                         f"{_f(e['zstd19_packed_bytes'], '{:,}')} | {_f(e['zstd19_delta_bytes'], '{:,}')} | "
                         f"{e['order0_delta_bytes']:,} |")
    return lines


def frontier(points: list) -> list:
    """The lower envelope of (bytes, error) points: each point that no point with fewer bytes beats."""
    out = []
    for b, e in sorted(points):
        if not out or e < out[-1][1]:
            out.append((b, e))
    return out


def figure(rows: list, out_png: Path) -> None:
    from .plots import _plt
    plt = _plt()
    sets = list(ratedist.DATASETS)
    fig, axes = plt.subplots(len(sets), 3, figsize=(15, 4.6 * len(sets) + 1.5), squeeze=False)
    schemes = sorted({r["scheme"] for r in rows})
    colours = plt.get_cmap("tab20")
    for i, d in enumerate(sets):
        for j, (label, key) in enumerate(ERRORS):
            ax = axes[i][j]
            mine = [r for r in rows if r["dataset"] == d]
            for k, s in enumerate(schemes):
                pts = [(r["pose_bytes_per_frame"], r[key]) for r in mine if r["scheme"] == s]
                if pts:
                    ax.scatter(*zip(*pts), s=18, color=colours(k % 20), label=s, zorder=2)
            best = frontier([(r["pose_bytes_per_frame"], r[key]) for r in mine])
            ax.plot(*zip(*best), color="tab:red", lw=2, label="lmm: the best of every scheme", zorder=3)
            if d == "acl4":
                ax.plot([a[1] for a in ratedist.ACL], [a[2 + j] for a in ratedist.ACL], marker="s", ms=5, color="k",
                        ls="--", label="ACL (7 precisions)", zorder=3)
                for b, mean, mx in ratedist.TARGETS:
                    bound = mean if j == 0 else (mx if j == 2 else None)
                    if bound is not None:
                        ax.fill_between([1, b], 0, bound, color="tab:green", alpha=0.1)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlim(left=min(r["pose_bytes_per_frame"] for r in mine) * 0.8)
            ax.set_xlabel("pose bytes per frame (latents + amortised decompressor)")
            ax.set_ylabel(f"{label} joint position error (cm)")
            ax.set_title(f"{ratedist.DATASETS[d]}: {label}", fontsize=9)
            ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7)
    fig.suptitle("Rate-distortion: lmm's latent storage schemes against ACL (green: the targets on ACL's takes)",
                 fontsize=11)
    fig.tight_layout(rect=(0, 0.1, 1, 0.97))
    fig.savefig(out_png, dpi=100)
    plt.close(fig)


def write(out: Path, rows: list, times: dict | None, prepared: dict, args, log=print) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rows = with_times(rows, times)
    by_set = {d: [r for r in rows if r["dataset"] == d] for d in ratedist.DATASETS}
    lines = ["# Rate-distortion: lmm against ACL\n",
             f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} by `./run rate-distortion` "
             "(`lmm_train rate-distortion`, train/lmm_train/ratedist.py). Errors: `lmm compare` (the C++ runtime), "
             "global joint positions in character space, every joint of every frame (the simulation bone excluded), "
             "as ACL's points in `../shared/ANCHORS.md` were measured. Pose bytes per frame: the stored latents plus "
             "the decompressor's parameters, divided by the data set's frames; the features x, which any matcher "
             "stores, are reported apart (int8). Times: `lmm_bench_models`, medians of 3 repetitions, one core, best "
             "kernel path, every model in one run: ns per pose = one `decompress_frame` of a random frame (the "
             "latent's fetch and interpolation and any correction included), latent ns = the latent alone.\n",
             f"Base fit: `{prepared['base']}` (float, latent 32, decompressor 59-512-338); fine-tunes: "
             f"{args.iterations} iterations of `finetune-keys` each; refinement: {ratedist.REFINE_STEPS} passes of "
             "`export --refine-keys`.\n", "## Targets\n"]
    for t in targets(by_set["acl4"]):
        r = t["row"]
        cond = f"<= {t['bytes']:g} B/frame with mean <= {t['mean_cm']:g} cm" + (
            f" and max <= {t['max_cm']:g} cm" if t["max_cm"] else "")
        lines.append(f"- {cond} (ACL's takes): **{'met' if t['met'] else 'missed'}** by `{r['variant']}`: "
                     f"{r['pose_bytes_per_frame']:.2f} B/frame, mean {r['mean_joint_error_cm']:.3f} cm, "
                     f"p99 {r['p99_joint_error_cm']:.2f}, max {r['max_joint_error_cm']:.2f} cm.")
    for d, rs in by_set.items():
        lines += ["", f"## {ratedist.DATASETS[d]}: {rs[0]['frames']:,} frames\n", *table(rs)]
    lines += ["", "## ACL on the same four takes (../shared/ANCHORS.md)\n", *acl_table(),
              "", "## Entropy coding of the keys, measured (not used by the runtime)\n",
              "A frame must decode without decoding its clip, so the runtime reads fixed-width fields; these are "
              "what general and ideal coders would take off the refined variants' packed keys.\n",
              *entropy_lines(rows), "", "![rate-distortion](rate_distortion.png)"]
    text = "\n".join(lines) + "\n"
    for name, content in (("rate_distortion.md", text),
                          ("rate_distortion.json", json.dumps({"rows": rows, "acl": [
                              dict(zip(("precision", "pose_bytes_per_frame", "mean_joint_error_cm",
                                        "p99_joint_error_cm", "max_joint_error_cm", "ns_per_pose"), a))
                              for a in ratedist.ACL], "targets": targets(by_set["acl4"]),
                              "raw_lookup_ns": (times or {}).get("raw_lookup_ns")}, indent=1) + "\n")):
        tmp = out / (name + ".tmp")
        tmp.write_text(content)
        tmp.replace(out / name)
    png = out / "rate_distortion.png"
    figure(rows, png.with_name("rate_distortion.tmp.png"))
    png.with_name("rate_distortion.tmp.png").replace(png)
    log(f"rate-distortion: {out / 'rate_distortion.md'}, .json, .png")
    print(text)
