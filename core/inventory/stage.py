"""The inventory as a stage of the one job (:func:`towerskel.core.job.run_job`): ``run --appliances``,
``batch --appliances`` and Blender's run all go through here.

:func:`options` checks what was asked for before any work (a contract CSV
is read then: a bad one is refused at once); :func:`run` takes the
inventory of the job's clean lattice in its cloud (:func:`.report.appliance_section`);
:func:`write` writes ``NAME_appliances.csv`` and ``.json`` and adds the
appliances to the clean lattice's DXF (a layer per type) and IFC
(``IfcCommunicationsAppliance``) when the job wrote them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

#: the job's output kinds of the inventory and their file name suffixes
OUTPUT_SUFFIXES = {"appliances_csv": "_appliances.csv", "appliances_json": "_appliances.json"}


@dataclass
class InventoryOptions:
    contract: list | None = None  # the declarations
    contract_path: str = ""


def options(value) -> InventoryOptions | None:
    """The job's ``appliances`` setting: None/False (no inventory), True, a contract path, or InventoryOptions."""
    if value is None or value is False:
        return None
    if isinstance(value, InventoryOptions):
        return value
    if value is True:
        return InventoryOptions()
    from .contract import read_contract

    return InventoryOptions(read_contract(value), str(value))


def run(result, opts: InventoryOptions, crs: str | None = None) -> dict:
    """The inventory section of the job's clean lattice and cloud; ``crs``: the cloud's CRS as the user gave it
    (the job's ``crs``), else the cloud file's (the azimuths' true north)."""
    from .report import appliance_section

    lattice = result.clean if result.clean is not None else result.raw
    cloud = result.cloud
    if lattice is None or cloud is None:
        return {"measured": False, "reason": "the appliance inventory needs the cloud and the clean lattice",
                "items": []}
    section = appliance_section(lattice, cloud.xyz_at(lattice.offset), None, crs or cloud.crs, None, opts.contract,
                                contract_source=opts.contract_path)
    return section


def write(section: dict, outputs: dict, written: dict, source: str = "") -> dict:
    """Write the inventory's outputs of ``outputs`` (kind -> path) and add the appliances to the clean DXF and
    IFC among ``written``; returns kind -> path of the files written here."""
    from .report import records_of, write_appliance_files

    paths = {k.split("_", 1)[1]: Path(p) for k, p in outputs.items() if k in OUTPUT_SUFFIXES}
    out = {f"appliances_{k}": p for k, p in write_appliance_files(section, paths, {"cloud": source}).items()}
    if section.get("measured") and section.get("items"):
        recs = records_of(section)
        if "clean_dxf" in written:
            from ..export.dxf_appliances import add_to_lattice_dxf

            add_to_lattice_dxf(_finished(written["clean_dxf"]), recs)
        if "clean_ifc" in written:
            from ..export.ifc_appliances import add_to_ifc_file

            add_to_ifc_file(_finished(written["clean_ifc"]), recs)
    return out


def _finished(path) -> Path:
    """Where the job's finished file is now: kept aside with its set until the set moves in whole
    (:class:`~..export.outputs.OutputSet`), else in place."""
    from ..export.outputs import STAGING

    path = Path(path)
    staged = path.parent / STAGING / path.name
    return staged if staged.is_file() else path
