"""Cloud-to-cloud (C2C) distances between overlapping strips.

Definition (as CloudCompare's C2C tool without local modelling): for each
point ``a`` of the *compared* cloud A, its distance to the nearest point of
the *reference* cloud B.  Only points in the overlap count:

* ``a`` lies inside B's axis-aligned bounding box (grown by ``max_dist``
  when that is given, else by 1 µm against rounding), and
* when ``max_dist`` is given, its nearest-neighbour distance is at most
  ``max_dist`` (points farther away are treated as outside the overlap —
  CloudCompare would clamp them to ``max_dist``; we drop them and report
  how many).

The statistics are over those distances: count, mean, RMS, median, std,
max (and the 95th percentile).  The two clouds may have different offsets:
B is expressed in A's local frame (``b_local + (b.offset - a.offset)``)
before comparing.  The KD-tree (``scipy.spatial.cKDTree``) is built on B
(cropped to A's box + ``max_dist`` when given) and queried in chunks with
all cores, so memory stays bounded on millions of points.
"""

from __future__ import annotations

import time

import numpy as np

from ..cloud import PointCloud
from ..cpus import query_workers
from ..errors import ParameterError
from ..progress import as_progress

CHUNK = 500_000

#: The reference box is always grown by at least this (metres), so points on its faces that moved by
#: rounding (a transformed copy of the same cloud) still count as overlapping.
BOX_EPS = 1e-6

C2C_COLUMNS = ("pair", "compared", "reference", "points", "overlap", "mean_cm", "rms_cm", "median_cm",
               "std_cm", "p95_cm", "max_cm", "seconds", "clamped")

#: Reference points used for the normal that signs a distance.
NORMAL_K = 12


def _bbox(x: np.ndarray):
    return x.min(axis=0), x.max(axis=0)


def reference_normals(tree, b: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Unit normals at reference points ``b[idx]`` (PCA of their NORMAL_K neighbours), oriented as the module says."""
    k = min(NORMAL_K, len(b))
    uniq, inv = np.unique(idx, return_inverse=True)
    _, nb = tree.query(b[uniq], k=k, workers=query_workers())
    nb = nb.reshape(len(uniq), -1)
    p = b[nb] - b[nb].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", p, p)
    _, vec = np.linalg.eigh(cov)
    n = vec[:, :, 0]
    flat = np.abs(n[:, 2]) >= 0.1
    out = b[uniq] - b.mean(axis=0)
    out[:, 2] = 0.0
    want = np.where(flat[:, None], np.array([0.0, 0.0, 1.0]), out)
    n = np.where(((n * want).sum(axis=1) < 0)[:, None], -n, n)
    return n[inv]


def c2c_distances(compared: PointCloud, reference: PointCloud, max_dist: float | None = None,
                  progress=None, signed: bool = False, clamp: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Per-point nearest distances of ``compared`` to ``reference`` (signed / clamped: module docstring).

    Returns ``(dist, in_overlap)`` over all points of ``compared``; ``dist``
    is ``inf`` outside the overlap.
    """
    from scipy.spatial import cKDTree

    progress = as_progress(progress)
    if max_dist is not None and not max_dist > 0:
        raise ParameterError(f"--max-dist must be > 0 m, got {max_dist}")
    if clamp and max_dist is None:
        raise ParameterError("--clamp needs --max-dist M (the distance points farther away are clamped to)")
    a = compared.xyz
    n = len(a)
    dist = np.full(n, np.inf)
    if n == 0 or len(reference) == 0:
        return dist, np.zeros(n, dtype=bool)
    b = reference.xyz_at(compared.offset)
    grow = BOX_EPS if max_dist is None else max(float(max_dist), BOX_EPS)
    blo, bhi = _bbox(b)
    blo, bhi = blo - grow, bhi + grow
    if max_dist is not None:  # the tree only needs B near A
        alo, ahi = _bbox(a)
        keep = np.all((b >= alo - grow) & (b <= ahi + grow), axis=1)
        b = b[keep]
    inside = np.all((a >= blo) & (a <= bhi), axis=1)
    if len(b) == 0 or not inside.any():
        return dist, np.zeros(n, dtype=bool)
    progress("c2c: tree", 0.0)
    tree = cKDTree(b, leafsize=32, balanced_tree=False, compact_nodes=False)
    idx = np.flatnonzero(inside)
    bound = np.inf if max_dist is None or (clamp and signed) else float(max_dist) * (1 + 1e-12)
    for s in range(0, len(idx), CHUNK):
        part = idx[s:s + CHUNK]
        d, near = tree.query(a[part], k=1, workers=query_workers(), distance_upper_bound=bound)
        if clamp:
            d = np.minimum(d, float(max_dist))
        if signed:
            ok = near < len(b)
            sign = np.ones(len(part))
            if ok.any():
                nrm = reference_normals(tree, b, near[ok])
                sign[ok] = np.where(((a[part][ok] - b[near[ok]]) * nrm).sum(axis=1) < 0, -1.0, 1.0)
            d = np.where(np.isfinite(d), d * sign, d)
        dist[part] = d
        progress("c2c: query", min(1.0, (s + len(part)) / len(idx)))
    in_overlap = np.isfinite(dist)
    return dist, in_overlap


def distance_stats(d: np.ndarray) -> dict:
    """Statistics of distances (metres in, cm out); for signed distances mean/median keep the sign and
    p95 / max are of the magnitude."""
    d = np.asarray(d, dtype=np.float64)
    if d.size == 0:
        nan = float("nan")
        return {"overlap": 0, "mean_cm": nan, "rms_cm": nan, "median_cm": nan, "std_cm": nan, "p95_cm": nan,
                "max_cm": nan}
    m = np.abs(d)
    return {"overlap": int(d.size), "mean_cm": float(d.mean() * 100), "rms_cm": float(np.sqrt((d * d).mean()) * 100),
            "median_cm": float(np.median(d) * 100), "std_cm": float(d.std() * 100),
            "p95_cm": float(np.percentile(m, 95) * 100), "max_cm": float(m.max() * 100)}


def c2c(compared: PointCloud, reference: PointCloud, max_dist: float | None = None, progress=None,
        signed: bool = False, clamp: bool = False, keep: list | None = None) -> dict:
    """C2C statistics of ``compared`` against ``reference`` (see module docstring).

    ``keep``: a list that receives the overlap's distances (metres), e.g. for a histogram."""
    t0 = time.perf_counter()
    d, ok = c2c_distances(compared, reference, max_dist=max_dist, progress=progress, signed=signed, clamp=clamp)
    out = {"points": int(len(compared)), **distance_stats(d[ok])}
    out["clamped"] = int((np.abs(d[ok]) >= float(max_dist)).sum()) if clamp else 0
    out["seconds"] = time.perf_counter() - t0
    if keep is not None:
        keep.append(d[ok])
    return out


def strip_pairs(n: int, closed: bool = False) -> list[tuple[int, int]]:
    """Adjacent pairs (0,1), (1,2), ... and (n-1, 0) when ``closed`` (n >= 3)."""
    pairs = [(i, i + 1) for i in range(n - 1)]
    if closed and n >= 3:
        pairs.append((n - 1, 0))
    return pairs


#: two strips' sizes in this ratio (within 3 %) are one cloud in metres and the other in this unit
SIZE_SLIPS = ((1000.0, "millimetres"), (100.0, "centimetres"), (1 / 0.3048, "feet"))


def pair_problems(a: PointCloud, b: PointCloud, name_a: str, name_b: str) -> list[str]:
    """What makes a pair of strips no pair, in words: their files name different CRSs (refused by the caller),
    their boxes lie apart (another place or frame), or their sizes differ as metres and another unit do.
    Empty when none of these."""
    if a.crs and b.crs and a.crs != b.crs:
        return [f"{name_a} is in {a.crs}, {name_b} in {b.crs}: their coordinates are compared as they are; "
                "reproject one into the other's CRS (e.g. PDAL's filters.reprojection)"]
    problems = []
    ga, gb = a.global_xyz(), b.global_xyz()
    if not (len(ga) and len(gb)):
        return problems
    (la, ha), (lb, hb) = _bbox(ga), _bbox(gb)
    gap = np.maximum(0.0, np.maximum(la - hb, lb - ha))
    size_a, size_b = float(np.linalg.norm(ha - la)), float(np.linalg.norm(hb - lb))
    if float(np.linalg.norm(gap)) > max(size_a, size_b):
        problems.append(f"their boxes lie {float(np.linalg.norm(gap)):,.1f} m apart (each {size_a:,.1f} and "
                        f"{size_b:,.1f} m across): not strips of one place in one frame -- another CRS, or "
                        "one not yet georeferenced?")
    if min(size_a, size_b) > 0:
        ratio = max(size_a, size_b) / min(size_a, size_b)
        for factor, unit in SIZE_SLIPS:
            if abs(ratio / factor - 1) < 0.03:
                big, small = (name_a, name_b) if size_a > size_b else (name_b, name_a)
                problems.append(f"{big} is {ratio:,.1f} x the size of {small} ({max(size_a, size_b):,.1f} "
                                f"against {min(size_a, size_b):,.1f} across): is it in {unit}? "
                                "(convert it to metres)")
                break
    return problems


def compare_strips(clouds: list[PointCloud], names: list[str] | None = None, closed: bool = False,
                   max_dist: float | None = None, both: bool = False, progress=None, signed: bool = False,
                   clamp: bool = False, keep: list | None = None) -> list[dict]:
    """C2C between adjacent strips: strip i compared against strip i+1 (and the reverse when ``both``);
    ``keep`` receives each row's distances (metres)."""
    if len(clouds) < 2:
        raise ParameterError(f"c2c needs at least two clouds, got {len(clouds)}")
    names = names or [c.source or f"cloud{i + 1}" for i, c in enumerate(clouds)]
    progress = as_progress(progress)
    rows = []
    pairs = strip_pairs(len(clouds), closed)
    jobs = []
    for i, j in pairs:
        jobs.append((i, j, i, j))
        if both:
            jobs.append((i, j, j, i))
    for k, (i, j, comp, ref) in enumerate(jobs):
        progress(f"c2c {names[comp]} -> {names[ref]}", k / len(jobs))
        r = c2c(clouds[comp], clouds[ref], max_dist=max_dist, signed=signed, clamp=clamp, keep=keep)
        rows.append({"pair": f"{i + 1}-{j + 1}", "compared": names[comp], "reference": names[ref], **r})
    progress("c2c", 1.0)
    return rows
