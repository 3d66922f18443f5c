"""The feature vector x and pose vector y layouts, read from the one table the trainer and the
runtime share: schemas/layouts.json (its "about" fields say what each segment holds).

A segment has a "size" (its length) or a "per_joint" length (for each stored joint 1..J-1: joint 0
is the simulation bone, whose velocities are the root segments). Every slice of x or y goes through
a segment's name: `segment` reads one, `pack` builds a vector from named parts in table order.
"""
from __future__ import annotations

import functools
import json

import numpy as np

from . import resources
from .lmmfile import Layout

TABLE = resources.layouts_table()
ROTATION = "local_rotation_xform_xy"   # the first two columns of each rotation matrix, row-major 3x2
ROTATION_SHAPE = (3, 2)


@functools.lru_cache(maxsize=None)
def table() -> dict:
    """The parsed table: {"feature": [...], "pose": [...]} (each entry a dict with "name" and
    "size" or "per_joint")."""
    return json.loads(TABLE.read_text())


def _per_joint() -> dict:
    return {e["name"]: e["per_joint"] for kind in ("feature", "pose") for e in table()[kind] if "per_joint" in e}


def _layout(entries, joints: int) -> Layout:
    out, offset = [], 0
    for e in entries:
        size = e["size"] if "size" in e else e["per_joint"] * (joints - 1)
        out.append((e["name"], offset, size))
        offset += size
    return Layout(size=offset, segments=out)


def matcher_weights() -> dict:
    """Each feature's weight in the matching search, by name (the reference's database.h weights)."""
    return {e["name"]: float(e["matcher_weight"]) for e in table()["feature"]}


def feature_layout() -> Layout:
    return _layout(table()["feature"], joints=1)


def pose_layout(joints: int) -> Layout:
    return _layout(table()["pose"], joints)


def character_layout(joints: int) -> Layout:
    """q, the Compressor's input besides y: the pose's per-joint segments in character space
    (forward kinematics from the simulation bone), each "local_*" named "character_*"."""
    entries = [{"name": "character_" + e["name"].removeprefix("local_"), "per_joint": e["per_joint"]}
               for e in table()["pose"] if "per_joint" in e]
    return _layout(entries, joints)


def groups(layout: Layout) -> list:
    """The slice of every segment, in order."""
    return [slice(o, o + n) for _, o, n in layout.segments]


def joints_from_pose_size(n: int) -> int:
    """J (the simulation bone included) of pose vectors of n values."""
    fixed = sum(e.get("size", 0) for e in table()["pose"])
    per = sum(e.get("per_joint", 0) for e in table()["pose"])
    if n < fixed or (n - fixed) % per:
        raise ValueError(f"{n} values is not a pose vector ({fixed} + {per} per joint)")
    return (n - fixed) // per + 1


def _per_joint_length(name: str) -> int | None:
    per = _per_joint().get(name)
    if per is None and name.startswith("character_"):
        per = _per_joint().get("local_" + name.removeprefix("character_"))
    return per


def segment(v, layout: Layout, name: str):
    """The view of segment `name` of vectors v [..., layout.size] (numpy arrays or torch tensors
    alike): [..., size], or [..., J-1, per_joint] for a per-joint segment."""
    if v.shape[-1] != layout.size:
        raise ValueError(f"vectors of {v.shape[-1]} values for a layout of {layout.size}")
    part = v[..., layout.segment(name)]
    per = _per_joint_length(name)
    return part if per is None else part.reshape(tuple(v.shape[:-1]) + (-1, per))


def rotations(v, layout: Layout, name: str = ROTATION):
    """A rotation segment (by default the pose's local rotations) of vectors v as [..., J-1, 3, 2]:
    the first two columns of each matrix."""
    r = segment(v, layout, name)
    return r.reshape(tuple(r.shape[:-1]) + ROTATION_SHAPE)


def pack(parts: dict, layout: Layout):
    """Vectors [..., layout.size] from every segment's part, given by name as `segment` returns it
    ([..., size], or [..., J-1, per_joint]); numpy arrays or torch tensors alike."""
    missing = [n for n, _, _ in layout.segments if n not in parts]
    extra = [n for n in parts if not layout.has(n)]
    if missing or extra:
        raise KeyError(f"parts missing {missing}, unknown {extra}")
    flat = []
    for name, _, size in layout.segments:
        p = parts[name]
        lead = tuple(p.shape[:-2]) if _per_joint_length(name) is not None else tuple(p.shape[:-1])
        p = p.reshape(lead + (-1,))
        if p.shape[-1] != size:
            raise ValueError(f"{name}: {p.shape[-1]} values, the layout has {size}")
        flat.append(p)
    if hasattr(flat[0], "detach"):  # torch tensors
        import torch
        return torch.cat(flat, dim=-1)
    return np.concatenate(flat, axis=-1)
