"""argparse types for the verbs' numbers: a bad value is argparse's one-line error and exit
code 2 ("argument --lr: 'nan' is not a positive number"), never a traceback or a silently odd
run."""
from __future__ import annotations

import argparse
import math


def _number(text: str, kind):
    try:
        v = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not {'an integer' if kind is int else 'a number'}") from None
    if kind is float and not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return v


def positive_int(text: str) -> int:
    v = _number(text, int)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{v}: expected a positive integer")
    return v


def count(text: str) -> int:
    """An integer >= 0."""
    v = _number(text, int)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v}: expected 0 or more")
    return v


def positive(text: str) -> float:
    v = _number(text, float)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{v:g}: expected a positive number")
    return v


def non_negative(text: str) -> float:
    v = _number(text, float)
    if v < 0:
        raise argparse.ArgumentTypeError(f"{v:g}: expected 0 or more")
    return v


def decay(text: str) -> float:
    """A learning-rate factor in (0, 1]."""
    v = _number(text, float)
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"{v:g}: expected a factor in (0, 1]")
    return v


def share(text: str) -> float:
    """A share in [0, 1)."""
    v = _number(text, float)
    if not 0 <= v < 1:
        raise argparse.ArgumentTypeError(f"{v:g}: expected a share in [0, 1)")
    return v


def percentile(text: str) -> float:
    """A calibration percentile in (50, 100]: below the median an activation scale clips most values."""
    v = _number(text, float)
    if not 50 < v <= 100:
        raise argparse.ArgumentTypeError(f"{v:g}: expected a percentile in (50, 100]")
    return v


def fps(text: str):
    """'native' or a frame rate inside the runtime's bounds (bvh.MIN_FPS to MAX_FPS)."""
    from .bvh import MAX_FPS, MIN_FPS
    if text == "native":
        return text
    v = _number(text, float)
    if not MIN_FPS <= v <= MAX_FPS:
        raise argparse.ArgumentTypeError(f"{v:g}: expected 'native' or {MIN_FPS:g} to {MAX_FPS:g} frames per second")
    return v
