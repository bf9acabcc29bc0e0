#!/usr/bin/env python3
"""TowerSkel batch job: cloud(s) -> .blend with cloud and lattice, DXF, text, PNG.

Two ways to run it, same options::

    blender --background --python scripts/batch.py -- CLOUD [CLOUD|FOLDER ...] [options]
    .venv/bin/python scripts/batch.py CLOUD [CLOUD|FOLDER ...] [options]     # the bpy module
    .venv/bin/python scripts/batch.py --default-tower [options]             # the README's main job

For each cloud (a folder stands for every supported cloud file in it) the
script starts from an empty scene, imports the cloud with the add-on's
import operator, runs the pipeline operator, exports the lattice with the
export operator (DXF + text format), writes the run's JSON report, saves
``<stem>.blend`` and, with ``--render``, ``<stem>.png`` (Workbench, lattice as
coloured tubes over the grey cloud).  A file that fails is reported and the
others still run; the exit status is 1 when any failed (2 for bad options).

Where the add-on comes from: ``scripts/find_addon.py`` (the one rule shared
by every script and the Blender tests) -- an installed Blender extension
``bl_ext.<repo>.towerskel`` when there is one (the real-Blender case: install
the archive from ``scripts/build_extension.py`` first, it carries the wheels
scipy, scikit-image, ezdxf... that Blender lacks), else the package
``towerskel`` that Python imports (this checkout after ``pip install -e .``,
what ``scripts/dev.py`` does).  ``--addon extension`` / ``--addon package``
insists on one of the two.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
import traceback
from pathlib import Path

import bpy

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT / "scripts") not in sys.path:  # not added by `blender --python` or runpy
    sys.path.append(str(ROOT / "scripts"))

from find_addon import SOURCES, find_towerskel  # noqa: E402

DISPLAY = PROPS = CAMERA = None  # the add-on's display, props and camera modules, set once the add-on is found


def script_args(argv: list[str]) -> list[str]:
    """Arguments meant for this script: after ``--`` under Blender, else after the script name."""
    if "--" in argv:
        return argv[argv.index("--") + 1:]
    if bpy.app.binary_path and Path(bpy.app.binary_path).name.lower().startswith("blender") and "--python" in argv:
        return []
    return argv[1:]


def parse(argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="batch.py", description="TowerSkel batch: cloud -> .blend, DXF, text, PNG")
    ap.add_argument("clouds", nargs="*", help="cloud files or folders of clouds")
    ap.add_argument("--default-tower", action="store_true",
                    help="generate the default synthetic tower into the output folder and process it")
    ap.add_argument("--points", type=int, default=6_200_000, help="points of the generated tower (default 6.2 M)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the generated tower")
    ap.add_argument("--preset", default="default", help="tower preset of the generator")
    ap.add_argument("-o", "--out", type=Path, default=None,
                    help="output folder (default: demo_output/ with --default-tower, else out/)")
    ap.add_argument("-r", "--resolution", type=float, default=None, help="voxel size, metres (default 0.05)")
    ap.add_argument("-t", "--threshold", type=int, default=None, help="minimum points per voxel (default 1)")
    ap.add_argument("--auto", action="store_true",
                    help="choose resolution and threshold from the cloud (default with --default-tower "
                         "unless -r/-t are given); an -r or -t given is kept")
    ap.add_argument("--min-branch", type=int, default=0, help="prune end branches shorter than this many voxels")
    ap.add_argument("--clean", action="store_true",
                    help="also build, export and save the clean lattice (default with --default-tower)")
    ap.add_argument("--no-clean", action="store_true", help="no clean lattice even with --default-tower")
    ap.add_argument("--paths", action="store_true", help="followed paths as intermediate vertices in Blender")
    ap.add_argument("--classes", default="", help="keep only these classification codes, e.g. 1,6")
    ap.add_argument("--units", default="FILE", choices=["FILE", "m", "cm", "mm", "ft", "us-ft", "in"],
                    help="the clouds' length unit, scaled to metres as read (default FILE: a LAS file's CRS "
                         "unit, else metres)")
    ap.add_argument("--display-points", type=int, default=0,
                    help="thin the cloud object to this many points (0 keeps all; the pipeline uses all)")
    ap.add_argument("--render", action="store_true", help="render <stem>.png (on by default with --default-tower)")
    ap.add_argument("--no-render", action="store_true", help="no PNG even with --default-tower")
    ap.add_argument("--no-blend", action="store_true", help="do not save the .blend")
    ap.add_argument("--addon", choices=SOURCES, default="auto",
                    help="where the add-on comes from: the installed Blender extension if there is one, "
                         "else the package towerskel (auto, the default), or only one of the two")
    args = ap.parse_args(argv)
    if not args.clouds and not args.default_tower:
        ap.error("give at least one cloud (file or folder), or --default-tower")
    if args.out is None:
        args.out = ROOT / ("demo_output" if args.default_tower else "out")
    args.auto = args.auto or (args.default_tower and args.resolution is None and args.threshold is None)
    args.clean = (args.clean or args.default_tower) and not args.no_clean
    args.render = (args.render or args.default_tower) and not args.no_render
    return args


LATTICE_TEXT_SIGNATURE = b"# towerskel-lattice"  # first line of TowerSkel's own lattice text files


def _is_lattice_text(path: Path) -> bool:
    """A TowerSkel lattice text file (an output, a ground truth): a .txt that is not a cloud."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(LATTICE_TEXT_SIGNATURE)) == LATTICE_TEXT_SIGNATURE
    except OSError:
        return False


def expand(clouds: list[str], exts) -> list[Path]:
    """Cloud files from files and folders. In a folder, TowerSkel's own lattice text files
    (``*_lattice.txt``, ``*_clean.txt``, ``*_truth.txt`` of an earlier run) are not clouds and are left out."""
    out = []
    for c in clouds:
        p = Path(c)
        if p.is_dir() and not (p / "points3D.bin").exists() and not (p / "sparse").is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in exts
                           and not _is_lattice_text(q))
            out.extend(found or [p])  # an empty folder is reported as a failure below
        else:
            out.append(p)
    return out


# ------------------------------------------------------------------ render
def _bounds(objs):
    import numpy as np

    pts = []
    for o in objs:
        me = o.data
        n = len(me.vertices)
        if n == 0:
            continue
        a = np.empty(n * 3, dtype=np.float32)
        me.attributes["position"].data.foreach_get("vector", a)
        a = a.reshape(-1, 3)
        pts.append(np.vstack([a.min(axis=0), a.max(axis=0)]))
    allp = np.vstack(pts)
    return allp.min(axis=0), allp.max(axis=0)


def _render_proxy(cloud_obj, max_points: int):
    """A thinned stand-in for a big cloud (software GL draws millions of points slowly), or None."""
    import numpy as np

    n = len(cloud_obj.data.vertices)
    if n <= max_points:
        return None
    pos = np.empty(n * 3, dtype=np.float32)
    cloud_obj.data.attributes["position"].data.foreach_get("vector", pos)
    pick = np.sort(np.random.default_rng(0).choice(n, size=max_points, replace=False))
    me = bpy.data.meshes.new("TowerSkel render proxy")
    me.vertices.add(max_points)
    me.attributes["position"].data.foreach_set("vector", pos.reshape(-1, 3)[pick].ravel())
    for mat in cloud_obj.data.materials:
        me.materials.append(mat)
    proxy = bpy.data.objects.new("TowerSkel render proxy", me)
    proxy.matrix_world = cloud_obj.matrix_world.copy()
    for mod in cloud_obj.modifiers:
        if mod.type == "NODES":
            new = proxy.modifiers.new(mod.name, "NODES")
            new.node_group = mod.node_group
            for name in DISPLAY.input_names(mod):
                DISPLAY.set_input(new, name, DISPLAY.input_value(mod, name))
    for coll in cloud_obj.users_collection:
        coll.objects.link(proxy)
    cloud_obj.hide_render = True
    return proxy


def render_png(scene, cloud_obj, lattice_objs, path: Path, width: int = 1200, max_points: int = 400_000) -> None:
    """Workbench render: orthographic three-quarter view of the whole tower, white background, tubes over the cloud.

    At whole-tower framing a pixel is a few centimetres, more than a member's tube: for the picture only,
    tubes are drawn at least 1.5 pixels in radius and node spheres 2 pixels (a raw skeleton beside a clean
    lattice 0.8 and 1.3), so the lattice shows over the cloud (the .blend keeps the display sizes as built). Clouds above ``max_points`` are drawn from an
    evenly thinned copy (the .blend keeps every point).
    """
    scene.towerskel.light_background = True  # the panel's option: a white world, Standard view (kept in the .blend)
    objs = [cloud_obj] + lattice_objs
    saved = [(mod, name, DISPLAY.input_value(mod, name)) for o in objs for mod in o.modifiers
             if mod.type == "NODES" and mod.node_group for name in DISPLAY.input_names(mod)]
    cam, pixel = CAMERA.frame_camera(scene, objs, fit_resolution=width)  # the add-on's framing (one place)
    lo, hi = CAMERA.world_bounds([cloud_obj])
    height = float(max((hi - lo).max(), 1e-3))
    stages = [json.loads(o.get("towerskel_params", "{}") or "{}").get("stage", "") for o in lattice_objs]
    for lat, stage in zip(lattice_objs, stages):  # fatter tubes and nodes for the picture only
        # beside a clean lattice the raw skeleton is drawn thinner, so the class colours stay readable
        px = 0.8 if stage == "raw skeleton" and "clean lattice" in stages else 1.5
        mod = DISPLAY.find_modifier(lat, DISPLAY.TUBES_GROUP)
        if mod is not None:
            DISPLAY.set_input(mod, "Tube Radius", max(float(DISPLAY.input_value(mod, "Tube Radius")), px * pixel))
            DISPLAY.set_input(mod, "Node Radius", max(float(DISPLAY.input_value(mod, "Node Radius")), (px + 0.5) * pixel))
    # points big enough to see: about a pixel across for a dense cloud, up to 3 px for a sparse one
    # (an airborne scan of a pylon has ~1000 points; at a fraction of a pixel they vanish into the white)
    n_pts = len(cloud_obj.data.vertices)
    px_radius = 1.5 if n_pts < 20_000 else (0.8 if n_pts < 100_000 else 0.5)
    mod = DISPLAY.find_modifier(cloud_obj, DISPLAY.POINTS_GROUP)
    if mod is not None:
        DISPLAY.set_input(mod, "Radius", max(float(DISPLAY.input_value(mod, "Radius")), height / 2500, px_radius * pixel))
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "MATERIAL"
    shading.show_cavity = False
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(path)
    proxy = _render_proxy(cloud_obj, max_points)
    try:
        bpy.ops.render.render(write_still=True)
    finally:
        for mod, name, value in saved:
            DISPLAY.set_input(mod, name, value)
        if proxy is not None:
            me = proxy.data
            bpy.data.objects.remove(proxy)
            bpy.data.meshes.remove(me)
            cloud_obj.hide_render = False
        # the camera stays: tower.blend opens framed on the tower (F12 renders the same view)


# -------------------------------------------------------------------- job
def process(cloud_path: Path, args, out_dir: Path, log) -> dict:
    """One cloud end to end; raises on failure (the caller reports and goes on)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    s = scene.towerskel
    s.resolution = 0.05 if args.resolution is None else args.resolution
    s.threshold = 1 if args.threshold is None else args.threshold
    s.min_branch_length = args.min_branch
    s.output_raw, s.output_clean, s.include_paths = True, bool(args.clean), bool(args.paths)
    s.import_classes, s.display_max_points, s.import_units = args.classes, args.display_points, args.units
    stem = cloud_path.stem if cloud_path.is_file() else cloud_path.name
    t0 = time.perf_counter()
    bpy.ops.towerskel.import_cloud(filepath=str(cloud_path), classes=args.classes,
                                   display_max_points=args.display_points)
    cloud_obj = bpy.context.active_object
    t_import = time.perf_counter() - t0
    auto = None
    if args.auto:
        bpy.ops.towerskel.auto_params()
        if args.resolution is not None:
            s.resolution = args.resolution
        if args.threshold is not None:
            s.threshold = args.threshold
        auto = {"resolution": PROPS.typed_value(s.resolution), "threshold": s.threshold}
        log(f"  automatic parameters: resolution {auto['resolution']:g} m, threshold {s.threshold}")
    t0 = time.perf_counter()
    bpy.ops.towerskel.run()
    t_run = time.perf_counter() - t0
    lattices = [o for o in bpy.context.selected_objects if o.get("towerskel_kind") == "lattice"]
    files = {}
    for lat in lattices:
        stage = json.loads(lat.get("towerskel_params", "{}") or "{}").get("stage", "")
        suffix = "_clean" if stage == "clean lattice" else "_lattice"
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        lat.select_set(True)
        bpy.context.view_layer.objects.active = lat
        dxf = out_dir / f"{stem}{suffix}.dxf"
        bpy.ops.towerskel.export_dxf(filepath=str(dxf), also_text=True)
        files[f"dxf{suffix}"] = str(dxf)
        files[f"txt{suffix}"] = str(dxf.with_suffix(".txt"))
    report = json.loads(s.last_report) if s.last_report else {}
    report["blender"] = {"import_seconds": t_import, "run_seconds": t_run, "objects": [o.name for o in lattices],
                         "auto_parameters": auto}
    rep_path = out_dir / f"{stem}_report.json"
    rep_path.write_text(json.dumps(report, indent=1))
    files["report"] = str(rep_path)
    if args.render:
        png = out_dir / f"{stem}.png"
        render_png(scene, cloud_obj, lattices, png)
        files["png"] = str(png)
    if not args.no_blend:
        blend = out_dir / f"{stem}.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), check_existing=False, compress=False)
        files["blend"] = str(blend)
    g = report.get("graph", {})
    cl = report.get("clean") or {}
    extra = f"; clean {cl['nodes']} joints, {cl['beams']} members" if cl else ""
    log(f"  {stem}: {report.get('points', 0):,} points, raw {g.get('nodes', '?')} nodes, {g.get('beams', '?')} beams"
        f"{extra} (import {t_import:.1f} s, run {t_run:.1f} s)")
    return files


def main(argv: list[str] | None = None) -> int:
    argv = script_args(sys.argv if argv is None else argv)
    try:
        args = parse(argv)
    except SystemExit as ex:
        return int(ex.code or 0) if isinstance(ex.code, int) else 2

    def log(msg):
        print(f"[batch] {msg}", flush=True)

    pkg, how = find_towerskel(args.addon)
    log(f"TowerSkel from {how}")
    global DISPLAY, PROPS, CAMERA
    DISPLAY = importlib.import_module(pkg.__name__ + ".towerskel_addon.display")
    CAMERA = importlib.import_module(pkg.__name__ + ".towerskel_addon.camera")
    PROPS = importlib.import_module(pkg.__name__ + ".towerskel_addon.props")
    core = importlib.import_module(pkg.__name__ + ".core")
    io_mod = importlib.import_module(core.__name__ + ".io")
    out_dir = args.out.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    clouds = expand(args.clouds, set(io_mod.SUPPORTED_EXTENSIONS))
    if args.default_tower:
        synth = importlib.import_module(core.__name__ + ".synthetic")
        t0 = time.perf_counter()
        log(f"generating the default tower ({args.points:,} points, seed {args.seed}) into {out_dir}")
        made = synth.write_tower(out_dir, spec=args.preset, n_points=args.points, seed=args.seed)
        log(f"  {made['cloud']} and truth {made['truth']} in {time.perf_counter() - t0:.1f} s")
        clouds.insert(0, Path(made["cloud"]))
    failed = []
    for path in clouds:
        log(f"{path}")
        try:
            files = process(path, args, out_dir, log)
            for k, v in files.items():
                log(f"    {k}: {v}")
        except RuntimeError as ex:  # an operator's error report
            msg = str(ex).strip().replace("Error: ", "").splitlines()
            failed.append((path, msg[0] if msg else "failed"))
            log(f"  FAILED {path}: {failed[-1][1]}")
        except Exception as ex:  # keep going past anything else too
            traceback.print_exc()
            failed.append((path, f"{type(ex).__name__}: {ex}"))
            log(f"  FAILED {path}: {failed[-1][1]}")
    log(f"done: {len(clouds) - len(failed)} of {len(clouds)} clouds processed, outputs in {out_dir}")
    for path, msg in failed:
        log(f"  failed: {path}: {msg}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
