"""The benchmark report's two pictures (bench/report.py): latency.png, time per pose against
batch size (one colour per kernel path, one line style per precision), and
rate_distortion_mean.png, pose bytes per frame against mean joint error (lmm's rate-distortion
rows on ACL's four takes beside ACL's points)."""
from __future__ import annotations

import re
from pathlib import Path

# Kernel paths in the order of their width; a path not listed here gets the next free colour.
PATHS = ("scalar", "sse2", "sse4.1", "avx2", "avxvnni", "avx512", "avx512vnni", "eigen")
STYLES = {"float32": ("-", "o"), "int8": ("--", "s")}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def latency_series(c: dict) -> dict:
    """(path, precision) -> sorted [(batch, median ns, fastest ns, slowest ns)] of the decompressor's
    cases: lmm's batches (batch/1 stands for the single pose: the same kernel) and Eigen's."""
    series = {}
    for name, v in c.items():
        m = re.match(r"^(lmm|lmm_int8|peer)/([^/]+)/(batch/(\d+)|single)$", name)
        if not m or (m.group(1) == "peer" and m.group(2) != "eigen"):
            continue
        if m.group(3) == "single" and m.group(1) != "peer":
            continue
        n = int(m.group(4)) if m.group(4) else 1
        precision = "int8" if m.group(1) == "lmm_int8" else "float32"
        lo = v.get("lo") if v.get("lo") is not None else v["ns_per_pose"]
        hi = v.get("hi") if v.get("hi") is not None else v["ns_per_pose"]
        series.setdefault((m.group(2), precision), []).append((n, v["ns_per_pose"], lo, hi))
    return {k: sorted(pts) for k, pts in series.items()}


def latency(c: dict, acl: tuple, png: Path) -> None:
    """c: report.cases(); acl: ratedist.ACL (precision, bytes, mean, p99, max, ns or None)."""
    plt = _plt()
    from matplotlib.lines import Line2D
    series = latency_series(c)
    paths = [p for p in PATHS if any(k[0] == p for k in series)]
    paths += sorted({k[0] for k in series} - set(paths))
    cmap = plt.get_cmap("tab10")
    free = [i for i in range(10) if i != 7]  # tab10's grey is the references'
    colour = {p: cmap(free[i % len(free)]) for i, p in enumerate(paths)}
    fig, ax = plt.subplots(figsize=(10, 5.2))
    for (path, precision), pts in sorted(series.items()):
        ls, marker = STYLES[precision]
        xs = [p[0] for p in pts]
        ax.plot(xs, [p[1] for p in pts], ls=ls, marker=marker, ms=4, lw=1.6, color=colour[path])
        if len(pts) > 1:
            ax.fill_between(xs, [p[2] for p in pts], [p[3] for p in pts], color=colour[path], alpha=0.12, lw=0)
    refs = []
    for name, label, style in (("peer/holden_loop/single", "reference LMM loop, one pose", "-."),
                               ("raw_lookup/random", "raw lookup of y, one pose", ":")):
        if name in c:
            ax.axhline(c[name]["ns_per_pose"], ls=style, color="0.35", lw=1.2)
            refs.append(Line2D([], [], ls=style, color="0.35", label=label))
    acl_ns = [a[5] for a in acl if a[5]]
    if acl_ns:
        ax.axhspan(min(acl_ns), max(acl_ns), color="0.6", alpha=0.3, lw=0)
        refs.append(plt.Rectangle((0, 0), 1, 1, color="0.6", alpha=0.3,
                                  label="ACL decompression (ANCHORS.md,\nnot this run)"))
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    batches = sorted({p[0] for pts in series.values() for p in pts})
    if batches:
        ax.set_xticks(batches)
        ax.set_xticklabels([str(b) for b in batches])
        ax.set_xlim(batches[0] / 1.3, batches[-1] * 1.3)
    ax.set_xlabel("characters per call (batch)")
    ax.set_ylabel("ns per pose (median; band: fastest to slowest repetition)")
    ax.set_title("Decompression time per pose, one core")
    ax.grid(alpha=0.3, which="both")
    path_handles = [Line2D([], [], color=colour[p], lw=3, label=p if p != "eigen" else "Eigen (peer)") for p in paths]
    style_handles = [Line2D([], [], color="k", ls=ls, marker=m, ms=4, label=prec) for prec, (ls, m) in STYLES.items()
                     if any(k[1] == prec for k in series)]
    first = ax.legend(handles=path_handles, title="kernel path", loc="upper left", bbox_to_anchor=(1.02, 1.0),
                      fontsize=8, title_fontsize=8, frameon=False, alignment="left")
    ax.add_artist(first)
    second = ax.legend(handles=style_handles, title="precision", loc="upper left", bbox_to_anchor=(1.02, 0.52),
                       fontsize=8, title_fontsize=8, frameon=False, alignment="left")
    ax.add_artist(second)
    if refs:
        ax.legend(handles=refs, title="references", loc="upper left", bbox_to_anchor=(1.02, 0.3), fontsize=8,
                  title_fontsize=8, frameon=False, alignment="left")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def rate_distortion(rows: list, ratedist, png: Path) -> None:
    """rows: rate_distortion.json's rows; ratedist: lmm_train.ratedist (ACL's points, the targets)."""
    from lmm_train.ratedist_report import frontier
    plt = _plt()
    mine = [r for r in rows if r["dataset"] == "acl4" and r.get("mean_joint_error_cm")]
    fig, ax = plt.subplots(figsize=(10, 5.2))
    for b, mean, _ in ratedist.TARGETS:
        ax.fill_between([1, b], 1e-4, mean, color="tab:green", alpha=0.1, lw=0)
    targets = "\n".join(f"<= {b:g} B/frame, mean <= {mean:g} cm" for b, mean, _ in ratedist.TARGETS)
    ax.fill_between([], [], color="tab:green", alpha=0.2, lw=0, label=f"the targets:\n{targets}")
    if mine:
        pts = [(r["pose_bytes_per_frame"], r["mean_joint_error_cm"]) for r in mine]
        ax.scatter(*zip(*pts), s=16, color="tab:red", alpha=0.35, lw=0, label=f"lmm: every variant ({len(pts)})")
        best = frontier(pts)
        ax.plot(*zip(*best), color="tab:red", marker="o", ms=4, lw=2, label="lmm: the best at each size")
    acl = ratedist.ACL
    ax.plot([a[1] for a in acl], [a[2] for a in acl], color="k", marker="s", ms=5, ls="--", label="ACL 2.1.99")
    for a in acl:
        ax.annotate(a[0], (a[1], a[2]), xytext=(5, 2), textcoords="offset points", fontsize=7)
    xs = [a[1] for a in acl] + [r["pose_bytes_per_frame"] for r in mine]
    ys = [a[2] for a in acl] + [r["mean_joint_error_cm"] for r in mine]
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(min(xs) / 1.3, max(xs) * 1.3)
    ax.set_ylim(min(ys) / 1.5, max(ys) * 1.5)
    ax.set_xlabel("pose bytes per frame (stored latents + amortised decompressor; ACL: its compressed clip)")
    ax.set_ylabel("mean joint position error (cm)")
    ax.set_title("Rate-distortion on ACL's four LaFAN1 takes: lmm against ACL")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
