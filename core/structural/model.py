"""The finite-element model of a lattice: nodes at the joints, one element per member, supports at the feet.

:func:`build_frame_model` turns a :class:`~towerskel.core.lattice.Lattice`
(and the measured member sizes, :class:`.measure.MemberMeasures`) into a
:class:`FrameModel` that the OpenSees runner, the OpenSees script, the STAAD
writer, the mechanism finder and the IFC structural view all read:

* **nodes**: the lattice's nodes that carry a member, in local coordinates
  (real-world = local + ``offset``), numbered from 1 in the lattice's order;
* **elements**: one per member of non-zero length, by class
  (:data:`ELEMENT_BY_CLASS`): with ``bracing="frame"`` (the default) every
  member is a 3-D elastic frame element (rigid joints); with
  ``bracing="truss"`` diagonals, horizontals and plan braces are pin-ended
  truss elements and legs and other members stay frames; a joint that
  truss members alone meet, all in one plane or on one line (the crossing
  of X bracing, a brace's or a horizontal's mid-joint), is held by the
  member running straight through it (:func:`continuous_through`: the two
  truss members at the joint within :data:`STRAIGHT_DEG` of one line become
  frame elements, continuous there and pin-ended -- bending released -- at
  their other ends), as a lattice's brace is one angle bolted through the
  crossing; without it nothing holds the joint across its members and the
  stiffness matrix is singular (a joint of three members or more with no
  straight pair is made rigid, as its gusset holds them; two at an angle, a
  V's apex, stay a mechanism, listed as ``zero stiffness``);
* **origin**: each element's member origin (``measured``, or why it is
  inferred: template, bridge, unsupported, ...; :mod:`towerskel.core.evidence`),
  so the OpenSees script, the STAAD file and the ``analyse`` printout name
  the members the points do not back (:meth:`FrameModel.names`);
* **sections**: the estimated section of each member (:mod:`.sections`), one
  steel (:data:`.steel.DEFAULT_STEEL`);
* **supports**: the leg feet — nodes of leg members within ``base_band``
  (default :data:`BASE_BAND` m, at least 1 % of the height) of the lowest leg
  node, or of the lowest node when no member is a leg — ``pinned``
  (translations held) or ``fixed`` (all six degrees of freedom held);
* **top**: the leg nodes within the same band of the highest leg node (the
  top of the tower's legs, not an antenna's tip; any node's without legs),
  where the lateral check applies its load.

Units are SI (m, N, Pa).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from .pieces import hanging_pieces
from .sections import Section
from .steel import DEFAULT_STEEL, Steel

FRAME, TRUSS = "frame", "truss"
SUPPORTS = ("pinned", "fixed")
BRACINGS = (FRAME, TRUSS)
#: members that become truss elements with ``bracing="truss"``
BRACING_CLASSES = ("diagonal", "horizontal", "plan")
#: element type by member class and bracing choice (documented in docs/bim-and-structural.md)
ELEMENT_BY_CLASS = {
    FRAME: {c: FRAME for c in ("leg", "diagonal", "horizontal", "plan", "other", "")},
    TRUSS: {"leg": FRAME, "diagonal": TRUSS, "horizontal": TRUSS, "plan": TRUSS, "other": FRAME, "": FRAME},
}
#: nodes this close (m) in height to the lowest leg node are its feet; the same band finds the top
BASE_BAND = 0.2
#: members shorter than this (m) have no element (zero length: listed as mechanisms)
MIN_LENGTH = 1e-6
#: with truss bracing, two truss members at a joint within this angle (degrees) of one line are one member
#: running through it (a fitted lattice's brace halves are a few degrees off; a K-brace's two legs are ~60)
STRAIGHT_DEG = 10.0
#: a set of member directions whose smallest singular value is below this share of the largest spans less
#: than the three dimensions (about 3 degrees out of line or plane)
RANK_TOL = 0.05


@dataclass
class FrameModel:
    """A 3-D frame/truss model: arrays indexed by node (0..N-1, tag = index + 1) and element."""

    nodes: np.ndarray  # (N, 3) local coordinates, m
    offset: np.ndarray  # (3,) real-world = local + offset
    elements: np.ndarray  # (E, 2) node indices
    element_type: list  # (E,) "frame" | "truss"
    member_class: list  # (E,) lattice class ("" unclassified)
    section_of: np.ndarray  # (E,) index into sections
    sections: list  # Section
    edge_of: np.ndarray  # (E,) lattice edge of each element
    node_of: np.ndarray  # (N,) lattice node of each model node
    support_nodes: np.ndarray  # (S,) node indices
    support: str = "pinned"
    bracing: str = FRAME
    steel: Steel = DEFAULT_STEEL
    top_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    crs: str | None = None
    source: str = ""
    skipped_edges: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # zero length
    extra_fix: dict = field(default_factory=dict)  # node index -> 6 bools held besides the supports
    origin: list = field(default_factory=list)  # (E,) the member's origin: "measured" or why it is inferred
    #: (E, 2) bool: bending released at the element's first / second end (a frame pin-ended there); empty: none
    released: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=bool))
    #: node indices of the joints held by a member made continuous through them (truss bracing)
    continuous_nodes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: truss bracing's members made continuous through the joints nothing else holds (:func:`continuous_through`);
    #: a subset works them out afresh (a member left out may leave a joint held by one half only)
    continuous: bool = False
    #: node indices of the joints made rigid (truss bracing: three members or more, none running straight through)
    rigid_joints: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    @property
    def n_elements(self) -> int:
        return len(self.elements)

    def lengths(self) -> np.ndarray:
        d = self.nodes[self.elements[:, 1]] - self.nodes[self.elements[:, 0]]
        return np.sqrt((d * d).sum(axis=1))

    def areas(self) -> np.ndarray:
        return np.array([self.sections[s].area for s in self.section_of], dtype=np.float64)

    def member_weights(self) -> np.ndarray:
        """Self weight of each element, N (steel unit weight x area x length)."""
        return self.steel.unit_weight * self.areas() * self.lengths()

    def weight(self) -> float:
        """Total self weight, N."""
        return float(self.member_weights().sum())

    def self_weight_loads(self) -> np.ndarray:
        """(N, 3) nodal loads of the self weight, N: half of each member's weight at each end, downwards."""
        loads = np.zeros((self.n_nodes, 3))
        half = 0.5 * self.member_weights()
        np.add.at(loads[:, 2], self.elements[:, 0], -half)
        np.add.at(loads[:, 2], self.elements[:, 1], -half)
        return loads

    def lateral_loads(self, force: float, azimuth_deg: float = 0.0) -> np.ndarray:
        """(N, 3) nodal loads: ``force`` newtons shared equally by the top nodes, horizontal at
        ``azimuth_deg`` from +x towards +y."""
        loads = np.zeros((self.n_nodes, 3))
        if len(self.top_nodes):
            a = np.radians(azimuth_deg)
            loads[self.top_nodes, 0] = force * np.cos(a) / len(self.top_nodes)
            loads[self.top_nodes, 1] = force * np.sin(a) / len(self.top_nodes)
        return loads

    def end_released(self) -> np.ndarray:
        """(E, 2) bool: bending released at each element's two ends (all False when none is)."""
        if len(self.released) == self.n_elements:
            return np.asarray(self.released, dtype=bool)
        return np.zeros((self.n_elements, 2), dtype=bool)

    def restraints(self) -> np.ndarray:
        """(N, 6) bool: the degrees of freedom held (supports; rotations of nodes that no frame element meets
        with its bending held: only trusses, or only pin-ended frame ends)."""
        fix = np.zeros((self.n_nodes, 6), dtype=bool)
        fix[self.support_nodes, :3] = True
        if self.support == "fixed":
            fix[self.support_nodes, 3:] = True
        fix[~self.rigid_nodes(), 3:] = True  # no element gives them rotational stiffness
        for i, held in self.extra_fix.items():
            fix[i] |= np.asarray(held, dtype=bool)
        return fix

    def frame_nodes(self) -> np.ndarray:
        """(N,) bool: nodes that a frame element meets."""
        out = np.zeros(self.n_nodes, dtype=bool)
        frames = np.array([t == FRAME for t in self.element_type], dtype=bool)
        out[self.elements[frames].ravel()] = True
        return out

    def rigid_nodes(self) -> np.ndarray:
        """(N,) bool: nodes that a frame element meets with its bending held there (not released)."""
        out = np.zeros(self.n_nodes, dtype=bool)
        frames = np.array([t == FRAME for t in self.element_type], dtype=bool)
        held = ~self.end_released()
        for end in (0, 1):
            out[self.elements[frames & held[:, end], end]] = True
        return out

    def vecxz(self) -> np.ndarray:
        """(E, 3) each element's orientation vector (OpenSees ``geomTransf`` vecxz): the global axis
        farthest from its direction.  The sections have equal second moments about both axes, so it
        only has to be not parallel to the element."""
        d = self.nodes[self.elements[:, 1]] - self.nodes[self.elements[:, 0]]
        out = np.zeros((self.n_elements, 3))
        out[np.arange(self.n_elements), np.argmin(np.abs(d), axis=1)] = 1.0
        return out

    def subset(self, element_mask) -> "FrameModel":
        """The model of the elements in ``element_mask`` only (nodes renumbered, supports and top kept)."""
        sel = np.flatnonzero(np.asarray(element_mask, dtype=bool))
        used = np.unique(self.elements[sel].ravel()) if len(sel) else np.zeros(0, dtype=np.int64)
        remap = -np.ones(self.n_nodes, dtype=np.int64)
        remap[used] = np.arange(len(used))
        keep_nodes = lambda idx: remap[idx][remap[idx] >= 0]  # noqa: E731
        sub = FrameModel(nodes=self.nodes[used], offset=self.offset.copy(), elements=remap[self.elements[sel]],
                         element_type=[self.element_type[k] for k in sel],
                         member_class=[self.member_class[k] for k in sel], section_of=self.section_of[sel],
                         sections=list(self.sections), edge_of=self.edge_of[sel], node_of=self.node_of[used],
                         support_nodes=keep_nodes(self.support_nodes), support=self.support, bracing=self.bracing,
                         steel=self.steel, top_nodes=keep_nodes(self.top_nodes), crs=self.crs, source=self.source,
                         skipped_edges=self.skipped_edges.copy(),
                         extra_fix={int(remap[i]): v for i, v in self.extra_fix.items() if remap[i] >= 0},
                         origin=[self.origin[k] for k in sel] if len(self.origin) == self.n_elements else [],
                         released=self.end_released()[sel], continuous_nodes=keep_nodes(self.continuous_nodes),
                         rigid_joints=keep_nodes(self.rigid_joints),
                         continuous=self.continuous)
        return sub.with_continuity() if self.continuous else sub

    def with_continuity(self) -> "FrameModel":
        """This truss model with its members made continuous afresh through the joints nothing else holds
        (:func:`continuous_through`, from the element types its member classes give)."""
        types = [ELEMENT_BY_CLASS[self.bracing].get(c, FRAME) for c in self.member_class]
        self.element_type, self.released, self.continuous_nodes, self.rigid_joints = continuous_through(
            self.nodes, self.elements, types, self.support_nodes)
        self.continuous = True
        return self

    def inferred(self) -> np.ndarray:
        """(E,) bool: the elements whose member the points do not back (origin not ``measured``)."""
        return np.array([bool(o) and o != "measured" for o in self.origin] if len(self.origin) == self.n_elements
                        else np.zeros(self.n_elements, dtype=bool), dtype=bool)

    def inferred_origins(self) -> dict:
        """How many elements are inferred, by origin (``{"template": 18, ...}``; empty when none)."""
        out: dict = {}
        for o, inf in zip(self.origin, self.inferred().tolist()):
            if inf:
                out[o] = out.get(o, 0) + 1
        return out

    def names(self) -> list[str]:
        """A name per element that says which member it is: ``"<class> <lattice edge>"``, with
        ``" inferred (<origin>)"`` when the points do not back it."""
        inf = self.inferred().tolist()
        return [f"{c or 'member'} {int(e)}" + (f" inferred ({self.origin[k]})" if inf[k] else "")
                for k, (c, e) in enumerate(zip(self.member_class, self.edge_of))]


def inferred_words(by_origin: dict) -> str:
    """``"18 template, 13 unsupported, 1 bridge"``: the inferred elements by origin, most first."""
    return ", ".join(f"{n} {o}" for o, n in sorted(by_origin.items(), key=lambda kv: (-kv[1], kv[0])))


def _band(heights: np.ndarray, base_band: float) -> float:
    span = float(heights.max() - heights.min()) if len(heights) else 0.0
    return max(base_band, 0.01 * span)


def feet_and_top(nodes: np.ndarray, elements: np.ndarray, classes: list, base_band: float = BASE_BAND):
    """(feet, top) node indices: the leg nodes near the lowest and near the highest leg node (any node's
    when no member is a leg): the tower's feet and the top of its legs, not an antenna's tip."""
    used = np.unique(elements.ravel()) if len(elements) else np.zeros(0, dtype=np.int64)
    if len(used) == 0:
        return used, used
    z = nodes[:, 2]
    legs = np.array([c == "leg" for c in classes], dtype=bool)
    cand = np.unique(elements[legs].ravel()) if legs.any() else used
    band = _band(z[cand], base_band)
    feet = cand[z[cand] <= z[cand].min() + band]
    top = _top_band(z, cand, band, len(feet))
    return feet.astype(np.int64), top.astype(np.int64)


def _top_band(z: np.ndarray, cand: np.ndarray, band: float, n_feet: int) -> np.ndarray:
    """The top of the legs: from the highest leg node down, the first height band that holds as many leg nodes
    as the tower has feet (the legs' own tops); the smaller structure above it (a pole, an antenna mast or a
    lightning rod the clean stage classes as leg) is left out.  With no such band above the feet (legs that meet
    at a pylon's peak), the highest leg node's."""
    z_feet = z[cand].min() + band
    for k in cand[np.argsort(-z[cand], kind="stable")]:
        if z[k] - band <= z_feet:  # down to the feet: the legs meet above them (a pylon's peak)
            break
        top = cand[(z[cand] <= z[k]) & (z[cand] >= z[k] - band)]
        if len(top) >= n_feet:
            return top
    return cand[z[cand] >= z[cand].max() - band]


def rank_gap(dirs: np.ndarray) -> int:
    """How many of the three directions a set of unit vectors leaves free (3 for none; :data:`RANK_TOL`)."""
    if len(dirs) == 0:
        return 3
    s = np.linalg.svd(dirs, compute_uv=False)
    s = np.concatenate([s, np.zeros(3 - len(s))]) if len(s) < 3 else s
    return int((s < RANK_TOL * s[0]).sum())


def continuous_through(nodes: np.ndarray, elements: np.ndarray, types: list, supports) -> tuple:
    """(types, released, held, rigid): the truss model's joints that truss members alone meet, all in one plane
    or on one line (nothing holds them across their members: a singular stiffness), or truss members and a frame
    piece that hangs on them alone (:func:`.pieces.hanging_pieces`: nothing holds the piece's turn), held by the
    member running straight through each -- its two truss members there most nearly on one line, within
    :data:`STRAIGHT_DEG` -- made frame elements, continuous at the joint and pin-ended (bending released) at their
    other ends unless continuous there too.  A joint of three members or more with no such pair (a triangular
    tower's plan brace centre) is made rigid: all of them continuous there, as a gusset plate holds them; two
    members at an angle (the apex of a V of braces) are left as they are: a mechanism, said as one.  ``types``
    the new element types, ``released`` (E, 2) bool, ``held`` and ``rigid`` the two kinds of joints' node
    indices."""
    types = list(types)
    n, ne = len(nodes), len(elements)
    is_truss = np.array([t == TRUSS for t in types], dtype=bool)
    # a frame piece that hangs on one joint (a pole on the plan bracing's crossing) does not hold that joint: it
    # turns with it, so the joint needs the member through it as much as a joint of truss members alone
    in_piece = np.zeros(ne, dtype=bool)
    hinge = np.zeros(n, dtype=bool)
    for v, _, members in hanging_pieces(n, elements, supports, min_members=1):
        in_piece[members] = True
        hinge[v] = (~is_truss[members] & (elements[members] == v).any(axis=1)).any()
    frame_node = np.zeros(n, dtype=bool)
    frame_node[elements[~is_truss & ~in_piece].ravel()] = True
    frame_node[np.asarray(supports, dtype=np.int64)] = True
    d = nodes[elements[:, 1]] - nodes[elements[:, 0]]
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    continuous_end = np.zeros((ne, 2), dtype=bool)
    held, rigid = [], []
    cos_straight = np.cos(np.radians(STRAIGHT_DEG))
    deg = np.bincount(elements[is_truss].ravel(), minlength=n)
    for i in np.flatnonzero(~frame_node & (deg >= 2)):
        ks = np.flatnonzero(is_truss & (elements == i).any(axis=1))
        if not hinge[i] and not rank_gap(d[ks]):
            continue
        out = np.where((elements[ks, 0] == i)[:, None], d[ks], -d[ks])  # each member's direction away from i
        cos = out @ out.T
        np.fill_diagonal(cos, 1.0)
        a, b = np.unravel_index(int(np.argmin(cos)), cos.shape)
        if cos[a, b] <= -cos_straight:
            through = (ks[a], ks[b])
            held.append(int(i))
        elif len(ks) >= 3:  # a gusset of three or more, none in line (a triangular tower's plan brace centre)
            through = ks
            rigid.append(int(i))
        else:  # two members at an angle: a V's apex, a mechanism
            continue
        for k in through:
            continuous_end[k, 0 if elements[k, 0] == i else 1] = True
    made = continuous_end.any(axis=1)
    for k in np.flatnonzero(made):
        types[k] = FRAME
    released = made[:, None] & ~continuous_end
    return types, released, np.array(held, dtype=np.int64), np.array(rigid, dtype=np.int64)


def lattice_node_of(lattice, used: np.ndarray) -> np.ndarray:
    """The lattice node id of each model node: its index, or the id an IFC file gave it when the lattice read
    from it left gaps (``meta['node_ids']``, :func:`towerskel.core.export.ifc.read_ifc`)."""
    ids = (lattice.meta or {}).get("node_ids")
    if ids is not None and len(ids) == lattice.n_nodes:
        return np.asarray(ids, dtype=np.int64)[used]
    return used.astype(np.int64)


def build_frame_model(lattice, measures=None, support: str = "pinned", bracing: str = FRAME,
                      steel: Steel = DEFAULT_STEEL, base_band: float = BASE_BAND, crs: str | None = None,
                      source: str = "", continuous: bool = True) -> FrameModel:
    """The :class:`FrameModel` of ``lattice`` (see the module doc); ``measures`` None: class defaults;
    ``continuous`` False: truss bracing without the members made continuous through the joints nothing else
    holds (:func:`continuous_through`; the model is then singular at them)."""
    from ..evidence import origins
    from .measure import MemberMeasures

    if support not in SUPPORTS:
        raise ParameterError(f"supports must be one of {', '.join(SUPPORTS)}, not {support!r}")
    if bracing not in BRACINGS:
        raise ParameterError(f"bracing must be one of {', '.join(BRACINGS)}, not {bracing!r}")
    measures = measures if measures is not None else MemberMeasures.defaults(lattice.edge_class)
    if len(measures) != lattice.n_edges:
        raise ParameterError(f"member measures are for {len(measures)} members, the lattice has {lattice.n_edges}")
    sections, sec_of = measures.sections()
    lengths = lattice.edge_lengths()
    keep = np.flatnonzero(lengths >= MIN_LENGTH)
    used = np.unique(lattice.edges[keep].ravel()) if len(keep) else np.zeros(0, dtype=np.int64)
    remap = -np.ones(lattice.n_nodes, dtype=np.int64)
    remap[used] = np.arange(len(used))
    elements = remap[lattice.edges[keep]].reshape(-1, 2)
    classes = [lattice.edge_class[k] for k in keep]
    types = [ELEMENT_BY_CLASS[bracing].get(c, FRAME) for c in classes]
    nodes = lattice.nodes[used]
    feet, top = feet_and_top(nodes, elements, classes, base_band)
    # the sections actually used, renumbered
    s_used, s_of = np.unique(sec_of[keep], return_inverse=True) if len(keep) else (np.zeros(0, np.int64),
                                                                                  np.zeros(0, np.int64))
    model = FrameModel(nodes=nodes, offset=lattice.offset.copy(), elements=elements, element_type=types,
                      member_class=classes, section_of=np.asarray(s_of, dtype=np.int64).reshape(-1),
                      sections=[sections[i] for i in s_used], edge_of=keep.astype(np.int64),
                      node_of=lattice_node_of(lattice, used), support_nodes=feet, support=support, bracing=bracing,
                      steel=steel, top_nodes=top, crs=crs if crs is not None else lattice.meta.get("crs"),
                      source=source, skipped_edges=np.flatnonzero(lengths < MIN_LENGTH).astype(np.int64),
                      origin=[str(v) for v in origins(lattice)[keep].tolist()])
    return model.with_continuity() if bracing == TRUSS and continuous and len(elements) else model


def describe_section(section: Section) -> str:
    return f"{section.name} (A {section.area * 1e4:.2f} cm², I {section.inertia * 1e8:.1f} cm⁴)"
