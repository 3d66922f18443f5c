"""Synthetic BVH files for tests: a small humanoid whose motion is known exactly."""
from __future__ import annotations

import numpy as np

JOINTS = [  # name, parent, offset (cm)
    ("Hips", None, (0, 90, 0)),
    ("LeftUpLeg", "Hips", (10, 0, 0)), ("LeftLeg", "LeftUpLeg", (0, -42, 0)), ("LeftFoot", "LeftLeg", (0, -42, 0)),
    ("LeftToe", "LeftFoot", (0, -5, 12)),
    ("RightUpLeg", "Hips", (-10, 0, 0)), ("RightLeg", "RightUpLeg", (0, -42, 0)),
    ("RightFoot", "RightLeg", (0, -42, 0)),
    ("RightToe", "RightFoot", (0, -5, 12)),
    ("Spine", "Hips", (0, 10, 0)), ("Neck", "Spine", (0, 40, 0)), ("Head", "Neck", (0, 10, 0)),
    ("LeftArm", "Spine", (15, 35, 0)), ("LeftHand", "LeftArm", (0, -50, 0)),
    ("RightArm", "Spine", (-15, 35, 0)), ("RightHand", "RightArm", (0, -50, 0)),
]


def write(path, frames: int = 120, fps: float = 30.0, speed_cm_s: float = 100.0, heading_deg: float = 0.0,
          names=None, order: str = "ZYX", bad: str | None = None) -> None:
    """A character gliding in a straight line at `speed` toward `heading` (degrees about Y from +Z),
    in a fixed standing pose; `bad` injects one defect for parser tests."""
    names = names or [j[0] for j in JOINTS]
    children = {}
    for (n, p, _), nm in zip(JOINTS, names):
        children.setdefault(p, []).append(nm)
    offs = {nm: o for (n, p, o), nm in zip(JOINTS, names)}
    index = [j[0] for j in JOINTS]
    parent_name = {nm: (None if p is None else names[index.index(p)]) for (n, p, o), nm in zip(JOINTS, names)}
    kids = {}
    for nm in names:
        kids.setdefault(parent_name[nm], []).append(nm)
    rot = " ".join(f"{a}rotation" for a in order)
    lines = ["HIERARCHY"]
    order_out = []

    def emit(nm, depth):
        ind = "\t" * depth
        lines.append(f"{ind}{'ROOT' if depth == 0 else 'JOINT'} {nm}")
        lines.append(f"{ind}{{")
        o = offs[nm]
        lines.append(f"{ind}\tOFFSET {o[0]} {o[1]} {o[2]}")
        nch = 6 if depth == 0 else 3
        if bad == "channels" and nm == "Spine":
            lines.append(f"{ind}\tCHANNELS 3 Zrotation Yrotation Wrotation")
        else:
            lines.append(f"{ind}\tCHANNELS {nch} " + ("Xposition Yposition Zposition " if depth == 0 else "") + rot)
        order_out.append(nm)
        for c in kids.get(nm, []):
            emit(c, depth + 1)
        if not kids.get(nm):
            lines.extend([f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET 0 0 1", f"{ind}\t}}"])
        if not (bad == "brace" and nm == "LeftLeg"):
            lines.append(f"{ind}}}")

    emit(names[0], 0)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {1.0 / fps:.8f}"]
    h = np.radians(heading_deg)
    d = np.array([np.sin(h), 0.0, np.cos(h)])
    rows = frames - 3 if bad == "short" else frames
    for f in range(rows):
        p = np.array([0.0, 90.0, 0.0]) + d * speed_cm_s * f / fps
        vals = list(p)
        euler = {"Z": 0.0, "Y": heading_deg, "X": 0.0}
        for nm in order_out:
            if nm == names[0]:
                vals += [euler[a] for a in order]
            else:
                vals += [0.0, 0.0, 0.0]
        if bad == "nan" and f == 5:
            vals[7] = float("nan")
        lines.append(" ".join(f"{v:.6f}" if np.isfinite(v) else "nan" for v in vals))
    open(path, "w").write("\n".join(lines) + "\n")
