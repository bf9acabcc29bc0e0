"""Voxel parts and isolated voxels from runs along k (voxel_parts.voxel_runs) against the 26-neighbour
pairs of every voxel: the same parts, numbered alike, and the same isolated voxels."""

import numpy as np
import pytest

from towerskel.core.components import component_labels
from towerskel.core.voxel_parts import isolated_voxels, neighbour_pairs, voxel_labels, voxel_parts


@pytest.mark.parametrize("seed", range(6))
def test_runs_give_the_parts_of_the_neighbour_pairs(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        dims = tuple(int(v) for v in rng.integers(1, 13, 3))
        keys = np.flatnonzero(rng.random(int(np.prod(dims))) < rng.uniform(0.02, 0.6))
        if not len(keys):
            continue
        ijk = np.stack(np.unravel_index(keys, dims), axis=1)
        pairs = neighbour_pairs(ijk, dims=dims, presorted=True)
        assert np.array_equal(voxel_labels(ijk, dims), component_labels(len(ijk), pairs))
        perm = rng.permutation(len(ijk))  # any order, no dims: numbered in the given order
        assert np.array_equal(voxel_labels(ijk[perm]), component_labels(len(ijk), neighbour_pairs(ijk[perm])))
        touched = np.zeros(len(ijk), dtype=bool)
        touched[pairs.ravel()] = True
        assert np.array_equal(isolated_voxels(keys, dims), ~touched)


def test_row_ends_do_not_join_the_next_row():
    """k = nz - 1 of one row and k = 0 of the next are consecutive keys but not neighbours; nor are
    j = ny - 1 and j = 0 of the next i."""
    dims = (3, 4, 5)
    ijk = np.array([[0, 0, 4], [0, 1, 0], [0, 3, 2], [1, 0, 2]])
    assert len(np.unique(voxel_labels(ijk, dims))) == 4
    keys = (ijk[:, 0] * 4 + ijk[:, 1]) * 5 + ijk[:, 2]
    assert isolated_voxels(keys, dims).all()


def test_parts_of_a_generated_tower():
    from towerskel.core.synthetic import default_tower
    from towerskel.core.voxels import voxelize

    cloud, _ = default_tower(n_points=200_000, seed=3)
    g = voxelize(cloud.xyz, 0.05)
    a = voxel_parts(g.ijk(), g.counts, 0.05)
    b = voxel_parts(g.ijk(), g.counts, 0.05, pairs=neighbour_pairs(g.ijk(), dims=g.dims, presorted=True))
    assert a.n_parts == b.n_parts and np.array_equal(a.labels, b.labels)
    assert np.array_equal(a.points, b.points) and np.allclose(a.extent, b.extent)
