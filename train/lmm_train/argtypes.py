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


def _checked(kind, ok, expected: str):
    """An argparse type: `text` as `kind`, refused unless ok(value)."""
    def parse(text: str):
        v = _number(text, kind)
        if not ok(v):
            raise argparse.ArgumentTypeError(f"{text}: expected {expected}")
        return v
    return parse


positive_int = _checked(int, lambda v: v > 0, "a positive integer")
count = _checked(int, lambda v: v >= 0, "0 or more")
positive = _checked(float, lambda v: v > 0, "a positive number")
non_negative = _checked(float, lambda v: v >= 0, "0 or more")
decay = _checked(float, lambda v: 0 < v <= 1, "a factor in (0, 1]")  # a learning-rate factor
share = _checked(float, lambda v: 0 <= v < 1, "a share in [0, 1)")
# A calibration percentile: below the median an activation scale would clip most values.
percentile = _checked(float, lambda v: 50 < v <= 100, "a percentile in (50, 100]")


def fps(text: str):
    """'native' or a frame rate inside the runtime's bounds (bvh.MIN_FPS to MAX_FPS)."""
    from .bvh import MAX_FPS, MIN_FPS
    if text == "native":
        return text
    v = _number(text, float)
    if not MIN_FPS <= v <= MAX_FPS:
        raise argparse.ArgumentTypeError(f"{v:g}: expected 'native' or {MIN_FPS:g} to {MAX_FPS:g} frames per second")
    return v
