"""Left/right mirroring of a clip across the world's YZ plane, with per-joint reflections that fit
whatever local axis convention a rig uses."""
from __future__ import annotations

import numpy as np

from . import quat
from .errors import UserError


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


def mean_angle(a: np.ndarray, b: np.ndarray) -> float:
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
        scores = [mean_angle(C @ c, X[:, j]) for c in candidates]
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
