"""The command line itself: --help shows every default, --version, and a missing dependency is one
line and exit status 2 (README, "Installing the trainer")."""
import argparse
import math
import os
import re
import subprocess
import sys

import pytest

from conftest import REPO
from lmm_train import cli, lmmfile

NUMBER = re.compile(r"[-+]?(?:\d[\d,]*\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _parsers(parser):
    """The command's parser and every verb's under it (nested ones too)."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            seen = set()
            for sub in action.choices.values():
                if id(sub) not in seen:   # an alias is the same parser
                    seen.add(id(sub))
                    yield from _parsers(sub)


def _has_default(action) -> bool:
    """Whether --help must show ACTION's default: any but None or suppressed, except a flag's own off state."""
    if action.help is argparse.SUPPRESS or action.default is None or action.default is argparse.SUPPRESS:
        return False
    if isinstance(action, argparse._StoreTrueAction):
        return action.default is not False
    if isinstance(action, argparse._StoreFalseAction):
        return action.default is not True
    return True


def _shows(text: str, default) -> bool:
    """TEXT (an option's help as --help prints it) says "default" and holds the value."""
    if "default" not in text:
        return False
    if isinstance(default, bool):
        return str(default) in text
    if isinstance(default, (int, float)):
        numbers = []
        for token in NUMBER.findall(text):
            for part in [token.replace(",", "")] + token.split(","):
                try:
                    numbers.append(float(part))
                except ValueError:
                    pass
        return any(math.isclose(v, default, rel_tol=1e-9) for v in numbers)
    if isinstance(default, (list, tuple)):
        return str(default) in text or ",".join(map(str, default)) in text
    return str(default) in text


def hidden_defaults(parser) -> list:
    """'VERB --OPTION (default D)' for every option of PARSER and its verbs whose --help hides its default."""
    out = []
    for p in _parsers(parser):
        formatter = p._get_formatter()
        for action in p._actions:
            if _has_default(action):
                text = formatter._expand_help(action) if action.help else ""
                if not _shows(text, action.default):
                    option = "/".join(action.option_strings) or action.dest
                    out.append(f"{p.prog} {option} (default {action.default!r})")
    return out


def test_help_shows_every_default():
    missing = hidden_defaults(cli.build_parser())
    assert not missing, "options whose --help does not show their default:\n  " + "\n  ".join(missing)


def test_the_default_check_catches_a_hidden_default():
    p = argparse.ArgumentParser(prog="t")
    sub = p.add_subparsers()
    v = sub.add_parser("verb")
    v.add_argument("--shown", type=float, default=1e-3, help="a rate (default 1e-3)")
    v.add_argument("--by-formatter", default="xy", help="a choice (default %(default)s)")
    v.add_argument("--flag", action="store_true", help="a flag, off unless given")
    v.add_argument("--undocumented", type=int, default=5)
    v.add_argument("--wrong", type=int, default=5, help="a count (default 6)")
    v.add_argument("--unsaid", default="full", help="full or xy")
    v.add_argument("--on", action="store_true", default=True, help="a flag that is on")
    assert hidden_defaults(p) == ["t verb --undocumented (default 5)", "t verb --wrong (default 5)",
                                  "t verb --unsaid (default 'full')", "t verb --on (default True)"]
    d = argparse.ArgumentParser(prog="d", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d.add_argument("--n", type=int, default=3, help="a count")
    d.add_argument("--bare", type=int, default=3)   # no help: nothing prints its default
    assert hidden_defaults(d) == ["d --bare (default 3)"]


def _run(*argv, prelude="", cwd=None):
    env = {**os.environ, "PYTHONPATH": str(REPO / "train"), "OPENBLAS_NUM_THREADS": "1"}
    code = prelude + "\nimport runpy\nrunpy.run_module('lmm_train', run_name='__main__', alter_sys=True)\n"
    return subprocess.run([sys.executable, "-c", code, *map(str, argv)], capture_output=True, text=True, env=env,
                          cwd=cwd)


def test_version():
    r = _run("--version")
    version = (REPO / "VERSION").read_text().strip()
    assert r.returncode == 0, r.stderr
    assert r.stdout == (f"lmm_train {version} (writes .lmm format version {lmmfile.FORMAT_VERSION}; "
                        f"{lmmfile.KEYS_FORMAT_VERSION} with latent keys or pose corrections)\n")
    import lmm_train
    assert lmm_train.__version__ == version


def test_the_version_has_one_source():
    """VERSION holds it; the package metadata and the trainer read it (setup.py, resources.py)."""
    version = (REPO / "VERSION").read_text().strip()
    for path in ("train/pyproject.toml", "train/setup.py", "train/lmm_train/__init__.py",
                 "train/lmm_train/resources.py"):
        assert version not in (REPO / path).read_text(), f"{path} holds a copy of the version {version}"


def _refusing(module: str) -> str:
    """A prelude that makes MODULE (and its submodules) impossible to import, as if not installed."""
    return f"""
import sys
class Refuse:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r} or name.startswith({module + '.'!r}):
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, Refuse())
"""


@pytest.mark.parametrize("module,package", [("numpy", "python3-numpy"), ("torch", "python3-torch"),
                                            ("flatbuffers", "python3-flatbuffers")])
def test_a_missing_dependency_is_one_line(tmp_path, module, package):
    for argv in (["random-model", tmp_path / "m.lmm", "--joints", "5", "--z", "4", "--hidden", "8"], ["--help"]):
        r = _run(*argv, prelude=_refusing(module), cwd=tmp_path)
        assert r.returncode == 2, (r.returncode, r.stderr)
        assert r.stderr == (f"lmm_train: error: the Python module '{module}' is missing: install Debian's "
                            f"{package} (or ./run setup)\n"), r.stderr
        assert r.stdout == ""
    assert not (tmp_path / "m.lmm").exists()


def test_a_missing_module_met_late_is_one_line(tmp_path):
    """matplotlib, imported only when a verb draws: the same line once the verb gets there."""
    loss = tmp_path / "loss.csv"
    loss.write_text("iteration,seconds,lr,total\n1,0.1,0.001,1.5\n2,0.2,0.001,1.4\n")
    r = _run("plot", loss, prelude=_refusing("matplotlib"), cwd=tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr == ("lmm_train: error: the Python module 'matplotlib' is missing: install Debian's "
                        "python3-matplotlib (or ./run setup)\n"), r.stderr
