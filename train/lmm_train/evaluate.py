"""Decompress every frame, run forward kinematics, and compare the character-space joints with
the raw database: errors in centimetres (over every joint of every frame, the simulation bone
excluded), rotation error in degrees, bytes and the study's compression ratio."""
from __future__ import annotations

import numpy as np

from . import arith, layouts, lmmfile, quat
from .posefk import pose_fk
from .errors import UserError


DTYPE_NAMES = {"f32": "float32", "f16": "float16", "i8": "int8", "i4": "int4"}  # as lmm::dtype_name


def decompress_all(model: lmmfile.ModelFile) -> np.ndarray:
    net = model.network("decompressor")
    if net is None:
        raise UserError("the model has no decompressor")
    db = model.database
    if db is None or db.x is None or (db.z is None and db.z_keys is None):
        raise UserError("the model has no compressed database (x and z)")
    from . import corrections
    inputs = np.concatenate([db.x.dequantised(), latents(db)], axis=1)
    return corrections.apply(arith.evaluate(net, inputs), db.y_corrections)


def latents(db: lmmfile.Database) -> np.ndarray:
    """Every frame's z as the runtime reads it: stored per frame, or interpolated between keys."""
    from . import keys
    if db.z_keys is not None:
        return keys.decode(db.z_keys, db.clips, db.frames)
    return db.z.dequantised()


def latent_bytes(db: lmmfile.Database) -> int:
    """The latents' bytes in the file, as `lmm compare`'s latent_bytes."""
    return db.z_keys.stored_bytes() if db.z_keys is not None else db.z.stored_bytes()


def pose_errors(y_pred: np.ndarray, y_true: np.ndarray, parents, chunk: int = 8192) -> tuple:
    """Per (frame, joint) position error in cm and rotation error in degrees, joints 1..J-1."""
    pos_err, rot_err = [], []
    for i in range(0, len(y_true), chunk):
        gr_p, gp_p = pose_fk(y_pred[i:i + chunk].astype(np.float64), parents)
        gr_t, gp_t = pose_fk(y_true[i:i + chunk].astype(np.float64), parents)
        pos_err.append(np.linalg.norm(gp_p[:, 1:] - gp_t[:, 1:], axis=-1) * 100.0)
        d = np.abs(np.sum(gr_p[:, 1:] * gr_t[:, 1:], axis=-1))
        rot_err.append(np.degrees(2.0 * np.arccos(np.clip(d, 0.0, 1.0))))
    return np.concatenate(pos_err), np.concatenate(rot_err)


def weights_dtype(net: lmmfile.Network) -> str:
    """"int8", or per layer joined by '+' when the layers differ ("float32+int8"), as `lmm compare`."""
    names = [DTYPE_NAMES[l.weight.dtype] for l in net.layers]
    return names[0] if len(set(names)) == 1 else "+".join(names)


def _value_bytes(t: lmmfile.Tensor) -> float:
    return t.stored_bytes() / max(t.rows, 1)


def per_joint(pos: np.ndarray, rot: np.ndarray, names: list) -> list:
    """Mean / p99 / max position error (cm) and mean / p99 rotation error (degrees) of each joint
    1..J-1 over every frame ([frames, J-1] arrays), so that one broken joint cannot hide in a mean."""
    return [{"joint": names[j + 1], "mean_cm": float(pos[:, j].mean()), "p99_cm": float(np.percentile(pos[:, j], 99)),
             "max_cm": float(pos[:, j].max()), "mean_deg": float(rot[:, j].mean()),
             "p99_deg": float(np.percentile(rot[:, j], 99))} for j in range(pos.shape[1])]


def leaves(parents) -> list:
    """The end effectors: joints 1..J-1 that no joint has as its parent (hands, toes, head)."""
    has_child = {int(p) for p in parents}
    return [j for j in range(1, len(parents)) if j not in has_child]


def joint_group(pos: np.ndarray, joints: list, names: list) -> dict:
    """Mean / p99 / max position error (cm) over the given joints (1..J-1) of every frame."""
    v = pos[:, [j - 1 for j in joints]]
    return {"joints": [names[j] for j in joints], "mean_cm": float(v.mean()) if v.size else 0.0,
            "p99_cm": float(np.percentile(v, 99)) if v.size else 0.0, "max_cm": float(v.max()) if v.size else 0.0}


def tail(pos: np.ndarray, clips: list, names: list, worst: int) -> dict:
    """The `worst` frames by their largest joint error (clip, frame in the clip, joint, error),
    largest first, and per clip the max and the 99.9th percentile ([frames, J-1] errors)."""
    frame_max = pos.max(axis=1)
    frame_joint = pos.argmax(axis=1)
    clip_of = np.full(len(pos), -1, np.int64)
    for i, (_, s, e) in enumerate(clips):
        clip_of[s:e] = i
    order = np.argsort(-frame_max, kind="stable")[:worst]
    rows = []
    for f in order:
        c = int(clip_of[f])
        rows.append({"clip": clips[c][0] if c >= 0 else "", "frame": int(f - clips[c][1]) if c >= 0 else int(f),
                     "database_frame": int(f), "joint": names[int(frame_joint[f]) + 1],
                     "error_cm": float(frame_max[f])})
    per_clip = [{"clip": n, "frames": int(e - s), "max_cm": float(pos[s:e].max()) if e > s else 0.0,
                 "p999_cm": float(np.percentile(pos[s:e], 99.9)) if e > s else 0.0} for n, s, e in clips]
    return {"worst_frames": rows, "per_clip": per_clip}


def root_trajectory(y: np.ndarray, joints: int, fps: float, clips: list) -> tuple:
    """World rotation [N, 4] and position [N, 3] of the simulation bone, integrated per clip from
    the pose vectors' root velocity and angular velocity (in the root's frame), from the origin."""
    L = layouts.pose_layout(joints)
    rvel = layouts.segment(y.astype(np.float64), L, "root_velocity")
    rang = layouts.segment(y.astype(np.float64), L, "root_angular_velocity")
    rot = np.zeros((len(y), 4))
    pos = np.zeros((len(y), 3))
    dt = 1.0 / fps
    for _, s, e in clips:
        r, p = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3)
        for f in range(s, e):
            rot[f], pos[f] = r, p
            p = p + quat.mul_vec(r, rvel[f]) * dt
            r = quat.normalize(quat.mul(r, quat.from_scaled_angle_axis(rang[f] * dt)))
    return rot, pos


def foot_sliding(y_pred: np.ndarray, y_true: np.ndarray, parents, toes: list, fps: float, clips: list) -> float:
    """Mean horizontal speed (cm/s) of the toes in the frames where the data says they are in
    contact, the reconstructed poses placed on the data's root trajectory (0 would be no slide)."""
    joints = len(parents)
    contact = layouts.segment(y_true, layouts.pose_layout(joints), "contacts") > 0.5
    rot, pos = root_trajectory(y_true, joints, fps, clips)
    _, g = pose_fk(y_pred.astype(np.float64), parents)
    world = pos[:, None] + quat.mul_vec(rot[:, None], g[:, toes])
    speeds, mask = [], []
    for _, s, e in clips:
        if e - s < 2:
            continue
        v = np.linalg.norm(np.diff(world[s:e, :, [0, 2]], axis=0), axis=-1) * fps * 100.0
        speeds.append(v)
        mask.append(contact[s + 1:e] & contact[s:e - 1])
    if not speeds:
        return 0.0
    v, m = np.concatenate(speeds), np.concatenate(mask)
    return float(v[m].mean()) if m.any() else 0.0


def raw_poses(model: lmmfile.ModelFile, raw: lmmfile.ModelFile) -> np.ndarray:
    """The raw file's pose vectors y, once it is known to hold the model's skeleton and frames."""
    if raw.database is None or raw.database.y is None:
        raise UserError("the raw file has no pose vectors y (is it a raw.lmm?)")
    if model.skeleton.names != raw.skeleton.names:
        raise UserError("the model and the raw database have different skeletons")
    if model.database.frames != raw.database.frames:
        raise UserError(f"the model has {model.database.frames} frames, the raw database {raw.database.frames}")
    return raw.database.y.dequantised()


def summary(model: lmmfile.ModelFile, raw: lmmfile.ModelFile, y_pred: np.ndarray | None = None,
            worst: int = 0, sliding: bool = False) -> dict:
    y_true = raw_poses(model, raw)
    if y_pred is None:
        y_pred = decompress_all(model)
    pos, rot = pose_errors(y_pred, y_true, model.skeleton.parents)
    frames = int(raw.database.frames)
    net = model.network("decompressor")
    x_row = _value_bytes(raw.database.x)
    y_row = _value_bytes(raw.database.y)
    z_bytes = latent_bytes(model.database)
    fixes = model.database.y_corrections
    fix_bytes = fixes.stored_bytes() if fixes is not None else 0
    database_bytes = model.database.x.stored_bytes() + z_bytes + fix_bytes
    raw_bytes = (x_row + y_row) * frames
    model_bytes = net.parameter_bytes()
    compressed = model_bytes + database_bytes
    per_frame = pos.reshape(frames, -1)
    if per_frame.shape[1] == 0 or frames == 0:
        raise UserError("the model has no frames or no joints besides the simulation bone: nothing to compare")
    out = {
        "frames": frames,
        "joints": int(per_frame.shape[1]),
        "mean_joint_error_cm": float(pos.mean()),
        "p95_joint_error_cm": float(np.percentile(pos, 95)),
        "p99_joint_error_cm": float(np.percentile(pos, 99)),
        "max_joint_error_cm": float(pos.max()),
        "p999_joint_error_cm": float(np.percentile(pos, 99.9)),
        "mean_frame_max_error_cm": float(per_frame.max(axis=1).mean()),
        "mean_rotation_error_deg": float(rot.mean()),
        "p99_rotation_error_deg": float(np.percentile(rot, 99)),
        "raw_bytes": int(round(raw_bytes)),
        "compressed_bytes": int(round(compressed)),
        "model_bytes": int(model_bytes),
        "database_bytes": int(database_bytes),
        "latent_bytes": int(z_bytes),
        "correction_bytes": int(fix_bytes),
        "corrected_frames": int(np.unique(fixes.frames).size) if fixes is not None else 0,
        "compression_ratio": float(raw_bytes / compressed),
        "x_dtype": DTYPE_NAMES[model.database.x.dtype],
        "z_dtype": "keys" if model.database.z_keys is not None else DTYPE_NAMES[model.database.z.dtype],
        "weights_dtype": weights_dtype(net),
        "per_joint": per_joint(per_frame, rot.reshape(frames, -1), model.skeleton.names),
    }
    ends = leaves(model.skeleton.parents)
    rest = [j for j in range(1, len(model.skeleton.parents)) if j not in ends]
    out["end_effectors"] = joint_group(per_frame, ends, model.skeleton.names)
    out["other_joints"] = joint_group(per_frame, rest, model.skeleton.names)
    if worst > 0:
        out.update(tail(per_frame, model.database.clips, model.skeleton.names, worst))
    if sliding:
        sk = model.skeleton
        toes = [sk.left_toe if sk.left_toe >= 0 else sk.left_foot, sk.right_toe if sk.right_toe >= 0 else sk.right_foot]
        out["foot_sliding_cm_s"] = foot_sliding(y_pred, y_true, sk.parents, toes, sk.fps, model.database.clips)
        out["data_foot_sliding_cm_s"] = foot_sliding(y_true, y_true, sk.parents, toes, sk.fps, model.database.clips)
    return out
