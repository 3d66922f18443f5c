"""Command line: python -m lmm_train VERB ... (./run train VERB ...). Every verb has --help."""
from __future__ import annotations

import argparse
import importlib.util
import sys


from . import argtypes, resources
from .errors import UserError

# The third-party modules the trainer needs (pyproject.toml's dependencies), and matplotlib for the plots,
# each with the Debian package that has it: a missing one is one line and exit status 2, never a traceback.
REQUIRED = {"numpy": "python3-numpy", "torch": "python3-torch", "flatbuffers": "python3-flatbuffers"}
DEBIAN = {**REQUIRED, "matplotlib": "python3-matplotlib"}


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


def version_line() -> str:
    """--version: the trainer's version and the .lmm format versions it writes."""
    from .lmmfile import FORMAT_VERSION, KEYS_FORMAT_VERSION
    return (f"lmm_train {resources.version()} (writes .lmm format version {FORMAT_VERSION}; "
            f"{KEYS_FORMAT_VERSION} with latent keys or pose corrections)")


class _Version(argparse.Action):
    """--version, its line built only when asked for (it reads lmmfile, which needs numpy)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_line())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lmm_train", description="learned motion matching trainer")
    p.add_argument("--version", action=_Version, help="print the version and the .lmm format version, and exit")
    sub = p.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True

    r = sub.add_parser("random-model", help="write a model with random weights (for tests)",
                       description="Write a decompressor with random weights of the given sizes.")
    r.add_argument("out", help="output .lmm path")
    r.add_argument("--joints", type=argtypes.positive_int, default=23,
                   help="skeleton joints incl. the simulation bone (default 23)")
    r.add_argument("--z", type=argtypes.positive_int, default=32, help="latent size (default 32)")
    r.add_argument("--hidden", default="512", help="comma-separated hidden widths (default 512)")
    r.add_argument("--frames", type=argtypes.count, default=0, help="random database frames (default 0: none)")
    r.add_argument("--with-y", action="store_true", help="also store random pose vectors y")
    r.add_argument("--seed", type=int, default=0, help="seed of the weights and the frames (default 0)")
    r.set_defaults(func=_cmd_random_model)

    g = sub.add_parser("golden", help="write golden vectors for the C++ tests",
                       description="Write models, inputs and trainer-computed outputs for the C++ tests.")
    g.add_argument("out", help="output directory")
    g.set_defaults(func=_cmd_golden)

    from . import commands
    commands.add_verbs(sub)
    return p


def _missing(name: str) -> int:
    how = "./run setup" if not resources.INSTALLED else f"pip install {name}"
    print(f"lmm_train: error: the Python module '{name}' is missing: install Debian's {DEBIAN[name]} (or {how})",
          file=sys.stderr)
    return 2


def _first_missing():
    """The first of REQUIRED that cannot be imported, or None (looked up, not imported: torch takes a second)."""
    for name in REQUIRED:
        try:
            if importlib.util.find_spec(name) is None:
                return name
        except (ImportError, ValueError):
            return name
    return None


def main(argv=None) -> int:
    """The command line (python -m lmm_train, ./run train, the lmm-train console script): its exit status."""
    missing = _first_missing()
    if missing:
        return _missing(missing)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        try:
            return args.func(args)
        except UserError as e:
            print(f"lmm_train {args.verb}: error: {e}", file=sys.stderr)
            return 1
    except ModuleNotFoundError as e:
        top = (e.name or "").partition(".")[0]
        if top in DEBIAN:
            return _missing(top)
        raise
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
