"""Point-cloud readers and the PLY writer.

``read_cloud(path, classes=None)`` picks the reader from the extension (or the
COLMAP folder layout) and returns a :class:`~towerskel.core.cloud.PointCloud`
in local float64 coordinates with its offset; ``probe_cloud(path)``
refuses what ``read_cloud`` would refuse on the file's name or header, reading the header only; ``write_ply(path, cloud)``
writes binary little-endian PLY (double xyz) in global coordinates.
"""

from .common import MIN_POINTS
from .ply_write import write_ply
from .read import SUPPORTED_EXTENSIONS, probe_cloud, read_cloud, supported_formats_text

__all__ = ["read_cloud", "probe_cloud", "write_ply", "SUPPORTED_EXTENSIONS", "MIN_POINTS", "supported_formats_text"]
