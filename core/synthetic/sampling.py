"""Sample a noisy, SfM-like point cloud from a ground-truth lattice.

Points lie on the outer surfaces of the members (each member is an angle,
box or tube section of its width, see :mod:`.tower`), jittered by gaussian
noise, with uneven density (falling with height and varying smoothly around
the tower), occlusion gaps (short stretches of some members without points),
fuzzy blobs near members and joints (where SfM smears members against the
sky) and sparse outliers in the bounding box.  Everything is vectorized and
generated in chunks, so 6.2 M points take a few seconds and little memory
beyond the result.  The same seed gives the same cloud.
"""

from __future__ import annotations

import math

import numpy as np

from ..cloud import PointCloud, choose_offset
from ..errors import ParameterError
from ..lattice import Lattice
from .tower import STRUCTURAL_CLASSES, TowerSpec, truth_joints

#: Fallback member sizes when a truth lattice carries no per-member meta (e.g. read from a file).
DEFAULT_WIDTH = {"leg": 0.10, "diagonal": 0.06, "horizontal": 0.07, "plan": 0.05, "other": 0.06, "": 0.06}

_PROFILE_CODE = {"angle": 0, "box": 1, "round": 2}
_CHUNK = 1_000_000

#: Labels returned with ``with_labels=True`` for points not on a member.
LABEL_BLOB, LABEL_OUTLIER, LABEL_GROUND = -1, -2, -3


def _member_geometry(truth: Lattice):
    """Per-edge start, direction, length, width, depth, profile code and (u, v) frame."""
    k = truth.n_edges
    a = truth.nodes[truth.edges[:, 0]]
    b = truth.nodes[truth.edges[:, 1]]
    d = b - a
    length = np.sqrt((d * d).sum(axis=1))
    axis = d / np.maximum(length, 1e-12)[:, None]
    meta = truth.meta or {}
    cls = list(truth.edge_class)
    if len(meta.get("member_width", ())) == k:
        width = np.asarray(meta["member_width"], dtype=np.float64)
        depth = np.asarray(meta.get("member_depth", width), dtype=np.float64)
        prof = np.array([_PROFILE_CODE.get(p, 1) for p in meta.get("member_profile", ["box"] * k)])
        hint = np.asarray(meta.get("member_uhint", np.zeros((k, 3))), dtype=np.float64).reshape(k, 3)
    else:
        width = np.array([DEFAULT_WIDTH.get(c, 0.06) for c in cls])
        depth = width.copy()
        prof = np.array([0 if c in STRUCTURAL_CLASSES else 2 for c in cls])
        hint = np.zeros((k, 3))
    # u: the hint made perpendicular to the axis, else a horizontal (or x) reference
    ref = np.where((np.abs(axis[:, 2]) < 0.9)[:, None], np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]))
    ref = np.where((np.abs(hint).sum(axis=1) > 0)[:, None], hint, ref)
    u = ref - (ref * axis).sum(axis=1)[:, None] * axis
    u /= np.maximum(np.linalg.norm(u, axis=1), 1e-12)[:, None]
    v = np.cross(axis, u)
    return a, d, length, width, depth, prof, u, v


def _profile_uv(s: np.ndarray, code: int, w: np.ndarray, dd: np.ndarray):
    """Section coordinates (pu, pv) of perimeter positions ``s`` in [0, 1) on one profile type.

    0 angle: an equal-leg L whose flanges' centroid sits on the member axis
    (heel at (-w/4, -w/4), flanges 0.1 w thick, outer and inner faces);
    1 box: a w x d rectangle centred on the axis; 2 round: a tube of diameter w.
    """
    if code == 0:
        q = np.minimum((s * 4).astype(np.int8), 3)
        r = s * 4 - q
        heel = -0.25 * w
        inner = heel + 0.1 * w
        along = heel + r * w
        pu = np.choose(q, [along, heel, np.maximum(along, inner), inner])
        pv = np.choose(q, [heel, along, inner, np.maximum(along, inner)])
        return pu, pv
    if code == 1:
        p = s * (2 * (w + dd))
        c1, c2, c3 = w, w + dd, 2 * w + dd
        conds = [p < c1, p < c2, p < c3]
        pu = np.select(conds, [-w / 2 + p, w / 2, w / 2 - (p - c2)], -w / 2)
        pv = np.select(conds, [-dd / 2, -dd / 2 + (p - c1), dd / 2], dd / 2 - (p - c3))
        return pu, pv
    ang = 2 * math.pi * s
    return 0.5 * w * np.cos(ang), 0.5 * w * np.sin(ang)


def _perimeter(code, w, dd):
    return np.where(code == 0, 4 * w, np.where(code == 1, 2 * (w + dd), math.pi * w))


#: generous peak bytes per sampled point (coordinates, labels, temporaries)
SAMPLING_BYTES_PER_POINT = 160


def sample_cloud(
    truth: Lattice,
    n_points: int,
    seed: int = 0,
    noise: float | None = None,
    blob_fraction: float | None = None,
    outlier_fraction: float | None = None,
    ground_fraction: float | None = None,
    gap_fraction: float | None = None,
    gap_length: tuple[float, float] | None = None,
    density_falloff: float | None = None,
    density_variation: float | None = None,
    shuffle: bool = True,
    with_labels: bool = False,
    colors: bool = False,
    source: str = "synthetic tower",
):
    """An SfM-like cloud of ``n_points`` points sampled from ``truth``.

    Parameters left as ``None`` come from the tower's spec (``truth.meta["spec"]``)
    or the :class:`TowerSpec` defaults: ``noise`` (gaussian sigma per axis, m),
    ``blob_fraction``, ``outlier_fraction`` and ``ground_fraction`` (shares of
    the points; ground points lie on a gently rough surface around the base,
    ``ground_margin`` metres beyond the base section),
    ``gap_fraction`` (share of members with one occlusion gap of a length drawn
    from ``gap_length``), ``density_falloff`` (top density = (1 - falloff) x
    ground density), ``density_variation`` (amplitude of the smooth variation
    around the tower).  The cloud is in the truth's global frame (``truth.offset``
    added), with its own local offset chosen by :func:`choose_offset`.

    With ``colors`` the cloud carries RGB like a photogrammetric one: steel
    grey on members (a little darker low down), sky blue-grey in the blobs,
    random colours for outliers.

    Returns a :class:`PointCloud`, or ``(cloud, labels)`` with ``with_labels``:
    ``labels[i]`` is the member (edge index) point ``i`` was sampled from, or
    :data:`LABEL_BLOB` / :data:`LABEL_OUTLIER`.
    """
    n_points = int(n_points)
    if n_points < 1:
        raise ParameterError(f"the cloud needs at least one point, got {n_points}")
    from ..voxels import memory_limit_bytes

    if n_points * SAMPLING_BYTES_PER_POINT > memory_limit_bytes():  # refused up front, not by numpy midway
        most = memory_limit_bytes() // SAMPLING_BYTES_PER_POINT
        raise ParameterError(f"{n_points:.3g} points would need about {n_points * SAMPLING_BYTES_PER_POINT / 1e9:.3g} GB "
                             f"to sample; at most {most:,} fit in this machine's memory limit")
    if truth.n_edges == 0:
        raise ParameterError("the truth lattice has no members to sample")
    spec = TowerSpec.from_dict(truth.meta["spec"]) if "spec" in (truth.meta or {}) else TowerSpec()
    pick = lambda v, name: getattr(spec, name) if v is None else v  # noqa: E731
    noise = float(pick(noise, "noise"))
    blob_fraction = float(pick(blob_fraction, "blob_fraction"))
    outlier_fraction = float(pick(outlier_fraction, "outlier_fraction"))
    ground_fraction = float(pick(ground_fraction, "ground_fraction"))
    gap_fraction = float(pick(gap_fraction, "gap_fraction"))
    gap_length = tuple(pick(gap_length, "gap_length"))
    falloff = float(pick(density_falloff, "density_falloff"))
    variation = float(pick(density_variation, "density_variation"))
    if not noise >= 0 or not min(blob_fraction, outlier_fraction, ground_fraction) >= 0 \
            or not blob_fraction + outlier_fraction + ground_fraction < 1 or not np.isfinite(noise):
        raise ParameterError("noise must be >= 0 and blob + outlier + ground fractions in [0, 1)")
    if not 0 <= falloff < 1 or variation < 0 or not 0 <= gap_fraction <= 1:
        raise ParameterError("density_falloff must lie in [0, 1), density_variation >= 0, gap_fraction in [0, 1]")

    if seed is not None and not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0):
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    a, d, length, width, depth, prof, u, v = _member_geometry(truth)
    k = truth.n_edges
    z0 = truth.nodes[:, 2].min()
    zspan = max(truth.nodes[:, 2].max() - z0, 1e-9)
    centre = 0.5 * (truth.nodes.min(axis=0) + truth.nodes.max(axis=0))
    phase = rng.uniform(0, 2 * math.pi)

    # occlusion gaps: one stretch per chosen member, at most 30 % of its length, away from its ends
    gap_lo = np.full(k, np.inf)
    gap_hi = np.full(k, -np.inf)
    chosen = rng.random(k) < gap_fraction
    glen = np.minimum(rng.uniform(gap_length[0], gap_length[1], k), 0.3 * length)
    gstart = rng.uniform(0.15, 0.85, k) * length - glen / 2
    gap_lo[chosen] = (gstart / np.maximum(length, 1e-12))[chosen]
    gap_hi[chosen] = ((gstart + glen) / np.maximum(length, 1e-12))[chosen]

    n_outlier = int(round(n_points * outlier_fraction))
    n_blob = int(round(n_points * blob_fraction))
    n_ground = int(round(n_points * ground_fraction))
    n_surface = n_points - n_outlier - n_blob - n_ground
    xyz = np.empty((n_points, 3), dtype=np.float64)
    labels = np.empty(n_points, dtype=np.int32) if (with_labels or colors) else None

    # ---- member surfaces.  Members are drawn in proportion to surface area x mean density
    # (minus their gap); along a member, points are thinned against the density field
    # relative to its maximum on that member, so few candidates are wasted.
    cx, cy = centre[0], centre[1]
    cphi, sphi = math.cos(phase), math.sin(phase)

    def density(x, y, z):
        dens = 1.0 - falloff * np.clip((z - z0) / zspan, 0, 1)
        if variation > 0:
            dx, dy = x - cx, y - cy
            r = np.maximum(np.sqrt(dx * dx + dy * dy), 1e-9)
            dens = dens * (1.0 + variation * (dx * cphi + dy * sphi) / r) / (1.0 + variation)
        return dens

    ts = np.linspace(0.0, 1.0, 9)
    probe = a[:, None, :] + ts[None, :, None] * d[:, None, :]
    pd_ = density(probe[..., 0], probe[..., 1], probe[..., 2])
    dmax = np.maximum(pd_.max(axis=1), 1e-9)
    gap_share = np.clip(np.where(np.isfinite(gap_lo), gap_hi - gap_lo, 0.0), 0, 1)
    weight = length * _perimeter(prof, width, depth) * pd_.mean(axis=1) * (1.0 - gap_share)
    if weight.sum() <= 0:
        raise ParameterError("the truth lattice's members have no length to sample")
    order = np.argsort(prof, kind="stable")  # members grouped by profile: contiguous slices below
    p_order = weight[order] / weight.sum()
    have, accept_rate = 0, 0.9
    while have < n_surface:
        need = n_surface - have
        m = int(min(_CHUNK, need / max(accept_rate, 0.05) * 1.02 + 256))
        e = np.repeat(order, rng.multinomial(m, p_order))
        t = rng.random(m, dtype=np.float32).astype(np.float64)
        keep = (t < gap_lo[e]) | (t > gap_hi[e])
        px = a[e, 0] + t * d[e, 0]
        py = a[e, 1] + t * d[e, 1]
        pz = a[e, 2] + t * d[e, 2]
        keep &= rng.random(m, dtype=np.float32) * dmax[e] < density(px, py, pz)
        accept_rate = max(float(keep.mean()), 0.01)
        idx = np.flatnonzero(keep)
        if len(idx) > need:  # drop a random surplus (candidates are grouped by member: never cut the tail)
            idx = np.sort(rng.choice(idx, need, replace=False))
        e, t, n_new = e[idx], t[idx], len(idx)
        s_ = rng.random(n_new, dtype=np.float32).astype(np.float64)
        pu = np.empty(n_new)
        pv = np.empty(n_new)
        codes = prof[e]
        bounds = np.searchsorted(codes, [0, 1, 2, 3])
        for c in range(3):
            sl = slice(bounds[c], bounds[c + 1])
            if sl.start < sl.stop:
                pu[sl], pv[sl] = _profile_uv(s_[sl], c, width[e[sl]], depth[e[sl]])
        out = xyz[have:have + n_new]
        out[:, 0] = px[idx]
        out[:, 1] = py[idx]
        out[:, 2] = pz[idx]
        out += pu[:, None] * u[e]
        out += pv[:, None] * v[e]
        if noise > 0:
            jitter = rng.standard_normal((n_new, 3), dtype=np.float32)
            jitter *= np.float32(noise)
            out += jitter
        if labels is not None:
            labels[have:have + n_new] = e
        have += n_new

    # ---- fuzzy blobs: near joints (40 %) and along members, more of them high up
    if n_blob:
        total = float(length[np.isin(np.array(truth.edge_class, dtype=object), STRUCTURAL_CLASSES)].sum() or length.sum())
        nb = int(max(1, min(n_blob // 20 + 1, round(total / 2.5))))
        at_node = rng.random(nb) < 0.4
        centres = np.empty((nb, 3))
        joints = truth_joints(truth)
        if len(joints) == 0:
            joints = np.arange(truth.n_nodes)
        jw = 0.4 + (truth.nodes[joints, 2] - z0) / zspan
        jn = joints[np.searchsorted(np.cumsum(jw), rng.random(nb) * jw.sum(), side="right").clip(0, len(joints) - 1)]
        mid_z = (a[:, 2] + 0.5 * d[:, 2] - z0) / zspan
        mw = length * (0.4 + mid_z)
        me = np.searchsorted(np.cumsum(mw), rng.random(nb) * mw.sum(), side="right").clip(0, k - 1)
        ang = rng.uniform(0, 2 * math.pi, nb)
        off = (0.5 * width[me] + rng.uniform(0.0, 0.06, nb))
        along = a[me] + rng.random(nb)[:, None] * d[me]
        along += off[:, None] * (np.cos(ang)[:, None] * u[me] + np.sin(ang)[:, None] * v[me])
        centres[:] = along
        centres[at_node] = truth.nodes[jn[at_node]] + rng.normal(0, 0.04, (int(at_node.sum()), 3))
        sizes = rng.multinomial(n_blob, _norm(rng.gamma(2.0, 1.0, nb)))
        which = np.repeat(np.arange(nb), sizes)
        sigma = rng.uniform(0.015, 0.05, nb)[:, None] * rng.uniform(0.6, 1.4, (nb, 3))
        xyz[n_surface:n_surface + n_blob] = centres[which] + rng.normal(0.0, 1.0, (n_blob, 3)) * sigma[which]
        if labels is not None:
            labels[n_surface:n_surface + n_blob] = LABEL_BLOB

    # ---- ground: a rough, gently undulating patch around the base, in the base's plane
    if n_ground:
        legs_low = truth.nodes[truth.nodes[:, 2] < z0 + 0.3]  # the base (a tilted base is not level)
        c0 = 0.5 * (legs_low.min(axis=0) + legs_low.max(axis=0)) if len(legs_low) else centre
        half = 0.5 * np.ptp(legs_low[:, :2], axis=0) + spec.ground_margin if len(legs_low) else np.array([4.0, 4.0])
        gx = c0[0] + (2 * rng.random(n_ground) - 1) * half[0]
        gy = c0[1] + (2 * rng.random(n_ground) - 1) * half[1]
        k1, k2 = rng.uniform(0.3, 0.8, 2)
        gz = z0 + 0.04 * np.sin(k1 * gx + 1.0) * np.cos(k2 * gy) + rng.normal(0.0, max(noise, 0.01) * 1.5, n_ground)
        s0 = n_surface + n_blob
        xyz[s0:s0 + n_ground, 0], xyz[s0:s0 + n_ground, 1], xyz[s0:s0 + n_ground, 2] = gx, gy, gz
        if labels is not None:
            labels[s0:s0 + n_ground] = LABEL_GROUND

    # ---- sparse outliers in the bounding box (1 m margin)
    if n_outlier:
        lo = truth.nodes.min(axis=0) - 1.0
        hi = truth.nodes.max(axis=0) + 1.0
        xyz[n_points - n_outlier:] = lo + rng.random((n_outlier, 3)) * (hi - lo)
        if labels is not None:
            labels[n_points - n_outlier:] = LABEL_OUTLIER

    if shuffle:
        _shuffle(xyz, labels, n_surface, rng)

    rgb = None
    if colors:
        shade = rng.integers(-25, 26, n_points, dtype=np.int16)
        height = (np.clip((xyz[:, 2] - z0) / zspan, 0, 1) * 30).astype(np.int16)
        grey = (125 + height + shade).astype(np.int16)
        rgb = np.stack([grey, grey + 3, grey + 8], axis=1)
        blob = labels == LABEL_BLOB
        rgb[blob] = np.array([170, 190, 215], dtype=np.int16) + shade[blob, None]
        ground = labels == LABEL_GROUND
        rgb[ground] = np.array([105, 100, 70], dtype=np.int16) + shade[ground, None]
        out = labels == LABEL_OUTLIER
        rgb[out] = rng.integers(0, 256, (int(out.sum()), 3), dtype=np.int16)
        rgb = np.clip(rgb, 0, 255).astype(np.uint8)
        if not with_labels:
            labels = None

    # the cloud's offset from a box that surely holds every point (outliers reach 1 m beyond the
    # truth; members, blobs and jitter far less), so 6 M points need not be scanned
    origin = truth.offset
    margin = 1.0 + float(width.max()) + 10 * noise + (spec.ground_margin if n_ground else 0.0)
    lo = truth.nodes.min(axis=0) - margin + origin
    hi = truth.nodes.max(axis=0) + margin + origin
    offset = choose_offset(np.stack([lo, hi]))
    shift = origin - offset
    if np.any(shift != 0):
        xyz += shift
    cloud = PointCloud(xyz=xyz, offset=offset, source=source, colors=rgb)
    return (cloud, labels) if with_labels else cloud


def _shuffle(xyz: np.ndarray, labels, n_surface: int, rng, block: int = _CHUNK) -> None:
    """Mix the points in place, so that any stretch of the cloud is a fair sample of it.

    Every chunk of surface points already covers all members, so a global
    permutation (slow: cache misses over 6 M rows) is not needed: the blob and
    outlier points at the end are swapped into uniformly random places, then
    each block of ``block`` points is permuted.
    """
    n = len(xyz)
    n_extra = n - n_surface
    if n_extra and n_surface:
        pos = rng.permutation(np.unique(rng.integers(0, n_surface, n_extra)))  # unsorted: blobs and outliers alike
        src = np.arange(n_surface, n_surface + len(pos))
        tmp = xyz[pos].copy()
        xyz[pos] = xyz[src]
        xyz[src] = tmp
        if labels is not None:
            lt = labels[pos].copy()
            labels[pos] = labels[src]
            labels[src] = lt
    for s in range(0, n, block):
        perm = rng.permutation(min(block, n - s)) + s
        xyz[s:s + len(perm)] = xyz[perm]
        if labels is not None:
            labels[s:s + len(perm)] = labels[perm]


def _norm(w: np.ndarray) -> np.ndarray:
    return w / w.sum()
