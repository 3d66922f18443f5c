"""BVH files -> the matching database: per frame the feature vector x and the pose vector y, with
clip boundaries. The pipeline: read each take, keep the hips and what is below them, check every
file has the first file's skeleton, trim T-poses (tpose), resample (signals), add mirrored copies
(mirror), place the simulation bone (simbone), compute x and y (features); then concatenate the
clips. The files after the first run in worker processes (the first gives the skeleton the others
must have); each file's clips go to a temporary folder as they are made, and the database's arrays
are filled from there one clip at a time, so that no take is held twice. Parsed takes are cached
(bvhcache). Follows the reference implementation's generate_database.py, generalised to any skeleton
(see simbone for the one deliberate difference)."""
from __future__ import annotations

import multiprocessing
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import bvh as bvhio
from . import bvhcache, quat
from .errors import UserError
from .features import clip_features_and_pose
from .mirror import mirror_clip, mirror_reflections
from .signals import resample
from .simbone import leg_root, simulation_bone
from .skeleton import SkeletonConfig, detect_roles, detect_units, mirror_map
from .tpose import tpose_trim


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
                 x=self.x, y=self.y,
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
                        x=d["x"], y=d["y"],
                        info={str(k): str(v) for k, v in zip(d["info_keys"], d["info_values"])})

    def clip_of_frame(self) -> np.ndarray:
        out = np.empty(self.frames, np.int64)
        for i, (_, s, e) in enumerate(self.clips):
            out[s:e] = i
        return out


def nice_fps(fps: float) -> float:
    r = round(fps)
    return float(r) if abs(fps - r) < 0.01 else fps


def subtree(parents, root: int) -> list:
    keep = [root]
    for j in range(len(parents)):
        if j != root and parents[j] in keep:
            keep.append(j)
    return keep


MIN_TRIMMED_FRAMES = 10  # and at least a second: a take trimmed shorter is kept whole


@dataclass
class ClipData:
    name: str
    x: np.ndarray
    y: np.ndarray
    root_position: np.ndarray         # [F, 3] world position of the simulation bone
    root_rotation: np.ndarray         # [F, 4]


@dataclass
class Take:
    """One BVH take below its hips (joint 0; joints above fold into its world transform), in
    metres."""
    names: list
    parents: np.ndarray
    offsets: np.ndarray
    roles: dict
    lrot: np.ndarray
    lpos: np.ndarray
    fps: float
    units: str
    end_sites: dict
    frames: int                       # in the file


def read_take(path, cfg: SkeletonConfig, max_frames: int | None = None, cache: Path | None = None) -> Take:
    """Reads a BVH file (through the parse cache when `cache` is a folder) and keeps the hips and
    everything below them; joints above (a ground-level root such as Bandai-Namco's joint_Root)
    fold into the hips' world transform."""
    try:
        b, _ = bvhcache.load(path, max_frames=max_frames, cache=cache)
    except bvhio.BVHError as e:
        raise UserError(str(e)) from None
    roles = detect_roles(b.names, cfg, str(path))
    scale, units_note = detect_units(b.offsets, b.parents, roles, cfg, str(path))
    keep = subtree(b.parents, roles["hips"])
    grot_all, gpos_all = quat.fk(b.rotations, b.positions * scale, b.parents)
    remap = {j: i for i, j in enumerate(keep)}
    lrot = b.rotations[:, keep].copy()
    lpos = b.positions[:, keep] * scale
    lrot[:, 0] = grot_all[:, roles["hips"]]
    lpos[:, 0] = gpos_all[:, roles["hips"]]
    roles = {r: remap[j] for r, j in roles.items() if j in remap}
    missing = [r for r in ("left_foot", "right_foot") if r not in roles]
    if missing:
        raise UserError(f"{path}: the {missing[0].replace('_', ' ')} is not below the hips")
    return Take(names=[b.names[j] for j in keep], parents=np.array([-1] + [remap[b.parents[j]] for j in keep[1:]]),
                offsets=b.offsets[keep] * scale, roles=roles, lrot=lrot, lpos=lpos, fps=nice_fps(b.fps),
                units=units_note, end_sites={remap[j]: e * scale for j, e in b.end_sites.items() if j in remap},
                frames=b.frames)


def check_skeleton(path, take: Take, reference: dict) -> None:
    """Refuses a take whose skeleton differs from the first file's."""
    names, ref = take.names, reference["names"]
    if names == ref and np.array_equal(take.parents, reference["parents"]):
        return
    diff = next((j for j in range(min(len(names), len(ref)))
                 if names[j] != ref[j] or take.parents[j] != reference["parents"][j]), None)
    where = f"joint {diff} is '{names[diff]}', expected '{ref[diff]}'" if diff is not None else \
        f"{len(names)} joints, expected {len(ref)}"
    raise UserError(f"{path}: a different skeleton from {reference['path']} ({where}); build one database per skeleton")


def trimmed(take: Take) -> tuple:
    """Frames [start, end) without the opening and closing T-poses (all of them when trimming would
    leave under a second)."""
    _, gpos = quat.fk(take.lrot, take.lpos, take.parents)
    start, end = tpose_trim(gpos, take.parents, take.roles, take.fps)
    if end - start < max(MIN_TRIMMED_FRAMES, int(take.fps)):
        return 0, len(take.lrot)
    return start, end


def take_reflections(take: Take, cfg: SkeletonConfig, lrot: np.ndarray) -> np.ndarray:
    """The per-joint mirror reflections of the take's rig (mirror.mirror_reflections), the lateral
    axis from the rest pose's leg roots."""
    t = take
    _, rest = quat.fk(np.tile([1.0, 0.0, 0.0, 0.0], (len(t.names), 1)), t.offsets, t.parents)
    lateral = rest[leg_root(t.parents, t.offsets, t.roles["left_foot"], 0)] - \
        rest[leg_root(t.parents, t.offsets, t.roles["right_foot"], 0)]
    return mirror_reflections(t.parents, mirror_map(t.names, cfg), t.offsets, t.end_sites,
                              lateral / np.linalg.norm(lateral), lrot)


def clip_data(name: str, take: Take, lrot: np.ndarray, lpos: np.ndarray, fps: float) -> ClipData:
    """x and y of one clip of the take, joint 0 re-expressed under the simulation bone."""
    parents, roles = take.parents, take.roles
    grot, gpos = quat.fk(lrot, lpos, parents)
    sim_pos, sim_rot = simulation_bone(grot, gpos, take.offsets, parents, roles, fps)
    r, p = lrot.copy(), lpos.copy()
    p[:, 0] = quat.inv_mul_vec(sim_rot, p[:, 0] - sim_pos)
    r[:, 0] = quat.mul(quat.inv(sim_rot), r[:, 0])
    R = quat.unroll(np.concatenate([sim_rot[:, None], r], axis=1))
    P = np.concatenate([sim_pos[:, None], p], axis=1)
    sim_parents = np.concatenate([[-1], parents + 1])
    x, y, _ = clip_features_and_pose(R, P, sim_parents, {k: j + 1 for k, j in roles.items()}, fps)
    return ClipData(name, x.astype(np.float32), y.astype(np.float32), sim_pos.astype(np.float32),
                    sim_rot.astype(np.float32))


def process_file(path, cfg: SkeletonConfig, target_fps: float | None, mirror: bool, trim: bool,
                 reference: dict | None, max_frames: int | None = None, cache: Path | None = None) -> tuple:
    """Returns (clips, skeleton dict). `reference` is the first file's skeleton, to compare with;
    its mirror reflections (chosen on the first file) serve every file, so all clips of a database
    mirror alike."""
    take = read_take(path, cfg, max_frames, cache)
    if reference is not None:
        check_skeleton(path, take, reference)
    skel = {"names": take.names, "parents": take.parents, "offsets": take.offsets, "roles": take.roles,
            "fps": take.fps, "units": take.units, "path": str(path)}
    start, end = trimmed(take) if trim else (0, len(take.lrot))
    lrot, lpos = take.lrot[start:end], take.lpos[start:end]
    out_fps = take.fps
    if target_fps is not None and abs(target_fps - take.fps) > 1e-6:
        lrot, lpos = resample(lrot, lpos, take.fps, target_fps)
        out_fps = target_fps
    variants = [("", lrot, lpos)]
    if mirror:
        S = reference["mirror_S"] if reference is not None and "mirror_S" in reference else \
            take_reflections(take, cfg, lrot)
        skel["mirror_S"] = S
        variants.append((" (mirrored)", *mirror_clip(lrot, lpos, take.parents, mirror_map(take.names, cfg), S)))
    clips = [clip_data(Path(path).stem + suffix, take, r, p, out_fps) for suffix, r, p in variants]
    skel.update(trim=(start, end, take.frames), out_fps=out_fps, source_fps=take.fps)
    return clips, skel


def _build_file(index: int, path, cfg: SkeletonConfig, target_fps: float | None, mirror: bool, trim: bool,
                reference: dict | None, max_frames: int | None, cache: Path | None, folder: str) -> dict:
    """One file's clips, written to `folder` as .npy files (what a worker process returns is only
    their names and sizes), and its skeleton."""
    t0 = time.time()
    clips, skel = process_file(path, cfg, target_fps, mirror, trim, reference, max_frames, cache)
    out = []
    for k, c in enumerate(clips):
        stem = os.path.join(folder, f"{index:06d}-{k}")
        np.save(stem + "-x.npy", c.x)
        np.save(stem + "-y.npy", c.y)
        out.append({"name": c.name, "frames": len(c.x), "x": stem + "-x.npy", "y": stem + "-y.npy"})
    return {"skel": skel, "clips": out, "seconds": time.time() - t0}


def default_jobs() -> int:
    """Worker processes by default: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def build(paths: list, cfg: SkeletonConfig, target_fps: float | None = 60.0, mirror: bool = False,
          trim: bool = True, max_frames: int | None = None, log=print, jobs: int = 1,
          cache: Path | None = None) -> Database:
    """The database of `paths` (in their order). `jobs` worker processes parse and process the
    files after the first; `cache` is the parse cache's folder (None: no cache)."""
    if not paths:
        raise UserError("no BVH files given")
    if jobs < 1:
        raise UserError(f"jobs must be at least 1, got {jobs}")
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="lmm-database-") as folder:
        args = (cfg, target_fps, mirror, trim)

        def logged(i: int, r: dict) -> dict:
            s, e, n = r["skel"]["trim"]
            log(f"[{i + 1}/{len(paths)}] {Path(paths[i]).name}: {n} frames, kept [{s}, {e})"
                f"{' + mirrored' if mirror else ''} -> {sum(c['frames'] for c in r['clips'])} frames "
                f"({time.time() - t0:.1f}s)")
            return r

        first = _build_file(0, paths[0], *args, None, max_frames, cache, folder)
        ref = first["skel"]
        log(f"skeleton: {len(ref['names'])} joints below '{ref['names'][0]}', units {ref['units']}, "
            f"{ref['source_fps']:g} fps -> {ref['out_fps']:g} fps")
        results = [logged(0, first)]
        rest = list(enumerate(paths[1:], start=1))
        if jobs > 1 and len(rest) > 1:
            # spawn, not fork: a worker must not inherit a parent's threads (torch, BLAS) mid-lock.
            with ProcessPoolExecutor(max_workers=min(jobs, len(rest)),
                                     mp_context=multiprocessing.get_context("spawn")) as pool:
                futures = [pool.submit(_build_file, i, p, *args, ref, max_frames, cache, folder) for i, p in rest]
                for (i, _), f in zip(rest, futures):
                    results.append(logged(i, f.result()))
        else:
            for i, p in rest:
                results.append(logged(i, _build_file(i, p, *args, ref, max_frames, cache, folder)))
        # The arrays once, filled one clip at a time from the folder.
        clips = [c for r in results for c in r["clips"]]
        total = sum(c["frames"] for c in clips)
        x0, y0 = np.load(clips[0]["x"], mmap_mode="r"), np.load(clips[0]["y"], mmap_mode="r")
        x = np.empty((total, x0.shape[1]), np.float32)
        y = np.empty((total, y0.shape[1]), np.float32)
        del x0, y0  # closes the maps before the folder goes
        ranges, start = [], 0
        for c in clips:
            end = start + c["frames"]
            x[start:end] = np.load(c["x"])
            y[start:end] = np.load(c["y"])
            ranges.append((c["name"], start, end))
            start = end
    names = ["Simulation"] + ref["names"]
    parents = np.concatenate([[-1], ref["parents"] + 1])
    offsets = np.concatenate([np.zeros((1, 3)), ref["offsets"]]).astype(np.float32)
    roles = {r: j + 1 for r, j in ref["roles"].items()}
    return Database(names=names, parents=parents, offsets=offsets, fps=float(ref["out_fps"]),
                    source_fps=float(ref["source_fps"]), roles=roles, clips=ranges, x=x, y=y,
                    info={"units": ref["units"], "mirrored": mirror, "trimmed": trim, "files": len(paths)})
