"""The rate-distortion run (ratedist.py, ratedist_report.py): its variants, and a tiny run end to
end (fine-tuned, exported, measured by the runtime, timed, reported beside ACL's points)."""
import json

import pytest

from conftest import lmm_bin, run_timed_verb, walk4
from lmm_train import fit, ratedist, ratedist_report
from lmm_train.errors import UserError

KEYS = ("scheme", "pose_bytes_per_frame", "x_bytes_per_frame", "mean_joint_error_cm", "p99_joint_error_cm",
        "max_joint_error_cm", "ns_per_pose")


def test_every_variant_names_its_fit_and_scheme():
    vs = ratedist.variants()
    names = [v.name for v in vs]
    assert len(names) == len(set(names))
    tunes = {t.name for t in ratedist.TUNES}
    assert all(v.fit == "base" or v.fit in tunes for v in vs)
    bounded = [v for v in vs if "--max-error" in v.flags]
    assert bounded and all(v.datasets == ("acl4",) for v in bounded)
    d = ratedist.find("ft-k4-b128-all-refined").describe({t.name: t for t in ratedist.TUNES})
    assert (d["stride"], d["bits_per_key"], d["weights"], d["refine_steps"]) == (4, 128, "all int8",
                                                                                 ratedist.REFINE_STEPS)
    assert ratedist.find("z-i4").describe({})["z"] == "i4"
    with pytest.raises(UserError, match="no variant matches"):
        ratedist.selected(["nothing*"])


def test_targets_pick_a_row_that_meets_them_or_the_closest_miss():
    row = lambda b, mean, mx: {"pose_bytes_per_frame": b, "mean_joint_error_cm": mean,  # noqa: E731
                               "max_joint_error_cm": mx, "variant": f"{b}-{mean}-{mx}"}
    t = ratedist_report.targets([row(16, 0.8, 6.0), row(15, 0.86, 4.0), row(9, 1.4, 20.0), row(30, 0.1, 0.5)])
    assert t[0]["met"] and t[0]["row"]["variant"] == "15-0.86-4.0"
    assert t[1]["met"] and t[1]["row"]["variant"] == "9-1.4-20.0"
    t = ratedist_report.targets([row(16, 0.9, 6.0)])
    assert not t[0]["met"] and t[0]["row"]["variant"] == "16-0.9-6.0"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rd")
    db = walk4(300)
    db.save(tmp / "db.npz")
    t = fit.Trainer(db, fit.FitConfig(iterations=60, latent=16, compressor_hidden=[32], decompressor_hidden=[32],
                                      batch=16, log_every=10, checkpoint_every=1000), tmp / "fit", log=lambda m: None)
    t.run()
    fit.write_summary(tmp / "fit", {"iterations": 60})
    _, timed = run_timed_verb("rate-distortion", tmp / "db.npz", "--work", tmp / "work", "--out", tmp / "out",
                              "--fit", tmp / "fit", "--lmm", lmm_bin(), "--iterations", "4", "--max-frames", "120",
                              "--only", "z-i8", "--only", "ft-k4-b128", "--only", "ft-k4-b128-refined*",
                              "--bench-time", "0.002")
    return tmp, timed


def test_a_tiny_run_reports_every_row_beside_acl(tiny_run):
    tmp, timed = tiny_run
    out = json.loads((tmp / "out" / "rate_distortion.json").read_text())
    rows = out["rows"]
    names = {(r["dataset"], r["variant"]) for r in rows}
    assert names == {(d, v) for d in ("acl4", "demo") for v in ("z-i8", "ft-k4-b128", "ft-k4-b128-refined")} | {
        ("acl4", "ft-k4-b128-refined-max4")}
    for r in rows:
        assert all(k in r for k in KEYS), r
        assert (r["ns_per_pose"] is not None) == timed
    acl4 = {r["variant"]: r for r in rows if r["dataset"] == "acl4"}
    assert 0 < acl4["z-i8"]["frames"] <= 4 * 240  # at most 120 frames of each 30 fps take, resampled to 60
    keyed = acl4["ft-k4-b128"]
    # 128 bits a key, a key every 4 frames plus each clip's last: a little over 4 bytes a frame.
    assert 4.0 <= keyed["latent_bytes_per_frame"] <= 4.6
    bounded = acl4["ft-k4-b128-refined-max4"]
    assert bounded["max_joint_error_cm"] <= 4.0 + 1e-3 and bounded["corrected_frames"] > 0
    assert bounded["pose_bytes_per_frame"] > acl4["ft-k4-b128-refined"]["pose_bytes_per_frame"]
    assert len(out["acl"]) == 7 and out["acl"][5]["pose_bytes_per_frame"] == 17.5
    md = (tmp / "out" / "rate_distortion.md").read_text()
    assert "## Targets" in md and "ACL" in md and "ft-k4-b128-refined-max4" in md
    assert (tmp / "out" / "rate_distortion.png").stat().st_size > 10000


def test_the_frontier_keeps_only_points_nothing_cheaper_beats():
    pts = [(10, 1.0), (5, 2.0), (12, 1.5), (20, 0.5), (7, 2.5)]
    assert ratedist_report.frontier(pts) == [(5, 2.0), (10, 1.0), (20, 0.5)]
