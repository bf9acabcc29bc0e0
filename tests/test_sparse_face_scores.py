"""The face search's line scores (towerskel.core.sparse.faces) are those of every line and point compared."""

from __future__ import annotations

import numpy as np

from towerskel.core.sparse import faces


def _scores_pair_by_pair(z, v, z0, z1, sign, delta, offs, ref, weight=None):
    """line_scores written out over every (slope, offset, point): the definition."""
    slopes = faces.face_slopes(sign)
    S = np.zeros((len(slopes), len(offs)))
    m = (z >= z0) & (z <= z1)
    zz, vv = z[m], v[m]
    sid = np.floor((zz - z0) / faces.COUNT_SLICE).astype(np.int64)
    w = faces.OUTSIDE_WEIGHT if weight is None else weight
    for i, s in enumerate(slopes):
        r = sign * (vv[None, :] - (offs[:, None] + s * (zz[None, :] - ref)))
        for j in range(len(offs)):
            S[i, j] = len(set(sid[np.abs(r[j]) < delta])) - w * len(set(sid[r[j] > faces.OUTSIDE]))
    return S


def _table_pair_by_pair(z, v, z0, z1, sign, delta, free_below=None):
    m = (z >= z0) & (z <= z1)
    zz, vv = z[m], v[m]
    zm = 0.5 * (z0 + z1)
    offs = faces.side_offsets(vv, sign)
    slopes = faces.face_slopes(sign)
    sid = np.floor((zz - z0) / faces.COUNT_SLICE).astype(np.int64)
    ns = int(np.floor((z1 - z0) / faces.COUNT_SLICE)) + 1
    near = np.zeros((len(slopes), len(offs), ns), dtype=np.int32)
    out = np.zeros_like(near)
    counts = zz >= (z0 if free_below is None else free_below)
    for i, s in enumerate(slopes):
        r = sign * (vv[None, :] - (offs[:, None] + s * (zz[None, :] - zm)))
        for j in range(len(offs)):
            near[i, j, sid[np.abs(r[j]) < delta]] = 1
            out[i, j, sid[(r[j] > faces.OUTSIDE) & counts]] = 1
    return offs, np.cumsum(near - faces.OUTSIDE_WEIGHT * out, axis=2)


def _face_points(seed):
    """A leaning face's points (legs, braces across it) with points inside the body and a few outside."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0, 20, 1500)
    v = np.where(rng.uniform(size=1500) < 0.6, 3.0 - 0.08 * z, rng.uniform(-3, 3, 1500))
    v = v + rng.normal(scale=0.05, size=1500)
    v[:30] += rng.uniform(0.3, 2.0, 30)  # outside the face
    # points right on the lines' boundaries: offsets' grid +- delta and +- OUTSIDE exactly
    grid = np.round(v[30:90] / faces.OFFSET_STEP) * faces.OFFSET_STEP
    v[30:60] = grid[:30] + 0.25
    v[60:90] = grid[30:] - faces.OUTSIDE
    z[30:90] = 10.0
    return z, v


def test_line_scores_are_those_of_every_line_and_point():
    for seed in range(3):
        z, v = _face_points(seed)
        for sign in (1.0, -1.0):
            vs = sign * v
            for offs in (np.arange(0.0, 3.5, faces.OFFSET_STEP) * sign, np.array([2.2 * sign]),
                         np.array([0.1, 0.5, 0.52, 1.9, 3.0]) * sign):  # even, one, uneven
                offs = np.sort(offs)
                slopes, S = faces.line_scores(z, vs, 1.0, 19.0, sign, 0.25, offs, 10.0, weight=seed % 2 + 1)
                assert np.array_equal(S, _scores_pair_by_pair(z, vs, 1.0, 19.0, sign, 0.25, offs, 10.0, seed % 2 + 1))
                assert S.max() - S.min() >= 5  # lines to choose between


def test_support_tables_are_those_of_every_line_and_point():
    for seed in range(2):
        z, v = _face_points(seed + 5)
        for sign, free in ((1.0, None), (-1.0, 4.0)):
            vs = sign * v
            offs, _, _, table = faces._support_table(z, vs, 0.0, 20.0, sign, 0.25, free)
            ref_offs, ref = _table_pair_by_pair(z, vs, 0.0, 20.0, sign, 0.25, free)
            assert np.array_equal(offs, ref_offs) and np.array_equal(table, ref)
            assert np.ptp(table[..., -1]) >= 10  # lines to choose between
