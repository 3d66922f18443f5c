"""tests/micro/footprint.py: a GNU ld map read into flash and RAM by component."""
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("footprint", ROOT / "tests" / "micro" / "footprint.py")
footprint = importlib.util.module_from_spec(spec)
spec.loader.exec_module(footprint)

MAP = """Archive member included to satisfy reference by file (symbol)

../../lib/liblmm_micro.a(run.cpp.obj)
                              CMakeFiles/fw.dir/main.cpp.obj (lmm::micro::evaluate)

Linker script and memory map

.text           0x00000000     0x1100
 .vectors       0x00000000       0x40 CMakeFiles/fw.dir/startup.c.obj
 .text._ZN3lmm5micro8evaluateEv
                0x00000040      0x400 ../../lib/liblmm_micro.a(run.cpp.obj)
                0x00000040                lmm::micro::evaluate()
 .text.expf     0x00000440      0x200 /usr/lib/arm-none-eabi/lib/thumb/libm.a(lib_a-sf_exp.o)
 .rodata.x      0x00000640       0x20 ../../lib/liblmm_micro.a(load.cpp.obj)
.lmm_golden     0x00001100      0x800
 .lmm_golden    0x00001100      0x800 CMakeFiles/fw.dir/generated/golden_data.S.obj
.data           0x20000000       0x10 load address 0x00001900
 .data.x        0x20000000       0x10 CMakeFiles/fw.dir/main.cpp.obj
.bss            0x20000010      0x100
 .bss.ws        0x20000010      0x100 CMakeFiles/fw.dir/main.cpp.obj
.stack          0x20000110     0x8000
                0x20000110                __stack_bottom = .
"""


def test_groups_flash_and_ram_by_component(tmp_path, capsys):
    path = tmp_path / "fw.map"
    path.write_text(MAP)
    model = tmp_path / "m.lmm"
    model.write_bytes(b"\0" * 1000)
    assert footprint.main([str(path), "--model", str(model), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["flash"] == {"test harness": 0x40 + 0x10, "lmm_micro (the runtime)": 0x420,
                            "newlib-nano, libm, libgcc": 0x200, "models and golden vectors": 0x800}
    assert out["ram"] == {"test harness": 0x10 + 0x100, "stack (reserved)": 0x8000}
    assert out["model"]["runtime_and_libraries"] == 0x620
    assert out["model"]["budgets"]["512 KB"] == pytest.approx((1000 + 0x620) / (512 * 1024))
    assert footprint.main([str(path)]) == 0
    text = capsys.readouterr().out
    assert "lmm_micro (the runtime)" in text and "total" in text


def test_refuses_what_is_not_a_map(tmp_path):
    path = tmp_path / "x.map"
    path.write_text("hello\n")
    with pytest.raises(SystemExit, match="not a GNU ld map"):
        footprint.main([str(path)])
    with pytest.raises(SystemExit, match="No such file"):
        footprint.main([str(tmp_path / "missing.map")])
