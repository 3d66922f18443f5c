"""Training the Projector: a query feature vector x^ -> (x*, z*), the features and latent of the
database frame nearest to it in the matcher's normalised feature space. As the reference
implementation's train_projector.py: queries are database features plus noise of a random
strength per sample, their targets found by an exact nearest-neighbour search, L1 losses on x
and z (normalised) and on the query's distance to the projection against its distance to the
true nearest frame. The loop, checkpoints, AdamW and the lr schedule are fit.py's."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import fit, layouts
from .database import Database
from .distributed import to_numpy
from .errors import UserError
from .stepper import _Job, x_std, z_std

# Loss weights of the reference implementation (train_projector.py).
WEIGHTS = {"xval": 1.0, "zval": 5.0, "dist": 0.3}


@dataclass
class ProjectorConfig(fit.LoopConfig):
    hidden: list = field(default_factory=lambda: [512, 512, 512, 512])


def noisy_queries(x: np.ndarray, scale: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The training queries of database features x [n, F]: x + scale * u * N(0, 1), u uniform in
    [0, 1] per row (scale: x's per-dimension std). Export calibrates the int8 projector on them."""
    u = rng.uniform(0.0, 1.0, size=(len(x), 1))
    return (x + scale * u * rng.normal(size=x.shape)).astype(np.float32)


def matcher_space(x: np.ndarray) -> tuple:
    """(mean, scale) of the matcher's normalisation of the database features x: (x - mean) / scale."""
    return x.mean(0).astype(np.float32), fit.matcher_scale(x, layouts.feature_layout())


class NearestSearch:
    """Exact nearest neighbours among `points` [N, D] by batched matrix products: squared
    distances ||a||^2 - 2 a.b + ||b||^2 in float32 over `chunk` database rows at a time, then
    every candidate within the float32 rounding bound of its query's minimum re-ranked by its
    exact float64 distance (ties to the lowest index, as numpy's argmin)."""

    def __init__(self, points: np.ndarray, chunk: int = 65536, device=None):
        import torch
        self.torch = torch
        self.points64 = np.ascontiguousarray(points, np.float64)
        self.points = torch.as_tensor(self.points64.astype(np.float32), device=device)
        self.norms = (self.points * self.points).sum(dim=1)
        self.chunk = chunk
        # Each computed ||b||^2 - 2 a.b is off by at most 2 (D + 2) u (||a||^2 + ||b||^2) (D terms,
        # u = eps / 2), the true nearest lies within twice that of the computed minimum: the bound
        # below, 8 (D + 2) eps (||a||^2 + max ||b||^2), has a margin of 4 on it.
        self.eps = 8.0 * (points.shape[1] + 2) * float(np.finfo(np.float32).eps)
        self.max_norm = float(self.norms.max()) if len(points) else 0.0

    def __call__(self, queries: np.ndarray, cells: int = 1 << 24) -> np.ndarray:
        """The index of each query's nearest point, `cells` distances (queries x points) at a time."""
        rows = max(1, cells // max(len(self.points), 1))
        if len(queries) > rows:
            return np.concatenate([self(queries[i:i + rows]) for i in range(0, len(queries), rows)])
        torch = self.torch
        q = torch.as_tensor(np.asarray(queries, np.float32), device=self.points.device)
        qn = (q * q).sum(dim=1)
        # ||b||^2 - 2 a.b as [points, queries] (the fast layout of the product), chunk by chunk;
        # ||a||^2 is the same for every point of a query.
        parts = [torch.addmm(self.norms[s:s + self.chunk, None], self.points[s:s + self.chunk], q.T, alpha=-2.0)
                 for s in range(0, len(self.points), self.chunk)]
        low = torch.stack([d.amin(dim=0) for d in parts]).amin(dim=0)
        limit = low + self.eps * (qn + self.max_norm) + 1e-30
        hits = [torch.nonzero(d <= limit[None, :]) for d in parts]
        cols = np.concatenate([to_numpy(h[:, 0]) + k * self.chunk for k, h in enumerate(hits)])
        rows = np.concatenate([to_numpy(h[:, 1]) for h in hits])
        exact = np.square(np.asarray(queries, np.float64)[rows] - self.points64[cols]).sum(axis=1)
        order = np.lexsort((cols, exact, rows))
        rows, cols = rows[order], cols[order]
        first = np.ones(len(rows), bool)
        first[1:] = rows[1:] != rows[:-1]
        return cols[first].astype(np.int64)


class ProjectorTrainer(_Job):
    name = "projector"
    keys = list(WEIGHTS)

    def __init__(self, db: Database, z: np.ndarray, cfg: ProjectorConfig, out_dir: Path, log=print, place=None):
        from . import nets
        x = db.x.astype(np.float64)
        zz = np.asarray(z, np.float64)
        m_mean, m_scale = matcher_space(db.x)
        self.norm = {
            "x_mean": x.mean(0).astype(np.float32), "x_std": x_std(x),
            "z_mean": zz.mean(0).astype(np.float32), "z_std": z_std(zz),
            "noise": x.std(0).astype(np.float32), "m_mean": m_mean, "m_scale": m_scale,
        }
        self.F = x.shape[1]
        self._setup(db, z, cfg, out_dir, log, lambda: nets.projector(self.F, zz.shape[1], cfg.hidden), place)
        self.search = NearestSearch((db.x - m_mean) / m_scale, device=self.place.device)

    def sample(self) -> np.ndarray:
        """A batch of noisy queries (losses finds their nearest frames: on a rank's share alone)."""
        idx = self.rng.integers(0, self.db.frames, size=self.cfg.batch)
        return noisy_queries(self.db.x[idx], self.norm["noise"], self.rng)

    def project(self, q):
        """(x*, z*) of queries q (a tensor [..., F])."""
        n = self.t_norm
        v = self.net((q - n["x_mean"]) / n["x_std"])
        return v[..., :self.F] * n["x_std"] + n["x_mean"], v[..., self.F:] * n["z_std"] + n["z_mean"]

    def losses(self, q_np: np.ndarray) -> dict:
        torch = self.torch
        n = self.t_norm
        nearest = self.search((q_np - self.norm["m_mean"]) / self.norm["m_scale"])
        q = self.place.tensor(q_np)
        idx = self.place.tensor(nearest)
        Xg, Zg = self.X[idx], self.Z[idx]
        Xt, Zt = self.project(q)

        def dist(a):
            return torch.sqrt(torch.sum(torch.square((a - q) / n["m_scale"]), dim=-1) + 1e-12)
        L = {"xval": fit.l1((Xg - n["x_mean"]) / n["x_std"], (Xt - n["x_mean"]) / n["x_std"]),
             "zval": fit.l1((Zg - n["z_mean"]) / n["z_std"], (Zt - n["z_mean"]) / n["z_std"]),
             "dist": fit.l1(dist(Xg), dist(Xt))}
        L["total"] = sum(WEIGHTS[k] * v for k, v in L.items())
        return L

    @staticmethod
    def describe(L) -> str:
        return f"x {float(L['xval']):.4f} z {float(L['zval']):.4f} (normalised L1) dist {float(L['dist']):.4f}"


def network(ck: dict):
    """The .lmm Network of a projector checkpoint: input a query x^, output (x*, z*)."""
    from . import export, nets
    n = ck["norm"]
    return export.checkpoint_network(ck, "projector", nets.PROJECTOR_ACTIVATION,
                                     inputs=([n["x_mean"]], [n["x_std"]]),
                                     outputs=([n["x_mean"], n["z_mean"]], [n["x_std"], n["z_std"]]))


def time_search(db: Database, batch: int = 32, batches: int = 50, seed: int = 0) -> dict:
    """ms per training batch of the nearest-neighbour search: the exact torch search against
    sklearn's BallTree (or, without sklearn, scipy's cKDTree) on the same noisy queries in the
    matcher's space; both must find the same frames."""
    m_mean, m_scale = matcher_space(db.x)
    points = ((db.x - m_mean) / m_scale).astype(np.float32)
    rng = np.random.default_rng(seed)
    noise = db.x.astype(np.float64).std(0).astype(np.float32)
    queries = [(noisy_queries(db.x[rng.integers(0, db.frames, batch)], noise, rng) - m_mean) / m_scale
               for _ in range(batches)]
    t = time.perf_counter()
    search = NearestSearch(points)
    setup_exact = time.perf_counter() - t
    t = time.perf_counter()
    exact = [search(q) for q in queries]
    ms_exact = (time.perf_counter() - t) * 1000 / batches
    try:
        from sklearn.neighbors import BallTree
        name = "sklearn BallTree"
        t = time.perf_counter()
        tree = BallTree(points.astype(np.float64))
        setup_tree = time.perf_counter() - t

        def query(q):
            return tree.query(q.astype(np.float64), k=1)[1][:, 0]
    except ImportError:
        try:
            from scipy.spatial import cKDTree
        except ImportError:
            raise UserError("--time-search needs sklearn (python3-sklearn) or scipy (python3-scipy)") from None
        name = "scipy cKDTree (sklearn is not installed)"
        t = time.perf_counter()
        tree = cKDTree(points.astype(np.float64))
        setup_tree = time.perf_counter() - t

        def query(q):
            return tree.query(q.astype(np.float64), k=1)[1]
    t = time.perf_counter()
    found = [query(q) for q in queries]
    ms_tree = (time.perf_counter() - t) * 1000 / batches
    same = float(np.mean(np.concatenate([a == b for a, b in zip(exact, found)])))
    return {"frames": int(db.frames), "dims": int(points.shape[1]), "batch": batch, "batches": batches,
            "exact_torch_ms_per_batch": ms_exact, "exact_torch_setup_s": setup_exact,
            "tree": name, "tree_ms_per_batch": ms_tree, "tree_setup_s": setup_tree, "same_answer_share": same}
