#!/usr/bin/python3
"""lmm's lint, run by `./run lint` and by CI: formatting (.clang-format), the whitespace rules of
.editorconfig, flake8 with train/pyproject.toml's settings, and clang-tidy (.clang-tidy) on every
repository source in the build's compile database. Prints each finding as FILE:LINE: what; exits 1
when there is any. `--fix` applies clang-format and the whitespace rules instead of reporting them.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shlex
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CXX_SUFFIXES = (".cpp", ".h", ".hpp")
# Written by programs, not people (bench/report.py's JSON): the whitespace rules do not apply.
GENERATED = ("bench/results/",)
BINARY_SUFFIXES = (".png",)
# The fuzzer's regression inputs are model files, broken ones: bytes, not text (their README is text).
BINARY_DIRS = ("tests/fuzz/regressions/",)


def tracked() -> list[str]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return [p for p in out.splitlines() if (ROOT / p).is_file()]


def whitespace(files: list[str], fix: bool) -> list[str]:
    """.editorconfig's rules: no tab indentation, no trailing blanks (except Markdown), a final newline."""
    problems = []
    for path in files:
        if path.startswith(GENERATED) or path.endswith(BINARY_SUFFIXES):
            continue
        if path.startswith(BINARY_DIRS) and not path.endswith(".md"):
            continue
        text = (ROOT / path).read_text(encoding="utf-8")
        lines = text.split("\n")
        fixed = []
        for number, line in enumerate(lines, 1):
            stripped = line if path.endswith(".md") else line.rstrip(" \t")
            if stripped != line:
                problems.append(f"{path}:{number}: trailing whitespace")
            if "\t" in stripped[:len(stripped) - len(stripped.lstrip())]:
                problems.append(f"{path}:{number}: tab indentation")
            fixed.append(stripped)
        if text and not text.endswith("\n"):
            problems.append(f"{path}:{len(lines)}: no newline at the end of the file")
            fixed.append("")
        if fix and fixed != lines:
            write(ROOT / path, "\n".join(fixed))
    return [] if fix else problems


def write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".lint-tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def clang_format(files: list[str], fix: bool) -> list[str]:
    sources = [p for p in files if p.endswith(CXX_SUFFIXES)]
    if fix:
        subprocess.run(["clang-format", "-i", *sources], cwd=ROOT, check=True)
        return []
    run = subprocess.run(["clang-format", "--dry-run", *sources], cwd=ROOT, capture_output=True, text=True)
    return [line.replace(str(ROOT) + "/", "") for line in run.stderr.splitlines() if ": warning:" in line]


def flake8() -> list[str]:
    settings = tomllib.loads((ROOT / "train" / "pyproject.toml").read_text())["tool"]["flake8"]
    args = [f"--max-line-length={settings['max-line-length']}",
            f"--extend-ignore={','.join(settings['extend-ignore'])}", *settings["paths"]]
    run = subprocess.run([sys.executable, "-m", "flake8", *args], cwd=ROOT, capture_output=True, text=True)
    if run.returncode not in (0, 1):
        raise SystemExit(f"lint: flake8 failed to run: {run.stderr.strip()}")
    return run.stdout.splitlines()


TIDY_ARGS = ["--quiet", "--extra-arg=-Wno-unknown-warning-option"]  # the database holds GCC-only flags
# GCC-only options that clang refuses outright (not warnings): dropped from clang-tidy's copy of the
# compile database (lib/CMakeLists.txt says why the build uses each).
GCC_ONLY_OPTIONS = {"-fno-gnu-unique"}


def preprocessed(entry: dict) -> bytes:
    """The translation unit as the compiler sees it (every header included): what clang-tidy's
    findings depend on, besides the flags and the configuration."""
    args = [a for a in shlex.split(entry["command"]) if a != "-c"]
    if "-o" in args:
        i = args.index("-o")
        del args[i:i + 2]
    run = subprocess.run(args + ["-E", "-P", "-o", "-"], cwd=entry["directory"], capture_output=True)
    return run.stdout if run.returncode == 0 else b""


def clang_tidy(build: Path) -> list[str]:
    """clang-tidy on every repository source of the build. Findings are cached in build/lint-cache by a
    hash of the preprocessed source, the command, .clang-tidy and the clang-tidy version, so only
    what changed is analysed again (a full run takes about a minute)."""
    database = build / "compile_commands.json"
    if not database.is_file():
        raise SystemExit(f"lint: {database} is missing: build first (./run build)")
    entries = {e["file"]: e for e in json.loads(database.read_text())
               if e["file"].startswith(str(ROOT) + "/") and "/generated/" not in e["file"]}
    cache = build / "lint-cache"
    cache.mkdir(exist_ok=True)
    for e in entries.values():
        e["command"] = " ".join(a for a in shlex.split(e["command"]) if a not in GCC_ONLY_OPTIONS)
    write(cache / "compile_commands.json", json.dumps(list(entries.values()), indent=1))
    version = subprocess.run(["clang-tidy", "--version"], capture_output=True, text=True).stdout
    config = (ROOT / ".clang-tidy").read_bytes()

    def one(source: str) -> list[str]:
        entry = entries[source]
        unit = preprocessed(entry)
        parts = [unit, entry["command"].encode(), config, version.encode(), " ".join(TIDY_ARGS).encode()]
        key = hashlib.sha256(b"\0".join(parts)).hexdigest()
        hit = cache / f"{key}.txt"
        if unit and hit.is_file():
            return hit.read_text().splitlines()
        run = subprocess.run(["clang-tidy", "-p", str(cache), *TIDY_ARGS, source], cwd=ROOT,
                             capture_output=True, text=True)
        found = [line.replace(str(ROOT) + "/", "") for line in run.stdout.splitlines()
                 if ": error:" in line or ": warning:" in line]
        if run.returncode != 0 and not found:
            # clang-tidy could not analyse the file at all (an option clang refuses, a missing
            # header): that is a finding, not a clean file.
            why = next((line for line in run.stderr.splitlines() if "error" in line), run.stderr.strip()[-300:])
            return [f"{source.replace(str(ROOT) + '/', '')}: error: clang-tidy could not analyse it: {why}"]
        if unit:
            write(hit, "".join(f"{line}\n" for line in found))
        return found

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        found = [line for lines in pool.map(one, sorted(entries)) for line in lines]
    return sorted(set(found))  # a header's finding repeats in every file that includes it


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", type=Path, default=ROOT / "build",
                        help="build directory whose compile_commands.json clang-tidy reads (default: build/)")
    parser.add_argument("--fix", action="store_true", help="apply clang-format and the whitespace rules")
    parser.add_argument("--no-tidy", action="store_true",
                        help="skip clang-tidy (a minute from scratch, seconds when little changed)")
    args = parser.parse_args()
    files = tracked()
    sections = [("whitespace", lambda: whitespace(files, args.fix)),
                ("clang-format", lambda: clang_format(files, args.fix)),
                ("flake8", flake8)]
    if not args.no_tidy:
        sections.append(("clang-tidy", lambda: clang_tidy(args.build.resolve())))
    total = 0
    for name, check in sections:
        problems = check()
        total += len(problems)
        print(f"lint: {name}: {len(problems)} finding{'s' * (len(problems) != 1)}", file=sys.stderr)
        for line in problems:
            print(f"  {line}")
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
