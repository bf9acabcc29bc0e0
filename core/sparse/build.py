"""Assemble the fitted structure into a :class:`Lattice` (in the pylon's frame, turned back at the end).

Legs are split at every height where a member meets them, so the lattice is
one connected frame: the legs are joined by the kept horizontals, by the arm
levels' members and by the closing frame at the top of the body (a body is
always closed there; where the four legs meet in a point, they meet in one
node instead).
"""

from __future__ import annotations

import numpy as np

from ..lattice import NODE_END, NODE_JOINT, Lattice
from .faces import LEG_FACES, Faces

#: a top section narrower than this closes in one node (m)
POINT_TOP = 0.4
#: a face with fewer height slices with a point on it than this share of its opposite face's is shadowed
SHADOWED = 0.5


class LatticeBuilder:
    """Nodes by key (one node per key), edges with their class and origin (``measured``, or why the member
    is drawn without its own points: see :mod:`towerskel.core.evidence`)."""

    def __init__(self):
        self.keys: dict = {}
        self.pos: list = []
        self.edges: list = []
        self.cls: list = []
        self.origin: list = []

    def node(self, key, p) -> int:
        if key not in self.keys:
            self.keys[key] = len(self.pos)
            self.pos.append(np.asarray(p, dtype=np.float64).reshape(3))
        return self.keys[key]

    def edge(self, a: int, b: int, cls: str, origin: str = "measured") -> None:
        if a != b and np.linalg.norm(self.pos[a] - self.pos[b]) > 1e-6:
            self.edges.append((a, b))
            self.cls.append(cls)
            self.origin.append(origin)


def _leg_origins(faces: Faces) -> list[str]:
    """Each leg's origin: ``symmetry`` for a leg on a face the points barely show (height slices with a
    point on it under :data:`SHADOWED` of its opposite face's: a shadowed face follows its opposite, see
    :mod:`.faces`), else ``measured`` -- the evidence then decides whether its points back it."""
    sup = np.asarray(faces.support, dtype=np.float64)
    shadowed = [bool(sup[f] < SHADOWED * sup[(f + 2) % 4]) for f in range(4)]
    return ["symmetry" if any(shadowed[f] for f in LEG_FACES[leg]) else "measured" for leg in range(4)]


def _crossing(p0, p1, q0, q1) -> np.ndarray:
    """The point nearest both lines p0-p1 and q0-q1 (their crossing, for coplanar diagonals)."""
    d1, d2 = p1 - p0, q1 - q0
    A = np.array([[d1 @ d1, -d1 @ d2], [d1 @ d2, -d2 @ d2]])
    try:
        s, t = np.linalg.solve(A, [(q0 - p0) @ d1, (q0 - p0) @ d2])
    except np.linalg.LinAlgError:
        s = t = 0.5
    return 0.5 * (p0 + s * d1 + q0 + t * d2)


def assemble(faces: Faces, foot: float, top: float, levels, kept_h: dict, panels, plan_levels, arm_levels,
             frame, offset, bottoms=()) -> Lattice:
    """The lattice of the fitted structure (local coordinates of the cloud, ``offset`` its offset);
    ``bottoms``: (arm level index, side) of the arms whose bottom chords are supported."""
    B = LatticeBuilder()
    half_top = faces.half([top])[0]
    point_top = bool(np.all(2 * half_top < POINT_TOP))
    apex = faces.centre([top])[0]

    def leg_node(leg: int, z: float) -> int:
        z = float(min(max(z, foot), top))
        if point_top and abs(z - top) < 1e-6:
            return B.node(("apex",), [apex[0], apex[1], top])
        return B.node(("leg", leg, round(z, 4)), faces.corner(leg, [z])[0])

    z = list(levels)
    for (f, k) in sorted(kept_h):
        B.edge(leg_node(f, z[k]), leg_node((f + 1) % 4, z[k]), "horizontal")
    if not point_top:
        for f in range(4):  # the body's closing frame at its top (drawn whatever the points show)
            B.edge(leg_node(f, top), leg_node((f + 1) % 4, top), "horizontal", "template")
    for p in panels:
        a, b = p.face, (p.face + 1) % 4
        lo, hi = p.z
        if p.bracing == "X":
            pa0, pb1 = faces.corner(a, [lo])[0], faces.corner(b, [hi])[0]
            pb0, pa1 = faces.corner(b, [lo])[0], faces.corner(a, [hi])[0]
            ic = B.node(("x", p.face, round(lo, 4)), _crossing(pa0, pb1, pb0, pa1))
            for leg, zz in ((a, lo), (b, hi), (b, lo), (a, hi)):
                B.edge(leg_node(leg, zz), ic, "diagonal")
        elif p.bracing == "single":
            if p.direction > 0:
                B.edge(leg_node(a, lo), leg_node(b, hi), "diagonal")
            else:
                B.edge(leg_node(b, lo), leg_node(a, hi), "diagonal")
    for k in plan_levels:
        c = faces.centre([z[k]])[0]
        ic = B.node(("plan", k), [c[0], c[1], z[k]])
        for leg in range(4):
            B.edge(leg_node(leg, z[k]), ic, "plan")
    for li, lev in enumerate(arm_levels):
        for arm in lev.arms:
            legs = (0, 1) if arm.side > 0 else (3, 2)  # the face's legs at t- and t+
            h = float(lev.height)
            roots = [leg_node(leg, h) for leg in legs]
            t0, t1 = arm.tip_t
            if t1 - t0 < 1e-9:
                tips = [B.node(("tip", li, arm.side, 0), [arm.tip, t0, h])] * 2
            else:
                tips = [B.node(("tip", li, arm.side, 0), [arm.tip, t0, h]),
                        B.node(("tip", li, arm.side, 1), [arm.tip, t1, h])]
                B.edge(tips[0], tips[1], "arm")
            for r, t in zip(roots, tips):
                B.edge(r, t, "arm")
            if (li, arm.side) in bottoms:  # bottom chords from the legs at the bottom band up to the tips
                for leg, t in zip(legs, tips):
                    B.edge(leg_node(leg, lev.bottom), t, "arm")
    bends = [k for k in faces.knots if foot < k < top] + [foot, top]
    leg_origin = _leg_origins(faces)
    for leg in range(4):  # each leg a chain through the heights where members meet it and its bends
        for zb in bends:
            leg_node(leg, zb)
        chain = sorted((key[2], i) for key, i in B.keys.items() if key[0] == "leg" and key[1] == leg)
        ids = [i for _, i in chain]
        if point_top:
            ids.append(B.keys[("apex",)])
        for a, b in zip(ids[:-1], ids[1:]):
            B.edge(a, b, "leg", leg_origin[leg])
    nodes = frame.from_frame(np.array(B.pos)) if B.pos else np.zeros((0, 3))
    edges = np.array(B.edges, dtype=np.int64).reshape(-1, 2)
    used = np.unique(edges.ravel())
    remap = -np.ones(len(nodes), dtype=np.int64)
    remap[used] = np.arange(len(used))
    edges = remap[edges]
    nodes = nodes[used]
    deg = np.bincount(edges.ravel(), minlength=len(nodes))
    kind = np.where(deg >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    return Lattice(nodes=nodes, edges=edges, offset=np.asarray(offset, dtype=np.float64), node_kind=kind,
                   edge_class=list(B.cls), edge_attrs={"origin": list(B.origin)})
