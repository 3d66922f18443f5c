"""Reading and writing .lmm model files (schemas/lmm.fbs): the one contract with the runtime.

Large vectors are written 64-byte aligned; files are size-prefixed (so truncation is detected
exactly) and written to a temporary file that is renamed into place, so a crash never leaves a
half-written model behind.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import flatbuffers
import numpy as np

from . import arith, fbs

FORMAT_VERSION = 1
KEYS_FORMAT_VERSION = 2  # files with latents at key frames (Database.z_keys) or pose corrections
IDENTIFIER = b"LMM1"
ALIGN = 64

DTYPES = {"f32": 0, "f16": 1, "i8": 2, "i4": 3}
DTYPE_NAMES = {v: k for k, v in DTYPES.items()}
ACTIVATIONS = {"none": 0, "relu": 1, "elu": 2}
ACTIVATION_NAMES = {v: k for k, v in ACTIVATIONS.items()}
ROLES = {"compressor": 0, "decompressor": 1, "stepper": 2, "projector": 3}
ROLE_NAMES = {v: k for k, v in ROLES.items()}
SCALE_AXES = {"row": 0, "col": 1}


@dataclass
class Tensor:
    """A row-major matrix. For quantised dtypes `data` holds the integers (int8, or int4 values
    in [arith.INT4_MIN, arith.INT4_MAX] that are packed on write) and value = offset + scale * q."""
    data: np.ndarray
    dtype: str = "f32"
    scales: Optional[np.ndarray] = None
    offsets: Optional[np.ndarray] = None
    scale_axis: str = "row"

    @property
    def rows(self) -> int:
        return int(self.data.shape[0])

    @property
    def cols(self) -> int:
        return int(self.data.shape[1])

    def dequantised(self) -> np.ndarray:
        if self.dtype == "f32":
            return self.data.astype(np.float32)
        if self.dtype == "f16":
            return self.data.astype(np.float16).astype(np.float32)
        return arith.dequantise(self.data, self.scales, self.offsets, self.scale_axis)

    def stored_bytes(self) -> int:
        per = {"f32": 4.0, "f16": 2.0, "i8": 1.0}
        if self.dtype == "i4":
            values = self.rows * ((self.cols + 1) // 2)
        else:
            values = int(self.rows * self.cols * per[self.dtype])
        extra = 0 if self.scales is None else self.scales.size * 4
        extra += 0 if self.offsets is None else self.offsets.size * 4
        return values + extra


@dataclass
class ActivationQuant:
    scale: float
    qmin: int
    qmax: int
    calibration: str = ""


@dataclass
class Dense:
    weight: Tensor            # [outputs, inputs]
    bias: np.ndarray          # [outputs]
    activation: str = "none"
    input_quant: Optional[ActivationQuant] = None

    @property
    def inputs(self) -> int:
        return self.weight.cols

    @property
    def outputs(self) -> int:
        return self.weight.rows


@dataclass
class Network:
    role: str
    layers: list
    input_mean: np.ndarray
    input_std: np.ndarray
    output_mean: np.ndarray
    output_std: np.ndarray

    @property
    def inputs(self) -> int:
        return self.layers[0].inputs

    @property
    def outputs(self) -> int:
        return self.layers[-1].outputs

    def parameter_bytes(self) -> int:
        n = sum(l.weight.stored_bytes() + l.bias.size * 4 for l in self.layers)
        return n + 4 * (self.input_mean.size + self.input_std.size + self.output_mean.size + self.output_std.size)


@dataclass
class Skeleton:
    names: list
    parents: np.ndarray       # int, parents[0] = -1
    offsets: np.ndarray       # [J, 3] metres
    fps: float
    source_fps: float = 0.0
    hips: int = -1
    left_foot: int = -1
    right_foot: int = -1
    left_toe: int = -1
    right_toe: int = -1


@dataclass
class Layout:
    size: int
    segments: list = field(default_factory=list)   # (name, offset, size)

    def segment(self, name: str) -> slice:
        for n, o, s in self.segments:
            if n == name:
                return slice(o, o + s)
        raise KeyError(name)

    def has(self, name: str) -> bool:
        return any(n == name for n, _, _ in self.segments)


@dataclass
class Database:
    frames: int
    clips: list = field(default_factory=list)      # (name, start, end)
    x: Optional[Tensor] = None
    z: Optional[Tensor] = None
    y: Optional[Tensor] = None
    z_keys: Optional[object] = None               # keys.LatentKeys, instead of z
    y_corrections: Optional[object] = None        # corrections.Corrections


@dataclass
class ModelFile:
    skeleton: Skeleton
    x_layout: Layout
    y_layout: Layout
    z_size: int = 0
    networks: list = field(default_factory=list)
    database: Optional[Database] = None
    producer: str = "lmm_train"
    metadata: dict = field(default_factory=dict)
    format_version: int = FORMAT_VERSION

    def network(self, role: str) -> Optional[Network]:
        for n in self.networks:
            if n.role == role:
                return n
        return None


# ---------------------------------------------------------------------------------------------
# writing

def _aligned_vector(b: flatbuffers.Builder, array: np.ndarray, dtype: str) -> int:
    a = np.ascontiguousarray(np.asarray(array).reshape(-1), dtype=np.dtype(dtype).newbyteorder("<"))
    b.StartVector(a.itemsize, a.size, ALIGN)
    n = a.nbytes
    b.head = b.Head() - n
    b.Bytes[b.Head():b.Head() + n] = a.tobytes()
    b.vectorNumElems = a.size
    return b.EndVector()


def _pack_int4(q: np.ndarray) -> np.ndarray:
    q = q.astype(np.int16)
    if q.min(initial=0) < arith.INT4_MIN or q.max(initial=0) > arith.INT4_MAX:
        raise ValueError(f"int4 values must be in [{arith.INT4_MIN}, {arith.INT4_MAX}]")
    rows, cols = q.shape
    padded = np.zeros((rows, cols + (cols & 1)), np.int16)
    padded[:, :cols] = q
    nib = (padded & 0xF).astype(np.uint8)
    return (nib[:, 0::2] | (nib[:, 1::2] << 4)).astype(np.uint8).view(np.int8)


def _tensor(b: flatbuffers.Builder, t: Tensor) -> int:
    T = fbs.module("Tensor")
    data = np.asarray(t.data)
    if data.ndim != 2:
        raise ValueError("tensors are 2-D")
    values = None
    if t.dtype == "f32":
        values = _aligned_vector(b, data, "f4")
    elif t.dtype == "f16":
        values = _aligned_vector(b, data.astype(np.float16).view(np.uint16), "u2")
    elif t.dtype == "i8":
        values = _aligned_vector(b, data.astype(np.int8), "i1")
    elif t.dtype == "i4":
        values = _aligned_vector(b, _pack_int4(data), "i1")
    else:
        raise ValueError(f"unknown dtype {t.dtype}")
    scales = _aligned_vector(b, t.scales, "f4") if t.scales is not None else None
    offsets = _aligned_vector(b, t.offsets, "f4") if t.offsets is not None else None
    T.Start(b)
    T.AddDtype(b, DTYPES[t.dtype])
    T.AddRows(b, data.shape[0])
    T.AddCols(b, data.shape[1])
    if t.dtype == "f32":
        T.AddF32(b, values)
    elif t.dtype == "f16":
        T.AddF16(b, values)
    else:
        T.AddI8(b, values)
    T.AddScaleAxis(b, SCALE_AXES[t.scale_axis])
    if scales is not None:
        T.AddScales(b, scales)
    if offsets is not None:
        T.AddOffsets(b, offsets)
    return T.End(b)


def _offsets_vector(b: flatbuffers.Builder, offsets: list) -> int:
    b.StartVector(4, len(offsets), 4)
    for o in reversed(offsets):
        b.PrependUOffsetTRelative(o)
    return b.EndVector()


def _layout(b: flatbuffers.Builder, layout: Layout) -> int:
    S = fbs.module("Segment")
    L = fbs.module("Layout")
    segs = []
    for name, offset, size in layout.segments:
        n = b.CreateString(name)
        S.Start(b)
        S.AddName(b, n)
        S.AddOffset(b, offset)
        S.AddSize(b, size)
        segs.append(S.End(b))
    vec = _offsets_vector(b, segs)
    L.Start(b)
    L.AddSize(b, layout.size)
    L.AddSegments(b, vec)
    return L.End(b)


def _skeleton(b: flatbuffers.Builder, s: Skeleton) -> int:
    K = fbs.module("Skeleton")
    names = _offsets_vector(b, [b.CreateString(n) for n in s.names])
    parents = b.CreateNumpyVector(np.asarray(s.parents, dtype="<i2"))
    offsets = _aligned_vector(b, np.asarray(s.offsets, np.float32), "f4")
    K.Start(b)
    K.AddNames(b, names)
    K.AddParents(b, parents)
    K.AddOffsets(b, offsets)
    K.AddFps(b, float(s.fps))
    K.AddSourceFps(b, float(s.source_fps))
    K.AddHips(b, s.hips)
    K.AddLeftFoot(b, s.left_foot)
    K.AddRightFoot(b, s.right_foot)
    K.AddLeftToe(b, s.left_toe)
    K.AddRightToe(b, s.right_toe)
    return K.End(b)


def _network(b: flatbuffers.Builder, net: Network) -> int:
    D = fbs.module("Dense")
    Q = fbs.module("ActivationQuant")
    N = fbs.module("Network")
    layers = []
    for layer in net.layers:
        w = _tensor(b, layer.weight)
        bias = _aligned_vector(b, np.asarray(layer.bias, np.float32), "f4")
        quant = None
        if layer.input_quant is not None:
            cal = b.CreateString(layer.input_quant.calibration)
            Q.Start(b)
            Q.AddScale(b, float(layer.input_quant.scale))
            Q.AddQmin(b, int(layer.input_quant.qmin))
            Q.AddQmax(b, int(layer.input_quant.qmax))
            Q.AddCalibration(b, cal)
            quant = Q.End(b)
        D.Start(b)
        D.AddInputs(b, layer.inputs)
        D.AddOutputs(b, layer.outputs)
        D.AddActivation(b, ACTIVATIONS[layer.activation])
        D.AddWeight(b, w)
        D.AddBias(b, bias)
        if quant is not None:
            D.AddInputQuant(b, quant)
        layers.append(D.End(b))
    lv = _offsets_vector(b, layers)
    vecs = [_aligned_vector(b, np.asarray(v, np.float32), "f4")
            for v in (net.input_mean, net.input_std, net.output_mean, net.output_std)]
    N.Start(b)
    N.AddRole(b, ROLES[net.role])
    N.AddLayers(b, lv)
    N.AddInputMean(b, vecs[0])
    N.AddInputStd(b, vecs[1])
    N.AddOutputMean(b, vecs[2])
    N.AddOutputStd(b, vecs[3])
    return N.End(b)


def _database(b: flatbuffers.Builder, db: Database) -> int:
    C = fbs.module("Clip")
    DB = fbs.module("Database")
    clips = []
    for name, start, end in db.clips:
        n = b.CreateString(name)
        C.Start(b)
        C.AddName(b, n)
        C.AddStart(b, int(start))
        C.AddEnd(b, int(end))
        clips.append(C.End(b))
    cv = _offsets_vector(b, clips)
    tensors = {k: _tensor(b, getattr(db, k)) for k in ("x", "z", "y") if getattr(db, k) is not None}
    z_keys = _latent_keys(b, db.z_keys) if db.z_keys is not None else None
    fixes = _corrections(b, db.y_corrections) if db.y_corrections is not None else None
    DB.Start(b)
    DB.AddFrames(b, int(db.frames))
    DB.AddClips(b, cv)
    if "x" in tensors:
        DB.AddX(b, tensors["x"])
    if "z" in tensors:
        DB.AddZ(b, tensors["z"])
    if "y" in tensors:
        DB.AddY(b, tensors["y"])
    if z_keys is not None:
        DB.AddZKeys(b, z_keys)
    if fixes is not None:
        DB.AddYCorrections(b, fixes)
    return DB.End(b)


def _corrections(b: flatbuffers.Builder, c) -> int:
    C = fbs.module("Corrections")
    vecs = [_aligned_vector(b, c.frames, "u4"), _aligned_vector(b, c.scales, "f4"),
            _aligned_vector(b, c.column_scales, "f4"), _aligned_vector(b, c.values, "i1")]
    C.Start(b)
    C.AddFrames(b, vecs[0])
    C.AddScales(b, vecs[1])
    C.AddColumnScales(b, vecs[2])
    C.AddValues(b, vecs[3])
    return C.End(b)


def _latent_keys(b: flatbuffers.Builder, k) -> int:
    from . import keys
    K = fbs.module("LatentKeys")
    vecs = [_aligned_vector(b, k.bits, "u1"), _aligned_vector(b, k.scales, "f4"),
            _aligned_vector(b, k.offsets, "f4"), _aligned_vector(b, k.data, "u1")]
    mask = _aligned_vector(b, k.mask, "u1") if k.mask is not None else None
    K.Start(b)
    K.AddStride(b, int(k.stride))
    if mask is not None:
        K.AddMask(b, mask)
    K.AddInterpolation(b, keys.INTERPOLATIONS[k.interpolation])
    K.AddBits(b, vecs[0])
    K.AddScales(b, vecs[1])
    K.AddOffsets(b, vecs[2])
    K.AddData(b, vecs[3])
    return K.End(b)


def to_bytes(m: ModelFile) -> bytes:
    M = fbs.module("Model")
    KV = fbs.module("KeyValue")
    size_hint = 1024
    if m.database is not None:
        for t in (m.database.x, m.database.z, m.database.y):
            if t is not None:
                size_hint += t.data.size * 4
    b = flatbuffers.Builder(size_hint)
    db = _database(b, m.database) if m.database is not None else None
    nets = _offsets_vector(b, [_network(b, n) for n in m.networks])
    skel = _skeleton(b, m.skeleton)
    xl = _layout(b, m.x_layout)
    yl = _layout(b, m.y_layout)
    kvs = []
    for k, v in m.metadata.items():
        ks, vs = b.CreateString(str(k)), b.CreateString(str(v))
        KV.Start(b)
        KV.AddKey(b, ks)
        KV.AddValue(b, vs)
        kvs.append(KV.End(b))
    meta = _offsets_vector(b, kvs)
    producer = b.CreateString(m.producer)
    M.Start(b)
    keyed = m.database is not None and (m.database.z_keys is not None or m.database.y_corrections is not None)
    M.AddFormatVersion(b, max(m.format_version, KEYS_FORMAT_VERSION) if keyed else m.format_version)
    M.AddProducer(b, producer)
    M.AddMetadata(b, meta)
    M.AddSkeleton(b, skel)
    M.AddXLayout(b, xl)
    M.AddYLayout(b, yl)
    M.AddZSize(b, m.z_size)
    M.AddNetworks(b, nets)
    if db is not None:
        M.AddDatabase(b, db)
    b.FinishSizePrefixed(M.End(b), IDENTIFIER)
    return bytes(b.Output())


def write(path, m: ModelFile) -> int:
    """Writes atomically (temporary file + rename). Returns the file size."""
    data = to_bytes(m)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a model file is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return len(data)


# ---------------------------------------------------------------------------------------------
# reading (trusted files written by this package; the runtime's loader is the validating one)

def _np(getter, is_none, dtype) -> Optional[np.ndarray]:
    if is_none():
        return None
    return np.array(getter(), dtype=dtype, copy=True)


def _unpack_int4(packed: np.ndarray, rows: int, cols: int) -> np.ndarray:
    p = packed.view(np.uint8).reshape(rows, (cols + 1) // 2)
    lo = (p & 0xF).astype(np.int8)
    hi = (p >> 4).astype(np.int8)
    out = np.empty((rows, ((cols + 1) // 2) * 2), np.int8)
    out[:, 0::2] = lo
    out[:, 1::2] = hi
    out = np.where(out > arith.INT4_MAX, out - 16, out).astype(np.int8)  # sign-extend the nibble
    return out[:, :cols]


def _read_tensor(t) -> Optional[Tensor]:
    if t is None:
        return None
    rows, cols = t.Rows(), t.Cols()
    dtype = DTYPE_NAMES[t.Dtype()]
    if dtype == "f32":
        data = t.F32AsNumpy().astype(np.float32).reshape(rows, cols)
    elif dtype == "f16":
        data = t.F16AsNumpy().view(np.float16).reshape(rows, cols)
    elif dtype == "i8":
        data = t.I8AsNumpy().astype(np.int8).reshape(rows, cols)
    else:
        data = _unpack_int4(np.asarray(t.I8AsNumpy(), np.int8), rows, cols)
    return Tensor(data=data, dtype=dtype,
                  scales=_np(t.ScalesAsNumpy, t.ScalesIsNone, np.float32),
                  offsets=_np(t.OffsetsAsNumpy, t.OffsetsIsNone, np.float32),
                  scale_axis="row" if t.ScaleAxis() == 0 else "col")


def _read_latent_keys(k):
    if k is None:
        return None
    from . import keys
    names = {v: n for n, v in keys.INTERPOLATIONS.items()}
    return keys.LatentKeys(stride=k.Stride(), interpolation=names[k.Interpolation()],
                           bits=_np(k.BitsAsNumpy, k.BitsIsNone, np.uint8),
                           scales=_np(k.ScalesAsNumpy, k.ScalesIsNone, np.float32),
                           offsets=_np(k.OffsetsAsNumpy, k.OffsetsIsNone, np.float32),
                           data=_np(k.DataAsNumpy, k.DataIsNone, np.uint8),
                           mask=_np(k.MaskAsNumpy, k.MaskIsNone, np.uint8))


def _read_corrections(c, cols: int):
    if c is None:
        return None
    from .corrections import Corrections
    frames = _np(c.FramesAsNumpy, c.FramesIsNone, np.uint32)
    frames = np.zeros(0, np.uint32) if frames is None else frames
    values = _np(c.ValuesAsNumpy, c.ValuesIsNone, np.int8)
    return Corrections(frames=frames, scales=_np(c.ScalesAsNumpy, c.ScalesIsNone, np.float32),
                       column_scales=_np(c.ColumnScalesAsNumpy, c.ColumnScalesIsNone, np.float32),
                       values=(np.zeros(0, np.int8) if values is None else values).reshape(len(frames), cols))


def _read_layout(l) -> Layout:
    segs = []
    for i in range(l.SegmentsLength()):
        s = l.Segments(i)
        segs.append((s.Name().decode(), s.Offset(), s.Size()))
    return Layout(size=l.Size(), segments=segs)


def from_bytes(data: bytes) -> ModelFile:
    M = fbs.module("Model")
    if len(data) < 12 or data[8:12] != IDENTIFIER:
        raise ValueError("not an lmm model")
    m = M.Model.GetRootAs(data, 4)
    s = m.Skeleton()
    skel = Skeleton(
        names=[s.Names(i).decode() for i in range(s.NamesLength())],
        parents=s.ParentsAsNumpy().astype(np.int64),
        offsets=s.OffsetsAsNumpy().astype(np.float32).reshape(-1, 3),
        fps=s.Fps(), source_fps=s.SourceFps(), hips=s.Hips(), left_foot=s.LeftFoot(),
        right_foot=s.RightFoot(), left_toe=s.LeftToe(), right_toe=s.RightToe())
    nets = []
    for i in range(m.NetworksLength()):
        n = m.Networks(i)
        layers = []
        for j in range(n.LayersLength()):
            d = n.Layers(j)
            q = d.InputQuant()
            quant = None if q is None else ActivationQuant(q.Scale(), q.Qmin(), q.Qmax(),
                                                           (q.Calibration() or b"").decode())
            layers.append(Dense(weight=_read_tensor(d.Weight()), bias=d.BiasAsNumpy().astype(np.float32),
                                activation=ACTIVATION_NAMES[d.Activation()], input_quant=quant))
        nets.append(Network(role=ROLE_NAMES[n.Role()], layers=layers,
                            input_mean=n.InputMeanAsNumpy().astype(np.float32),
                            input_std=n.InputStdAsNumpy().astype(np.float32),
                            output_mean=n.OutputMeanAsNumpy().astype(np.float32),
                            output_std=n.OutputStdAsNumpy().astype(np.float32)))
    db = None
    d = m.Database()
    if d is not None:
        clips = [(d.Clips(i).Name().decode(), d.Clips(i).Start(), d.Clips(i).End()) for i in range(d.ClipsLength())]
        db = Database(frames=d.Frames(), clips=clips, x=_read_tensor(d.X()), z=_read_tensor(d.Z()),
                      y=_read_tensor(d.Y()), z_keys=_read_latent_keys(d.ZKeys()),
                      y_corrections=_read_corrections(d.YCorrections(), m.YLayout().Size()))
    meta = {}
    for i in range(m.MetadataLength()):
        kv = m.Metadata(i)
        meta[kv.Key().decode()] = kv.Value().decode()
    return ModelFile(skeleton=skel, x_layout=_read_layout(m.XLayout()), y_layout=_read_layout(m.YLayout()),
                     z_size=m.ZSize(), networks=nets, database=db,
                     producer=(m.Producer() or b"").decode(), metadata=meta, format_version=m.FormatVersion())


def read(path) -> ModelFile:
    """The model file at `path`; a UserError naming it when it cannot be read or is not one (the
    runtime's loader is the one that validates a file in full: `lmm verify`)."""
    from .errors import UserError
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise UserError(f"{path}: cannot read: {e.strerror}") from None
    try:
        return from_bytes(data)
    except Exception as e:  # the FlatBuffers reader raises anything on a damaged buffer
        raise UserError(f"{path}: not a readable lmm model ({type(e).__name__}: {e})") from None
