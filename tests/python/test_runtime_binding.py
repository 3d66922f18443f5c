"""The runtime from Python through its C API (lmm_train/runtime.py, ctypes): the same numbers as
PyTorch, the C API's errors as exceptions, and one version everywhere."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, lmm_bin


@pytest.fixture(scope="module")
def runtime():
    if os.environ.get("LMM_LIB") == "":
        pytest.skip("LMM_LIB is empty: this build's shared runtime is instrumented (AddressSanitizer) and "
                    "cannot be loaded into an uninstrumented Python")
    from lmm_train import runtime
    runtime.library()  # fails the test (not skips) when the library is missing
    return runtime


@pytest.fixture(scope="module")
def golden(tmp_path_factory):
    out = tmp_path_factory.mktemp("golden")
    env = {**os.environ, "PYTHONPATH": str(REPO / "train"), "OPENBLAS_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "lmm_train", "golden", str(out)], check=True, env=env,
                   capture_output=True)
    return out


def f32(path: Path) -> np.ndarray:
    return np.fromfile(path, dtype=np.float32)


def test_one_version_everywhere(runtime):
    version = (REPO / "VERSION").read_text().strip()
    assert runtime.version() == version
    r = subprocess.run([lmm_bin(), "--version"], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == f"lmm {version} (reads .lmm format versions up to {runtime.format_version()})"
    import lmm_train
    assert lmm_train.__version__ == version


def test_decompress_matches_pytorch(runtime, golden):
    base = golden / "torch_decompressor"
    with runtime.Model.load(f"{base}.lmm") as m:
        xs, zs, ys = m.feature_size, m.latent_size, m.pose_size
        rows_in = f32(f"{base}.in.f32").reshape(-1, xs + zs)
        torch_y = f32(f"{base}.out.f32").reshape(-1, ys)
        ystd = f32(f"{base}.ystd.f32")
        y = m.decompress(rows_in[:, :xs], rows_in[:, xs:])
        assert y.shape == torch_y.shape
        assert np.max(np.abs((y - torch_y) / ystd)) < 1e-4
        one = m.decompress(rows_in[3, :xs], rows_in[3, xs:])
        np.testing.assert_allclose(one, y[3], rtol=1e-5, atol=1e-6)


def test_database_frames_and_pose(runtime, tmp_path):
    path = tmp_path / "m.lmm"
    env = {**os.environ, "PYTHONPATH": str(REPO / "train"), "OPENBLAS_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-m", "lmm_train", "random-model", str(path), "--frames", "30", "--joints", "7",
                    "--z", "6", "--hidden", "24"], check=True, env=env, capture_output=True)
    with runtime.Model.load(path) as m:
        assert (m.joint_count, m.frame_count, m.latent_size) == (7, 30, 6)
        assert m.has_network("decompressor") and not m.has_network("stepper")
        names, parents, offsets = m.skeleton()
        assert len(names) == 7 and parents[0] == -1 and all(0 <= p < j for j, p in enumerate(parents) if j)
        assert offsets.shape == (7, 3)
        y = m.decompress_frames([0, 29, 7])
        assert y.shape == (3, m.pose_size) and np.isfinite(y).all()
        lr, lp, gr, gp = m.decode_pose(y[1])
        np.testing.assert_allclose(np.linalg.norm(gr, axis=1), 1.0, atol=1e-5)
        np.testing.assert_array_equal(gr[0], lr[0])
        with pytest.raises(runtime.RuntimeCallError) as e:
            m.decompress_frames([30])
        assert e.value.code == "out_of_range"
        with pytest.raises(runtime.RuntimeCallError) as e:
            m.step(np.zeros(m.feature_size), np.zeros(m.latent_size))
        assert e.value.code == "missing_data" and "stepper" in str(e.value)
        with pytest.raises(runtime.RuntimeCallError) as e:
            m.decompress(np.zeros(m.feature_size - 1), np.zeros(m.latent_size))
        assert e.value.code == "invalid_argument"


def test_load_errors_name_the_file(runtime, tmp_path):
    missing = tmp_path / "nowhere.lmm"
    with pytest.raises(runtime.RuntimeCallError) as e:
        runtime.Model.load(missing)
    assert e.value.code == "io_error" and str(missing) in str(e.value)
    with pytest.raises(runtime.RuntimeCallError) as e:
        runtime.Model.from_bytes(b"not a model at all")
    assert e.value.code in ("truncated", "wrong_identifier")
    data = (tmp_path / "bad.lmm")
    data.write_bytes(b"")
    with pytest.raises(runtime.RuntimeCallError) as e:
        runtime.Model.load(data)
    assert e.value.code == "truncated"


def test_stepper_and_projector_run(runtime, golden):
    with runtime.Model.load(golden / "int8_stepper_32_40_24_32.lmm") as s:
        x = np.linspace(-0.5, 0.5, s.feature_size, dtype=np.float32)
        z = np.linspace(0.2, -0.2, s.latent_size, dtype=np.float32)
        xn, zn = s.step(x, z)
        xn2, zn2 = s.step(x, z)
        assert np.isfinite(xn).all() and np.isfinite(zn).all()
        np.testing.assert_array_equal(xn, xn2)
        np.testing.assert_array_equal(zn, zn2)
    with runtime.Model.load(golden / "int8_projector_27_36_20_28_34.lmm") as p:
        xo, zo = p.project(np.linspace(-1, 1, p.feature_size, dtype=np.float32))
        assert xo.shape == (p.feature_size,) and zo.shape == (p.latent_size,)
        assert np.isfinite(xo).all() and np.isfinite(zo).all()
