"""A run given its resolution and threshold measures the evidence tolerance (spacing, noise, member width)
in a thread beside the pipeline (towerskel.core.job._measure_beside): the figures are those of
measure_tolerance on the same cloud, the thread is done when the job returns, and a run with the automatic
choice takes the choice's measurements instead."""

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


def test_automatic_run_takes_the_choices_measurements(cloud):
    job = run_job(JobSpec(cloud=cloud, clean=True))
    tol, how = tolerance_from_measurements(job.auto.measurements)
    assert job.report["evidence"]["tolerance_m"] == round(tol, 4)
    assert job.report["evidence"]["tolerance_how"] == how
