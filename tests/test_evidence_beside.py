"""A run given its resolution and threshold measures the evidence tolerance (spacing, noise, member width)
in a thread started once the raw graph is made (towerskel.core.job._measure_beside; not beside the voxel
passes and the thinnings): the figures are those of measure_tolerance on the same cloud, the thread is done
when the job returns, and a run with the automatic choice takes the choice's measurements instead."""

from __future__ import annotations

import copy
import threading

import pytest

from towerskel.core.evidence import attach_evidence, measure_tolerance, tolerance_from_measurements
from towerskel.core.job import JobSpec, run_job
from towerskel.core.pipeline import PipelineParams
from towerskel.core.synthetic import default_tower


@pytest.fixture(scope="module")
def cloud():
    return default_tower(n_points=150_000, seed=1)[0]


def _without_seconds(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "seconds"}


def test_explicit_run_evidence_is_measure_tolerances(cloud):
    job = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=0.05, threshold=3), clean=True))
    assert job.auto is None
    tol, how, meas = measure_tolerance(cloud)
    ev = job.report["evidence"]
    assert ev["tolerance_m"] == round(tol, 4) and ev["tolerance_how"] == how
    again = attach_evidence(copy.deepcopy(job.clean), cloud, tol, spacing=meas["spacing"], how=how)
    assert _without_seconds(again.meta["evidence"]) == _without_seconds(job.clean.meta["evidence"])
    assert not any(t.name == "towerskel-tolerance" and t.is_alive() for t in threading.enumerate())


def test_explicit_run_measures_after_the_thinning(cloud, monkeypatch):
    import towerskel.core.cpus as cpus
    import towerskel.core.job as job_module

    monkeypatch.setattr(cpus, "usable_cpus", lambda: 2)  # the thread is started on a machine of one core too
    stages, started = [], []
    measure_beside = job_module._measure_beside

    def recorded(c):
        started.append(list(stages))  # the stages begun when the measurements start
        return measure_beside(c)

    monkeypatch.setattr(job_module, "_measure_beside", recorded)
    job = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=0.05, threshold=3), clean=True),
                  progress=lambda stage, fraction: stages.append(stage) if stage not in stages else None)
    assert job.report["evidence"]["tolerance_m"] == round(measure_tolerance(cloud)[0], 4)
    assert len(started) == 1 and "skeletonize" in started[0] and "clean" not in started[0]
    assert "graph" in started[0]  # after the graph stage, not beside it (with the fit cells)


def test_automatic_run_takes_the_choices_measurements(cloud):
    job = run_job(JobSpec(cloud=cloud, clean=True))
    tol, how = tolerance_from_measurements(job.auto.measurements)
    assert job.report["evidence"]["tolerance_m"] == round(tol, 4)
    assert job.report["evidence"]["tolerance_how"] == how
