"""The tower's own body: where its lattice is, which points its structural members explain.

:class:`TowerBody` holds the plan outline of the legs in height slabs (the
convex hull of points along the lattice's ``leg`` members, every
:data:`SLAB_M`) and the structural members inside it, so that

* :meth:`TowerBody.outside` gives a point's signed distance (m) outside the
  outline at its height (negative inside; ``+inf`` above the legs' top or
  below their foot);
* :meth:`TowerBody.explained` tells which points lie on a structural member
  (leg, diagonal, horizontal, plan) of the body: within ``0.6 x`` its width
  plus :data:`EXPLAIN_SLACK_M` of its line -- a member far outside the
  outline (a T-arm the clean lattice called horizontal) is not the body's.

Appliances are mounted outside the lattice (a panel inside the body would
radiate into steel): what lies inside the outline shrunk by
:data:`INTERIOR_M` (ladders, cable trays, plan bracing) is never an
appliance's body.
"""

from __future__ import annotations

import numpy as np

#: height of the slabs the legs' outline is taken in (m)
SLAB_M = 0.5
#: a point within this of a structural member's surface is the member's (m)
EXPLAIN_SLACK_M = 0.045
#: the cubes the points are first taken in to tell which are explained (m)
EXPLAIN_CELL_M = 0.05
#: a cube's nearest samples looked at to tell whether one beam owns all its points
EXPLAIN_CELL_SAMPLES = 12
#: the outline shrunk by this is the inside, where no appliance is (m)
INTERIOR_M = 0.10
#: structural members farther than this outside the outline are not the body's (m)
BODY_REACH_M = 0.30
STRUCTURAL = ("leg", "diagonal", "horizontal", "plan")
#: section widths (m) of members whose width the cloud did not give
DEFAULT_WIDTH = {"leg": 0.12, "diagonal": 0.07, "horizontal": 0.08, "plan": 0.06}


class TowerBody:
    """The body of ``lattice`` (local coordinates); ``widths``: per beam section width (m), NaN unknown."""

    def __init__(self, lattice, widths: np.ndarray | None = None):
        self.lattice = lattice
        cls = np.array([c or "" for c in lattice.edge_class], dtype=object)
        nodes, edges = lattice.nodes, lattice.edges
        leg = np.flatnonzero(cls == "leg")
        pts = _samples(nodes[edges[leg, 0]], nodes[edges[leg, 1]], 0.25)[0] if len(leg) else np.zeros((0, 3))
        self.z0 = float(pts[:, 2].min()) if len(pts) else np.inf
        self.z1 = float(pts[:, 2].max()) if len(pts) else -np.inf
        self.eqs: list[np.ndarray | None] = []
        self.centres: list[np.ndarray | None] = []
        if len(pts):
            from scipy.spatial import ConvexHull, QhullError

            n = int(np.ceil((self.z1 - self.z0) / SLAB_M)) + 1
            for k in range(n):
                z = self.z0 + k * SLAB_M
                sel = pts[np.abs(pts[:, 2] - z) <= SLAB_M][:, :2]
                eq = None
                if len(sel) >= 3:
                    try:
                        eq = ConvexHull(sel).equations  # rows (nx, ny, d): n.p + d <= 0 inside, n unit
                    except QhullError:
                        eq = None
                self.eqs.append(eq)
                self.centres.append(sel.mean(axis=0) if len(sel) else None)
        width = np.full(lattice.n_edges, np.nan) if widths is None else np.asarray(widths, dtype=np.float64)
        default = np.array([DEFAULT_WIDTH.get(c, 0.08) for c in cls])
        width = np.where(np.isfinite(width), np.clip(width, 0.03, 0.3), default)
        mid = 0.5 * (nodes[edges[:, 0]] + nodes[edges[:, 1]]) if lattice.n_edges else np.zeros((0, 3))
        inside = self.outside(mid) <= BODY_REACH_M if len(mid) else np.zeros(0, bool)
        self.beams = np.flatnonzero(np.isin(cls, STRUCTURAL) & inside)
        self.radius = 0.6 * width + EXPLAIN_SLACK_M

    @property
    def ok(self) -> bool:
        return any(e is not None for e in self.eqs)

    def top(self) -> float:
        return self.z1

    def _slab(self, z: np.ndarray) -> np.ndarray:
        return np.round((z - self.z0) / SLAB_M).astype(np.int64)

    def outside(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (m) of points ``p`` (n, 3) outside the legs' outline at their height."""
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        out = np.full(len(p), np.inf)
        if not self.eqs:
            return out
        k = self._slab(p[:, 2])
        idx = np.flatnonzero((k >= 0) & (k < len(self.eqs)))
        # the points by slab (a stable radix sort: each slab's points in their order), not a pass per slab; a
        # slab's rows taken whole and their plan columns made one block (numpy's p[rows, :2] is 3-4x slower),
        # the same matrix product as before; the largest of the hull's sides column by column
        ks = k[idx].astype(np.int16) if len(self.eqs) < 32767 else k[idx]
        order = idx[np.argsort(ks, kind="stable")]
        ends = np.cumsum(np.bincount(ks, minlength=len(self.eqs)))
        p = np.ascontiguousarray(p)  # (taking rows of a strided array would copy all of it each time)
        for s in np.flatnonzero(np.diff(ends, prepend=0)):
            eq = self.eqs[s]
            if eq is None:
                continue
            lo, hi = (ends[s - 1] if s else 0), ends[s]
            rows = order[lo:hi]
            xy = np.ascontiguousarray(p.take(rows, axis=0)[:, :2])
            v = xy @ eq[:, :2].T + eq[:, 2]
            m = v[:, 0].copy()
            for j in range(1, v.shape[1]):
                np.maximum(m, v[:, j], out=m)
            out[rows] = m
        return out

    def centre_at(self, z: float) -> np.ndarray | None:
        """The plan centre of the legs at height ``z`` (the top's above it, the foot's below it)."""
        if not self.centres:
            return None
        k = int(np.clip(np.round((z - self.z0) / SLAB_M), 0, len(self.centres) - 1))
        for d in range(len(self.centres)):
            for j in (k - d, k + d):
                if 0 <= j < len(self.centres) and self.centres[j] is not None:
                    return self.centres[j]
        return None

    def explained(self, p: np.ndarray, chunk: int = 500_000) -> np.ndarray:
        """Whether each point of ``p`` lies on a structural member of the body (see the module doc).

        A point's member is that of the beams' sample nearest it (within the largest radius and a margin);
        the point is explained when it lies within that member's radius of its line.  The points are taken
        cell by cell (:data:`EXPLAIN_CELL_M` cubes) first, with the same answers as asking for every point:
        a cell whose centre lies farther than the reach plus its half-diagonal from every sample has no point
        with a sample within reach (none explained); a cell whose every sample that could be nearest to one
        of its points (within the centre's nearest distance plus the whole diagonal) is of one beam has that
        beam for every point in it (only the distances to that line are taken); the points of the other
        cells are looked up one by one."""
        from scipy.spatial import cKDTree

        from ..cpus import query_workers

        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(p), dtype=bool)
        if not len(self.beams) or not len(p):
            return out
        lat = self.lattice
        a, b = lat.nodes[lat.edges[self.beams, 0]], lat.nodes[lat.edges[self.beams, 1]]
        samples, own = _samples(a, b, 0.04)
        tree = cKDTree(samples)
        reach = float(self.radius[self.beams].max()) + 0.03
        # each beam's direction and length once; the points' distances column by column (numpy's reductions
        # over the rows of an (n, 3) array are slow): the same operations in the same order, the same numbers
        ub = b - a
        Lb = np.maximum(np.sqrt(ub[:, 0] * ub[:, 0] + ub[:, 1] * ub[:, 1] + ub[:, 2] * ub[:, 2]), 1e-12)
        ub = ub / Lb[:, None]
        rad = self.radius[self.beams]

        def on_beam(rows: np.ndarray, m: np.ndarray) -> np.ndarray:
            ux, uy, uz = ub[m, 0], ub[m, 1], ub[m, 2]
            am = a[m]
            rx, ry, rz = p[rows, 0] - am[:, 0], p[rows, 1] - am[:, 1], p[rows, 2] - am[:, 2]
            t = np.clip(rx * ux + ry * uy + rz * uz, 0.0, Lb[m])
            ex, ey, ez = rx - t * ux, ry - t * uy, rz - t * uz
            return np.sqrt(ex * ex + ey * ey + ez * ez) <= rad[m]

        cell_of, centres = _cells(p, EXPLAIN_CELL_M)
        half = 0.5 * np.sqrt(3.0) * EXPLAIN_CELL_M
        eps = 1e-6  # every bound below taken this much on the safe side (a cell left to the points' own query)
        dc, _ = tree.query(centres, distance_upper_bound=reach + half + eps, workers=query_workers())
        # per cell: -1 no point explained, -2 its points asked one by one, >= 0 the beam of all its points
        state = np.where(np.isfinite(dc), -2, -1).astype(np.int32)
        inner = np.flatnonzero(dc + half + eps < reach)
        if len(inner):
            dk, ik = tree.query(centres[inner], k=EXPLAIN_CELL_SAMPLES, distance_upper_bound=reach + 2 * half + eps,
                                workers=query_workers())
            near = dk <= (dc[inner] + 2 * half + eps)[:, None]  # every sample nearest to some point of the cell
            owner = own[np.minimum(ik, len(own) - 1)]
            one = ~near[:, -1] & np.all((owner == owner[:, :1]) | ~near, axis=1)
            state[inner[one]] = owner[one, 0]
        ps = state[cell_of]
        rows = np.flatnonzero(ps >= 0)
        for s in range(0, len(rows), chunk):
            r = rows[s:s + chunk]
            out[r] = on_beam(r, ps[r])
        ask = np.flatnonzero(ps == -2)
        for s in range(0, len(ask), chunk):
            r = ask[s:s + chunk]
            d, i = tree.query(p[r], distance_upper_bound=reach, workers=query_workers())
            hit = np.flatnonzero(np.isfinite(d))
            out[r[hit]] = on_beam(r[hit], own[i[hit]])
        return out


def _cells(p: np.ndarray, h: float):
    """(each point's cell, the cells' centres) of the occupied ``h`` cubes of points ``p``: marked on a dense
    grid of at most :data:`CELL_BLOCK` cubes at a time (the cubes' keys in blocks, the points taken block by
    block from one stable radix sort), not by sorting the points' keys."""
    lo = np.array([p[:, 0].min(), p[:, 1].min(), p[:, 2].min()])
    hi = np.array([p[:, 0].max(), p[:, 1].max(), p[:, 2].max()])
    ni, nj, nk = (np.floor((hi - lo) / h).astype(np.int64) + 1).tolist()  # the largest index + 1 (floor is monotone)
    # the key (i nj + j) nk + k built in place: one array of the points' length and one temporary at a time
    key = np.floor((p[:, 0] - lo[0]) / h).astype(np.int64)
    key *= nj
    key += np.floor((p[:, 1] - lo[1]) / h).astype(np.int64)
    key *= nk
    key += np.floor((p[:, 2] - lo[2]) / h).astype(np.int64)
    n = ni * nj * nk
    size = min(n, CELL_BLOCK)
    occupied = np.zeros(size, dtype=bool)
    index = np.int32 if n < 2 ** 31 else np.int64
    slot = np.zeros(size, dtype=index)  # a cube's index among the occupied
    cell_of = np.empty(len(p), dtype=index)
    keys = []
    if n <= CELL_BLOCK:
        blocks = [(0, None)]
    else:
        part = key // CELL_BLOCK
        part = part.astype(np.int16) if n // CELL_BLOCK < 32767 else part
        order = np.argsort(part, kind="stable")
        ends = np.cumsum(np.bincount(part))
        blocks = [(b * CELL_BLOCK, order[e - c:e]) for b, (c, e) in enumerate(zip(np.diff(ends, prepend=0), ends)) if c]
    count = 0
    for base, rows in blocks:
        kb = key if rows is None else key[rows] - base
        occupied[kb] = True
        used = np.flatnonzero(occupied)
        occupied[used] = False
        slot[used] = np.arange(count, count + len(used))
        cell_of[slice(None) if rows is None else rows] = slot[kb]
        keys.append(used + base)
        count += len(used)
    keys = np.concatenate(keys)
    ci, rest = np.divmod(keys, nj * nk)
    cj, ck = np.divmod(rest, nk)
    return cell_of, lo + (np.c_[ci, cj, ck] + 0.5) * h


#: the most cubes :func:`_cells` marks on one dense grid (a byte and an index each)
CELL_BLOCK = 1 << 22


def _samples(a: np.ndarray, b: np.ndarray, step: float):
    L = np.linalg.norm(b - a, axis=1)
    n = np.ceil(L / step).astype(np.int64) + 1
    own = np.repeat(np.arange(len(a)), n)
    k = np.arange(len(own)) - np.repeat(np.cumsum(n) - n, n)
    t = (k / np.maximum(n - 1, 1)[own])[:, None]
    return a[own] + t * (b[own] - a[own]), own
