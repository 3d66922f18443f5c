"""The models the WebAssembly build's node tests and timings read, written by the trainer (the
same writer as the C++ tests' fixtures), so that the wasm build needs no host test run:

  OUT/golden/     the golden vectors (`lmm_train golden`)
  OUT/db.lmm      a small decompressor with a database (x, z and y stored: the C API test's
                  model), and db.x.f32, db.z.f32, db.y.f32: its stored rows, to check
                  decompressFrame and rawFrame against
  OUT/bench.lmm   the timing model: 23 joints, z 32, one hidden layer of 512, 300 frames with y

usage: PYTHONPATH=train LMM_FBS_PY=... python3 tests/wasm/make_data.py OUT
"""
from __future__ import annotations

import sys
from pathlib import Path

from lmm_train import golden, lmmfile, testmodel


def main(argv: list) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    out = Path(argv[1])
    out.mkdir(parents=True, exist_ok=True)
    golden.write_all(out / "golden")
    db = testmodel.random_model(joints=6, z_size=8, hidden=(32,), frames=90, with_y=True)
    lmmfile.write(out / "db.lmm", db)
    for part in ("x", "z", "y"):
        getattr(db.database, part).data.astype("<f4").tofile(out / f"db.{part}.f32")
    lmmfile.write(out / "bench.lmm", testmodel.random_model(joints=23, z_size=32, hidden=(512,), frames=300,
                                                            with_y=True))
    print(f"wrote the wasm tests' models to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
