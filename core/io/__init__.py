"""Point-cloud readers and the PLY writer.

``read_cloud(path)`` picks the reader from the extension (or folder layout);
``write_ply(path, cloud)`` writes binary little-endian PLY in global coordinates.
"""

from .ply_write import write_ply

__all__ = ["write_ply"]
