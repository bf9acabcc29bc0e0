"""Line fits on cells (CleanParams.fit_cell): a cell's count, centroid and covariance stand exactly for
its points, so the least-squares lines and moments are those of the points; and the neighbour pairs a
grid computes once serve every stage."""

import numpy as np
import pytest

from towerskel.core.clean.geometry import cell_moments, fit_lines_grouped, line_moments
from towerskel.core.voxel_parts import neighbour_pairs
from towerskel.core.voxels import voxelize


def _bars(seed=0, n=20_000):
    """Points along three noisy bars (three groups), in a frame far from the origin."""
    rng = np.random.default_rng(seed)
    starts = np.array([[0.0, 0.0, 0.0], [5.0, 0.5, 0.0], [0.2, 6.0, 4.0]])  # apart: no cell holds two bars
    dirs = np.array([[1.0, 0.2, 3.0], [-0.5, 1.0, 0.3], [0.0, 0.1, -1.0]])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    lab = rng.integers(0, 3, n)
    t = rng.uniform(0, 2.0, n)
    xyz = starts[lab] + t[:, None] * dirs[lab] + rng.normal(scale=0.02, size=(n, 3)) + 500.0
    return xyz, lab, dirs


def test_cells_hold_the_points_moments():
    xyz, _, _ = _bars()
    cells = cell_moments(xyz, 0.05)
    assert cells.count.sum() == len(xyz)
    assert len(cells) < len(xyz) / 3  # gathered, not one cell per point
    mean = (cells.xyz * cells.count[:, None]).sum(0) / cells.count.sum()
    assert np.allclose(mean, xyz.mean(0), atol=1e-9)
    c = cells.xyz - mean
    pairs = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    cov = np.array([(cells.count * (c[:, a] * c[:, b] + cells.cov[:, k])).sum() for k, (a, b) in enumerate(pairs)])
    p = xyz - xyz.mean(0)
    want = np.array([(p[:, a] * p[:, b]).sum() for a, b in pairs])
    assert np.allclose(cov, want, rtol=1e-9, atol=1e-9)
    again = cell_moments(xyz, 0.05)  # the same cells for the same points, to the bit
    assert np.array_equal(again.xyz, cells.xyz) and np.array_equal(again.cov, cells.cov)


def test_fit_on_cells_is_the_fit_on_their_points():
    xyz, lab, dirs = _bars(1)
    size = 0.05
    cells = cell_moments(xyz, size)
    # each cell's group: the group of its points (cells small enough that the bars never share one)
    g = voxelize(xyz, size, memory_limit=1 << 62)
    cell_lab = np.zeros(len(cells), dtype=np.int64)
    cell_lab[g.point_voxel] = lab
    assert np.all(cell_lab[g.point_voxel] == lab), "a cell holds points of two bars"
    c0, d0, n0, _ = fit_lines_grouped(xyz, lab, 3, iterations=0)
    c1, d1, n1, _ = fit_lines_grouped(cells.xyz, cell_lab, 3, iterations=0, cells=cells)
    assert np.array_equal(n0, n1)
    assert np.allclose(c0, c1, atol=1e-9)
    assert np.allclose(np.abs((d0 * d1).sum(1)), 1.0, atol=1e-12)
    assert np.all(np.abs((d1 * dirs).sum(1)) > 0.999)  # and it is the bars' direction
    a0, x0 = line_moments(xyz, lab, 3, c0, d0)
    a1, x1 = line_moments(cells.xyz, cell_lab, 3, c0, d0, cells=cells)
    assert np.allclose(a0, a1, rtol=1e-9) and np.allclose(x0, x1, rtol=1e-9)
    # the robust fit on cells trims whole cells and still finds each bar
    c2, d2, n2, spread = fit_lines_grouped(cells.xyz, cell_lab, 3, iterations=2, floor=0.025, cells=cells)
    assert np.all(np.abs((d2 * dirs).sum(1)) > 0.999)
    assert np.all(n2 > 0.5 * np.bincount(lab)) and np.all(spread < 0.05)


def test_cells_moments_in_two_threads_are_the_same_bits(monkeypatch):
    """From THREADED_MOMENTS_MIN_POINTS on (two cores), the columns' sums are taken in two threads: each
    column is still one bincount, so the cells, centroids and moments equal the one-thread route's."""
    import towerskel.core.clean.geometry as geometry
    import towerskel.core.voxels as voxels

    rng = np.random.default_rng(11)
    xyz = rng.normal(size=(30_001, 3)) * [0.4, 0.3, 2.0] + [5.0, -3.0, 10.0]
    monkeypatch.setattr(voxels, "second_core_free", lambda: True)
    monkeypatch.setattr(geometry, "THREADED_MOMENTS_MIN_POINTS", 10**12)
    monkeypatch.setattr(voxels, "THREADED_COUNT_MIN_POINTS", 10**12)
    one = cell_moments(xyz, 0.05)
    monkeypatch.setattr(geometry, "THREADED_MOMENTS_MIN_POINTS", 100)
    monkeypatch.setattr(voxels, "THREADED_COUNT_MIN_POINTS", 100)
    two = cell_moments(xyz, 0.05)
    assert len(one) == len(two) > 1000
    for name in ("xyz", "count", "cov"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))


def test_empty_cloud_has_no_cells():
    cells = cell_moments(np.zeros((0, 3)), 0.05)
    assert len(cells) == 0 and cells.cov.shape == (0, 6)


@pytest.mark.parametrize("seed", [0, 1])
def test_grid_pairs_once_and_isolated_voxels_from_runs(seed):
    from towerskel.core.voxel_parts import voxel_labels
    from towerskel.core.components import component_labels

    rng = np.random.default_rng(seed)
    xyz = rng.uniform(0, 1.0, size=(3000, 3))
    g = voxelize(xyz, 0.04)
    assert g.neighbour_pairs() is g.neighbour_pairs()  # computed once
    fresh = neighbour_pairs(g.ijk(), dims=g.dims, presorted=True)
    assert np.array_equal(g.neighbour_pairs(), fresh)
    touched = np.zeros(g.n_active, dtype=bool)
    touched[fresh.ravel()] = True
    assert g.isolated() is g.isolated() and np.array_equal(g.isolated(), ~touched) and (~touched).any()
    which = np.arange(0, g.n_active, 2)  # the parts of a subset: from runs = from neighbour pairs
    want = component_labels(len(which), neighbour_pairs(g.ijk(which), dims=g.dims, presorted=True))
    assert np.array_equal(voxel_labels(g.ijk(which), g.dims), want) and want.max() > 0
