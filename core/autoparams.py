"""Automatic voxel resolution and threshold, measured from the cloud.

The method's authors chose both by trial.  Here they come from three
measurements on an even subset of the cloud (never more than
``sample`` points, so a 6 M point cloud costs well under a second):

* **point spacing** ``s``: median distance from a point to its nearest
  neighbour (``scipy.spatial.cKDTree`` on the subset, rescaled to the full
  density: spacing grows as 1/sqrt(density) on surfaces);
* **member thickness** ``T`` and **noise** ``n``: principal component analysis
  of the neighbourhood (radius ``0.15 m``) of a few thousand points; where the
  neighbourhood is line-like (a member), the spread across the line gives the
  width (``sqrt(12 x second eigenvalue)``, the width of a uniform band), and
  the smallest spread is the noise plus the flange thickness;
* **points per voxel**: a trial voxelization at the chosen resolution.

Two regimes:

* **dense** (drone SfM, terrestrial scans: members sampled across their
  width, so the width is measurable and the spacing is well under half of it);
* **sparse** (airborne laser scanning: 0.1-0.5 m spacing, members a few cm
  thick, so no neighbourhood shows a member's width, or the spacing exceeds
  half the width measured).  A voxel then cannot follow a member's width; it
  must bridge the holes between the points along it.  The resolution is the
  smallest on a ladder (5 % steps from 1.5 x spacing) at which the occupied
  voxels form one dominant 26-connected component holding at least
  ``SPARSE_SHARE`` of the points, tested on the very grid the pipeline will
  use (origin at the cloud's minimum corner); the threshold is 1 (with about
  one point per voxel, any higher threshold cuts the members).

Dense resolution: ``r = clip(T / 1.6, 3 s, 0.15 m)``, rounded to 5 mm — about half
a member's width, so the voxels of a member form a solid bar whose skeleton
runs along its middle, and at least three point spacings so the bar has no
holes.  Threshold: ``max(1, round(mean points per occupied voxel / 10))`` —
the method's rule (a threshold near the mean count) keeps only the densest
voxels and cuts members where the cloud is thin; a tenth of the mean removes
the isolated outlier voxels (one or two points) and keeps every member voxel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from .cloud import PointCloud, even_step
from .errors import ParameterError, TowerSkelError, about
from .kdtree import kd_tree, spatial_order
from .voxel_parts import voxel_parts
from .voxels import VoxelGrid, check_grid_fits, check_resolution, grid_dims, min_max, voxelize

#: measurement subset size
SAMPLE = 150_000
#: neighbourhood radii tried, smallest first, for the member width (blur needs a larger one)
RADII = (0.15, 0.3, 0.5)
#: a radius shows the members when this share of its neighbourhoods are line-like
LINE_LIKE_SHARE = 0.1
#: point spacing (m) above which no lattice member (steel angles and tubes are 4-20 cm wide) is
#: sampled across its width: the sparse regime, whatever the measured width says
SPARSE_SPACING_M = 0.04
#: dense resolution: the blur cap never goes below this (m; the method's own resolution)
TYPICAL_RESOLUTION = 0.05
#: share of isolated voxels whose count the noise level exceeds
ISOLATED_QUANTILE = 0.99
#: the threshold guard: the sum of the extents of the structure's parts (at least MIN_PART_EXTENT long)
#: must keep this share of the noise level's (members vanishing).  Parts *breaking* is no reason to
#: stop: the clean lattice bridges gaps, and on clouds where a guard on the number of parts stopped
#: below Otsu's split it cost recall (a random 58 m tower with drone noise: 82 % at t 3, 96 % at t 4).
SPAN_KEPT = 0.9
#: ... and the structure's parts must keep this share of their points: the threshold is there to strip
#: noise and fringes (3-8 % of the structure's points on drone, blurred and hostile clouds), not the
#: members' own voxels (a 200 k-point tower, 2-3 points per voxel, lost 25 % at Otsu's split)
POINTS_KEPT = 0.85
#: parts of the kept voxels shorter than this (m) are noise: removed before thinning, and not counted
#: as structure by the threshold guard (the clean lattice drops parts of less length too)
MIN_PART_EXTENT = 1.0
#: neighbourhood radius for the thickness measurement (m)
NEIGHBOURHOOD = 0.15
#: sparse regime: the spacing exceeds this share of the measured member width
SPARSE_SPACING = 0.5
#: sparse regime: the dominant voxel component must hold this share of the points
SPARSE_SHARE = 0.9
#: sparse regime: the ladder starts at this multiple of the spacing and grows by SPARSE_STEP
SPARSE_START = 1.5
SPARSE_STEP = 1.05
#: sparse regime: at most this many rungs are tried
SPARSE_RUNGS = 60


@dataclass
class AutoParams:
    resolution: float
    threshold: int
    reason: str
    measurements: dict = field(default_factory=dict)
    regime: str = "dense"
    min_part_extent: float = 0.0  # noise removal the choice recommends (m; 0: none)
    grid: "VoxelGrid | None" = field(default=None, repr=False, compare=False)  # the trial grid at the resolution

    def as_dict(self) -> dict:
        return {"resolution": self.resolution, "threshold": self.threshold, "reason": self.reason,
                "regime": self.regime, "min_part_extent": self.min_part_extent, "measurements": self.measurements}


def _subset(xyz, n: int) -> np.ndarray:
    """Every k-th point, at most ``n`` (``xyz``: an (N, 3) array or a :class:`PointCloud`, also a sample)."""
    if isinstance(xyz, PointCloud):
        return xyz.even_subset(n)
    return xyz[:: even_step(len(xyz), n)]


def _total(xyz) -> int:
    return xyz.n_total if isinstance(xyz, PointCloud) else len(xyz)


def _subset_tree(xyz, sample: int, trees: dict | None):
    """The even subset of at most ``sample`` points and its KD-tree, built once per size when ``trees``
    (a dict the caller keeps for one cloud) is given: the spacing and the members measure the same subset."""
    if trees is not None and sample in trees:
        return trees[sample]
    sub = _subset(xyz, sample)
    out = (sub, kd_tree(sub))
    if trees is not None:
        trees[sample] = out
    return out


def measure_spacing(xyz: np.ndarray, sample: int = SAMPLE, queries: int = 20_000, trees: dict | None = None) -> float:
    """Median nearest-neighbour distance of the full cloud (estimated on a subset)."""
    sub, tree = _subset_tree(xyz, sample, trees)
    q = sub[:: max(1, len(sub) // queries)]
    d, _ = tree.query(q[spatial_order(q, 0.2)], k=2)  # in spatial order: 0.55 of the time, the same distances
    s = float(np.median(d[:, 1]))
    # on surfaces the spacing scales with 1 / sqrt(density)
    return s * np.sqrt(len(sub) / _total(xyz))


#: Neighbour indices the neighbourhoods of :func:`measure_thickness` may hold in all (about 32 bytes each,
#: :func:`neighbourhoods`): real towers hold a few hundred thousand; a pile of duplicated points held 10^8.
MAX_NEIGHBOURS = 20_000_000


def _bounded_queries(tree, q: np.ndarray, radius: float, probe: int = 100) -> np.ndarray:
    """The query points whose neighbourhoods fit :data:`MAX_NEIGHBOURS` together: a probe of ``probe``
    of them counts first (about a millisecond); only when it predicts more are all counted and those
    holding more than their share left out (60 k identical points took 7 GB, then a TypeError)."""
    if not len(q):
        return q
    step = max(1, len(q) // probe)
    if tree.query_ball_point(q[::step], radius, return_length=True).mean() * len(q) <= MAX_NEIGHBOURS:
        return q
    from .cpus import query_workers

    counts = tree.query_ball_point(q, radius, workers=query_workers(), return_length=True)
    return q[counts <= MAX_NEIGHBOURS // len(q)]


def neighbourhoods(tree, q: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The points of ``tree`` within ``radius`` of each query point, as two arrays: (query index, point
    index), by query and then by point index -- ``tree.query_ball_point(q, radius)``'s lists end to end,
    without building them as Python lists (one pass of both trees, :meth:`cKDTree.sparse_distance_matrix`;
    about 0.6 of the time)."""
    if not len(q):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = kd_tree(q).sparse_distance_matrix(tree, radius, output_type="ndarray")
    n = max(int(tree.n), 1)
    key = pairs["i"].astype(np.int64) * n + pairs["j"]
    key.sort()
    return key // n, key % n


def measure_thickness(xyz: np.ndarray, sample: int = SAMPLE, queries: int = 3000,
                      radius: float = NEIGHBOURHOOD, trees: dict | None = None) -> dict:
    """Width of line-like neighbourhoods (members) and the smallest spread (noise), metres."""
    sub, tree = _subset_tree(xyz, sample, trees)
    q = _bounded_queries(tree, sub[:: max(1, len(sub) // queries)], radius)
    owner, idx = neighbourhoods(tree, q, radius)
    counts = np.bincount(owner, minlength=len(q))
    ok = counts >= 12
    if ok.sum() < 10:
        return {"thickness": float("nan"), "noise": float("nan"), "line_like": 0}
    idx = idx[ok[owner]]
    grp = np.repeat(np.arange(ok.sum()), counts[ok])
    cnt = counts[ok].astype(np.float64)
    # the neighbourhoods' moments column by column (contiguous columns; the same sums in the same order)
    c = []
    for k in range(3):
        col = sub[:, k][idx]
        c.append(col - (np.bincount(grp, weights=col) / cnt)[grp])
    cov = np.empty((len(cnt), 3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[:, a, b] = cov[:, b, a] = np.bincount(grp, weights=c[a] * c[b]) / cnt
    vals = np.linalg.eigvalsh(cov)  # ascending
    l1, l2, l3 = vals[:, 2], vals[:, 1], vals[:, 0]
    line = l1 > 8.0 * l2  # elongated: a member, not a joint or a blob
    n_line = int(line.sum())
    if n_line < 10:
        line = np.ones(len(l1), dtype=bool)
    width = np.sqrt(12.0 * np.maximum(l2[line], 0))
    noise = np.sqrt(np.maximum(l3[line], 0))
    return {"thickness": float(np.median(width)), "noise": float(np.median(noise)),
            "line_like": n_line, "neighbourhoods": int(len(l1))}


def voxel_components(xyz: np.ndarray, resolution: float) -> dict:
    """26-connected components of the occupied voxels (on the pipeline's own grid): their number and
    the share of the points in the largest."""
    grid = voxelize(xyz, resolution)
    parts = voxel_parts(grid.ijk(), grid.counts, resolution)
    return {"components": parts.n_parts, "largest_share": float(parts.points.max() / len(xyz)),
            "occupied": int(grid.n_active), "mean_points_per_voxel": float(len(xyz) / grid.n_active)}


def sparse_resolution(xyz: np.ndarray, spacing: float, share: float = SPARSE_SHARE) -> dict:
    """Smallest resolution on a 5 % ladder from ``SPARSE_START`` x spacing at which the occupied voxels
    form one component holding ``share`` of the points (else the rung with the largest share)."""
    ext = float((xyz.max(axis=0) - xyz.min(axis=0)).max())
    r0 = max(SPARSE_START * spacing, 0.01)
    rungs = []
    for k in range(SPARSE_RUNGS):
        r = round(max(round(r0 * SPARSE_STEP ** k / 0.005) * 0.005, 0.005), 4)
        if rungs and r <= rungs[-1]:
            continue
        if r > max(ext / 4.0, r0):
            break
        rungs.append(r)
    best = None
    for r in rungs:
        vc = voxel_components(xyz, r)
        vc["resolution"] = float(r)
        vc["rungs_tried"] = rungs.index(r) + 1
        if best is None or vc["largest_share"] > best["largest_share"] + 1e-9:
            best = vc
        if vc["largest_share"] >= share:
            vc["connected"] = True
            return vc
    best = dict(best or {"resolution": float(r0), "largest_share": 0.0, "components": 0})
    best["connected"] = False
    best["rungs_tried"] = len(rungs)
    return best


def mean_points_per_voxel(xyz: np.ndarray, resolution: float, sample: int = 1_000_000) -> dict:
    """Mean and median points per occupied voxel (a trial voxelization on a subset, rescaled)."""
    sub = _subset(xyz, sample)
    scale = len(xyz) / len(sub)
    counts = voxelize(sub, resolution).counts
    return {"mean": float(counts.mean() * scale), "median": float(np.median(counts) * scale),
            "occupied": int(len(counts))}


def _members_sample(radius: float) -> int:
    """Points of the subset :func:`measure_members` measures at ``radius``: a larger neighbourhood holds
    more points, so the subset is thinned to keep it as cheap."""
    return int(SAMPLE * RADII[0] / radius)


def sample_sizes() -> tuple[int, ...]:
    """The even subsets (of at most so many points) the automatic choice measures: what a sample of
    a cloud read in blocks must hold (``towerskel.core.stream``)."""
    return (SAMPLE,) + tuple(_members_sample(r) for r in RADII)


def measure_members(xyz: np.ndarray, trees: dict | None = None) -> dict:
    """:func:`measure_thickness` at the smallest neighbourhood radius (of ``RADII``) at which the cloud
    shows line-like neighbourhoods: a blurred cloud needs a larger one to see its members as lines."""
    th = {}
    for radius in RADII:
        th = measure_thickness(xyz, sample=_members_sample(radius), radius=radius, trees=trees)
        th["radius"] = radius
        if th["line_like"] >= max(10, LINE_LIKE_SHARE * th.get("neighbourhoods", 0)):
            return th
    return th


def otsu_threshold(counts: np.ndarray) -> int:
    """The count that best splits the occupied voxels into two populations by log(count) (Otsu's
    criterion: the largest between-class variance): few-point voxels (noise, fringe) and the rest."""
    values, freq = np.unique(np.asarray(counts, dtype=np.int64), return_counts=True)
    if len(values) < 2:
        return int(values[0]) if len(values) else 1
    lv = np.log(values.astype(np.float64))
    w0 = np.cumsum(freq)[:-1].astype(np.float64)  # voxels below each candidate values[1:]
    s0 = np.cumsum(freq * lv)[:-1]
    w, s = float(freq.sum()), float((freq * lv).sum())
    w1 = w - w0
    between = w0 * w1 * (s0 / w0 - (s - s0) / w1) ** 2
    return int(values[1:][int(np.argmax(between))])


def grid_pairs(grid: VoxelGrid) -> np.ndarray:
    """The 26-adjacent pairs of the grid's occupied voxels (computed once per grid)."""
    return grid.neighbour_pairs()


def threshold_evidence(grid: VoxelGrid, thresholds, min_extent: float, pairs: np.ndarray | None = None,
                       parts_out: dict | None = None) -> list[dict]:
    """For each threshold: kept voxels and points, and the kept voxels' parts at least ``min_extent``
    metres long (``parts``: the structure's pieces; noise forms shorter parts) with their points.
    ``parts_out``: a dict given the parts (:class:`~.voxel_parts.Parts`) of each threshold."""
    ijk = grid.ijk()
    level = None
    if pairs is not None:
        counts = grid.counts.astype(np.int32) if grid.n_points < 2**31 else grid.counts  # half the memory
        level = np.minimum(counts[pairs[:, 0]], counts[pairs[:, 1]])  # a pair survives t <= level
    rows = []
    for t in thresholds:
        keep = grid.counts >= t
        idx = np.flatnonzero(keep)
        pp = None  # without given pairs: the kept voxels' parts from their runs (voxel_parts.voxel_runs)
        if pairs is not None:
            remap = np.full(grid.n_active, -1, dtype=pairs.dtype)
            remap[idx] = np.arange(len(idx))
            pp = remap[pairs[level >= t]]
        parts = voxel_parts(ijk[idx], grid.counts[idx], grid.resolution, pairs=pp)
        if parts_out is not None:
            parts_out[int(t)] = parts
        big = parts.extent >= min_extent
        rows.append({"threshold": int(t), "kept_voxels": int(len(idx)),
                     "kept_points": int(grid.counts[idx].sum()),
                     "parts": int(big.sum()), "part_points": int(parts.points[big].sum()),
                     "part_span_m": round(float(parts.extent[big].sum()), 3),
                     "small_part_points": int(parts.points[~big].sum())})
    return rows


def isolated_noise_level(grid: VoxelGrid, pairs: np.ndarray | None = None) -> dict:
    """Counts of the occupied voxels with no occupied neighbour: a sample of what noise alone puts in
    a voxel. ``level`` is the smallest count that 99 % of them stay below (1 when there are none)."""
    if pairs is None:
        iso = grid.counts[grid.isolated()]
    else:
        touched = np.zeros(grid.n_active, dtype=bool)
        touched[pairs.ravel()] = True
        iso = grid.counts[~touched]
    level = int(np.quantile(iso, ISOLATED_QUANTILE)) + 1 if len(iso) else 1
    return {"isolated_voxels": int(len(iso)), "level": level}


def choose_threshold(grid: VoxelGrid, min_extent: float) -> tuple[int, str, dict]:
    """The threshold for a dense cloud, from the voxel counts at the chosen resolution.

    * the noise level: above the counts of isolated voxels (what scattered noise puts in one voxel);
    * the split: Otsu's threshold on log(count), between few-point voxels (noise, blob and blur
      fringes) and the members' voxels;
    * the guard: the largest candidate (the split, then geometric steps down to the noise level) at
      which the structure neither vanishes nor thins out: the parts at least ``min_extent`` long keep
      ``SPAN_KEPT`` of the noise level's summed extent and ``POINTS_KEPT`` of its points.
    """
    pairs = None  # the parts and the isolated voxels come from the voxels' runs, not from voxel pairs
    noise = isolated_noise_level(grid, pairs)
    split = otsu_threshold(grid.counts)
    lo = max(1, noise["level"])
    hi = max(lo, split)
    cands = sorted({lo, hi, *[int(round(lo * (hi / lo) ** (k / 4))) for k in range(1, 4)]})
    found = {}  # the parts of the noise level's voxels and of the candidate being judged
    ev = {lo: threshold_evidence(grid, [lo], min_extent, pairs, parts_out=found)[0]}
    ref = ev[lo]

    def whole(t: int) -> bool:
        if t not in ev:
            ev[t] = threshold_evidence(grid, [t], min_extent, pairs, parts_out=found)[0]
        e = ev[t]
        ok = (e["part_span_m"] >= SPAN_KEPT * ref["part_span_m"]
              and e["part_points"] >= POINTS_KEPT * ref["part_points"])
        if not ok and t != lo:
            found.pop(t, None)  # at most two candidates' parts held at once
        return ok

    pick = ref
    for t in reversed(cands[1:]):  # the split first (the usual answer), then down towards the noise level
        if whole(t):
            pick = ev[t]
            break
    t = pick["threshold"]
    if t in found and pairs is None:  # the noise removal before thinning takes these parts again (VoxelGrid.parts_of)
        grid.remember_parts(t, found[t])
    if t == hi and hi > lo:
        why = f"Otsu's split of the voxel counts ({split}), above the noise level {lo}"
    elif t == lo:
        why = (f"the noise level {lo} (isolated voxels hold fewer points in 99 %)" +
               ("" if hi == lo else f"; higher thresholds up to Otsu's split {split} eat into the members"))
    else:
        why = (f"the largest threshold between the noise level {lo} and Otsu's split {split} at which the "
               "structure neither vanishes nor thins out")
    meas = {"noise_level": lo, "isolated_voxels": noise["isolated_voxels"], "otsu_split": split,
            "threshold_candidates": [ev[t] for t in sorted(ev)]}
    return int(t), why, meas


class NeedsWholeCloud(TowerSkelError):
    """The choice needs every point in memory (a sparse cloud), and it was given a sample."""


def choose_parameters(cloud: PointCloud, resolution: float | None = None, threshold: int | None = None,
                      *, grid_at=None) -> AutoParams:
    """Resolution and threshold for ``cloud`` (either may be given to override it).

    ``cloud`` may be an even sample of a cloud read in chunks (:attr:`PointCloud.is_sample`, made by
    ``towerskel.core.stream``); ``grid_at(resolution)`` then gives the whole cloud's grid, and the
    choice is the one the whole cloud in memory gets.  A sparse cloud's choice needs every point:
    :class:`NeedsWholeCloud` is raised for a sample of one.
    """
    with about(getattr(cloud, "source", "") or None):
        return _choose(cloud, resolution, threshold, grid_at)


def _choose(cloud, resolution, threshold, grid_at=None) -> AutoParams:
    if isinstance(cloud, PointCloud):
        xyz, n_points, whole = cloud, cloud.n_total, not cloud.is_sample
        pts = cloud.xyz
    else:
        xyz = pts = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
        n_points, whole = len(xyz), True
    if grid_at is None and not whole:
        raise ValueError("a sample of a cloud needs grid_at, the whole cloud's grid")
    src = getattr(cloud, "source", "") or None
    if n_points < 100:
        raise TowerSkelError(f"the cloud has {n_points} points; automatic parameters need at least 100 "
                             "(give the resolution and the threshold yourself)", path=src)
    lo, hi = cloud.bounds() if isinstance(cloud, PointCloud) else min_max(pts)  # the reader's, when it knows them
    if grid_at is None:  # the pipeline's own grid, its bounds measured once
        grid_at = lambda r: voxelize(pts, r, bounds=(lo, hi))  # noqa: E731
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise TowerSkelError("the cloud has NaN or infinite coordinates", path=src)
    trees = {}  # the subsets' KD-trees, each built once (the spacing's is the first radius's)
    spacing = measure_spacing(xyz, trees=trees)
    th = measure_members(xyz, trees=trees)
    T, noise = th["thickness"], th["noise"]
    meas = {"points": int(n_points), "spacing": round(spacing, 5), "thickness": round(T, 4) if np.isfinite(T) else None,
            "noise": round(noise, 4) if np.isfinite(noise) else None, "line_like_neighbourhoods": th["line_like"],
            "neighbourhood_radius": th.get("radius")}
    why = []
    reliable = th["line_like"] >= 10 and np.isfinite(T)
    # the regime: blur widens members and hides their lines, but it does not spread the points apart
    if spacing > SPARSE_SPACING_M:
        sparse, evidence = True, f"spacing {spacing:.3f} m > {SPARSE_SPACING_M:g} m: no member is sampled across its width"
    elif reliable and spacing > SPARSE_SPACING * T:
        sparse, evidence = True, f"spacing {spacing:.3f} m > {SPARSE_SPACING:g} x member width {T:.3f} m"
    else:
        sparse = False
        evidence = (f"spacing {spacing:.4f} m <= {SPARSE_SPACING:g} x member width {T:.3f} m" if reliable else
                    f"spacing {spacing:.4f} m <= {SPARSE_SPACING_M:g} m (member width not measurable)")
    meas["regime"] = "sparse" if sparse else "dense"
    meas["regime_evidence"] = evidence
    why.append(f"{meas['regime']} cloud ({evidence})")
    if sparse and not whole and (resolution is None or threshold is None):
        raise NeedsWholeCloud(f"a sparse cloud ({evidence}): the automatic parameters need every point in memory",
                              path=src)
    if resolution is None and sparse:
        sp = sparse_resolution(pts, spacing)
        resolution = sp["resolution"]
        meas.update({"sparse_largest_share": round(sp["largest_share"], 4), "sparse_components": sp["components"],
                     "sparse_rungs_tried": sp["rungs_tried"]})
        if sp["connected"]:
            why.append(f"resolution {resolution:g} m = the smallest on a 5 % ladder from {SPARSE_START:g} x spacing "
                       f"at which one 26-connected voxel component holds {100 * sp['largest_share']:.1f} % of the points")
        else:
            why.append(f"resolution {resolution:g} m: no rung of the ladder gives one component with "
                       f"{100 * SPARSE_SHARE:.0f} % of the points; the largest share was "
                       f"{100 * sp['largest_share']:.1f} % here")
    elif resolution is None:
        resolution, text = dense_resolution(spacing, T if reliable else float("nan"), noise if reliable else float("nan"))
        why.append(text)
    else:  # refused here as voxelize would refuse it, before the trial voxelization below
        resolution = check_resolution(resolution)
        if whole:  # a sample's bounds are not the cloud's: the stream's grid checks its own
            check_grid_fits(grid_dims(lo, hi, resolution), resolution)
        why.append(f"resolution {resolution:g} m given")
    grid = None
    if threshold is None and sparse:
        vox = mean_points_per_voxel(pts, resolution)
        meas.update({"mean_points_per_voxel": round(vox["mean"], 2), "median_points_per_voxel": round(vox["median"], 2)})
        threshold = 1
        why.append(f"threshold 1: every occupied voxel is kept (sparse cloud, mean {vox['mean']:.1f} points "
                   "per occupied voxel; a higher threshold cuts the members)")
    elif threshold is None:
        preload_thinning(lo, hi, resolution)
        grid = grid_at(resolution)
        meas.update({"mean_points_per_voxel": round(grid.n_points / grid.n_active, 2),
                     "median_points_per_voxel": float(np.median(grid.counts))})
        threshold, text, tm = choose_threshold(grid, MIN_PART_EXTENT)
        meas.update(tm)
        why.append(f"threshold {threshold}: {text}")
    else:
        why.append(f"threshold {int(threshold)} given")
    meas["resolution"] = resolution
    meas["threshold"] = int(threshold)
    auto = AutoParams(resolution=resolution, threshold=int(threshold), reason="; ".join(why), measurements=meas,
                      regime=meas["regime"], min_part_extent=0.0 if sparse else MIN_PART_EXTENT, grid=grid)
    return auto


def preload_thinning(lo, hi, resolution: float) -> None:
    """The grid's box (bordered) bounds the thinning's: when the sparse Lee kernel will thin a box that
    large, it is loaded beside the grid (:func:`towerskel.core.lee_sparse.preload_for`; only the time
    changes)."""
    from .lee_sparse import preload_for

    try:
        box = int(np.prod(np.asarray(grid_dims(lo, hi, resolution), dtype=np.float64) + 2))
    except (ParameterError, OverflowError, ValueError):  # the grid itself says what is wrong
        return
    preload_for(box)


def dense_resolution(spacing: float, width: float, noise: float) -> tuple[float, str]:
    """``max(3 x spacing, min(width / 1.6, max(1.5 x noise, TYPICAL_RESOLUTION)))``, rounded to 5 mm.

    About half a member's (apparent) width, so a member's voxels form a solid bar whose skeleton runs
    along its middle — but no coarser than the blur needs (1.5 x the noise spread, at least the
    method's 5 cm): a blurred cloud shows members wider than they are, and a coarse grid there merges
    neighbouring members; and at least three point spacings so the bar has no holes.
    """
    if not np.isfinite(width):
        r = max(3.0 * spacing, TYPICAL_RESOLUTION)
        text = f"{r:.3f} m = max(3 x spacing {spacing:.4f} m, {TYPICAL_RESOLUTION:g} m): member width not measurable"
    else:
        blur_cap = max(1.5 * noise, TYPICAL_RESOLUTION) if np.isfinite(noise) else TYPICAL_RESOLUTION
        r = max(3.0 * spacing, min(width / 1.6, blur_cap))
        limit = ("3 x point spacing" if r == 3.0 * spacing else "member width / 1.6" if r == width / 1.6
                 else f"the blur cap max(1.5 x noise {noise:.3f} m, {TYPICAL_RESOLUTION:g} m)")
        text = f"{r:.3f} m from {limit} (width {width:.3f} m, noise {noise:.3f} m, spacing {spacing:.4f} m)"
    r = float(max(round(r / 0.005) * 0.005, 0.005))
    return r, f"resolution {r:g} m: " + text
