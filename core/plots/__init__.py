"""Pictures of a run, for people who would rather look than read.

* :func:`write_preview` -- ``towerskel run``'s preview: the lattice in three views (front, side,
  plan) over a thinned cloud, clean members coloured by class, with a legend; drawn with Pillow
  (:mod:`.raster`: a few tens of milliseconds, no matplotlib);
* :func:`write_sweep_chart` -- ``towerskel sweep``'s chart: nodes, beams and rejected points
  against the threshold, one line per resolution (the method's two tables as a picture);
* :func:`write_score_plot` -- ``towerskel score --plot``: the truth and the lattice in three
  views, missed members and extra beams marked.

Every picture is a PNG of a fixed size, written atomically.  The chart and the score plot are drawn
with matplotlib (an optional dependency) on the Agg canvas (no pyplot, no window); without it they
raise one :class:`~towerskel.core.errors.TowerSkelError` saying what to install (:data:`MISSING`);
:func:`have_matplotlib` tells beforehand.
"""

from .canvas import MISSING, MODULES, have_matplotlib, require_matplotlib
from .preview import write_preview
from .score_plot import write_score_plot
from .sweep_chart import write_sweep_chart

__all__ = ["MISSING", "MODULES", "have_matplotlib", "require_matplotlib", "write_preview", "write_score_plot",
           "write_sweep_chart"]
