"""The inventory's cube neighbourhoods (``core/inventory/voxels.py``) and projections' cuts (``segment.py``) against
the rules written out plainly."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from towerskel.core.inventory.voxels import Grid, neighbourhood_shape


def _cloud(n=20_000, seed=6):
    rng = np.random.default_rng(seed)
    plane = np.c_[rng.uniform(0, 1.0, n), rng.uniform(0, 0.4, n), rng.normal(0, 0.005, n)]
    rod = np.c_[rng.normal(1.5, 0.01, n // 4), rng.normal(0.2, 0.01, n // 4), rng.uniform(-0.5, 0.5, n // 4)]
    return np.concatenate([plane, rod])


def test_grid_lookup_finds_each_cube_and_nothing_else():
    p = _cloud()
    g = Grid(p, 0.08)
    where = {tuple(v): k for k, v in enumerate(g.ijk.tolist())}
    rng = np.random.default_rng(1)
    q = np.concatenate([g.ijk + rng.integers(-3, 4, size=g.ijk.shape), rng.integers(-400, 400, size=(500, 3)),
                        g.ijk[:5] + [10**6, 0, 0]])
    want = np.array([where.get(tuple(v), -1) for v in q.tolist()])
    got = g.lookup(q)
    assert (want >= 0).any() and (want < 0).any()
    assert np.array_equal(got, want)


def test_neighbourhood_shape_is_each_cubes_weighted_covariance():
    p = _cloud(6_000)
    cell, radius = 0.02, 0.05
    ijk = np.floor(p / cell).astype(np.int64)
    keys, inv = np.unique(ijk, axis=0, return_inverse=True)
    inv = inv.ravel()
    count = np.bincount(inv).astype(np.float64)
    centre = np.stack([np.bincount(inv, weights=p[:, k]) for k in range(3)], axis=1) / count[:, None]
    vals, vecs, n_near = neighbourhood_shape(centre, count, radius)
    tree = cKDTree(centre)
    for c in np.random.default_rng(2).choice(len(centre), 40, replace=False):
        near = tree.query_ball_point(centre[c], radius)
        cov = np.cov(centre[near].T, aweights=count[near], bias=True)
        want = np.sort(np.linalg.eigvalsh(cov))[::-1]
        assert n_near[c] == len(near)
        assert np.allclose(vals[c], np.maximum(want, 0.0), rtol=1e-9, atol=1e-15)
        assert abs(abs(vecs[c][2] @ np.linalg.eigh(cov)[1][:, 0]) - 1.0) < 1e-6 or want[1] - want[2] < 1e-12


def test_split_projections_the_same_with_each_profile_taking_its_own_percentiles(monkeypatch):
    """split_projections hands each profile the axes' percentiles it took once: the same cuts as each profile
    taking them itself."""
    from towerskel.core.inventory import segment

    rng = np.random.default_rng(9)
    clouds = []
    for k in range(6):  # two panels side by side, a gap of 5-25 cm between them, in noise
        gap = 0.05 + 0.04 * k
        a = np.c_[rng.uniform(0, 0.3, 3000), rng.normal(0, 0.006, 3000), rng.uniform(0, 1.4, 3000)]
        b = a[rng.permutation(3000)] + [0.3 + gap, 0.0, rng.uniform(-0.2, 0.2)]
        clouds.append(np.concatenate([a, b, rng.uniform(-0.1, 0.8, (40, 3))]))
    want_parts = []
    own = segment._profile
    monkeypatch.setattr(segment, "_profile", lambda q, k, i, cell, min_count, extent=None: own(q, k, i, cell, min_count))
    for p in clouds:
        want_parts.append(segment.split_projections(p, 3000 / 0.42))
    monkeypatch.setattr(segment, "_profile", own)
    cuts = 0
    for p, want in zip(clouds, want_parts):
        got = segment.split_projections(p, 3000 / 0.42)
        assert len(got) == len(want) and all(np.array_equal(g, w) for g, w in zip(got, want))
        cuts += len(got) > 1
    assert cuts >= 3  # the panels are cut apart
