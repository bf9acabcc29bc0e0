"""scipy.sparse.csgraph's functions without the package (towerskel.core.csgraph) and the legs' plan hull margin
without Qhull (towerskel.core.clean.legs.hull_margin): the same answers as scipy's."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from towerskel.core.clean.legs import hull_margin


def _fresh(code: str) -> str:
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_csgraph_loads_without_the_package_nor_scipy_linalg_and_the_package_reuses_it():
    out = _fresh("""
        import sys
        import numpy as np
        from scipy.sparse import coo_matrix
        from towerskel.core.csgraph import connected_components, dijkstra
        print("package:", "scipy.sparse.csgraph" in sys.modules, "linalg:", "scipy.linalg" in sys.modules)
        rng = np.random.default_rng(0)
        pairs = rng.integers(0, 300, size=(250, 2))
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(300, 300))
        n, lab = connected_components(g, directed=False)
        d, pred = dijkstra(g.tocsr(), directed=False, indices=0, return_predecessors=True)
        import scipy.sparse.csgraph as C
        n2, lab2 = C.connected_components(g, directed=False)
        d2, pred2 = C.dijkstra(g.tocsr(), directed=False, indices=0, return_predecessors=True)
        print("same:", C.connected_components is connected_components, C.dijkstra is dijkstra)
        print("answers:", n == n2 and bool((lab == lab2).all() and (pred == pred2).all()
                                           and np.array_equal(d, d2)))
    """)
    assert "package: False linalg: False" in out
    assert "same: True True" in out
    assert "answers: True" in out


def _qhull_margin(pts):
    from scipy.spatial import ConvexHull, QhullError

    try:
        eq = ConvexHull(pts).equations
    except QhullError:
        return None
    return float((eq[:, :2] @ pts[-1] + eq[:, 2]).max())


@pytest.mark.parametrize("seed", range(4))
def test_hull_margin_is_qhull_s(seed):
    """Random plan sets of 3-40 points (the legs' test takes 4-8), their last point inside, on or outside the
    others' hull, rounded to a grid so points repeat and three can lie on one line: the margin Qhull's
    equations give, to rounding, and None exactly where Qhull refuses the points."""
    rng = np.random.default_rng(seed)
    for trial in range(300):
        m = int(rng.integers(3, 40))
        pts = rng.normal(size=(m, 2)) * rng.uniform(0.1, 5.0)
        if trial % 3 == 0:
            pts = np.round(pts * 2) / 2  # repeated points, collinear triples
        if trial % 5 == 0:
            pts[-1] = pts[:-1].mean(axis=0)  # well inside
        ours, theirs = hull_margin(pts), _qhull_margin(pts)
        assert (ours is None) == (theirs is None), (pts, ours, theirs)
        if ours is not None:
            assert abs(ours - theirs) <= 1e-12 * max(1.0, float(np.abs(pts).max())), (pts, ours, theirs)


def test_hull_margin_of_points_on_one_line_or_one_point_is_none():
    t = np.arange(6.0)[:, None]
    assert hull_margin(np.hstack([t, 2 * t + 1])) is None  # exactly on one line
    assert _qhull_margin(np.hstack([t, 2 * t + 1])) is None
    assert hull_margin(np.zeros((4, 2))) is None
    # on one line but for rounding: Qhull refuses them (every point on the hull, in the legs' test), here a
    # sliver every point of which is on it to rounding -- the same answer for any tolerance above 1e-12
    t = np.linspace(0, 1, 6)[:, None]
    near = np.hstack([t, 2 * t + 1])
    assert _qhull_margin(near) is None
    assert abs(hull_margin(near) or 0.0) < 1e-12


def test_hull_margin_inside_on_and_outside():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    assert hull_margin(np.vstack([square, [1.0, 0.5]])) == pytest.approx(-0.5)  # 0.5 from the nearest side
    assert hull_margin(np.vstack([square, [2.0, 1.0]])) == pytest.approx(0.0, abs=1e-15)  # on a side
    assert hull_margin(np.vstack([square, [3.0, 1.0]])) == pytest.approx(0.0, abs=1e-15)  # a vertex of the hull
