"""``budget.own_peak_mb``: a process's own peak memory, not the one Linux carries over from its parent.

Benchmarks and tests start children from big processes (a pytest worker, a
driver); ``ru_maxrss`` is kept across ``exec``, so a small child started
from a big parent reports the parent's peak.  The child's own figure must not.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from towerskel.core.budget import own_peak_mb

CHILD = ("import json, resource; from towerskel.core.budget import own_peak_mb; "
         "print(json.dumps({'own': own_peak_mb(), 'ru': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the carried-over ru_maxrss is Linux's behaviour")
def test_a_small_child_of_a_big_process_reports_its_own_peak():
    big = np.ones(400 * 2**20 // 8)  # 400 MB touched in this process before the child is forked
    before = own_peak_mb()
    assert before >= 400
    out = json.loads(subprocess.run([sys.executable, "-c", CHILD], check=True, capture_output=True,
                                    text=True).stdout)
    del big
    assert out["ru"] >= 400, out  # the kernel's counter carries the parent's peak over (what this guards against)
    assert out["own"] < 200, out  # the child's own: its Python and numpy, far below the parent's 400 MB


def test_a_child_that_touches_more_reports_it():
    code = ("import json, numpy as np; from towerskel.core.budget import own_peak_mb; "
            "a = np.ones(300 * 2**20 // 8); print(json.dumps({'own': own_peak_mb()}))")
    out = json.loads(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout)
    assert 300 <= out["own"] < 500, out
