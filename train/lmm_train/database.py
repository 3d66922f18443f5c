"""BVH files -> the matching database: per frame the feature vector x and the pose vector y, with
clip boundaries, contacts and normalisation. Follows the reference implementation's
generate_database.py (central-difference velocities, toe-speed contacts, trajectory features
20/40/60 frames ahead at 60 Hz), generalised to any skeleton, with one deliberate difference in
the simulation bone: the reference places it under Spine2 and turns it with the hips' forward
axis; lmm places it under the hips (a role every skeleton has) and turns it with a facing that
stays defined when the pelvis lies on its side or faces the floor (see simulation_bone)."""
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
    x: np.ndarray                     # [N, X] float32 (layouts.feature_layout)
    y: np.ndarray                     # [N, D] float32 (layouts.pose_layout)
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


def _path_up(parents, joint: int, ancestor: int = -1) -> list:
    """The joints from `joint` up to, not including, `ancestor` (all the way up by default)."""
    out = []
    while joint >= 0 and joint != ancestor:
        out.append(joint)
        joint = parents[joint]
    return out


def _arm_chains(parents, roles: dict) -> tuple:
    """(left chain, right chain, their common ancestor): the joints from each hand up to, not
    including, the joint where the two arms meet (LaFAN1: Spine2)."""
    al, ar = _path_up(parents, roles["left_hand"]), _path_up(parents, roles["right_hand"])
    common = next(j for j in al if j in ar)
    return al[:al.index(common)], ar[:ar.index(common)], common


def _arm_measures(gpos: np.ndarray, parents, roles: dict, fps: float) -> tuple:
    """Per frame, in units of the arm chains' span: how far apart the hands are, how far their
    heights differ, how far above the joint where the arms meet they are; and the faster hand's
    speed (m/s, averaged over 0.2 s). None when there are no hands."""
    if "left_hand" not in roles or "right_hand" not in roles or len(gpos) < 3:
        return None
    cl, cr, common = _arm_chains(parents, roles)
    span = sum(float(np.linalg.norm(gpos[0, j] - gpos[0, parents[j]])) for j in cl + cr)
    if span <= 1e-6:
        return None
    lh, rh = roles["left_hand"], roles["right_hand"]
    apart = np.linalg.norm(gpos[:, lh] - gpos[:, rh], axis=-1) / span
    level = np.abs(gpos[:, lh, 1] - gpos[:, rh, 1]) / span
    height = (0.5 * (gpos[:, lh, 1] + gpos[:, rh, 1]) - gpos[:, common, 1]) / span
    speed = np.linalg.norm(central_difference(gpos[:, [lh, rh]], fps), axis=-1).max(axis=-1)
    return apart, level, height, smooth(speed, 0.1 * fps)


def tpose_frames(gpos: np.ndarray, parents, roles: dict, fps: float) -> np.ndarray:
    """Per frame, whether the character is in a T-pose: both arms out to the side (hands at least
    0.65 of the arm chains' span apart), level (the hands within 0.15 span of each other's height
    and above the joint the arms meet at, where a walk's hands hang 0.2 span below it), and held
    (standing, strictly level, the hands slower than 0.5 m/s over a 0.2 s average, for at least
    half a second) unless the take starts or ends in the pose (some LaFAN1 takes stop while the
    arms are still rising). No one test alone is safe: LaFAN1's T-poses span 0.74-0.82 of the
    chain, but arms spread in action reach 0.79 too, while moving or lying on the floor."""
    n = len(gpos)
    m = _arm_measures(gpos, parents, roles, fps)
    if m is None:
        return np.zeros(n, bool)
    apart, level, height, speed = m
    arms = (apart > 0.65) & (level < 0.15) & (height > 0.0)
    # Held mid-take, a T-pose is also standing (the arms' meeting joint well above the hips: not
    # LaFAN1's arms spread on the floor in fallAndGetUp) and strictly level (held T-poses stay
    # within 0.08; a balance on obstacles3 holds its arms out 0.13-0.19 off level).
    hips, common = roles["hips"], _arm_chains(parents, roles)[2]
    torso = sum(float(np.linalg.norm(gpos[0, j] - gpos[0, parents[j]])) for j in _path_up(parents, common, hips))
    upright = gpos[:, common, 1] - gpos[:, hips, 1] > 0.5 * torso
    still = arms & (level < 0.1) & upright & (speed < 0.5)
    out = np.zeros(n, bool)
    hold = max(1, int(round(0.5 * fps)))
    for flags, edge_ok in ((still, False), (arms, True)):
        f = 0
        while f < n:
            if not flags[f]:
                f += 1
                continue
            g = f
            while g < n and flags[g]:
                g += 1
            if (g - f >= hold and not edge_ok) or (edge_ok and (f == 0 or g == n)):
                out[f:g] = True
            f = g
    return out


def tpose_trim(gpos: np.ndarray, parents, roles: dict, fps: float, margin_s: float = 0.25) -> tuple:
    """Frames [start, end) left after removing the T-poses that LaFAN1-style takes start and end
    with (tpose_frames), the frames after (before) each while the actor lowers (raises) the arms
    (hands still more than half the span apart; a walk's are 0.3-0.4 apart), and `margin_s`
    more. A T-pose block counts when it starts (ends) within 2 s of the clip's edge. A fixed
    second of margin, as before, trimmed the last steps of the walk into the closing T-pose."""
    n = len(gpos)
    tpose = tpose_frames(gpos, parents, roles, fps)
    m = _arm_measures(gpos, parents, roles, fps)
    spread = m[0] > 0.5 if m is not None else np.zeros(n, bool)
    margin = int(round(margin_s * fps))
    limit = int(round(2.0 * fps))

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
                if gap > int(round(0.2 * fps)):
                    break
        return end + 1

    def lowering(start, flags):  # frames from `start` on while the arms are still out
        f = start
        while f < len(flags) and flags[f]:
            f += 1
        return f

    head = run_length(tpose[: n // 4])
    tail = run_length(tpose[::-1][: n // 4])
    head = lowering(head, spread) if head else 0
    tail = lowering(tail, spread[::-1]) if tail else 0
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
    return _reflection_family(src, dst, lateral)[0][0]


def _reflection_family(src: np.ndarray, dst: np.ndarray, lateral: np.ndarray) -> tuple:
    """(axis-aligned candidates, the free family): the reflections taking the rows of src to those
    of dst. Two independent rows fix one ((family, None)); one row leaves a turn about it free
    ((quarter turns about the bone, ("bone", base, v))); none leaves any ((half turns, ("any",)))."""
    norms = np.linalg.norm(src, axis=-1)
    src, dst = src[norms > 1e-9], dst[norms > 1e-9]
    if len(src) >= 2 and np.linalg.matrix_rank(src, tol=1e-6 * np.abs(src).max()) >= 2:
        u, _, vt = np.linalg.svd(dst.T @ src)
        d = np.diag([1.0, 1.0, -1.0 if np.linalg.det(u @ vt) > 0 else 1.0])
        return [u @ d @ vt], None
    if len(src) == 0:
        base = _householder(lateral)
        return [base @ h for h in _HALF_TURNS], ("any",)
    v, w = src[0] / np.linalg.norm(src[0]), dst[0] / np.linalg.norm(dst[0])
    if np.linalg.norm(v - w) > 1e-3:
        base = _householder(v - w)  # takes v to w
    else:
        n = lateral - np.dot(lateral, v) * v  # a plane through the bone, as lateral as it can be
        if np.linalg.norm(n) < 1e-6:
            n = np.cross(v, [0.0, 1.0, 0.0] if abs(v[1]) < 0.9 else [1.0, 0.0, 0.0])
        base = _householder(n)
    # Every turn about the bone keeps the bone where it was: rigs differ in which one is the
    # mirror image, so the motion decides (mirror_reflections).
    return [base @ _about(v, a) for a in (0.0, np.pi / 2, np.pi, 3 * np.pi / 2)], ("bone", base, v)


_HALF_TURNS = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]


def _signed_permutations() -> list:
    """The 24 signed permutation matrices with det -1: every reflection that maps the coordinate
    axes onto coordinate axes (the mirrors a rig built on axis-aligned frames can need)."""
    out = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        for signs in np.ndindex(2, 2, 2):
            m = np.zeros((3, 3))
            m[range(3), perm] = [1.0 - 2.0 * v for v in signs]
            if np.linalg.det(m) < 0:
                out.append(m)
    return out


_AXIS_REFLECTIONS = _signed_permutations()


def _mean_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Mean rotation angle between two sequences of rotation matrices [F, 3, 3]."""
    c = (np.einsum("fij,fij->f", a, b) - 1.0) / 2.0
    return float(np.mean(np.arccos(np.clip(c, -1.0, 1.0))))


def _nearest_in_family(family: tuple, target: np.ndarray, central: bool) -> np.ndarray:
    """The member S of the free family closest to `target` (maximising tr(S^T target))."""
    if family[0] == "bone":
        _, base, v = family
        c = base.T @ target  # tr((base R)^T target) = tr(R^T c), R a turn by theta about v
        k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
        theta = np.arctan2(float(np.sum(k * c)), float(np.trace(c)) - float(v @ c @ v))
        return base @ _about(v, theta)
    if central:  # a central joint's reflection is its own inverse: a plane's (I - 2nn^T) or -I
        _, vecs = np.linalg.eigh(0.5 * (target + target.T))
        n = vecs[:, 0]
        plane = np.eye(3) - 2.0 * np.outer(n, n)
        return plane if np.trace(plane.T @ target) >= -np.trace(target) else -np.eye(3)
    u, _, vt = np.linalg.svd(target)
    d = np.diag([1.0, 1.0, -1.0 if np.linalg.det(u @ vt) > 0 else 1.0])
    return u @ d @ vt


def mirror_reflections(parents, mirror: np.ndarray, offsets: np.ndarray, end_sites: dict, lateral: np.ndarray,
                       lrot: np.ndarray | None = None) -> np.ndarray:
    """Per joint k, the reflection S_k taking offsets in the frame of k's counterpart to offsets in
    k's frame (from the rest offsets of their children), so that G'_m(k) = M G_k S_k mirrors the
    animation exactly in position whatever each joint's local axis convention is.

    Where the offsets leave S_k open (one child: any turn about the bone also fits; a leaf without
    an end site, as Bandai-Namco's Head: any reflection), the motion `lrot` chooses among the
    members nearest to the reflections a rig's frames can ask for: the axis-aligned ones (each
    signed permutation: LaFAN1's frames need one, CMU's another) and the parent's own (a joint
    whose frame follows its parent's). The one chosen makes the mirrored joint's local rotations
    closest to the original counterpart's: a mirrored walk uses the same joint ranges as the
    original, and a wrong turn puts them up to 180 degrees away (Bandai-Namco's Head, CMU's
    ankles, while only quarter turns about the bone were tried)."""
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
        candidates, family = _reflection_family(*constraints[k], lateral)
        if family is None:
            continue  # determined by the offsets
        central = mirror[k] == k
        candidates = candidates + [_nearest_in_family(family, t, central)
                                   for t in _AXIS_REFLECTIONS + [S[parents[k]]]]
        if central:  # a central joint's reflection must be its own inverse
            candidates = [c for c in candidates if np.allclose(c @ c, np.eye(3), atol=1e-6)] or candidates
        j = int(mirror[k])
        C = np.einsum("ab,fbc->fac", S[parents[k]].T, X[:, k])  # the mirrored rotation but for S_k
        scores = [_mean_angle(C @ c, X[:, j]) for c in candidates]
        # the first of the best (the rig's own quarter turns come first: LaFAN1's are exact)
        S[k] = candidates[next(i for i, v in enumerate(scores) if v <= min(scores) + 1e-9)]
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


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def facing(grot: np.ndarray, gpos: np.ndarray, offsets: np.ndarray, parents, roles: dict) -> np.ndarray:
    """Per frame, the horizontal facing of the pelvis [F, 3], a unit vector: f_h - f_y u_h, from
    the pelvis' forward axis f and up axis u (f_h, u_h: their horizontal parts; f_y: the
    vertical part of f). Standing or on its side, the pelvis faces along f (the reference's
    choice, which fails as f turns vertical: lying on the back or the belly). Tipping backward,
    f turns up and the head falls behind, so -u_h points where the pelvis faced; tipping
    forward, f turns down and u_h points ahead: -f_y u_h follows both, and the sum stays along
    the original facing however far the pelvis pitches or rolls, short of a pitch of 128
    degrees (a back bend to the floor). No frame depends on another, so an upright pelvis always
    faces its front (a facing that followed the previous frame's sign once came out of a fall
    facing backwards and stayed so). The axes are not named by any rig convention, so they are
    found in the hips' frame from the data: the line across the upper legs, the hips' usual up
    direction (two passes, the second over the frames nearest it) and their cross product."""
    hips = roles["hips"]
    left = _leg_root(parents, offsets, roles["left_foot"], hips)
    right = _leg_root(parents, offsets, roles["right_foot"], hips)
    shape = gpos[:, hips].shape
    across = _unit(quat.inv_mul_vec(grot[:, hips], gpos[:, left] - gpos[:, right]).mean(axis=0))
    up_local = quat.inv_mul_vec(grot[:, hips], np.broadcast_to(UP, shape))
    up = _unit(up_local.mean(axis=0))
    weight = np.maximum(up_local @ up, 0.0) ** 4
    if weight.sum() > 0.0:
        up = _unit((weight[:, None] * up_local).sum(axis=0))
    up = _unit(up - np.dot(up, across) * across)  # square to the leg line
    forward_local = _unit(np.cross(across, up))
    f = quat.mul_vec(grot[:, hips], np.broadcast_to(forward_local, shape))
    u = quat.mul_vec(grot[:, hips], np.broadcast_to(up, shape))
    ground = np.array([1.0, 0.0, 1.0])
    v = f * ground - f[:, 1:2] * (u * ground)
    # Only at the singular pitch is v too short to say: hold the last facing that was defined.
    ok = np.linalg.norm(v, axis=-1) > 1e-6
    if not ok.any():
        return np.broadcast_to(FORWARD, shape).copy()
    last = np.maximum.accumulate(np.where(ok, np.arange(len(v)), -1))
    return _unit(v[np.where(last >= 0, last, np.argmax(ok))])


def simulation_bone(grot: np.ndarray, gpos: np.ndarray, offsets: np.ndarray, parents, roles: dict,
                    fps: float) -> tuple:
    """World position (the hips projected on the ground, smoothed over 0.1 s) and rotation (the
    pelvis' facing, smoothed over 0.2 s) of the simulation bone.

    The reference implementation (generate_database.py) takes the position from Spine2 and the
    direction from the hips' forward axis, Savitzky-Golay filtered over about a second. lmm uses
    the hips, which every skeleton has by role (a chest joint is not named alike in any two rigs),
    and a facing that stays defined in every pose (see facing), turned about the vertical by its
    smoothed heading: the reference's axis alone is degenerate when the pelvis faces the floor or the sky, and a leg line alone when the pelvis is
    on its side, which took the root to 90 rad/s in LaFAN1's falls."""
    pos = smooth(gpos[:, roles["hips"]] * np.array([1.0, 0.0, 1.0]), 0.1 * fps)
    f = facing(grot, gpos, offsets, parents, roles)
    # Smooth the heading angle, not the direction vector: in a spin (LaFAN1's dance1 turns 384
    # degrees in a second) the average of a turning vector shrinks and its direction races.
    heading = smooth(np.unwrap(np.arctan2(f[:, 0], f[:, 2])), 0.2 * fps)
    rot = np.zeros((len(heading), 4))
    rot[:, 0], rot[:, 2] = np.cos(0.5 * heading), np.sin(0.5 * heading)
    return pos, quat.unroll(rot)


def clip_features_and_pose(lrot, lpos, parents, roles, fps) -> tuple:
    """x [F, X] (layouts.feature_layout) and y [F, D] (layouts.pose_layout) of one clip whose joint 0
    is the simulation bone (world space)."""
    F, J = lrot.shape[:2]
    lvel = central_difference(lpos, fps)
    lang = angular_velocity(lrot, fps)
    grot, gpos = quat.fk(lrot, lpos, parents)
    gvel = central_difference(gpos, fps)
    r0, p0 = grot[:, 0], gpos[:, 0]

    def local(v):
        return quat.inv_mul_vec(r0, v)
    lf, rf, hips = roles["left_foot"], roles["right_foot"], roles["hips"]
    traj_pos, traj_dir = [], []
    for k60 in TRAJECTORY_FRAMES_60HZ:
        k = max(1, int(round(k60 * fps / 60.0)))
        idx = np.minimum(np.arange(F) + k, F - 1)
        traj_pos.append(local(p0[idx] - p0)[:, [0, 2]])
        traj_dir.append(local(quat.mul_vec(r0[idx], np.broadcast_to(FORWARD, p0.shape)))[:, [0, 2]])
    x = layouts.pack({
        "left_foot_position": local(gpos[:, lf] - p0), "right_foot_position": local(gpos[:, rf] - p0),
        "left_foot_velocity": local(gvel[:, lf]), "right_foot_velocity": local(gvel[:, rf]),
        "hip_velocity": local(gvel[:, hips]),
        "trajectory_position": np.concatenate(traj_pos, axis=-1),
        "trajectory_direction": np.concatenate(traj_dir, axis=-1)}, layouts.feature_layout())

    toes = [roles.get("left_toe", lf), roles.get("right_toe", rf)]
    speed = np.linalg.norm(gvel[:, toes], axis=-1)
    contact = (speed < CONTACT_SPEED).astype(np.float64)
    # majority over 5 frames, so single-frame flickers do not count
    padded = np.concatenate([np.repeat(contact[:1], 2, 0), contact, np.repeat(contact[-1:], 2, 0)], 0)
    contact = (sum(padded[i:i + F] for i in range(5)) >= 3).astype(np.float64)

    y = layouts.pack({
        "local_position": lpos[:, 1:],
        layouts.ROTATION: quat.to_xform_xy(lrot[:, 1:]).reshape(F, J - 1, -1),
        "local_velocity": lvel[:, 1:],
        "local_angular_velocity": lang[:, 1:],
        "root_velocity": quat.inv_mul_vec(lrot[:, 0], lvel[:, 0]),
        "root_angular_velocity": quat.inv_mul_vec(lrot[:, 0], lang[:, 0]),
        "contacts": contact}, layouts.pose_layout(J))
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
        sim_pos, sim_rot = simulation_bone(grot, gpos, offsets, parents, roles, out_fps)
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


def pose_fk(y: np.ndarray, parents) -> tuple:
    """Character-space global rotations [..., J, 4] and positions [..., J, 3] of pose vectors
    (the simulation bone at the origin), as lmm::decode_pose computes them."""
    J = len(parents)
    L = layouts.pose_layout(J)
    lead = y.shape[:-1]
    rot = np.zeros(lead + (J, 4))
    rot[..., 0] = 1.0
    pos = np.zeros(lead + (J, 3))
    rot[..., 1:, :] = quat.from_xform_xy(layouts.rotations(y, L))
    pos[..., 1:, :] = layouts.segment(y, L, "local_position")
    return quat.fk(rot, pos, parents)
