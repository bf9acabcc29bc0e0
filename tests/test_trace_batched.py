"""The trace's lines grown many at once and seeds grown ahead of their turn give what one at a time gives."""

from __future__ import annotations

import numpy as np

from towerskel.core.clean import trace
from towerskel.core.spatial import cKDTree


def _lattice_points(seed=0):
    """Points along the members of two 4 x 6 m faces, their horizontals and a few stray points (m)."""
    rng = np.random.default_rng(seed)
    segs = [((0, 0, 0), (0.3, 0, 6)), ((4, 0, 0), (3.7, 0, 6)), ((0, 0, 0), (3.7, 0, 6)), ((4, 0, 0), (0.3, 0, 6)),
            ((0.3, 0, 6), (3.7, 0, 6)), ((0, 0, 0), (4, 0, 0)), ((0, 4, 0), (0.3, 3.7, 6)), ((0, 0, 0), (0, 4, 0)),
            ((0.3, 0, 6), (0.3, 3.7, 6)), ((0, 0, 3), (0.15, 3.85, 3))]
    out = []
    for a, b in np.asarray(segs, dtype=np.float64):
        t = np.sort(rng.uniform(0, 1, int(np.linalg.norm(b - a) / 0.12)))
        out.append(a + np.outer(t, b - a) + rng.normal(scale=0.02, size=(len(t), 3)))
    out.append(rng.uniform([0, 0, 0], [4, 4, 6], size=(40, 3)))
    return np.vstack(out)


def _same(a, b):
    if a is None or b is None:
        return a is None and b is None
    return (np.array_equal(a[0], b[0]) and a[1].tobytes() == b[1].tobytes() and a[2].tobytes() == b[2].tobytes()
            and a[3] == b[3] and a[4] == b[4])


def test_lines_grown_together_are_those_grown_one_at_a_time():
    xyz = _lattice_points()
    tree = cKDTree(xyz)
    dirs, count, _ = trace.local_lines(xyz, tree, 0.6, 0.06, 24)
    rng = np.random.default_rng(1)
    seeds = rng.choice(len(xyz), size=60, replace=False)
    starts = xyz[seeds] + rng.normal(scale=0.05, size=(len(seeds), 3))  # some start off every member
    for iterations, gap in ((3, 0.6), (1, 1.0)):
        together = trace.grow_lines(xyz, tree, starts, dirs[seeds], 0.06, gap, iterations=iterations)
        alone = [trace.grow_line(xyz, tree, c.copy(), d, 0.06, gap, iterations=iterations)
                 for c, d in zip(starts, dirs[seeds])]
        assert all(_same(a, b) for a, b in zip(together, alone))
        assert sum(r is not None for r in alone) >= 30  # lines were found, not only nothing
    far = trace.grow_lines(xyz, tree, [[50.0, 50, 50]], [[0.0, 0, 1]], 0.06, 0.6)  # nothing near: none
    assert far == [None]


def test_the_points_near_lines_gathered_together_are_each_lines_own():
    xyz = _lattice_points(2)
    tree = cKDTree(xyz)
    rng = np.random.default_rng(3)
    C = xyz[rng.choice(len(xyz), size=25)]
    D = rng.normal(size=(25, 3))
    D /= np.linalg.norm(D, axis=1)[:, None]
    lo, hi = -rng.uniform(0.1, 3, 25), rng.uniform(0.1, 3, 25)
    idx, t, of = trace._runs_near(xyz, tree, C, D, lo, hi, 0.08)
    for j in range(25):
        i1, t1 = trace._run_near(xyz, tree, C[j], D[j], lo[j], hi[j], 0.08)
        assert np.array_equal(idx[of == j], i1) and t[of == j].tobytes() == t1.tobytes()
    assert len(idx) > 25


def test_medians_and_ends_are_numpys():
    rng = np.random.default_rng(4)
    values = [rng.normal(size=n) for n in (1, 2, 3, 4, 7, 50, 51)] + [np.array([1.0, 1.0, 2.0, 2.0])]
    med, low, high = trace._medians_and_ends(values)
    assert med.tolist() == [float(np.median(v)) for v in values]
    assert low.tolist() == [v.min() for v in values] and high.tolist() == [v.max() for v in values]


def test_seeds_in_turn_skip_those_marked_before_their_turn():
    order = np.array([5, 3, 9, 0, 7, 1, 8, 2, 6, 4])
    passed = np.zeros(10, dtype=bool)
    passed[9] = True
    asked = []

    def grow(batch):
        asked.extend(batch.tolist())
        return [10 * s for s in batch.tolist()]

    seen = []
    for s, res in trace.in_turn(order, passed, grow):
        assert res == 10 * s
        seen.append(s)
        if s == 3:  # a member found at 3 covers 0 and 8: their turn passes
            passed[[0, 8]] = True
    assert seen == [5, 3, 7, 1, 2, 6, 4]
    assert 9 not in asked and len(asked) == len(set(asked))  # none grown twice, none marked in advance


def test_a_trace_is_the_same_whatever_the_batch(monkeypatch):
    xyz = _lattice_points(5)
    ref = trace.trace_members(xyz, 0.12)
    for first, most in ((1, 1), (3, 7), (64, 64)):
        monkeypatch.setattr(trace, "FIRST_BATCH", first)
        monkeypatch.setattr(trace, "MAX_BATCH", most)
        got = trace.trace_members(xyz, 0.12)
        assert got.members.centre.tobytes() == ref.members.centre.tobytes()
        assert got.members.dir.tobytes() == ref.members.dir.tobytes()
        assert np.array_equal(got.point_member, ref.point_member) and got.seeds_tried == ref.seeds_tried
    assert len(ref.members) >= 8
