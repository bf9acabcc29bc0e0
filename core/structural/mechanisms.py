"""Mechanisms a lattice model would have: what the modeller must fix before an analysis means anything.

:func:`find_mechanisms` looks at a :class:`.model.FrameModel` and lists, each
with one plain sentence naming the members and nodes (lattice ids and
real-world coordinates, so they can be found in the text file, CAD or
Blender):

* ``unconnected`` — a connected part of the lattice with no support: it
  floats (its members are left out of the analysis);
* ``free end`` — a member end that meets nothing and is not a support (a
  dangling member: a cantilever in a frame model, a mechanism as a truss),
  in a part that a support holds;
* ``hangs on one node`` — a piece of two members or more (a dangling chain, a
  cross-arm or a top joined by one joint only) that the rest of a supported
  part holds at one node alone (:func:`.pieces.hanging_pieces`): in a truss model
  it turns about that node, in a frame model only the bending of the
  members at that joint holds it -- a near-mechanism (a leg's loose top
  chain of the AHN pylon moved 16 m under its own weight);
* ``zero stiffness`` — a joint that only truss elements meet, all on one line
  or in one plane: nothing holds it across them (in a frame model, rigid
  joints never have this);
* ``unmerged joints`` — two nodes closer than ``merge_tol`` that are not one
  node: the members look connected but are not;
* ``unstable supports`` — a part whose supports are all pinned and on one
  line (or one point): in a frame model it can turn about them;
* ``zero length`` — a member whose two ends coincide: it has no element.

A model can still be singular in ways no local check sees (a panel without
bracing in a truss model): the analysis then reports that it did not
converge.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..components import component_labels
from .model import FRAME, RANK_TOL, TRUSS, FrameModel, rank_gap
from .pieces import hanging_pieces

#: nodes closer than this (m) but not the same node are reported as unmerged joints
MERGE_TOL = 1e-3
#: a free end this close (m) to another member's line is named with it: a joint the lattice did not make
#: (the AHN pylon's traced braces stop 0.2-0.45 m short of the template legs they reach)
NEAR_FREE_END_M = 0.5
KINDS = ("unconnected", "free end", "hangs on one node", "zero stiffness", "unmerged joints", "unstable supports",
         "zero length")


@dataclass
class Mechanism:
    """One problem: its kind, a sentence, the lattice nodes and members involved."""

    kind: str
    text: str
    nodes: list = field(default_factory=list)  # lattice node ids
    members: list = field(default_factory=list)  # lattice edge ids

    def as_dict(self) -> dict:
        return {"kind": self.kind, "text": self.text, "nodes": list(self.nodes), "members": list(self.members)}


def _where(model: FrameModel, i: int) -> str:
    x, y, z = model.nodes[i] + model.offset
    return f"node {int(model.node_of[i])} ({x:.3f}, {y:.3f}, {z:.3f})"


def _list(names: list[str], most: int = 6) -> str:
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def nearest_member_words(model: FrameModel, i: int, k: int, names: list[str], reach: float = NEAR_FREE_END_M) -> str:
    """Where free end ``i`` (of element ``k``) could be joined: the nearest other member within ``reach``, as
    words (its name and the node, or the stretch between two nodes, its line passes); '' when none is."""
    el = model.elements
    own = el[k]
    other = int(own[1] if own[0] == i else own[0])
    a, b = model.nodes[el[:, 0]], model.nodes[el[:, 1]]
    d = b - a
    t = np.clip(((model.nodes[i] - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(a + t[:, None] * d - model.nodes[i], axis=1)
    dist[(el == i).any(axis=1) | (el == other).any(axis=1)] = np.inf  # its own member and those it meets
    j = int(np.argmin(dist)) if len(dist) else -1
    if j < 0 or not dist[j] <= reach:
        return ""
    length = float(np.linalg.norm(d[j]))
    if min(t[j], 1 - t[j]) * length < 0.1:  # at the other member's end: its joint
        where = f"its joint at node {int(model.node_of[el[j, 0] if t[j] < 0.5 else el[j, 1]])}"
    else:
        where = (f"its line between nodes {int(model.node_of[el[j, 0]])} and {int(model.node_of[el[j, 1]])}, "
                 f"{t[j] * length:.2f} m from node {int(model.node_of[el[j, 0]])}")
    return f" ({dist[j]:.2f} m from {names[j]}, {where}: join it there, or delete it)"


def find_mechanisms(model: FrameModel, merge_tol: float = MERGE_TOL) -> list[Mechanism]:
    """Every mechanism :mod:`this module <.mechanisms>` knows, in the order of :data:`KINDS`."""
    from scipy.spatial import cKDTree

    out: list[Mechanism] = []
    names = model.names()
    n, el = model.n_nodes, model.elements
    supported = np.zeros(n, dtype=bool)
    supported[model.support_nodes] = True
    label = component_labels(n, el)
    el_label = label[el[:, 0]] if len(el) else np.zeros(0, dtype=np.int64)
    for part in np.unique(el_label):
        nodes = np.flatnonzero(label == part)
        if supported[nodes].any():
            continue
        members = np.flatnonzero(el_label == part)
        out.append(Mechanism("unconnected", f"{len(members)} member(s) not connected to any support: "
                             f"{_list([names[k] for k in members])} (near {_where(model, nodes[0])})",
                             [int(model.node_of[i]) for i in nodes], [int(model.edge_of[k]) for k in members]))
    held = np.isin(label, label[supported]) if supported.any() else np.zeros(n, dtype=bool)
    deg = np.bincount(el.ravel(), minlength=n) if len(el) else np.zeros(n, dtype=np.int64)
    for i in np.flatnonzero((deg == 1) & ~supported & held):  # a floating part is listed once, above
        k = int(np.flatnonzero((el == i).any(axis=1))[0])
        out.append(Mechanism("free end", f"{names[k]} has a free end at {_where(model, i)}: it meets no other member"
                             + nearest_member_words(model, i, k, names),
                             [int(model.node_of[i])], [int(model.edge_of[k])]))
    for hinge, piece, members in hanging_pieces(n, el, model.support_nodes):
        z = model.nodes[piece, 2] + model.offset[2]
        far = int(piece[np.argmax(np.linalg.norm(model.nodes[piece] - model.nodes[hinge], axis=1))])
        out.append(Mechanism("hangs on one node", f"{len(members)} members hang on {_where(model, hinge)} alone "
                             f"(z {z.min():.1f} to {z.max():.1f} m, out to node {int(model.node_of[far])}): "
                             f"{_list([names[k] for k in members])}; join them to the lattice at a second joint, "
                             "or delete them",
                             [int(model.node_of[hinge])] + [int(model.node_of[i]) for i in piece],
                             [int(model.edge_of[k]) for k in members]))
    frame_node = model.frame_nodes()
    types = np.array(model.element_type, dtype=object)
    d = model.nodes[el[:, 1]] - model.nodes[el[:, 0]] if len(el) else np.zeros((0, 3))
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    for i in np.flatnonzero(~frame_node & (deg >= 2) & ~supported):
        ks = np.flatnonzero((el == i).any(axis=1) & (types == TRUSS))
        gap = rank_gap(d[ks])
        if gap:
            how = "on one line" if gap >= 2 else "in one plane"
            out.append(Mechanism("zero stiffness", f"{_where(model, i)}: its {len(ks)} truss members lie {how}, "
                                 f"so nothing holds it across them ({_list([names[k] for k in ks])})",
                                 [int(model.node_of[i])], [int(model.edge_of[k]) for k in ks]))
    if n > 1:
        pairs = cKDTree(model.nodes).query_pairs(merge_tol, output_type="ndarray")
        for a, b in pairs:
            gap_mm = 1000 * float(np.linalg.norm(model.nodes[a] - model.nodes[b]))
            out.append(Mechanism("unmerged joints", f"{_where(model, a)} and node {int(model.node_of[b])} are "
                                 f"{gap_mm:.2f} mm apart but not one joint: merge them",
                                 [int(model.node_of[a]), int(model.node_of[b])], []))
    if model.support == "pinned":
        for part in np.unique(el_label):
            members = np.flatnonzero(el_label == part)
            if not (types[members] == FRAME).any():
                continue
            feet = [i for i in model.support_nodes if label[i] == part]
            if not feet:
                continue
            p = model.nodes[feet]
            spread = np.linalg.svd(p - p.mean(axis=0), compute_uv=False) if len(p) > 1 else np.zeros(1)
            if len(p) < 3 or spread[1] < RANK_TOL * max(spread[0], 1e-9) or spread[0] < 1e-9:
                out.append(Mechanism("unstable supports", f"the part with {_list([names[k] for k in members], 3)} "
                                     f"stands on {len(p)} pinned support(s) on one line: it can turn about them "
                                     "(use fixed supports, or check the feet)",
                                     [int(model.node_of[i]) for i in feet], [int(model.edge_of[k]) for k in members]))
    for e in model.skipped_edges:
        out.append(Mechanism("zero length", f"member {int(e)} has zero length (its two ends are one point): "
                             "it has no element", [], [int(e)]))
    order = {k: i for i, k in enumerate(KINDS)}
    return sorted(out, key=lambda m: order[m.kind])


def supported_mask(model: FrameModel) -> np.ndarray:
    """(E,) bool: elements in a connected part that holds a support (what an analysis can carry)."""
    if model.n_elements == 0:
        return np.zeros(0, dtype=bool)
    label = component_labels(model.n_nodes, model.elements)
    held = np.unique(label[model.support_nodes]) if len(model.support_nodes) else np.zeros(0, dtype=np.int64)
    return np.isin(label[model.elements[:, 0]], held)


def analysed_part(model: FrameModel) -> tuple[FrameModel, list[int]]:
    """The part of ``model`` an analysis can carry (the parts a support holds) and the lattice edges left out.

    The analysis, the OpenSees script and the STAAD file all hold this part, so each runs as it is."""
    keep = supported_mask(model)
    left_out = [int(e) for e in model.edge_of[~keep]]
    return (model if keep.all() else model.subset(keep)), left_out


def dangling_mask(model: FrameModel) -> np.ndarray:
    """(E,) bool: the elements of the pieces that hang on one node and of the members with a free end, again
    until none is left (a chain's next member once its tip is gone): what ``analyse --leave-out-hanging``
    leaves out.  Supports are never free ends."""
    out = np.zeros(model.n_elements, dtype=bool)
    supported = np.zeros(model.n_nodes, dtype=bool)
    supported[model.support_nodes] = True
    while True:
        live = np.flatnonzero(~out)
        el = model.elements[live]
        drop = np.zeros(len(live), dtype=bool)
        for _, _, members in hanging_pieces(model.n_nodes, el, model.support_nodes):
            drop[members] = True
        deg = np.bincount(el.ravel(), minlength=model.n_nodes)
        free = (deg == 1) & ~supported
        drop |= free[el].any(axis=1)
        if not drop.any():
            return out
        out[live[drop]] = True
