"""Pictures for people: the loss curve, and original vs reconstructed skeletons side by side
(like Figure 2 of the study)."""
from __future__ import annotations

import csv

import numpy as np

from .posefk import pose_fk


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def loss_curve(loss_csv, out_png) -> None:
    plt = _plt()
    rows = list(csv.DictReader(open(loss_csv)))
    if not rows:
        raise ValueError(f"{loss_csv} has no rows")
    it = np.array([float(r["iteration"]) for r in rows])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    total = np.array([float(r["total"]) for r in rows])
    ax[0].plot(it, total, lw=0.6, alpha=0.4, label="total")
    k = max(1, len(total) // 50)
    ax[0].plot(it[k - 1:], np.convolve(total, np.ones(k) / k, mode="valid"), lw=1.5, label="total (smoothed)")
    ax[0].set_yscale("log")
    ax[0].set_xlabel("iteration")
    ax[0].set_title("training loss")
    ax[0].legend()
    for key in ("loc_pos", "chr_pos", "loc_txy", "chr_txy"):
        if rows[0].get(key):
            v = np.array([float(r[key]) if r[key] else np.nan for r in rows])
            ax[1].plot(it[k - 1:], np.convolve(v, np.ones(k) / k, mode="valid"), label=key)
    ax[1].set_yscale("log")
    ax[1].set_xlabel("iteration")
    ax[1].set_title("terms (L1, metres / matrix units)")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def skeletons(y_true: np.ndarray, y_pred: np.ndarray, parents, frames: list, out_png, title: str = "") -> None:
    """Original (top) and reconstructed (bottom) skeletons for the given frames."""
    skeleton_rows([("original", y_true), ("reconstructed", y_pred)], parents, [(f, f"frame {f}") for f in frames],
                  out_png, title, view=(0, 1), underlay=False)


ROW_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple")


def skeleton_rows(rows: list, parents, columns: list, out_png, title: str = "", view=(2, 1),
                  underlay: bool = True) -> None:
    """One row of skeletons per (label, pose vectors) of `rows`, one column per (frame, caption)
    of `columns`; `view`: the character-space axes drawn (default (2, 1): from the side). With
    `underlay`, every row after the first also draws the first row's pose in grey behind it."""
    plt = _plt()
    n = len(columns)
    fig, axes = plt.subplots(len(rows), n, figsize=(2.8 * n, 2.9 * len(rows)), squeeze=False)
    h, v = view
    for col, (f, caption) in enumerate(columns):
        base = pose_fk(rows[0][1][f:f + 1].astype(np.float64), parents)[1][0]
        for r, (label, y) in enumerate(rows):
            gp = pose_fk(y[f:f + 1].astype(np.float64), parents)[1][0]
            ax = axes[r][col]
            for j, p in enumerate(parents):
                if p < 1:
                    continue
                if underlay and r > 0:
                    ax.plot([base[p, h], base[j, h]], [base[p, v], base[j, v]], color="0.8", lw=3, zorder=1)
                ax.plot([gp[p, h], gp[j, h]], [gp[p, v], gp[j, v]], color=ROW_COLOURS[r % len(ROW_COLOURS)], lw=1.8,
                        zorder=2)
            ax.scatter(gp[1:, h], gp[1:, v], s=5, color="k", zorder=3)
            ax.set_aspect("equal")
            ax.set_xlim(-1.0, 1.0)
            ax.set_ylim(-0.05, 1.95)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{label}\n{caption}" if r == 0 else label, fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def joint_errors(rows: list, out_png, title: str = "error per joint") -> None:
    """Bars of each joint's mean and p99 position error (cm) and rotation error (degrees)."""
    plt = _plt()
    names = [r["joint"] for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(2, 1, figsize=(max(8, 0.45 * len(rows)), 6.5), sharex=True)
    for a, unit, key in ((ax[0], "cm", "cm"), (ax[1], "degrees", "deg")):
        a.bar(x - 0.2, [r[f"mean_{key}"] for r in rows], 0.4, label="mean")
        a.bar(x + 0.2, [r[f"p99_{key}"] for r in rows], 0.4, label="p99")
        a.set_ylabel(f"{'position' if key == 'cm' else 'rotation'} error ({unit})")
        a.legend()
        a.grid(axis="y", alpha=0.3)
    ax[0].set_title(title)
    ax[1].set_xticks(x)
    ax[1].set_xticklabels(names, rotation=60, ha="right")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def joint_errors_pair(a: list, b: list, labels: tuple, marked: set, out_png, title: str = "") -> None:
    """Two runs' per-joint position errors side by side (bars: mean; ticks: p99), the joints in
    `marked` starred (end effectors)."""
    plt = _plt()
    names = [r["joint"] for r in a]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(8, 0.5 * len(names)), 4.5))
    for k, (rows, lab, c) in enumerate(((a, labels[0], "tab:blue"), (b, labels[1], "tab:orange"))):
        off = -0.2 + 0.4 * k
        ax.bar(x + off, [r["mean_cm"] for r in rows], 0.4, color=c, label=f"{lab}: mean")
        ax.scatter(x + off, [r["p99_cm"] for r in rows], marker="_", s=120, color=c, label=f"{lab}: p99")
    for i, n in enumerate(names):
        if n in marked:
            ax.axvspan(i - 0.5, i + 0.5, color="0.92", zorder=0)
    ax.set_xticks(x)
    ax.set_xticklabels([n + (" *" if n in marked else "") for n in names], rotation=60, ha="right")
    ax.set_ylabel("joint position error (cm)")
    ax.set_yscale("log")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def pareto(points: list, raw_ns, reference, target: tuple, out_png) -> None:
    """Single-pose time against mean error: `points` ({row, variant, ns, cm}), the raw lookup
    (at 0 cm), the reference network's (ns, cm) and the target box (ns, cm)."""
    plt = _plt()
    marks = {"f32": ("s", "0.55", "float32"), "int8": ("o", "tab:blue", "int8 (first layer float32)"),
             "int8all": ("^", "tab:red", "all-int8")}
    fig, ax = plt.subplots(figsize=(9, 6))
    xs = [p["ns"] for p in points] + ([raw_ns] if raw_ns else []) + ([reference[0]] if reference else [])
    left = min(xs + [target[0]]) / 2
    ax.fill_between([left, target[0]], 0, target[1], color="tab:green", alpha=0.15,
                    label=f"target: <= {target[0] / 1000:g} us at <= {target[1]:g} cm")
    for v, (m, c, lab) in marks.items():
        pv = [p for p in points if p["variant"] == v]
        ax.scatter([p["ns"] for p in pv], [p["cm"] for p in pv], marker=m, color=c, label=lab, zorder=3)
        if v == "int8all":
            for p in pv:
                ax.annotate(p["row"], (p["ns"], p["cm"]), fontsize=6, xytext=(3, 2), textcoords="offset points")
    if raw_ns:
        ax.scatter([raw_ns], [0.0], marker="*", s=120, color="k", label="raw database lookup (0 cm)", zorder=3)
    if reference:
        ax.scatter([reference[0]], [reference[1]], marker="D", color="tab:purple", zorder=3,
                   label="reference LMM decompressor, float32 (its own data's error)")
    ax.set_xscale("log")
    ax.set_xlim(left, max(xs) * 1.5)
    ax.set_xlabel("time per pose, single pose, best kernel path (ns)")
    ax.set_ylabel("mean joint position error (cm)")
    ax.set_ylim(bottom=-0.05)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    ax.set_title("The study's rows: speed against fidelity", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
