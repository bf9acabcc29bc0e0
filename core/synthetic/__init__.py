"""Synthetic lattice towers with their ground truth, sampled as SfM-like clouds.

* :class:`TowerSpec`, :func:`build_tower` -- the geometry (truth lattice);
* :func:`sample_cloud` -- a noisy cloud of any size from a truth lattice;
* :data:`PRESETS`, :func:`get_preset` -- the case study and variants;
* :func:`default_tower`, :func:`write_tower` -- both at once, in memory or on disk.
"""

from .files import CASE_STUDY_POINTS, default_tower, truth_for_file, write_tower
from .presets import PRESETS, get_preset
from .sampling import LABEL_BLOB, LABEL_GROUND, LABEL_OUTLIER, sample_cloud
from .tower import BRACINGS, SECTIONS, STRUCTURAL_CLASSES, TowerSpec, build_tower, truth_joints

__all__ = [
    "BRACINGS", "CASE_STUDY_POINTS", "LABEL_BLOB", "LABEL_GROUND", "LABEL_OUTLIER", "PRESETS", "SECTIONS", "STRUCTURAL_CLASSES",
    "TowerSpec", "build_tower", "default_tower", "get_preset", "sample_cloud", "truth_for_file", "truth_joints",
    "write_tower",
]
