"""``read_cloud(..., mapped=True)``: a binary PLY of double x, y, z is mapped from its file copy-on-write instead of
read into new memory (what the comparison of run folders reads its clouds with) -- the same cloud, its points
writable without the file changing; any other file is read as before."""

from __future__ import annotations

import numpy as np

from towerskel.core.cloud import PointCloud
from towerskel.core.io import read_cloud, write_ply


def _mapped(a) -> bool:
    """Whether the array's memory is a file mapping (its chain of bases ends in an mmap's buffer)."""
    import mmap

    while isinstance(a, np.ndarray):
        a = a.base
    return isinstance(a.obj if isinstance(a, memoryview) else a, mmap.mmap)


def _same(a, b):
    assert np.array_equal(a.xyz, b.xyz) and np.array_equal(a.offset, b.offset) and a.n_total == b.n_total
    assert all(np.array_equal(x, y) for x, y in zip(a.bounds(), b.bounds()))


def test_mapped_plain_ply_is_the_read_cloud_and_leaves_the_file_as_it_was(tmp_path):
    rng = np.random.default_rng(1)
    for name, shift in (("local", 0.0), ("georeferenced", 4.5e5)):  # the second has an offset taken off in place
        xyz = rng.uniform(-3, 3, size=(5000, 3)) + shift
        path = tmp_path / f"{name}.ply"
        write_ply(path, PointCloud.from_global(xyz))
        before = path.read_bytes()
        read, mapped = read_cloud(path), read_cloud(path, mapped=True)
        _same(read, mapped)
        assert not _mapped(read.xyz) and _mapped(mapped.xyz) and mapped.xyz.flags.writeable
        mapped.xyz[:10] += 1.0  # a private mapping: the points change here, never in the file
        assert path.read_bytes() == before
        assert np.array_equal(read_cloud(path).xyz, read.xyz)


def test_mapped_asks_nothing_of_other_files(tmp_path):
    # a PLY with more than x, y, z (colours) and a text file are read as without it
    rng = np.random.default_rng(2)
    xyz = rng.uniform(-3, 3, size=(2000, 3))
    cloud = PointCloud.from_global(xyz)
    cloud.colors = rng.integers(0, 255, size=(2000, 3)).astype(np.uint8)
    write_ply(tmp_path / "rgb.ply", cloud)
    np.savetxt(tmp_path / "pts.xyz", xyz)
    for name in ("rgb.ply", "pts.xyz"):
        read, mapped = read_cloud(tmp_path / name), read_cloud(tmp_path / name, mapped=True)
        _same(read, mapped)
        assert not _mapped(mapped.xyz)
    # a cut-short binary PLY is refused in one line, mapped or not
    data = (tmp_path / "rgb.ply").read_bytes()
    plain = tmp_path / "plain.ply"
    write_ply(plain, PointCloud.from_global(xyz))
    (tmp_path / "cut.ply").write_bytes(plain.read_bytes()[:-100])
    import pytest

    from towerskel.core.errors import InputFileError

    for m in (False, True):
        with pytest.raises(InputFileError):
            read_cloud(tmp_path / "cut.ply", mapped=m)
    assert data
