"""Scene settings of TowerSkel (``scene.towerskel``).

Blender keeps a ``FloatProperty`` in single precision: 0.05 typed in the
panel is stored as 0.05000000074505806.  :func:`typed_value` gives back the
decimal that was typed (the shortest decimal that rounds to the stored
value), which is what the core receives, so the panel's 0.05 is the command
line's 0.05 to the last bit.

The display settings (tube and node radius, point size, colour by class,
light background) apply at once to every TowerSkel object of the scene
(:func:`display.apply_display`); with *Sizes from the tower* (on by default)
the import chooses the sizes from the cloud (``display_sizes``), and a size
typed by hand switches it off.
"""

from __future__ import annotations

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty


def typed_value(value: float) -> float:
    """The decimal a single-precision property holds: ``typed_value(<0.05 as float32>) == 0.05`` exactly."""
    return float(np.format_float_positional(np.float32(value), unique=True, trim="-"))


def _display_update(self, context):
    from . import display

    display.apply_display(context.scene)


_SETTING_SIZES = [False]  # True while the add-on itself sets the sizes (not the user)


def _size_update(self, context):
    """A size typed by the user: it is kept (Sizes from the tower goes off), and applied."""
    if not _SETTING_SIZES[0] and self.auto_display:
        _SETTING_SIZES[0] = True
        try:
            self.auto_display = False
        finally:
            _SETTING_SIZES[0] = False
    _display_update(self, context)


def set_sizes(settings, sizes: dict) -> None:
    """Set tube, node and point sizes (``display_sizes.display_sizes``) as the add-on's choice: Sizes
    from the tower stays on."""
    _SETTING_SIZES[0] = True
    try:
        for key in ("tube_radius", "node_radius", "point_radius"):
            if key in sizes:
                setattr(settings, key, float(sizes[key]))
    finally:
        _SETTING_SIZES[0] = False


def _auto_update(self, context):
    """Sizes from the tower switched back on: the sizes of the newest cloud of the scene."""
    if _SETTING_SIZES[0] or not self.auto_display:
        return
    from . import cloud_object

    sizes = cloud_object.scene_display_sizes(context.scene, context.active_object)
    if sizes:
        set_sizes(self, sizes)
        _display_update(self, context)


def _params_typed(self, context):
    """A resolution, threshold or noise removal typed (or set by a preset): no longer Choose Parameters' choice."""
    self.params_chosen = False  # stored even when already off (the property's default is on)


def _unit_items() -> list:
    """The Units choices: the file's own (a LAS file's CRS, else metres), then every unit the core knows."""
    from ..core.units import UNITS, long_name

    return [("FILE", "From the file", "A LAS/LAZ file's CRS unit (feet in a US State Plane CRS), else metres")] + [
        (key, long_name(key).capitalize(), f"The coordinates are in {long_name(key)}") for key in UNITS]


UNIT_ITEMS = _unit_items()


class TOWERSKEL_PG_settings(bpy.types.PropertyGroup):
    # ---------------------------------------------------------------- import
    import_classes: StringProperty(
        name="Classes",
        description=("Keep only points of these classification codes (LAS/LAZ), comma separated, e.g. "
                     "\"1,6\". Empty keeps every point. Applied when reading, so the pipeline sees the "
                     "same filtered points"),
        default="",
    )
    import_units: EnumProperty(
        name="Units",
        description="The cloud file's length unit, scaled to metres as it is read (every output is in metres)",
        items=UNIT_ITEMS, default="FILE",
    )
    display_max_points: IntProperty(
        name="Display points",
        description=("Thin the cloud object to at most this many points for display (0 keeps all). "
                     "The pipeline still reads every point from the file; only 'Points from: Cloud "
                     "object' uses the thinned points"),
        default=0, min=0, soft_max=10_000_000,
    )
    point_radius: FloatProperty(
        name="Point size",
        description="Radius of the cloud points in the viewport and in renders, metres (every TowerSkel cloud "
                    "of the scene, and clouds imported next)",
        default=0.01, min=0.0001, soft_max=0.1, unit="LENGTH", precision=4, update=_size_update,
    )
    # --------------------------------------------------------------- display
    auto_display: BoolProperty(
        name="Sizes from the tower",
        description=("Choose tube radius, node size and point size from the imported tower: tubes 1/700 of its "
                     "height (1.4 pixels at whole-tower framing), nodes 1.8 x the tubes, points half the point "
                     "spacing but at least 1/3500 of the height. Typing a size turns this off"),
        default=True, update=_auto_update,
    )
    tube_radius: FloatProperty(
        name="Tube radius",
        description=("Radius of the tubes that draw the beams, metres (display only: the mesh and the export "
                     "are lines). Chosen from the tower's height while Sizes from the tower is on"),
        default=0.015, min=0.0, soft_max=0.2, unit="LENGTH", precision=3, update=_size_update,
    )
    node_radius: FloatProperty(
        name="Node size",
        description="Radius of the spheres drawn at the nodes, metres (display only; 0 hides them)",
        default=0.03, min=0.0, soft_max=0.5, unit="LENGTH", precision=3, update=_size_update,
    )
    color_by_class: BoolProperty(
        name="Colour by class",
        description=("Draw the clean lattice's members in their class colours (legs red, diagonals blue, "
                     "horizontals green, plan magenta, other teal; unclassified charcoal); off: every beam charcoal"),
        default=True, update=_display_update,
    )
    color_by_evidence: BoolProperty(
        name="Colour by evidence",
        description=("Draw the clean lattice's members by how well the points back them: the share of each "
                     "member's length with points near it, red under 50 %, pink, violet, blue, green at 90 % and "
                     "more; inferred members (placed by symmetry, a template or a bridge, or unsupported) in the "
                     "inferred orange, as with the class colours"),
        default=False, update=_display_update,
    )
    show_inferred: BoolProperty(
        name="Show inferred members",
        description=("Draw the members the points do not back (placed by symmetry, a template or a bridge, or "
                     "unsupported); off hides them (display only: they stay in the mesh and its exports)"),
        default=True, update=_display_update,
    )
    light_background: BoolProperty(
        name="Light background",
        description=("A white world for renders (and the viewport's World background) with the Standard view "
                     "transform, so white renders white (Blender's default AgX draws it light grey) and the "
                     "class colours are exact; the dark cloud and the coloured tubes stand out. Off puts the "
                     "previous world colour and view transform back"),
        default=True, update=_display_update,
    )
    # -------------------------------------------------------------- pipeline
    resolution: FloatProperty(
        name="Resolution",
        description=("Voxel edge length, metres. Smaller keeps thin members apart but needs denser "
                     "points (a member must stay connected at this size); larger merges nearby members "
                     "and moves nodes by up to half a voxel"),
        default=0.05, min=0.001, soft_min=0.005, soft_max=0.5, unit="LENGTH", precision=3, step=1,
        update=_params_typed,
    )
    threshold: IntProperty(
        name="Threshold (points/voxel)",
        description=("Minimum points per voxel: voxels with fewer points than this are emptied before "
                     "thinning. Higher removes "
                     "noise and sky blobs but can cut thin or sparsely sampled members; a value near the "
                     "mean points per voxel (see the statistics) is a good start"),
        default=1, min=1, soft_max=1000, update=_params_typed,
    )
    min_part: FloatProperty(
        name="Noise removal",
        description=("Before thinning, drop parts of the kept voxels shorter than this (metres): scattered "
                     "points and detached sky blobs. 0 keeps everything (the method as published); Choose "
                     "Parameters sets it as the command line's automatic choice does (1 m for a dense cloud)"),
        default=0.0, min=0.0, soft_max=5.0, unit="LENGTH", precision=2, step=10, update=_params_typed,
    )
    params_chosen: BoolProperty(
        name="Chosen from the cloud",
        description=("The parameters are the automatic choice (the default, or Choose Parameters): Run lets the "
                     "job choose them on its points as the command line's run does (a sparse scan then gets "
                     "the lattice the points back best, not the voxels' skeleton) and shows the values it "
                     "chose; typing a value or picking a preset turns this off"),
        default=True,  # a new scene runs as 'towerskel run --clean' does, not at the fields' 5 cm
    )
    min_branch_length: IntProperty(
        name="Branch pruning",
        description=("Remove end branches (spurs) shorter than this many voxels (x resolution = metres); "
                     "0 keeps every branch. Spurs come from noise; too large a value also removes short "
                     "real members"),
        default=0, min=0, soft_max=50,
    )
    points_source: EnumProperty(
        name="Points from",
        description="Which points the pipeline and the sweep use",
        items=(
            ("FILE", "Source file", "Re-read the cloud's file at full float64 precision with its import "
                                    "options (every point, even when the display is thinned)"),
            ("MESH", "Cloud object", "Use the cloud object's vertices as they are now (your deletions "
                                     "count; float32 local precision, thinned if the display is thinned)"),
        ),
        default="FILE",
    )
    output_raw: BoolProperty(
        name="Raw skeleton",
        description="Build the raw skeleton graph as a lattice object (one beam per voxel chain)",
        default=True,
    )
    output_clean: BoolProperty(
        name="Clean lattice",
        description=("Also build the cleaned lattice: straight members meeting at joints, classified as legs, "
                     "diagonals, horizontals..."),
        default=True,
    )
    include_paths: BoolProperty(
        name="Followed paths",
        description=("Give each beam the voxel path it follows as intermediate vertices. Off: one straight "
                     "edge per beam (easier to edit)"),
        default=False,
    )
    replace: BoolProperty(
        name="Replace previous",
        description=("Refill the lattice built last time from this cloud instead of making a new object, when "
                     "it is as built. A lattice you edited is never replaced: it is kept and a new one made"),
        default=True,
    )
    # ----------------------------------------------------------------- export
    export_text: BoolProperty(
        name="Also text format",
        description="Write the TowerSkel text format (.txt) beside the DXF",
        default=True,
    )
    # ------------------------------------------------------------------ sweep
    sweep_resolutions: StringProperty(
        name="Resolutions",
        description="Voxel sizes to try, metres, comma separated",
        default="0.03, 0.05, 0.08",
    )
    sweep_thresholds: StringProperty(
        name="Thresholds",
        description="Thresholds to try, comma separated integers",
        default="1, 2, 5, 10",
    )
    sweep_csv: StringProperty(
        name="CSV",
        description="Where the sweep tables are written (// means beside the .blend file)",
        default="//towerskel_sweep.csv", subtype="FILE_PATH",
    )
    # ---------------------------------------------------------------- results
    last_report: StringProperty(name="Last report", description="JSON report of the last run", default="")
    sweep_report: StringProperty(name="Sweep", description="JSON tables of the last sweep", default="")
    status: StringProperty(name="Status", default="")


classes = (TOWERSKEL_PG_settings,)


def register():
    bpy.types.Scene.towerskel = PointerProperty(type=TOWERSKEL_PG_settings)


def unregister():
    if hasattr(bpy.types.Scene, "towerskel"):
        del bpy.types.Scene.towerskel
