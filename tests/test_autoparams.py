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
    ts = [c.threshold for c in choices]
    assert max(ts) - min(ts) <= 1, ts  # the same cloud drawn again: (almost) the same threshold
    c = choices[0]
    assert "resolution" in c.reason and "threshold" in c.reason
    assert c.measurements["thickness"] == pytest.approx(0.09, abs=0.03)
    assert c.as_dict()["resolution"] == c.resolution and c.as_dict()["threshold"] == c.threshold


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


# --- sparse clouds: airborne laser scanning, members thinner than the point spacing ---------------

def sparse_frame(spacing=0.3, seed=0):
    """A 24 m two-leg braced frame of thin bars sampled every ~spacing along each bar (like ALS)."""
    rng = np.random.default_rng(seed)
    segs = [((0, 0, 0), (0, 0, 24)), ((3, 0, 0), (3, 0, 24))]
    segs += [((0, 0, z), (3, 0, z)) for z in range(0, 25, 4)]
    segs += [((0, 0, z), (3, 0, z + 4)) for z in range(0, 21, 4)]
    pts = []
    for a, b in segs:
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = int(np.linalg.norm(b - a) / spacing) + 1
        t = np.sort(rng.random(n))
        pts.append(a + t[:, None] * (b - a) + rng.normal(0, 0.02, (n, 3)))
    return np.vstack(pts)


def test_sparse_regime_is_detected_and_resolution_comes_from_the_spacing():
    from towerskel.core.autoparams import voxel_components

    xyz = sparse_frame(0.3)
    c = choose_parameters(PointCloud(xyz))
    assert c.measurements["regime"] == "sparse" and c.reason.startswith("sparse cloud")
    assert c.threshold == 1
    # the chosen grid holds one dominant component ...
    assert voxel_components(xyz, c.resolution)["largest_share"] >= 0.9
    assert c.measurements["sparse_largest_share"] >= 0.9
    # ... and it scales with the spacing, not with the (invisible) member width
    assert 0.3 <= c.resolution <= 1.2
    coarse = choose_parameters(PointCloud(sparse_frame(0.6, seed=1)))
    assert coarse.measurements["regime"] == "sparse"
    assert coarse.resolution > c.resolution


def test_voxel_components_counts_26_neighbours():
    from towerskel.core.autoparams import voxel_components

    # two points diagonal across a voxel corner are one component; a far one is another
    xyz = np.array([[0.05, 0.05, 0.05], [0.15, 0.15, 0.15], [0.95, 0.95, 0.95]])
    vc = voxel_components(xyz, 0.1)
    assert vc["components"] == 2 and vc["largest_share"] == pytest.approx(2 / 3)
    assert voxel_components(xyz, 0.5)["components"] == 1


def test_dense_tower_stays_in_the_dense_regime():
    c = choose_parameters(default_tower(n_points=200_000, seed=0)[0])
    assert c.measurements["regime"] == "dense" and "sparse cloud" not in c.reason
    assert 0.045 <= c.resolution <= 0.06  # about half the 9 cm members


def _largest_component(lat, height):
    import networkx as nx

    L = lat.path_lengths() if len(lat.edge_paths) else lat.edge_lengths()
    best = (0.0, 0.0)
    for comp in nx.connected_components(lat.to_networkx()):
        nodes = np.fromiter(comp, dtype=np.int64)
        on = np.isin(lat.edges[:, 0], nodes)
        share = float(L[on].sum() / L.sum())
        if share > best[0]:
            best = (share, float(np.ptp(lat.nodes[nodes, 2]) / height))
    return best


def test_ahn_pylon_automatic_choice_gives_a_connected_raw_graph(shared_data):
    from towerskel.core.io import read_cloud
    from towerskel.core.pipeline import PipelineParams, run_pipeline

    cloud = read_cloud(shared_data / "ahn_transmission_corridor" / "07CZ2_14.laz", classes=[15])
    assert len(cloud) == 1229
    c = choose_parameters(cloud)
    assert c.measurements["regime"] == "sparse" and c.threshold == 1
    assert 0.3 <= c.resolution <= 1.2
    res = run_pipeline(cloud, PipelineParams(resolution=c.resolution, threshold=c.threshold))
    share, span = _largest_component(res.lattice, np.ptp(cloud.xyz[:, 2]))
    assert share >= 0.9 and span >= 0.9


def test_a_given_resolution_too_fine_for_memory_is_refused_before_the_trial_voxelization():
    # the threshold is chosen from a trial voxelization at the given resolution: an absurd one must be
    # refused with the grid's size (as voxelize does), not overflow the trial's voxel index
    import warnings

    from towerskel.core.cloud import PointCloud
    from towerskel.core.errors import ParameterError

    rng = np.random.default_rng(0)
    cloud = PointCloud(rng.uniform(0, 30, (2000, 3)))
    for r in (1e-6, 1e-200):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(ParameterError, match="coarser resolution"):
                choose_parameters(cloud, resolution=r)


def test_too_few_points_for_automatic_parameters_says_what_to_do():
    from towerskel.core.cloud import PointCloud

    with pytest.raises(TowerSkelError, match="at least 100 .*give the resolution and the threshold yourself"):
        choose_parameters(PointCloud(np.random.default_rng(0).uniform(0, 1, (50, 3)), source="c.ply"))


def test_neighbourhoods_are_query_ball_points_lists_end_to_end():
    """The members' neighbourhoods as two arrays (one pass of two KD-trees) hold exactly what scipy's
    query_ball_point lists hold, in the same order: points on lines and clumps, duplicates, an empty one."""
    from scipy.spatial import cKDTree

    from towerskel.core.autoparams import kd_tree, neighbourhoods

    rng = np.random.default_rng(4)
    t = rng.random(20000)
    pts = np.vstack([np.c_[t, 0.02 * rng.normal(size=t.size), 2 * t],  # a line
                     rng.normal(0.5, 0.05, (5000, 3)),  # a clump
                     np.repeat(rng.random((50, 3)), 20, axis=0)])  # duplicated points
    q = np.vstack([pts[::97], [[50.0, 50.0, 50.0]]])  # the last one has no neighbour
    for radius in (0.01, 0.05, 0.15):
        lists = cKDTree(pts).query_ball_point(q, radius)
        owner, idx = neighbourhoods(kd_tree(pts), q, radius)
        assert idx.tolist() == [j for v in lists for j in v]
        assert np.bincount(owner, minlength=len(q)).tolist() == [len(v) for v in lists]
    assert [len(a) for a in neighbourhoods(kd_tree(pts), q[:0], 0.1)] == [0, 0]


def test_spacing_and_thickness_the_same_as_scipys_default_tree_in_the_points_order():
    """The spacing (queries in spatial order, the quick-to-build tree) and the members' widths (moments
    column by column) equal what scipy's default tree asked point by point in the cloud's order gives."""
    from scipy.spatial import cKDTree

    from towerskel.core.autoparams import SAMPLE

    cloud = default_tower(n_points=300_000, seed=5)[0]
    sub = cloud.even_subset(SAMPLE)
    q = sub[:: max(1, len(sub) // 20_000)]
    d, _ = cKDTree(sub).query(q, k=2)
    want = float(np.median(d[:, 1])) * np.sqrt(len(sub) / cloud.n_total)
    assert measure_spacing(cloud) == want
    th = measure_thickness(cloud)
    q = sub[:: max(1, len(sub) // 3000)]
    nb = cKDTree(sub).query_ball_point(q, 0.15)
    ok = [v for v in nb if len(v) >= 12]
    widths, noise = [], []
    for v in ok:
        p = sub[v]
        lam = np.linalg.eigvalsh(np.cov(p.T, bias=True))
        if lam[2] > 8.0 * lam[1]:
            widths.append(np.sqrt(12.0 * max(lam[1], 0)))
            noise.append(np.sqrt(max(lam[0], 0)))
    assert th["line_like"] == len(widths)
    assert th["thickness"] == pytest.approx(float(np.median(widths)), rel=1e-9)
    assert th["noise"] == pytest.approx(float(np.median(noise)), rel=1e-9)
