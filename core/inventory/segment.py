"""From the points no structural member explains to one cluster per appliance.

1. **Candidates**: points above the base, near the tower, not on a structural
   member of the body and not inside its outline (:mod:`.body`).
2. **Local shape** on a grid of :data:`COARSE_M` cubes: over the block of
   ``(2 x SHAPE_REACH + 1)^3`` cubes around each, the principal spreads of
   its points; a *rod* is long, thin and round across (pipes, arms, rails,
   cables, an omni antenna's radome); :data:`OCCUPANCY_REACH` blocks give
   the *occupancy*, the share of a flat disc through the block that occupied
   :data:`VOXEL_M` cubes fill.  A cube is a *body* cube when its block is no
   rod and at least :data:`MIN_OCCUPANCY` full: panels, radio units, dishes.
3. **Clusters**: body cubes joined through touching neighbours.
4. **Splitting**: a cluster is cut in two along one of its principal axes
   where the two halves' boxes cover their surfaces (:func:`.shapes.box_fill`)
   clearly better than the whole does (by :data:`SPLIT_GAIN`): side-by-side
   panels, a panel and the radio unit behind or below it on the same pipe,
   joined by the pipe, its brackets or the noise between them; the halves
   are cut again while that pays.
5. **Steps**: an upright part cut along its length where its section steps
   from a pipe's to a body's (:func:`cut_at_step`): a radio unit behind its
   panel in one piece with the pipe it stands on.
6. **Sections**: a box's points cut along its length where their section
   narrows to a pipe's, a clamp's or a bracket's (:func:`section_runs`): a
   panel and the radio unit below it on one pipe in one box, or a unit with
   the pipe and bracket beyond its end.
"""

from __future__ import annotations

import numpy as np

from .shapes import box_fill, fit_box, frame
from .voxels import Grid, components_26, rod_like, voxelize

VOXEL_M = 0.04
COARSE_M = 0.08
SHAPE_REACH = 2
OCCUPANCY_REACH = 1
MIN_OCCUPANCY = 0.5
#: a cube with fewer points than this share of its cluster's median is noise (not counted as covering)
SPARSE_SHARE = 0.3
#: a split must raise the mean fill of the halves by this much over the whole's
SPLIT_GAIN = 0.06
#: the smallest part a split may cut off along the axis it cuts (m)
MIN_PART_M = 0.08
#: clusters of fewer cubes are left out
MIN_CUBES = 12
MAX_DEPTH = 5


def candidates(xyz: np.ndarray, body, base_z: float, reach_m: float = 3.0, max_points: int = 3_000_000):
    """(points, their index in ``xyz``) that may belong to an appliance (see the module doc)."""
    lat = body.lattice
    lo = lat.nodes.min(axis=0) - reach_m
    hi = lat.nodes.max(axis=0) + reach_m
    x, y, z = xyz[:, 0], xyz[:, 1], xyz[:, 2]  # column by column: no copy of the points, no reduction over rows
    sel = np.flatnonzero((z > base_z + 1.0) & (z <= hi[2]) & (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1]))
    if len(sel) > max_points:
        sel = sel[:: int(np.ceil(len(sel) / max_points))]
    p = xyz[sel]
    keep = (body.outside(p) > -0.10) & ~body.explained(p)
    return p[keep], sel[keep]


def cube_size(pts: np.ndarray) -> float:
    """The cube side for ``pts``: :data:`VOXEL_M`, larger in a sparse cloud so that a surface's cube holds
    about :data:`CUBE_POINTS` points (at most :data:`MAX_VOXEL_M`).  A surface's cube count is the upper
    quartile of the cubes' counts (stray points and blobs fill many cubes with one point each)."""
    v = voxelize(pts, VOXEL_M)
    if not len(v):
        return VOXEL_M
    m = float(np.percentile(v.count, 75))
    return float(np.clip(VOXEL_M * np.sqrt(CUBE_POINTS / max(m, 0.5)), VOXEL_M, MAX_VOXEL_M))


#: a surface's cube should hold this many points; cubes grow to at most MAX_VOXEL_M for it
CUBE_POINTS = 6.0
MAX_VOXEL_M = 0.08


def body_cubes(pts: np.ndarray, size: float = VOXEL_M):
    """(fine cubes, body mask, rod mask) of the candidate points (see the module doc); ``size``: the fine cube
    side (larger in a sparse cloud).  The shape's grid stays at :data:`COARSE_M` whatever ``size``: a rod is
    told on a block of a fixed reach (0.4 m), where a 0.3 m wide panel with its pipe and brackets behind is
    flat -- on a block grown with the cubes (0.57 m at 5.7 cm cubes) the same panel reads as a thick rod and
    its body cubes break into radio-unit-sized pieces at every bracket."""
    fine = voxelize(pts, size)
    if not len(fine):
        return fine, np.zeros(0, bool), np.zeros(0, bool)
    coarse = COARSE_M
    g = Grid(pts, coarse)
    vals, _, _, _ = g.stencil_shape(SHAPE_REACH)
    cell = np.zeros(len(fine), dtype=np.int64)  # the coarse cube of a fine cube: that of (any) one of its points
    cell[fine.of_point] = g.of_point
    full = (2 * OCCUPANCY_REACH + 1) ** 2 * (coarse / size) ** 2  # cubes of a flat disc through the block
    dense = fine.count >= 2
    n_fine = np.bincount(cell[dense], minlength=len(g.keys)).astype(np.float64)
    occ = g.stencil_sum(n_fine, OCCUPANCY_REACH) / full
    rod = rod_like(vals)
    is_body = ~rod[cell] & (occ[cell] >= MIN_OCCUPANCY) & dense
    return fine, is_body, rod[cell]


def clusters(fine, is_body) -> list[np.ndarray]:
    """Cube ids of each cluster of touching body cubes (of at least :data:`MIN_CUBES`)."""
    ids = np.flatnonzero(is_body)
    if not len(ids):
        return []
    lab = components_26(fine.ijk[ids])
    order = np.argsort(lab, kind="stable")
    cnt = np.bincount(lab)
    groups = np.split(ids[order], np.cumsum(cnt)[:-1])
    return [g for g in groups if len(g) >= MIN_CUBES]


def _profile(q: np.ndarray, k: int, i: int, cell: float, min_count: float, extent=None):
    """Per bin along axis ``k``: the share of axis ``i``'s extent whose cells (of the projection onto the
    (k, i) plane) hold at least ``min_count`` points (a surface crossing the cell gives about
    ``density x cell^2``, stray points in a gap far fewer); ``extent``: the 1st and 99th percentiles of
    ``q[:, i]`` when the caller has them."""
    a = np.floor((q[:, k] - q[:, k].min()) / cell).astype(np.int64)
    b = np.floor((q[:, i] - q[:, i].min()) / cell).astype(np.int64)
    na, nb = int(a.max()) + 1, int(b.max()) + 1
    img = np.bincount(a * nb + b, minlength=na * nb).reshape(na, nb)
    dense = img >= min_count
    lo, hi = (np.percentile(q[:, i], 1), np.percentile(q[:, i], 99)) if extent is None else extent
    width = max((hi - lo) / cell, 1.0)
    return dense.sum(axis=1) / width


def _valley(f: np.ndarray, min_bins: int):
    """(depth ratio, bin) of the deepest valley of profile ``f`` with at least ``min_bins`` on either side:
    the lowest bin against the smaller of the highest bins left and right of it."""
    n = len(f)
    if n < 2 * min_bins + 1:
        return None
    left = np.maximum.accumulate(f)
    right = np.maximum.accumulate(f[::-1])[::-1]
    best = None
    for j in range(min_bins, n - min_bins):
        peak = min(left[j], right[j])
        if peak <= 0:
            continue
        r = f[j] / peak
        if best is None or r < best[0]:
            best = (r, j)
    return best


def split_projections(pts: np.ndarray, density: float, depth: int = 0, cell: float = 0.03) -> list[np.ndarray]:
    """Indices of ``pts`` cut into parts at the valleys of their projections (see the module doc);
    ``density``: points per square metre of a surface there."""
    idx = np.arange(len(pts))
    min_count = max(1.0, CELL_SHARE * density * cell * cell)
    if len(pts) < 60 or depth >= MAX_DEPTH:
        return [idx]
    c = pts.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((pts - c).T))
    axes = vecs[:, ::-1].T
    q = (pts - c) @ axes.T
    best = None
    min_bins = max(2, int(round(MIN_PART_M / cell)))
    # each axis's 1st and 99th percentiles once (the same numbers as asked one by one), not twice per axis
    ext = np.percentile(q, [1, 99], axis=0)
    for k in range(3):
        profiles = [_profile(q, k, i, cell, min_count, (ext[0, i], ext[1, i])) for i in range(3) if i != k]
        # ... and the points' own count along k: in a sparse or noisy cloud one stray point covers a cell, the
        # gap between two panels side by side is then covered, though it holds a few points only
        a = np.floor((q[:, k] - q[:, k].min()) / cell).astype(np.int64)
        profiles.append(np.bincount(a).astype(np.float64))
        for f in profiles:
            v = _valley(f, min_bins)
            if v is not None and (best is None or v[0] < best[0]):
                best = (v[0], k, v[1])
    if best is None or best[0] > VALLEY_RATIO:
        return [idx]
    _, k, j = best
    t = q[:, k].min() + (j + 0.5) * cell
    left = q[:, k] < t
    out = []
    for m in (left, ~left):
        sub = np.flatnonzero(m)
        out += [sub[s] for s in split_projections(pts[sub], density, depth + 1, cell)]
    return out


#: a valley at most this share of the smaller peak beside it cuts a cluster
VALLEY_RATIO = 0.35
#: a projection cell is covered when it holds this share of the points one surface across it gives
CELL_SHARE = 0.35


def surface_density(fine, ids: np.ndarray) -> float:
    """Points per square metre of a surface in cubes ``ids``: their median count over a cube's face."""
    return float(np.median(fine.count[ids])) / (fine.size * fine.size)



#: slab segmentation: slab height and plan cell (m), the opening that cuts thin links (cells)
SLAB_M = 0.06
PLAN_CELL_M = 0.02
OPEN_RADIUS_CELLS = 2
#: sections of consecutive slabs are one part when they overlap by this share of the smaller
LINK_SHARE = 0.3


def _disc(r: int) -> np.ndarray:
    y, x = np.mgrid[-r:r + 1, -r:r + 1]
    return x * x + y * y <= r * r + 0.5


def slab_sections(pts: np.ndarray, min_count: float):
    """Per horizontal slab (z is up), the sections of the points in it: (slab index (n,), section label (n,)
    with -1 for points in no section).  A slab's plan image (cells of :data:`PLAN_CELL_M` holding at least
    ``min_count`` points) is closed, its holes filled (a body's outline becomes its solid section) and
    opened by a disc of :data:`OPEN_RADIUS_CELLS` (brackets, clamps, rails, struts and thin pipes between
    bodies go); each connected region left is a section."""
    from scipy import ndimage

    lo = pts.min(axis=0)
    ij = np.floor((pts[:, :2] - lo[:2]) / PLAN_CELL_M).astype(np.int64) + 3
    kz = np.floor((pts[:, 2] - lo[2]) / SLAB_M).astype(np.int64)
    ni, nj = int(ij[:, 0].max()) + 4, int(ij[:, 1].max()) + 4
    nz = int(kz.max()) + 1
    label = np.full(len(pts), -1, dtype=np.int64)
    disc = _disc(OPEN_RADIUS_CELLS)
    order = np.argsort(kz, kind="stable")
    bounds = np.searchsorted(kz[order], np.arange(nz + 1))
    sections = []  # per slab: label image
    nxt = 0
    for k in range(nz):
        sel = order[bounds[k]:bounds[k + 1]]
        if not len(sel):
            sections.append(None)
            continue
        img = np.zeros((ni, nj), dtype=np.int64)
        np.add.at(img, (ij[sel, 0], ij[sel, 1]), 1)
        occ = img >= min_count
        occ = ndimage.binary_closing(occ, structure=np.ones((3, 3), bool))
        occ = ndimage.binary_fill_holes(occ)
        occ = ndimage.binary_opening(occ, structure=disc)
        lab, n = ndimage.label(occ, structure=np.ones((3, 3), bool))
        lab = np.where(lab > 0, lab - 1 + nxt, -1)
        label[sel] = lab[ij[sel, 0], ij[sel, 1]]
        sections.append(lab)
        nxt += n
    return kz, label, sections, nxt


def slab_parts(pts: np.ndarray, min_count: float) -> list[np.ndarray]:
    """Indices of ``pts`` (z up) grouped into parts: sections of consecutive slabs that overlap joined, a
    section that overlaps two parts of the slab below (a bracket or a clamp joining them in its slab) cut
    between them, each cell to the nearer (see :func:`slab_sections`)."""
    from ..components import component_labels

    kz, label, sections, n = slab_sections(pts, min_count)
    if n == 0:
        return []
    pairs = []
    prev = None
    for k, lab in enumerate(sections):
        if lab is None:
            prev = None
            continue
        if prev is not None:
            a, b = prev.ravel(), lab.ravel()
            both = (a >= 0) & (b >= 0)
            if both.any():
                key, cnt = np.unique(a[both] * n + b[both], return_counts=True)
                sa, sb = key // n, key % n
                size = np.bincount(np.r_[a[a >= 0], b[b >= 0]], minlength=n)
                ok = cnt >= LINK_SHARE * np.minimum(size[sa], size[sb])
                pairs += list(zip(sa[ok].tolist(), sb[ok].tolist()))
        prev = lab
    comp = component_labels(n, np.array(pairs, dtype=np.int64).reshape(-1, 2))
    part = np.where(label >= 0, comp[np.maximum(label, 0)], -1)
    out = []
    for c in np.unique(part[part >= 0]):
        out.append(np.flatnonzero(part == c))
    return out


#: vertical pipes: radii searched (m), angular sectors and height bins of the coverage test
PIPE_RADII_M = (0.02, 0.065)
PIPE_SECTORS = 8
PIPE_BIN_M = 0.05
PIPE_CELL_M = 0.01
#: a pipe's centre sees points in at least this many sectors in a height bin ...
PIPE_MIN_SECTORS = 6
#: ... over at least this length (m)
PIPE_MIN_LENGTH_M = 0.6


def find_pipes(pts: np.ndarray, max_points: int = 40_000) -> list[tuple[np.ndarray, float, float, float]]:
    """Vertical pipes in ``pts`` (in a frame whose z is the tower's axis): ``(centre xy, radius, z low,
    z high)`` each.  A plan position is a pipe's axis where, in most height bins over
    :data:`PIPE_MIN_LENGTH_M`, points lie all around it (in :data:`PIPE_MIN_SECTORS` of
    :data:`PIPE_SECTORS` directions) at a pipe's radius: a face, an edge or a corner of a body
    surrounds no position so."""
    if len(pts) < 50:
        return []
    p = pts[:: int(np.ceil(len(pts) / max_points))] if len(pts) > max_points else pts
    lo = p[:, :2].min(axis=0) - PIPE_RADII_M[1]
    z0 = p[:, 2].min()
    ncx, ncy = (np.ceil((p[:, :2].max(axis=0) + PIPE_RADII_M[1] - lo) / PIPE_CELL_M).astype(np.int64) + 1)
    nz = int(np.ceil((p[:, 2].max() - z0) / PIPE_BIN_M)) + 1
    r_out = PIPE_RADII_M[1]
    k = int(np.ceil(r_out / PIPE_CELL_M))
    off = np.array([(i, j) for i in range(-k, k + 1) for j in range(-k, k + 1)])
    d = np.hypot(*(off * PIPE_CELL_M).T)
    off = off[(d >= PIPE_RADII_M[0]) & (d <= r_out)]
    cell = np.floor((p[:, :2] - lo) / PIPE_CELL_M).astype(np.int64)
    zb = np.floor((p[:, 2] - z0) / PIPE_BIN_M).astype(np.int64)
    keys = []
    for o in off:  # the point votes for centres at a pipe's radius from it, in the direction it is seen from
        c = cell - o
        ok = (c[:, 0] >= 0) & (c[:, 0] < ncx) & (c[:, 1] >= 0) & (c[:, 1] < ncy)
        sector = int(np.floor((np.arctan2(o[1], o[0]) % (2 * np.pi)) / (2 * np.pi) * PIPE_SECTORS)) % PIPE_SECTORS
        keys.append(((c[ok, 0] * ncy + c[ok, 1]) * nz + zb[ok]) * PIPE_SECTORS + sector)
    keys = np.unique(np.concatenate(keys))
    cz = keys // PIPE_SECTORS  # (centre, height bin) of each distinct sector seen
    ucz, nsec = np.unique(cz, return_counts=True)
    good = ucz[nsec >= PIPE_MIN_SECTORS]
    if not len(good):
        return []
    centre = good // nz
    uc, nbins = np.unique(centre, return_counts=True)
    need = PIPE_MIN_LENGTH_M / PIPE_BIN_M * 0.6
    cand = uc[nbins >= need]
    if not len(cand):
        return []
    score = nbins[nbins >= need]
    out = []
    taken = np.zeros(len(cand), dtype=bool)
    cxy = np.stack([cand // ncy, cand % ncy], axis=1) * PIPE_CELL_M + lo + 0.5 * PIPE_CELL_M
    for j in np.argsort(-score):
        if taken[j]:
            continue
        near = np.hypot(*(cxy - cxy[j]).T) <= 0.05
        taken |= near
        bins = np.sort(good[centre == cand[j]] % nz)
        # the longest run of bins (gaps of up to 3 bins bridged)
        breaks = np.flatnonzero(np.diff(bins) > 4)
        runs = np.split(bins, breaks + 1)
        run = max(runs, key=len)
        if len(run) < need:
            continue
        zlo, zhi = z0 + run[0] * PIPE_BIN_M, z0 + (run[-1] + 1) * PIPE_BIN_M
        sel = (np.hypot(*(pts[:, :2] - cxy[j]).T) <= r_out + 0.01) & (pts[:, 2] >= zlo) & (pts[:, 2] <= zhi)
        rr = np.hypot(*(pts[sel, :2] - cxy[j]).T)
        radius = float(np.median(rr)) if len(rr) else 0.04
        out.append((cxy[j], radius, float(zlo), float(zhi)))
    return out


#: a part cut where its section steps from a pipe's to a body's (:func:`cut_at_step`): slices along it (m) ...
STEP_SLICE_M = 0.05
#: ... the pipe's section (the narrow quarter of the slices' spreads) at most this wide (m: 2-3.5" pipes, the
#: noise about them, a bracket's stub) ...
STEP_PIPE_MAX_M = 0.2
#: ... a body's section this much wider than the pipe's (m) ...
STEP_RISE_M = 0.1
#: ... over this length along it (m: a radio unit, partly hidden), the pipe on at least STEP_PIPE_M of it beside
STEP_BODY_M = (0.2, 0.9)
STEP_PIPE_M = 0.3
#: ... the part standing within this of the vertical (deg): pipe mounts are upright
STEP_MAX_LEAN_DEG = 25.0
#: the pipe's points: within half its section's spread and this of its line (m; a unit's face stands 3 cm off it)
STEP_PIPE_CLEAR_M = 0.01


def cut_at_step(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]] | None:
    """(the body's indexes, its axes, the pipe's indexes below and above it) of ``pts`` cut along their length where
    their section steps from a pipe's (narrow, at most :data:`STEP_PIPE_MAX_M`) to a body's (:data:`STEP_RISE_M`
    wider, over :data:`STEP_BODY_M`): a radio unit behind its panel, in one piece with the pipe it stands on (the
    panel in front boxed apart, the unit keeping a third to a half of its points), whose box takes the pipe's
    section and leaves most of the unit's points out.  The body is the points of its slices off the pipe's line
    (through the narrow slices' middles), on the side of it where most of them lie (a bracket to a panel on the
    other side is not the body's); its axes (rows length, width, depth): the pipe's, across, and from the pipe to
    the body.  None when the part is no upright pipe with a body on it."""
    if len(pts) < 150:
        return None
    c = pts.mean(axis=0)
    vecs = np.linalg.eigh(np.cov((pts - c).T))[1]
    axes = vecs[:, ::-1].T
    if axes[0][2] < 0:
        axes[0] = -axes[0]
    if axes[0][2] < np.cos(np.radians(STEP_MAX_LEAN_DEG)):
        return None
    q = (pts - c) @ axes.T
    t = q[:, 0]
    b = np.floor((t - t.min()) / STEP_SLICE_M).astype(np.int64)
    nb = int(b.max()) + 1
    if nb * STEP_SLICE_M < STEP_BODY_M[0] + STEP_PIPE_M:
        return None
    order = np.argsort(b, kind="stable")
    starts = np.searchsorted(b[order], np.arange(nb + 1))
    w = np.full(nb, np.nan)
    mid = np.full((nb, 2), np.nan)
    for k in range(nb):  # a slice's spread across: the larger of its 5th-95th percentile extents
        s = order[starts[k]:starts[k + 1]]
        if len(s) < 8:
            continue
        lo, hi = np.percentile(q[s, 1:], [5, 95], axis=0)
        w[k] = float(np.max(hi - lo))
        mid[k] = np.median(q[s, 1:], axis=0)
    ok = np.isfinite(w)
    if ok.sum() < 6:
        return None
    pipe_w = float(np.percentile(w[ok], 25))
    if pipe_w > STEP_PIPE_MAX_M:
        return None
    wide = ok & (w >= pipe_w + STEP_RISE_M)
    narrow = ok & (w < pipe_w + 0.5 * STEP_RISE_M)
    # the longest run of wide slices, gaps of one slice bridged
    best, k = None, 0
    while k < nb:
        if not wide[k]:
            k += 1
            continue
        j = k
        while j + 1 < nb and (wide[j + 1] or (j + 2 < nb and wide[j + 2])):
            j += 1 if wide[j + 1] else 2
        if best is None or j - k > best[1] - best[0]:
            best = (k, j)
        k = j + 1
    if best is None or narrow.sum() < 2:
        return None
    k0, k1 = best
    length = (k1 - k0 + 1) * STEP_SLICE_M
    if not (STEP_BODY_M[0] <= length <= STEP_BODY_M[1]):
        return None
    if (narrow[:k0].sum() + narrow[k1 + 1:].sum()) * STEP_SLICE_M < STEP_PIPE_M:
        return None
    tn = t.min() + (np.flatnonzero(narrow) + 0.5) * STEP_SLICE_M
    fit = [np.polyfit(tn, mid[narrow, i], 1) for i in range(2)]
    off = q[:, 1:] - np.stack([np.polyval(fit[i], t) for i in range(2)], axis=1)
    body = (b >= k0) & (b <= k1) & (np.hypot(*off.T) > 0.5 * pipe_w + STEP_PIPE_CLEAR_M)
    if body.sum() < 60:
        return None
    side = off[body].mean(axis=0)
    if np.hypot(*side) <= 0.5 * pipe_w:
        return None  # no side of the pipe: no body mounted on it
    side /= np.hypot(*side)
    body &= off @ side > 0
    up = axes[0] + fit[0][0] * axes[1] + fit[1][0] * axes[2]  # along the pipe's line
    up /= np.linalg.norm(up)
    depth = side[0] * axes[1] + side[1] * axes[2]
    depth -= (depth @ up) * up
    depth /= np.linalg.norm(depth)
    body_axes = np.stack([up, np.cross(depth, up), depth])
    below = ~body & (b < k0)
    return np.flatnonzero(body), body_axes, [np.flatnonzero(m) for m in (below, ~body & ~below) if m.any()]


#: a box's points cut along its length where its section narrows (:func:`section_runs`): slices along it (m) ...
SECTION_SLICE_M = 0.05
#: ... a slice is narrow when its spread across (5th-95th percentile) is under this share of the widest slices'
#: (the 80th percentile of the slices' spreads): a pipe, a clamp or a bracket between two bodies on one pipe, or
#: beyond one's end ...
SECTION_NARROW = 0.55
#: ... holding at least this many points (an occlusion leaves a slice empty or sparse: not narrow, not wide) ...
SECTION_MIN_POINTS = 8
#: ... narrow over at least this (m) along the box: where the section steps from a body to its pipe
SECTION_GAP_M = 0.1


def section_runs(pts: np.ndarray, centre: np.ndarray, axes: np.ndarray) -> list[np.ndarray] | None:
    """The indexes of ``pts`` in each run of wide slices along ``axes[0]`` (rows length, width, depth; about
    ``centre``), where the run is parted from the next, or from the box's end, by :data:`SECTION_GAP_M` of narrow
    slices (:data:`SECTION_NARROW`): a panel and the radio unit below it on one pipe, with the pipe and the brackets
    between them, in one box (2.0-2.6 m for a 1.4-2.0 m panel), or a unit with the pipe and bracket beyond its end.
    The narrow slices' points are in no run.  None when the section never narrows so (one body, or the halves of one
    cut by an occlusion: their slices are empty, not narrow)."""
    if len(pts) < 60:
        return None
    q = (pts - centre) @ axes.T
    t = q[:, 0]
    b = np.floor((t - t.min()) / SECTION_SLICE_M).astype(np.int64)
    nb = int(b.max()) + 1
    if nb < 4:
        return None
    order = np.argsort(b, kind="stable")
    starts = np.searchsorted(b[order], np.arange(nb + 1))
    w = np.full(nb, np.nan)
    for k in range(nb):
        s = order[starts[k]:starts[k + 1]]
        if len(s) >= SECTION_MIN_POINTS:
            lo, hi = np.percentile(q[s, 1], [5, 95])
            w[k] = float(hi - lo)
    ok = np.isfinite(w)
    if ok.sum() < 4:
        return None
    full = float(np.percentile(w[ok], 80))
    narrow = ok & (w < SECTION_NARROW * full)
    wide = ok & ~narrow
    need = int(round(SECTION_GAP_M / SECTION_SLICE_M))
    at = np.flatnonzero(wide)
    if len(at) == 0:
        return None
    runs, start = [], int(at[0])  # runs of wide slices: parted where the slices between two hold `need` narrow ones
    for prev, k in zip(at[:-1], at[1:]):
        if narrow[prev + 1:k].sum() >= need:
            runs.append((start, int(prev)))
            start = int(k)
    runs.append((start, int(at[-1])))
    if not runs:
        return None
    cut = len(runs) > 1 or narrow[:runs[0][0]].sum() >= need or narrow[runs[-1][1] + 1:].sum() >= need
    if not cut:
        return None
    return [np.flatnonzero((b >= k0) & (b <= k1)) for k0, k1 in runs]
