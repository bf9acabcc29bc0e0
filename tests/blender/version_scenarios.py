"""Scenarios run inside one real Blender version (its ``bpy`` module and numpy, nothing else installed).

    TOWERSKEL_SCENARIO_RESULT=out.json BLENDER_USER_RESOURCES=<user> \\
        <env>/bin/python tests/blender/version_scenarios.py NAME WORKDIR CLOUD [ARGS]

The interpreter is one of the throwaway virtualenvs of ``blender_versions.py``:
it holds ``bpy`` and Blender's numpy only, so everything else the add-on
uses must come from the wheels of the archive that Blender's installer put
into the user folder.  Only the standard library, numpy and ``bpy`` are
imported here (the project's package is not installed in that interpreter).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from blender_helpers import find_towerskel, run_scenario_main


def _user() -> Path:
    return Path(os.environ["BLENDER_USER_RESOURCES"]).resolve()


def _expect_error(fn) -> str:
    try:
        fn()
    except RuntimeError as ex:
        return str(ex).strip()
    raise AssertionError("no error report")


def scenario_round_trip(workdir: Path):
    """Import -> Choose Parameters -> Run (raw + clean, the defaults) -> Export DXF, from the installed extension."""
    import bpy
    import numpy

    cloud, want_numpy = Path(sys.argv[3]), sys.argv[4]
    assert numpy.__version__ == want_numpy, (numpy.__version__, want_numpy)
    mod, where = find_towerskel("extension")
    assert Path(mod.__file__).resolve().is_relative_to(_user()), where
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.towerskel
    assert s.output_raw and s.output_clean and s.replace, "defaults: raw + clean, replace the unedited result"
    assert bpy.ops.towerskel.import_cloud(filepath=str(cloud)) == {"FINISHED"}
    assert bpy.ops.towerskel.auto_params() == {"FINISHED"}, s.status
    assert bpy.ops.towerskel.run() == {"FINISHED"}, s.status
    made = sorted(bpy.context.selected_objects, key=lambda o: o.name)
    assert [o.name for o in made] == [f"{cloud.stem} clean", f"{cloud.stem} lattice"], [o.name for o in made]
    clean = bpy.context.active_object
    assert clean.name.endswith(" clean")
    dxf = workdir / "clean.dxf"
    assert bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True) == {"FINISHED"}
    import ezdxf  # the archive's wheel

    lines = len(ezdxf.readfile(dxf).modelspace().query("LINE"))
    ifc = workdir / "clean.ifc"
    assert bpy.ops.towerskel.export_ifc(filepath=str(ifc), measure=False) == {"FINISHED"}
    ifc_members = len(sys.modules[mod.__name__ + ".core.export.ifc"].read_ifc_members(ifc))
    ifc_outside = {name: str(Path(sys.modules[name].__file__).resolve()) for name in ("ifcopenshell", "shapely")
                   if name in sys.modules and not Path(sys.modules[name].__file__).resolve().is_relative_to(_user())}
    # every library came from the archive's wheels in the user folder, numpy from Blender's own
    loaded = {name: Path(sys.modules[name].__file__).resolve() for name in ("scipy", "skimage", "networkx", "ezdxf")}
    outside = {k: str(v) for k, v in loaded.items() if not v.is_relative_to(_user())}
    assert not outside, outside
    assert not Path(numpy.__file__).resolve().is_relative_to(_user())
    # drawn: the tubes modifier of this Blender's Geometry Nodes gives class-coloured faces
    ev = clean.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    drawn = sorted({ev.materials[p.material_index].name for p in ev.polygons if ev.materials[p.material_index]})
    report = __import__("json").loads(s.last_report)
    return {"blender": bpy.app.version_string, "python": "%d.%d" % sys.version_info[:2], "numpy": numpy.__version__,
            "scipy": sys.modules["scipy"].__version__, "skimage": sys.modules["skimage"].__version__,
            "params": report["params"], "clean": [clean["towerskel_nodes"], clean["towerskel_beams"]],
            "raw": report["graph"]["nodes"], "dxf_lines": lines, "status": s.status,
            "drawn": drawn, "ifc_members": ifc_members, "ifc_outside": ifc_outside}


def scenario_wrong_numpy(workdir: Path):
    """The newer scipy / scikit-image (extracted into WHEELS, first on sys.path) under this Blender's numpy:
    Choose Parameters and Run refuse with one line naming the library, its version and both numpys."""
    import bpy

    cloud, wheels = Path(sys.argv[3]), Path(sys.argv[4])
    sys.path.insert(0, str(wheels))
    find_towerskel("extension")
    bpy.ops.wm.read_homefile(use_empty=True)
    s = bpy.context.scene.towerskel
    bpy.ops.towerskel.import_cloud(filepath=str(cloud))
    s.status = "TowerSkel run: done in 1.5 s"  # what the previous run left
    auto = _expect_error(lambda: bpy.ops.towerskel.auto_params())
    run = _expect_error(lambda: bpy.ops.towerskel.run())
    status = s.status
    assert not [o for o in bpy.data.objects if o.get("towerskel_kind") == "lattice"]
    return {"auto": auto, "run": run, "status": status, "blender": bpy.app.version_string}


if __name__ == "__main__":
    run_scenario_main(globals())
