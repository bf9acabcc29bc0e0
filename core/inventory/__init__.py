"""The appliance inventory: what is mounted on a tower, measured in its cloud, checked against contracts.

* :class:`ApplianceRecord` (:mod:`.record`) -- one appliance: type, size, RAD centre, azimuth, tilt, mount,
  operator, confidence, points; the record the generator's truth, the inventory, the exports, Blender and a
  comparison of two surveys share;
* :func:`take_inventory` (:mod:`.inventory`) -- the appliances found in a tower's cloud (:mod:`.detect`), with
  the north their azimuths are read from (:mod:`.north`) and their mounts (:mod:`.mounts`);
* :func:`read_contract`, :func:`check_contract` (:mod:`.contract`) -- what each operator may have, against
  what was found;
* :func:`appliance_section` (:mod:`.report`) -- both as one section of the inspection / run report, and the
  inventory's CSV and JSON files; :func:`score_inventory` (:mod:`.score`) -- against a generator's truth.
"""

from .contract import check_contract, read_contract
from .inventory import take_inventory
from .record import APPLIANCE_TYPES, CSV_COLUMNS, MOUNT_KINDS, ApplianceRecord, assign_ids, normalise_type
from .report import appliance_section, read_inventory, write_inventory_csv, write_inventory_json
from .score import score_inventory

__all__ = ["APPLIANCE_TYPES", "CSV_COLUMNS", "MOUNT_KINDS", "ApplianceRecord", "appliance_section", "assign_ids",
           "check_contract", "normalise_type", "read_contract", "read_inventory", "score_inventory",
           "take_inventory", "write_inventory_csv", "write_inventory_json"]
