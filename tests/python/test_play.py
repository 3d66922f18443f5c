"""lmm play: the shipped scripts run in both modes, a run is deterministic (the same BVH and the
same per-frame figures but for the times), the BVH has one frame per tick, and bad scripts and
bad usage give clear errors naming the file and what is wrong, never overwriting an input."""
import json
from pathlib import Path

import numpy as np
import pytest

from lmm_train import bvh, lmmfile, testmodel

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = sorted((REPO / "tools" / "scripts").glob("*.json"))
TIMES = {"search_us", "step_us", "pose_us", "tick_us"}


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """A raw database (basic) and a model with a decompressor, a stepper and a projector (learned)."""
    d = tmp_path_factory.mktemp("play")
    raw = testmodel.random_model(joints=6, z_size=4, hidden=(16,), frames=300, seed=3, with_y=True)
    raw.database.clips = [("a", 0, 150), ("b", 150, 300)]
    # Poses of a real scale: positions and velocities of centimetres, not metres.
    raw.database.y.data *= 0.05
    lmmfile.write(d / "raw.lmm", raw)
    rng = np.random.default_rng(4)
    learned = testmodel.random_model(joints=6, z_size=4, hidden=(16,), frames=20, seed=4)
    F, Z = learned.x_layout.size, learned.z_size
    stepper = testmodel.random_network("stepper", [F + Z, 16, F + Z], rng)
    stepper.output_mean *= 0.01  # small per-frame deltas: a random stepper would run away
    stepper.output_std *= 0.01
    learned.networks += [stepper, testmodel.random_network("projector", [F, 16, F + Z], rng)]
    lmmfile.write(d / "learned.lmm", learned)
    return d / "raw.lmm", d / "learned.lmm"


def script(tmp_path, duration=2.0, keys=None, name="pad.json", **extra):
    path = tmp_path / name
    body = {"duration": duration, "keys": keys or [{"t": 0, "stick": [0, 1]}, {"t": 1.0, "stick": [1, 0], "run": True}]}
    body.update(extra)
    path.write_text(json.dumps(body))
    return path


@pytest.mark.parametrize("path", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_shipped_scripts_play_in_both_modes(path, models, tmp_path, run_lmm):
    raw, learned = models
    for mode, model in (("basic", raw), ("learned", learned)):
        stats = tmp_path / f"{mode}.json"
        run_lmm("play", model, "--input", path, "--mode", mode, "--stats", stats, "--out", tmp_path / f"{mode}.bvh")
        s = json.loads(stats.read_text())
        duration = json.loads(path.read_text())["duration"]
        assert s["frames"] == round(duration * 60) == len(s["per_frame"])
        assert s["searches"] >= s["frames"] // 10, "a search at least every 10 frames"
        assert bvh.load(tmp_path / f"{mode}.bvh").frames == s["frames"]


@pytest.mark.parametrize("mode", ["basic", "learned"])
def test_a_run_is_deterministic(mode, models, tmp_path, run_lmm):
    raw, learned = models
    model = raw if mode == "basic" else learned
    s = script(tmp_path)
    outs = []
    for k in range(2):
        run_lmm("play", model, "--input", s, "--mode", mode, "--out", tmp_path / f"{k}.bvh",
                "--stats", tmp_path / f"{k}.json", *(["--beside", raw] if mode == "learned" else []))
        per_frame = json.loads((tmp_path / f"{k}.json").read_text())["per_frame"]
        outs.append(((tmp_path / f"{k}.bvh").read_bytes(), [{k: v for k, v in f.items() if k not in TIMES}
                                                            for f in per_frame]))
    assert outs[0] == outs[1]
    frames = outs[0][1]
    assert any((f["x"], f["z"]) != (frames[0]["x"], frames[0]["z"]) for f in frames), "the character moved"


def test_the_character_follows_the_pad(models, tmp_path, run_lmm):
    """Whatever the animation, the controller's desire is the stick's: walk +z, then run +x."""
    raw, _ = models
    keys = [{"t": 0, "stick": [0, 1]}, {"t": 1.0, "stick": [0, 1]}, {"t": 1.2, "stick": [1, 0], "run": True}]
    run_lmm("play", raw, "--input", script(tmp_path, 3.0, keys), "--mode", "basic", "--stats", tmp_path / "s.json")
    f = json.loads((tmp_path / "s.json").read_text())["per_frame"]
    assert f[30]["desired_vz"] == pytest.approx(1.75, abs=1e-4) and f[30]["desired_vx"] == pytest.approx(0, abs=1e-4)
    assert f[179]["desired_vx"] > 2.9 and abs(f[179]["desired_vz"]) < 0.1, "running toward +x at the end"


@pytest.mark.parametrize("body,fragment", [
    ("not json", "not JSON (line 1"),
    ('{"keys": [{"t": 0, "stick": [0, 1]}]}', '"duration" must be'),
    ('{"duration": 2, "keys": []}', '"keys" must be a non-empty array'),
    ('{"duration": 2, "keys": [{"t": 0, "stick": [0, 2]}]}', 'key 0: "stick" must be [x, y], each in [-1, 1]'),
    ('{"duration": 2, "keys": [{"t": 1, "stick": [0, 1]}, {"t": 0.5, "stick": [0, 0]}]}',
     'key 1: "t" must be later than the key before'),
    ('{"duration": 2, "keys": [{"t": 0, "stick": [0, 1], "jump": true}]}', 'key 0: unknown member "jump"'),
    ('{"duration": 2, "keys": [{"t": 0, "stick": [0, 1], "face": [0, 0]}]}', 'key 0: "face" must be a direction'),
    ('{"duration": 2, "keys": [{"stick": [0, 1]}]}', 'key 0: needs "t" and "stick"'),
    ('{"duration": 2, "speed": 3, "keys": [{"t": 0, "stick": [0, 1]}]}', 'unknown member "speed"'),
    ('{"duration": 1e9, "keys": [{"t": 0, "stick": [0, 1]}]}', '"duration" must be a number of seconds'),
])
def test_bad_scripts_are_refused_clearly(body, fragment, models, tmp_path, run_lmm):
    raw, _ = models
    path = tmp_path / "bad.json"
    path.write_text(body)
    r = run_lmm("play", raw, "--input", path, "--mode", "basic", "--out", tmp_path / "o.bvh", check=False)
    assert r.returncode == 1
    assert str(path) in r.stderr and fragment in r.stderr, r.stderr
    assert not (tmp_path / "o.bvh").exists()


def test_bad_usage_and_wrong_models(models, tmp_path, run_lmm):
    raw, learned = models
    s = script(tmp_path)
    r = run_lmm("play", raw, "--input", s, check=False)
    assert r.returncode == 2 and "usage: lmm play" in r.stderr
    r = run_lmm("play", raw, "--input", s, "--mode", "fast", check=False)
    assert r.returncode == 2 and "--mode must be basic or learned" in r.stderr
    r = run_lmm("play", learned, "--input", s, "--mode", "basic", check=False)
    assert r.returncode == 1 and "database poses y" in r.stderr, r.stderr
    r = run_lmm("play", raw, "--input", s, "--mode", "learned", check=False)
    assert r.returncode == 1 and "has no stepper, which learned mode needs" in r.stderr, r.stderr
    r = run_lmm("play", raw, "--input", tmp_path / "missing.json", "--mode", "basic", check=False)
    assert r.returncode == 1 and "missing.json: cannot be read" in r.stderr
    before = s.read_bytes()
    r = run_lmm("play", raw, "--input", s, "--mode", "basic", "--stats", s, check=False)
    assert r.returncode == 2 and "is an input" in r.stderr and s.read_bytes() == before
    assert "--interval N" in run_lmm("play", "--help").stdout


def test_beside_reports_the_pose_distance(models, tmp_path, run_lmm):
    raw, learned = models
    run_lmm("play", learned, "--input", script(tmp_path), "--mode", "learned", "--beside", raw,
            "--stats", tmp_path / "s.json")
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["pose_distance_cm"]["count"] == s["frames"] and s["pose_distance_cm"]["mean"] > 0


def test_info_says_which_modes_a_file_serves(models, run_lmm):
    raw, learned = models
    r = json.loads(run_lmm("info", "--json", raw).stdout)
    assert r["basic_motion_matching"] and not r["learned_motion_matching"]
    m = json.loads(run_lmm("info", "--json", learned).stdout)
    assert m["learned_motion_matching"] and not m["basic_motion_matching"]
    assert "basic motion matching: no: the model has no database poses y" in run_lmm("info", learned).stdout
