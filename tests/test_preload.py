"""Modules a job needs, imported beside its first stages (towerskel.core.preload)."""

import subprocess
import sys

from towerskel.core.preload import preload


def test_preload_imports_in_a_thread_and_ignores_what_fails():
    t = preload("json.decoder", "towerskel_no_such_module_xyz", "colorsys")
    t.join(30)
    assert not t.is_alive()
    assert "json.decoder" in sys.modules and "colorsys" in sys.modules  # past the failing one too
    assert "towerskel_no_such_module_xyz" not in sys.modules


def test_a_job_preloads_only_what_it_needs(tmp_path):
    """A raw run with given parameters and no picture needs neither scipy.spatial nor matplotlib, and
    loads neither (a preload of what a job does not need costs its import time)."""
    code = (
        "import sys, numpy as np\n"
        "from towerskel.core.cloud import PointCloud\n"
        "from towerskel.core.job import JobSpec, run_job\n"
        "from towerskel.core.pipeline import PipelineParams\n"
        "rng = np.random.default_rng(0)\n"
        "t = rng.uniform(0, 3, 20000)\n"
        "xyz = np.c_[np.zeros_like(t), np.zeros_like(t), t] + rng.normal(scale=0.01, size=(20000, 3))\n"
        "run_job(JobSpec(cloud=PointCloud(xyz), params=PipelineParams(resolution=0.05, threshold=2)))\n"
        "print(sorted(m for m in ('scipy.spatial', 'matplotlib.figure') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_a_name_in_a_module_is_looked_up():
    """``"module:name"`` imports the module and gets the name: a lazy attribute is loaded."""
    t = preload("towerskel.core.spatial:cKDTree", "json:no_such_name")
    t.join(60)
    assert not t.is_alive()
    from towerskel.core import spatial

    assert "cKDTree" in vars(spatial)  # loaded by the thread, kept as a plain attribute


def test_a_clean_job_loads_scipy_spatial_s_tree_and_hull_not_the_package(tmp_path):
    """The automatic parameters, the clean lattice, its quality and evidence use scipy's cKDTree through
    towerskel.core.spatial and the connected components through towerskel.core.csgraph: scipy.spatial's
    package (distances, rotations, scipy.special: about 0.1-0.2 s of CPU), Qhull, scipy.sparse.csgraph's
    package and the scipy.linalg both of those import are never imported (the legs' plan hulls are
    towerskel.core.clean.legs.hull_margin)."""
    import numpy as np

    from towerskel.core.synthetic import default_tower

    cloud, _ = default_tower(n_points=150_000, seed=1)
    path = tmp_path / "tower.npy"
    np.save(path, cloud.xyz + cloud.offset)
    code = (
        "import sys\n"
        "from towerskel.core.job import JobSpec, run_job\n"
        f"r = run_job(JobSpec(cloud={str(path)!r}, clean=True))\n"
        "assert r.clean is not None and r.clean.n_edges > 20, r.clean\n"
        "print(sorted(m for m in ('scipy.spatial', 'scipy.spatial._ckdtree', 'scipy.spatial._qhull', 'scipy.linalg',\n"
        "                          'scipy.sparse.csgraph', 'scipy.sparse.csgraph._traversal') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "['scipy.sparse.csgraph._traversal', 'scipy.spatial._ckdtree']"
