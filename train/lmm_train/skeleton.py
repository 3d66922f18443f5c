"""Which joints are the hips, feet, toes and hands, and what the file's units are: detected from
common names and proportions, or set in a small TOML skeleton file:

    [joints]              # any subset; the rest is detected
    hips = "Hips"
    left_foot = "LeftFoot"
    right_foot = "RightFoot"
    left_toe = "LeftToe"
    right_toe = "RightToe"
    left_hand = "LeftHand"
    right_hand = "RightHand"

    [units]
    metres_per_unit = 0.01   # centimetres

    [mirror]                 # left/right pairs for mirroring, when names do not say it
    pairs = [["LeftFoot", "RightFoot"]]
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import UserError

ROLES = ("hips", "left_foot", "right_foot", "left_toe", "right_toe", "left_hand", "right_hand")
REQUIRED = ("hips", "left_foot", "right_foot")
_KEYWORDS = {
    "hips": ("hips", "hip", "pelvis"),
    "foot": ("foot", "ankle"),
    "toe": ("toe", "toes", "toebase", "ball"),
    "hand": ("hand", "wrist"),
}
_EXAMPLES = {
    "hips": "Hips, Pelvis", "left_foot": "LeftFoot, Foot_L, LeftAnkle", "right_foot": "RightFoot, Foot_R, RightAnkle",
    "left_toe": "LeftToe, Toes_L", "right_toe": "RightToe, Toes_R", "left_hand": "LeftHand, Hand_L, LeftWrist",
    "right_hand": "RightHand, Hand_R, RightWrist",
}
UNITS = {"metres": 1.0, "centimetres": 0.01, "millimetres": 0.001, "inches": 0.0254,
         "CMU units (inches / 0.45)": 0.0254 / 0.45}


@dataclass
class SkeletonConfig:
    joints: dict = field(default_factory=dict)      # role -> joint name
    metres_per_unit: float | None = None
    mirror_pairs: list = field(default_factory=list)
    source: str = "detected"


def load_config(path) -> SkeletonConfig:
    try:
        data = tomllib.loads(Path(path).read_text())
    except OSError as e:
        raise UserError(f"{path}: cannot read skeleton file: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise UserError(f"{path}: not valid TOML: {e}") from None
    cfg = SkeletonConfig(source=str(path))
    for role, name in data.get("joints", {}).items():
        if role not in ROLES:
            raise UserError(f"{path}: unknown joint role '{role}' (known: {', '.join(ROLES)})")
        cfg.joints[role] = str(name)
    units = data.get("units", {})
    if "metres_per_unit" in units:
        cfg.metres_per_unit = float(units["metres_per_unit"])
        if not (cfg.metres_per_unit > 0 and math.isfinite(cfg.metres_per_unit)):
            raise UserError(f"{path}: metres_per_unit must be positive")
    cfg.mirror_pairs = [tuple(p) for p in data.get("mirror", {}).get("pairs", [])]
    return cfg


def _words(name: str) -> tuple:
    """(side, lowercase base word) of a joint name: 'LeftFoot' -> ('l', 'foot'), 'Foot_R' -> ('r', 'foot')."""
    n = name
    side = None
    for pat, s in ((r"^(?:Left|left|LEFT)[_ ]?(.*)$", "l"), (r"^(?:Right|right|RIGHT)[_ ]?(.*)$", "r"),
                   (r"^(.*?)[_ ]?(?:Left|left)$", "l"), (r"^(.*?)[_ ]?(?:Right|right)$", "r"),
                   (r"^(.*)[_.][Ll]$", "l"), (r"^(.*)[_.][Rr]$", "r"),
                   (r"^[Ll][_.](.*)$", "l"), (r"^[Rr][_.](.*)$", "r"),
                   (r"^L([A-Z].*)$", "l"), (r"^R([A-Z].*)$", "r")):
        m = re.match(pat, n)
        if m:
            side, n = s, m.group(1)
            break
    return side, re.sub(r"[^a-z]", "", n.lower())


def detect_roles(names: list, cfg: SkeletonConfig, path: str) -> dict:
    """role -> joint index. Missing required joints are an error naming them."""
    index = {n: i for i, n in enumerate(names)}
    roles = {}
    for role, name in cfg.joints.items():
        if name not in index:
            raise UserError(f"{path}: the skeleton file names joint '{name}' for {role}, "
                            f"but the skeleton has no such joint")
        roles[role] = index[name]
    words = [_words(n) for n in names]
    for role in ROLES:
        if role in roles:
            continue
        if role == "hips":
            cands = [i for i, (s, w) in enumerate(words) if s is None and w in _KEYWORDS["hips"]]
        else:
            side, kind = role.split("_")
            want = side[0]
            cands = [i for i, (s, w) in enumerate(words) if s == want and w in _KEYWORDS[kind]]
            # prefer the keyword order (foot over ankle, hand over wrist)
            cands.sort(key=lambda i: _KEYWORDS[kind].index(words[i][1]))
        if cands:
            roles[role] = cands[0]
    for role in REQUIRED:
        if role not in roles:
            raise UserError(f"{path}: no {role.replace('_', ' ')} joint: looked for names like {_EXAMPLES[role]}. "
                            f"Name it in a skeleton file (--skeleton FILE.toml, [joints] {role} = \"...\")")
    return roles


def chain_length(offsets: np.ndarray, parents, joint: int, ancestor: int) -> float:
    length, j = 0.0, joint
    while j != ancestor and j >= 0:
        length += float(np.linalg.norm(offsets[j]))
        j = parents[j]
    return length


def detect_units(offsets: np.ndarray, parents, roles: dict, cfg: SkeletonConfig, path: str) -> tuple:
    """(metres per file unit, how it was decided) from the hip-to-foot length of a human (~0.9 m)."""
    if cfg.metres_per_unit is not None:
        return cfg.metres_per_unit, f"set in {cfg.source}"
    leg = 0.5 * (chain_length(offsets, parents, roles["left_foot"], roles["hips"]) +
                 chain_length(offsets, parents, roles["right_foot"], roles["hips"]))
    if not leg > 0:
        raise UserError(f"{path}: the legs have zero length; set [units] metres_per_unit in a skeleton file")
    name, scale = min(UNITS.items(), key=lambda kv: abs(math.log(leg * kv[1] / 0.9)))
    metres = leg * scale
    if not 0.4 < metres < 1.6:
        raise UserError(f"{path}: cannot tell the units (hip to foot is {leg:.3g} file units); "
                        f"set [units] metres_per_unit in a skeleton file")
    return scale, f"detected: {name} (hip to foot {metres:.2f} m)"


def mirror_map(names: list, cfg: SkeletonConfig) -> np.ndarray:
    """For each joint, the index of its left/right counterpart (itself for central joints)."""
    index = {n: i for i, n in enumerate(names)}
    out = np.arange(len(names))
    for a, b in cfg.mirror_pairs:
        for name in (a, b):
            if name not in index:
                raise UserError(f"{cfg.source}: [mirror] pairs names joint '{name}', which the skeleton does not have "
                                f"(it has: {', '.join(names)})")
        out[index[a]], out[index[b]] = index[b], index[a]
    explicit = {n for p in cfg.mirror_pairs for n in p}
    for i, n in enumerate(names):
        if n in explicit:
            continue
        swaps = [("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT")]
        cand = None
        for a, b in swaps:
            if a in n:
                cand = n.replace(a, b)
            elif b in n:
                cand = n.replace(b, a)
            if cand in index:
                break
            cand = None
        if cand is None:
            for pa, pb in ((r"_L$", "_R"), (r"_R$", "_L"), (r"_l$", "_r"), (r"_r$", "_l"),
                           (r"^L_", "R_"), (r"^R_", "L_"),
                           (r"^L(?=[A-Z])", "R"), (r"^R(?=[A-Z])", "L"), (r"^l(?=[a-z])", "r"), (r"^r(?=[a-z])", "l")):
                c = re.sub(pa, pb, n)
                if c != n and c in index:
                    cand = c
                    break
        if cand is not None:
            out[i] = index[cand]
    return out
