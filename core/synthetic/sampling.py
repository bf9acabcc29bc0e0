"""Sample a noisy, SfM-like point cloud from a ground-truth lattice.

Points lie on the outer surfaces of the members (each member is an angle,
box or tube section of its width, see :mod:`.members`), jittered by gaussian
noise, with uneven density (falling with height and varying smoothly around
the tower), occlusion gaps (short stretches of some members without points),
see :mod:`.surfaces`; fuzzy blobs near members and joints (where SfM smears
members against the sky), an optional ground patch and sparse outliers in
the bounding box, see :mod:`.clutter`; optionally a minimum point spacing
(as in a dense cloud subsampled by space), see :mod:`.spacing`.  Everything is vectorized and
generated in chunks, so 6.2 M points take a few seconds and little memory
beyond the result.  The same seed gives the same cloud.

:func:`sample_cloud` resolves the options, then fills one array part by
part in a fixed order (surfaces, blobs, ground, outliers), mixes it, adds
colours and places the cloud in the truth's global frame.  The random
generator is used in that order, so each part's draws are reproducible.
"""

from __future__ import annotations

import math
import numpy as np

from ..cloud import PointCloud, choose_offset
from ..errors import ParameterError
from ..lattice import Lattice
from .clutter import Blobs, sample_ground, sample_outliers, sample_vegetation
from .members import member_geometry
from .spacing import SpacedFill
from .surfaces import CHUNK, DensityField, OverlapMerge, occlusion_gaps, sample_surfaces
from .tower import CLOUD_FIELDS, TowerSpec

#: Labels returned with ``with_labels=True`` for points not on a member (LABEL_APPLIANCE: on an appliance's
#: body, see :mod:`.appliances`).
LABEL_BLOB, LABEL_OUTLIER, LABEL_GROUND, LABEL_VEGETATION, LABEL_APPLIANCE = -1, -2, -3, -4, -5

#: Peak bytes per point while sampling, with a margin: coordinates and the chunks' temporaries (60 M
#: points measured at 1.6 GB), colours (60 M: 3.2 GB in all), per-point labels, and a minimum spacing
#: (its candidate rounds: about 150 B per point); ground and vegetation points need more temporaries.
BYTES_PER_POINT = 40
BYTES_PER_POINT_COLOURS = 40
BYTES_PER_POINT_LABELS = 8
BYTES_PER_POINT_SPACING = 160
BYTES_PER_CLUTTER_POINT = 48


def resolve_options(truth: Lattice, **given) -> TowerSpec:
    """The tower's spec (from ``truth.meta["spec"]``, else the defaults) with the cloud options
    in ``given`` that are not ``None`` put in; checked as every spec is."""
    spec = TowerSpec.from_dict(truth.meta["spec"]) if "spec" in (truth.meta or {}) else TowerSpec()
    unknown = sorted(set(given) - set(CLOUD_FIELDS))
    if unknown:
        raise ParameterError(f"unknown cloud option(s): {', '.join(unknown)}; choose from {', '.join(CLOUD_FIELDS)}")
    changes = {k: v for k, v in given.items() if v is not None}
    return spec.with_(**changes) if changes else spec


def sampling_bytes(n_points: int, o: TowerSpec, colors: bool = False, labels: bool = False) -> int:
    """Peak memory (bytes) that sampling ``n_points`` with options ``o`` plans for."""
    per = BYTES_PER_POINT + (BYTES_PER_POINT_COLOURS if colors else 0) + (BYTES_PER_POINT_LABELS if labels else 0)
    per += BYTES_PER_POINT_SPACING if o.spacing > 0 else 0
    per += BYTES_PER_CLUTTER_POINT * (o.ground_fraction + o.vegetation_fraction)
    return int(n_points * per)


def _check_point_count(n_points) -> int:
    """``n_points`` as an int, refused when < 1."""
    n_points = int(n_points)
    if n_points < 1:
        raise ParameterError(f"the cloud needs at least one point, got {n_points}")
    return n_points


def _check_memory(n_points: int, o: TowerSpec, colors: bool, labels: bool) -> None:
    """Refused up front (not by numpy midway) when sampling would not fit the memory limit."""
    from ..voxels import memory_limit_bytes

    need = sampling_bytes(n_points, o, colors, labels)
    limit = memory_limit_bytes()
    if need > limit:
        most = int(limit / (need / n_points))
        raise ParameterError(f"{n_points:.3g} points would need about {need / 1e9:.3g} GB to sample; at most "
                             f"{most:,} fit in this machine's memory limit ({limit / 1e9:.3g} GB)")


def _check_seed(seed) -> None:
    if seed is not None and not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0):
        raise ParameterError(f"seed must be a whole number >= 0, got {seed!r}")


def _split_counts(n_points: int, o: TowerSpec) -> tuple[int, int, int, int, int]:
    """Points on surfaces, in blobs, on the ground, in vegetation and outliers (the order they fill the array)."""
    n_outlier = int(round(n_points * o.outlier_fraction))
    n_blob = int(round(n_points * o.blob_fraction))
    n_ground = int(round(n_points * o.ground_fraction))
    n_veg = int(round(n_points * o.vegetation_fraction))
    return n_points - n_outlier - n_blob - n_ground - n_veg, n_blob, n_ground, n_veg, n_outlier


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
    **options,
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
    around the tower).  ``options`` sets any other cloud field of the spec
    (:data:`.tower.CLOUD_FIELDS`), e.g. ``spacing`` (at most one member or
    blob point per cube of that side, see :class:`.spacing.SpacedFill`),
    ``merge_overlaps`` (members overlapping at a joint get the density of one
    surface, see :class:`.surfaces.OverlapMerge`), ``fuzz_fraction`` /
    ``fuzz_sigma``, ``blob_sigma`` / ``blob_offset`` / ``blob_spacing``,
    ``outlier_margin``.  The cloud is in the truth's global frame
    (``truth.offset`` added), with its own local offset chosen by
    :func:`choose_offset`.

    With ``colors`` the cloud carries RGB like a photogrammetric one: steel
    grey on members (a little darker low down), sky blue-grey in the blobs,
    random colours for outliers.

    Returns a :class:`PointCloud`, or ``(cloud, labels)`` with ``with_labels``:
    ``labels[i]`` is the member (edge index) point ``i`` was sampled from, or
    :data:`LABEL_BLOB` / :data:`LABEL_OUTLIER` / :data:`LABEL_GROUND` /
    :data:`LABEL_VEGETATION`.
    """
    n_points = _check_point_count(n_points)
    if truth.n_edges == 0:
        raise ParameterError("the truth lattice has no members to sample")
    o = resolve_options(truth, noise=noise, blob_fraction=blob_fraction, outlier_fraction=outlier_fraction,
                        ground_fraction=ground_fraction, gap_fraction=gap_fraction, gap_length=gap_length,
                        density_falloff=density_falloff, density_variation=density_variation, **options)
    _check_memory(n_points, o, colors, with_labels or colors)
    _check_seed(seed)
    rng = np.random.default_rng(seed)
    geom = member_geometry(truth)
    z0 = truth.nodes[:, 2].min()
    zspan = max(truth.nodes[:, 2].max() - z0, 1e-9)
    centre = 0.5 * (truth.nodes.min(axis=0) + truth.nodes.max(axis=0))
    density = DensityField(z0, zspan, centre, o.density_falloff, o.density_variation, rng.uniform(0, 2 * math.pi))
    gap_lo, gap_hi = occlusion_gaps(rng, geom.length, o.gap_fraction, o.gap_length)

    n_surface, n_blob, n_ground, n_veg, n_outlier = _split_counts(n_points, o)
    shells, n_shell = _appliance_part(truth, geom, density, gap_lo, gap_hi, rng, o, n_surface)
    xyz = np.empty((n_points, 3), dtype=np.float64)
    labels = np.empty(n_points, dtype=np.int32) if (with_labels or colors) else None
    merge = OverlapMerge(truth, geom) if o.merge_overlaps else None
    spaced = SpacedFill(o.spacing, truth.nodes.min(axis=0) - 2.0 - 12 * o.noise - float(geom.width.max())) \
        if o.spacing > 0 else None  # members and blobs share one grid of cubes, each holding at most one point

    def draw_members(out, lab):
        sample_surfaces(rng, geom, density, gap_lo, gap_hi, o.noise, out, lab, merge, (o.fuzz_fraction, o.fuzz_sigma))

    part = _Parts(xyz, labels)
    _fill(spaced, rng, draw_members, *part.take(n_surface - n_shell), "members")
    if n_shell:
        _fill(spaced, rng, lambda out, _: shells.draw(rng, out, o.noise, (o.fuzz_fraction, o.fuzz_sigma)),
              *part.take(n_shell, LABEL_APPLIANCE), "appliances")
    if n_blob:
        blobs = Blobs(rng, truth, geom, z0, zspan, o.blob_sigma, o.blob_spacing, o.blob_offset, n_blob)
        _fill(spaced, rng, lambda out, _: blobs.draw(rng, out), *part.take(n_blob, LABEL_BLOB), "blobs")
    if n_ground:
        sample_ground(rng, truth, z0, centre, o.ground_margin, o.noise, part.take(n_ground, LABEL_GROUND)[0])
    if n_veg:
        sample_vegetation(rng, truth, z0, o.vegetation_height, part.take(n_veg, LABEL_VEGETATION)[0])
    if n_outlier:
        sample_outliers(rng, truth, o.outlier_margin, part.take(n_outlier, LABEL_OUTLIER)[0])

    if shuffle:
        _shuffle(xyz, labels, n_surface - n_shell, rng)
    rgb = _colours(rng, xyz, labels, z0, zspan) if colors else None
    if colors and not with_labels:
        labels = None

    origin = truth.offset
    offset = _cloud_offset(truth, float(geom.width.max()), o, bool(n_ground), bool(n_veg))
    shift = origin - offset
    if np.any(shift != 0):
        xyz += shift
    if o.quantize > 0:
        _quantize(xyz, offset, o.quantize)
    cloud = PointCloud(xyz=xyz, offset=offset, source=source, colors=rgb)
    return (cloud, labels) if with_labels else cloud


def _appliance_part(truth: Lattice, geom, density, gap_lo, gap_hi, rng, o: TowerSpec, n_surface: int):
    """(the appliances' :class:`~.appliances.Shells`, their share of the ``n_surface`` surface points): by
    area x density against the members'; (None, 0) for a truth without appliance bodies (the generator's
    draws are then those of a tower without appliances)."""
    if not (truth.meta or {}).get("appliances"):
        return None, 0
    from .appliances import appliance_shells
    from .surfaces import member_weights

    shells = appliance_shells(truth, density, rng, o.gap_fraction, o.gap_length)
    if shells is None:
        return None, 0
    wm = float(member_weights(geom, density, gap_lo, gap_hi)[0].sum())
    ws = shells.total_weight
    return shells, int(round(n_surface * ws / (wm + ws)))


class _Parts:
    """Consecutive slices of the cloud's arrays, one per part, labelled as they are taken."""

    def __init__(self, xyz: np.ndarray, labels: np.ndarray | None):
        self.xyz, self.labels, self.start = xyz, labels, 0

    def take(self, count: int, label: int | None = None):
        """The next ``count`` rows: (xyz view, labels view or None); non-member parts get ``label``."""
        sl = slice(self.start, self.start + count)
        self.start += count
        lab = None if self.labels is None else self.labels[sl]
        if lab is not None and label is not None:
            lab[:] = label
        return self.xyz[sl], (lab if label is None else None)


def _fill(spaced: SpacedFill | None, rng, draw, out: np.ndarray, labels: np.ndarray | None, what: str) -> None:
    """``draw(out, labels)`` once, or through ``spaced`` (at most one point per cube)."""
    if spaced is None:
        draw(out, labels)
    else:
        spaced.fill(rng, draw, out, labels, what)


def _quantize(xyz: np.ndarray, offset: np.ndarray, quantum: float, block: int = CHUNK) -> None:
    """Round the global coordinates (``xyz + offset``) to multiples of ``quantum`` in place, block by block
    (as LAS stores them: integers times a scale)."""
    for s in range(0, len(xyz), block):
        g = xyz[s:s + block] + offset
        np.round(g / quantum, out=g)
        g *= quantum
        g -= offset
        xyz[s:s + block] = g


def _cloud_offset(truth: Lattice, max_width: float, o: TowerSpec, ground: bool, vegetation: bool = False) -> np.ndarray:
    """The cloud's offset from a box that surely holds every point (outliers reach ``outlier_margin``
    beyond the truth; members, blobs and jitter less than 1 m), so 6 M points need not be scanned."""
    margin = max(1.0, o.outlier_margin) + max_width + 10 * o.noise + (o.ground_margin if ground else 0.0) \
        + (2.5 if vegetation else 0.0)
    lo = truth.nodes.min(axis=0) - margin + truth.offset
    hi = truth.nodes.max(axis=0) + margin + truth.offset
    return choose_offset(np.stack([lo, hi]))


def _colours(rng: np.random.Generator, xyz: np.ndarray, labels: np.ndarray, z0: float, zspan: float) -> np.ndarray:
    """RGB like a photogrammetric cloud: steel grey on members (a little darker low down),
    sky blue-grey in the blobs, earth on the ground, green leaves, random colours for outliers."""
    n_points = len(xyz)
    shade = rng.integers(-25, 26, n_points, dtype=np.int16)
    height = (np.clip((xyz[:, 2] - z0) / zspan, 0, 1) * 30).astype(np.int16)
    grey = (125 + height + shade).astype(np.int16)
    rgb = np.stack([grey, grey + 3, grey + 8], axis=1)
    blob = labels == LABEL_BLOB
    rgb[blob] = np.array([170, 190, 215], dtype=np.int16) + shade[blob, None]
    ground = labels == LABEL_GROUND
    rgb[ground] = np.array([105, 100, 70], dtype=np.int16) + shade[ground, None]
    leaves = labels == LABEL_VEGETATION
    rgb[leaves] = np.array([70, 115, 45], dtype=np.int16) + shade[leaves, None]
    body = labels == LABEL_APPLIANCE  # radomes and housings: light grey
    rgb[body] = np.array([200, 202, 205], dtype=np.int16) + shade[body, None]
    out = labels == LABEL_OUTLIER
    rgb[out] = rng.integers(0, 256, (int(out.sum()), 3), dtype=np.int16)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def _shuffle(xyz: np.ndarray, labels, n_surface: int, rng, block: int = CHUNK) -> None:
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
