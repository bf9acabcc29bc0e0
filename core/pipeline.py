"""The method end to end: cloud -> voxels -> filter -> skeleton -> graph.

:func:`run_pipeline` runs the four stages in order, timing each and calling
``progress(stage, 0.0)`` / ``progress(stage, 1.0)`` around it (stages:
``voxelize``, ``filter``, ``skeletonize``, ``graph``); a :class:`Cancelled`
raised by the callback propagates.  The result holds every statistic of the
method and the raw skeleton graph as a :class:`Lattice` in the cloud's local
coordinates (its offset is the cloud's).

Input rules: a cloud with fewer than :data:`MIN_GRAPH_POINTS` points is refused
with a :class:`TowerSkelError` (no graph can come of it).  A run that ends
with an empty volume or an empty skeleton (threshold above the largest
count, a cloud too sparse for the resolution) is *not* an error: the result
carries an empty lattice and a warning saying why.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from .cloud import PointCloud
from .errors import ParameterError, TowerSkelError, about
from .graph import SkeletonGraph, graph_to_lattice, skeleton_graph
from .lattice import NODE_END, NODE_JUNCTION, Lattice
from .progress import ProgressFn, StageTimer
from .report import json_safe
from .skeleton import Skeleton, skeletonize_voxels
from .stats import FilterStats, GraphStats, SkeletonStats, VoxelStats
from .voxels import FilteredVoxels, VoxelGrid, check_resolution, check_threshold, voxelize

#: A graph needs at least this many points (two end nodes).  Readers ask for more
#: (``towerskel.core.io.MIN_POINTS``, adjustable per call); this is the pipeline's own floor.
MIN_GRAPH_POINTS = 2

STAGES = ("voxelize", "filter", "skeletonize", "graph")


@dataclass
class PipelineParams:
    """Parameters of the method.

    resolution: voxel side r in metres.
    threshold: minimum points for a voxel to be kept (0 and 1 keep every occupied voxel).
    min_branch_length: Skel2Graph3D's THR, in voxels; 0 keeps every branch.
    resolution / threshold None: chosen from the cloud (towerskel.core.autoparams).
    clean: also build the clean lattice (towerskel.core.clean) into ``result.clean_lattice``;
    clean_params: a ``CleanParams`` (None: the defaults).
    min_part_extent, min_part_points: noise removal after the threshold — parts of the kept voxels
    (26-connected) shorter than this many metres (bounding-box diagonal) or holding fewer points are
    dropped before thinning (0: off, the method as published).
    """

    resolution: float | None = 0.05
    threshold: int | None = 1
    min_branch_length: int = 0
    clean: bool = False
    clean_params: Any = None
    min_part_extent: float = 0.0
    min_part_points: int = 0

    def validate(self) -> "PipelineParams":
        if self.resolution is not None:
            self.resolution = check_resolution(self.resolution)
        if self.threshold is not None:
            self.threshold = check_threshold(self.threshold)
        mbl = self.min_branch_length
        try:
            ok = float(mbl) == int(mbl) and int(mbl) >= 0
        except (TypeError, ValueError, OverflowError):  # also NaN and inf
            ok = False
        if not ok:
            raise ParameterError(f"min_branch_length must be a whole number of voxels >= 0, got {mbl!r}")
        self.min_branch_length = int(mbl)
        for name in ("min_part_extent", "min_part_points"):
            v = getattr(self, name)
            try:
                ok = 0 <= float(v) < float("inf")
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ParameterError(f"{name} must be a number >= 0, got {v!r}")
        self.min_part_extent = float(self.min_part_extent)
        self.min_part_points = int(self.min_part_points)
        return self

    def as_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "clean_params"
             and not (k in ("min_part_extent", "min_part_points") and not v)}
        if self.clean_params is not None:
            d["clean_params"] = self.clean_params.as_dict()
        return d


@dataclass
class PipelineResult:
    params: PipelineParams
    voxel_stats: VoxelStats
    filter_stats: FilterStats
    lattice: Lattice
    timings: dict = field(default_factory=dict)  # stage -> seconds
    warnings: list = field(default_factory=list)
    skeleton_stats: SkeletonStats = field(default_factory=SkeletonStats.empty)
    noise_stats: Any = None  # PartRemoval, when parts were removed before thinning
    graph_stats: GraphStats | None = None
    source: str = ""
    n_points: int = 0
    offset: Any = None
    # intermediate products, for callers that want to look deeper (not in the report)
    grid: VoxelGrid | None = field(default=None, repr=False)
    filtered: FilteredVoxels | None = field(default=None, repr=False)  # what went into the thinning
    skeleton: Skeleton | None = field(default=None, repr=False)
    graph: SkeletonGraph | None = field(default=None, repr=False)
    clean_lattice: Lattice | None = None  # with params.clean
    auto: dict | None = None  # automatic parameters: resolution, threshold, reason, measurements

    @property
    def n_nodes(self) -> int:
        return self.lattice.n_nodes

    @property
    def n_beams(self) -> int:
        return self.lattice.n_edges

    def report(self) -> dict:
        """Every statistic and the seconds per stage, as plain JSON-able values."""
        return json_safe({
            "source": self.source,
            "points": self.n_points,
            "offset": None if self.offset is None else list(np.asarray(self.offset, dtype=float)),
            "params": self.params.as_dict(),
            "voxels": self.voxel_stats.as_dict(),
            "filter": self.filter_stats.as_dict(),
            **({"noise": self.noise_stats.as_dict()} if self.noise_stats is not None else {}),
            "skeleton": self.skeleton_stats.as_dict(),
            "graph": self.graph_stats.as_dict() if self.graph_stats is not None else {},
            "timings": self.timings,
            "total_seconds": sum(self.timings.values()),
            "warnings": list(self.warnings),
            **({"auto": self.auto} if self.auto else {}),
            **({"clean": {"nodes": self.clean_lattice.n_nodes, "beams": self.clean_lattice.n_edges,
                          "stats": self.clean_lattice.meta.get("clean_stats", {})}}
               if self.clean_lattice is not None else {}),
        })


@dataclass
class StageResults:
    """What filter -> skeletonize -> graph made of one grid at one threshold."""

    filtered: FilteredVoxels
    filter_stats: FilterStats
    noise: Any  # PartRemoval or None
    skeleton: Skeleton | None
    graph: SkeletonGraph | None
    lattice: Lattice
    warnings: list


def check_cloud(cloud: PointCloud) -> None:
    if len(cloud) < MIN_GRAPH_POINTS:
        raise TowerSkelError(f"the cloud has {len(cloud)} point(s); a graph needs at least {MIN_GRAPH_POINTS}",
                             path=cloud.source or None)


def skeleton_stats(skel: Skeleton) -> SkeletonStats:
    return SkeletonStats(skeleton_voxels=skel.n_voxels, box=tuple(int(v) for v in skel.box_shape),
                         restored_pieces=int(skel.restored_pieces), grafted_branches=int(skel.grafted_branches))


def graph_from_skeleton(grid: VoxelGrid, skel: Skeleton, min_branch_length: int, offset, meta: dict
                        ) -> tuple[SkeletonGraph, Lattice]:
    """Skel2Graph3D graph of ``skel`` placed at the centres of mass of the points in its voxels."""
    sg = skeleton_graph(skel.ijk, min_branch_length, presorted=True)
    act = grid.active_index(sg.ijk)
    if len(act) and act.min() < 0:
        raise AssertionError("a skeleton voxel holds no point")
    lat = graph_to_lattice(sg, grid.sums_of(act), grid.counts[act], offset=offset, meta=meta)
    return sg, lat


def graph_stats(lattice: Lattice) -> GraphStats:
    deg = lattice.degree()
    kinds = lattice.node_kind
    meta = {key: int(lattice.meta.get(f"graph_{key}", 0))
            for key in ("isolated_voxels", "ignored_loops", "self_loops", "pruned_branches")}
    return GraphStats(
        nodes=lattice.n_nodes,
        beams=lattice.n_edges,
        end_nodes=int((kinds == NODE_END).sum()),
        junction_nodes=int((kinds == NODE_JUNCTION).sum()),
        nodes_without_beams=int((deg == 0).sum()),
        beam_voxels=int(lattice.edge_voxels.sum()),
        total_path_length_m=float(lattice.path_lengths().sum()) if lattice.n_edges else 0.0,
        **meta,
    )


def empty_warnings(filtered: FilteredVoxels, skel: Skeleton | None, lattice: Lattice | None,
                   noise=None) -> list[str]:
    g = filtered.grid
    if filtered.n_kept == 0 and noise is not None and noise.voxels_removed:
        return [f"every part of the kept voxels is shorter than {noise.min_extent:g} m or holds fewer than "
                f"{noise.min_points} points: "
                "all removed as noise and the graph is empty; lower the noise removal (--min-part) or the threshold"]
    if filtered.n_kept == 0:
        mx = int(g.counts.max()) if g.n_active else 0
        return [f"threshold {filtered.threshold} is above the largest voxel count ({mx} points): "
                f"no voxel is kept and the graph is empty; use a threshold of at most {mx}"]
    out = []
    if lattice is not None and lattice.n_edges == 0:
        if g.n_active == 1:
            out.append(f"all points fall in one voxel of {g.resolution:g} m (grid {'x'.join(map(str, g.dims))}): "
                       "no beams; use a finer resolution")
        else:
            nv = 0 if skel is None else skel.n_voxels
            out.append(f"the skeleton ({nv} voxel{'' if nv == 1 else 's'}) gave no beams: "
                       "the kept voxels are too few or too scattered at this resolution and threshold")
    if lattice is not None:
        loops = int(lattice.meta.get("graph_ignored_loops", 0))
        if loops:
            out.append(f"{loops} closed loop(s) of skeleton voxels without a junction were ignored "
                       "(as Skel2Graph3D does)")
    return out


def run_stages(grid: VoxelGrid, params: PipelineParams, stages: StageTimer, offset, source: str = "",
               after_skeleton=None) -> StageResults:
    """Filter, skeletonize and graph an existing grid (shared by the pipeline and the sweep).
    ``after_skeleton()``: called once the skeleton is made, before the graph (to start work beside the rest)."""
    filtered = stages.run("filter", grid.filter, params.threshold)
    fstats = filtered.stats()
    noise = None
    if (params.min_part_extent > 0 or params.min_part_points > 0) and filtered.n_kept:
        from .voxel_parts import remove_small_parts

        filtered, noise = stages.run("noise", remove_small_parts, filtered, params.min_part_extent,
                                     params.min_part_points)
    meta = {"resolution": grid.resolution, "threshold": params.threshold,
            "min_branch_length": params.min_branch_length, "source": source, "stage": "raw skeleton"}
    if filtered.n_kept == 0:
        stages.skip("skeletonize")
        stages.skip("graph")
        lat = Lattice.empty(offset=offset, meta=meta)
        return StageResults(filtered, fstats, noise, None, None, lat, empty_warnings(filtered, None, None, noise))
    skel = stages.run("skeletonize", skeletonize_voxels, filtered)
    if after_skeleton is not None:
        after_skeleton()
    sg, lat = stages.run("graph", graph_from_skeleton, grid, skel, params.min_branch_length, offset, meta)
    return StageResults(filtered, fstats, noise, skel, sg, lat, empty_warnings(filtered, skel, lat, noise))


def _voxelize(cloud: PointCloud, resolution) -> VoxelGrid:
    """:func:`voxelize`, the sparse Lee kernel loaded beside it when the grid's box is one it thins
    (:func:`towerskel.core.autoparams.preload_thinning`): the bounds measured once for both (the reader's,
    :meth:`PointCloud.bounds`)."""
    from .autoparams import preload_thinning

    from .voxels import min_max

    xyz = np.asarray(cloud.xyz, dtype=np.float64).reshape(-1, 3)
    if not len(xyz):
        return voxelize(xyz, resolution)  # its error
    bounds = cloud.bounds() if isinstance(cloud, PointCloud) and xyz is cloud.xyz else min_max(xyz)
    preload_thinning(*bounds, check_resolution(resolution))
    return voxelize(xyz, resolution, bounds=bounds)


def run_pipeline(cloud: PointCloud, params: PipelineParams | None = None,
                 progress: ProgressFn | None = None, grid: VoxelGrid | None = None,
                 after_skeleton=None, after_graph=None) -> PipelineResult:
    """Run voxelize -> filter -> skeletonize -> graph on ``cloud``.

    ``grid``: the cloud's grid at ``params.resolution`` when the caller has it already (the automatic
    parameter choice makes one); it is used only when its resolution is the parameters'.
    ``after_skeleton()``: called once the skeleton is made (the caller starts work beside the graph and the
    clean stage); ``after_graph()``: called once the raw graph is made, before the clean stage (the job starts
    the evidence's points there: they are needed after the clean and quality stages only, and a thread
    started with the graph stage shares the interpreter with it beside the clean stage's fit cells).  Neither
    is called when no voxel is kept (no skeleton).
    """
    with about(cloud.source):
        return _run_pipeline(cloud, params, progress, grid, after_skeleton, after_graph)


def _run_pipeline(cloud, params, progress, grid, after_skeleton=None, after_graph=None) -> PipelineResult:
    params = (params or PipelineParams()).validate()
    check_cloud(cloud)
    stages = StageTimer(progress)
    auto = None
    if params.resolution is None or params.threshold is None:
        from .autoparams import choose_parameters

        ap = stages.run("auto_params", choose_parameters, cloud, params.resolution, params.threshold)
        params.resolution, params.threshold = ap.resolution, ap.threshold
        auto = ap.as_dict()
        grid = ap.grid
    if grid is not None and grid.resolution == params.resolution and grid.n_points == cloud.n_total:
        stages.skip("voxelize")
    else:
        grid = stages.run("voxelize", _voxelize, cloud, params.resolution)
    cp = None
    beside = {}
    if params.clean:
        from .clean import CleanParams

        cp = params.clean_params
        if cp is None or cp.resolution is None:
            cp = replace(cp or CleanParams(), resolution=params.resolution)

    def start_beside():
        if params.clean:
            from .clean.clean import FitCells

            # the clean stage's fit points and their cells depend on the cloud and the resolution only: made
            # beside the graph and the clean stage's first steps when a second core is free (the same cells
            # either way; after the thinning, whose two kernels take both cores, and its dense box is freed)
            beside["cells"] = FitCells.beside(cloud, cp, cloud.offset)
        if after_skeleton is not None:
            after_skeleton()

    st = run_stages(grid, params, stages, cloud.offset, cloud.source, after_skeleton=start_beside)
    if after_graph is not None and st.skeleton is not None:
        after_graph()
    cleaned = None
    ahead = beside.get("cells")
    if params.clean:
        from .clean import clean_lattice

        if st.lattice.n_edges:
            cleaned = stages.run("clean", clean_lattice, st.lattice, cloud, cp, progress=stages.progress, ahead=ahead)
        else:
            cleaned = st.lattice
            if ahead is not None:
                ahead.join()  # not needed: its thread ends before the run goes on
    return PipelineResult(
        params=params,
        voxel_stats=grid.stats(),
        filter_stats=st.filter_stats,
        noise_stats=st.noise,
        lattice=st.lattice,
        timings=dict(stages.timings),
        warnings=st.warnings,
        skeleton_stats=skeleton_stats(st.skeleton) if st.skeleton is not None else SkeletonStats.empty(),
        graph_stats=graph_stats(st.lattice),
        source=cloud.source,
        n_points=cloud.n_total,
        offset=cloud.offset.copy(),
        grid=grid,
        filtered=st.filtered,
        skeleton=st.skeleton,
        graph=st.graph,
        clean_lattice=cleaned,
        auto=auto,
    )
