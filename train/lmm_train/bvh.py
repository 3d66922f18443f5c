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


def _tokens(text: str):
    for lineno, line in enumerate(text.splitlines(), start=1):
        for tok in line.split():
            yield lineno, tok


def load(path, max_frames: int | None = None) -> BVH:
    path = str(path)
    try:
        text = Path(path).read_text(errors="replace")
    except OSError as e:
        raise BVHError(f"{path}: cannot read: {e.strerror}") from None
    head, sep, motion = text.partition("MOTION")
    if not sep:
        raise BVHError(f"{path}: no MOTION section")
    if "HIERARCHY" not in head:
        raise BVHError(f"{path}: no HIERARCHY section")

    names, parents, offsets, channels, end_sites = [], [], [], [], {}
    stack = []          # joint indices of open braces; -2 marks an End Site block
    pending = None      # ("joint", name) or ("end",) waiting for its "{"
    toks = list(_tokens(head))
    i = 0

    def need(n):
        if i + n >= len(toks):
            raise BVHError(f"{path}: line {toks[-1][0] if toks else 1}: unexpected end of HIERARCHY")

    while i < len(toks):
        lineno, tok = toks[i]
        if tok == "HIERARCHY":
            i += 1
        elif tok in ("ROOT", "JOINT"):
            need(1)
            if tok == "ROOT" and names:
                raise BVHError(f"{path}: line {lineno}: a second ROOT; one skeleton per file")
            if tok == "JOINT" and not stack:
                raise BVHError(f"{path}: line {lineno}: JOINT outside of any joint's braces")
            pending = ("joint", toks[i + 1][1], lineno)
            i += 2
        elif tok == "End":
            need(1)
            if toks[i + 1][1] != "Site":
                raise BVHError(f"{path}: line {lineno}: expected 'End Site'")
            pending = ("end", None, lineno)
            i += 2
        elif tok == "{":
            if pending is None:
                raise BVHError(f"{path}: line {lineno}: '{{' without a joint")
            if pending[0] == "joint":
                parents.append(stack[-1] if stack else -1)
                names.append(pending[1])
                offsets.append(None)
                channels.append([])
                stack.append(len(names) - 1)
            else:
                if not stack or stack[-1] < 0:
                    raise BVHError(f"{path}: line {lineno}: End Site outside of a joint")
                stack.append(-2 - stack[-1])  # encodes the owner joint
            pending = None
            i += 1
        elif tok == "}":
            if not stack:
                raise BVHError(f"{path}: line {lineno}: unbalanced '}}'")
            stack.pop()
            i += 1
        elif tok == "OFFSET":
            need(3)
            try:
                v = [float(toks[i + k][1]) for k in (1, 2, 3)]
            except ValueError:
                raise BVHError(f"{path}: line {lineno}: OFFSET needs three numbers") from None
            if not all(math.isfinite(x) for x in v):
                raise BVHError(f"{path}: line {lineno}: OFFSET is not finite")
            if not stack:
                raise BVHError(f"{path}: line {lineno}: OFFSET outside of a joint")
            if stack[-1] <= -2:
                end_sites[-2 - stack[-1]] = np.array(v)
            else:
                offsets[stack[-1]] = v
            i += 4
        elif tok == "CHANNELS":
            need(1)
            if not stack or stack[-1] < 0:
                raise BVHError(f"{path}: line {lineno}: CHANNELS outside of a joint")
            try:
                n = int(toks[i + 1][1])
            except ValueError:
                raise BVHError(f"{path}: line {lineno}: CHANNELS needs a count") from None
            need(1 + n)
            chans = [toks[i + 2 + k][1] for k in range(n)]
            bad = [c for c in chans if c not in _CHANNELS]
            if bad or n not in (0, 3, 6) and not (0 < n <= 6):
                raise BVHError(f"{path}: line {lineno}: CHANNELS {n}: unknown channel '{bad[0] if bad else n}'")
            if sum(c.endswith("rotation") for c in chans) not in (0, 3):
                raise BVHError(f"{path}: line {lineno}: joint '{names[stack[-1]]}' needs 0 or 3 rotation channels")
            channels[stack[-1]] = chans
            i += 2 + n
        else:
            raise BVHError(f"{path}: line {lineno}: unexpected '{tok}' in HIERARCHY")
    if stack:
        raise BVHError(f"{path}: missing '}}': joint '{names[stack[-1]] if stack[-1] >= 0 else '?'}' is never closed")
    if not names:
        raise BVHError(f"{path}: no joints in HIERARCHY")
    for j, o in enumerate(offsets):
        if o is None:
            raise BVHError(f"{path}: joint '{names[j]}' has no OFFSET")

    # MOTION
    header_lines = head.count("\n") + 1
    lines = motion.splitlines()
    frames_m = re.search(r"Frames:\s*(\S+)", motion)
    time_m = re.search(r"Frame Time:\s*(\S+)", motion)
    if not frames_m or not time_m:
        raise BVHError(f"{path}: MOTION needs 'Frames:' and 'Frame Time:' lines")
    try:
        nframes = int(frames_m.group(1))
        frame_time = float(time_m.group(1))
    except ValueError:
        raise BVHError(f"{path}: bad 'Frames:' or 'Frame Time:' value") from None
    if nframes <= 0:
        raise BVHError(f"{path}: Frames: {nframes}, expected at least 1")
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise BVHError(f"{path}: Frame Time: {frame_time}, expected a positive number")
    start = next(k for k, l in enumerate(lines) if "Frame Time:" in l) + 1
    data_lines = [l for l in lines[start:] if l.strip()]
    if max_frames is not None:
        nframes = min(nframes, max_frames)
    if len(data_lines) < nframes:
        raise BVHError(f"{path}: 'Frames: {nframes}' but only {len(data_lines)} motion lines")
    data_lines = data_lines[:nframes]
    nchan = sum(len(c) for c in channels)
    try:
        values = np.array(" ".join(data_lines).split(), dtype=np.float64)
    except ValueError:
        for k, l in enumerate(data_lines):
            try:
                [float(v) for v in l.split()]
            except ValueError:
                raise BVHError(f"{path}: line {header_lines + start + k}: motion values are not numbers") from None
        raise
    if values.size != nframes * nchan:
        for k, l in enumerate(data_lines):
            if len(l.split()) != nchan:
                raise BVHError(f"{path}: line {header_lines + start + k}: {len(l.split())} values, "
                               f"the HIERARCHY declares {nchan} channels")
    values = values.reshape(nframes, nchan)
    if not np.all(np.isfinite(values)):
        f, c = np.argwhere(~np.isfinite(values))[0]
        raise BVHError(f"{path}: line {header_lines + start + f}: value {c + 1} is {values[f, c]}")

    J = len(names)
    offsets_a = np.array(offsets, dtype=np.float64)
    positions = np.repeat(offsets_a[None], nframes, axis=0)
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
    return BVH(path=path, names=names, parents=np.array(parents), offsets=offsets_a, channels=channels,
               frame_time=frame_time, positions=positions, rotations=quat.unroll(rotations), end_sites=end_sites)


def save(path, names, parents, offsets, positions, rotations, frame_time: float,
         order: str = "zyx", position_joints=(0,), end_sites: dict | None = None) -> None:
    """Writes a BVH: joints in `position_joints` get position channels, every joint 3 rotation
    channels in `order`. positions/rotations are local, [F, J, 3] and [F, J, 4], in file units."""
    parents = list(parents)
    children = {j: [c for c in range(len(parents)) if parents[c] == j] for j in range(len(parents))}
    rot_ch = " ".join(f"{a.upper()}rotation" for a in order)
    out = ["HIERARCHY"]
    chan_of = {}

    def emit(j, depth):
        ind = "\t" * depth
        out.append(f"{ind}{'ROOT' if parents[j] < 0 else 'JOINT'} {names[j]}")
        out.append(f"{ind}{{")
        o = offsets[j]
        out.append(f"{ind}\tOFFSET {o[0]:.6f} {o[1]:.6f} {o[2]:.6f}")
        if j in position_joints:
            out.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot_ch}")
            chan_of[j] = 6
        else:
            out.append(f"{ind}\tCHANNELS 3 {rot_ch}")
            chan_of[j] = 3
        for c in children[j]:
            emit(c, depth + 1)
        if not children[j]:
            e = (end_sites or {}).get(j, np.zeros(3))
            out.append(f"{ind}\tEnd Site")
            out.append(f"{ind}\t{{")
            out.append(f"{ind}\t\tOFFSET {e[0]:.6f} {e[1]:.6f} {e[2]:.6f}")
            out.append(f"{ind}\t}}")
        out.append(f"{ind}}}")

    order_joints = []

    def walk(j):
        order_joints.append(j)
        for c in children[j]:
            walk(c)

    for r in [j for j in range(len(parents)) if parents[j] < 0]:
        emit(r, 0)
        walk(r)
    euler = np.degrees(quat.to_euler(rotations, order))
    out.append("MOTION")
    out.append(f"Frames: {positions.shape[0]}")
    out.append(f"Frame Time: {frame_time:.8f}")
    for f in range(positions.shape[0]):
        vals = []
        for j in order_joints:
            if chan_of[j] == 6:
                vals.extend(positions[f, j])
            vals.extend(euler[f, j])
        out.append(" ".join(f"{v:.6f}" for v in vals))
    Path(path).write_text("\n".join(out) + "\n")
