"""``clean_lattice``: from the raw skeleton graph to straight members between joints."""

from __future__ import annotations

import time

import numpy as np

from ..cloud import PointCloud
from ..errors import ParameterError
from ..lattice import NODE_END, NODE_JOINT, Lattice
from ..progress import as_progress
from .budget import check_raw_fits
from .chains import build_chain_graph, remove_spurs
from .classify import classify_members
from .geometry import cell_moments
from .joints import (absorb_fragments, build_edges, dissolve_straight, drop_duplicates, drop_joints_in_air,
                     find_joints, prune, trim_extensions)
from .legfill import fill_leg_gaps, splice
from .members import merge_pieces
from .params import CleanParams
from .pieces import fit_pieces, split_chains


def raw_resolution(raw: Lattice) -> float:
    """Voxel side of a raw lattice: its meta, else the median step of its paths."""
    for key in ("resolution", "voxel_size"):
        v = raw.meta.get(key) if raw.meta else None
        if isinstance(v, (int, float)) and v > 0:
            return float(v)
    params = (raw.meta or {}).get("params")
    if isinstance(params, dict) and isinstance(params.get("resolution"), (int, float)) and params["resolution"] > 0:
        return float(params["resolution"])
    steps = [np.linalg.norm(np.diff(p, axis=0), axis=1) for p in raw.edge_paths if len(p) > 2]
    if steps:
        s = np.concatenate(steps)
        s = s[s > 0]
        if len(s):
            # voxel chains step by r, r*sqrt(2) or r*sqrt(3): the smallest common step is r
            return float(np.percentile(s, 25))
    raise ParameterError("clean: the raw lattice does not say its voxel resolution; give CleanParams(resolution=...)")


def _drop_ground(nodes, edges, classes, kind, info, p):
    """Remove "other" and "plan" edges lying wholly at the legs' foot or below: the skeleton of
    the ground (whose medial axis runs from the centre to the corners, like plan bracing)."""
    a = np.asarray(info["axis"])
    h = nodes @ a
    foot = info["legs_height"][0] + p.ground_band
    cls = np.asarray(classes, dtype=object)
    drop = np.isin(cls, ("other", "plan")) & (np.maximum(h[edges[:, 0]], h[edges[:, 1]]) <= foot)
    if not drop.any():
        return nodes, edges, classes, kind, 0
    edges = edges[~drop]
    cls = cls[~drop]
    used = np.unique(edges.ravel())
    remap = -np.ones(len(nodes), dtype=np.int64)
    remap[used] = np.arange(len(used))
    deg = np.bincount(remap[edges].ravel(), minlength=len(used))
    kind = np.where((kind[used] == NODE_JOINT) & (deg >= 2), NODE_JOINT, NODE_END).astype(np.int8)
    return nodes[used], remap[edges], list(cls), kind, int(drop.sum())


def fit_points(cloud: PointCloud | None, p: CleanParams, offset) -> np.ndarray:
    """The cloud points the clean lattice's lines are fitted on, local to ``offset`` (the raw lattice's):
    an even subset of at most ``p.max_fit_points`` (also of a sample: see PointCloud), as one contiguous
    array -- the fits and the cells read it column by column (on a strided view of every k-th point each
    pass takes twice as long)."""
    xyz = np.zeros((0, 3))
    if cloud is not None and len(cloud):
        xyz = np.ascontiguousarray(cloud.even_subset(p.max_fit_points))
        if not np.array_equal(cloud.offset, offset):
            xyz = xyz + (cloud.offset - offset)
    return xyz


class FitCells:
    """The fit points of a cloud and their cells (:func:`.geometry.cell_moments`), for the clean lattice of
    a raw lattice at ``offset`` with the resolved parameters ``p``: made before the raw lattice exists
    (:meth:`beside`), from the cloud and the resolution only -- what :func:`clean_lattice` would make."""

    def __init__(self, cloud: PointCloud, p: CleanParams, offset):
        self.cloud = cloud  # which cloud they are of (clean_lattice uses them for this one only)
        self.key = _cells_key(p, offset)
        self.xyz = fit_points(cloud, p, offset)
        self.cells = cell_moments(self.xyz, p.fit_cell * p.resolution) if p.fit_cell > 0 and len(self.xyz) else None

    @staticmethod
    def beside(cloud: PointCloud, params: CleanParams, offset):
        """:class:`FitCells` made in a thread beside the caller's next stages
        (:class:`~towerskel.core.background.Background`), or None when no second core is free
        (:func:`towerskel.core.voxels.second_core_free`; the clean stage then makes them itself, the same)."""
        from ..background import Background
        from ..voxels import second_core_free

        if cloud is None or not len(cloud) or params.resolution is None or not second_core_free():
            return None
        return Background(FitCells, cloud, params.resolved(params.resolution), offset, name="towerskel-fit-cells")


def _cells_key(p: CleanParams, offset) -> tuple:
    return (float(p.resolution), float(p.fit_cell), int(p.max_fit_points),
            tuple(np.asarray(offset, dtype=np.float64).tolist()))


def clean_lattice(raw: Lattice, cloud: PointCloud | None, params: CleanParams | None = None, progress=None,
                  ahead=None) -> Lattice:
    """Turn a raw skeleton graph into a lattice of straight, classified members.

    ``cloud`` must be in the same local frame as ``raw`` (same offset); it may be
    None, in which case lines are fitted on the graph's own paths.  A raw graph
    whose cleaning would not fit in the memory limit is refused up front
    (:func:`.budget.check_raw_fits`).  ``ahead``: the cloud's :class:`FitCells` (or the
    :class:`~towerskel.core.background.Background` making them, :meth:`FitCells.beside`), used when
    made for these parameters and this offset.
    """
    prog = as_progress(progress)
    params = params or CleanParams()
    res = params.resolution if params.resolution else raw_resolution(raw)
    p = params.resolved(res)
    t0 = time.perf_counter()
    timings = {}
    stats = {"raw_nodes": raw.n_nodes, "raw_edges": raw.n_edges}
    check_raw_fits(raw.n_edges, sum(len(q) for q in raw.edge_paths),
                   min(len(cloud), p.max_fit_points) if cloud is not None else 0)
    prog("clean", 0.0)

    def tick(name, frac):
        timings[name] = round(time.perf_counter() - t0 - sum(timings.values()), 4)
        prog("clean", frac)

    cg = build_chain_graph(raw, p.joint_radius)
    stats["chains"] = len(cg.chains)
    stats["hubs"] = len(cg.hub_pos)
    if p.remove_spurs:
        stats.update(remove_spurs(cg, p.spur_length, p.min_component_length))
    tick("chains", 0.1)
    hub_pos, pieces = split_chains(cg, p.split_deviation, p.split_angle, min_length=p.joint_radius,
                                   enabled=p.split_bends)
    hub_degree = np.bincount(np.concatenate([pieces.hub_a, pieces.hub_b]), minlength=len(hub_pos)) if len(pieces) else np.zeros(len(hub_pos), dtype=np.int64)
    stats["pieces"] = len(pieces)
    xyz, cells = _fit_points_and_cells(cloud, p, raw.offset, ahead)  # the chains above need neither
    fit_pieces(pieces, hub_pos, hub_degree, xyz, p, use_cloud=p.fit_lines, cells=cells)
    tick("fit", 0.5)
    members = merge_pieces(pieces, hub_pos, hub_degree, p)
    stats["members"] = len(members)
    stats["merges"] = members.merges
    stats["gaps_bridged"] = members.gaps_bridged
    tick("merge", 0.7)
    keep = (members.tmax - members.tmin) >= p.min_member_length
    if p.merge_collinear:
        keep = drop_duplicates(members, keep, p)
    if p.bridge_gaps:
        stats["fragments_absorbed"] = absorb_fragments(members, keep, p)
    stats["members_kept"] = int(keep.sum())
    nodes, kind, edges, classes, info = _build(members, keep, p, xyz, stats, tick)
    if p.fill_legs and p.bridge_gaps and p.classify and info.get("_detail"):
        filled = fill_leg_gaps(members, keep, nodes, edges, info["_emem"], classes, info["_detail"], xyz, p)
        if filled is not None:
            n_before = len(members)
            members, keep, splices = filled
            stats["leg_members_filled"] = len(members) - n_before
            nodes, kind, edges, classes, info = _build(members, keep, p, xyz, stats, None, splices)
    info.pop("_detail", None)
    info.pop("_emem", None)
    meta = {"clean_params": p.as_dict(), "resolution": p.resolution}
    if info:
        meta["classification"] = info
        if p.drop_ground and "legs_height" in info:
            nodes, edges, classes, kind, n = _drop_ground(nodes, edges, classes, kind, info, p)
            stats["ground_edges_dropped"] = n
    tick("classify", 1.0)
    stats["nodes"] = len(nodes)
    stats["edges"] = len(edges)
    meta["clean_stats"] = stats
    meta["clean_timings"] = timings
    meta["clean_seconds"] = round(time.perf_counter() - t0, 4)
    return Lattice(nodes=nodes, edges=edges, offset=raw.offset.copy(), node_kind=kind,
                   edge_class=classes, meta=meta)


def _fit_points_and_cells(cloud, p: CleanParams, offset, ahead) -> tuple:
    """The fit points and their cells: ``ahead``'s (a :class:`FitCells`, or the
    :class:`~towerskel.core.background.Background` making them beside the graph stage and the chains, waited
    for here) when made of this cloud for these parameters and this offset, else the fit points (the cells
    made by :func:`.pieces.fit_pieces`) -- the same either way."""
    if ahead is not None and not isinstance(ahead, FitCells):
        ahead = ahead.result()  # its error, if it failed, is raised here, as the clean stage's own
    if ahead is not None and cloud is not None and ahead.cloud is cloud and ahead.key == _cells_key(p, offset):
        return ahead.xyz, ahead.cells
    return fit_points(cloud, p, offset), None


def _build(members, keep, p, xyz, stats, tick, splices=(), air_joints=True):
    """Joints, straight edges and classes from the kept members: (nodes, node kinds, edges, classes,
    classification info; with ``_emem``, the member of each edge, and ``_detail``, what the
    classification found, for :func:`.legfill.fill_leg_gaps`).  ``air_joints``: drop the joints the
    points say are not there (:func:`.joints.drop_joints_in_air`)."""
    jpos, jsets = find_joints(members, keep, p)
    jpos, jsets = trim_extensions(members, jpos, jsets, p)
    if air_joints and p.drop_air_joints:
        n_joints = len(jpos)
        jpos, jsets = drop_joints_in_air(members, jpos, jsets, xyz, p)
        stats["joints_in_air_dropped"] = n_joints - len(jpos)
    if len(splices):
        jpos, jsets = splice(jpos, jsets, splices, p)
    stats["joints"] = len(jpos)
    if tick:
        tick("joints", 0.85)
    nodes, is_joint, edges, emem = build_edges(members, keep, jpos, jsets, p)
    used, edges, emem, pruned = prune(nodes, edges, emem, p.spur_length, p.min_component_length, p.remove_spurs)
    if p.merge_collinear and len(edges):
        edges, emem, joined = dissolve_straight(nodes[used], edges, emem, p.split_angle, 0.5 * p.resolution)
        stats["straight_nodes_dissolved"] = joined
        u2 = np.unique(edges.ravel())
        remap = -np.ones(len(used), dtype=np.int64)
        remap[u2] = np.arange(len(u2))
        edges = remap[edges]
        used = used[u2]
    nodes, is_joint = nodes[used], is_joint[used]
    stats["edges_pruned"] = pruned
    deg = np.bincount(edges.ravel(), minlength=len(nodes)) if len(edges) else np.zeros(len(nodes), dtype=np.int64)
    kind = np.where(is_joint & (deg >= 2), NODE_JOINT, NODE_END).astype(np.int8)
    classes, info = [""] * len(edges), {}
    if p.classify and len(edges):
        detail = {}
        classes, info = classify_members(nodes, edges, emem, members, cloud_xyz=xyz, params=p, detail=detail)
        info["_detail"], info["_emem"] = detail, emem
    return nodes, kind, edges, classes, info


#: a member class for :func:`lattice_from_members`: the classification's, but no leg
NOT_LEG = "not leg"


def lattice_from_members(members, keep, params: CleanParams, xyz: np.ndarray, offset, stats: dict | None = None,
                         meta: dict | None = None, member_origin=None, member_class=None) -> Lattice:
    """The lattice of ``members`` (those with ``keep``): joints, straight edges, pruning, classes and the ground
    dropped, as :func:`clean_lattice` builds it from the members it fits -- for members found another way
    (:mod:`.trace`).  ``params``: resolved (:meth:`CleanParams.resolved`); ``member_origin``: each member's
    origin (:mod:`towerskel.core.evidence`), given to its edges as ``edge_attrs["origin"]``; ``member_class``:
    each member's class where it is known ("" or None: the classification's; :data:`NOT_LEG`: the
    classification's, "other" where that says leg -- the legs are known), given to its edges."""
    stats = {} if stats is None else stats
    nodes, kind, edges, classes, info = _build(members, keep, params, xyz, stats, None, air_joints=False)
    info.pop("_detail", None)
    emem = info.pop("_emem", None)
    meta = dict(meta or {})
    meta.update({"clean_params": params.as_dict(), "resolution": params.resolution})
    attrs = {}
    if (member_origin is not None or member_class is not None) and len(edges) and emem is None:
        raise ValueError("lattice_from_members: member origins and classes need the classification (params.classify)")
    if member_origin is not None and len(edges):
        attrs["origin"] = np.asarray(member_origin, dtype=object)[np.asarray(emem, dtype=np.int64)]
    if member_class is not None and len(edges):
        known = np.asarray([c or "" for c in member_class], dtype=object)[np.asarray(emem, dtype=np.int64)]
        classes = [("other" if c == "leg" else c) if k == NOT_LEG else (k or c) for k, c in zip(known.tolist(), classes)]
    lat = Lattice(nodes=nodes, edges=edges, offset=np.asarray(offset, dtype=np.float64).copy(), node_kind=kind,
                  edge_class=classes, meta=meta, edge_attrs=attrs)
    if info:
        meta["classification"] = info
        if params.drop_ground and "legs_height" in info and len(edges):
            h = nodes @ np.asarray(info["axis"])
            foot = info["legs_height"][0] + params.ground_band
            drop = np.isin(np.asarray(classes, dtype=object), ("other", "plan")) & \
                (np.maximum(h[edges[:, 0]], h[edges[:, 1]]) <= foot)
            if drop.any():
                lat = lat.select_edges(~drop)
                deg = lat.degree()
                lat.node_kind = np.where((lat.node_kind == NODE_JOINT) & (deg >= 2), NODE_JOINT, NODE_END).astype(np.int8)
            stats["ground_edges_dropped"] = int(drop.sum())
    stats["nodes"], stats["edges"] = lat.n_nodes, lat.n_edges
    lat.meta["clean_stats"] = stats
    return lat
