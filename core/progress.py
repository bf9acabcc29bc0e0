"""Progress reporting shared by the command line, the pipeline and Blender.

A progress callback is any callable ``progress(stage: str, fraction: float)``.
Long-running code calls it with ``fraction=0.0`` when a stage starts,
``1.0`` when it ends, and values in between where it can.  To cancel, the
callback raises :class:`towerskel.core.errors.Cancelled`; the running code
lets it propagate and leaves no partial output behind.
"""

from __future__ import annotations

from typing import Callable, Optional

ProgressFn = Callable[[str, float], None]


def null_progress(stage: str, fraction: float) -> None:
    """A progress callback that does nothing."""


def as_progress(progress: Optional[ProgressFn]) -> ProgressFn:
    return progress if progress is not None else null_progress
