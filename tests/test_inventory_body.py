"""TowerBody.explained decides cell by cell first: the same answers as asking the KD-tree for every point."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from towerskel.core.inventory import body as body_mod
from towerskel.core.inventory.body import TowerBody, _cells, _samples
from towerskel.core.synthetic import build_tower, get_preset


def _point_by_point(body: TowerBody, p: np.ndarray) -> np.ndarray:
    """Every point's nearest beam sample looked up, then its distance to that beam's line (the rule itself)."""
    lat = body.lattice
    a, b = lat.nodes[lat.edges[body.beams, 0]], lat.nodes[lat.edges[body.beams, 1]]
    samples, own = _samples(a, b, 0.04)
    reach = float(body.radius[body.beams].max()) + 0.03
    d, i = cKDTree(samples).query(p, distance_upper_bound=reach)
    out = np.zeros(len(p), dtype=bool)
    hit = np.flatnonzero(np.isfinite(d))
    m = own[i[hit]]
    u = b - a
    L = np.maximum(np.sqrt(u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1] + u[:, 2] * u[:, 2]), 1e-12)
    u = u / L[:, None]
    r = p[hit] - a[m]
    t = np.clip(r[:, 0] * u[m, 0] + r[:, 1] * u[m, 1] + r[:, 2] * u[m, 2], 0.0, L[m])
    e = r - t[:, None] * u[m]
    out[hit] = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2]) <= body.radius[body.beams][m]
    return out


@pytest.fixture(scope="module")
def tower():
    lat = build_tower(get_preset("default"))
    body = TowerBody(lat)
    rng = np.random.default_rng(5)
    a, b = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    k = rng.integers(0, lat.n_edges, 150_000)
    along = a[k] + rng.random((len(k), 1)) * (b[k] - a[k])
    off = rng.normal(size=(len(k), 3))
    off *= (rng.random(len(k)) * 0.15 / np.linalg.norm(off, axis=1))[:, None]  # 0-15 cm off the members' lines
    joints = lat.nodes[rng.integers(0, lat.n_nodes, 30_000)] + rng.normal(0, 0.08, (30_000, 3))
    lo, hi = lat.nodes.min(axis=0) - 1.0, lat.nodes.max(axis=0) + 1.0
    loose = lo + rng.random((40_000, 3)) * (hi - lo)
    return body, np.concatenate([along + off, joints, loose])


def test_explained_equals_the_point_by_point_rule(tower):
    body, p = tower
    want = _point_by_point(body, p)
    got = body.explained(p)
    assert 0.2 < want.mean() < 0.8  # both sides of the rule are exercised
    assert np.array_equal(got, want)


def test_explained_the_same_with_the_cells_in_many_blocks(tower, monkeypatch):
    body, p = tower
    whole = body.explained(p)
    monkeypatch.setattr(body_mod, "CELL_BLOCK", 1 << 12)
    assert np.array_equal(body.explained(p), whole)


def test_cells_group_the_points_by_cube(tower, monkeypatch):
    _, p = tower
    h = 0.05
    lo = p.min(axis=0)
    ijk = np.floor((p - lo) / h).astype(np.int64)
    for block in (body_mod.CELL_BLOCK, 1 << 12):
        monkeypatch.setattr(body_mod, "CELL_BLOCK", block)
        cell_of, centres = _cells(p, h)
        assert len(centres) == len(np.unique(ijk, axis=0))
        assert np.all(np.abs(p - centres[cell_of]) <= 0.5 * h + 1e-9)  # every point in its own cube
        # two points share a cell exactly when they share a cube
        first = np.unique(cell_of, return_index=True)[1]
        assert np.array_equal(ijk[first][cell_of], ijk)


def _outside_slab_by_slab(body: TowerBody, p: np.ndarray) -> np.ndarray:
    """The signed distance outside the legs' outline, one slab at a time on that slab's own rows (the rule itself)."""
    out = np.full(len(p), np.inf)
    k = body._slab(p[:, 2])
    for s, eq in enumerate(body.eqs):
        sel = np.flatnonzero(k == s)
        if eq is not None and len(sel):
            out[sel] = (p[sel, :2] @ eq[:, :2].T + eq[:, 2]).max(axis=1)
    return out


def test_outside_equals_the_slab_by_slab_rule(tower):
    body, p = tower
    rng = np.random.default_rng(8)
    p = np.concatenate([p, p[rng.integers(0, len(p), 20_000)] + [0.0, 0.0, 60.0]])  # above the legs: +inf
    want = _outside_slab_by_slab(body, p)
    got = body.outside(p)
    assert np.isinf(want).any() and (want < 0).any() and (want[np.isfinite(want)] > 0).any()
    assert np.array_equal(got, want)
    assert np.array_equal(body.outside(p[:1]), want[:1]) and len(body.outside(p[:0])) == 0
