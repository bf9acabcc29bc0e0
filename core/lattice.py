"""The lattice: nodes (joints) and beams (members) with their geometry.

One data structure serves the raw skeleton graph, the cleaned lattice, the
ground truth of a synthetic tower and a lattice read back from a file or from
Blender.  Coordinates are local float64 (``global = local + offset``).

Conventions
-----------
* Node ids are the row indices ``0..M-1`` of :attr:`Lattice.nodes`.
* ``edges[k] = (a, b)`` joins node ``a`` and node ``b``; parallel edges
  between the same two nodes are allowed (a multigraph), self-loops are not.
* ``edge_paths[k]`` is the polyline the beam follows from node ``a`` to node
  ``b``, endpoints included (``path[0] == nodes[a]``, ``path[-1] == nodes[b]``);
  for a straight member it is just the two endpoints.
* ``edge_class[k]`` is one of :data:`MEMBER_CLASSES` or ``""`` (unclassified).
* ``edge_attrs[name][k]`` is a named per-edge column (a numpy array of length K: numbers, or strings held
  as an object array), e.g. the evidence of each member (:mod:`towerskel.core.evidence` names its keys and
  types); every format that stores a lattice carries them, and :meth:`Lattice.select_edges` keeps them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Member classes, in the order used for DXF layers and Blender colours (Blender stores k + 1 for
#: ``MEMBER_CLASSES[k]``: a class added goes last, so that a saved file's codes keep their meaning).
#: ``arm``: a pylon's cross-arms and beam, a mount held out from the body (:mod:`.clean.classify`).
MEMBER_CLASSES = ("leg", "diagonal", "horizontal", "plan", "other", "arm")

#: Node kinds stored in :attr:`Lattice.node_kind`.
NODE_OTHER, NODE_END, NODE_JUNCTION, NODE_JOINT = 0, 1, 2, 3
NODE_KIND_NAMES = {NODE_OTHER: "other", NODE_END: "end", NODE_JUNCTION: "junction", NODE_JOINT: "joint"}


def _as_nodes(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 3)


def _as_edges(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64).reshape(-1, 2)


def as_edge_column(values) -> np.ndarray:
    """A per-edge column as :attr:`Lattice.edge_attrs` holds it: numbers as a 1-D numpy array, strings as a
    1-D object array of ``str`` (an object array cannot cut a longer string short, as a fixed-width one would)."""
    a = np.asarray(values)
    if a.dtype.kind in "USO":
        out = np.empty(a.size, dtype=object)
        out[:] = [str(v) for v in a.reshape(-1).tolist()]
        return out
    return a.reshape(-1)


@dataclass
class Lattice:
    nodes: np.ndarray  # (M, 3) float64 local coordinates
    edges: np.ndarray  # (K, 2) int64 node indices
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    node_points: np.ndarray | None = None  # (M,) int64 cloud points in the node's voxels
    node_kind: np.ndarray | None = None  # (M,) int8, NODE_* codes
    edge_paths: list[np.ndarray] | None = None  # K polylines (L_k, 3), local
    edge_voxels: np.ndarray | None = None  # (K,) int64 skeleton voxels in the chain
    edge_class: list[str] | None = None  # K member classes ("" = unclassified)
    meta: dict[str, Any] = field(default_factory=dict)
    edge_attrs: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (K,) per-edge column

    def __post_init__(self):
        self.nodes = _as_nodes(self.nodes)
        self.edges = _as_edges(self.edges)
        self.offset = np.asarray(self.offset, dtype=np.float64).reshape(3)
        m, k = len(self.nodes), len(self.edges)
        if k and (self.edges.min() < 0 or self.edges.max() >= m):
            raise ValueError(f"an edge refers to a node outside 0..{m - 1}")
        if self.node_points is None:
            self.node_points = np.zeros(m, dtype=np.int64)
        if self.node_kind is None:
            self.node_kind = np.zeros(m, dtype=np.int8)
        if self.edge_paths is None:
            self.edge_paths = [self.nodes[[a, b]] for a, b in self.edges]
        if self.edge_voxels is None:
            self.edge_voxels = np.zeros(k, dtype=np.int64)
        if self.edge_class is None:
            self.edge_class = [""] * k
        self.node_points = np.asarray(self.node_points, dtype=np.int64)
        self.node_kind = np.asarray(self.node_kind, dtype=np.int8)
        self.edge_voxels = np.asarray(self.edge_voxels, dtype=np.int64)
        self.edge_paths = [_as_nodes(p) for p in self.edge_paths]
        self.edge_class = list(self.edge_class)
        self.edge_attrs = {str(name): as_edge_column(v) for name, v in (self.edge_attrs or {}).items()}
        for name, v in self.edge_attrs.items():
            if len(v) != k:
                raise ValueError(f"edge attribute {name!r} has {len(v)} entries, expected {k}")

    # ------------------------------------------------------------------ sizes
    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @classmethod
    def empty(cls, offset=None, meta=None) -> "Lattice":
        return cls(np.zeros((0, 3)), np.zeros((0, 2), dtype=np.int64),
                   offset=np.zeros(3) if offset is None else offset, meta=dict(meta or {}))

    # -------------------------------------------------------------- geometry
    def class_counts(self) -> dict[str, int]:
        """Beams per member class, in order of first appearance ("unclassified" for beams without one)."""
        counts: dict[str, int] = {}
        for c in self.edge_class:
            counts[c or "unclassified"] = counts.get(c or "unclassified", 0) + 1
        return counts

    def degree(self) -> np.ndarray:
        """Number of edge ends at each node (parallel edges count each)."""
        return np.bincount(self.edges.ravel(), minlength=self.n_nodes).astype(np.int64)

    def edge_lengths(self) -> np.ndarray:
        """Straight node-to-node length of each edge, metres."""
        if self.n_edges == 0:
            return np.zeros(0)
        d = self.nodes[self.edges[:, 1]] - self.nodes[self.edges[:, 0]]
        return np.sqrt((d * d).sum(axis=1))

    def path_lengths(self) -> np.ndarray:
        """Length of each edge's followed polyline, metres."""
        return np.array([np.sqrt((np.diff(p, axis=0) ** 2).sum(axis=1)).sum() for p in self.edge_paths])

    def global_nodes(self) -> np.ndarray:
        return self.nodes + self.offset

    # ------------------------------------------------------------- subsets
    def select_edges(self, keep, drop_unused_nodes: bool = True) -> "Lattice":
        """A new lattice of the edges ``keep`` (a boolean mask of length K or edge indices, in that order),
        with their paths, voxels, classes and :attr:`edge_attrs`; nodes no kept edge uses are dropped (and
        the rest renumbered in order) unless ``drop_unused_nodes`` is False. ``meta`` is copied."""
        keep = np.asarray(keep)
        idx = np.flatnonzero(keep) if keep.dtype == bool else keep.astype(np.int64).reshape(-1)
        if keep.dtype == bool and len(keep) != self.n_edges:
            raise ValueError(f"select_edges: a mask of {len(keep)} entries for {self.n_edges} edges")
        edges = self.edges[idx]
        nodes_keep = np.arange(self.n_nodes)
        if drop_unused_nodes:
            nodes_keep = np.unique(edges.ravel())
        remap = -np.ones(self.n_nodes, dtype=np.int64)
        remap[nodes_keep] = np.arange(len(nodes_keep))
        return Lattice(nodes=self.nodes[nodes_keep], edges=remap[edges], offset=self.offset.copy(),
                       node_points=self.node_points[nodes_keep], node_kind=self.node_kind[nodes_keep],
                       edge_paths=[self.edge_paths[i] for i in idx.tolist()], edge_voxels=self.edge_voxels[idx],
                       edge_class=[self.edge_class[i] for i in idx.tolist()], meta=dict(self.meta),
                       edge_attrs={n: v[idx] for n, v in self.edge_attrs.items()})

    def validate(self) -> None:
        """Raise ValueError when the structure is inconsistent (and hold every edge attribute as a column,
        :func:`as_edge_column`, also one set after the lattice was made)."""
        m, k = self.n_nodes, self.n_edges
        self.edge_attrs = {str(n): as_edge_column(v) for n, v in self.edge_attrs.items()}
        if k and (self.edges.min() < 0 or self.edges.max() >= m):
            raise ValueError("edge refers to a node that does not exist")
        if k and np.any(self.edges[:, 0] == self.edges[:, 1]):
            raise ValueError("self-loop edge")
        for name, n, arr in (("node_points", m, self.node_points), ("node_kind", m, self.node_kind),
                             ("edge_paths", k, self.edge_paths), ("edge_voxels", k, self.edge_voxels),
                             ("edge_class", k, self.edge_class),
                             *((f"edge attribute {n!r}", k, v) for n, v in self.edge_attrs.items())):
            if len(arr) != n:
                raise ValueError(f"{name} has {len(arr)} entries, expected {n}")
        if not np.all(np.isfinite(self.nodes)):
            raise ValueError("non-finite node coordinate")

    # -------------------------------------------------------------- networkx
    def to_networkx(self):
        """A ``networkx.MultiGraph``: node attrs pos/points/kind, edge attrs id/path/voxels/cls/length and
        ``attrs`` (the edge's :attr:`edge_attrs` values by name; their names and dtypes in
        ``graph["edge_attr_dtypes"]``)."""
        import networkx as nx

        g = nx.MultiGraph()
        for i in range(self.n_nodes):
            g.add_node(i, pos=self.nodes[i].copy(), points=int(self.node_points[i]), kind=int(self.node_kind[i]))
        lengths = self.edge_lengths()
        for k, (a, b) in enumerate(self.edges):
            g.add_edge(int(a), int(b), key=k, id=k, a=int(a), b=int(b), path=self.edge_paths[k], voxels=int(self.edge_voxels[k]),
                       cls=self.edge_class[k], length=float(lengths[k]),
                       attrs={n: v[k] for n, v in self.edge_attrs.items()})
        g.graph["offset"] = self.offset.copy()
        g.graph["edge_attr_dtypes"] = {n: v.dtype for n, v in self.edge_attrs.items()}
        g.graph["meta"] = dict(self.meta)
        return g

    @classmethod
    def from_networkx(cls, g) -> "Lattice":
        """Inverse of :meth:`to_networkx`; nodes are renumbered 0..M-1 in sorted order."""
        order = sorted(g.nodes)
        index = {n: i for i, n in enumerate(order)}
        nodes = np.array([g.nodes[n]["pos"] for n in order], dtype=np.float64).reshape(-1, 3)
        edges, paths, voxels, classes = [], [], [], []
        dtypes = dict(g.graph.get("edge_attr_dtypes", {}))
        attrs: dict[str, list] = {n: [] for n in dtypes}
        for a, b, data in sorted(g.edges(data=True), key=lambda e: e[2].get("id", 0)):
            if data.get("a") == b and data.get("b") == a:
                a, b = b, a  # networkx hands an undirected edge back in either order
            ia, ib = index[a], index[b]
            path = np.asarray(data.get("path", nodes[[ia, ib]]), dtype=np.float64)
            if len(path) >= 2 and np.allclose(path[0], nodes[ib]) and not np.allclose(path[0], nodes[ia]):
                path = path[::-1]  # networkx may hand the ends back swapped
            edges.append((ia, ib))
            paths.append(path)
            voxels.append(data.get("voxels", 0))
            classes.append(data.get("cls", ""))
            for n in data.get("attrs", {}):
                attrs.setdefault(n, [None] * (len(edges) - 1))
            for n, col in attrs.items():
                col.append(data.get("attrs", {}).get(n))
        edge_attrs = {}
        for n, col in attrs.items():  # an edge without a value gets the column's empty one: "", NaN or 0
            dt = np.dtype(dtypes.get(n, object))
            fill = "" if dt.kind in "USO" else np.nan if dt.kind == "f" else 0
            edge_attrs[n] = np.array([fill if v is None else v for v in col], dtype=dt)
        return cls(
            nodes=nodes,
            edges=np.array(edges, dtype=np.int64).reshape(-1, 2),
            offset=g.graph.get("offset", np.zeros(3)),
            node_points=[g.nodes[n].get("points", 0) for n in order],
            node_kind=[g.nodes[n].get("kind", 0) for n in order],
            edge_paths=paths,
            edge_voxels=voxels,
            edge_class=classes,
            meta=dict(g.graph.get("meta", {})),
            edge_attrs=edge_attrs,
        )


#: a lattice node farther than this (metres) from the origin is not on Earth (see the cloud readers)
MAX_COORDINATE = 1e8


def check_coordinates(lattice: Lattice, path=None) -> Lattice:
    """Refuse a lattice read from a file whose nodes or paths lie beyond :data:`MAX_COORDINATE` (real-world
    coordinates) or are not finite: a corrupt value, not a tower. Returns the lattice."""
    from .errors import InputFileError

    g = lattice.nodes + lattice.offset
    bad = ~np.isfinite(g).all(axis=1) | (np.abs(g) > MAX_COORDINATE).any(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputFileError(f"node {i} lies at {g[i].tolist()}: not a finite coordinate within ±{MAX_COORDINATE:.0e} m "
                             f"({int(bad.sum())} such node{'s' if bad.sum() != 1 else ''})", path)
    for k, p in enumerate(lattice.edge_paths or ()):
        gp = np.asarray(p) + lattice.offset
        if len(gp) and not (np.isfinite(gp).all() and np.abs(gp).max() <= MAX_COORDINATE):
            raise InputFileError(f"the path of beam {k} leaves the finite range ±{MAX_COORDINATE:.0e} m", path)
    return lattice

