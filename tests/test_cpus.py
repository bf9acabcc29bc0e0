"""The CPUs a run may use (towerskel.core.cpus): the cores, or a fleet worker's share of them through
TOWERSKEL_THREADS; a run limited to one thread gives the same lattices and evidence."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core import cpus
from towerskel.core.fleet import worker_env


def test_usable_cpus_follow_the_environment(monkeypatch):
    monkeypatch.delenv(cpus.ENV, raising=False)
    n = cpus.available_cpus()
    assert n >= 1 and cpus.usable_cpus() == n and cpus.query_workers() == -1
    monkeypatch.setenv(cpus.ENV, "1")
    assert cpus.usable_cpus() == 1
    assert cpus.query_workers() == (-1 if n == 1 else 1)
    monkeypatch.setenv(cpus.ENV, str(n + 5))  # never more than the cores
    assert cpus.usable_cpus() == n and cpus.query_workers() == -1
    for bad in ("0", "-2", "two", ""):
        monkeypatch.setenv(cpus.ENV, bad)
        assert cpus.usable_cpus() == n


def test_fleet_workers_share_the_cores(monkeypatch):
    n = cpus.available_cpus()
    assert worker_env(1) == {cpus.ENV: str(n)}
    assert worker_env(2) == {cpus.ENV: str(max(1, n // 2))}
    assert worker_env(4 * n) == {cpus.ENV: "1"}


@pytest.fixture(scope="module")
def cloud():
    from towerskel.core.synthetic import default_tower

    return default_tower(n_points=120_000, seed=2)[0]


def _job(cloud):
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.pipeline import PipelineParams

    return run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=0.05, threshold=3), clean=True))


def test_one_thread_gives_the_same_run(cloud, monkeypatch):
    monkeypatch.delenv(cpus.ENV, raising=False)
    a = _job(cloud)
    monkeypatch.setenv(cpus.ENV, "1")
    b = _job(cloud)
    for x, y in ((a.raw, b.raw), (a.clean, b.clean)):
        assert np.array_equal(x.nodes, y.nodes) and np.array_equal(x.edges, y.edges)
        assert x.edge_class == y.edge_class
    assert np.array_equal(a.pipeline.skeleton.ijk, b.pipeline.skeleton.ijk)
    ea = {k: v for k, v in a.report["evidence"].items() if k != "seconds"}
    eb = {k: v for k, v in b.report["evidence"].items() if k != "seconds"}
    assert ea == eb
