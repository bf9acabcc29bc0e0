"""Change between two surveys of one tower: ``towerskel compare`` (see docs/compare.md).

* :func:`compare_surveys` -- load both surveys (the one job on a cloud), align them, match members and
  appliances with stable ids, decide what changed from both clouds' points;
* :class:`CompareParams` -- its settings; :class:`Comparison` -- its result;
* :func:`write_outputs`, :func:`output_paths` -- JSON, CSV, the change lattice (text, DXF), the lattices with
  their ids, the HTML report.

The pieces: :mod:`.survey` (loading), :mod:`.align` (georeference and joints), :mod:`.evidence` (each cloud
measured against the members), :mod:`.members` (model, ids, decisions), :mod:`.appliances`,
:mod:`.outputs`, :mod:`.report_html`.
"""

from .compare import CompareParams, Comparison, compare_surveys
from .outputs import output_paths, write_outputs
from .survey import SurveyOptions

__all__ = ["CompareParams", "Comparison", "SurveyOptions", "compare_surveys", "output_paths", "write_outputs"]
