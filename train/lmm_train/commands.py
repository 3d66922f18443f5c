"""The trainer's verbs: database, fit, fit-stepper, fit-projector, export, quantise, evaluate,
evaluate-full, plot."""
from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import argtypes
from .errors import UserError

ALL_INT8_HELP = ("int8 for the first layer too (4x fewer bytes for its weights and the fastest kernels, but its "
                 "8-bit input of features and latent is the largest int8 error: demo model 0.93 against 0.85 cm)")


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def out_file(path, option: str = "") -> None:
    """A file to write (OPTION's, or a positional argument's): refused when it is a folder, which would
    fail at the end or write another file beside it."""
    if path is not None and Path(path).is_dir():
        raise UserError(f"{option + ' ' if option else ''}{path} is a folder: give the file to write")


def _out_folder(path) -> Path:
    """--out of a verb that writes a folder: refused when it is a file."""
    if Path(path).exists() and not Path(path).is_dir():
        raise UserError(f"--out {path} is a file: give the folder to write into")
    return Path(path)


def _resume(trainer, path, verb: str) -> None:
    """--resume: the checkpoint's networks and state, trained on up to --iterations in all."""
    trainer.resume(Path(path))
    total = trainer.cfg.iterations
    log = Path(trainer.out) / "loss.csv"
    if trainer.iteration == total and log.exists() and log.read_text().count("\n") > 1:
        # Its own finished run (a study resumed after a kill during export): nothing left to train.
        trainer.log(f"{verb}: resumed at iteration {trainer.iteration}, the last: nothing left to train")
        return
    if trainer.iteration >= total:
        raise UserError(f"--resume {path}: the checkpoint is at iteration {trainer.iteration} already; --iterations "
                        f"counts them too (give more than {trainer.iteration})")
    # loss.csv gets a row however few iterations are left (the plot needs one).
    trainer.cfg.log_every = min(trainer.cfg.log_every, total - trainer.iteration)
    trainer.log(f"{verb}: resumed at iteration {trainer.iteration}")


def _widths(text: str) -> list:
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"'{text}': expected comma-separated widths such as 512,512") from None


def _add_placement(parser) -> None:
    """--device and --distributed, of every training verb."""
    from .distributed import DEVICES
    parser.add_argument("--device", default="auto", choices=DEVICES,
                        help="where to train (default auto: the GPU when PyTorch sees one, else the CPU); a GPU's "
                             "checkpoint exports like a CPU's")
    parser.add_argument("--distributed", action="store_true",
                        help="one rank of a DistributedDataParallel training launched by torchrun (README, "
                             "'Training on several GPUs or machines'): --batch is the global batch, rank 0 writes "
                             "the files")


def _add_log_every(parser) -> None:
    from .fit import LoopConfig
    parser.add_argument("--log-every", type=argtypes.positive_int, default=LoopConfig.log_every,
                        help=f"iterations between the rows of loss.csv (default {LoopConfig.log_every})")


def _placement(args) -> tuple:
    """(this process's distributed.Placement, its log: the progress of rank 0 alone)."""
    from . import distributed
    place = distributed.setup(args.device, args.distributed)
    return place, (_log if place.main else (lambda m: None))


def _placed(cmd):
    """A training verb run in its placement (args.place, args.log), which it leaves at the end."""
    @functools.wraps(cmd)
    def run(args) -> int:
        from . import distributed
        args.place, args.log = _placement(args)
        try:
            return cmd(args)
        finally:
            distributed.finish(args.place)
    return run


# -- database ---------------------------------------------------------------------------------

def cmd_database(args) -> int:
    from . import data, database, skeleton
    cfg = skeleton.load_config(args.skeleton) if args.skeleton else skeleton.SkeletonConfig()
    files = data.demo_files(args.data) if args.demo_takes else data.resolve_inputs(args.inputs, args.data)
    if not files:
        raise UserError("no BVH files: give files or folders, or --demo-takes")
    if Path(args.out).is_dir():
        raise UserError(f"--out {args.out} is a folder: give the .npz file to write")
    fps = None if args.fps == "native" else args.fps
    t = time.time()
    from . import bvhcache
    cache = None if args.no_cache else Path(args.cache) if args.cache else bvhcache.default_dir()
    jobs = args.jobs or database.default_jobs()
    db = database.build([str(f) for f in files], cfg, target_fps=fps, mirror=args.mirror, trim=not args.no_trim,
                        max_frames=args.max_frames, log=_log, jobs=jobs, cache=cache)
    if not np.all(np.isfinite(db.x)) or not np.all(np.isfinite(db.y)):
        raise UserError("the database has NaN or infinite values (a degenerate clip?)")
    db.save(args.out)
    _log(f"database: {db.frames} frames in {len(db.clips)} clips, {db.joints} joints, x {db.x.shape[1]}, "
         f"y {db.y.shape[1]} -> {args.out} ({time.time() - t:.1f}s)")
    return 0


# -- fit --------------------------------------------------------------------------------------

@_placed
def cmd_fit(args) -> int:
    from . import fit
    from .database import Database
    _out_folder(args.out)
    db = Database.load(args.database)
    cfg = fit.FitConfig(iterations=args.iterations, batch=args.batch, lr=args.lr, weight_decay=args.weight_decay,
                        lr_decay=args.lr_decay, decay_every=args.decay_every, latent=args.latent,
                        compressor_hidden=_widths(args.compressor), decompressor_hidden=_widths(args.decompressor),
                        fk_loss=not args.no_fk, seed=args.seed, threads=args.threads,
                        checkpoint_every=args.checkpoint_every, contact_weight=args.contact_weight,
                        rotation_loss=args.rotation_loss, fk_root=args.fk_root, output_norm=args.output_norm,
                        x_norm=args.x_norm, cross_clips=args.cross_clips, hard_fraction=args.hard_fraction,
                        hard_every=args.hard_every,
                        log_every=min(args.log_every, args.iterations))  # a short run logs too
    trainer = fit.Trainer(db, cfg, Path(args.out), log=args.log, place=args.place)
    if args.resume:
        _resume(trainer, args.resume, "fit")
    result = trainer.run()
    if not args.place.main:
        return 0
    z = trainer.encode_all()
    np.save(Path(args.out) / "latent.npy", z)
    rate = result["iterations"] / max(result["seconds"], 1e-9)
    fit.write_summary(args.out, {**result, "config": cfg.__dict__, "database": str(args.database),
                                 "frames": db.frames, "iterations_per_second": rate})
    _log(f"fit: {result['iterations']} iterations in {result['seconds'] / 60:.1f} min -> {args.out}/checkpoint.pt")
    if not args.no_plot:
        from . import plots
        plots.loss_curve(Path(args.out) / "loss.csv", Path(args.out) / "loss.png")
        _log(f"fit: loss curve -> {args.out}/loss.png")
    return 0


def _finetune_config(ck: dict, args):
    """The FitConfig of a fine-tuning of checkpoint `ck`: the fit's, with this run's iterations and lr,
    a checkpoint at the end alone."""
    from . import fit
    return fit.FitConfig(**{**ck["config"], "iterations": args.iterations, "lr": args.lr, "checkpoint_every": 10 ** 9,
                            "log_every": min(ck["config"]["log_every"], args.iterations)})  # a short run logs too


@_placed
def cmd_finetune(args) -> int:
    from . import fit, quantise
    from .database import Database
    _out_folder(args.out)
    db = Database.load(args.database)
    src = Path(args.fit)
    ck_path = src / "checkpoint.pt" if src.is_dir() else src
    ck = fit.load_checkpoint(ck_path)
    cfg = _finetune_config(ck, args)
    trainer = fit.Trainer(db, cfg, Path(args.out), log=args.log, place=args.place)
    trainer.resume(ck_path)
    opts = quantise.QuantOptions(x_dtype=args.x_dtype, z_dtype=args.z_dtype, calibration=args.calibration,
                                 float_first=not args.all_int8)
    qat = quantise.QAT(trainer, opts)
    trainer.use_fake_quant(qat)
    trainer.restart(trainer.decompressor.parameters(), args.lr)
    args.log(f"finetune: quantisation-aware, activation scales {['%.4g' % s for s in qat.scales]}, "
             f"x {args.x_dtype}, z {args.z_dtype}")
    result = trainer.run()
    if not args.place.main:
        return 0
    np.save(Path(args.out) / "latent.npy", qat.z)
    fit.write_summary(args.out, {**result, "qat": qat.state, "from": str(ck_path)})
    _log(f"finetune: {result['iterations']} iterations in {result['seconds'] / 60:.1f} min -> {args.out}/checkpoint.pt")
    return 0


@_placed
def cmd_finetune_keys(args) -> int:
    """A float fit fine-tuned on latents at key frames: int8 decompressor (QAT), int8 x, the keys'
    bits allocated by importance, interpolated as the runtime does."""
    from . import fit, keytrain, quantise
    from .database import Database
    _out_folder(args.out)
    db = Database.load(args.database)
    ck_path = fit.checkpoint_path(args.fit)
    ck = fit.load_checkpoint(ck_path)
    if ck.get("qat") or ck.get("keys"):
        raise UserError(f"{ck_path}: give a float fit (from 'fit'), not a fine-tuned one")
    cfg = _finetune_config(ck, args)
    trainer = keytrain.KeyedTrainer(db, cfg, Path(args.out), log=args.log, place=args.place)
    trainer.resume(ck_path)
    opts = quantise.QuantOptions(x_dtype="i8", z_dtype="f32", calibration=args.calibration,
                                 float_first=not args.all_int8)
    qat = quantise.QAT(trainer, opts)
    trainer.use_fake_quant(qat)
    state = keytrain.key_state(lambda X, Z: keytrain.decoded_positions(trainer, X, Z), trainer.X, qat.z, db.clips,
                               args.stride, args.interpolation, args.bits)
    args.log(f"finetune-keys: a key every {args.stride} frames, {args.interpolation}, {args.bits} bits per key "
             f"(per dimension: {' '.join(map(str, state['bits']))})")
    trainer.setup_keys(state)
    params = list(trainer.decompressor.parameters())
    if not args.frozen_compressor:
        for p in trainer.compressor.parameters():
            p.requires_grad_(True)
        params += list(trainer.compressor.parameters())
    trainer.restart(params, args.lr)
    result = trainer.run()
    if not args.place.main:
        return 0
    np.save(Path(args.out) / "latent.npy", trainer.encode_all())
    fit.write_summary(args.out, {**result, "qat": qat.state, "keys": state, "from": str(ck_path)})
    _log(f"finetune-keys: {result['iterations']} iterations in {result['seconds'] / 60:.1f} min -> "
         f"{args.out}/checkpoint.pt")
    return 0


def _keyed_latents(args, db, ck, z, decompressor, x_t) -> tuple:
    """(the database's LatentKeys, a metadata note) for export: the fine-tuning's keys (its bits and
    grid) unless other ones are asked for, the values refined against the exported decompressor."""
    import torch
    from . import keys, keytrain, torchfk
    trained = ck.get("keys") or {}
    stride = args.key_stride or trained.get("stride") or 4
    interpolation = args.interpolation or trained.get("interpolation", "linear")
    bits = args.key_bits or (sum(trained["bits"]) if trained else 8 * z.shape[1])
    net = keytrain.RuntimeNetwork(decompressor)
    X = torch.as_tensor(x_t.dequantised())
    fk = torchfk.PoseFK(db.parents)

    def decode(Xs, Z):
        return net(torch.cat([Xs, Z], dim=-1))

    def positions(Xs, Z):
        return fk(decode(Xs, Z))["pos"]
    same = trained and (trained["stride"], trained["interpolation"], sum(trained["bits"])) == (
        stride, interpolation, bits)
    state = trained if same else keytrain.key_state(positions, X, z, db.clips, stride, interpolation, bits)
    if args.adaptive_keys:  # placed by a mask where the latent needs them, at most 4 strides apart
        gain = keytrain.sensitivity(positions, X, z)
        kf = keys.adaptive_key_frames(z, db.clips, gain, args.adaptive_keys / 100, 4 * stride)
    else:
        kf = keys.key_frames(db.clips, stride)
    values = z[kf]
    if args.refine_keys:
        idx, w = keys.weights(db.frames, kf, db.clips, interpolation)
        Y = torch.as_tensor(db.y, dtype=torch.float32)
        with torch.no_grad():
            target = torch.cat([fk(Y[i:i + keytrain.CHUNK])["pos"] for i in range(0, db.frames, keytrain.CHUNK)])
        values = keytrain.refine(decode, fk, X, Y, target, torch.as_tensor(np.asarray(ck["norm"]["y_std"])), values,
                                 idx, w, state, args.refine_keys, args.refine_lr, args.refine_tail / 100, log=_log)
    grid = [np.asarray(state[k]) for k in ("bits", "scales", "offsets")]
    z_keys = keys.encode(values, kf, db.clips, 0 if args.adaptive_keys else stride, interpolation,
                         grid[0].astype(np.uint8), grid[1].astype(np.float32), grid[2].astype(np.float32), db.frames)
    placed = (f"placed where the latent strays {args.adaptive_keys:g} cm from a line" if args.adaptive_keys else
              f"every {stride} frames")
    note = (f"keys {placed} ({len(kf)} keys), {interpolation}, {bits} bits per key "
            f"({'trained' if same else 'allocated at export'}), refined {args.refine_keys} steps")
    return z_keys, note


def _corrections(db, model, bound_cm: float) -> tuple:
    """(the Corrections of the frames whose worst joint the exported model leaves more than
    bound_cm off, a metadata note), measured with the runtime's arithmetic: a frame still off after
    its correction (int8 steps are coarse where the difference is large) is corrected again, up to
    corrections.ROUNDS times."""
    from . import corrections, evaluate
    y = evaluate.decompress_all(model)
    worst = lambda y, f: evaluate.pose_errors(y[f], db.y[f], db.parents)[0].reshape(len(f), -1).max(axis=1)  # noqa
    frames = np.arange(db.frames)
    rounds = []
    for _ in range(corrections.ROUNDS):
        frames = frames[worst(y, frames) > bound_cm]
        if frames.size == 0:
            break
        rounds.append(corrections.correct(y, db.y, frames))
        y = corrections.apply(y, rounds[-1])
    fixes = corrections.merge(rounds, db.y.shape[1])
    left = worst(y, fixes.frames.astype(np.int64)) if fixes.frames.size else np.zeros(0)
    note = (f"{np.unique(fixes.frames).size} frames over {bound_cm:g} cm corrected in {len(rounds)} rounds "
            f"({fixes.stored_bytes()} bytes); their worst joint after: {left.max(initial=0.0):.3f} cm")
    _log(f"export: {note}")
    return fixes, note


# -- fit-stepper, fit-projector -----------------------------------------------------------------

@_placed
def cmd_fit_extra(args) -> int:
    """fit-stepper and fit-projector: the latents of a decompressor fit, then the network's own loop."""
    from . import fit, projector, stepper
    from .database import Database
    if args.out:
        _out_folder(args.out)
    db = Database.load(args.database)
    if args.verb == "fit-projector" and args.time_search:
        r = projector.time_search(db, batch=args.batch, batches=args.time_search)
        print(json.dumps(r))
        _log(f"fit-projector: nearest-neighbour search over {r['frames']} frames x {r['dims']} features, batch "
             f"{r['batch']}: exact torch {r['exact_torch_ms_per_batch']:.2f} ms, {r['tree']} "
             f"{r['tree_ms_per_batch']:.2f} ms per batch (same answer {r['same_answer_share'] * 100:.1f}%)")
        return 0
    if not args.out:
        raise UserError("--out is required (unless --time-search)")
    _, z = fit.fit_latents(db, args.fit, log=args.log)
    common = dict(iterations=args.iterations, batch=args.batch, lr=args.lr, weight_decay=args.weight_decay,
                  lr_decay=args.lr_decay, decay_every=args.decay_every, hidden=_widths(args.hidden), seed=args.seed,
                  threads=args.threads, checkpoint_every=args.checkpoint_every,
                  log_every=min(args.log_every, args.iterations))  # a short run logs too
    if not common["hidden"]:  # the numbers are checked by their argparse types
        raise UserError("--hidden must name at least one width")
    if args.verb == "fit-stepper":
        trainer = stepper.StepperTrainer(db, z, stepper.StepperConfig(window=args.window, **common), Path(args.out),
                                         log=args.log, place=args.place)
    else:
        trainer = projector.ProjectorTrainer(db, z, projector.ProjectorConfig(**common), Path(args.out),
                                             log=args.log, place=args.place)
    if args.resume:
        _resume(trainer, args.resume, args.verb)
    result = trainer.run()
    if not args.place.main:
        return 0
    rate = result["iterations"] / max(result["seconds"], 1e-9)
    fit.write_summary(args.out, {**result, "config": trainer.cfg.__dict__, "database": str(args.database),
                                 "fit": str(args.fit), "frames": db.frames, "iterations_per_second": rate})
    _log(f"{args.verb}: {result['iterations']} iterations in {result['seconds'] / 60:.1f} min -> "
         f"{args.out}/checkpoint.pt")
    if not args.no_plot:
        from . import plots
        plots.loss_curve(Path(args.out) / "loss.csv", Path(args.out) / "loss.png")
        _log(f"{args.verb}: loss curve -> {args.out}/loss.png")
    return 0


# -- export -----------------------------------------------------------------------------------

def _extra_networks(args, db, z) -> list:
    """The stepper and projector networks of export's --stepper and --projector fits."""
    from . import fit, projector, stepper
    out = []
    for role, src, module in (("stepper", args.stepper, stepper), ("projector", args.projector, projector)):
        if not src:
            continue
        path = fit.checkpoint_path(src)
        ck = fit.load_checkpoint(path)
        if ck.get("role") != role:
            raise UserError(f"{path}: not a {role} checkpoint (from fit-{role})")
        if ck["names"] != db.names:
            raise UserError(f"{path}: trained on another skeleton than {args.database}")
        stepper.check_latents(ck, z, path)
        out.append(module.network(ck))
    return out


def cmd_export(args) -> int:
    from . import export, fit, lmmfile
    from .database import Database
    out = _out_folder(args.out)
    db = Database.load(args.database)
    if args.raw_only:
        n = lmmfile.write(out / "raw.lmm", export.raw_file(db, {"database": Path(args.database).name, "fps": db.fps}))
        _log(f"export: {out / 'raw.lmm'} ({n} bytes, {db.frames} frames)")
        return 0
    if args.fit is None:
        raise UserError("export: give the fit folder (or --raw-only for raw.lmm alone)")
    ck, z = fit.fit_latents(db, args.fit, log=_log, any_database=True)
    keyed = bool(args.key_stride or args.adaptive_keys or ck.get("keys"))
    nets = export.networks_from_checkpoint(ck, z.shape[1])
    extra = _extra_networks(args, db, z)
    networks = [nets["decompressor"]] + ([nets["compressor"]] if args.with_compressor else [])
    meta = {"seed": ck["config"]["seed"], "iterations": ck["iteration"], "database": Path(args.database).name,
            "fps": db.fps, "units": db.info.get("units", ""), "mirrored": db.info.get("mirrored", "")}
    x_t, z_t = None, None
    from . import quantise
    x_dtype = args.x_dtype or (ck.get("qat") or {}).get("x_dtype", "f32")
    opts = quantise.QuantOptions(int8=args.int8, x_dtype=x_dtype, z_dtype=args.z_dtype,
                                 calibration=args.calibration, float_first=not args.all_int8, qat=ck.get("qat"))
    if args.compact:
        opts.int8, opts.x_dtype, opts.z_dtype = True, "i8", "i8"
    if opts.qat:
        opts.int8 = True  # a quantisation-aware fit only makes sense quantised
    if opts.x_dtype != "f32" or opts.z_dtype != "f32" or opts.int8:
        networks, x_t, z_t, notes = quantise.export_options(networks, db, z, opts)
        meta.update(notes)
    if extra and opts.int8:
        extra = [quantise.quantise_role(n, x_t, z_t, opts.calibration, opts.float_first) for n in extra]
        meta.update({f"{n.role}_weights": quantise.weights_note(n) for n in extra})
    networks += extra
    model = export.model_file(db, networks, z, meta, x_t, z_t)
    if keyed:
        if args.networks_only:
            raise UserError("export: --networks-only stores no latents; leave out the key options")
        model.database.z_keys, meta["z_storage"] = _keyed_latents(args, db, ck, z, networks[0], model.database.x)
        model.database.z = None
    if args.max_error is not None:
        if args.networks_only:
            raise UserError("export: --networks-only stores no per-frame data to correct; leave out --max-error")
        model.database.y_corrections, meta["y_corrections"] = _corrections(db, model, args.max_error)
    if args.networks_only:
        model.database = None  # learned motion matching needs no per-frame data
    n1 = lmmfile.write(out / "model.lmm", model)
    if args.no_raw:
        _log(f"export: {out / 'model.lmm'} ({n1} bytes)")
        return 0
    n2 = lmmfile.write(out / "raw.lmm", export.raw_file(db, meta))
    _log(f"export: {out / 'model.lmm'} ({n1} bytes), {out / 'raw.lmm'} ({n2} bytes)")
    return 0


def cmd_quantise(args) -> int:
    from . import lmmfile, quantise
    out_file(args.out)
    m = lmmfile.read(args.model)
    net = m.network("decompressor")
    if net is None or any(l.weight.dtype != "f32" for l in net.layers):
        raise UserError(f"{args.model}: needs a float32 decompressor")
    db = m.database
    if db is None or db.x is None or db.z is None:
        raise UserError(f"{args.model}: has no database x, z to calibrate on")
    calib = quantise.calibration_frames(db.x, db.z)
    m.networks = [quantise.quantise_network(net, calib, percentile=args.calibration, float_first=not args.all_int8)] + \
        [n for n in m.networks if n.role != "decompressor"]
    m.metadata["weights"] = quantise.weights_note(m.networks[0])
    for i, n in enumerate(m.networks):
        if n.role in quantise.CALIBRATED_ROLES and all(l.weight.dtype == "f32" for l in n.layers):
            m.networks[i] = quantise.quantise_role(n, db.x, db.z, args.calibration, not args.all_int8)
            m.metadata[f"{n.role}_weights"] = quantise.weights_note(m.networks[i])
    n = lmmfile.write(args.out, m)
    _log(f"quantise: {args.out} ({n} bytes)")
    return 0


# -- evaluate ---------------------------------------------------------------------------------

def _print_summary(s: dict, worst: int) -> None:
    for k, v in s.items():
        if isinstance(v, dict):
            print(f"{k:28s} mean {v['mean_cm']:.4f}, p99 {v['p99_cm']:.4f}, max {v['max_cm']:.4f} cm "
                  f"({', '.join(v['joints'])})")
            continue
        if isinstance(v, list):
            continue
        print(f"{k:28s} {v:.4f}" if isinstance(v, float) else f"{k:28s} {v}")
    print(f"\n{'joint':16s} {'mean cm':>8s} {'p99 cm':>8s} {'max cm':>8s} {'mean deg':>9s} {'p99 deg':>8s}")
    for r in s["per_joint"]:
        print(f"{r['joint']:16s} {r['mean_cm']:8.3f} {r['p99_cm']:8.3f} {r['max_cm']:8.3f} {r['mean_deg']:9.3f} "
              f"{r['p99_deg']:8.3f}")
    if worst:
        print(f"\nworst {worst} frames:")
        for r in s["worst_frames"]:
            print(f"  {r['error_cm']:8.2f} cm  {r['clip']} frame {r['frame']}  {r['joint']}")
        print("\nper clip (max / p99.9 cm):")
        for r in s["per_clip"]:
            print(f"  {r['max_cm']:8.2f} {r['p999_cm']:8.2f}  {r['clip']} ({r['frames']} frames)")


def cmd_evaluate(args) -> int:
    from . import evaluate, lmmfile
    out_file(args.figure, "--figure")
    out_file(args.joints_figure, "--joints-figure")
    model = lmmfile.read(args.model)
    raw = lmmfile.read(args.raw)
    if args.worst < 0:
        raise UserError(f"--worst {args.worst}: expected a number of frames >= 0")
    t = time.time()
    s = evaluate.summary(model, raw, worst=args.worst, sliding=args.sliding)
    s["seconds"] = round(time.time() - t, 2)
    if args.json:
        print(json.dumps(s))
    else:
        _print_summary(s, args.worst)
    if args.joints_figure:
        from . import plots
        plots.joint_errors(s["per_joint"], args.joints_figure, title=f"{Path(args.model).name}: error per joint")
        _log(f"evaluate: per-joint figure -> {args.joints_figure}")
    if args.figure:
        from . import plots
        y_true = raw.database.y.dequantised()
        y_pred = evaluate.decompress_all(model)
        frames = [int(f) for f in np.linspace(0, raw.database.frames - 1, 6)[1:-1]]
        pos, _ = evaluate.pose_errors(y_pred, y_true, model.skeleton.parents)
        frames.append(int(np.argmax(pos.reshape(raw.database.frames, -1).max(1))))
        plots.skeletons(y_true, y_pred, model.skeleton.parents, frames, args.figure,
                        title=f"original (top) and reconstructed (bottom); last: worst frame "
                              f"({pos.max():.1f} cm)")
        _log(f"evaluate: figure -> {args.figure}")
    return 0


def cmd_evaluate_full(args) -> int:
    from . import evaluate_full, lmmfile
    model = lmmfile.read(args.model)
    raw = lmmfile.read(args.raw)
    t = time.time()
    s = evaluate_full.summary(model, raw, every=args.every)
    s["seconds"] = round(time.time() - t, 2)
    if args.json:
        print(json.dumps(s))
        return 0
    print(f"{s['frames']} frames, every {s['every']}th; weights {s['weights_dtype']}")
    print("stepper rollout (joint error, cm):")
    for r in s["stepper"]:
        if r["starts"] == 0:
            print(f"  {r['frames_ahead']:3d} frames: no start with that many frames left in its clip")
        else:
            print(f"  {r['frames_ahead']:3d} frames: mean {r['mean_cm']:.3f}, p99 {r['p99_cm']:.3f}, "
                  f"max {r['max_cm']:.2f} ({r['starts']} rollouts)")
    print(f"projector (hit: within {evaluate_full.HIT_CM:g} cm mean joint error of the nearest frame's pose):")
    for r in s["projector"]:
        print(f"  noise {r['noise_std']:.1f} std: hits {r['hit_rate'] * 100:.1f}% of {r['queries']}, misses "
              f"{r['miss_mean_cm']:.2f} cm, distance {r['projected_distance']:.3f} against the nearest's "
              f"{r['nearest_distance']:.3f}")
    return 0


# -- plot, bvh --------------------------------------------------------------------------------

def cmd_plot(args) -> int:
    from . import plots
    path = Path(args.fit)
    csv_path = path / "loss.csv" if path.is_dir() else path
    if not csv_path.exists():
        raise UserError(f"{csv_path}: no loss log")
    out_file(args.out, "--out")
    out = args.out or str(csv_path.with_suffix(".png"))
    try:
        with open(csv_path, encoding="utf-8") as f:
            header = f.readline()
    except (OSError, UnicodeDecodeError) as e:
        raise UserError(f"{csv_path}: not a loss log ({e})") from None
    if not header.startswith("iteration,"):
        raise UserError(f"{csv_path}: not a loss log (loss.csv of fit, fit-stepper or fit-projector)")
    plots.loss_curve(csv_path, out)
    _log(f"plot: {out}")
    return 0


def _add_database(sub) -> None:
    d = sub.add_parser("database", help="BVH files -> matching database (x, y per frame)",
                       description="Read BVH files and build the matching database (.npz).")
    d.add_argument("inputs", nargs="*", help="BVH files, folders or globs (relative to the data folder too)")
    d.add_argument("--out", required=True, help="output .npz")
    d.add_argument("--data", help="data folder (default $LMM_DATA or ../shared/mocap)")
    d.add_argument("--demo-takes", action="store_true", help="the demo's LaFAN1 locomotion takes")
    d.add_argument("--skeleton", help="TOML skeleton file (joint roles, units, mirror pairs)")
    d.add_argument("--fps", default=60.0, type=argtypes.fps, help="resample to this rate, or 'native' (default 60)")
    d.add_argument("--mirror", action="store_true", help="add left/right mirrored copies")
    d.add_argument("--no-trim", action="store_true", help="keep leading/trailing T-poses")
    d.add_argument("--max-frames", type=argtypes.positive_int, help="read at most this many frames per file")
    d.add_argument("--jobs", type=argtypes.positive_int,
                   help="worker processes for the files after the first (default: the CPUs this process may use)")
    d.add_argument("--cache", help="folder of parsed takes, so that a rebuild with other options parses nothing "
                                   "(default $LMM_CACHE, else ~/.cache/lmm/bvh)")
    d.add_argument("--no-cache", action="store_true", help="parse every file, and store nothing")
    d.set_defaults(func=cmd_database)


def _add_fit(sub) -> None:
    f = sub.add_parser("fit", help="train the Compressor and Decompressor",
                       description="Train the Compressor and Decompressor on a database.")
    f.add_argument("database", help=".npz from 'database'")
    f.add_argument("--out", required=True, help="output folder (checkpoint.pt, loss.csv, loss.png, latent.npy)")
    f.add_argument("--iterations", type=argtypes.positive_int, default=40000,
                   help="training iterations in all (default 40000)")
    f.add_argument("--batch", type=argtypes.positive_int, default=32, help="windows per batch (default 32)")
    f.add_argument("--lr", type=argtypes.positive, default=1e-3, help="AdamW learning rate (default 1e-3)")
    f.add_argument("--weight-decay", type=argtypes.non_negative, default=1e-3, help="AdamW weight decay (default 1e-3)")
    f.add_argument("--lr-decay", type=argtypes.decay, default=0.99,
                   help="multiply the lr by this every --decay-every (default 0.99)")
    f.add_argument("--decay-every", type=argtypes.positive_int, default=1000,
                   help="iterations between lr decays (default 1000)")
    f.add_argument("--latent", type=argtypes.positive_int, default=32, help="latent size (default 32)")
    f.add_argument("--compressor", default="512,512,512", help="hidden widths (default 512,512,512)")
    f.add_argument("--decompressor", default="512", help="hidden widths (default 512)")
    f.add_argument("--no-fk", action="store_true", help="turn off the forward-kinematics loss terms")
    f.add_argument("--contact-weight", type=argtypes.non_negative, default=1.0,
                   help="weight of the contacts' loss (default 1.0; "
                   "the reference 2.0)")
    f.add_argument("--rotation-loss", default="xy", choices=["xy", "full"],
                   help="character-space rotation loss: xy (default) on the two stored columns, or full: as the "
                        "reference, on whole 3x3 matrices")
    f.add_argument("--fk-root", default="predicted", choices=["predicted", "data"],
                   help="forward kinematics of the loss: predicted (default) from the predicted root motion, or "
                        "data: as the reference, from the data's")
    f.add_argument("--output-norm", default="group", choices=["group", "dim"],
                   help="decompressor output scale: group (default) one per kind of value, floored at 1e-3, or "
                        "dim: as the reference, one per value with none for constants (bone offsets come out "
                        "exact)")
    f.add_argument("--x-norm", default="matcher", choices=["matcher", "group"],
                   help="the decompressor's input x normalised: matcher (default) as the matcher does, per-segment "
                        "std divided by the feature weights, as the reference, or group: by the per-segment std "
                        "alone")
    f.add_argument("--hard-fraction", type=argtypes.share, default=0.25,
                   help="share of each batch drawn in proportion to each window's squared worst joint error, "
                        "measured over the whole database every --hard-every iterations (default 0.25; 0: "
                        "uniform sampling, as the reference)")
    f.add_argument("--hard-every", type=argtypes.positive_int, default=2000,
                   help="iterations between error measurements (default 2000)")
    f.add_argument("--cross-clips", action="store_true",
                   help="let batch windows span two clips (the reference's sampling; default: inside one clip)")
    f.add_argument("--seed", type=int, default=1234, help="seed of the initial weights and the batches (default 1234)")
    f.add_argument("--threads", type=argtypes.positive_int, default=1,
                   help="torch threads (default 1: fastest at batch 32)")
    f.add_argument("--checkpoint-every", type=argtypes.positive_int, default=5000,
                   help="iterations between checkpoints (default 5000)")
    f.add_argument("--resume", help="checkpoint to continue from (up to --iterations in all)")
    f.add_argument("--no-plot", action="store_true", help="do not write loss.png")
    _add_log_every(f)
    _add_placement(f)
    f.set_defaults(func=cmd_fit)


def _add_finetune(sub) -> None:
    q = sub.add_parser("finetune", help="quantisation-aware fine-tuning of a fit (int8)",
                       description="Fine-tune a fit's Decompressor with fake int8 quantisation (QAT); "
                                   "export it with --int8.")
    q.add_argument("database", help=".npz from 'database'")
    q.add_argument("fit", help="the float fit's output folder (or its checkpoint.pt)")
    q.add_argument("--out", required=True, help="output folder")
    q.add_argument("--iterations", type=argtypes.positive_int, default=10000, help="iterations (default 10000)")
    q.add_argument("--lr", type=argtypes.positive, default=3e-5,
                   help="learning rate (default 3e-5: measured better than 1e-4 from a trained fit)")
    q.add_argument("--calibration", type=argtypes.percentile, default=99.99,
                   help="activation scale: this percentile of |input| (default 99.99)")
    q.add_argument("--x-dtype", default="f32", choices=["f32", "f16", "i8"],
                   help="train against x stored so (default f32)")
    q.add_argument("--z-dtype", default="f32", choices=["f32", "f16", "i8", "i4"],
                   help="train against z stored so (default f32)")
    q.add_argument("--all-int8", action="store_true", help=ALL_INT8_HELP)
    _add_placement(q)
    q.set_defaults(func=cmd_finetune)


def _add_finetune_keys(sub) -> None:
    from . import keys
    q = sub.add_parser("finetune-keys", help="fine-tune a fit on latents stored at key frames (int8)",
                       description="Fine-tune a float fit's Compressor and int8 Decompressor (quantisation-aware, "
                                   "int8 x) on latents stored every STRIDE frames with BITS bits per key, "
                                   "interpolated in between as the runtime does; export it as usual (the keys "
                                   "come with it).", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    q.add_argument("database", help=".npz from 'database'")
    q.add_argument("fit", help="the float fit's output folder (or its checkpoint.pt)")
    q.add_argument("--out", required=True, help="output folder")
    q.add_argument("--stride", type=argtypes.positive_int, default=4, help="frames between keys")
    q.add_argument("--bits", type=argtypes.positive_int, default=128,
                   help=f"bits per key, spread over the latent's dimensions by importance (0 to {keys.MAX_BITS} "
                        "each)")
    q.add_argument("--interpolation", default="linear", choices=list(keys.INTERPOLATIONS),
                   help="between keys, as the runtime does")
    q.add_argument("--iterations", type=argtypes.positive_int, default=10000, help="iterations")
    q.add_argument("--lr", type=argtypes.positive, default=3e-5,
                   help="AdamW learning rate (from a demo fit, 1e-4 raised the mean error by 0.06 cm; 3e-5 lowered "
                        "it by 0.02 cm on ACL's takes)")
    q.add_argument("--calibration", type=argtypes.percentile, default=99.99,
                   help="activation scale: this percentile of |input|")
    q.add_argument("--all-int8", action="store_true", help=ALL_INT8_HELP)
    q.add_argument("--frozen-compressor", action="store_true", help="train the decompressor alone")
    _add_placement(q)
    q.set_defaults(func=cmd_finetune_keys)


def _add_fit_extra(sub, verb: str) -> None:
    is_stepper = verb == "fit-stepper"
    what = ("the Stepper: (x, z) -> the per-frame delta (dx, dz)" if is_stepper else
            "the Projector: a query x -> (x, z) of the nearest database frame")
    f = sub.add_parser(verb, help=f"train {what}", description=f"Train {what}, on the latents of a decompressor "
                       "fit.", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    f.add_argument("database", help=".npz from 'database'")
    f.add_argument("fit", help="the decompressor fit's output folder (its latent.npy, or its checkpoint's compressor)")
    f.add_argument("--out", help="output folder (checkpoint.pt, loss.csv, loss.png, fit.json); required unless "
                   "--time-search" if not is_stepper else "output folder (checkpoint.pt, loss.csv, loss.png, "
                   "fit.json)", required=is_stepper)
    f.add_argument("--iterations", type=argtypes.positive_int, default=40000, help="training iterations in all")
    f.add_argument("--batch", type=argtypes.positive_int, default=32,
                   help="windows (stepper) or queries (projector) per batch")
    if is_stepper:
        f.add_argument("--window", type=argtypes.positive_int, default=20,
                       help="frames rolled out per window (inside one clip)")
    f.add_argument("--lr", type=argtypes.positive, default=1e-3, help="AdamW learning rate")
    f.add_argument("--weight-decay", type=argtypes.non_negative, default=1e-3, help="AdamW weight decay")
    f.add_argument("--lr-decay", type=argtypes.decay, default=0.99, help="multiply the lr by this every --decay-every")
    f.add_argument("--decay-every", type=argtypes.positive_int, default=1000, help="iterations between lr decays")
    f.add_argument("--hidden", default="512,512" if is_stepper else "512,512,512,512", help="hidden widths (ReLU)")
    f.add_argument("--seed", type=int, default=1234, help="seed of the initial weights and the batches")
    f.add_argument("--threads", type=argtypes.positive_int, default=1, help="torch threads")
    f.add_argument("--checkpoint-every", type=argtypes.positive_int, default=5000,
                   help="iterations between checkpoints")
    f.add_argument("--resume", help="checkpoint to continue from (up to --iterations in all)")
    f.add_argument("--no-plot", action="store_true", help="do not write loss.png")
    if not is_stepper:
        f.add_argument("--time-search", type=argtypes.count, default=0, metavar="BATCHES",
                       help="instead of training: time the exact nearest-neighbour search (torch) against sklearn's "
                            "BallTree on this many batches of noisy queries, print JSON (FIT is not read)")
    _add_log_every(f)
    _add_placement(f)
    f.set_defaults(func=cmd_fit_extra)


def _add_export(sub) -> None:
    e = sub.add_parser("export", help="write model.lmm and raw.lmm",
                       description="Write model.lmm (networks + x, z) and raw.lmm (x, y) from a fit.")
    e.add_argument("database", help=".npz from 'database'")
    e.add_argument("fit", nargs="?", help="the fit's output folder (or its checkpoint.pt); not with --raw-only")
    e.add_argument("--out", required=True, help="output folder")
    e.add_argument("--with-compressor", action="store_true", help="also store the Compressor")
    e.add_argument("--stepper", help="also store the Stepper of this fit-stepper folder (or checkpoint)")
    e.add_argument("--projector", help="also store the Projector of this fit-projector folder (or checkpoint)")
    e.add_argument("--no-raw", action="store_true", help="write model.lmm only (raw.lmm depends on the database alone)")
    e.add_argument("--networks-only", action="store_true",
                   help="model.lmm without the database x, z: what learned motion matching (stepper, projector, "
                        "decompressor) needs, and no per-frame data")
    e.add_argument("--raw-only", action="store_true",
                   help="write raw.lmm only, from the database alone (no fit needed): basic motion matching's data")
    e.add_argument("--int8", action="store_true",
                   help="int8 weights (post-training quantisation, or the scales of a 'finetune' fit; the stepper "
                        "and projector by PTQ); the first layer stays float32 unless --all-int8")
    e.add_argument("--compact", action="store_true",
                   help="int8 weights, int8 x and int8 z: with a latent of 24 ('fit --latent 24') the smallest file "
                        "that stays under 1.5 cm on the demo data (27.7x, 0.96 cm; "
                        "see bench/results/rate_distortion.md)")
    e.add_argument("--calibration", type=argtypes.percentile, default=99.99,
                   help="PTQ activation scale: this percentile of |input| (default 99.99)")
    e.add_argument("--all-int8", action="store_true", help=ALL_INT8_HELP)
    e.add_argument("--x-dtype", choices=["f32", "f16", "i8"],
                   help="storage of x in the database (default: what a finetune fit trained against, else f32)")
    e.add_argument("--z-dtype", default="f32", choices=["f32", "f16", "i8", "i4"],
                   help="storage of z in the database (default f32)")
    e.add_argument("--key-stride", type=argtypes.positive_int,
                   help="store z at key frames this far apart, interpolated between (default: a finetune-keys fit's "
                        "stride; a plain fit: every frame, as --z-dtype)")
    e.add_argument("--key-bits", type=argtypes.positive_int,
                   help="bits per key, spread over the latent by importance (default: the finetune-keys fit's, else "
                        "8 per value)")
    e.add_argument("--interpolation", choices=["linear", "hermite"],
                   help="between keys (default: the finetune-keys fit's, else linear)")
    e.add_argument("--adaptive-keys", type=argtypes.positive, metavar="CM",
                   help="place the keys where the latent needs them instead of every stride frames: where it strays "
                        "further than this (as an estimated joint displacement) from the line between its keys, "
                        "at most 4 strides apart (a mask of one bit per frame)")
    e.add_argument("--refine-keys", type=argtypes.count, default=0, metavar="STEPS",
                   help="optimise the stored keys against the exported decompressor for this many passes over the "
                        "database (default 0)")
    e.add_argument("--refine-lr", type=argtypes.positive, default=0.2,
                   help="the refinement's learning rate, in steps of each dimension's grid (default 0.2)")
    e.add_argument("--max-error", type=argtypes.positive, metavar="CM",
                   help="store corrections of the poses of the frames whose worst joint is further than this from "
                        "the data (int8 differences, about 346 bytes a frame), so that no frame is (default: none)")
    e.add_argument("--refine-tail", type=argtypes.positive, default=2.0, metavar="CM",
                   help="the refinement also lowers each frame's worst joint error above this (default 2 cm)")
    e.set_defaults(func=cmd_export)


def _add_quantise(sub) -> None:
    k = sub.add_parser("quantise", help="int8 post-training quantisation of a model file",
                       description="Quantise a model's float32 decompressor to int8, calibrating on its database "
                                   "(x, z), and a float32 stepper (on x, z) and projector (on x with the training "
                                   "queries' noise) likewise.")
    k.add_argument("model")
    k.add_argument("out")
    k.add_argument("--calibration", type=argtypes.percentile, default=99.99,
                   help="activation scale: this percentile of |input| (default 99.99)")
    k.add_argument("--all-int8", action="store_true", help=ALL_INT8_HELP)
    k.set_defaults(func=cmd_quantise)


def _add_evaluate(sub) -> None:
    v = sub.add_parser("evaluate", help="error and bytes of a model against its raw database",
                       description="Decompress every frame, run FK and compare with the raw database.")
    v.add_argument("model")
    v.add_argument("raw")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.add_argument("--figure", help="also write a PNG of original vs reconstructed skeletons")
    v.add_argument("--joints-figure", help="also write a bar plot (PNG) of each joint's position and rotation error")
    v.add_argument("--worst", type=argtypes.count, default=0,
                   help="list the N worst frames (clip, frame, joint, error) and each clip's max and p99.9 (default 0)")
    v.add_argument("--sliding", action="store_true",
                   help="also measure foot sliding: the toes' speed (cm/s) while the data says they are in contact")
    v.set_defaults(func=cmd_evaluate)


def _add_evaluate_full(sub) -> None:
    from .evaluate_full import JSON_HELP
    v = sub.add_parser("evaluate-full", help="stepper rollout error and projector accuracy of a model",
                       description="Roll the stepper from every K-th frame and project noisy database queries; "
                                   "decompress and compare with the raw database.", epilog=JSON_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    v.add_argument("model", help="model.lmm with a decompressor, a stepper and a projector")
    v.add_argument("raw", help="raw.lmm (x, y) of the same database")
    v.add_argument("--every", type=argtypes.positive_int, default=30,
                   help="start a rollout / a query at every K-th frame (default 30)")
    v.add_argument("--json", action="store_true", help="print one JSON object (keys below)")
    v.set_defaults(func=cmd_evaluate_full)


def _add_plot(sub) -> None:
    p = sub.add_parser("plot", help="loss-curve PNG of a fit", description="Plot a fit's loss.csv.")
    p.add_argument("fit", help="fit folder or loss.csv")
    p.add_argument("--out", help="PNG path (default next to loss.csv)")
    p.set_defaults(func=cmd_plot)


def add_verbs(sub) -> None:
    _add_database(sub)
    _add_fit(sub)
    _add_fit_extra(sub, "fit-stepper")
    _add_fit_extra(sub, "fit-projector")
    _add_finetune(sub)
    _add_finetune_keys(sub)
    _add_export(sub)
    _add_quantise(sub)
    _add_evaluate(sub)
    _add_evaluate_full(sub)
    _add_plot(sub)
    from . import ratedist, study
    study.add_verb(sub)
    ratedist.add_verb(sub)
