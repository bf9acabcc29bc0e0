"""The comparison's quick paths give what the plain computation gives: the points about a place from the slab
index (the set, and its order, which the registration's even samples are taken in)."""

from __future__ import annotations

import numpy as np

from towerskel.core.compare.appliances import SLAB_M, SlabIndex


def _brute(xyz, c, r):
    """The points within ``r`` of ``c`` in each coordinate, by slab (stable) and by index within one."""
    inside = np.flatnonzero(np.all(np.abs(xyz - c) <= r, axis=1))
    slab = np.clip(np.floor((xyz[inside, 2] - xyz[:, 2].min()) / SLAB_M), 0, 32000)
    return inside[np.argsort(slab, kind="stable")]


def test_slab_index_cube_is_the_brute_force_set_in_its_order():
    rng = np.random.default_rng(3)
    xyz = rng.uniform([-4, -4, 0], [4, 4, 30], size=(200_000, 3))
    xyz[:1000, 2] = np.round(xyz[:1000, 2], 1)  # points on slab boundaries
    index = SlabIndex(xyz)
    for c, r in [((0.0, 0.0, 15.0), 2.0), ((3.9, -3.9, 0.1), 0.7), ((1.0, 2.0, 29.9), 5.0),
                 ((0.0, 0.0, 10.0), 0.5), ((9.0, 9.0, 50.0), 1.0), ((0.0, 0.0, 15.0), 40.0)]:
        got = index.cube(np.array(c), r)
        assert np.array_equal(got, _brute(xyz, np.array(c), r)), (c, r)
    assert len(index.cube(np.array((0.0, 0.0, 15.0)), 40.0)) == len(xyz)
    assert len(index.cube(np.array((9.0, 9.0, 50.0)), 1.0)) == 0


def test_slab_index_cube_points_are_the_cubes_rows_asked_again_and_again():
    # a slab's rows are gathered the first time a cube reaches it and kept: the same rows, in the cube's
    # order, on the first call and on later ones overlapping it (the registration asks about one place often)
    rng = np.random.default_rng(4)
    xyz = rng.uniform([-4, -4, 0], [4, 4, 30], size=(100_000, 3))
    index = SlabIndex(xyz)
    for c, r in [((0.0, 0.0, 15.0), 2.0), ((0.3, 0.1, 15.4), 1.5), ((0.0, 0.0, 15.0), 2.0), ((3.9, -3.9, 0.1), 0.7),
                 ((9.0, 9.0, 50.0), 1.0), ((0.0, 0.0, 15.0), 40.0)]:
        want = _brute(xyz, np.array(c), r)
        assert np.array_equal(index.cube(np.array(c), r), want), (c, r)
        got = index.cube_points(np.array(c), r)
        assert got.shape == (len(want), 3) and np.array_equal(got, xyz[want]), (c, r)
    assert index._slab_rows and len(index._slab_rows) == len(index.starts) - 1  # every slab gathered once, kept
    empty = SlabIndex(np.zeros((0, 3)))
    assert empty.cube(np.zeros(3), 1.0).shape == (0,) and empty.cube_points(np.zeros(3), 1.0).shape == (0, 3)


def test_chord_assign_in_passes_is_the_one_pass_assignment(monkeypatch):
    # ChordGrid.assign takes large point sets in passes of ASSIGN_PASS points: the same rows, members, positions
    # and offsets, in the same order, bit for bit, as one pass over all of them (with and without given chords)
    import towerskel.core.compare.evidence as ev

    rng = np.random.default_rng(5)
    a = rng.uniform([-3, -3, 0], [3, 3, 20], size=(40, 3))
    chords = ev.Chords(a, a + rng.normal(0, 2.0, size=(40, 3)))
    grid = ev.ChordGrid(chords, 0.3)
    xyz = np.concatenate([chords.a + rng.uniform(0, 1, (40, 1)) * (chords.b - chords.a) for _ in range(500)])
    xyz = xyz + rng.normal(0, 0.15, size=xyz.shape)
    given = grid.chords_of(xyz)
    given[::7] = -1
    monkeypatch.setattr(ev, "ASSIGN_PASS", len(xyz) + 1)
    whole = grid.assign(xyz), grid.assign(xyz, given)
    monkeypatch.setattr(ev, "ASSIGN_PASS", 997)
    passes = grid.assign(xyz), grid.assign(xyz, given)
    assert len(whole[0][0]) > 10_000 and len(whole[1][0]) < len(whole[0][0])
    for w, p in zip(whole, passes):
        for x, y in zip(w, p):
            assert x.dtype == y.dtype and np.array_equal(x, y)


def test_collector_paused_during_a_comparison_and_as_it_was_after():
    import gc

    from towerskel.core.compare.compare import collector_paused

    assert gc.isenabled()
    with collector_paused():
        assert not gc.isenabled()
        with collector_paused():  # nested: still off, and not turned on by the inner one
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # off before: left off
    finally:
        gc.enable()
    try:
        with collector_paused():
            raise ValueError("a failing comparison")
    except ValueError:
        pass
    assert gc.isenabled()


def test_nearest_tracker_is_the_trees_query_round_after_round():
    # the registration's nearest points asked again only where they may have changed: every round the index and
    # the distance of tree.query, bit for bit -- small steps (most points kept), large ones (most asked again),
    # points moved onto a target point's twin (a tie: the one-neighbour query's choice)
    from towerskel.core.compare.appliances import ICP_LEAF_SIZE, Nearest
    from towerskel.core.spatial import cKDTree

    rng = np.random.default_rng(6)
    dst = rng.uniform(-0.7, 0.7, size=(20_000, 3)) * [1.0, 0.3, 0.1]
    dst = np.concatenate([dst, dst[:50]])  # duplicated points: exact ties
    tree = cKDTree(dst, leafsize=ICP_LEAF_SIZE)
    src = dst[rng.choice(len(dst), 1500, replace=False)] + rng.normal(0, 0.004, size=(1500, 3))
    src[:30] = dst[:30]  # on a duplicated point
    nearest = Nearest(tree, dst)
    asked, ask = [], nearest._ask
    nearest._ask = lambda pts: (asked.append(len(pts)), ask(pts))[1]
    for step in [0.0, 1e-5, 3e-4, 2e-3, 0.05, 1e-6, 0.0, 0.2, 1e-7]:
        t = rng.normal(0, step, 3) if step else np.zeros(3)
        a = rng.normal(0, step, 3)
        c, s = np.cos(a[0]), np.sin(a[0])
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        moved = src @ R.T + t
        d, j = nearest.query(moved)
        d0, j0 = tree.query(moved, workers=1)
        assert np.array_equal(j, j0) and np.array_equal(d, d0), step
    assert asked[0] == len(src) and sum(asked) < 0.75 * 9 * len(src)  # the small steps ask fewer again


def test_icp_with_the_tracker_is_the_plain_icp():
    # the ICP's rounds on the tracked nearest points give the plain ICP's motion, residual and share exactly
    import towerskel.core.compare.appliances as ap
    from towerskel.core.spatial import cKDTree

    rng = np.random.default_rng(7)
    body = rng.uniform(-0.5, 0.5, size=(8000, 3)) * [1.4, 0.3, 0.13]
    a = 0.02
    R0 = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    dst = body @ R0.T + [0.03, -0.01, 0.005] + rng.normal(0, 0.003, size=body.shape)
    src = body[::3] + rng.normal(0, 0.003, size=body[::3].shape)

    class Plain:  # the tree's own query every round
        def __init__(self, tree, dst):
            self.tree = tree

        def query(self, moved):
            return self.tree.query(moved, workers=1)

    tree = cKDTree(dst, leafsize=ap.ICP_LEAF_SIZE)
    got = ap.icp(src, dst, 0.05, tree=tree)
    tracker = ap.Nearest
    try:
        ap.Nearest = Plain
        want = ap.icp(src, dst, 0.05, tree=tree)
    finally:
        ap.Nearest = tracker
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert got[2:] == want[2:] and got[3] > 0.9


def test_binomial_cdf_is_scipy_stats_binom_cdf():
    # the members' fewer-points test without scipy.stats: the same function of scipy.special, bit for bit,
    # with k = n (1), n = 0, NaN counts taken as 0 (fewer_points' own cleaning)
    from scipy.stats import binom

    from towerskel.core.compare.members import binomial_cdf, fewer_points

    rng = np.random.default_rng(8)
    for scale in (3, 40, 5000):
        n_from = rng.integers(0, scale, 4000).astype(float)
        n_to = rng.integers(0, scale, 4000).astype(float)
        n_to[::11] = 0.0
        n_from[::13] = 0.0
        n = np.round(n_from + n_to)
        for p in (0.1, 0.5, 0.83):
            assert np.array_equal(binomial_cdf(n_to, n, p), binom.cdf(n_to, n, p)), (scale, p)
    n_from, n_to = np.array([50.0, 0.0, np.nan, 40.0, 3.0]), np.array([0.0, 0.0, 5.0, 38.0, 0.0])
    got = fewer_points(n_from, n_to, 1.0, 1)
    want = binom.cdf(np.round(np.nan_to_num(n_to)), np.round(np.nan_to_num(n_from) + n_to), 0.5) < 0.01
    assert np.array_equal(got, want) and got[0] and not got[1:].any()


def test_dilate_is_scipy_binary_dilation():
    # the chords' cells grown by a ball without scipy.ndimage: the same cells, at the grid's faces too
    from scipy.ndimage import binary_dilation

    from towerskel.core.compare.evidence import dilate

    rng = np.random.default_rng(9)
    for shape, share in (((40, 30, 90), 0.004), ((6, 5, 7), 0.3), ((3, 1, 4), 0.5)):
        mask = rng.random(shape) < share
        mask[0, 0, 0] = mask[-1, -1, -1] = True
        for reach in (1, 2, 3):
            ball = np.linalg.norm(np.stack(np.meshgrid(*[np.arange(-reach, reach + 1)] * 3, indexing="ij")),
                                  axis=0) <= reach + 0.5
            assert np.array_equal(dilate(mask, ball), binary_dilation(mask, structure=ball)), (shape, reach)
    assert not dilate(np.zeros((4, 4, 4), dtype=bool), np.ones((3, 3, 3), dtype=bool)).any()
