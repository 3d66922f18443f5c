"""The benchmark report (bench/report.py, bench/report_plots.py) rewritten from a small synthetic
Google Benchmark JSON with repetitions: the headline table, every case's spread, the legend, no
empty metadata field, no absolute path from the machine, and both pictures written."""
import importlib.util
import json
import re
import statistics
import subprocess
import sys

from conftest import REPO

REPORT = REPO / "bench" / "report.py"
MACS = 203264.0
# name -> (batch, ns per iteration of each repetition); the limits' values are rates.
TIMED = {
    "raw_lookup/random": (1, [900.0, 800.0, 1000.0]),
    "lmm/scalar/single": (1, [40000.0, 41000.0, 39000.0]),
    "lmm/avx2/single": (1, [7000.0, 7500.0, 6500.0]),
    "lmm/avx2/single_dense": (1, [7600.0, 7700.0, 7800.0]),
    "lmm/scalar/batch/1": (1, [40000.0, 40500.0, 39500.0]),
    "lmm/scalar/batch/256": (256, [256 * 70000.0, 256 * 71000.0, 256 * 69000.0]),
    "lmm/avx2/batch/1": (1, [7100.0, 7200.0, 7000.0]),
    "lmm/avx2/batch/8": (8, [8 * 5500.0, 8 * 5600.0, 8 * 5400.0]),
    "lmm/avx2/batch/256": (256, [256 * 4800.0, 256 * 4900.0, 256 * 4700.0]),
    "lmm_int8/avx2/single": (1, [4400.0, 4500.0, 4600.0]),
    "lmm_int8/avx2/batch/1": (1, [3900.0, 4000.0, 3800.0]),
    "lmm_int8/avx2/batch/8": (8, [8 * 3700.0, 8 * 3600.0, 8 * 3800.0]),
    "lmm_int8/avx2/batch/256": (256, [256 * 4000.0, 256 * 4100.0, 256 * 3900.0]),
    "peer/holden_loop/single": (1, [9800.0, 9900.0, 9700.0]),
    "peer/eigen/single": (1, [10600.0, 10700.0, 10500.0]),
    "peer/eigen/batch/8": (8, [8 * 9000.0, 8 * 9100.0, 8 * 8900.0]),
    "peer/eigen/batch/256": (256, [256 * 3400.0, 256 * 3300.0, 256 * 3500.0]),
}
# The all-int8 twin's cases and the kernel experiments: name -> (batch, ns per iteration, counters).
INT8_MACS_FLOAT_FIRST = 172_544.0  # 512 x 337: the float32-first network's int8 multiply-adds
EXTRA = {
    "lmm_int8_all/avx2/single": (1, [3000.0, 3100.0, 2900.0], {"macs_per_pose": MACS, "int8_macs_per_pose": MACS}),
    "lmm_int8_all/avx2/batch/256": (256, [256 * 3000.0, 256 * 3050.0, 256 * 2950.0],
                                    {"macs_per_pose": MACS, "int8_macs_per_pose": MACS}),
    "lmm_int8/avx2/batch/64": (64, [64 * 1900.0, 64 * 1950.0, 64 * 1850.0],
                               {"macs_per_pose": MACS, "int8_macs_per_pose": INT8_MACS_FLOAT_FIRST}),
    "experiment/int8_layer/avx2/single/0": (1, [300.0, 310.0, 290.0],
                                            {"weight_bytes": 30720.0, "bytes_per_second": 102e9}),
    "experiment/int8_layer/avx2/single/1": (1, [1800.0, 1810.0, 1790.0],
                                            {"weight_bytes": 180224.0, "bytes_per_second": 100e9}),
    "experiment/int8_layer/avx2/single/1/inputs64": (1, [300.0, 300.0, 300.0],
                                                     {"weight_bytes": 22528.0, "bytes_per_second": 75e9}),
    "experiment/int8_layer/avx2/batch/0/256": (1, [256 * 500.0] * 3, {"weight_bytes": 30720.0,
                                                                      "macs_per_second": 60e9}),
    "experiment/int8_layer/avx2/batch/1/256": (1, [256 * 2200.0] * 3, {"weight_bytes": 180224.0,
                                                                       "macs_per_second": 80e9}),
    "experiment/read_streams/180224/1": (1, [1e6] * 3, {"buffer_bytes": 180224.0, "bytes_per_second": 150e9}),
    "experiment/read_streams/180224/4": (1, [1e6] * 3, {"buffer_bytes": 180224.0, "bytes_per_second": 100e9}),
    "experiment/float_layer/avx2/single/1/no_zeros": (1, [6000.0] * 3, {"weight_bytes": 720896.0,
                                                                        "bytes_per_second": 120e9,
                                                                        "nonzero_inputs": 512.0}),
    "experiment/float_layer/avx2/single/1/zeros_random": (1, [5000.0] * 3, {"weight_bytes": 433664.0,
                                                                            "bytes_per_second": 90e9,
                                                                            "nonzero_inputs": 308.0}),
    "experiment/float_layer/avx2/single/1/zeros_last": (1, [3600.0] * 3, {"weight_bytes": 433664.0,
                                                                          "bytes_per_second": 120e9,
                                                                          "nonzero_inputs": 308.0}),
}
LIMITS = {
    "limit/fma/avx2": ("macs_per_second", [50e9, 51e9, 45e9]),
    "limit/int8/avx2_maddubs": ("macs_per_second", [105e9, 100e9, 90e9]),
    "limit/read_bandwidth/203264": ("bytes_per_second", [150e9, 155e9, 140e9]),
    "limit/read_bandwidth/813056": ("bytes_per_second", [170e9, 177e9, 160e9]),
}


def synthetic_bench() -> dict:
    benchmarks = []

    def add(name, reps, counters):
        for i, t in enumerate(reps):
            benchmarks.append({"name": name, "run_name": name, "run_type": "iteration", "repetitions": len(reps),
                               "repetition_index": i, "real_time": t, "cpu_time": t, "time_unit": "ns", **counters})
        mean, sd = statistics.mean(reps), statistics.stdev(reps)
        for agg, value in (("mean", mean), ("median", statistics.median(reps)), ("stddev", sd), ("cv", sd / mean)):
            benchmarks.append({"name": f"{name}_{agg}", "run_name": name, "run_type": "aggregate",
                               "repetitions": len(reps), "aggregate_name": agg, "real_time": value,
                               "cpu_time": value, "time_unit": "ns", **counters})

    for name, (batch, reps) in TIMED.items():
        add(name, reps, {"batch": float(batch), **({"macs_per_pose": MACS} if name.startswith(("lmm", "peer"))
                                                   else {})})
    for name, (batch, reps, counters) in EXTRA.items():
        add(name, reps, {"batch": float(batch), **counters})
    for name, (counter, rates) in LIMITS.items():
        # A limit's repetitions differ in their rate; the time per iteration is the same.
        for i, r in enumerate(rates):
            benchmarks.append({"name": name, "run_name": name, "run_type": "iteration", "repetitions": len(rates),
                               "repetition_index": i, "real_time": 1e6, "cpu_time": 1e6, "time_unit": "ns",
                               counter: r})
    context = {"date": "2026-12-15T04:57:43+00:00", "host_name": "vm", "executable": "/nonexistent-machine/lmm_bench",
               "num_cpus": 2, "mhz_per_cpu": 2096, "cpu_scaling_enabled": False, "caches": [],
               "load_avg": [0.5, 0.6, 0.7], "library_build_type": "debug",
               "kernel_path_limits": "lmm/avx2=limit/fma/avx2 lmm/scalar=limit/fma/avx2 "
                                     "lmm_int8/avx2=limit/int8/avx2_maddubs",
               "kernel_paths": "scalar avx2", "lmm_flags": "GNU 12.2.0, Release: ; peers: -O3 -march=native",
               "model": "/nonexistent-machine/out40/model.lmm", "raw": "/nonexistent-machine/out/raw.lmm"}
    order = list(TIMED) + list(EXTRA) + list(LIMITS)
    return {"context": context, "benchmarks": benchmarks, "registration_order": order}


MEMORY = {"frames": 1000, "raw_database_bytes": 1460000, "model_bytes": 819632, "compressed_database_bytes": 236000,
          "raw_bytes_per_frame": 1460.0, "compressed_bytes_per_frame": 236.0, "compression_ratio": 1.4,
          "raw_peak_rss_bytes": 4 << 20, "model_peak_rss_bytes": 2 << 20, "rss_ratio": 2.0,
          "empty_process_peak_rss_bytes": 1 << 20}


def rd_row(variant, b, mean):
    return {"dataset": "acl4", "variant": variant, "scheme": variant, "pose_bytes_per_frame": b,
            "mean_joint_error_cm": mean, "p99_joint_error_cm": 3 * mean, "max_joint_error_cm": 10 * mean,
            "model": "/nonexistent-machine/rd/model.lmm"}


def run_report(tmp_path):
    src, out, rd = tmp_path / "results", tmp_path / "out", tmp_path / "rd"
    for d in (src, rd):
        d.mkdir()
    (src / "bench.json").write_text(json.dumps(synthetic_bench(), indent=1))
    (src / "memory.json").write_text(json.dumps(MEMORY))
    rows = [rd_row("z-i8", 39.7, 0.78), rd_row("keys-k4", 12.0, 0.9), rd_row("keys-k8", 8.0, 1.4),
            {**rd_row("demo-z", 30.0, 0.7), "dataset": "demo"}]
    targets = [{"bytes": 10.0, "mean_cm": 1.5, "max_cm": None, "met": True, "row": rows[2]}]
    (rd / "rate_distortion.json").write_text(json.dumps({"rows": rows, "targets": targets}))
    (rd / "rate_distortion.md").write_text("# rate-distortion\n")
    r = subprocess.run([sys.executable, str(REPORT), "--from-results", str(src), "--out", str(out),
                        "--rate-distortion", str(rd / "rate_distortion.json"), "--lmm", str(tmp_path / "no-lmm")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return src, out, (out / "report.md").read_text()


def table_rows(text: str, heading: str) -> dict:
    """The rows of the first table after `heading`: first cell -> cells."""
    part = text.split(heading, 1)[1]
    rows = {}
    for line in part.splitlines()[2:]:
        if line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.setdefault(cells[0], cells)
        elif rows and not line.startswith("|"):
            break
    return rows


def test_report_opens_with_a_headline_and_gives_every_case_its_spread(tmp_path):
    src, out, text = run_report(tmp_path)
    headings = re.findall(r"^## (.+)$", text, re.M)
    assert headings[0] == "Headline"
    head = {cells[1]: cells for cells in table_rows(text, "## Headline").values()}
    # The best paths by median, the peers and the limits, each with its spread.
    for case in ("raw_lookup/random", "lmm/avx2/single", "lmm/avx2/batch/256", "lmm_int8/avx2/single",
                 "lmm_int8/avx2/batch/256", "peer/holden_loop/single", "peer/eigen/single", "peer/eigen/batch/256",
                 "limit/fma/avx2", "limit/int8/avx2_maddubs", "limit/read_bandwidth/813056",
                 "limit/read_bandwidth/203264", "../shared/ANCHORS.md"):
        assert case in head, case
    assert "lmm/scalar/single" not in head
    assert head["lmm/avx2/single"][2] == "7,000 ns"
    assert head["lmm/avx2/single"][3].startswith("6,500-7,500 ns, cv 7.1%")
    assert head["limit/fma/avx2"][2] == "51.0 GMAC/s" and head["limit/fma/avx2"][3].startswith("45.0-51.0 GMAC/s")
    assert "ACL" in head["../shared/ANCHORS.md"][0]

    every = table_rows(text, "## Every case")
    assert every["case"][1:4] == ["ns per pose", "min-max", "cv"]
    assert set(TIMED) <= set(every)
    assert not any(name.startswith("experiment/") for name in every)  # their own table
    for name, (batch, reps) in TIMED.items():
        lo, hi = min(reps) / batch, max(reps) / batch
        assert every[name][2] == f"{lo:,.0f}-{hi:,.0f}", name
        assert every[name][3].endswith("%"), name
    # Each derived column defined once, one line each, under the table.
    legend = re.findall(r"^- \*\*(.+?)\*\*:", text.split("## Every case", 1)[1].split("## ", 1)[0], re.M)
    assert legend == ["ns per pose", "min-max", "cv", "poses/s", "x raw lookup", "x reference loop's speed",
                      "% of FMA limit", "% of weight-stream limit"]
    limits = table_rows(text, "## The machine's limits")
    assert limits["read bandwidth, 813,056 byte buffer"][3] == "160.0-177.0"

    assert "![time per pose against batch size](latency.png)" in text
    assert "(rate_distortion_mean.png)" in text
    assert "[`rate_distortion.md`](../rd/rate_distortion.md)" in text  # linked, relative to the report
    assert "- target <= 10 B/frame, mean <= 1.5 cm: **met** by `keys-k8`" in text
    for png in ("latency.png", "rate_distortion_mean.png"):
        data = (out / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, png
    assert not (src / "report.md").exists()  # --out: the results' folder is only read


def test_metadata_has_no_empty_field_and_no_path_from_the_machine(tmp_path):
    _, _, text = run_report(tmp_path)
    assert "nonexistent-machine" not in text and str(tmp_path) not in text
    assert not re.search(r"(^|[\s`(\[])/(?!/)[A-Za-z]", text, re.M), "an absolute path"
    meta = [line for line in text.split("## Headline", 1)[0].splitlines() if line.startswith("- ")]
    assert [m.split(":", 1)[0] for m in meta][:3] == ["- machine", "- run", "- build"]
    for line in meta:
        assert not re.search(r"(:|,|;)\s*(,|;|$)", line), line
        assert not re.search(r"Release: ;", line), line
    assert any("caches unknown (" in m for m in meta)
    assert any(m.startswith("- model (float32): `model.lmm`") for m in meta)
    assert any(m.startswith("- raw database: `raw.lmm`") for m in meta)


def test_cases_without_repetitions_have_no_spread():
    spec = importlib.util.spec_from_file_location("bench_report", REPORT)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    bench = {"benchmarks": [{"name": "lmm/avx2/single", "run_name": "lmm/avx2/single", "run_type": "iteration",
                             "repetitions": 1, "real_time": 7.0, "time_unit": "us", "batch": 1.0}]}
    c = report.cases(bench)["lmm/avx2/single"]
    assert c["ns_per_pose"] == 7000.0 and c["lo"] is None and c["cv"] is None
    assert report.spread_ns(c) == "-" and report.cv_text(c) == "-"


def test_kernel_targets_say_met_or_missed_against_the_runs_limits_and_what_stops_the_missed(tmp_path):
    _, _, text = run_report(tmp_path)
    headings = re.findall(r"^## (.+)$", text, re.M)
    assert headings[:2] == ["Headline", "Kernel targets"]
    rows = {cells[1]: cells for cells in table_rows(text, "## Kernel targets").values()}
    # float32 batch: 203,264 multiply-adds at the best FMA repetition (51 GMAC/s) = 3,986 ns against 4,800.
    assert rows["lmm/avx2/batch/256"][3:8] == ["3,986", "83% of the peak", "85%", ">= 75% of the peak", "**met**"]
    # all-int8 batch: at the maddubs peak (105 GMAC/s) 1,936 ns against 3,000: 65%, missed.
    assert rows["lmm_int8_all/avx2/batch/256"][3:8] == ["1,936", "65% of the peak", "66%", ">= 70% of the peak",
                                                        "missed"]
    # The float32-first network without its int8 count is taken as all int8 (the suite's older results).
    assert rows["lmm_int8/avx2/batch/256"][3] == "1,936"
    # A single pose against its weight stream: 203,264 bytes at the 203,264-byte buffer's 155 GB/s.
    assert rows["lmm_int8_all/avx2/single"][3:6] == ["1,311", "2.29x the stream", "2.21x"]
    # float32 single: 4 bytes a multiply-add, at the 813,056-byte buffer's 177 GB/s: 4,594 ns against 7,000.
    assert rows["lmm/avx2/single"][3:5] == ["4,594", "1.52x the stream"]
    why = text.split("What stops the ones missed", 1)[1].split("###", 1)[0]
    assert ("layer 0 (30,720 weight bytes) 500 ns per pose at 57% of the peak; layer 1 (180,224 weight bytes) "
            "2,200 ns per pose at 76% of the peak") in why
    assert "the rest of the pose (input normalisation, staging the database rows, the result check) 300 ns" in why
    assert "streams its weights at 100 GB/s; reading a buffer of that size as one run goes at 150 GB/s, as 4 " \
           "runs" in why
    assert "at 120 GB/s when its 308 non-zero rows are the first ones (one run), and at 90 GB/s" in why
    assert "**float32 batch 256, avx2**" not in why  # met: nothing to explain
    experiments = table_rows(text, "### The kernel experiments")
    assert experiments["experiment/int8_layer/avx2/batch/1/256"][1:] == ["563,200", "180,224", "-", "80.0"]


def test_an_int8_network_with_a_float32_layer_is_bound_by_both_peaks():
    spec = importlib.util.spec_from_file_location("bench_report", REPORT)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    bench = synthetic_bench()
    c = report.cases(bench)
    limits = report.Limits(c, report.limit_of_path(bench["context"]))
    arith, stream = limits.pose("lmm_int8/avx2/batch/64", c["lmm_int8/avx2/batch/64"])
    f32 = MACS - INT8_MACS_FLOAT_FIRST
    assert arith == (f32 / 51e9 + INT8_MACS_FLOAT_FIRST / 105e9) * 1e9 and stream is None


def test_kernel_targets_without_the_all_int8_twin_still_explain_from_the_experiments():
    spec = importlib.util.spec_from_file_location("bench_report", REPORT)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    sys.path.insert(0, str(REPORT.parent))
    import report_targets
    bench = synthetic_bench()
    bench["benchmarks"] = [b for b in bench["benchmarks"] if not b["name"].startswith("lmm_int8_all/")]
    c = report.cases(bench)
    lines = report_targets.section(c, report.Limits(c, report.limit_of_path(bench["context"])), report.best_of,
                                   report.fmt)
    why = "\n".join(lines)
    assert "**int8 batch 256, float32-first-layer network, avx2 (maddubs)**" in why
    assert "layer 1 (180,224 weight bytes) 2,200 ns per pose" in why and "the rest of the pose" not in why
