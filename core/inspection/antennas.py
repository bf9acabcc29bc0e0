"""The inspection's appliances: the inventory of :mod:`towerskel.core.inventory`, and its antenna table.

The search, the measurements, the north and the contract check are the
inventory's (one place: :func:`towerskel.core.inventory.appliance_section`);
:func:`find_antennas` runs it on the inspection's cloud and base and returns
both the section (``appliances`` in the report) and its table of items
(``antennas``: kind, centre, mount height, azimuth, downtilt or elevation,
sizes, points).
"""

from __future__ import annotations


def find_antennas(lattice, xyz, base_z: float, crs: str | None, support=None, contract=None, inventory: bool = True):
    """(appliance section, antenna table) of the tower (see the module doc); ``support``: the inspection's
    member support, whose section widths tell the inventory how wide the structural members are."""
    from ..inventory.report import antenna_summary, appliance_section

    if not inventory:
        section = {"measured": False, "reason": "the appliance inventory was not asked for", "items": []}
    else:
        widths = support.width if support is not None else None
        section = appliance_section(lattice, xyz, base_z, crs, widths, contract)
    return section, antenna_summary(section)
