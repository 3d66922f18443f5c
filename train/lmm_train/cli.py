"""Command line: python -m lmm_train VERB ... (./run train VERB ...). Every verb has --help."""
from __future__ import annotations

import argparse
import sys


from . import argtypes
from .errors import UserError


def _cmd_random_model(args) -> int:
    from . import lmmfile, testmodel
    from .commands import out_file
    out_file(args.out)
    hidden = tuple(int(h) for h in args.hidden.split(",")) if args.hidden else ()
    m = testmodel.random_model(joints=args.joints, z_size=args.z, hidden=hidden, frames=args.frames,
                               seed=args.seed, with_y=args.with_y)
    n = lmmfile.write(args.out, m)
    print(f"wrote {args.out} ({n} bytes)")
    return 0


def _cmd_golden(args) -> int:
    from . import golden
    names = golden.write_all(args.out)
    print(f"wrote {len(names)} golden cases to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lmm_train", description="learned motion matching trainer")
    sub = p.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True

    r = sub.add_parser("random-model", help="write a model with random weights (for tests)",
                       description="Write a decompressor with random weights of the given sizes.")
    r.add_argument("out", help="output .lmm path")
    r.add_argument("--joints", type=argtypes.positive_int, default=23,
                   help="skeleton joints incl. the simulation bone (default 23)")
    r.add_argument("--z", type=argtypes.positive_int, default=32, help="latent size (default 32)")
    r.add_argument("--hidden", default="512", help="comma-separated hidden widths (default 512)")
    r.add_argument("--frames", type=argtypes.count, default=0, help="random database frames (default none)")
    r.add_argument("--with-y", action="store_true", help="also store random pose vectors y")
    r.add_argument("--seed", type=int, default=0)
    r.set_defaults(func=_cmd_random_model)

    g = sub.add_parser("golden", help="write golden vectors for the C++ tests",
                       description="Write models, inputs and trainer-computed outputs for the C++ tests.")
    g.add_argument("out", help="output directory")
    g.set_defaults(func=_cmd_golden)

    from . import commands
    commands.add_verbs(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as e:
        print(f"lmm_train {args.verb}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
