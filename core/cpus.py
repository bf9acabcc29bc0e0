"""How many CPUs one run may keep busy: the cores this process may run on, or its share of them in a fleet.

A run uses a second thread where the work allows it (the two Lee thinnings at once, KD-tree queries on
every core, the evidence tolerance measured beside the pipeline).  A fleet of ``w`` local workers on
``c`` cores (:func:`towerskel.core.fleet.run_fleet`) gives each worker process ``max(1, c // w)`` of them
through the environment variable :data:`ENV`: two workers on two cores then run one thread each instead
of about 1.2 each on cores the other worker needs.  The results do not depend on it (each threaded step
computes what its one-thread route computes).
"""

from __future__ import annotations

import os

#: the environment variable holding the CPUs a run may use (a whole number >= 1; unset: every core)
ENV = "TOWERSKEL_THREADS"


def available_cpus() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def usable_cpus() -> int:
    """:func:`available_cpus`, or fewer when :data:`ENV` says so (a value that is not a whole number
    >= 1 is ignored)."""
    n = available_cpus()
    text = os.environ.get(ENV, "").strip()
    if text.isdigit() and int(text) >= 1:
        return min(n, int(text))
    return n


def query_workers() -> int:
    """The ``workers`` argument of scipy's KD-tree queries: -1 (every core) unless :data:`ENV` limits the
    run, then :func:`usable_cpus`."""
    return -1 if usable_cpus() >= available_cpus() else usable_cpus()
