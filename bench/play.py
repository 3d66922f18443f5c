"""./run play: the shipped pad scripts (tools/scripts/*.json) through `lmm play`, basic and learned
side by side on the same database, as BVH, per-frame JSON, a top-down picture of where each
character went against where the pad asked it to go, and a Markdown table. With --crowd and
--memory-raw it also runs bench/characters.cpp (lmm_characters): a crowd's frames per second and
the peak memory of a process serving one character, against database size.

    python3 bench/play.py --lmm build/tools/lmm --raw raw.lmm --model model.lmm [--int8 model_int8.lmm]
                          --out DIR [--crowd build/bench/lmm_characters] [--memory-raw R.lmm ...]
                          [--memory-model M.lmm ...] [--search build/bench/lmm_bench_search]
"""
from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "tools" / "scripts"


def run(cmd: list, log) -> str:
    log("$ " + " ".join(str(c) for c in cmd))
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"play: {cmd[0]} failed ({p.returncode}):\n{p.stderr.strip()}")
    return p.stdout


def play_all(args, out: Path, log) -> list:
    """One row per (script, case): the stats JSON of lmm play, without its per-frame array."""
    cases = [("basic", args.raw, "basic", None), ("learned float32", args.model, "learned", args.raw)]
    if args.int8:
        cases.append(("learned int8", args.int8, "learned", args.raw))
    rows = []
    for script in sorted(SCRIPTS.glob("*.json")):
        for name, model, mode, beside in cases:
            tag = f"{script.stem}_{name.replace(' ', '_')}"
            run([args.lmm, "play", model, "--input", script, "--mode", mode,
                 "--out", out / f"{tag}.bvh", "--stats", out / f"{tag}.json"], log)
            stats = json.loads((out / f"{tag}.json").read_text())
            stats.pop("per_frame")  # it stays in DIR/<script>_<case>.json
            stats["case"], stats["script_file"] = name, script.stem
            if beside:
                # A second run for the distance from a basic character: its database reads share the
                # caches, so the times above come from the run without it (the motion is the same).
                run([args.lmm, "play", model, "--input", script, "--mode", mode, "--beside", beside,
                     "--stats", out / f"{tag}_beside.json"], log)
                with_basic = json.loads((out / f"{tag}_beside.json").read_text())
                for key in ("beside", "pose_distance_cm", "pose_distance_max_cm"):
                    stats[key] = with_basic[key]
            rows.append(stats)
    return rows


def picture(rows: list, out: Path) -> Path | None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    scripts = sorted({r["script_file"] for r in rows})
    fig, axes = plt.subplots(1, len(scripts), figsize=(6 * len(scripts), 6), squeeze=False)
    colours = {"basic": "tab:blue", "learned float32": "tab:orange", "learned int8": "tab:green"}
    for ax, script in zip(axes[0], scripts):
        for r in rows:
            if r["script_file"] != script:
                continue
            frames = json.loads((out / f"{script}_{r['case'].replace(' ', '_')}.json").read_text())["per_frame"]
            xs, zs = [f["x"] for f in frames], [f["z"] for f in frames]
            ax.plot(xs, zs, color=colours.get(r["case"], "black"), label=f"{r['case']} "
                    f"({r['trajectory_error_cm']['mean']:.0f} cm from the pad's path)")
            hits = [i for i, f in enumerate(frames) if f["transitioned"]]
            ax.scatter([xs[i] for i in hits], [zs[i] for i in hits], s=4, color=colours.get(r["case"], "black"))
        ax.set_title(rows[[r["script_file"] for r in rows].index(script)]["script"], fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("lmm play: the root's path from above (dots: transitions)")
    fig.tight_layout()
    path = out / "play.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def table(rows: list) -> list:
    lines = ["| script | mode | tick p50 (us) | tick p99 (us) | search/project p99 (us) | transitions/s | "
             "trajectory error mean / max (cm) | facing error mean (deg) | velocity error mean (m/s) | "
             "foot sliding mean / p50 (cm/s) | pose vs basic mean (cm) | memory besides the character (bytes) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        pose = f"{r['pose_distance_cm']['mean']:.1f}" if "pose_distance_cm" in r else "-"
        lines.append(
            f"| {r['script_file']} | {r['case']} | {r['tick_us']['p50']:.1f} | {r['tick_us']['p99']:.1f} | "
            f"{r['search_us']['p99']:.1f} | {r['transitions_per_second']:.2f} | "
            f"{r['trajectory_error_cm']['mean']:.1f} / {r['trajectory_error_cm']['max']:.1f} | "
            f"{r['facing_error_deg']['mean']:.1f} | {r['velocity_error_mps']['mean']:.2f} | "
            f"{r['foot_sliding_cmps']['mean']:.1f} / {r['foot_sliding_cmps']['p50']:.1f} | {pose} | "
            f"{r['shared_bytes']:,.0f} |")
    return lines


def label(path: str) -> str:
    """folder/name: the files of a comparison are often all called model.lmm."""
    p = Path(path)
    return f"{p.parent.name}/{p.name}" if p.parent.name else p.name


def cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def crowd_tables(c: dict) -> list:
    lines = [f"### {c['count']} characters in one process, one core ({c['frames']} frames after a second's warm-up)",
             "", "| case | network calls | kernel path | crowd frames/s | "
             "us per character per frame: mean / p50 / p99 |",
             "|---|---|---|---:|---:|"]
    for r in c["crowd"]:
        calls = "batched (one per network)" if r["batched"] else "one character at a time"
        lines.append(f"| {r['case']} | {calls} | {r['kernel_path']} | {r['crowd_fps']:.1f} | "
                     f"{r['us_per_character_frame']:.2f} / {r['p50_us_per_character_frame']:.2f} / "
                     f"{r['p99_us_per_character_frame']:.2f} |")
    if c["memory"]:
        lines += ["", "### Peak resident memory of a process serving one character (above an empty process)", "",
                  "| mode | file | database frames | file bytes | peak RSS (MiB) |", "|---|---|---:|---:|---:|"]
        for r in c["memory"]:
            lines.append(f"| {r['mode']} | {label(r['file'])} | {r['frames']:,} | {r['file_bytes']:,} | "
                         f"{r['peak_rss_bytes'] / 2**20:.2f} |")
        basic = [r for r in c["memory"] if r["mode"] == "basic"]
        learned = [r for r in c["memory"] if r["mode"] == "learned"]
        if basic and learned:
            big = max(basic, key=lambda r: r["frames"])
            lines.append("")
            for r in learned:
                lines.append(f"Basic on the largest database ({big['frames']:,} frames) over learned "
                             f"`{label(r['file'])}`: "
                             f"{big['peak_rss_bytes'] / r['peak_rss_bytes']:.1f}x the peak memory, "
                             f"{big['file_bytes'] / r['file_bytes']:.1f}x the file bytes.")
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--lmm", required=True, help="the lmm command (build/tools/lmm)")
    p.add_argument("--raw", required=True, help="raw.lmm: database x and y (basic mode)")
    p.add_argument("--model", required=True, help="model.lmm with decompressor, stepper and projector (learned)")
    p.add_argument("--int8", help="the same model with int8 networks (learned int8)")
    p.add_argument("--out", required=True, help="folder for the BVH, JSON, play.png and play.md")
    p.add_argument("--crowd", help="lmm_characters: also time a crowd and measure memory")
    p.add_argument("--count", type=int, default=256, help="characters in the crowd (default 256)")
    p.add_argument("--memory-raw", nargs="*", default=[], help="raw.lmm files to measure basic memory on")
    p.add_argument("--memory-model", nargs="*", default=[], help="model files to measure learned memory on")
    p.add_argument("--results", help="also copy play.md, play.png and the summaries into this folder (bench/results)")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()

    def log(s):
        print(s, file=sys.stderr, flush=True)
    rows = play_all(args, out, log)
    lines = ["# lmm play: basic and learned motion matching on the shipped pad scripts", "",
             f"Machine: {cpu()}, {time.strftime('%Y-%m-%d')}. "
             f"Basic: `{label(args.raw)}`; learned: `{label(args.model)}`"
             + (f" and `{label(args.int8)}`" if args.int8 else "") + ". One character, 60 Hz, times from the "
             "character's own clock reads (one core, no other load); trajectory error: the character's root against "
             "the controller's simulated root; foot sliding: horizontal toe speed while in contact; pose vs basic: "
             "mean joint distance in character space from a basic character on the same pad.", ""]
    lines += table(rows)
    png = picture(rows, out)
    if png:
        lines += ["", f"![paths]({png.name})"]
    if args.crowd:
        cmd = [args.crowd, "--raw", args.raw, "--model", args.model, "--count", args.count]
        if args.int8:
            cmd += ["--int8", args.int8]
        for r in args.memory_raw:
            cmd += ["--memory-raw", r]
        for m in args.memory_model:
            cmd += ["--memory-model", m]
        crowd = json.loads(run(cmd, log))
        (out / "crowd.json").write_text(json.dumps(crowd, indent=1))
        lines += [""] + crowd_tables(crowd)
    text = "\n".join(lines) + "\n"
    (out / "play.md").write_text(text)
    (out / "play.json").write_text(json.dumps(rows, indent=1))
    if args.results:
        res = Path(args.results)
        res.mkdir(parents=True, exist_ok=True)
        for name in ("play.md", "play.json", "play.png", "crowd.json"):
            if (out / name).exists():
                shutil.copyfile(out / name, res / name)
    print(text)
    log(f"play: {len(rows)} runs in {time.time() - t0:.0f} s; outputs in {out} (play.md, play.png, *.bvh, *.json)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
