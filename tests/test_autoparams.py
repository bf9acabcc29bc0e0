"""Automatic resolution and threshold: measurements on clouds of known spacing, width and noise."""

import numpy as np
import pytest

from towerskel.core.autoparams import choose_parameters, measure_spacing, measure_thickness
from towerskel.core.cloud import PointCloud
from towerskel.core.errors import TowerSkelError
from towerskel.core.synthetic import default_tower


def grid_plane(spacing, size=1.4):
    n = int(size / spacing)
    x, y = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing)
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)


@pytest.mark.parametrize("spacing", [0.005, 0.01, 0.02])
def test_spacing_of_a_regular_grid(spacing):
    xyz = grid_plane(spacing)
    assert measure_spacing(xyz) == pytest.approx(spacing, rel=0.05)


def bars(width, noise, n=200_000, seed=0):
    """Square-section bars (uniform band of ``width``) along x at several places."""
    rng = np.random.default_rng(seed)
    k = rng.integers(0, 6, n)
    x = rng.random(n) * 4.0
    y = (rng.random(n) - 0.5) * width + 1.0 * k
    z = (rng.random(n) - 0.5) * width
    xyz = np.stack([x, y, z], axis=1) + rng.normal(0, noise, (n, 3))
    return xyz


@pytest.mark.parametrize("width", [0.06, 0.1])
def test_thickness_of_bars(width):
    m = measure_thickness(bars(width, 0.002))
    assert m["thickness"] == pytest.approx(width, rel=0.2)
    assert m["line_like"] > 100


def test_noise_raises_the_spread():
    quiet = measure_thickness(bars(0.08, 0.002))["noise"]
    noisy = measure_thickness(bars(0.08, 0.015))["noise"]
    assert noisy > quiet + 0.003


def test_choice_on_the_default_tower_is_stable_across_seeds():
    choices = [choose_parameters(default_tower(n_points=200_000, seed=s)[0]) for s in (0, 1, 2)]
    rs = {c.resolution for c in choices}
    assert len(rs) == 1 and 0.03 <= rs.pop() <= 0.08
    assert len({c.threshold for c in choices}) == 1
    c = choices[0]
    assert "resolution" in c.reason and "threshold" in c.reason
    assert c.measurements["thickness"] == pytest.approx(0.09, abs=0.03)
    r, t, reason = c  # unpacks like a tuple
    assert (r, t) == (c.resolution, c.threshold)


def test_denser_cloud_same_resolution_more_points_per_voxel():
    sparse = choose_parameters(default_tower(n_points=200_000, seed=0)[0])
    dense = choose_parameters(default_tower(n_points=800_000, seed=0)[0])
    assert dense.resolution == pytest.approx(sparse.resolution, abs=0.01)
    ratio = dense.measurements["mean_points_per_voxel"] / sparse.measurements["mean_points_per_voxel"]
    assert ratio > 2.0  # four times the points, in slightly more voxels
    assert dense.threshold >= sparse.threshold


def test_override_and_errors():
    cloud = PointCloud(bars(0.08, 0.003, n=50_000))
    c = choose_parameters(cloud, resolution=0.07, threshold=3)
    assert (c.resolution, c.threshold) == (0.07, 3)
    assert "given" in c.reason
    with pytest.raises(TowerSkelError):
        choose_parameters(PointCloud(np.zeros((10, 3))))
