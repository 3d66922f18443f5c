"""The Stepper and Projector of a model file against its raw database, with the networks as the
runtime computes them (arith.evaluate: float32, or the int8 emulation):

  stepper rollout: from every k-th frame (with N more frames in its clip) roll (x, z) N frames
  with the stepper's deltas, decompress each, and compare the character-space joints (cm) with
  the database's frames k+1 .. k+N: mean, p99 and max over every joint of those N frames;

  projector: for database frames with Gaussian noise of 0, 0.5 and 1 times x's per-dimension
  std, the exact nearest database frame in the matcher's space; a query is a hit when the
  decompressed projection (x*, z*) is within 1 cm mean joint error of that frame's decompressed
  pose (its stored x, z: the projector's own error, not the decompressor's); the mean error of
  the misses; the error against the frame's raw pose too; and the projection's feature distance
  to the query against the nearest frame's (matcher units)."""
from __future__ import annotations

import numpy as np

from . import arith, lmmfile
from .errors import UserError
from .evaluate import pose_errors, raw_poses, weights_dtype

HORIZONS = (10, 20, 60)
NOISE_LEVELS = (0.0, 0.5, 1.0)
HIT_CM = 1.0


def _networks(model: lmmfile.ModelFile) -> dict:
    nets = {r: model.network(r) for r in ("decompressor", "stepper", "projector")}
    missing = [r for r, n in nets.items() if n is None]
    if missing:
        raise UserError(f"the model has no {' and no '.join(missing)} network (export --stepper, --projector)")
    db = model.database
    if db is None or db.x is None or db.z is None:
        raise UserError("the model has no compressed database (x and z)")
    return nets


def _stats(v: np.ndarray) -> dict:
    return {"mean_cm": float(v.mean()), "p99_cm": float(np.percentile(v, 99)), "max_cm": float(v.max())}


def stepper_rollout(model: lmmfile.ModelFile, y: np.ndarray, every: int, horizons=HORIZONS) -> list:
    nets = _networks(model)
    X, Z = model.database.x.dequantised(), model.database.z.dequantised()
    F = X.shape[1]
    end = np.zeros(len(X), np.int64)
    for _, s, e in model.database.clips:
        end[s:e] = e
    out = []
    for n in horizons:
        starts = np.arange(0, len(X), every)
        starts = starts[starts + n < end[starts]]
        row = {"frames_ahead": int(n), "starts": int(len(starts))}
        if len(starts) == 0:
            out.append({**row, "mean_cm": None, "p99_cm": None, "max_cm": None})
            continue
        x, z = X[starts], Z[starts]
        preds = []
        for _ in range(n):
            d = arith.evaluate(nets["stepper"], np.concatenate([x, z], axis=1))
            x, z = (x + d[:, :F]).astype(np.float32), (z + d[:, F:]).astype(np.float32)
            preds.append(np.concatenate([x, z], axis=1))
        frames = (starts[None, :] + np.arange(1, n + 1)[:, None]).reshape(-1)
        y_pred = arith.evaluate(nets["decompressor"], np.concatenate(preds))
        pos, _ = pose_errors(y_pred, y[frames], model.skeleton.parents)
        out.append({**row, **_stats(pos)})
    return out


def projector_accuracy(model: lmmfile.ModelFile, y: np.ndarray, every: int, levels=NOISE_LEVELS,
                       seed: int = 0) -> list:
    from .projector import NearestSearch, matcher_space
    nets = _networks(model)
    X, Z = model.database.x.dequantised(), model.database.z.dequantised()
    F = X.shape[1]
    m_mean, m_scale = matcher_space(X)
    search = NearestSearch((X - m_mean) / m_scale)
    std = X.astype(np.float64).std(0)
    frames = np.arange(0, len(X), every)
    rng = np.random.default_rng(seed)
    out = []
    for level in levels:
        q = (X[frames] + level * std * rng.normal(size=(len(frames), F))).astype(np.float32)
        nearest = search((q - m_mean) / m_scale)
        p = arith.evaluate(nets["projector"], q)
        y_pred = arith.evaluate(nets["decompressor"], p)
        y_near = arith.evaluate(nets["decompressor"], np.concatenate([X[nearest], Z[nearest]], axis=1))
        err = pose_errors(y_pred, y_near, model.skeleton.parents)[0].mean(axis=1)
        raw_err = pose_errors(y_pred, y[nearest], model.skeleton.parents)[0].mean(axis=1)
        miss = err >= HIT_CM
        d_proj = np.linalg.norm((p[:, :F] - q) / m_scale, axis=1)
        d_near = np.linalg.norm((X[nearest] - q) / m_scale, axis=1)
        out.append({"noise_std": float(level), "queries": int(len(frames)), "hit_rate": float(1.0 - miss.mean()),
                    "miss_mean_cm": float(err[miss].mean()) if miss.any() else 0.0, "mean_cm": float(err.mean()),
                    "p99_cm": float(np.percentile(err, 99)), "raw_mean_cm": float(raw_err.mean()),
                    "projected_distance": float(d_proj.mean()),
                    "nearest_distance": float(d_near.mean()), "distance_excess": float((d_proj - d_near).mean())})
    return out


def summary(model: lmmfile.ModelFile, raw: lmmfile.ModelFile, every: int = 30) -> dict:
    if every <= 0:
        raise UserError(f"--every {every}: expected a positive number of frames")
    nets = _networks(model)
    y = raw_poses(model, raw)
    return {"frames": int(model.database.frames), "every": int(every),
            "weights_dtype": {r: weights_dtype(n) for r, n in nets.items()},
            "stepper": stepper_rollout(model, y, every), "projector": projector_accuracy(model, y, every)}


JSON_HELP = """JSON keys: frames, every, weights_dtype {decompressor, stepper, projector}; stepper: a list, one per
N in 10, 20, 60: frames_ahead (N), starts (rollouts), mean_cm, p99_cm, max_cm (joint position error over
every joint of the N rolled frames; null without starts); projector: a list, one per noise level:
noise_std (0, 0.5, 1: times x's per-dimension std), queries, hit_rate (share within 1 cm mean joint error
of the exact nearest frame's decompressed pose), miss_mean_cm (the misses' mean error, 0 without misses),
mean_cm, p99_cm (every query's mean joint error), raw_mean_cm (the same against the nearest frame's raw
pose), projected_distance and nearest_distance (mean distance of the
projection's and the nearest frame's features to the query, matcher units), distance_excess (their
difference's mean); seconds."""
