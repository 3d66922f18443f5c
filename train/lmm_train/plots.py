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
    """Original (left) and reconstructed (right) skeletons for the given frames."""
    plt = _plt()
    n = len(frames)
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.6), squeeze=False)
    for col, f in enumerate(frames):
        for row, (y, label) in enumerate(((y_true, "original"), (y_pred, "reconstructed"))):
            _, gp = pose_fk(y[f:f + 1].astype(np.float64), parents)
            gp = gp[0]
            ax = axes[row][col]
            for j, p in enumerate(parents):
                if p >= 1:
                    ax.plot([gp[p, 0], gp[j, 0]], [gp[p, 1], gp[j, 1]],
                            color="tab:blue" if row == 0 else "tab:red", lw=2)
            ax.scatter(gp[1:, 0], gp[1:, 1], s=6, color="k")
            ax.set_aspect("equal")
            ax.set_xlim(-1.0, 1.0)
            ax.set_ylim(-0.05, 1.95)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{label}\nframe {f}", fontsize=8)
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
