"""The test firmware's flash and RAM from its GNU ld link map, by what put the bytes there.

usage: footprint.py FIRMWARE.map [--model MODEL.lmm] [--json]

Flash is what the board's code memory holds (code, constants, the models, and .data's initial
values); RAM is .data, .bss and the reserved stack. Input sections are grouped by their file:
lmm_micro (the runtime), the C and C++ libraries (newlib-nano, libm, libgcc), the models and golden
vectors (golden_data.S), and the test harness (main, startup, semihosting). With --model, the
model's size beside the runtime's code against typical flash budgets.
"""
import argparse
import json
import os
import re
import sys

FLASH_SECTIONS = {".text", ".ARM.exidx", ".init_array", ".lmm_golden"}
RAM_SECTIONS = {".bss", ".stack"}
BUDGETS = [("512 KB", 512 * 1024), ("1 MB", 1024 * 1024), ("2 MB", 2 * 1024 * 1024)]
INPUT = re.compile(r"^ (\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$")
OUTPUT = re.compile(r"^(\.\S+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)")


def group(path):
    name = os.path.basename(path)
    if "liblmm_micro.a" in name:
        return "lmm_micro (the runtime)"
    if re.search(r"lib(c|c_nano|m|gcc|stdc\+\+|stdc\+\+_nano|nosys)\.a", name):
        return "newlib-nano, libm, libgcc"
    if "golden_data" in name:
        return "models and golden vectors"
    return "test harness"


def read_map(path):
    """{output section: {group: bytes}} for the sections the firmware loads."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError as e:
        sys.exit(f"footprint.py: {path}: {e.strerror}")
    start = text.find("Linker script and memory map")
    if start < 0:
        sys.exit(f"footprint.py: {path}: not a GNU ld map (no 'Linker script and memory map')")
    sizes, section, pending = {}, None, None
    for line in text[start:].splitlines():
        m = OUTPUT.match(line)
        if m:
            section = m.group(1)
            sizes.setdefault(section, {})
            if section == ".stack":  # reserved space, no input section: the output section's size
                sizes[section]["stack (reserved)"] = int(m.group(3), 16)
            continue
        if section is None:
            continue
        if re.match(r"^ \.\S+$", line):  # a long input section name: its numbers are on the next line
            pending = line.strip()
            continue
        m = INPUT.match(line)
        if m and (m.group(1) or pending) and not m.group(4).startswith("0x"):
            size = int(m.group(3), 16)
            if size:
                g = group(m.group(4))
                sizes[section][g] = sizes[section].get(g, 0) + size
        pending = None
    return sizes


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("map", help="the firmware's link map (-Wl,-Map)")
    p.add_argument("--model", help="an int8 model to set beside the runtime against flash budgets (default: none)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables (default: tables)")
    a = p.parse_args(argv)
    sections = read_map(a.map)
    flash, ram = {}, {}
    for name, groups in sections.items():
        target = flash if name in FLASH_SECTIONS else ram if name in RAM_SECTIONS else None
        if name == ".data":  # in RAM, and its initial values in flash
            for g, n in groups.items():
                flash[g] = flash.get(g, 0) + n
                ram[g] = ram.get(g, 0) + n
            continue
        if target is None:
            continue
        for g, n in groups.items():
            target[g] = target.get(g, 0) + n
    out = {"map": a.map, "flash": flash, "ram": ram}
    if a.model:
        model = os.path.getsize(a.model)
        code = flash.get("lmm_micro (the runtime)", 0) + flash.get("newlib-nano, libm, libgcc", 0)
        out["model"] = {"path": a.model, "bytes": model, "runtime_and_libraries": code,
                        "budgets": {b: (model + code) / size for b, size in BUDGETS}}
    if a.json:
        print(json.dumps(out, indent=2))
        return 0
    for title, table in (("flash", flash), ("RAM", ram)):
        print(f"{title} (bytes)")
        for g, n in sorted(table.items(), key=lambda kv: -kv[1]):
            print(f"  {g:<30} {n:>9}")
        print(f"  {'total':<30} {sum(table.values()):>9}")
    if a.model:
        m = out["model"]
        print(f"int8 model {os.path.basename(a.model)}: {m['bytes']} bytes; with the runtime and libraries "
              f"{m['bytes'] + m['runtime_and_libraries']} bytes of flash:")
        for b, share in m["budgets"].items():
            print(f"  {b:>6} flash: {share * 100:5.1f}% used")
    return 0


if __name__ == "__main__":
    sys.exit(main())
