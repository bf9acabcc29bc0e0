"""The appliance inventory: what is mounted on a tower, measured in its cloud, checked against contracts.

* :class:`ApplianceRecord` (:mod:`.record`) -- one appliance: type, size, RAD centre, azimuth, tilt, mount,
  operator, confidence, points; the record the generator's truth, the inventory, the exports, Blender and a
  comparison of two surveys share.
"""

from .record import APPLIANCE_TYPES, CSV_COLUMNS, MOUNT_KINDS, ApplianceRecord, assign_ids, normalise_type

__all__ = ["APPLIANCE_TYPES", "CSV_COLUMNS", "MOUNT_KINDS", "ApplianceRecord", "assign_ids", "normalise_type"]
