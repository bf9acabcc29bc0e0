"""TowerSkel inside Blender: properties, operators, the sidebar panel.

Everything that imports ``bpy`` lives in this package; the work itself is
done by ``..core`` (no bpy).  Registration is table driven: every module named
in :data:`SUBMODULES` may define

* ``classes``: a sequence of bpy classes, registered in order (and
  unregistered in reverse), and/or
* ``register()`` / ``unregister()``: extra set-up such as menu entries or
  scene properties, called after / before the classes.

To add a panel section or operators (e.g. the survey tools), write a module
``towerskel_addon/<name>.py`` following that pattern and add its name to
:data:`SUBMODULES` -- one line.  A sub-panel of the main panel sets
``bl_parent_id = "TOWERSKEL_PT_main"`` (and ``bl_space_type = 'VIEW_3D'``,
``bl_region_type = 'UI'``, ``bl_category = "TowerSkel"``).
"""

from __future__ import annotations

import importlib

#: Modules registered in this order (properties first, panels last).
SUBMODULES = [
    "props",
    "ops_import",
    "ops_run",
    "ops_export",
    "ops_sweep",
    "ops_classes",  # the member class of selected edges (panel, Edit Mode's Edge menu)
    "camera",  # Frame Camera on Tower (panel Display; the batch picture's framing)
    "presets",
    "menus",
    "panel",
    # helpers add their modules below, one line each, e.g. "survey_panel",
    "survey_props", "survey_ops", "survey_panel",  # survey: control points, bar, residuals, level of detail
    "ops_bim",  # IFC and finite-element export of the edited lattice (File > Export, panel "BIM and FE")
    "inspect_panel",  # inspection: plumb, twist, leg bow, members, antennas, the report (panel "Inspection")
    "appliances",  # the appliance inventory as editable objects, exported with the lattice (panel "Appliances")
    "compare_ops",  # change between two surveys, coloured on the lattice (panel "Compare Surveys")
    "ops_evidence",  # measured vs inferred members: select them (panel Display: colour by evidence, show inferred)
]

_registered: list = []


def _modules():
    return [importlib.import_module(f".{name}", __package__) for name in SUBMODULES]


def register():
    import bpy

    if _registered:  # registering twice: start clean
        unregister()
    try:
        for mod in _modules():
            _registered.append(mod)
            for cls in getattr(mod, "classes", ()):
                bpy.utils.register_class(cls)
            if hasattr(mod, "register"):
                mod.register()
    except Exception:
        unregister()  # leave Blender as it was, then show the real error
        raise


def unregister():
    import bpy

    while _registered:
        mod = _registered.pop()
        if hasattr(mod, "unregister"):
            try:
                mod.unregister()
            except Exception as ex:  # keep unregistering the rest
                print(f"TowerSkel: {mod.__name__}.unregister failed: {ex}")
        for cls in reversed(getattr(mod, "classes", ())):
            if getattr(cls, "is_registered", False):
                bpy.utils.unregister_class(cls)
