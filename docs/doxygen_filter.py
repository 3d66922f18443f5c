#!/usr/bin/python3
"""Doxygen's INPUT_FILTER for include/lmm/*.h: the headers document their API with plain `//`
comments, which this turns into Doxygen's, line for line (warnings keep their line numbers):

- the comment block that opens a header -> `///` ... `\\file` (the file's description);
- a block of `//` lines right above a declaration -> `///` (that declaration's description);
- a `// ...` after a declaration or an enumerator on the same line -> `///<`, with the comment
  lines that continue it (a `//` at the same column on the next lines) joined onto it.

A comment above several declarations documents the first of them only: the headers do not say
which comments are meant for a run of declarations. Other comments (inside a body, above a blank
line, after a closing brace) stay plain. Usage:
doxygen_filter.py FILE, the filtered text on stdout.
"""
from __future__ import annotations

import re
import sys

TRAILING = re.compile(r"^(?P<code>\s*\S.*?)(?P<gap>\s+)//(?P<text>(?!/).*)$")
NOT_ATTACHED = re.compile(r"^\s*($|#|}|public:|private:|protected:)")


def is_comment(line: str) -> bool:
    s = line.lstrip()
    return s.startswith("//") and not s.startswith("///")


def to_doc(line: str) -> str:
    i = line.index("//")
    return line[:i] + "///" + line[i + 2:]


def filter_lines(lines: list[str]) -> list[str]:
    out = list(lines)
    n = len(lines)
    i = 0
    first_code = next((k for k, line in enumerate(lines) if line.strip()), n)
    while i < n:
        line = lines[i]
        if is_comment(line):
            start = i
            while i < n and is_comment(lines[i]):
                i += 1
            block = range(start, i)
            if start == first_code:  # the header's opening comment: the file's description
                for k in block:
                    out[k] = to_doc(lines[k])
                out[i - 1] += " \\file"
            elif i < n and not NOT_ATTACHED.match(lines[i]):
                for k in block:
                    out[k] = to_doc(lines[k])
            continue
        m = TRAILING.match(line)
        code = m.group("code").rstrip() if m else ""
        if m and code[-1] in ";,}" and not code.lstrip().startswith("}"):
            column = len(m.group("code")) + len(m.group("gap"))
            text = [m.group("text").strip()]
            j = i + 1
            while j < n and is_comment(lines[j]) and lines[j].index("//") == column:
                text.append(lines[j][column + 2:].strip())
                out[j] = ""
                j += 1
            out[i] = line[:column] + "///< " + " ".join(text)
            i = j
            continue
        i += 1
    return out


def main() -> int:
    with open(sys.argv[1], encoding="utf-8") as f:
        lines = f.read().split("\n")
    sys.stdout.write("\n".join(filter_lines(lines)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
