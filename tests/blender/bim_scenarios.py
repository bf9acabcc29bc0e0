"""Blender scenarios of the IFC and finite-element export (tests/blender/test_blender_bim.py), one process each.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/bim_scenarios.py NAME WORKDIR

They use the real ``bpy`` module and, where the virtualenv has them, the
real IfcOpenShell (Blender itself does not ship it): the export of an edited
clean lattice, read back and validated, and the one-line report when the
library is missing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from blender_helpers import run_scenario_main
from scenarios import UTM, import_and_run, register, small_cloud


def _clean_lattice(workdir: Path):
    """Import a small georeferenced tower and run the clean lattice; (cloud object, lattice object)."""
    register()
    path = small_cloud(workdir, shift=UTM, name="tower_bim")
    return import_and_run(path, 0.08, 1, output_raw=False, output_clean=True)


def _delete_one_edge(obj) -> None:
    """An edit in the lattice's Edit Mode: the last edge deleted."""
    import bmesh
    import bpy

    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(obj.data)
    bm.edges.ensure_lookup_table()
    bmesh.ops.delete(bm, geom=[bm.edges[len(bm.edges) - 1]], context="EDGES")
    bmesh.update_edit_mesh(obj.data)
    bpy.ops.object.mode_set(mode="OBJECT")


def scenario_export_edited(workdir: Path):
    """The edited clean lattice -> IFC (valid, one member per beam, real-world end points, the cloud's CRS,
    profiles measured in the cloud) and -> STAAD + OpenSees script."""
    import bpy
    from towerskel.core.export.ifc import read_ifc_members, validate_ifc
    from towerskel.core.structural.staad import read_staad
    from towerskel.towerskel_addon.lattice_object import lattice_from_object

    cloud_obj, lat_obj = _clean_lattice(workdir)
    cloud_obj["towerskel_crs"] = "EPSG:32632"  # as a LAS file's header gives it (the PLY has none)
    before = lattice_from_object(lat_obj).n_edges
    _delete_one_edge(lat_obj)
    lat = lattice_from_object(lat_obj)
    assert lat.n_edges == before - 1, (before, lat.n_edges)
    ifc = workdir / "tower.ifc"
    assert bpy.ops.towerskel.export_ifc(filepath=str(ifc)) == {"FINISHED"}
    im = read_ifc_members(ifc)
    assert len(im) == lat.n_edges
    g = lat.global_nodes()
    err = max(np.abs(im.start - g[lat.edges[:, 0]]).max(), np.abs(im.end - g[lat.edges[:, 1]]).max())
    assert err < 1e-6, err
    assert im.classes == lat.edge_class and im.crs == "EPSG:32632"
    measured = sum(1 for p in im.psets if p.get("Measured"))
    assert measured > 0.8 * len(im), measured
    assert validate_ifc(ifc) == []
    std = workdir / "tower.std"
    assert bpy.ops.towerskel.export_fe(filepath=str(std), supports="fixed") == {"FINISHED"}
    st = read_staad(std)
    assert set(st.supports.values()) == {"FIXED"} and len(st.members) <= lat.n_edges
    assert (workdir / "tower_opensees.py").is_file()
    return {"beams": lat.n_edges, "measured": measured, "max_err": float(err), "offset": [float(v) for v in im.offset],
            "north": float(im.start[:, 1].mean())}


def scenario_missing_ifcopenshell(workdir: Path):
    """Without IfcOpenShell (as in Blender) the IFC export is one error line and writes nothing; the FE
    export needs no library."""
    import bpy

    from towerskel.towerskel_addon import dependencies
    from towerskel.towerskel_addon.ops_bim import ifc_problem

    _, lat_obj = _clean_lattice(workdir)
    available_first = ifc_problem() is None  # the venv has IfcOpenShell, as the archive's wheels give it
    for name in [m for m in sys.modules if m == "ifcopenshell" or m.startswith("ifcopenshell.")]:
        del sys.modules[name]
    sys.modules["ifcopenshell"] = None  # absent for this interpreter
    dependencies._QUICK.clear()  # (a new session: the panel's quick check looks again)
    panel_reason = ifc_problem()  # what the panel and the File > Export entry show, the button disabled
    bpy.context.view_layer.objects.active = lat_obj
    try:  # the UI route says so before a file browser opens
        bpy.ops.towerskel.export_ifc("INVOKE_DEFAULT")
    except RuntimeError as ex:
        invoked = str(ex).strip()
    else:
        raise AssertionError("the IFC export's invoke did not report the missing library")
    try:
        bpy.ops.towerskel.export_ifc(filepath=str(workdir / "tower.ifc"))
    except RuntimeError as ex:
        msg = str(ex).strip()
    else:
        raise AssertionError("the IFC export did not report the missing library")
    assert "IfcOpenShell" in msg and "pip" not in msg.split("install")[0] and "\n" not in msg.strip(), msg
    assert "Traceback" not in msg and not (workdir / "tower.ifc").exists()
    assert bpy.ops.towerskel.export_fe(filepath=str(workdir / "tower.std")) == {"FINISHED"}
    assert (workdir / "tower.std").is_file()
    return {"message": msg, "available_first": available_first, "panel_reason": panel_reason, "invoked": invoked}


if __name__ == "__main__":
    run_scenario_main(globals())
