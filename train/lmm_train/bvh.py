"""BVH reading and writing. Any joint count, any rotation channel order, position channels on any
joint, End Sites (kept for drawing, not joints). Values stay in the file's units here; the
database converts them to metres."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import quat


class BVHError(ValueError):
    """A malformed BVH file; the message names the file and the line."""


@dataclass
class BVH:
    path: str
    names: list
    parents: np.ndarray            # [J]
    offsets: np.ndarray            # [J, 3] file units
    channels: list                 # per joint: list of channel names, e.g. ["Xposition", ..., "Zrotation"]
    frame_time: float
    positions: np.ndarray          # [F, J, 3] local positions (offsets, or position channels)
    rotations: np.ndarray          # [F, J, 4] local rotations
    end_sites: dict = field(default_factory=dict)  # joint index -> [3] offset

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def frames(self) -> int:
        return int(self.positions.shape[0])


_CHANNELS = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"}
# The frame rates a file may have: lib/format/bounds.h's kMinFps and kMaxFps (the runtime refuses
# a model outside them; tests/python/test_bvh.py holds the two equal).
MIN_FPS, MAX_FPS = 1.0, 10000.0


def _tokens(text: str):
    # Lines end at "\n" alone (the file is read with universal newlines), as _sections and the
    # line numbers of the MOTION section count them.
    for lineno, line in enumerate(text.split("\n"), start=1):
        for tok in line.split():
            yield lineno, tok


@dataclass
class _Hierarchy:
    names: list = field(default_factory=list)
    parents: list = field(default_factory=list)
    offsets: list = field(default_factory=list)
    channels: list = field(default_factory=list)
    end_sites: dict = field(default_factory=dict)


class _HierarchyParser:
    """The HIERARCHY section, token by token: each keyword's handler reads its arguments and
    returns how many tokens it used."""

    def __init__(self, path: str, head: str):
        self.path = path
        self.toks = list(_tokens(head))
        self.h = _Hierarchy()
        self.stack = []       # joint indices of open braces; an End Site block is -2 - its owner
        self.pending = None   # ("joint", name) or ("end", None) waiting for its "{"
        self.with_channels = set()  # joints whose CHANNELS line was read
        self.with_offset = set()    # stack entries (joints, End Sites) whose OFFSET was read

    def error(self, lineno, msg: str) -> BVHError:
        return BVHError(f"{self.path}: line {lineno}: {msg}")

    def need(self, i: int, n: int) -> None:
        if i + n >= len(self.toks):
            line = self.toks[-1][0] if self.toks else 1
            raise BVHError(f"{self.path}: line {line}: unexpected end of HIERARCHY")

    def parse(self) -> _Hierarchy:
        handlers = {"HIERARCHY": lambda i, n: 1, "ROOT": self.joint, "JOINT": self.joint, "End": self.end_site,
                    "{": self.open, "}": self.close, "OFFSET": self.offset, "CHANNELS": self.channels}
        if not self.toks or self.toks[0][1] != "HIERARCHY":
            lineno, tok = self.toks[0] if self.toks else (1, "")
            raise self.error(lineno, f"expected 'HIERARCHY' first, found '{tok}'")
        i = 1
        while i < len(self.toks):
            lineno, tok = self.toks[i]
            if self.pending is not None and tok != "{":
                what = f"joint '{self.pending[1]}'" if self.pending[0] == "joint" else "End Site"
                raise self.error(lineno, f"expected '{{' after {what}, found '{tok}'")
            if tok not in handlers or tok == "HIERARCHY":
                raise self.error(lineno, f"unexpected '{tok}' in HIERARCHY")
            i += handlers[tok](i, lineno)
        self.check()
        return self.h

    def joint(self, i, lineno) -> int:
        self.need(i, 1)
        tok = self.toks[i][1]
        if tok == "ROOT" and self.h.names:
            raise self.error(lineno, "a second ROOT; one skeleton per file")
        if tok == "JOINT" and not self.stack:
            raise self.error(lineno, "JOINT outside of any joint's braces")
        if self.stack and self.stack[-1] < 0:
            raise self.error(lineno, f"{tok} inside an End Site (an End Site has no children)")
        name = self.toks[i + 1][1]
        if name in ("{", "}"):
            raise self.error(lineno, f"{tok} without a name")
        self.pending = ("joint", name)
        return 2

    def end_site(self, i, lineno) -> int:
        self.need(i, 1)
        if self.toks[i + 1][1] != "Site":
            raise self.error(lineno, "expected 'End Site'")
        self.pending = ("end", None)
        return 2

    def open(self, i, lineno) -> int:
        h, stack = self.h, self.stack
        if self.pending is None:
            raise self.error(lineno, "'{' without a joint")
        if self.pending[0] == "joint":
            h.parents.append(stack[-1] if stack else -1)
            h.names.append(self.pending[1])
            h.offsets.append(None)
            h.channels.append([])
            stack.append(len(h.names) - 1)
        else:
            if not stack or stack[-1] < 0:
                raise self.error(lineno, "End Site outside of a joint")
            if stack[-1] in h.end_sites:
                raise self.error(lineno, f"joint '{h.names[stack[-1]]}' has a second End Site")
            h.end_sites[stack[-1]] = None  # its OFFSET comes next
            stack.append(-2 - stack[-1])  # encodes the owner joint
        self.pending = None
        return 1

    def close(self, i, lineno) -> int:
        if not self.stack:
            raise self.error(lineno, "unbalanced '}'")
        if self.stack[-1] not in self.with_offset:
            what = "End Site" if self.stack[-1] < 0 else f"joint '{self.h.names[self.stack[-1]]}'"
            raise self.error(lineno, f"{what} has no OFFSET")
        self.stack.pop()
        return 1

    def offset(self, i, lineno) -> int:
        self.need(i, 3)
        try:
            v = [float(self.toks[i + k][1]) for k in (1, 2, 3)]
        except ValueError:
            raise self.error(lineno, "OFFSET needs three numbers") from None
        if not all(math.isfinite(x) for x in v):
            raise self.error(lineno, "OFFSET is not finite")
        if not self.stack:
            raise self.error(lineno, "OFFSET outside of a joint")
        if self.stack[-1] in self.with_offset:
            raise self.error(lineno, "a second OFFSET in one block")
        self.with_offset.add(self.stack[-1])
        if self.stack[-1] <= -2:
            self.h.end_sites[-2 - self.stack[-1]] = np.array(v)
        else:
            self.h.offsets[self.stack[-1]] = v
        return 4

    def channels(self, i, lineno) -> int:
        self.need(i, 1)
        if not self.stack or self.stack[-1] < 0:
            raise self.error(lineno, "CHANNELS outside of a joint")
        try:
            n = int(self.toks[i + 1][1])
        except ValueError:
            raise self.error(lineno, "CHANNELS needs a count") from None
        if not 0 <= n <= 6:
            raise self.error(lineno, f"CHANNELS {n}: expected 0 to 6 channels")
        self.need(i, 1 + n)
        joint = self.stack[-1]
        if joint in self.with_channels:
            raise self.error(lineno, f"joint '{self.h.names[joint]}' has a second CHANNELS line")
        self.with_channels.add(joint)
        chans = [self.toks[i + 2 + k][1] for k in range(n)]
        twice = sorted({c for c in chans if chans.count(c) > 1})
        if twice:
            raise self.error(lineno, f"joint '{self.h.names[joint]}' lists channel {twice[0]} twice")
        bad = [c for c in chans if c not in _CHANNELS]
        if bad:
            raise self.error(lineno, f"CHANNELS {n}: unknown channel '{bad[0]}'")
        if sum(c.endswith("rotation") for c in chans) not in (0, 3):
            raise self.error(lineno, f"joint '{self.h.names[self.stack[-1]]}' needs 0 or 3 rotation channels")
        self.h.channels[self.stack[-1]] = chans
        return 2 + n

    def check(self) -> None:
        h, path = self.h, self.path
        if self.pending is not None:
            what = f"joint '{self.pending[1]}'" if self.pending[0] == "joint" else "End Site"
            raise BVHError(f"{path}: line {self.toks[-1][0]}: {what} has no '{{'")
        if self.stack:
            open_joint = h.names[self.stack[-1]] if self.stack[-1] >= 0 else '?'
            raise BVHError(f"{path}: missing '}}': joint '{open_joint}' is never closed")
        if not h.names:
            raise BVHError(f"{path}: no joints in HIERARCHY")
        for j, o in enumerate(h.offsets):
            if o is None:
                raise BVHError(f"{path}: joint '{h.names[j]}' has no OFFSET")


def _sections(path: str) -> tuple:
    """(HIERARCHY text, MOTION text) of a BVH file."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise BVHError(f"{path}: cannot read: {e.strerror}") from None
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark
    # MOTION as the keyword on its own line, not inside a joint's name.
    m = re.search(r"^[ \t]*MOTION[ \t]*\r?$", text, flags=re.MULTILINE)
    if not m:
        raise BVHError(f"{path}: no MOTION section")
    head, motion = text[:m.start()], text[m.end():]
    if "HIERARCHY" not in head:
        raise BVHError(f"{path}: no HIERARCHY section")
    return head, motion


def _motion_lines(head: str, motion: str) -> list:
    """(line number, text) of the MOTION section's lines that are not blank."""
    first = head.count("\n") + 1  # the MOTION line's number; `motion` starts at its end
    return [(first + k, line) for k, line in enumerate(motion.split("\n")) if line.strip()]


def _motion_header(path: str, lines: list) -> tuple:
    """(frame count, frame time) of the MOTION section: its first two lines, 'Frames: N' and
    'Frame Time: T'."""
    expected = (("Frames:", r"Frames:[ \t]*(\S+)"), ("Frame Time:", r"Frame[ \t]+Time:[ \t]*(\S+)"))
    found = []
    for k, (label, pattern) in enumerate(expected):
        if len(lines) <= k:
            raise BVHError(f"{path}: MOTION needs 'Frames:' and 'Frame Time:' lines")
        lineno, line = lines[k]
        m = re.fullmatch(pattern, line.strip())
        if not m:
            raise BVHError(f"{path}: line {lineno}: expected '{label} ...' (MOTION starts with 'Frames: N', then "
                           f"'Frame Time: T'), found '{line.strip()[:40]}'")
        found.append((lineno, m.group(1)))
    try:
        nframes = int(found[0][1])
    except ValueError:
        raise BVHError(f"{path}: line {found[0][0]}: bad 'Frames:' value '{found[0][1]}'") from None
    try:
        frame_time = float(found[1][1])
    except ValueError:
        raise BVHError(f"{path}: line {found[1][0]}: bad 'Frame Time:' value '{found[1][1]}'") from None
    if nframes <= 0:
        raise BVHError(f"{path}: Frames: {nframes}, expected at least 1")
    if not (math.isfinite(frame_time) and 1.0 / MAX_FPS <= frame_time <= 1.0 / MIN_FPS):
        raise BVHError(f"{path}: Frame Time: {frame_time:g}, expected {1.0 / MAX_FPS:g} to {1.0 / MIN_FPS:g} s "
                       f"({MIN_FPS:g} to {MAX_FPS:g} frames per second)")
    return nframes, frame_time


def _motion_values(path: str, head: str, motion: str, nchan: int, max_frames: int | None) -> tuple:
    """([frames, nchan] channel values, frame time), every value checked to be a finite number."""
    lines = _motion_lines(head, motion)
    nframes, frame_time = _motion_header(path, lines)
    data = lines[2:]
    if nchan == 0:
        raise BVHError(f"{path}: the HIERARCHY declares no channels")
    if len(data) != nframes:  # fewer: a truncated file; more: a wrong count, or lines past the motion
        raise BVHError(f"{path}: 'Frames: {nframes}' but {'only ' if len(data) < nframes else ''}{len(data)} "
                       "motion lines")
    if max_frames is not None:
        nframes = min(nframes, max_frames)
    data = data[:nframes]
    # Line by line: a short line and a long one can add up to the right total.
    for lineno, line in data:
        if len(line.split()) != nchan:
            raise BVHError(f"{path}: line {lineno}: {len(line.split())} values, the HIERARCHY declares {nchan} "
                           "channels")
    try:
        values = np.array(" ".join(line for _, line in data).split(), dtype=np.float64)
    except ValueError:
        for lineno, line in data:
            try:
                [float(v) for v in line.split()]
            except ValueError:
                raise BVHError(f"{path}: line {lineno}: motion values are not numbers") from None
        values = np.array([float(v) for _, line in data for v in line.split()])  # numpy parses as float() does
    values = values.reshape(nframes, nchan)
    if not np.all(np.isfinite(values)):
        f, c = np.argwhere(~np.isfinite(values))[0]
        raise BVHError(f"{path}: line {data[f][0]}: value {c + 1} is {values[f, c]}")
    return values, frame_time


def _local_pose(offsets: np.ndarray, channels: list, values: np.ndarray) -> tuple:
    """Local positions [F, J, 3] (the offsets, or position channels) and rotations [F, J, 4]."""
    nframes, J = len(values), len(offsets)
    positions = np.repeat(offsets[None], nframes, axis=0)
    rotations = np.zeros((nframes, J, 4))
    rotations[..., 0] = 1.0
    col = 0
    for j, chans in enumerate(channels):
        rot_axes, rot_cols = "", []
        for c in chans:
            axis = "xyz".index(c[0].lower())
            if c.endswith("position"):
                positions[:, j, axis] = values[:, col]
            else:
                rot_axes += c[0].lower()
                rot_cols.append(col)
            col += 1
        if rot_axes:
            rotations[:, j] = quat.from_euler(np.radians(values[:, rot_cols]), rot_axes)
    return positions, quat.unroll(rotations)


def load(path, max_frames: int | None = None) -> BVH:
    path = str(path)
    head, motion = _sections(path)
    h = _HierarchyParser(path, head).parse()
    values, frame_time = _motion_values(path, head, motion, sum(len(c) for c in h.channels), max_frames)
    offsets = np.array(h.offsets, dtype=np.float64)
    positions, rotations = _local_pose(offsets, h.channels, values)
    return BVH(path=path, names=h.names, parents=np.array(h.parents), offsets=offsets, channels=h.channels,
               frame_time=frame_time, positions=positions, rotations=rotations, end_sites=h.end_sites)
