"""The study (study.py, study_report.py): its rows, a whole tiny study end to end (trained,
exported, evaluated, timed, reported), and resuming a killed one at its first unfinished row."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, lmm_bin, run_timed_verb, walk4
from lmm_train import study, study_report
from lmm_train.errors import UserError

ITERATIONS, WIDTH = 6, 8


def test_rows_are_the_issues_rows():
    names = [r.name for r in study.rows()]
    assert len(names) == len(set(names)) == 9 + 1 + 2 + 6
    assert names[:9] == [f"c{c}d{d}" for c in (5, 4, 3) for d in (3, 4, 5)]
    assert {"c5d3-nofk", "c5d3-w256", "c5d3-w128"} <= set(names)
    for base in study.SEEDED:
        assert sum(r.base == base for r in study.rows()) == 3
    assert [r.name for r in study.rows((5, 3))] == names  # the best is (5, 3): no second FK-off row
    extra = study.rows((3, 4))[-1]
    assert (extra.name, extra.compressor, extra.decompressor, extra.fk) == ("c3d4-nofk", 3, 4, False)
    r = study.find_row("c3d5")
    assert r.fit_args() == ["--compressor", "512", "--decompressor", "512,512,512", "--seed", "1234"]
    assert study.find_row("c5d3-w128").fit_args()[:4] == ["--compressor", "512,512,512", "--decompressor", "128"]
    assert "--no-fk" in study.find_row("c4d4-nofk").fit_args()
    with pytest.raises(UserError, match="no study row 'c9d9'"):
        study.find_row("c9d9")


def test_ratio_is_the_studys_formula():
    v = {"raw_bytes": 1000.0, "model_bytes": 100.0, "database_bytes": 300.0}
    r = {"compressor_bytes_f32": 100.0, "f32": v}
    assert study_report.ratios(r, "f32") == (1000.0 / 500.0, 1000.0 / 400.0)


def _study(db_path, work, out, *extra):
    return run_timed_verb("study", db_path, "--work", work, "--out", out, "--iterations", ITERATIONS,
                          "--width", WIDTH, "--lmm", lmm_bin(),
                          "--holden", REPO.parent / "shared/anchors/holden-lmm/decompressor.bin",
                          "--bench-time", "0.002", *extra)


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("study")
    db = walk4(300)
    db.save(tmp / "db.npz")
    r, timed = _study(tmp / "db.npz", tmp / "work", tmp / "out")
    return tmp, r, timed


def test_a_tiny_study_writes_every_row_and_the_report(tiny_study):
    tmp, r, timed = tiny_study
    work = tmp / "work" / f"custom-{ITERATIONS}-w{WIDTH}"
    s = json.loads((tmp / "out" / "study.json").read_text())
    best = tuple(s["best"])
    expected = [x.name for x in study.rows(best, WIDTH)]
    assert sorted(s["rows"]) == sorted(expected)
    for name in expected:
        row = json.loads((work / name / "row.json").read_text())
        assert row["iterations"] == ITERATIONS
        for v in study.VARIANTS:
            assert Path(row[v]["model"]).exists() and row[v]["mean_joint_error_cm"] > 0
        assert row["int8"]["x_dtype"] == row["int8"]["z_dtype"] == "int8" and row["f32"]["x_dtype"] == "float32"
        assert row["int8all"]["weights_dtype"] == "int8" and row["int8"]["weights_dtype"].startswith("float32+int8")
        assert row["f32"]["end_effectors"]["joints"]  # the skeleton's leaves
    # Every combination's best is the one the JSON names.
    combos = [study.combination_name(c, d) for c, d in study.COMBINATIONS]
    assert study.combination_name(*best) == min(combos, key=lambda n: s["rows"][n]["f32"]["mean_joint_error_cm"])
    for base in study.SEEDED:
        b = s["seed_spread"]["bases"][base]["mean cm"]
        assert b["seeds"] == 3 and b["spread"] == pytest.approx(max(b["values"]) - min(b["values"]))
    md = (tmp / "out" / "study.md").read_text()
    for name in expected:
        if "-seed" not in name:
            assert f"| {name} |" in md
    assert "Forward kinematics in the loss" in md and f"Schedule **custom**: {ITERATIONS} iterations" in md
    for png in ("fk_figure2.png", "fk_joints.png"):
        assert (tmp / "out" / png).stat().st_size > 10000
    if timed:
        t = s["timings"]["times"]
        assert t["c5d3:int8all"]["single_ns"] > 0 and t["c5d3:f32"]["batch256_ns"] > 0
        assert "reference:f32" in t and s["timings"]["raw_lookup_ns"] > 0
        assert (tmp / "out" / "pareto.png").exists() and "oonshot" in md


def test_a_killed_study_resumes_at_its_first_unfinished_row(tiny_study):
    tmp, _, _ = tiny_study
    work = tmp / "work" / f"custom-{ITERATIONS}-w{WIDTH}"
    # As if killed after c4d4's fit had checkpointed but before it finished the row.
    (work / "c4d4" / "row.json").unlink()
    (work / "c4d4" / "fit" / "fit.json").unlink()
    before = {p: p.stat().st_mtime_ns for p in work.glob("*/row.json")}
    r, _ = _study(tmp / "db.npz", tmp / "work", tmp / "out")
    assert "c4d4 started (1/1" in r.stderr
    assert f"fit: resumed at iteration {ITERATIONS}" in (work / "c4d4" / "log.txt").read_text()
    assert all(p.stat().st_mtime_ns == t for p, t in before.items())  # no other row ran again
    assert (work / "c4d4" / "row.json").exists()


def test_a_missing_database_is_a_clear_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "lmm_train", "study", str(tmp_path / "none.npz"), "--work",
                        str(tmp_path)], capture_output=True, text=True, env={**os.environ,
                                                                             "PYTHONPATH": str(REPO / "train")})
    assert r.returncode == 1 and "none.npz: no such database" in r.stderr
