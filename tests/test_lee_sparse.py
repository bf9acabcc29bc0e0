"""The Lee thinning over the occupied voxels (core/lee_sparse.py, numba) against scikit-image's kernel:
the same skeleton, voxel for voxel, on random volumes, blobs, plates and generated towers; and the
skeleton stage gives the same skeleton with it as without it."""

import os

import numpy as np
import pytest

from towerskel.core import lee_sparse
from towerskel.core.skeleton import _thin_padded, skeletonize_voxels
from towerskel.core.voxels import voxelize

# numba is pinned in requirements.txt (for skan), so the kernel is tested for real here; a machine
# without numba falls back to scikit-image's kernel (test_fallback_without_numba)


def _both(volume: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    padded = np.pad(np.asarray(volume, dtype=bool), 1)
    want = np.flatnonzero(_thin_padded(padded.copy()))
    dense = padded.copy()
    got = lee_sparse.thin_keys(dense, np.flatnonzero(dense))
    assert np.array_equal(np.flatnonzero(dense), got)  # the box holds exactly the skeleton
    return want, got


def test_kernel_is_available_and_matches_the_installed_scikit_image():
    assert lee_sparse._load() is not None, "numba is in requirements.txt: the kernel must compile"
    assert lee_sparse.AVAILABLE


@pytest.mark.parametrize("seed", range(12))
def test_random_volumes(seed):
    rng = np.random.default_rng(seed)
    shape = tuple(int(v) for v in rng.integers(1, 28, 3))
    volume = rng.random(shape) < rng.uniform(0.2, 0.9)
    want, got = _both(volume)
    assert np.array_equal(want, got)


@pytest.mark.parametrize("seed", range(6))
def test_blobs_and_bars(seed):
    from scipy import ndimage

    rng = np.random.default_rng(100 + seed)
    volume = ndimage.binary_dilation(rng.random((40, 34, 52)) < 0.002, iterations=int(rng.integers(1, 5)))
    volume[5:9, 3:7, :] = True  # an even-thick bar (scikit-image's flaw, reproduced as it is)
    volume[20:23, 10:30, 10:13] = True
    want, got = _both(volume)
    assert len(want) and np.array_equal(want, got)


def test_a_plate_one_voxel_thick_along_the_first_axis():
    volume = np.zeros((1, 20, 24), dtype=bool)
    volume[0, 4:16, 3:21] = True  # padded to 3 layers: scikit-image's four border directions
    want, got = _both(volume)
    assert np.array_equal(want, got)


@pytest.mark.parametrize("preset,resolution", [("default", 0.05), ("triangular", 0.04), ("k-brace", 0.03)])
def test_generated_towers(preset, resolution):
    """The kept voxels of generated towers, thinned both ways: the same skeleton."""
    from towerskel.core.synthetic import default_tower

    cloud, _ = default_tower(n_points=300_000, seed=1, spec=preset)
    grid = voxelize(cloud.xyz, resolution)
    kept = grid.filter(2)
    ijk = kept.ijk()
    lo = ijk.min(axis=0)
    volume = np.zeros(tuple(ijk.max(axis=0) - lo + 1), dtype=bool)
    volume[tuple((ijk - lo).T)] = True
    want, got = _both(volume)
    assert len(want) > 100 and np.array_equal(want, got)


def test_skeleton_stage_same_with_and_without(monkeypatch):
    """skeletonize_voxels (both thinnings, the repair) with the sparse kernel for every box and with
    scikit-image's kernel: the same skeleton voxels."""
    from towerskel.core.synthetic import default_tower

    cloud, _ = default_tower(n_points=300_000, seed=2)
    kept = voxelize(cloud.xyz, 0.04).filter(2)
    monkeypatch.setenv("TOWERSKEL_SPARSE_LEE", "1")
    assert lee_sparse.wanted(10)
    a = skeletonize_voxels(kept)
    monkeypatch.setenv("TOWERSKEL_SPARSE_LEE", "0")
    assert not lee_sparse.wanted(10 ** 9)
    b = skeletonize_voxels(kept)
    assert a.n_voxels > 100 and np.array_equal(a.ijk, b.ijk)
    assert (a.restored_pieces, a.grafted_branches) == (b.restored_pieces, b.grafted_branches)


def test_small_boxes_stay_with_scikit_image(monkeypatch):
    monkeypatch.delenv("TOWERSKEL_SPARSE_LEE", raising=False)
    assert not lee_sparse.wanted(lee_sparse.MIN_BOX_VOXELS - 1)
    assert lee_sparse.wanted(lee_sparse.MIN_BOX_VOXELS)


def test_fallback_without_numba(tmp_path):
    """numba made unimportable in a child process: the kernel reports itself unavailable and the
    skeleton stage thins with scikit-image's kernel (the same skeleton as with numba, see above)."""
    import subprocess
    import sys

    code = ("import sys; sys.modules['numba'] = None\n"
            "import numpy as np\n"
            "from towerskel.core import lee_sparse\n"
            "from towerskel.core.skeleton import thin_volume\n"
            "assert not lee_sparse.wanted(10 ** 9) and lee_sparse.AVAILABLE is False\n"
            "v = np.zeros((30, 9, 9), bool); v[2:28, 2:6, 2:6] = True\n"
            "print(int(thin_volume(v).sum()))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "TOWERSKEL_SPARSE_LEE": "1"})
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) > 10


def test_a_kernel_loaded_in_a_thread_while_the_skeleton_stage_asks_for_it():
    """The automatic choice loads the kernel beside its grid (lee_sparse.preload_for) while the skeleton
    stage may already want it: in a fresh process, a thread loads it and the main thread thins at once --
    it waits for the load (its variant found by the probe), and the skeleton is scikit-image's."""
    import subprocess
    import sys

    code = ("import threading\n"
            "import numpy as np\n"
            "from towerskel.core import lee_sparse\n"
            "from towerskel.core.skeleton import _thin_padded\n"
            "rng = np.random.default_rng(4)\n"
            "v = np.zeros((40, 30, 30), bool); v[3:37, 3:27, 3:27] = rng.random((34, 24, 24)) < 0.55\n"
            "want = np.flatnonzero(_thin_padded(v.copy()))\n"
            "t = threading.Thread(target=lee_sparse._load); t.start()\n"
            "d = v.copy(); got = lee_sparse.thin_keys(d, np.flatnonzero(d)); t.join()\n"
            "assert lee_sparse.AVAILABLE and np.array_equal(got, want), (len(got), len(want))\n"
            "print('ok', len(want))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok")


def test_preload_only_for_boxes_the_sparse_kernel_thins(monkeypatch):
    monkeypatch.delenv("TOWERSKEL_SPARSE_LEE", raising=False)
    assert lee_sparse.preload_for(lee_sparse.MIN_BOX_VOXELS - 1) is None  # scikit-image's kernel thins it
    t = lee_sparse.preload_for(lee_sparse.MIN_BOX_VOXELS)  # a thread, or None: loaded already or no core free
    if t is not None:
        t.join()
    assert lee_sparse._load() is not None
