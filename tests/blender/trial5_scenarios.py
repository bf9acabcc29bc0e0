"""Blender scenarios of defects found by the fifth user trial (tests/blender/test_blender_trial5.py).

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/trial5_scenarios.py NAME WORKDIR
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from appliance_scenarios import _records
from blender_helpers import run_scenario_main
from scenarios import UTM, fresh_scene, register, small_cloud


def scenario_hand_edits_of_appliances(workdir: Path):
    """Appliances as found are 'measured' after Blender's next update (a tilted panel's matrix read back from
    its location, rotation and scale differs in the last bits: every item was exported 'hand'); Set Type
    retypes a box where it is; Find Appliances refuses to replace items edited by hand unless told to (it
    deleted a moved panel and a retyped dish without a word)."""
    import bpy

    from towerskel.towerskel_addon import appliances as ap
    from towerskel.towerskel_addon.ops_bim import crs_source

    from towerskel.core.synthetic import build_tower, get_preset
    from towerskel.towerskel_addon import lattice_object as lo
    from towerskel.towerskel_addon.cloud_object import set_link

    fresh_scene()
    register()
    assert bpy.ops.towerskel.import_cloud(filepath=str(small_cloud(workdir, shift=UTM))) == {"FINISHED"}
    cloud = bpy.context.active_object
    truth = build_tower(get_preset("default", origin=tuple(UTM)))
    lat = lo.create_lattice_object(bpy.context, truth, "tower clean", include_paths=False)
    set_link(lat, "towerskel_cloud", cloud)  # as a run links them
    offset = truth.offset
    recs = _records(offset)
    for r in recs:
        ap.create_appliance_object(bpy.context, r, offset, lat)
    bpy.context.view_layer.update()
    as_found = {r.id: r.source for r in ap.records_of_lattice(lat)}
    objs = {o.name.split()[0]: o for o in ap.appliance_objects(lat)}
    objs["P01"].location.z += 0.5
    bpy.ops.object.select_all(action="DESELECT")
    objs["D01"].select_set(True)
    assert bpy.ops.towerskel.set_appliance_type(kind="rru") == {"FINISHED"}
    bpy.context.view_layer.update()
    got = {r.id: r for r in ap.records_of_lattice(lat)}
    dish = next(r for r in recs if r.id == "D01")
    retyped = got["D01"]
    assert np.abs(np.subtract(retyped.centre, dish.centre)).max() < 1e-5, (retyped.centre, dish.centre)
    assert np.abs(np.subtract(retyped.size, dish.size)).max() < 1e-5, (retyped.size, dish.size)
    bpy.context.view_layer.objects.active = lat
    try:
        bpy.ops.towerskel.find_appliances()
    except RuntimeError as ex:
        refused = str(ex).strip()
    else:
        raise AssertionError("Find Appliances replaced the appliances edited by hand")
    kept = sorted(o.name for o in ap.appliance_objects(lat))
    return {"as_found": as_found, "retyped": [retyped.type, retyped.source], "names": kept,
            "sources": {k: r.source for k, r in got.items()}, "refused": refused,
            "crs_source": crs_source(lat)}


def _las_with_crs(path: Path, crs: str) -> Path:
    """The small synthetic tower at UTM coordinates as a LAS file naming ``crs``."""
    import laspy
    import pyproj

    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud

    g = sample_cloud(build_tower(get_preset("default")), 20_000, seed=3).global_xyz() + UTM
    h = laspy.LasHeader(point_format=6, version="1.4")
    h.offsets, h.scales = g.min(axis=0), [0.001] * 3
    h.add_crs(pyproj.CRS(crs))
    las = laspy.LasData(h)
    las.x, las.y, las.z = g[:, 0], g[:, 1], g[:, 2]
    las.write(path)
    return path


def scenario_compare_refuses_another_crs(workdir: Path):
    """Compare Surveys with the earlier survey's LAS in EPSG:32632 and the later one's in EPSG:32633 (the same
    numbers 500 km apart) compared them as one place, with no word of the CRSs."""
    import bpy

    from towerskel.core.synthetic import build_tower, get_preset
    from towerskel.towerskel_addon import lattice_object as lo
    from towerskel.towerskel_addon.cloud_object import set_link

    fresh_scene()
    register()
    earlier = _las_with_crs(workdir / "y2025.las", "EPSG:32632")
    assert bpy.ops.towerskel.import_cloud(filepath=str(_las_with_crs(workdir / "y2026.las", "EPSG:32633"))) \
        == {"FINISHED"}
    cloud = bpy.context.active_object
    lat = lo.create_lattice_object(bpy.context, build_tower(get_preset("default", origin=tuple(UTM))),
                                   "y2026 clean", include_paths=False)
    set_link(lat, "towerskel_cloud", cloud)
    bpy.context.view_layer.objects.active = lat
    bpy.context.scene.towerskel_compare.earlier_path = str(earlier)
    try:
        bpy.ops.towerskel.compare()
    except RuntimeError as ex:
        return {"crs": cloud.get("towerskel_crs"), "refused": str(ex).strip()}
    raise AssertionError("two surveys in different CRSs were compared")


def scenario_rerun_says_where_the_appliances_stay(workdir: Path):
    """Run again over a clean lattice edited by hand: the edited one is kept and a new one made, and the
    appliances stay linked to the kept (hidden) one; the warning said nothing of them, so the new lattice was
    exported without its appliances with no word why."""
    import bpy

    from scenarios import import_and_run
    from towerskel.towerskel_addon import appliances as ap

    fresh_scene()
    register()
    bpy.context.scene.towerskel.output_raw = False
    cloud, lat = import_and_run(small_cloud(workdir), 0.08, 1, output_clean=True, replace=True)
    offset = np.array([float(x) for x in lat["towerskel_offset"]])
    for r in _records(offset):
        ap.create_appliance_object(bpy.context, r, offset, lat)
    lat.data.vertices[0].co.z += 0.2  # a hand edit
    bpy.context.view_layer.objects.active = cloud
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    new = cloud["towerskel_clean"]
    return {"kept": lat.name, "new": new.name, "with_kept": len(ap.linked_appliances(lat)),
            "with_new": len(ap.linked_appliances(new))}


if __name__ == "__main__":
    run_scenario_main(globals())
