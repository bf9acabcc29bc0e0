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
