"""BVH files -> the matching database: per frame the feature vector x and the pose vector y, with
clip boundaries, contacts and normalisation. Follows the reference implementation's
generate_database.py (simulation bone from the hips projected on the ground, central-difference
velocities, trajectory features 20/40/60 frames ahead at 60 Hz), generalised to any skeleton."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import bvh as bvhio
from . import layouts, quat
from .errors import UserError
from .skeleton import SkeletonConfig, detect_roles, detect_units, mirror_map

UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, 1.0])
CONTACT_SPEED = 0.15          # m/s: a toe slower than this is on the ground
TRAJECTORY_FRAMES_60HZ = (20, 40, 60)


@dataclass
class Database:
    names: list                       # joint 0 is "Simulation"
    parents: np.ndarray
    offsets: np.ndarray               # [J, 3] metres (rest offsets; joint 0 zero)
    fps: float
    source_fps: float
    roles: dict                       # role -> joint index (in this skeleton)
    clips: list                       # (name, start, end)
    x: np.ndarray                     # [N, 27] float32
    y: np.ndarray                     # [N, D] float32
    root_position: np.ndarray         # [N, 3] world position of the simulation bone
    root_rotation: np.ndarray         # [N, 4]
    info: dict = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return int(self.x.shape[0])

    @property
    def joints(self) -> int:
        return len(self.names)

    def save(self, path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, names=np.array(self.names), parents=self.parents, offsets=self.offsets,
                 fps=self.fps, source_fps=self.source_fps,
                 role_names=np.array(list(self.roles.keys())), role_joints=np.array(list(self.roles.values())),
                 clip_names=np.array([c[0] for c in self.clips]),
                 clip_ranges=np.array([[c[1], c[2]] for c in self.clips], dtype=np.int64).reshape(-1, 2),
                 x=self.x, y=self.y, root_position=self.root_position, root_rotation=self.root_rotation,
                 info_keys=np.array(list(self.info.keys())), info_values=np.array([str(v) for v in self.info.values()]))
        tmp.replace(path)

    @staticmethod
    def load(path) -> "Database":
        try:
            d = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as e:
            raise UserError(f"{path}: not a database written by 'lmm_train database' ({e})") from None
        return Database(names=[str(n) for n in d["names"]], parents=d["parents"], offsets=d["offsets"],
                        fps=float(d["fps"]), source_fps=float(d["source_fps"]),
                        roles={str(k): int(v) for k, v in zip(d["role_names"], d["role_joints"])},
                        clips=[(str(n), int(r[0]), int(r[1])) for n, r in zip(d["clip_names"], d["clip_ranges"])],
                        x=d["x"], y=d["y"], root_position=d["root_position"], root_rotation=d["root_rotation"],
                        info={str(k): str(v) for k, v in zip(d["info_keys"], d["info_values"])})

    def clip_of_frame(self) -> np.ndarray:
        out = np.empty(self.frames, np.int64)
        for i, (_, s, e) in enumerate(self.clips):
            out[s:e] = i
        return out


# ---------------------------------------------------------------------------------------------
# signal helpers

def smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 with edge padding (the reference uses Savitzky-Golay)."""
    if sigma_frames <= 0:
        return x
    radius = int(math.ceil(3 * sigma_frames))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_frames) ** 2)
    k /= k.sum()
    pad = np.concatenate([np.repeat(x[:1], radius, 0), x, np.repeat(x[-1:], radius, 0)], 0)
    out = np.zeros_like(x)
    for i, w in enumerate(k):
        out += w * pad[i:i + len(x)]
    return out


def central_difference(x: np.ndarray, fps: float) -> np.ndarray:
    v = np.empty_like(x)
    if len(x) < 4:
        v[:] = 0.0
        if len(x) > 1:
            v[:] = (x[-1] - x[0]) * fps / (len(x) - 1)
        return v
    v[1:-1] = 0.5 * (x[2:] - x[:-2]) * fps
    v[0] = v[1] - (v[3] - v[2])
    v[-1] = v[-2] + (v[-2] - v[-3])
    return v


def angular_velocity(rot: np.ndarray, fps: float) -> np.ndarray:
    w = np.zeros(rot.shape[:-1] + (3,))
    if len(rot) < 4:
        return w
    fwd = quat.to_scaled_angle_axis(quat.abs(quat.mul(rot[2:], quat.inv(rot[1:-1])))) * fps
    bwd = quat.to_scaled_angle_axis(quat.abs(quat.mul(rot[1:-1], quat.inv(rot[:-2])))) * fps
    w[1:-1] = 0.5 * (fwd + bwd)
    w[0] = w[1] - (w[3] - w[2])
    w[-1] = w[-2] + (w[-2] - w[-3])
    return w


def resample(rot: np.ndarray, pos: np.ndarray, fps: float, target: float) -> tuple:
    """Linear positions and slerped rotations at the target rate."""
    n = rot.shape[0]
    duration = (n - 1) / fps
    m = int(math.floor(duration * target + 1e-6)) + 1
    t = np.arange(m) * (fps / target)
    i0 = np.minimum(np.floor(t).astype(np.int64), n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    a = (t - i0)[:, None, None]
    pos_r = pos[i0] * (1 - a) + pos[i1] * a
    rot_r = quat.slerp(rot[i0], rot[i1], np.broadcast_to(a, rot[i0].shape[:-1] + (1,)))
    return quat.unroll(rot_r), pos_r


def nice_fps(fps: float) -> float:
    r = round(fps)
    return float(r) if abs(fps - r) < 0.01 else fps


# ---------------------------------------------------------------------------------------------
# per clip

def subtree(parents, root: int) -> list:
    keep = [root]
    for j in range(len(parents)):
        if j != root and parents[j] in keep:
            keep.append(j)
    return keep


def tpose_trim(gpos: np.ndarray, parents, roles: dict, fps: float, margin_s: float = 1.0) -> tuple:
    """Frames [start, end) left after removing the T-poses LaFAN1-style takes start and end with.
    A T-pose frame has the hands almost as far apart as the arm chains are long."""
    if "left_hand" not in roles or "right_hand" not in roles:
        return 0, len(gpos)
    lh, rh = roles["left_hand"], roles["right_hand"]
    # length of the chain hand -> common ancestor -> hand, measured on frame 0
    def ancestors(j):
        out = []
        while j >= 0:
            out.append(j)
            j = parents[j]
        return out
    al, ar = ancestors(lh), ancestors(rh)
    common = next(j for j in al if j in ar)
    span = 0.0
    for chain in (al, ar):
        for j in chain[:chain.index(common)]:
            span += np.linalg.norm(gpos[0, j] - gpos[0, parents[j]])
    dist = np.linalg.norm(gpos[:, lh] - gpos[:, rh], axis=-1)
    tpose = dist > 0.78 * span   # LaFAN1's T-pose reaches 0.81 of the chain; walking stays below 0.4
    n = len(gpos)
    margin = int(round(margin_s * fps))
    limit = int(round(2.0 * fps))  # a T-pose block starts (ends) within 2 s of the clip's edge

    def run_length(flags):
        hits = np.nonzero(flags)[0]
        if not hits.size or hits[0] > limit:
            return 0
        end, gap = hits[0], 0
        for f in range(hits[0], len(flags)):
            if flags[f]:
                end, gap = f, 0
            else:
                gap += 1
                if gap > 5:
                    break
        return end + 1

    head = run_length(tpose[: n // 4])
    tail = run_length(tpose[::-1][: n // 4])
    start = min(head + margin, n // 4) if head else 0
    end = max(n - tail - margin, n - n // 4) if tail else n
    return start, end


def _householder(n: np.ndarray) -> np.ndarray:
    n = n / np.linalg.norm(n)
    return np.eye(3) - 2.0 * np.outer(n, n)


def _about(v: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix by `angle` about the unit axis v."""
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _reflection(src: np.ndarray, dst: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """An orthogonal map S with det -1 that best takes the rows of src to those of dst (exact when
    the rows are mirror images). With fewer than two independent rows it is one of a family
    (see _reflection_family); this returns its first member."""
    return _reflection_family(src, dst, lateral)[0]


def _reflection_family(src: np.ndarray, dst: np.ndarray, lateral: np.ndarray) -> list:
    norms = np.linalg.norm(src, axis=-1)
    src, dst = src[norms > 1e-9], dst[norms > 1e-9]
    if len(src) >= 2 and np.linalg.matrix_rank(src, tol=1e-6 * np.abs(src).max()) >= 2:
        u, _, vt = np.linalg.svd(dst.T @ src)
        d = np.diag([1.0, 1.0, -1.0 if np.linalg.det(u @ vt) > 0 else 1.0])
        return [u @ d @ vt]
    if len(src) == 0:
        base = _householder(lateral)
        return [base @ h for h in _HALF_TURNS]
    v, w = src[0] / np.linalg.norm(src[0]), dst[0] / np.linalg.norm(dst[0])
    if np.linalg.norm(v - w) > 1e-3:
        base = _householder(v - w)  # takes v to w
    else:
        n = lateral - np.dot(lateral, v) * v  # a plane through the bone, as lateral as it can be
        if np.linalg.norm(n) < 1e-6:
            n = np.cross(v, [0.0, 1.0, 0.0] if abs(v[1]) < 0.9 else [1.0, 0.0, 0.0])
        base = _householder(n)
    # Every quarter turn about the bone keeps the bone where it was: rigs differ in which one is
    # the mirror image, so the motion decides (mirror_reflections).
    return [base @ _about(v, a) for a in (0.0, np.pi / 2, np.pi, 3 * np.pi / 2)]


_HALF_TURNS = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]


def _mean_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Mean rotation angle between two sequences of rotation matrices [F, 3, 3]."""
    c = (np.einsum("fij,fij->f", a, b) - 1.0) / 2.0
    return float(np.mean(np.arccos(np.clip(c, -1.0, 1.0))))


def mirror_reflections(parents, mirror: np.ndarray, offsets: np.ndarray, end_sites: dict, lateral: np.ndarray,
                       lrot: np.ndarray | None = None) -> np.ndarray:
    """Per joint k, the reflection S_k taking offsets in the frame of k's counterpart to offsets in
    k's frame (from the rest offsets of their children), so that G'_m(k) = M G_k S_k mirrors the
    animation exactly in position whatever each joint's local axis convention is.

    Where the offsets leave S_k open (one child: any turn about the bone also fits; a leaf:
    anything), the quarter turn is chosen from the motion `lrot`: the one that makes the mirrored
    joint's local rotations closest to the original joint's. A mirrored walk uses the same joint
    ranges as the original, and the wrong half turn puts the mirrored rotations about 180 degrees
    away (as Bandai-Namco's skeleton, whose rest pose twists between the legs and the chest,
    showed when the first choice was always taken)."""
    J = len(parents)
    S = np.empty((J, 3, 3))
    constraints = []
    for j in range(J):
        k = int(mirror[j])
        kids = [c for c in range(J) if parents[c] == j]
        src = [offsets[int(mirror[c])] for c in kids]
        dst = [offsets[c] for c in kids]
        if j in end_sites and k in end_sites:
            src.append(end_sites[k])
            dst.append(end_sites[j])
        src, dst = np.array(src).reshape(-1, 3), np.array(dst).reshape(-1, 3)
        S[j] = _reflection(src, dst, lateral)
        constraints.append((src, dst))
    if lrot is None:
        return S
    X = quat.to_xform(lrot)
    for k in range(1, J):
        if mirror[k] < k:  # a pair shares its choice, so that mirroring twice is the identity
            S[k] = S[int(mirror[k])].T
            continue
        candidates = _reflection_family(*constraints[k], lateral)
        if len(candidates) < 2:
            continue  # determined by the offsets
        if mirror[k] == k:  # a central joint's reflection must be its own inverse
            candidates = [c for c in candidates if np.allclose(c @ c, np.eye(3), atol=1e-6)] or candidates
        j = int(mirror[k])
        left = S[parents[k]].T
        S[k] = min(candidates, key=lambda c: _mean_angle(left @ X[:, k] @ c, X[:, j]))
        if j != k:
            S[j] = S[k].T
    return S


def mirror_clip(lrot, lpos, parents, mirror: np.ndarray, S: np.ndarray) -> tuple:
    """Mirror across the world's YZ plane (x -> -x), swapping left and right joints, with the
    per-joint reflections of mirror_reflections."""
    if not any(mirror[j] != j for j in range(len(mirror))):
        raise UserError("mirroring needs left/right joint pairs; none were found by name "
                        "(give [mirror] pairs in a skeleton file)")
    world = np.diag([-1.0, 1.0, 1.0])
    grot, gpos = quat.fk(lrot, lpos, parents)
    gpos_m = gpos[:, mirror] * np.array([-1.0, 1.0, 1.0])
    # G'_j = M G_k S_k for k = mirror(j)
    gm = np.einsum("ab,fjbc,jcd->fjad", world, quat.to_xform(grot[:, mirror]), S[mirror])
    grot_m = quat.from_xform(gm)
    lrot_m, lpos_m = quat.ik(grot_m, gpos_m, parents)
    return quat.unroll(lrot_m), lpos_m


def _leg_root(parents, offsets: np.ndarray, foot: int, hips: int) -> int:
    """The first joint on the way from the hips down to `foot` that sits away from the hips
    (CMU's LHipJoint has a zero offset, the next joint is the hip)."""
    path = [foot]
    while parents[path[-1]] != hips:
        path.append(parents[path[-1]])
        if path[-1] < 0:
            raise UserError("the feet are not below the hips in the hierarchy")
    reach = np.zeros(3)
    for j in reversed(path):
        reach = reach + offsets[j]
        if np.linalg.norm(reach) > 0.01:
            return j
    return path[-1]


def simulation_bone(gpos: np.ndarray, offsets: np.ndarray, parents, roles: dict, fps: float) -> tuple:
    """World position (hips on the ground, smoothed) and rotation (facing, from the line between
    the hips' left and right children, smoothed) of the simulation bone."""
    hips = roles["hips"]
    left = _leg_root(parents, offsets, roles["left_foot"], hips)
    right = _leg_root(parents, offsets, roles["right_foot"], hips)
    pos = smooth(gpos[:, hips] * np.array([1.0, 0.0, 1.0]), 0.1 * fps)
    across = gpos[:, left] - gpos[:, right]
    fwd = np.cross(across, UP)
    fwd[:, 1] = 0.0
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-9)
    fwd = smooth(fwd, 0.2 * fps)
    fwd /= np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-9)
    rot = quat.unroll(quat.between(np.broadcast_to(FORWARD, fwd.shape), fwd))
    return pos, rot


def clip_features_and_pose(lrot, lpos, parents, roles, fps) -> tuple:
    """x [F, 27] and y [F, D] of one clip whose joint 0 is the simulation bone (world space)."""
    F, J = lrot.shape[:2]
    lvel = central_difference(lpos, fps)
    lang = angular_velocity(lrot, fps)
    grot, gpos = quat.fk(lrot, lpos, parents)
    gvel = central_difference(gpos, fps)
    r0, p0 = grot[:, 0], gpos[:, 0]

    def local(v):
        return quat.inv_mul_vec(r0, v)
    lf, rf, hips = roles["left_foot"], roles["right_foot"], roles["hips"]
    parts = [local(gpos[:, lf] - p0), local(gpos[:, rf] - p0), local(gvel[:, lf]), local(gvel[:, rf]), local(gvel[:, hips])]
    traj_pos, traj_dir = [], []
    for k60 in TRAJECTORY_FRAMES_60HZ:
        k = max(1, int(round(k60 * fps / 60.0)))
        idx = np.minimum(np.arange(F) + k, F - 1)
        traj_pos.append(local(p0[idx] - p0)[:, [0, 2]])
        traj_dir.append(local(quat.mul_vec(r0[idx], np.broadcast_to(FORWARD, p0.shape)))[:, [0, 2]])
    x = np.concatenate(parts + traj_pos + traj_dir, axis=-1)

    toes = [roles.get("left_toe", lf), roles.get("right_toe", rf)]
    speed = np.linalg.norm(gvel[:, toes], axis=-1)
    contact = (speed < CONTACT_SPEED).astype(np.float64)
    # majority over 5 frames, so single-frame flickers do not count
    padded = np.concatenate([np.repeat(contact[:1], 2, 0), contact, np.repeat(contact[-1:], 2, 0)], 0)
    contact = (sum(padded[i:i + F] for i in range(5)) >= 3).astype(np.float64)

    y = np.concatenate([
        lpos[:, 1:].reshape(F, -1),
        quat.to_xform_xy(lrot[:, 1:]).reshape(F, -1),
        lvel[:, 1:].reshape(F, -1),
        lang[:, 1:].reshape(F, -1),
        quat.inv_mul_vec(lrot[:, 0], lvel[:, 0]),
        quat.inv_mul_vec(lrot[:, 0], lang[:, 0]),
        contact], axis=-1)
    return x, y, gpos


@dataclass
class ClipData:
    name: str
    x: np.ndarray
    y: np.ndarray
    root_position: np.ndarray
    root_rotation: np.ndarray


def process_file(path, cfg: SkeletonConfig, target_fps: float | None, mirror: bool, trim: bool,
                 reference: dict | None, max_frames: int | None = None) -> tuple:
    """Returns (clips, skeleton dict). `reference` is the first file's skeleton, to compare with;
    its mirror reflections (chosen on the first file) serve every file, so all clips of a database
    mirror alike."""
    try:
        b = bvhio.load(path, max_frames=max_frames)
    except bvhio.BVHError as e:
        raise UserError(str(e)) from None
    roles = detect_roles(b.names, cfg, str(path))
    scale, units_note = detect_units(b.offsets, b.parents, roles, cfg, str(path))
    fps = nice_fps(b.fps)
    # Keep the hips and everything below them; joints above (a ground-level root such as
    # Bandai-Namco's joint_Root) fold into the hips' world transform.
    keep = subtree(b.parents, roles["hips"])
    grot_all, gpos_all = quat.fk(b.rotations, b.positions * scale, b.parents)
    remap = {j: i for i, j in enumerate(keep)}
    parents = np.array([-1] + [remap[b.parents[j]] for j in keep[1:]])
    names = [b.names[j] for j in keep]
    lrot = b.rotations[:, keep].copy()
    lpos = b.positions[:, keep] * scale
    lrot[:, 0] = grot_all[:, roles["hips"]]
    lpos[:, 0] = gpos_all[:, roles["hips"]]
    offsets = b.offsets[keep] * scale
    roles = {r: remap[j] for r, j in roles.items() if j in remap}
    missing = [r for r in ("left_foot", "right_foot") if r not in roles]
    if missing:
        raise UserError(f"{path}: the {missing[0].replace('_', ' ')} is not below the hips")

    skel = {"names": names, "parents": parents, "offsets": offsets, "roles": roles, "fps": fps, "units": units_note}
    if reference is not None:
        if names != reference["names"] or not np.array_equal(parents, reference["parents"]):
            diff = next((j for j in range(min(len(names), len(reference["names"])))
                         if names[j] != reference["names"][j] or parents[j] != reference["parents"][j]), None)
            where = f"joint {diff} is '{names[diff]}', expected '{reference['names'][diff]}'" if diff is not None else \
                f"{len(names)} joints, expected {len(reference['names'])}"
            raise UserError(f"{path}: a different skeleton from {reference['path']} ({where}); "
                                   f"build one database per skeleton")
    skel["path"] = str(path)

    start, end = (0, len(lrot))
    if trim:
        _, gpos = quat.fk(lrot, lpos, parents)
        start, end = tpose_trim(gpos, parents, roles, fps)
        if end - start < max(10, int(fps)):
            start, end = 0, len(lrot)
    lrot, lpos = lrot[start:end], lpos[start:end]
    out_fps = fps
    if target_fps is not None and abs(target_fps - fps) > 1e-6:
        lrot, lpos = resample(lrot, lpos, fps, target_fps)
        out_fps = target_fps
    variants = [("", lrot, lpos)]
    if mirror:
        mm = mirror_map(names, cfg)
        if reference is not None and "mirror_S" in reference:
            S = reference["mirror_S"]
        else:
            ends = {remap[j]: e * scale for j, e in b.end_sites.items() if j in remap}
            _, rest = quat.fk(np.tile([1.0, 0.0, 0.0, 0.0], (len(names), 1)), offsets, parents)
            lateral = rest[_leg_root(parents, offsets, roles["left_foot"], 0)] - \
                rest[_leg_root(parents, offsets, roles["right_foot"], 0)]
            S = mirror_reflections(parents, mm, offsets, ends, lateral / np.linalg.norm(lateral), lrot)
        skel["mirror_S"] = S
        mrot, mpos = mirror_clip(lrot, lpos, parents, mm, S)
        variants.append((" (mirrored)", mrot, mpos))
    clips = []
    sim_parents = np.concatenate([[-1], parents + 1])
    sim_roles = {r: j + 1 for r, j in roles.items()}
    for suffix, r, p in variants:
        grot, gpos = quat.fk(r, p, parents)
        sim_pos, sim_rot = simulation_bone(gpos, offsets, parents, roles, out_fps)
        r = r.copy()
        p = p.copy()
        p[:, 0] = quat.inv_mul_vec(sim_rot, p[:, 0] - sim_pos)
        r[:, 0] = quat.mul(quat.inv(sim_rot), r[:, 0])
        R = quat.unroll(np.concatenate([sim_rot[:, None], r], axis=1))
        P = np.concatenate([sim_pos[:, None], p], axis=1)
        x, y, _ = clip_features_and_pose(R, P, sim_parents, sim_roles, out_fps)
        clips.append(ClipData(Path(path).stem + suffix, x.astype(np.float32), y.astype(np.float32),
                              sim_pos.astype(np.float32), sim_rot.astype(np.float32)))
    skel.update(trim=(start, end, b.frames), out_fps=out_fps, source_fps=fps)
    return clips, skel


def build(paths: list, cfg: SkeletonConfig, target_fps: float | None = 60.0, mirror: bool = False,
          trim: bool = True, max_frames: int | None = None, log=print) -> Database:
    if not paths:
        raise UserError("no BVH files given")
    clips, ref = [], None
    t0 = time.time()
    for i, path in enumerate(paths):
        c, skel = process_file(path, cfg, target_fps, mirror, trim, ref, max_frames)
        if ref is None:
            ref = skel
            log(f"skeleton: {len(skel['names'])} joints below '{skel['names'][0]}', units {skel['units']}, "
                f"{skel['source_fps']:g} fps -> {skel['out_fps']:g} fps")
        s, e, n = skel["trim"]
        log(f"[{i + 1}/{len(paths)}] {Path(path).name}: {n} frames, kept [{s}, {e})"
            f"{' + mirrored' if mirror else ''} -> {sum(len(k.x) for k in c)} frames ({time.time() - t0:.1f}s)")
        clips.extend(c)
    names = ["Simulation"] + ref["names"]
    parents = np.concatenate([[-1], ref["parents"] + 1])
    offsets = np.concatenate([np.zeros((1, 3)), ref["offsets"]]).astype(np.float32)
    roles = {r: j + 1 for r, j in ref["roles"].items()}
    ranges, start = [], 0
    for c in clips:
        ranges.append((c.name, start, start + len(c.x)))
        start += len(c.x)
    return Database(names=names, parents=parents, offsets=offsets, fps=float(ref["out_fps"]),
                    source_fps=float(ref["source_fps"]), roles=roles, clips=ranges,
                    x=np.concatenate([c.x for c in clips]), y=np.concatenate([c.y for c in clips]),
                    root_position=np.concatenate([c.root_position for c in clips]),
                    root_rotation=np.concatenate([c.root_rotation for c in clips]),
                    info={"units": ref["units"], "mirrored": mirror, "trimmed": trim, "files": len(paths)})


def decode_y(y: np.ndarray, joints: int) -> dict:
    """Split pose vectors [..., D] into their parts (joints 1..J-1)."""
    return layouts.split_pose(y, joints)


def pose_fk(y: np.ndarray, parents) -> tuple:
    """Character-space global rotations [..., J, 4] and positions [..., J, 3] of pose vectors
    (the simulation bone at the origin), as lmm::decode_pose computes them."""
    J = len(parents)
    d = decode_y(y, J)
    lead = y.shape[:-1]
    rot = np.zeros(lead + (J, 4))
    rot[..., 0] = 1.0
    pos = np.zeros(lead + (J, 3))
    rot[..., 1:, :] = quat.from_xform_xy(d["txy"])
    pos[..., 1:, :] = d["pos"]
    return quat.fk(rot, pos, parents)
