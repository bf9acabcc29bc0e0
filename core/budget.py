"""Memory and work budgets of the skeleton and graph stages, checked before each stage starts.

Every estimate uses sizes known before the stage allocates anything: the
thinning box (the kept voxels' bounding box plus a one-voxel empty border)
and the number of kept voxels for ``skeletonize`` (the thinning and its
repair), the number of skeleton voxels for ``graph``.  Memory is compared
with :func:`~towerskel.core.voxels.memory_limit_bytes` (half the physical
memory; ``TOWERSKEL_MEMORY_LIMIT_GB`` overrides it).  Work is counted in
voxel visits, a count that does not depend on the machine: the thinning
kernel sweeps its whole box once per border direction, six per pass, for
each of its two thinnings, so its work per pass is twelve times the box;
everything else (the repair, the graph) is a fixed number of whole-array
passes and sorts over the voxels, bounded by the memory limit already.  A
box whose sweeps alone exceed :data:`MAX_SWEPT_VOXELS_PER_PASS` is refused
even when it fits in memory.

A refusal is a one-line :class:`~towerskel.core.errors.ParameterError`
naming the stage, what is too big and what to change (a coarser
resolution, a higher threshold: both shrink the box and the voxel counts,
a higher threshold also drops the sparse outlier voxels that stretch the
box).

The bytes per voxel come from the peaks ``tracemalloc`` sees in
``scripts/benchmark_stages.py --memory`` (synthetic frames of 1e3 to 1e5
skeleton voxels and a blurred tower at 1.5 cm): about 100 bytes per kept
voxel for skeletonize on top of one byte per box voxel (the stage keeps a
single dense bool box, freed before the repair: see
:mod:`towerskel.core.skeleton`; it thins in a second box at the same time
only when that box fits the limit as well), about 290 bytes per skeleton voxel for the
graph.  The constants add the thinning kernel's own candidate lists (at most
24 bytes per kept voxel, not traced) and a margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError
from .voxels import _fmt_bytes, _fmt_count, memory_limit_bytes

#: skeletonize: bytes per voxel of the bordered thinning box (one dense bool box; the skeleton stage
#: thins in a second one at the same time only when both fit the memory limit).
SKELETONIZE_BYTES_PER_BOX_VOXEL = 1
#: skeletonize: bytes per kept voxel (keys, piece labels and run pairs of the repair, both
#: skeletons and the graph of the reversed-order one).
SKELETONIZE_BYTES_PER_KEPT_VOXEL = 200
#: graph: bytes per skeleton voxel (neighbour pairs, components, chain order, the lattice).
GRAPH_BYTES_PER_SKELETON_VOXEL = 400
#: The thinning's voxel visits per pass (12 sweeps of the box) above which it is refused:
#: 12 sweeps of a box of 4e9 voxels.
MAX_SWEPT_VOXELS_PER_PASS = 12 * 4_000_000_000


@dataclass(frozen=True)
class StageBudget:
    """What a stage is expected to need: peak bytes and voxel visits (per thinning pass for
    skeletonize; the whole stage for graph)."""

    stage: str
    bytes: int
    work: int

    def as_dict(self) -> dict:
        return {"stage": self.stage, "bytes": int(self.bytes), "work": int(self.work)}


def skeletonize_budget(box_shape, n_kept: int) -> StageBudget:
    """Budget of thinning ``n_kept`` voxels in a box of ``box_shape`` (without its border)."""
    box = math.prod(int(s) + 2 for s in box_shape)
    need = box * SKELETONIZE_BYTES_PER_BOX_VOXEL + int(n_kept) * SKELETONIZE_BYTES_PER_KEPT_VOXEL
    return StageBudget("skeletonize", need, 12 * box)


def graph_budget(n_skeleton: int) -> StageBudget:
    """Budget of building the graph of ``n_skeleton`` skeleton voxels (work: its 13 neighbour
    look-ups per voxel)."""
    n = int(n_skeleton)
    return StageBudget("graph", n * GRAPH_BYTES_PER_SKELETON_VOXEL, 13 * n)


def _fix(resolution: float | None, factor: float) -> str:
    """What to change, with the coarser resolution that would divide the voxel counts by ``factor``."""
    if resolution is not None and factor > 1:
        return (f"use a coarser resolution (at least {resolution * factor ** (1 / 3) * 1.01:.3g} m) "
                "or a higher threshold")
    return "use a coarser resolution or a higher threshold"


def check_skeletonize(box_shape, n_kept: int, resolution: float | None = None, threshold: int | None = None,
                      limit: int | None = None) -> StageBudget:
    """Refuse a thinning whose memory or work is beyond the limits; returns its budget."""
    b = skeletonize_budget(box_shape, n_kept)
    limit = memory_limit_bytes() if limit is None else int(limit)
    dims = "×".join(str(int(s) + 2) for s in box_shape)
    box = b.work // 12
    what = (f"skeletonize: the thinning box of {dims} = {_fmt_count(box)} voxels "
            f"({_fmt_count(int(n_kept))} kept{f' at threshold {threshold}' if threshold is not None else ''})")
    if b.bytes > limit:
        raise ParameterError(f"{what} would need about {_fmt_bytes(b.bytes)} (limit {_fmt_bytes(limit)}); "
                             f"{_fix(resolution, b.bytes / limit)}")
    if b.work > MAX_SWEPT_VOXELS_PER_PASS:
        raise ParameterError(f"{what} is beyond the {_fmt_count(MAX_SWEPT_VOXELS_PER_PASS // 12)} voxels "
                             "the thinning sweeps (twelve times per pass) in reasonable time; "
                             f"{_fix(resolution, b.work / MAX_SWEPT_VOXELS_PER_PASS)}")
    return b


def check_graph(n_skeleton: int, limit: int | None = None) -> StageBudget:
    """Refuse a graph whose memory is beyond the limit; returns its budget."""
    b = graph_budget(n_skeleton)
    limit = memory_limit_bytes() if limit is None else int(limit)
    if b.bytes > limit:
        raise ParameterError(f"graph: {_fmt_count(int(n_skeleton))} skeleton voxels would need about "
                             f"{_fmt_bytes(b.bytes)} (limit {_fmt_bytes(limit)}); {_fix(None, 1.0)}")
    return b


def own_peak_mb() -> float:
    """This process's own peak resident memory in MB (benchmarks and tests report it).

    Linux keeps ``ru_maxrss`` across ``exec``: a child started from a big
    process (a pytest worker, a benchmark driver) reports its parent's peak
    when that is higher than its own.  ``VmHWM`` in ``/proc/self/status`` is
    the process's own high-water mark; elsewhere ``ru_maxrss`` is the answer
    (kB on Linux, bytes on macOS).
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource
    import sys

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1024 / 1024 if sys.platform == "darwin" else peak / 1024
