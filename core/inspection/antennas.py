"""The inspection's appliances: the inventory of :mod:`towerskel.core.inventory`, and its antenna table.

The search, the measurements, the north and the contract check are the
inventory's (one place: :func:`towerskel.core.inventory.appliance_section`);
:func:`find_antennas` runs it on the inspection's cloud and base and returns
both the section (``appliances`` in the report) and its table of items
(``antennas``: kind, centre, mount height, azimuth, downtilt or elevation,
sizes, points).
"""

from __future__ import annotations


def find_antennas(lattice, xyz, base_z: float, crs: str | None, contract=None, inventory: bool = True):
    """(appliance section, antenna table) of the tower (see the module doc).

    The inventory is taken as ``run --appliances``, ``batch`` and Blender take it, with the structural members'
    default widths: the inspection's measured member widths once went in here too, so ``inspect`` and ``run
    --appliances`` of one cloud listed different items (a busy tower: 10 panels and 3 radio units against 12
    and 0), and the widths did worse against the generator's truth (six towers of 2 M points: panels 100 of 131
    matched against 113, radio units 32 of 65 against 37)."""
    from ..inventory.report import antenna_summary, appliance_section

    if not inventory:
        section = {"measured": False, "reason": "the appliance inventory was not asked for", "items": []}
    else:
        section = appliance_section(lattice, xyz, base_z, crs, None, contract)
    return section, antenna_summary(section)
