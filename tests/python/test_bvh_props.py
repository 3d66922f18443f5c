"""Property tests of the BVH reader (bvh.load) with Hypothesis.

(a) A random valid file (any tree shape, any channel order, position channels on any joint, a
joint without a CHANNELS line, names that look like keywords, such as MOTION_x, tabs or spaces,
CRLF, a byte-order mark) reads back as written.
(b) The same file with one defect (a token dropped, duplicated or inserted, two lines swapped, a
line deleted, a number made "nan" or "1e400", the file truncated) is a BVHError that names the
file (and, where it names a line, a line of the file), or reads back exactly as the file without
the defect: never another exception, never other data.

The files come from the small writer below, not from the project's one BVH writer (the C++ `lmm
decompress`, tested in test_bvh_writer.py), so that the test controls every token.

How values are compared. Names, parents, offsets, End Site offsets, channels, frame time and
positions: exactly (repr prints a float that float() reads back bit for bit). Rotations: the
reader returns quaternions; each must have unit length (1e-12) and lie in the previous frame's
hemisphere (the reader unrolls them), and its rotation matrix must equal, to 1e-12, the product of
the written Euler angles' axis matrices in the file's channel order (R = R1 R2 R3, degrees),
both matrices built here with numpy, not with lmm_train.quat."""
import math
import re
import string
from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lmm_train import bvh

SETTINGS = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])

NAME_CHARS = string.ascii_letters + string.digits + "_-:.|éßЖ"
# Joint names a careless reader could take for something else.
TRICKY_NAMES = ["MOTION", "MOTION_x", "xMOTION", "HIERARCHY", "ROOT", "JOINT", "End", "Site", "OFFSET", "CHANNELS",
                "Frames:", "Frame", "Time:", "Xrotation", "Yposition", "nan", "1e400", "12", "-3.5"]
GARBAGE = ["{", "}", "HIERARCHY", "ROOT", "JOINT", "End", "Site", "OFFSET", "CHANNELS", "MOTION", "Frames:", "Frame",
           "Time:", "Xrotation", "Zposition", "0", "3", "1.5", "-2e3", "nan", "#"]


@dataclass(frozen=True)
class Skeleton:
    names: tuple
    parents: tuple
    offsets: tuple          # [J] (x, y, z)
    channels: tuple         # [J] channel names in file order
    no_channels_line: tuple  # [J] a joint without channels written without a CHANNELS line
    end_sites: tuple        # ((joint, (x, y, z)), ...), one for every leaf
    frame_time: float
    values: tuple           # [frames] rows of every channel's value


@dataclass(frozen=True)
class Style:
    indent: str
    sep: str
    newline: str
    inline_braces: bool     # "JOINT A {" on one line
    bom: bool
    final_newline: bool


names = st.one_of(st.sampled_from(TRICKY_NAMES), st.text(NAME_CHARS, min_size=1, max_size=8))
# Small values often: a value that is also a valid frame time is how a misread header goes unseen.
finite = st.one_of(st.floats(-2.0, 2.0), st.floats(allow_nan=False, allow_infinity=False))
angle = st.floats(-720.0, 720.0, allow_nan=False)  # degrees
frame_time = st.one_of(st.sampled_from([1.0 / bvh.MAX_FPS, 1.0 / bvh.MIN_FPS, 1.0 / 30]),
                       st.floats(1.0 / bvh.MAX_FPS, 1.0 / bvh.MIN_FPS))
styles = st.builds(Style, indent=st.sampled_from(["\t", "  ", ""]), sep=st.sampled_from([" ", "\t", "   "]),
                   newline=st.sampled_from(["\n", "\r\n"]), inline_braces=st.booleans(), bom=st.booleans(),
                   final_newline=st.booleans())


@st.composite
def skeletons(draw, max_joints: int = 7, max_frames: int = 4) -> Skeleton:
    J = draw(st.integers(1, max_joints))
    joint_names = draw(st.lists(names, min_size=J, max_size=J, unique=True))
    parents = [-1]
    for j in range(1, J):  # in the file's (depth-first) order: a child of the last joint or of one above it
        chain = [j - 1]
        while parents[chain[-1]] >= 0:
            chain.append(parents[chain[-1]])
        parents.append(draw(st.sampled_from(chain)))
    offsets = [draw(st.tuples(finite, finite, finite)) for _ in range(J)]
    channels, no_line = [], []
    for j in range(J):
        chans = [a + "position" for a in draw(st.lists(st.sampled_from("XYZ"), unique=True, max_size=3))]
        if draw(st.booleans()):
            chans += [a + "rotation" for a in "XYZ"]
        chans = list(draw(st.permutations(chans)))
        channels.append(chans)
        no_line.append(not chans and draw(st.booleans()))
    if not any(channels):  # a file with no channels at all is refused (tested below)
        channels[0], no_line[0] = ["Zrotation", "Xrotation", "Yrotation"], False
    leaves = [j for j in range(J) if j not in parents]
    end_sites = tuple((j, draw(st.tuples(finite, finite, finite))) for j in leaves)
    flat = [c for chans in channels for c in chans]
    frames = draw(st.integers(1, max_frames))
    values = tuple(tuple(draw(angle if c.endswith("rotation") else finite) for c in flat) for _ in range(frames))
    return Skeleton(tuple(joint_names), tuple(parents), tuple(offsets), tuple(map(tuple, channels)), tuple(no_line),
                    end_sites, draw(frame_time), values)


# -- the writer: lines of (role, text) tokens -----------------------------------------------------

def lines_of(sk: Skeleton, style: Style) -> list:
    """[(depth, [(role, text), ...]), ...]; roles: kw, brace, name, num (a float), int, chan."""
    out = [(0, [("kw", "HIERARCHY")])]
    children = {j: [k for k in range(len(sk.names)) if sk.parents[k] == j] for j in range(len(sk.names))}
    end_sites = dict(sk.end_sites)

    def block(depth, head, body):
        if style.inline_braces:
            out.append((depth, head + [("brace", "{")]))
        else:
            out.extend([(depth, head), (depth, [("brace", "{")])])
        body(depth + 1)
        out.append((depth, [("brace", "}")]))

    def offset(v):
        return [("kw", "OFFSET")] + [("num", repr(x)) for x in v]

    def joint(j, depth):
        def body(d):
            out.append((d, offset(sk.offsets[j])))
            if not sk.no_channels_line[j]:
                out.append((d, [("kw", "CHANNELS"), ("int", str(len(sk.channels[j])))] +
                            [("chan", c) for c in sk.channels[j]]))
            for k in children[j]:
                joint(k, d)
            if j in end_sites:
                block(d, [("kw", "End"), ("kw", "Site")], lambda dd: out.append((dd, offset(end_sites[j]))))
        block(depth, [("kw", "ROOT" if j == 0 else "JOINT"), ("name", sk.names[j])], body)

    joint(0, 0)
    out += [(0, [("kw", "MOTION")]), (0, [("kw", "Frames:"), ("int", str(len(sk.values)))]),
            (0, [("kw", "Frame"), ("kw", "Time:"), ("num", repr(sk.frame_time))])]
    out += [(0, [("num", repr(v)) for v in row]) for row in sk.values]
    return out


def render(lines: list, style: Style) -> str:
    text = style.newline.join(style.indent * depth + style.sep.join(t for _, t in toks) for depth, toks in lines)
    return ("\ufeff" if style.bom else "") + text + (style.newline if style.final_newline else "")


def write(path, text: str) -> None:
    path.write_bytes(text.encode("utf-8"))


# -- what the file says, computed here ----------------------------------------------------------

def _axis_matrix(axis: str, degrees: float) -> np.ndarray:
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def assert_reads_as(b: bvh.BVH, sk: Skeleton, frames: int | None = None) -> None:
    J, F = len(sk.names), len(sk.values) if frames is None else frames
    assert b.names == list(sk.names)
    assert b.parents.tolist() == list(sk.parents)
    assert np.array_equal(b.offsets, np.array(sk.offsets, dtype=np.float64).reshape(J, 3))
    assert b.channels == [list(c) for c in sk.channels]
    assert b.frame_time == sk.frame_time
    assert sorted(b.end_sites) == sorted(j for j, _ in sk.end_sites)
    for j, v in sk.end_sites:
        assert np.array_equal(b.end_sites[j], np.array(v))
    assert b.positions.shape == (F, J, 3) and b.rotations.shape == (F, J, 4)
    norms = np.linalg.norm(b.rotations, axis=-1)
    assert np.all(np.abs(norms - 1.0) <= 1e-12)
    assert np.all(np.sum(b.rotations[1:] * b.rotations[:-1], axis=-1) >= 0.0)  # unrolled
    for f in range(F):
        col = 0
        for j in range(J):
            pos, rot = list(sk.offsets[j]), np.eye(3)
            for c in sk.channels[j]:
                v = sk.values[f][col]
                col += 1
                if c.endswith("position"):
                    pos["XYZ".index(c[0])] = v
                else:
                    rot = rot @ _axis_matrix(c[0], v)
            assert np.array_equal(b.positions[f, j], np.array(pos)), (f, j)
            np.testing.assert_allclose(_quat_matrix(b.rotations[f, j]), rot, rtol=0, atol=1e-12, err_msg=f"{f} {j}")


def assert_same(b: bvh.BVH, a: bvh.BVH) -> None:
    assert (b.names, b.parents.tolist(), b.channels, b.frame_time) == (a.names, a.parents.tolist(), a.channels,
                                                                       a.frame_time)
    assert np.array_equal(b.offsets, a.offsets) and sorted(b.end_sites) == sorted(a.end_sites)
    assert all(np.array_equal(b.end_sites[j], a.end_sites[j]) for j in a.end_sites)
    assert np.array_equal(b.positions, a.positions) and np.array_equal(b.rotations, a.rotations)


# Fixed files for the examples and the regressions.
STYLE = Style("\t", " ", "\n", False, False, True)
ONE_JOINT = Skeleton(("Hips",), (-1,), ((0.0, 90.0, 0.0),), (("Xposition", "Zrotation", "Xrotation", "Yrotation"),),
                     (False,), ((0, (0.0, 10.0, 0.0)),), 0.0333, ((1.0, 0.5, 0.25, 0.125), (2.0, 0.5, 0.25, 0.125)))
TWO_JOINTS = Skeleton(("Hips", "Leg"), (-1, 0), ((0.0, 90.0, 0.0), (0.0, -40.0, 0.0)),
                      (("Yposition",), ()), (False, True), ((1, (0.0, -5.0, 0.0)),), 0.0333, ((1.0,), (2.0,)))


@pytest.fixture(scope="module")
def path(tmp_path_factory):
    return tmp_path_factory.mktemp("props") / "p.bvh"


# -- (a) valid files ------------------------------------------------------------------------------

@settings(max_examples=150, **SETTINGS)
@given(sk=skeletons(), style=styles, max_frames=st.one_of(st.none(), st.integers(1, 5)))
@example(sk=TWO_JOINTS, style=replace(STYLE, sep="\t"), max_frames=None)  # "Frame<TAB>Time:" was "no Frame Time"
def test_a_valid_file_reads_back_as_written(path, sk, style, max_frames):
    write(path, render(lines_of(sk, style), style))
    b = bvh.load(path, max_frames=max_frames)
    assert_reads_as(b, sk, frames=min(len(sk.values), max_frames or len(sk.values)))


def test_a_file_without_channels_is_refused(path):
    sk = Skeleton(("A",), (-1,), ((0.0, 1.0, 2.0),), ((),), (False,), ((0, (0.0, 0.0, 1.0)),), 0.1, ((),))
    write(path, render(lines_of(sk, STYLE), STYLE))
    with pytest.raises(bvh.BVHError, match="declares no channels"):
        bvh.load(path)


# -- (b) files with one defect ----------------------------------------------------------------

def _kind(toks: list) -> str:
    role, text = toks[0]
    return text if role in ("kw", "brace") else role


@st.composite
def defects(draw, kind: str):
    """(skeleton, style, the defective text, the text without it)."""
    sk, style = draw(skeletons(max_joints=5, max_frames=3)), draw(styles)
    if kind == "swap":
        # Every joint with its CHANNELS line: a "CHANNELS 0" line swapped with a '}' into a joint without
        # one makes another valid tree. With one OFFSET and one CHANNELS line in every block, a line moved
        # to another block is a second one there.
        sk = replace(sk, no_channels_line=(False,) * len(sk.names))
    lines = lines_of(sk, style)
    good = render(lines, style)
    tokens = [(i, k) for i, (_, toks) in enumerate(lines) for k in range(len(toks))]
    lines = [(d, list(t)) for d, t in lines]
    if kind == "truncate":
        return sk, style, good[:draw(st.integers(0, len(good) - 1))], good
    if kind == "drop":
        i, k = draw(st.sampled_from(tokens))
        del lines[i][1][k]
    elif kind == "duplicate":
        i, k = draw(st.sampled_from(tokens))
        lines[i][1].insert(k, lines[i][1][k])
    elif kind == "insert":
        garbage = ("garbage", draw(st.one_of(st.sampled_from(GARBAGE), st.text(NAME_CHARS, min_size=1, max_size=4))))
        if draw(st.booleans()):  # a line of its own
            lines.insert(draw(st.integers(0, len(lines))), (0, [garbage]))
        else:
            i = draw(st.integers(0, len(lines) - 1))
            lines[i][1].insert(draw(st.integers(0, len(lines[i][1]))), garbage)
    elif kind == "nonfinite":
        i, k = draw(st.sampled_from([(i, k) for i, k in tokens if lines[i][1][k][0] in ("num", "int")]))
        lines[i][1][k] = ("num", draw(st.sampled_from(["nan", "NaN", "1e400", "-1e400", "inf"])))
    elif kind == "delete":
        del lines[draw(st.integers(0, len(lines) - 1))]
    elif kind == "swap":
        # Lines of different kinds: two motion lines, or two OFFSET lines, exchanged make another valid
        # file, which no reader can tell from the original.
        pairs = [(i, j) for i in range(len(lines)) for j in range(i + 1, len(lines))
                 if _kind(lines[i][1]) != _kind(lines[j][1])]
        i, j = draw(st.sampled_from(pairs))
        lines[i], lines[j] = lines[j], lines[i]
    return sk, style, render(lines, style), good


def _truncated_last_value(sk: Skeleton, bad: str, good: str):
    """The skeleton that a file cut inside its last number says, when what is left of that number
    is still one (a file need not end with a newline, so nothing tells it from such a file); else None."""
    if not good.startswith(bad):
        return None
    end = len(good.rstrip())
    last = repr(sk.values[-1][-1])
    start = end - len(last)
    if not start < len(bad) < end:
        return None
    try:
        v = float(last[:len(bad) - start])
    except ValueError:
        return None
    rows = sk.values[:-1] + (sk.values[-1][:-1] + (v,),)
    return replace(sk, values=rows)


def check_defect(path, sk: Skeleton, bad: str, good: str) -> None:
    write(path, good)
    original = bvh.load(path)
    assert_reads_as(original, sk)
    write(path, bad)
    try:
        b = bvh.load(path)
    except bvh.BVHError as e:
        msg = str(e)
        assert msg.startswith(f"{path}: "), msg
        m = re.match(rf"{re.escape(str(path))}: line (\d+):", msg)
        if m:  # a line of the file (lines end at LF, CRLF or CR)
            assert 1 <= int(m.group(1)) <= len(bad.replace("\r\n", "\n").replace("\r", "\n").split("\n")), msg
        return
    try:
        assert_same(b, original)
    except AssertionError:
        cut = _truncated_last_value(sk, bad, good)
        if cut is None:
            raise
        assert_reads_as(b, cut)


def _text(sk: Skeleton, edit) -> str:
    lines = [(d, list(t)) for d, t in lines_of(sk, STYLE)]
    edit(lines)
    return render(lines, STYLE)


def _line(lines, text):
    return next(i for i, (_, toks) in enumerate(lines) if " ".join(t for _, t in toks) == text)


# Regression examples: files that the reader before this test read without an error (as other data, or
# taking one of two OFFSETs, or ignoring a line).
REGRESSIONS = {
    # 'Frame Time:' without its value: the first motion value (1.0) was taken for the frame time.
    "frame time value dropped": (ONE_JOINT, lambda ls: ls[_line(ls, "Frame Time: 0.0333")][1].pop()),
    # A motion line after the last frame was ignored (a wrong 'Frames:' count).
    "a line past the frames": (ONE_JOINT, lambda ls: ls.append((0, [("num", "7")]))),
    # An End Site without an OFFSET was dropped.
    "End Site offset deleted": (ONE_JOINT, lambda ls: ls.pop(_line(ls, "OFFSET 0.0 10.0 0.0"))),
    # Two OFFSETs in one joint: the last one was taken.
    "second OFFSET": (ONE_JOINT, lambda ls: ls.insert(_line(ls, "OFFSET 0.0 90.0 0.0"), (1, [
        ("kw", "OFFSET"), ("num", "1"), ("num", "2"), ("num", "3")]))),
    # A JOINT line without its block: the joint was dropped (the next JOINT replaced it).
    "a JOINT without a block": (TWO_JOINTS, lambda ls: ls.insert(_line(ls, "JOINT Leg"), (1, [
        ("kw", "JOINT"), ("name", "Lost")]))),
}


@pytest.mark.parametrize("name", list(REGRESSIONS))
def test_regressions_are_errors_naming_the_file(path, name):
    sk, edit = REGRESSIONS[name]
    write(path, _text(sk, edit))
    with pytest.raises(bvh.BVHError) as e:
        bvh.load(path)
    assert str(e.value).startswith(f"{path}: "), str(e.value)


@pytest.mark.parametrize("kind", ["drop", "duplicate", "insert", "nonfinite", "delete", "swap", "truncate"])
@settings(max_examples=60, **SETTINGS)
@given(data=st.data())
def test_a_defect_is_an_error_naming_the_file_or_changes_nothing(path, kind, data):
    sk, _, bad, good = data.draw(defects(kind))
    check_defect(path, sk, bad, good)


@example(cut=-1)                     # only the final newline: the same data
@example(cut=-2)                     # inside the last number: "0.125" read as "0.12", documented above
@given(cut=st.integers(-40, -1))
@settings(max_examples=40, **SETTINGS)
def test_a_file_cut_at_its_end(path, cut):
    good = render(lines_of(ONE_JOINT, STYLE), STYLE)
    check_defect(path, ONE_JOINT, good[:cut], good)
