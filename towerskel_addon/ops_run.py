"""Run the pipeline on the active cloud object and build lattice object(s)."""

from __future__ import annotations

import os

import bpy
import numpy as np
from bpy.props import BoolProperty

from ..core.cloud import PointCloud
from ..core.errors import TowerSkelError
from . import cloud_object as co
from . import dependencies
from . import lattice_object as lo
from .jobs import JobOperator, error_text
from .props import typed_value

_CACHE: dict = {}  # the last file read: (path, mtime, size, classes, units) -> PointCloud


def cached_read(path: str, classes, units: str | None = None) -> PointCloud:
    """Read once per file version; repeated runs and sweeps on 6 M points start at once."""
    try:
        st = os.stat(path)
    except OSError:
        return co.read_cloud_file(path, classes, units)  # raises the "file not found" error
    key = (path, st.st_mtime_ns, st.st_size, tuple(classes or ()), units)
    hit = _CACHE.get(key)
    if hit is None:
        _CACHE.clear()
        hit = co.read_cloud_file(path, classes, units)
        _CACHE[key] = hit
    return hit.copy()


def source_cloud_object(context):
    """The active cloud, or the cloud a selected lattice was built from."""
    obj = context.active_object
    if co.is_cloud(obj):
        return obj
    if lo.is_lattice(obj):
        src = co.linked(obj, "towerskel_cloud")
        if co.is_cloud(src):
            return src
    raise TowerSkelError("select a point cloud object first (File > Import > Point Cloud (TowerSkel))")


def cloud_loader(obj, source: str):
    """A function returning the cloud's points, safe to call off the main thread."""
    offset = co.get_offset(obj)
    m = co.matrix_world64(obj)
    path = bpy.path.abspath(obj.get("towerskel_source", ""))
    if source == "FILE" and path:
        if not os.path.exists(path):
            raise TowerSkelError("the cloud's source file was not found (moved or deleted?); set 'Points from' "
                                 "to 'Cloud object' to run on the object's vertices", path)
        classes = co.parse_classes(obj.get("towerskel_classes", ""))
        units = co.object_units(obj)

        def load():
            cloud = cached_read(path, classes, units).rebased(offset)
            if not np.array_equal(m, np.eye(4)):
                cloud.xyz = cloud.xyz @ m[:3, :3].T + m[:3, 3]
            return cloud
        return load
    if source == "FILE" and not path:
        pass  # a cloud made inside Blender: its vertices are all there is
    cloud = co.cloud_from_object(obj, "MESH")
    return lambda: cloud


def make_params(settings):
    """The pipeline parameters of the panel, floats as typed (0.05, not its single-precision 0.0500000007)."""
    from ..core.pipeline import PipelineParams

    return PipelineParams(resolution=typed_value(settings.resolution), threshold=int(settings.threshold),
                          min_branch_length=int(settings.min_branch_length)).validate()


def _object_by_uid(uid: int | None):
    """The object with this session id (it survives renames during a run), or None."""
    if uid is None:
        return None
    return next((o for o in bpy.data.objects if o.session_uid == uid), None)


EDITED_SUFFIX = " (edited)"


def replace_target(cloud_obj, key: str, settings, overwrite_edited: bool):
    """``(object to refill or None, the edited lattice kept or None)``: the previous result when Replace is
    on and it is as built.

    An edited lattice is never the target (unless ``overwrite_edited``): it is kept and the run makes a
    new object (:func:`keep_edited` renames and hides the kept one)."""
    if not settings.replace or cloud_obj is None:
        return None, None
    target = co.linked(cloud_obj, key)
    if not lo.is_lattice(target):
        return None, None
    if lo.is_edited(target) and not overwrite_edited:
        return None, target
    return target, None


def keep_edited(old, default_name: str) -> str:
    """Set aside a hand-edited lattice a run does not replace: named ``<name> (edited)`` when it still has the
    run's name (the new lattice takes that name), hidden in the viewport and in renders so the new one does
    not lie over it unseen; returns its name."""
    if old.name == default_name or old.name.startswith(default_name + "."):
        old.name = default_name + EDITED_SUFFIX
    if old.name in bpy.context.view_layer.objects:
        old.hide_set(True)
    old.hide_render = True
    return old.name


def _show(obj) -> None:
    """A lattice a run made or refilled: visible (a refilled one may have been set aside before)."""
    if obj.name in bpy.context.view_layer.objects:
        obj.hide_set(False)
    obj.hide_render = False


def clean_words(clean, report: dict) -> str:
    """The run message's clean lattice: its joints and members, and how many of them the points do not back (the
    report's evidence), as the command line and the Statistics panel count them."""
    text = f"clean: {clean.n_nodes} joints, {clean.n_edges} members"
    inferred = ((report.get("evidence") or {}).get("inferred") or {}).get("count")
    if inferred:
        text += f", {inferred} of them inferred (the points do not back them)"
    return text


def show_chosen(settings, params) -> None:
    """The panel's fields set to the values a job chose on its points (its resolution, threshold and noise
    removal), still the automatic choice: the next Run chooses again, as the command line does."""
    settings.resolution, settings.threshold = float(params.resolution), int(params.threshold)
    settings.min_part = float(params.min_part_extent or 0.0)
    settings.params_chosen = True  # last: setting the values above clears it


class TOWERSKEL_OT_run(JobOperator, bpy.types.Operator):
    """Voxelize, filter, skeletonize and graph the active cloud, clean it, and build the lattice objects (one undo step)"""

    bl_idname = "towerskel.run"
    bl_label = "Run TowerSkel"
    bl_options = {"REGISTER", "UNDO"}
    job_label = "TowerSkel run"

    overwrite_edited: BoolProperty(
        name="Overwrite my edits",
        description=("With Replace previous: refill the previous lattice even though it was edited by hand "
                     "(its edits are lost). Off: an edited lattice is kept and a new one made"),
        default=False, options={"SKIP_SAVE"},
    )

    def prepare(self, context):
        settings = context.scene.towerskel
        if not (settings.output_raw or settings.output_clean):
            raise TowerSkelError("choose at least one output (raw skeleton or clean lattice)")
        cloud_obj = source_cloud_object(context)
        params = make_params(settings)
        chosen = settings.params_chosen  # Choose Parameters' values untouched: the job chooses, as run does
        if chosen:
            from dataclasses import replace

            params = replace(params, resolution=None, threshold=None)
        dependencies.require(dependencies.PIPELINE)
        self._cloud_uid = cloud_obj.session_uid
        self._params = params
        load = cloud_loader(cloud_obj, settings.points_source)
        want_raw, want_clean = settings.output_raw, settings.output_clean
        from ..core.job import JobSpec, run_job

        spec = JobSpec(cloud=load, params=params, clean=want_clean,
                       min_part_extent=None if chosen else typed_value(settings.min_part))

        def work(progress):
            return run_job(spec, progress), want_raw

        return work

    def finish(self, context, out):
        job, want_raw = out
        result, clean = job.pipeline, job.clean
        settings = context.scene.towerskel
        import json

        settings.last_report = json.dumps(job.report)
        if result.lattice.n_nodes == 0 or result.lattice.n_edges == 0:  # lone nodes are no lattice either
            why = "; ".join(result.warnings) or ("the filtered volume is empty: lower the threshold or "
                                                 "coarsen the resolution")
            if not settings.params_chosen:  # the panel's values (typed, a preset, or its 5 cm default) gave nothing
                why += ("; or press Choose Parameters: the resolution and threshold from the cloud's point spacing "
                        "(Run then chooses as the command line does)")
            raise TowerSkelError(f"no lattice: {why}")
        cloud_obj = _object_by_uid(self._cloud_uid)
        cloud_name = cloud_obj.name if cloud_obj is not None else "cloud"
        # checked here, on the main thread after the work: a lattice edited while the run worked is kept too
        params = {**result.params.as_dict(), "points_source": settings.points_source}
        made, warnings = [], []
        outputs = []
        if want_raw:
            outputs.append(("towerskel_lattice", result.lattice, "lattice", settings.include_paths, "raw skeleton"))
        if clean is not None:
            outputs.append(("towerskel_clean", clean, "clean", False, "clean lattice"))
        for key, lattice, suffix, paths, stage in outputs:
            target, edited = replace_target(cloud_obj, key, settings, self.overwrite_edited)
            name = f"{cloud_name} {suffix}"
            kept = keep_edited(edited, name) if edited is not None else None
            obj = lo.create_lattice_object(
                context, lattice, name, include_paths=paths, cloud_obj=cloud_obj,
                params={**params, "stage": stage}, replace_obj=target, report=job.report)
            _show(obj)
            if kept is not None:
                co.set_link(edited, "towerskel_superseded_by", obj)
                from .appliances import linked_appliances

                items = linked_appliances(edited)
                warnings.append(f"'{kept}' was edited by hand: kept as it is and hidden (the eye in the Outliner "
                                f"shows it); the new {stage} is '{obj.name}'" + (
                                    f"; its {len(items)} appliance(s) stay with '{kept}' (the new one exports "
                                    "none until Find Appliances)" if items else ""))
            if cloud_obj is not None:
                co.set_link(cloud_obj, key, obj)
            made.append(obj)
        from . import display

        display.apply_display(context.scene)  # in front of the clouds; a raw skeleton beside a clean one thinner
        for obj in context.view_layer.objects:
            obj.select_set(False)
        for obj in made:
            obj.select_set(True)
        context.view_layer.objects.active = made[-1]
        if self._params.resolution is None:  # the job chose them: the fields show what it ran at
            show_chosen(settings, result.params)
        lat = result.lattice
        msg = (f"{lat.n_nodes} nodes, {lat.n_edges} beams (r={result.params.resolution:g} m, "
               f"threshold {result.params.threshold}) in {sum(job.timings.values()):.1f} s")
        if clean is not None:
            msg += "; " + clean_words(clean, job.report)
        self.report({"INFO"}, msg)
        for w in warnings + list(result.warnings):
            self.report({"WARNING"}, w)
        quality = job.report.get("quality") or {}
        if quality.get("verdict") not in (None, "not assessed") and quality.get("verdict_text"):
            # as the command line says it: which lattice, why, and what the points do not back
            self.report({"INFO"} if quality["verdict"] == "ok" else {"WARNING"}, f"quality: {quality['verdict_text']}")
        return {"FINISHED"}


class TOWERSKEL_OT_auto_params(bpy.types.Operator):
    """Choose resolution and threshold from the cloud (point spacing, noise, member size)"""

    bl_idname = "towerskel.auto_params"
    bl_label = "Choose Parameters"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = context.scene.towerskel
        try:
            dependencies.require(("scipy",))
            from ..core.autoparams import choose_parameters

            cloud = cloud_loader(source_cloud_object(context), settings.points_source)()
            auto = choose_parameters(cloud)
        except Exception as ex:
            msg = error_text(ex)
            settings.status = f"Choose Parameters: not done: {msg}"
            self.report({"ERROR"}, msg)
            return {"CANCELLED"}
        from ..core.units import cloud_size_warning

        r, t, reason = auto.resolution, auto.threshold, auto.reason
        settings.resolution, settings.threshold = float(r), int(t)
        settings.min_part = float(auto.min_part_extent)  # the noise removal the automatic choice recommends
        settings.params_chosen = True  # last: setting the values above clears it
        size = cloud_size_warning(cloud)  # a tower implausible for its unit: the core's rule, as the CLI says it
        settings.status = f"Choose Parameters: resolution {r:g} m, threshold {t}" + (f"; check: {size}" if size else "")
        self.report({"INFO"}, f"resolution {r:g} m, threshold {t}: {reason}")
        if size:
            self.report({"WARNING"}, size)
        return {"FINISHED"}


classes = (TOWERSKEL_OT_run, TOWERSKEL_OT_auto_params)
